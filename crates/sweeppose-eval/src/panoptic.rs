//! CMU Panoptic metrics as the release computes them (PAPER-NOTES §9): AP at
//! 25/50/100/150 mm, MPJPE and recall at 500 mm, over 14 joints (neck = mid
//! of the shoulders, then Unified-13), ground-truth joints with confidence
//! above 0.1 only.
//!
//! Each prediction of a frame is paired with its nearest ground-truth body
//! there ([`score_frame`]); over all frames, predictions sorted by score
//! decide true and false positives per threshold ([`average_precision`]).
//!
//! The protocol of `eval panoptic`: a sequence folder as downloaded
//! ([`read_sequence_folder`]), its ground truth projected into the chosen HD
//! cameras plus noise standing in for detections ([`test_frames`]; there
//! are no shipped Panoptic detections), scored as above ([`score_sequence`])
//! into a [`PanopticResult`].

use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use sweeppose_core::pose::{Frame, Frame3d, Keypoint2d, Pose3d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::coco17_to_panoptic_eval14;
use sweeppose_core::synth::scene::{SceneConfig, observe_scene};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::mocap::panoptic::read_sequence;

type P3 = [f64; 3];

/// A ground-truth body: its 14 evaluation joints, `None` where the joint's
/// confidence is at most 0.1.
pub type GroundTruthBody = [Option<P3>; 14];

/// The evaluation joints of a body as the Panoptic reader gives it
/// (COCO-17, mm, z up, with validity): the neck is the mid of the shoulders
/// when both are valid, the rest are its Unified-13 joints.
pub fn ground_truth_body(body: &sweeppose_io::mocap::panoptic::Body) -> GroundTruthBody {
    use sweeppose_core::skeleton::{UNIFIED13_FROM_COCO17, coco};
    let at = |i: usize| {
        let p = &body.joints[i];
        body.valid[i].then_some([p.x, p.y, p.z])
    };
    let mut out = [None; 14];
    if let (Some(l), Some(r)) = (at(coco::LEFT_SHOULDER), at(coco::RIGHT_SHOULDER)) {
        out[0] = Some([(l[0] + r[0]) / 2.0, (l[1] + r[1]) / 2.0, (l[2] + r[2]) / 2.0]);
    }
    for (o, &i) in out[1..].iter_mut().zip(UNIFIED13_FROM_COCO17.iter()) {
        *o = at(i);
    }
    out
}

/// AP at the four thresholds, MPJPE and recall of a whole sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanopticReport {
    /// AP at 25, 50, 100 and 150 mm.
    pub ap: [f64; 4],
    pub mpjpe_mm: f64,
    pub recall_500: f64,
    pub bodies: usize,
}

/// The thresholds of [`PanopticReport::ap`], mm.
pub const AP_THRESHOLDS_MM: [f64; 4] = [25.0, 50.0, 100.0, 150.0];

/// Scores every frame's predictions against its bodies.
pub fn evaluate(frames: &[(Vec<Pose3d>, Vec<GroundTruthBody>)]) -> PanopticReport {
    let mut scored = Vec::new();
    let mut first = 0;
    for (predictions, bodies) in frames {
        scored.extend(score_frame(predictions, bodies, first));
        first += bodies.len();
    }
    let (mpjpe_mm, recall_500) = mpjpe_and_recall(&scored, first);
    PanopticReport {
        ap: AP_THRESHOLDS_MM.map(|t| average_precision(&scored, first, t)),
        mpjpe_mm,
        recall_500,
        bodies: first,
    }
}

/// One prediction, paired with the nearest ground truth of its frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scored {
    /// Index of the nearest body among all frames' bodies (unique per body).
    pub gt: usize,
    pub mpjpe_mm: f64,
    pub score: f64,
}

