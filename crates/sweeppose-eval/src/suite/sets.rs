//! The suite's sets: each one a rig, its frames of 2D detections, the rate
//! they were taken at and how a run on them is scored. Real sets are read
//! from the data folders (`../shared/data`); synthetic ones are people
//! moving on a rig ([`crate::demo::scene_with`]), seen as a fitted detector
//! sees them.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use sweeppose_core::options::{CheckpointReader, Options, OutputSkeleton};
use sweeppose_core::pose::{Frame, Frame3d, Joints};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::scene::{SceneConfig, derive_ground_region};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::detections::{DetectionOptions, read_detections};
use sweeppose_io::mvor::{self, MvorFrame};
use sweeppose_io::output::trc::{Trc, read_trc};

use super::{Score, SuiteError};
use crate::benchmark::{ActorsGroundTruth, Dataset, read_actors_gt};
use crate::demo::{scene_with, starts_in};
use crate::pcp::evaluate;
use crate::synthetic::SyntheticScore;
use crate::trc::{TrcOptions, compare_trc};

/// How a set's poses are scored.
enum Scorer {
    /// The Campus protocol (PCP of the three actors over the test frames).
    Campus { truth: ActorsGroundTruth },
    /// MVOR's protocol; `numbers` takes each moment (the frames' numbers for
    /// the run) back to MVOR's frame number.
    Mvor { truth: Vec<MvorFrame>, numbers: HashMap<u64, u64> },
    /// No truth: the median distance to another method's triangulation,
    /// per reference file.
    Reference { references: Vec<(String, Trc)>, options: TrcOptions },
    /// Synthetic people: the truth per frame (frame `t` is numbered `t`).
    Synthetic { truth: Vec<Vec<Joints>> },
}

/// One set of the suite (see the module doc).
pub struct SuiteSet {
    /// As the tables name it.
    pub name: String,
    /// Real detections (not synthetic).
    pub real: bool,
    rig: Arc<Rig>,
    /// Frames per second of the frames (the temporal stage's time step).
    rate_hz: f64,
    frames: Vec<Frame>,
    scorer: Scorer,
}

/// `views` of `frame`, in that order.
fn keep_views(frame: &Frame, views: &[usize]) -> Frame {
    Frame { number: frame.number, views: views.iter().map(|&v| frame.views[v].clone()).collect() }
}

/// `rig` cut to `views` (all where empty), and a name suffix saying which.
fn cut(rig: Rig, views: &[usize]) -> Result<(Rig, String), SuiteError> {
    if views.is_empty() {
        return Ok((rig, String::new()));
    }
    if let Some(&v) = views.iter().find(|&&v| v >= rig.len()) {
        return Err(SuiteError::Camera { camera: v, cameras: rig.len() });
    }
    let kept = views.iter().map(|&v| rig.cameras[v].clone()).collect();
    let names: Vec<String> = views.iter().map(usize::to_string).collect();
    Ok((Rig::new(kept), format!(" [{}]", names.join(","))))
}

impl SuiteSet {
    /// Real Campus: `calibration` (the project's calibration_campus.json), the
    /// HRNet detections of the 222 test frames and actorsGT.mat in `campus`
    /// (`../shared/data/campus`), 25 fps; only cameras `views` where given.
    pub fn campus(campus: &Path, calibration: &Path, views: &[usize]) -> Result<Self, SuiteError> {
        let rig = read_calibration(calibration, &CalibrationOptions::default())?.rig;
        let path = campus.join("pred_campus_maskrcnn_hrnet_coco.testframes.json");
        let detections = read_detections(&path, &rig, &DetectionOptions::default())?;
        let truth = read_actors_gt(&campus.join("actorsGT.mat"))?;
        let (rig, suffix) = cut(rig, views)?;
        let frames = detections
            .frames
            .iter()
            .map(|f| if views.is_empty() { f.clone() } else { keep_views(f, views) })
            .collect();
        Ok(SuiteSet {
            name: format!("Campus HRNet{suffix}"),
            real: true,
            rig: Arc::new(rig),
            rate_hz: 25.0,
            frames,
            scorer: Scorer::Campus { truth },
        })
    }

