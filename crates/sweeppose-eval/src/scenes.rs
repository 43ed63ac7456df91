//! The synthetic test set as files describe it: a rig from a calibration
//! (optionally cut to some of its cameras), people from MoCap folders
//! (optionally only the held-out motions), and the seeded scenes of
//! [`crate::synthetic::test_set`] on top.
//!
//! [`SceneOptions`] holds every choice as plain data (the CLI maps its
//! arguments to it); [`scene_set`] reads the files and makes the set.

use std::path::PathBuf;
use std::sync::Arc;
use sweeppose_core::synth::detector::DetectorModel;

use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::{GroundRegion, SceneConfig};
use sweeppose_io::ReadError;
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::mocap::pool::build_pools;
use sweeppose_io::mocap::read_motion_dir;

use crate::synthetic::{SyntheticError, SyntheticFrame, observation, test_set};

/// What a synthetic test set is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneOptions {
    /// The rig's calibration file (or folder, for OpenCV YAML).
    pub calibration: PathBuf,
    pub calibration_options: CalibrationOptions,
    /// MoCap folders, searched recursively.
    pub mocap: Vec<PathBuf>,
    /// Use only motions whose name contains one of these (the ones held out
    /// of training); empty: every motion.
    pub hold_out: Vec<String>,
    /// Scenes in the set.
    pub frames: usize,
    pub seed: u64,
    /// People per scene, `[min, max]`.
    pub persons: [usize; 2],
    /// Floor rectangle people stand in, world mm (`None`: the area the rig
    /// sees with two cameras).
    pub region: Option<GroundRegion>,
    /// 2D noise, pixels per axis.
    pub noise_px: f64,
    /// Add the training's detector failures to the noise (see
    /// [`observation`]).
    pub detector_failures: bool,
    /// A fitted detector error model (`fit-noise`): when set, it draws the
    /// detections in place of `noise_px` and `detector_failures`.
    pub detector: Option<Arc<DetectorModel>>,
    /// MoCap poses kept per second of motion.
    pub pose_rate_hz: f64,
    /// Use only these cameras of the rig, by name, in this order (empty: all).
    pub cameras: Vec<String>,
}

impl Default for SceneOptions {
    /// No files; 200 scenes of 1 to 5 people, seed 0, 1 px noise without
    /// detector failures, 10 poses per second of motion.
    fn default() -> Self {
        SceneOptions {
            calibration: PathBuf::new(),
            calibration_options: CalibrationOptions::default(),
            mocap: Vec::new(),
            hold_out: Vec::new(),
            frames: 200,
            seed: 0,
            persons: [1, 5],
            region: None,
            noise_px: 1.0,
            detector_failures: false,
            detector: None,
            pose_rate_hz: 10.0,
            cameras: Vec::new(),
        }
    }
}

impl SceneOptions {
    /// The name tables give the rig: the calibration's file name, then the
    /// cameras kept, as in `calibration_shelf.json [0,1,2]`.
    pub fn rig_name(&self) -> String {
        let file = self.calibration.file_name().map_or_else(
            || self.calibration.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        if self.cameras.is_empty() { file } else { format!("{file} [{}]", self.cameras.join(",")) }
    }

    /// How the scenes are drawn and seen.
    pub fn scene_config(&self) -> SceneConfig {
        SceneConfig {
            persons: self.persons,
            region: self.region,
            detector: self.detector.clone(),
            ..observation(self.noise_px, self.detector_failures)
        }
    }
}

/// A test set and what it was made from.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSet {
    /// The rig, cut to [`SceneOptions::cameras`].
    pub rig: Rig,
    pub frames: Vec<SyntheticFrame>,
    /// MoCap poses in the pool people were drawn from.
    pub pool_poses: usize,
    /// Names of the motions in that pool.
    pub motions: Vec<String>,
}

/// Why a test set cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("a test set needs at least one frame")]
    NoFrames,
    #[error("the noise must be a non-negative number of pixels, not {0}")]
    BadNoise(f64),
    #[error("people per scene {min}..{max}: need 1 <= min <= max")]
    BadPersons { min: usize, max: usize },
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{} has no camera \"{camera}\" (it has {known})", calibration.display())]
    UnknownCamera { calibration: PathBuf, camera: String, known: String },
    /// No pose in the MoCap (with `held_out`: none in the held-out motions).
    #[error(
        "no usable pose in the MoCap given{}",
        if *held_out { " matching the held-out names" } else { "" }
    )]
    NoPose { held_out: bool },
    #[error(transparent)]
    Set(#[from] SyntheticError),
}