/// Pairs each prediction of one frame with its nearest body; `first_gt` is
/// the index of this frame's first body among all bodies. Frames without
/// ground truth pair nothing.
pub fn score_frame(
    predictions: &[Pose3d],
    bodies: &[GroundTruthBody],
    first_gt: usize,
) -> Vec<Scored> {
    let mut out = Vec::with_capacity(predictions.len());
    for p in predictions.iter().filter(|p| p.keypoints.len() == 17) {
        let mut coco = [[0.0; 3]; 17];
        for (c, k) in coco.iter_mut().zip(&p.keypoints) {
            *c = [k.x, k.y, k.z];
        }
        let pred = coco17_to_panoptic_eval14(&coco);
        let best = bodies
            .iter()
            .enumerate()
            .filter_map(|(b, body)| {
                let e: Vec<f64> = body
                    .iter()
                    .zip(&pred)
                    .filter_map(|(g, q)| {
                        g.map(|g| {
                            ((g[0] - q[0]).powi(2) + (g[1] - q[1]).powi(2) + (g[2] - q[2]).powi(2))
                                .sqrt()
                        })
                    })
                    .collect();
                (!e.is_empty()).then(|| (b, e.iter().sum::<f64>() / e.len() as f64))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((b, mpjpe_mm)) = best {
            out.push(Scored { gt: first_gt + b, mpjpe_mm, score: p.score });
        }
    }
    out
}

fn by_score(scored: &[Scored]) -> Vec<Scored> {
    let mut s = scored.to_vec();
    // Stable: equal scores keep their frame order, as the release's sort does.
    s.sort_by(|a, b| b.score.total_cmp(&a.score));
    s
}

/// Average precision at `threshold_mm` over `gt_count` bodies: true positive
/// when within the threshold (inclusive) of a body not yet taken; precision
/// made monotone from the end; area summed where recall changes.
pub fn average_precision(scored: &[Scored], gt_count: usize, threshold_mm: f64) -> f64 {
    let sorted = by_score(scored);
    let mut taken = std::collections::HashSet::new();
    let (mut tp, mut fp) = (0.0f64, 0.0f64);
    let mut recall = vec![0.0];
    let mut precision = vec![0.0];
    for s in &sorted {
        if s.mpjpe_mm <= threshold_mm && taken.insert(s.gt) {
            tp += 1.0;
        } else {
            fp += 1.0;
        }
        recall.push(tp / (gt_count as f64 + 1e-8));
        precision.push(tp / (tp + fp));
    }
    recall.push(1.0);
    precision.push(0.0);
    for i in (0..precision.len() - 1).rev() {
        precision[i] = precision[i].max(precision[i + 1]);
    }
    (1..recall.len())
        .filter(|&i| recall[i] != recall[i - 1])
        .map(|i| (recall[i] - recall[i - 1]) * precision[i])
        .sum()
}

/// MPJPE (mean over bodies of the highest-scored prediction within 500 mm)
/// and the share of bodies that have one.
pub fn mpjpe_and_recall(scored: &[Scored], gt_count: usize) -> (f64, f64) {
    let mut seen = std::collections::HashSet::new();
    let mut errors = Vec::new();
    for s in by_score(scored) {
        if s.mpjpe_mm < 500.0 && seen.insert(s.gt) {
            errors.push(s.mpjpe_mm);
        }
    }
    let mpjpe =
        if errors.is_empty() { f64::NAN } else { errors.iter().sum::<f64>() / errors.len() as f64 };
    (mpjpe, if gt_count == 0 { 0.0 } else { errors.len() as f64 / gt_count as f64 })
}

/// A sequence folder as downloaded: its rig (`calibration_<seq>.json`) and
/// its ground truth (`hdPose3d_stage1_coco19/`).
#[derive(Debug, Clone, PartialEq)]
pub struct PanopticSequence {
    /// The folder's name (the sequence, e.g. `160906_band1`).
    pub name: String,
    pub rig: Rig,
    pub frames: Vec<sweeppose_io::mocap::panoptic::Frame>,
}

/// Why a sequence folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PanopticError {
    #[error("reading {}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{} holds no calibration_<seq>.json", .0.display())]
    NoCalibration(PathBuf),
    #[error("no ground-truth frames in {} (for the frames asked)", .0.display())]
    NoFrames(PathBuf),
    #[error(transparent)]
    Read(#[from] sweeppose_io::ReadError),
}

/// Reads the sequence in `dir`, keeping the ground-truth frames whose
/// number is in `frames` (all without it).
pub fn read_sequence_folder(
    dir: &Path,
    calibration: &CalibrationOptions,
    frames: Option<&RangeInclusive<u64>>,
) -> Result<PanopticSequence, PanopticError> {
    let io = |source| PanopticError::Io { path: dir.to_path_buf(), source };
    let mut found = None;
    for entry in std::fs::read_dir(dir).map_err(io)?.flatten() {
        let path = entry.path();
        let is_calibration = path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with("calibration_") && n.ends_with(".json"));
        if is_calibration {
            found = Some(path);
            break;
        }
    }
    let path = found.ok_or_else(|| PanopticError::NoCalibration(dir.to_path_buf()))?;
    let rig = read_calibration(&path, calibration)?.rig;
    let mut gt = read_sequence(&dir.join("hdPose3d_stage1_coco19"))?;
    if let Some(r) = frames {
        gt.retain(|f| r.contains(&f.frame));
    }
    if gt.is_empty() {
        return Err(PanopticError::NoFrames(dir.to_path_buf()));
    }
    let name = dir.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    Ok(PanopticSequence { name, rig, frames: gt })
}

/// The detections of the test: each frame's ground truth projected into the
/// rig's cameras and seen as `scene` says (noise, detector failures), seeded
/// by `seed`; a joint the ground truth does not have is not detected either.
pub fn test_frames(
    rig: &Rig,
    gt: &[sweeppose_io::mocap::panoptic::Frame],
    scene: &SceneConfig,
    seed: u64,
) -> Vec<Frame> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    gt.iter()
        .map(|f| {
            let people: Vec<_> = f.bodies.iter().map(|b| b.joints).collect();
            let mut s = observe_scene(rig, &people, scene, f.frame, &mut rng);
            for (view, who) in s.frame.views.iter_mut().zip(&s.who) {
                for (pose, w) in view.iter_mut().zip(who) {
                    let Some(&p) = w.as_ref() else { continue };
                    for (k, valid) in pose.keypoints.iter_mut().zip(&f.bodies[p].valid) {
                        if !valid {
                            *k = Keypoint2d::MISSING;
                        }
                    }
                }
            }
            s.frame
        })
        .collect()
}

