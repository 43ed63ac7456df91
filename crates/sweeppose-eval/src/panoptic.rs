//! CMU Panoptic metrics as the release computes them (PAPER-NOTES §9): AP at
//! 25/50/100/150 mm, MPJPE and recall at 500 mm, over 14 joints (neck = mid
//! of the shoulders, then Unified-13), ground-truth joints with confidence
//! above 0.1 only.
//!
//! Each prediction of a frame is paired with its nearest ground-truth body
//! there ([`score_frame`]); over all frames, predictions sorted by score
//! decide true and false positives per threshold ([`average_precision`]).

use sweeppose_core::pose::Pose3d;
use sweeppose_core::skeleton::coco17_to_panoptic_eval14;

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
        let pose = sweeppose_core::pose::Pose3d {
            keypoints: body
                .joints
                .iter()
                .map(|p| sweeppose_core::pose::Keypoint3d {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    confidence: 1.0,
                })
                .collect(),
            score: 1.0,
            track_id: None,
        };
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
}
