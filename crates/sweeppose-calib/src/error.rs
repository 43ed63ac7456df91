//! What can go wrong while calibrating, each naming the camera or the input.

use thiserror::Error;

/// A calibration that could not be made, or one that must not be reported as success.
#[derive(Debug, Error)]
pub enum CalibError {
    /// The input cannot give a rig at all (fewer than 2 cameras, no frames, wrong skeleton).
    #[error("{0}")]
    Input(String),
    /// A camera that too few sightings reach: it is not placed rather than misplaced.
    #[error("camera '{camera}': {reason}")]
    Camera { camera: String, reason: String },
    /// The geometry is degenerate (all points on a line, a person who never moves, ...).
    #[error("degenerate geometry: {0}")]
    Degenerate(String),
    /// The rig was solved but its residuals are too large to trust.
    #[error(
        "camera '{camera}' reprojects with a median error of {median_px:.1} px (limit {limit_px:.1} px): the calibration is not trusted"
    )]
    Residuals { camera: String, median_px: f64, limit_px: f64 },
    /// The rig was solved but explains too few of a camera's poses to trust it.
    #[error(
        "camera '{camera}': the rig explains only {explained} of its {poses} poses (under {min_percent:.0} %): it agrees with the other cameras on too few people to be trusted"
    )]
    Unexplained { camera: String, explained: usize, poses: usize, min_percent: f64 },
}