    /// Real MVOR (`../shared/data/mvor`), OpenPose detections, frames numbered
    /// by when they were taken ([`mvor::read_moments`]), 30 fps.
    pub fn mvor(folder: &Path) -> Result<Self, SuiteError> {
        let annotations = folder.join("camma_mvor_2018.json");
        let rig = mvor::read_calibration(&annotations)?;
        let truth = mvor::read_ground_truth(&annotations)?;
        let moments = mvor::read_moments(&annotations)?;
        let mut frames: Vec<Frame> =
            mvor::read_detections(&folder.join("openpose_kps.json"), &rig)?
                .into_iter()
                .map(|(_, f)| f)
                .collect();
        let mut numbers = HashMap::new();
        for f in &mut frames {
            let moment =
                *moments.get(&f.number).ok_or(SuiteError::NoTimeStamp { frame: f.number })?;
            numbers.insert(moment, f.number);
            f.number = moment;
        }
        Ok(SuiteSet {
            name: "MVOR OpenPose".into(),
            real: true,
            rig: Arc::new(rig),
            rate_hz: mvor::RATE_HZ,
            frames,
            scorer: Scorer::Mvor { truth, numbers },
        })
    }

    /// The Pose2Sim demo's trial of two participants and a bystander
    /// (`S00_Demo_Session` in `session`), OpenPose BODY_25B at 60 fps, against
    /// Pose2Sim's own Butterworth-filtered triangulation of each participant
    /// (what Pose2Sim hands on): no truth, a reference.
    pub fn pose2sim_demo(session: &Path) -> Result<Self, SuiteError> {
        let trial = session.join("S00_P01_MultiParticipants/S00_P01_T02_Participants1-2");
        let rig = read_calibration(
            &session.join("S00_Calibration/Calib_qualisys.toml"),
            &CalibrationOptions::default(),
        )?
        .rig;
        let options = DetectionOptions { skeleton: Some(Skeleton::Body25B), ..Default::default() };
        let detections = read_detections(&trial.join("pose"), &rig, &options)?;
        let mut references = Vec::new();
        for p in ["P1", "P2"] {
            let name = format!("S00_P01_T02_Participants1-2_{p}_0-100_filt_butterworth.trc");
            references.push((name.clone(), read_trc(&trial.join("pose-3d").join(&name))?));
        }
        Ok(SuiteSet {
            name: "Pose2Sim demo (vs Pose2Sim)".into(),
            real: true,
            rig: Arc::new(rig),
            rate_hz: 60.0,
            frames: detections.frames,
            scorer: Scorer::Reference {
                references,
                options: TrcOptions { y_up: true, ..TrcOptions::default() },
            },
        })
    }

    /// `persons` people moving with `clips` for `frames` frames at 30 fps
    /// (the demo's motion, [`crate::demo::FPS`]) on `rig`'s floor, seen as
    /// `observation` says; named `name`.
    #[allow(clippy::too_many_arguments)]
    pub fn synthetic(
        name: String,
        rig: Rig,
        clips: &[Vec<Joints>],
        observation: &SceneConfig,
        frames: usize,
        persons: usize,
        seed: u64,
    ) -> Result<Self, SuiteError> {
        let region = derive_ground_region(&rig).ok_or(SuiteError::NoFloor(name.clone()))?;
        let scene =
            scene_with(&rig, clips, &starts_in(&region), observation, frames, persons, seed)?;
        Ok(SuiteSet {
            name,
            real: false,
            rig: Arc::new(rig),
            rate_hz: crate::demo::FPS,
            frames: scene.detections,
            scorer: Scorer::Synthetic { truth: scene.truth },
        })
    }

    /// Whether the set has a ground truth (PCP); else a reference (mm only).
    pub fn has_truth(&self) -> bool {
        !matches!(self.scorer, Scorer::Reference { .. })
    }

    pub fn frames(&self) -> usize {
        self.frames.len()
    }

    pub fn cameras(&self) -> usize {
        self.rig.len()
    }