/// Reads the rig and the MoCap `options` name and makes its seeded test set
/// (the same options give the same set).
pub fn scene_set(options: &SceneOptions) -> Result<SceneSet, SceneError> {
    let o = options;
    if o.frames == 0 {
        return Err(SceneError::NoFrames);
    }
    if !(o.noise_px >= 0.0 && o.noise_px.is_finite()) {
        return Err(SceneError::BadNoise(o.noise_px));
    }
    let [min, max] = o.persons;
    if min == 0 || min > max {
        return Err(SceneError::BadPersons { min, max });
    }
    let mut cal = read_calibration(&o.calibration, &o.calibration_options)?;
    if !o.cameras.is_empty() {
        let mut kept = Vec::with_capacity(o.cameras.len());
        for name in &o.cameras {
            let Some(i) = cal.rig.camera_index(name) else {
                return Err(SceneError::UnknownCamera {
                    calibration: o.calibration.clone(),
                    camera: name.clone(),
                    known: cal.rig.names().join(", "),
                });
            };
            kept.push(cal.rig.cameras[i].clone());
        }
        cal.rig = Rig::new(kept);
    }
    let mut motions = Vec::new();
    for dir in &o.mocap {
        motions.extend(read_motion_dir(dir)?);
    }
    let pools = build_pools(&motions, &o.hold_out, o.pose_rate_hz);
    let (pool, names) = if o.hold_out.is_empty() {
        (pools.train, pools.train_motions)
    } else {
        (pools.validation, pools.validation_motions)
    };
    if pool.is_empty() {
        return Err(SceneError::NoPose { held_out: !o.hold_out.is_empty() });
    }
    let frames = test_set(&cal.rig, &pool, &o.scene_config(), o.frames, o.seed)?;
    Ok(SceneSet { rig: cal.rig, frames, pool_poses: pool.len(), motions: names })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn data(rel: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
    }

    fn shelf() -> SceneOptions {
        SceneOptions {
            calibration: data("calibration_shelf.json"),
            mocap: vec![data("mocap")],
            frames: 3,
            persons: [2, 3],
            region: Some(GroundRegion { x: [-1000.0, 2000.0], y: [-1600.0, 1600.0] }),
            ..SceneOptions::default()
        }
    }

    #[test]
    fn the_shipped_rig_and_clip_make_a_seeded_set() {
        let a = scene_set(&shelf()).expect("set");
        assert_eq!(a.frames.len(), 3);
        assert_eq!(a.rig.len(), 5);
        assert!(a.pool_poses > 0 && !a.motions.is_empty());
        assert!(a.frames.iter().all(|f| (2..=3).contains(&f.people.len())));
        assert_eq!(scene_set(&shelf()).expect("set").frames, a.frames);
        let other = SceneOptions { seed: 1, ..shelf() };
        assert_ne!(scene_set(&other).expect("set").frames, a.frames);
    }

    #[test]
    fn cameras_cut_the_rig_and_name_it() {
        let o = SceneOptions { cameras: vec!["2".into(), "0".into()], ..shelf() };
        let set = scene_set(&o).expect("set");
        assert_eq!(set.rig.names(), ["2", "0"]);
        assert!(set.frames.iter().all(|f| f.frame.views.len() == 2));
        assert_eq!(o.rig_name(), "calibration_shelf.json [2,0]");
        assert_eq!(shelf().rig_name(), "calibration_shelf.json");
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let err = |o: SceneOptions| scene_set(&o).expect_err("refused");
        assert!(matches!(err(SceneOptions { frames: 0, ..shelf() }), SceneError::NoFrames));
        assert!(matches!(
            err(SceneOptions { noise_px: f64::NAN, ..shelf() }),
            SceneError::BadNoise(_)
        ));
        assert!(matches!(
            err(SceneOptions { persons: [3, 2], ..shelf() }),
            SceneError::BadPersons { min: 3, max: 2 }
        ));
        match err(SceneOptions { cameras: vec!["9".into()], ..shelf() }) {
            SceneError::UnknownCamera { camera, known, .. } => {
                assert_eq!((camera.as_str(), known.as_str()), ("9", "0, 1, 2, 3, 4"));
            }
            e => panic!("{e}"),
        }
        assert!(matches!(
            err(SceneOptions { hold_out: vec!["no-such-motion".into()], ..shelf() }),
            SceneError::NoPose { held_out: true }
        ));
        assert!(matches!(
            err(SceneOptions { calibration: data("absent.json"), ..shelf() }),
            SceneError::Read(_)
        ));
    }

    #[test]
    fn observation_without_failures_only_adds_noise() {
        let clean = observation(2.0, false);
        assert_eq!(clean.noise_px, 2.0);
        assert_eq!(
            (clean.missed_joint_rate, clean.missed_person_rate, clean.swap_rate),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(clean.false_positives, 0.0);
        let failing = observation(2.0, true);
        assert_eq!(failing, SceneConfig { noise_px: 2.0, ..SceneConfig::default() });
        assert!(failing.missed_joint_rate > 0.0);
    }
}
