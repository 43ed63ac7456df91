//! Percentage of Correct Parts (Shelf, Campus), as VoxelPose and the release
//! compute it (PAPER-NOTES §9).
//!
//! Per frame and evaluated actor with ground truth: every predicted COCO-17
//! pose is converted to TUM-14 with the dataset's head rule, the one with the
//! smallest MPJPE to the ground truth is taken, and each of the 10 parts is
//! correct iff the mean of its two end-point errors is at most half the
//! ground-truth part length. A frame without predictions counts every part
//! wrong. Extra (ghost) predictions are never penalised. Lengths in mm.

use sweeppose_core::pose::Pose3d;
use sweeppose_core::skeleton::{HeadRule, TUM14_PCP_PARTS, coco17_to_tum14};

type P3 = [f64; 3];

/// Names of the 10 parts, in [`TUM14_PCP_PARTS`] order.
pub const PART_NAMES: [&str; 10] = [
    "right lower leg",
    "right upper leg",
    "left upper leg",
    "left lower leg",
    "right lower arm",
    "right upper arm",
    "left upper arm",
    "left lower arm",
    "head",
    "torso",
];

/// The paper's table groups: (name, parts).
pub const PART_GROUPS: [(&str, &[usize]); 6] = [
    ("Head", &[8]),
    ("Torso", &[9]),
    ("Upper arms", &[5, 6]),
    ("Lower arms", &[4, 7]),
    ("Upper legs", &[1, 2]),
    ("Lower legs", &[0, 3]),
];

/// Counts of one actor.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ActorScore {
    /// Per part: (correct, total).
    pub parts: [(usize, usize); 10],
    /// Frames with ground truth, and of those, frames whose best MPJPE < 500 mm.
    pub frames: usize,
    pub recalled_500: usize,
    /// Sum of best MPJPEs (frames with a prediction).
    pub mpjpe_sum: f64,
    pub mpjpe_count: usize,
}

impl ActorScore {
    /// PCP over all parts, in [0, 1].
    pub fn pcp(&self) -> f64 {
        let (c, t) = self.parts.iter().fold((0, 0), |(c, t), p| (c + p.0, t + p.1));
        if t == 0 { 0.0 } else { c as f64 / t as f64 }
    }

    /// PCP of a group of parts, in [0, 1].
    pub fn group_pcp(&self, parts: &[usize]) -> f64 {
        let (c, t) =
            parts.iter().fold((0, 0), |(c, t), &p| (c + self.parts[p].0, t + self.parts[p].1));
        if t == 0 { 0.0 } else { c as f64 / t as f64 }
    }
}