    /// Runs `options` (at the set's own rate, output in COCO-17) on the set
    /// and scores it.
    pub fn score(
        &self,
        options: &Options,
        checkpoint: Option<CheckpointReader<'_>>,
    ) -> Result<Score, SuiteError> {
        let options = Options {
            fps: self.rate_hz,
            output_skeleton: OutputSkeleton::Coco17,
            ..options.clone()
        };
        let pipeline = options.pipeline_with(self.rig.clone(), checkpoint)?;
        let mut poses = pipeline.run(&self.frames)?;
        Ok(match &self.scorer {
            Scorer::Campus { truth } => {
                let report =
                    evaluate(Dataset::Campus, truth, &poses, Dataset::Campus.test_frames(), 3);
                let (sum, n) = report
                    .actors
                    .iter()
                    .fold((0.0, 0), |(s, n), a| (s + a.mpjpe_sum, n + a.mpjpe_count));
                Score {
                    pcp_percent: Some(100.0 * report.average()),
                    mm: sum / n.max(1) as f64,
                    ghosts_per_frame: None,
                }
            }
            Scorer::Mvor { truth, numbers } => {
                for f in &mut poses {
                    f.number = numbers[&f.number];
                }
                let result = crate::mvor::score("", truth, &poses);
                let all = result.rows.last().ok_or(SuiteError::Empty(self.name.clone()))?;
                // Poses in the frames with truth that no annotated person took.
                let by_number: HashMap<u64, usize> =
                    poses.iter().map(|f| (f.number, f.poses.len())).collect();
                let predicted: usize =
                    truth.iter().filter_map(|f| by_number.get(&f.number())).sum();
                let matched = (all.recall_percent / 100.0 * all.people as f64).round() as usize;
                Score {
                    pcp_percent: Some(all.pcp_percent),
                    mm: all.mpjpe_mm,
                    ghosts_per_frame: Some(
                        predicted.saturating_sub(matched) as f64 / all.frames.max(1) as f64,
                    ),
                }
            }
            Scorer::Reference { references, options } => {
                let mut sum = 0.0;
                for (name, trc) in references {
                    sum += compare_trc(name, trc, &poses, options)
                        .map_err(|e| SuiteError::Reference(name.clone(), e))?
                        .median_mm;
                }
                Score {
                    pcp_percent: None,
                    mm: sum / references.len().max(1) as f64,
                    ghosts_per_frame: None,
                }
            }
            Scorer::Synthetic { truth } => {
                let by_number: HashMap<u64, &Frame3d> =
                    poses.iter().map(|f| (f.number, f)).collect();
                let mut score = SyntheticScore::default();
                for (t, people) in truth.iter().enumerate() {
                    let found = by_number.get(&(t as u64)).map_or(&[][..], |f| &f.poses[..]);
                    score.add_frame(people, found);
                }
                Score {
                    pcp_percent: Some(score.pcp_percent()),
                    mm: score.mpjpe_mm(),
                    ghosts_per_frame: Some(score.ghosts_per_frame()),
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::Method;
    use sweeppose_core::test_support::{repo_root, shared};

    /// The triangulation baseline each frame on its own: the loaders and
    /// scorers run without the networks' cost.
    fn baseline() -> Options {
        Options { method: Method::Triangulation, ..Options::default().per_frame() }
    }

    #[test]
    fn the_real_sets_load_and_score_where_the_data_is() {
        if let Some(campus) = shared("campus/actorsGT.mat") {
            let calibration = repo_root().join("tests/data/calibration_campus.json");
            let set = SuiteSet::campus(campus.parent().unwrap(), &calibration, &[0, 2]).unwrap();
            assert_eq!(
                (set.name.as_str(), set.frames(), set.cameras()),
                ("Campus HRNet [0,2]", 222, 2)
            );
            let score = set.score(&baseline(), None).unwrap();
            let pcp = score.pcp_percent.unwrap();
            assert!((50.0..100.0).contains(&pcp) && score.mm > 0.0, "{score:?}");
            assert!(matches!(
                SuiteSet::campus(campus.parent().unwrap(), &calibration, &[0, 3]),
                Err(SuiteError::Camera { camera: 3, cameras: 3 })
            ));
        }
        if let Some(mvor) = shared("mvor/camma_mvor_2018.json") {
            let set = SuiteSet::mvor(mvor.parent().unwrap()).unwrap();
            let score = set.score(&baseline(), None).unwrap();
            // The baseline's figures of `eval mvor` (docs/results.md).
            assert!((score.pcp_percent.unwrap() - 40.0).abs() < 0.1, "{score:?}");
            assert!((score.mm - 146.1).abs() < 0.1, "{score:?}");
            assert!(score.ghosts_per_frame.is_some_and(|g| g >= 0.0));
        }
        if let Some(session) = shared("real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session") {
            let set = SuiteSet::pose2sim_demo(&session).unwrap();
            assert!(!set.has_truth());
            let score = set.score(&baseline(), None).unwrap();
            assert!(score.pcp_percent.is_none() && score.mm > 0.0 && score.mm < 100.0, "{score:?}");
        }
    }
}