/// Scores each frame's estimate (in the order of `gt`) against its bodies.
pub fn score_sequence(
    estimates: &[Frame3d],
    gt: &[sweeppose_io::mocap::panoptic::Frame],
) -> PanopticReport {
    let scored: Vec<_> = estimates
        .iter()
        .zip(gt)
        .map(|(e, f)| (e.poses.clone(), f.bodies.iter().map(ground_truth_body).collect()))
        .collect();
    evaluate(&scored)
}

/// AP at one threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ApAt {
    pub threshold_mm: f64,
    pub percent: f64,
}

/// The result of `eval panoptic`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PanopticResult {
    pub sequence: String,
    pub cameras: Vec<String>,
    pub method: String,
    pub frames: usize,
    /// Ground-truth bodies over all frames.
    pub bodies: usize,
    /// At each of [`AP_THRESHOLDS_MM`].
    pub ap: Vec<ApAt>,
    /// NaN (JSON `null`) when no body was found.
    pub mpjpe_mm: f64,
    pub recall_500_percent: f64,
    pub frames_per_second: f64,
}

impl PanopticResult {
    /// The result of `report` for `method` on `sequence` (whose frames took
    /// `seconds`).
    pub fn new(
        sequence: &PanopticSequence,
        method: String,
        report: &PanopticReport,
        seconds: f64,
    ) -> Self {
        let frames = sequence.frames.len();
        PanopticResult {
            sequence: sequence.name.clone(),
            cameras: sequence.rig.names().iter().map(|n| n.to_string()).collect(),
            method,
            frames,
            bodies: report.bodies,
            ap: AP_THRESHOLDS_MM
                .iter()
                .zip(report.ap)
                .map(|(&threshold_mm, v)| ApAt { threshold_mm, percent: 100.0 * v })
                .collect(),
            mpjpe_mm: report.mpjpe_mm,
            recall_500_percent: 100.0 * report.recall_500,
            frames_per_second: frames as f64 / seconds.max(1e-9),
        }
    }
}