fn dist(a: P3, b: P3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn mid(a: P3, b: P3) -> P3 {
    [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0]
}

/// Mean per-joint error over the 14 joints.
pub fn mpjpe14(a: &[P3; 14], b: &[P3; 14]) -> f64 {
    a.iter().zip(b).map(|(p, q)| dist(*p, *q)).sum::<f64>() / 14.0
}

fn end_point(pose: &[P3; 14], joint: Option<usize>) -> P3 {
    match joint {
        Some(j) => pose[j],
        None => mid(pose[2], pose[3]),
    }
}

/// Which of the 10 parts of `pred` are correct against `gt`.
pub fn correct_parts(pred: &[P3; 14], gt: &[P3; 14]) -> [bool; 10] {
    let mut out = [false; 10];
    for (o, &(s, e)) in out.iter_mut().zip(TUM14_PCP_PARTS.iter()) {
        let (gs, ge) = (end_point(gt, s), end_point(gt, Some(e)));
        let (ps, pe) = (end_point(pred, s), end_point(pred, Some(e)));
        *o = (dist(ps, gs) + dist(pe, ge)) / 2.0 <= 0.5 * dist(gs, ge);
    }
    out
}

/// A COCO-17 pose as TUM-14 points (the confidence is not used by PCP).
pub fn to_tum14(pose: &Pose3d, rule: HeadRule) -> [P3; 14] {
    let mut coco = [[0.0; 3]; 17];
    for (c, k) in coco.iter_mut().zip(&pose.keypoints) {
        *c = [k.x, k.y, k.z];
    }
    coco17_to_tum14(&coco, rule)
}

/// Adds one frame of one actor to its score.
pub fn score_frame(score: &mut ActorScore, predictions: &[[P3; 14]], gt: &[P3; 14]) {
    score.frames += 1;
    let best = predictions.iter().map(|p| (mpjpe14(p, gt), p)).min_by(|a, b| a.0.total_cmp(&b.0));
    let correct = match best {
        Some((err, pred)) => {
            if err < 500.0 {
                score.recalled_500 += 1;
            }
            score.mpjpe_sum += err;
            score.mpjpe_count += 1;
            correct_parts(pred, gt)
        }
        None => [false; 10],
    };
    for (part, ok) in score.parts.iter_mut().zip(correct) {
        part.1 += 1;
        if ok {
            part.0 += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A T-shaped ground truth whose parts all have length 100 mm.
    fn gt() -> [P3; 14] {
        let mut g = [[0.0; 3]; 14];
        for (j, p) in g.iter_mut().enumerate() {
            *p = [0.0, 0.0, 100.0 * j as f64];
        }
        g
    }

    #[test]
    fn part_is_correct_at_exactly_half_its_length() {
        let g = gt();
        let mut p = g;
        // Part 0 = joints (0, 1), length 100. Move both ends by 50: mean 50 <= 50.
        p[0][0] += 50.0;
        p[1][0] += 50.0;
        let c = correct_parts(&p, &g);
        assert!(c[0]);
        // Part 1 = (1, 2): errors 50 and 0, mean 25: correct.
        assert!(c[1]);
        // Move joint 0 a little more: mean 50.5 > 50.
        p[0][0] += 1.0;
        assert!(!correct_parts(&p, &g)[0]);
    }

    #[test]
    fn torso_runs_from_the_mid_hip() {
        let g = gt();
        let mut p = g;
        // GT mid-hip (joints 2, 3) is at z 250; joint 12 at 1200; length 950.
        // Shift joint 2 by 800: the mid-hip moves 400, joint 12 not at all:
        // mean 200 <= 475, correct although joint 2 itself is far off.
        p[2][0] += 800.0;
        assert!(correct_parts(&p, &g)[9]);
        p[12][0] += 600.0; // mean (400 + 600) / 2 = 500 > 475
        assert!(!correct_parts(&p, &g)[9]);
    }

    #[test]
    fn frames_without_predictions_count_wrong_and_best_match_is_used() {
        let g = gt();
        let mut s = ActorScore::default();
        score_frame(&mut s, &[], &g);
        assert_eq!(s.pcp(), 0.0);
        let mut far = g;
        for p in far.iter_mut() {
            p[0] += 5000.0;
        }
        score_frame(&mut s, &[far, g], &g);
        assert_eq!(s.frames, 2);
        assert_eq!(s.recalled_500, 1);
        assert!((s.pcp() - 0.5).abs() < 1e-12);
        assert!((s.group_pcp(&[8]) - 0.5).abs() < 1e-12);
    }
}

/// Which benchmark: decides the head rule and the test frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dataset {
    Shelf,
    Campus,
}

impl Dataset {
    pub fn head_rule(&self) -> HeadRule {
        match self {
            Dataset::Shelf => HeadRule::Shelf,
            Dataset::Campus => HeadRule::Campus,
        }
    }

    /// The protocol's test frames (0-based, inclusive ranges).
    pub fn test_frames(&self) -> &'static [(u64, u64)] {
        match self {
            Dataset::Shelf => &super::benchmark::SHELF_TEST_FRAMES,
            Dataset::Campus => &super::benchmark::CAMPUS_TEST_FRAMES,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Dataset::Shelf => "Shelf",
            Dataset::Campus => "Campus",
        }
    }
}

impl std::str::FromStr for Dataset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "shelf" => Ok(Dataset::Shelf),
            "campus" => Ok(Dataset::Campus),
            _ => Err(format!("unknown dataset '{s}' (shelf or campus)")),
        }
    }
}

