//! The synthetic scenes of held-out MoCap people in a rig, as the commands
//! that score on them (`eval synthetic`, `eval depth-recall`) take them.

use super::CalibrationArgs;
use super::parse::{Noise, parse_noise, parse_range, parse_region};
use crate::cli::output::Output;
use std::path::PathBuf;
use sweeppose_eval::scenes::{SceneError, SceneOptions, SceneSet};

/// Synthetic scenes of held-out MoCap people in a rig (shared by the
/// commands that score on them).
#[derive(clap::Args)]
pub struct SceneArgs {
    /// The rig to place people in.
    #[arg(long)]
    calibration: PathBuf,
    #[command(flatten)]
    calib: CalibrationArgs,
    /// MoCap folders, searched recursively.
    #[arg(long, required = true, num_args = 1..)]
    mocap: Vec<PathBuf>,
    /// Use only motions whose name contains one of these (the ones held out of
    /// training); without it every motion is used.
    #[arg(long, num_args = 1..)]
    hold_out: Vec<String>,
    #[arg(long, default_value_t = SceneOptions::default().frames)]
    frames: usize,
    #[arg(long, default_value_t = SceneOptions::default().seed)]
    seed: u64,
    /// People per scene, MIN..MAX.
    #[arg(long, default_value = "1..5", value_parser = parse_range)]
    persons: std::ops::RangeInclusive<u64>,
    /// Floor rectangle people stand in, X0..X1,Y0..Y1 in world mm (default:
    /// the area the rig sees with two cameras).
    #[arg(long, value_parser = parse_region)]
    region: Option<sweeppose_core::synth::scene::GroundRegion>,
    /// 2D noise: pixels per axis, or fitted:FILE (a `fit-noise` model,
    /// which brings its own failures).
    #[arg(long, default_value = "1", value_parser = parse_noise)]
    noise: Noise,
    /// Add the training's detector failures (missed joints and people, swaps,
    /// false positives) to the noise.
    #[arg(long)]
    detector_failures: bool,
    /// Poses kept per second of motion.
    #[arg(long, default_value_t = SceneOptions::default().pose_rate_hz)]
    pose_rate: f64,
    /// Use only these cameras of the rig (names, comma separated).
    #[arg(long, value_delimiter = ',')]
    cameras: Vec<String>,
}

impl SceneArgs {
    /// The library's options for these arguments.
    pub fn options(&self) -> SceneOptions {
        SceneOptions {
            calibration: self.calibration.clone(),
            calibration_options: self.calib.options(),
            mocap: self.mocap.clone(),
            hold_out: self.hold_out.clone(),
            frames: self.frames,
            seed: self.seed,
            persons: [*self.persons.start() as usize, *self.persons.end() as usize],
            region: self.region,
            noise_px: self.noise.pixels(),
            detector_failures: self.detector_failures,
            detector: self.noise.fitted(),
            pose_rate_hz: self.pose_rate,
            cameras: self.cameras.clone(),
        }
    }
}

/// The rig (cut to `--cameras`) and the seeded test set the scene
/// arguments describe; errors name the flags.
pub fn scene_set(a: &SceneArgs, out: Output) -> anyhow::Result<SceneSet> {
    let set = sweeppose_eval::scenes::scene_set(&a.options()).map_err(|e| match e {
        SceneError::NoFrames => anyhow::anyhow!("--frames must be positive"),
        SceneError::BadNoise(_) => {
            anyhow::anyhow!("--noise must be a non-negative number of pixels")
        }
        SceneError::BadPersons { .. } => anyhow::anyhow!("--persons: {e}"),
        SceneError::UnknownCamera { .. } => anyhow::anyhow!("--cameras: {e}"),
        SceneError::NoPose { held_out: true } => {
            anyhow::anyhow!("no usable pose in the MoCap given matching --hold-out")
        }
        e => e.into(),
    })?;
    out.note(&format!(
        "test poses: {} from {} motions ({})",
        set.pool_poses,
        set.motions.len(),
        set.motions.join(", ")
    ));
    Ok(set)
}