impl crate::report::Report for PanopticResult {
    fn to_markdown(&self) -> String {
        let header: Vec<String> =
            self.ap.iter().map(|a| format!("AP{:.0}", a.threshold_mm)).collect();
        let mut s = format!(
            "| sequence | cameras | method | frames | bodies | {} | MPJPE (mm) | recall@500 | frames/s |\n",
            header.join(" | ")
        );
        s.push_str("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} % | {:.1} |\n",
            self.sequence,
            self.cameras.join(","),
            self.method,
            self.frames,
            self.bodies,
            self.ap.iter().map(|a| format!("{:.1}", a.percent)).collect::<Vec<_>>().join(" | "),
            // No body found: no MPJPE, said as a dash rather than NaN.
            if self.mpjpe_mm.is_finite() {
                format!("{:.1}", self.mpjpe_mm)
            } else {
                "-".to_string()
            },
            self.recall_500_percent,
            self.frames_per_second
        ));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_body_becomes_its_evaluation_joints_with_validity() {
        use sweeppose_core::skeleton::coco;
        use sweeppose_io::mocap::panoptic::Body;
        let mut body = Body {
            id: 0,
            joints: std::array::from_fn(|i| nalgebra::Point3::new(i as f64, 0.0, 10.0)),
            valid: [true; 17],
        };
        let gt = ground_truth_body(&body);
        let (l, r) = (coco::LEFT_SHOULDER as f64, coco::RIGHT_SHOULDER as f64);
        assert_eq!(gt[0], Some([(l + r) / 2.0, 0.0, 10.0]));
        assert_eq!(gt[1], Some([0.0, 0.0, 10.0]), "Unified-13 starts at the nose");
        body.valid[coco::LEFT_SHOULDER] = false;
        let gt = ground_truth_body(&body);
        assert_eq!(gt[0], None, "no neck without both shoulders");
        assert_eq!(gt[2], None, "the left shoulder itself");
        // A perfect prediction scores AP 1 at every threshold.
        let pose = sweeppose_core::pose::Pose3d::certain(&body.joints, None);
        let report = evaluate(&[(vec![pose], vec![gt])]);
        assert!(report.ap.iter().all(|ap| (ap - 1.0).abs() < 1e-6), "{:?}", report.ap);
        assert_eq!((report.mpjpe_mm, report.recall_500, report.bodies), (0.0, 1.0, 1));
    }

    fn s(gt: usize, mpjpe_mm: f64, score: f64) -> Scored {
        Scored { gt, mpjpe_mm, score }
    }

    #[test]
    fn ap_by_hand() {
        // Two bodies. By score: hit body 0 (20 mm), duplicate of body 0, miss (80 mm on body 1).
        let scored = [s(0, 20.0, 0.9), s(0, 22.0, 0.8), s(1, 80.0, 0.7)];
        // At 25 mm: TP, FP, FP -> recall 0.5 at precision 1: AP 0.5.
        assert!((average_precision(&scored, 2, 25.0) - 0.5).abs() < 1e-6);
        // At 100 mm: TP, FP, TP -> precision (1, 0.5, 2/3), made monotone (1, 2/3, 2/3):
        // 0.5·1 + 0.5·2/3.
        assert!((average_precision(&scored, 2, 100.0) - (0.5 + 1.0 / 3.0)).abs() < 1e-6);
        // Inclusive threshold.
        assert!((average_precision(&[s(0, 25.0, 1.0)], 1, 25.0) - 1.0).abs() < 1e-6);
        let (mpjpe, recall) = mpjpe_and_recall(&scored, 2);
        assert!((mpjpe - 50.0).abs() < 1e-9 && (recall - 1.0).abs() < 1e-12);
        assert_eq!(average_precision(&[], 2, 50.0), 0.0);
    }