/// PCP of the evaluated actors over a set of frames.
#[derive(Debug, Clone, PartialEq)]
pub struct PcpReport {
    pub dataset: Dataset,
    pub actors: Vec<ActorScore>,
    /// Frames evaluated (with or without ground truth).
    pub frames: usize,
    /// Evaluated frames for which the predictions had no line.
    pub frames_without_predictions: usize,
}

impl PcpReport {
    /// Mean PCP over actors, in [0, 1] (the paper's "Avg").
    pub fn average(&self) -> f64 {
        if self.actors.is_empty() {
            return 0.0;
        }
        self.actors.iter().map(ActorScore::pcp).sum::<f64>() / self.actors.len() as f64
    }

    /// Recall at 500 mm over all (actor, frame) pairs with ground truth.
    pub fn recall_500(&self) -> f64 {
        let (r, n) =
            self.actors.iter().fold((0, 0), |(r, n), a| (r + a.recalled_500, n + a.frames));
        if n == 0 { 0.0 } else { r as f64 / n as f64 }
    }

    /// The paper's table as Markdown: per actor and average, by part group.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let actors = self.actors.len();
        s.push_str("| | ");
        for a in 0..actors {
            s.push_str(&format!("Actor {} | ", a + 1));
        }
        s.push_str("Average |\n|---|");
        s.push_str(&"---|".repeat(actors + 1));
        s.push('\n');
        for (name, parts) in PART_GROUPS {
            s.push_str(&format!("| {name} | "));
            let vals: Vec<f64> = self.actors.iter().map(|a| a.group_pcp(parts) * 100.0).collect();
            for v in &vals {
                s.push_str(&format!("{v:.1} | "));
            }
            s.push_str(&format!("{:.1} |\n", vals.iter().sum::<f64>() / actors.max(1) as f64));
        }
        s.push_str("| **Total PCP** | ");
        for a in &self.actors {
            s.push_str(&format!("**{:.1}** | ", a.pcp() * 100.0));
        }
        s.push_str(&format!("**{:.1}** |\n", self.average() * 100.0));
        s.push_str(&format!(
            "\nRecall@500mm {:.1} %; mean best MPJPE {:.1} mm; {} frames, {} with ground truth poses.\n",
            self.recall_500() * 100.0,
            {
                let (sum, n) = self.actors.iter().fold((0.0, 0), |(s, n), a| (s + a.mpjpe_sum, n + a.mpjpe_count));
                if n == 0 { 0.0 } else { sum / n as f64 }
            },
            self.frames,
            self.actors.iter().map(|a| a.frames).sum::<usize>(),
        ));
        s
    }
}

/// Scores predicted frames against ground truth over `frames` (0-based,
/// inclusive ranges), evaluating the first `actors` actors.
pub fn evaluate(
    dataset: Dataset,
    gt: &super::benchmark::ActorsGroundTruth,
    predictions: &[sweeppose_core::pose::Frame3d],
    frames: &[(u64, u64)],
    actors: usize,
) -> PcpReport {
    let by_number: std::collections::HashMap<u64, &sweeppose_core::pose::Frame3d> =
        predictions.iter().map(|f| (f.number, f)).collect();
    let rule = dataset.head_rule();
    let mut scores = vec![ActorScore::default(); actors.min(gt.actors.len())];
    let (mut count, mut missing) = (0, 0);
    for f in frames.iter().flat_map(|&(a, b)| a..=b) {
        count += 1;
        let preds: Vec<[P3; 14]> = match by_number.get(&f) {
            Some(frame) => frame.poses.iter().map(|p| to_tum14(p, rule)).collect(),
            None => {
                missing += 1;
                Vec::new()
            }
        };
        for (a, score) in scores.iter_mut().enumerate() {
            if let Some(Some(g)) = gt.actors[a].get(f as usize) {
                score_frame(score, &preds, g);
            }
        }
    }
    PcpReport { dataset, actors: scores, frames: count, frames_without_predictions: missing }
}
