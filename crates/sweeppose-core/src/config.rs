//! The method's settings: planes, sigmas, score function, soft-argmax, fusion.
//!
//! One [`SweepConfig`] travels with a model file (the networks only make sense
//! with the score volumes they were trained on) and drives learning-free runs.
//! Wherever the paper and the authors' release differ, both are offered here
//! (PAPER-NOTES §11); the defaults are the release's until evaluation decides.

use serde::{Deserialize, Serialize};

/// How a reprojection distance `τ` (pixels) becomes a score in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ScoreFunction {
    /// Release, Shelf/Campus: `exp(-τ² / σ²)`.
    #[default]
    ReleaseGaussian,
    /// Paper: `exp(-τ² / (2σ²))`.
    PaperGaussian,
    /// Release, Panoptic: `exp(-τ / σ)`.
    Laplacian,
}

crate::names::named_choices!(ScoreFunction, "score function", {
    ReleaseGaussian => "release-gaussian",
    PaperGaussian => "paper-gaussian",
    Laplacian => "laplacian",
});

/// The unit the sigmas are in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SigmaUnit {
    /// Pixels of the reference image (release): the same 3D disagreement
    /// scores differently with focal length and distance.
    #[default]
    Pixels,
    /// Millimetres at the depth of the projected point in the reference
    /// camera (`pixels * depth / f`): one sigma serves every rig.
    Millimetres,
}

/// How the nearest reference pose is chosen per plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Matching {
    /// Release: mean of squared pixel distances weighted by the reference
    /// pose's confidences.
    #[default]
    ReleaseWeightedSquared,
    /// Paper: sum of pixel distances over joints present in both poses.
    PaperSumDistance,
}

/// How a depth distribution over planes becomes one depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum SoftArgmax {
    /// Expectation over all planes.
    Plain,
    /// Paper: the window of `window` planes (every start) with the largest
    /// mass, expectation inside it.
    Sliding { window: usize },
    /// Release: non-overlapping windows `[0, w), [w, 2w), ...`.
    FixedWindows { window: usize },
}

/// How per-view 3D poses of a cluster are averaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FusionWeighting {
    /// Per joint, weighted by joint confidence (release, Panoptic).
    #[default]
    Confidence,
    /// One weight per pose, `90° - angle(torso normal, camera ray)` (release,
    /// Shelf/Campus).
    CameraAngle,
}

/// Clustering of per-view 3D poses within a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FusionConfig {
    /// Single-linkage cut: mean per-joint distance, mm.
    pub threshold_mm: f64,
    pub weighting: FusionWeighting,
    /// Clusters supported by fewer cameras are dropped (1 keeps all, as the
    /// release does; 2 removes single-view ghosts). See `fuse`.
    pub min_views: usize,
    /// A reference camera supports a 3D pose when the pose reprojects onto
    /// one of its detections with at most this median joint error, pixels.
    pub support_px: f64,
    /// After fusion, re-triangulate each joint from the detections that
    /// support the pose (beyond the paper; `triangulate::refine`). Absent in
    /// model files written before it existed: off (what those files ran with).
    #[serde(default)]
    pub refine: bool,
}

impl Default for FusionConfig {
    fn default() -> Self {
        FusionConfig {
            // Two people's mean per-joint distance cannot be this small
            // (bodies do not overlap), while one person's per-view poses
            // can be this far apart: on the Pose2Sim demo 100 mm left a
            // second pose on one person in 4 frames of 10 (3.42 poses per
            // frame for 2 people and a ghost; 3.00 at 200), and no
            // measured set read worse at 200 with refinement (docs/results.md).
            threshold_mm: 200.0,
            weighting: FusionWeighting::Confidence,
            min_views: 2,
            support_px: 30.0,
            // Measured better on every real set (docs/results.md).
            refine: true,
        }
    }
}

/// Everything that shapes score volumes and their reading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Person-level planes D.
    pub depth_planes: usize,
    /// Person-level range `[dmin, dmax]` in mm; `None` = derive from the rig.
    pub depth_range_mm: Option<[f64; 2]>,
    /// Joint-level planes D_rel.
    pub relative_planes: usize,
    /// Joint-level half range: planes span `[-r, r]` around the person depth.
    pub relative_range_mm: f64,
    /// Person-level sigma, in [`SweepConfig::sigma_unit`]s (model files
    /// written before the rename call it `pose_sigma_px`).
    #[serde(alias = "pose_sigma_px")]
    pub pose_sigma: f64,
    /// Joint-level sigma, in [`SweepConfig::sigma_unit`]s.
    #[serde(alias = "joint_sigma_px")]
    pub joint_sigma: f64,
    /// What the two sigmas are measured in: pixels (the release) or mm.
    #[serde(default)]
    pub sigma_unit: SigmaUnit,
    pub score_function: ScoreFunction,
    pub matching: Matching,
    /// Person level soft-argmax.
    pub person_softargmax: SoftArgmax,
    /// Joint level soft-argmax.
    pub joint_softargmax: SoftArgmax,
    pub fusion: FusionConfig,
    /// Run the joint stage (JointNet) on at most this many target views per
    /// person, the best by 2D confidence and person-depth peak; `None`: every
    /// target pose (the paper). A setting of the run, not of the model: a
    /// model file never holds it. See `estimate::best_views`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_views: Option<usize>,
    /// Sweep each target view against at most this many reference views,
    /// chosen once per rig (`reference_views`); `None`: every other view
    /// (the paper). A setting of the run, as `joint_views` is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_views: Option<usize>,
    /// Sweep first the detections of this many seed cameras, spread over
    /// the rig, then only the other cameras' detections their poses do not
    /// explain ([`crate::target_views`]); `None`: every detection is a
    /// target (the paper). A setting of the run, as `joint_views` is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_views: Option<usize>,
}

impl Default for SweepConfig {
    /// The release's Shelf settings (PAPER-NOTES §2, §5, §6), but dropping
    /// single-view clusters.
    fn default() -> Self {
        SweepConfig {
            depth_planes: 64,
            depth_range_mm: None,
            relative_planes: 64,
            relative_range_mm: 1000.0,
            pose_sigma: 10.0,
            joint_sigma: 8.0,
            sigma_unit: SigmaUnit::Pixels,
            score_function: ScoreFunction::ReleaseGaussian,
            matching: Matching::ReleaseWeightedSquared,
            person_softargmax: SoftArgmax::FixedWindows { window: 16 },
            joint_softargmax: SoftArgmax::Plain,
            fusion: FusionConfig::default(),
            joint_views: None,
            reference_views: None,
            target_views: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_round_trips_through_json() {
        let c = SweepConfig {
            depth_range_mm: Some([1000.0, 8000.0]),
            person_softargmax: SoftArgmax::Sliding { window: 16 },
            ..Default::default()
        };
        let text = serde_json::to_string(&c).unwrap();
        let back: SweepConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(c, back);
    }

    #[test]
    fn the_old_sigma_names_of_earlier_model_files_still_read() {
        let text = serde_json::to_string(&SweepConfig::default())
            .unwrap()
            .replace("\"pose_sigma\"", "\"pose_sigma_px\"")
            .replace("\"joint_sigma\"", "\"joint_sigma_px\"");
        assert!(text.contains("pose_sigma_px"));
        let back: SweepConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, SweepConfig::default());
    }
}