    #[test]
    fn predictions_pair_with_the_nearest_body_on_confident_joints() {
        use sweeppose_core::pose::Keypoint3d;
        let pose = |dx: f64| Pose3d {
            keypoints: (0..17)
                .map(|j| Keypoint3d { x: dx + j as f64 * 10.0, y: 0.0, z: 1000.0, confidence: 1.0 })
                .collect(),
            score: 0.5,
            track_id: None,
        };
        let mut coco = [[0.0; 3]; 17];
        for (j, c) in coco.iter_mut().enumerate() {
            *c = [j as f64 * 10.0, 0.0, 1000.0];
        }
        let truth = coco17_to_panoptic_eval14(&coco);
        let mut near: GroundTruthBody = truth.map(Some);
        near[3] = None; // an unconfident joint is not counted
        let far: GroundTruthBody = truth.map(|p| Some([p[0] + 3000.0, p[1], p[2]]));
        let out = score_frame(&[pose(30.0)], &[far, near], 10);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].gt, 11);
        assert!((out[0].mpjpe_mm - 30.0).abs() < 1e-9);
        assert!(score_frame(&[pose(0.0)], &[], 0).is_empty());
    }

    /// A panoptic frame of the shelf test people, joint 0 of body 1 invalid.
    fn shelf_sequence() -> (Rig, Vec<sweeppose_io::mocap::panoptic::Frame>) {
        use sweeppose_core::test_support::{shelf_people, shelf_rig};
        use sweeppose_io::mocap::panoptic::{Body, Frame as GtFrame};
        let bodies: Vec<Body> = shelf_people()
            .into_iter()
            .enumerate()
            .map(|(i, joints)| {
                let mut valid = [true; 17];
                valid[0] = i != 1;
                Body { id: i as i64, joints, valid }
            })
            .collect();
        let frames = [7, 8].map(|frame| GtFrame { frame, bodies: bodies.clone() }).to_vec();
        (shelf_rig(), frames)
    }

    #[test]
    fn test_frames_see_the_truth_and_hide_its_missing_joints() {
        let (rig, gt) = shelf_sequence();
        let scene = crate::synthetic::observation(1.0, false);
        let frames = test_frames(&rig, &gt, &scene, 3);
        assert_eq!(frames, test_frames(&rig, &gt, &scene, 3), "seeded");
        assert_eq!(frames.iter().map(|f| f.number).collect::<Vec<_>>(), [7, 8]);
        let seen = frames[0].views.iter().flatten().count();
        assert!(seen >= 2 * 3, "each person in at least two views: {seen}");
        // Body 1's nose is missing wherever it is seen; the others' never.
        let noses: Vec<bool> =
            frames[0].views.iter().flatten().map(|p| p.keypoints[0].is_present()).collect();
        assert!(noses.iter().any(|n| !n) && noses.iter().any(|n| *n), "{noses:?}");
    }

    #[test]
    fn a_perfect_estimate_scores_full_marks_in_the_result() {
        use crate::report::Report;
        use sweeppose_core::pose::Keypoint3d;
        let (rig, gt) = shelf_sequence();
        let estimates: Vec<Frame3d> = gt
            .iter()
            .map(|f| Frame3d {
                number: f.frame,
                poses: f
                    .bodies
                    .iter()
                    .map(|b| Pose3d {
                        keypoints: b
                            .joints
                            .iter()
                            .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 })
                            .collect(),
                        score: 1.0,
                        track_id: None,
                    })
                    .collect(),
            })
            .collect();
        let report = score_sequence(&estimates, &gt);
        assert_eq!(report.bodies, 6);
        let seq = PanopticSequence { name: "seq".into(), rig, frames: gt };
        let r = PanopticResult::new(&seq, "m".into(), &report, 0.5);
        assert_eq!(r.cameras, ["0", "1", "2", "3", "4"]);
        assert_eq!((r.frames, r.frames_per_second, r.recall_500_percent), (2, 4.0, 100.0));
        assert!(r.ap.iter().all(|a| (a.percent - 100.0).abs() < 1e-4), "{:?}", r.ap);
        let md = r.to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(
            lines[0],
            "| sequence | cameras | method | frames | bodies | AP25 | AP50 | AP100 | AP150 | MPJPE (mm) | recall@500 | frames/s |"
        );
        assert_eq!(
            lines[2],
            "| seq | 0,1,2,3,4 | m | 2 | 6 | 100.0 | 100.0 | 100.0 | 100.0 | 0.0 | 100.0 % | 4.0 |"
        );
    }

    #[test]
    fn a_folder_without_a_calibration_is_refused() {
        let dir = tempfile::tempdir().expect("tmp");
        let err = read_sequence_folder(dir.path(), &CalibrationOptions::default(), None);
        assert!(matches!(err, Err(PanopticError::NoCalibration(_))), "{err:?}");
        let err = read_sequence_folder(&dir.path().join("absent"), &Default::default(), None);
        assert!(matches!(err, Err(PanopticError::Io { .. })), "{err:?}");
    }
}
