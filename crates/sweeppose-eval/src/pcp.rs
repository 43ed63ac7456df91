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

// The benchmark's own, named here where PCP is scored by it.
pub use crate::benchmark::Dataset;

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

    /// The paper's table as Markdown: per actor and average, by part group
    /// (see [`PcpTable::table_markdown`]).
    pub fn to_markdown(&self) -> String {
        PcpTable::from(self).table_markdown()
    }
}

/// One column of the paper's table (an actor, or the average): PCP per
/// part group of [`PART_GROUPS`] and over all parts, percent.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PcpColumn {
    /// `Actor 1`, ..., or `Average`.
    pub name: String,
    pub groups: Vec<GroupPcp>,
    pub total_percent: f64,
}

/// PCP of one part group, percent.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GroupPcp {
    pub group: &'static str,
    pub percent: f64,
}

/// The result of `eval pcp`: the paper's table of a [`PcpReport`] as data.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PcpTable {
    /// `Shelf` or `Campus`.
    pub dataset: &'static str,
    pub actors: Vec<PcpColumn>,
    /// Each group's mean over actors; the total is the paper's "Avg" (the
    /// mean of the actors' totals).
    pub average: PcpColumn,
    /// Over all (actor, frame) pairs with ground truth.
    pub recall_500_percent: f64,
    /// Mean over those pairs with a prediction of the best MPJPE (TUM-14), mm.
    pub mean_best_mpjpe_mm: f64,
    /// Frames evaluated (with or without ground truth).
    pub frames: usize,
    /// (Actor, frame) pairs with ground truth.
    pub actor_frames: usize,
    /// Evaluated frames for which the predictions had no line.
    pub frames_without_predictions: usize,
}

impl From<&PcpReport> for PcpTable {
    fn from(r: &PcpReport) -> Self {
        let actors = r.actors.len();
        let columns: Vec<PcpColumn> = r
            .actors
            .iter()
            .enumerate()
            .map(|(i, a)| PcpColumn {
                name: format!("Actor {}", i + 1),
                groups: PART_GROUPS
                    .iter()
                    .map(|&(group, parts)| GroupPcp { group, percent: a.group_pcp(parts) * 100.0 })
                    .collect(),
                total_percent: a.pcp() * 100.0,
            })
            .collect();
        let average = PcpColumn {
            name: "Average".into(),
            groups: PART_GROUPS
                .iter()
                .enumerate()
                .map(|(g, &(group, _))| GroupPcp {
                    group,
                    percent: columns.iter().map(|c| c.groups[g].percent).sum::<f64>()
                        / actors.max(1) as f64,
                })
                .collect(),
            total_percent: r.average() * 100.0,
        };
        let (sum, n) =
            r.actors.iter().fold((0.0, 0), |(s, n), a| (s + a.mpjpe_sum, n + a.mpjpe_count));
        PcpTable {
            dataset: r.dataset.name(),
            actors: columns,
            average,
            recall_500_percent: r.recall_500() * 100.0,
            mean_best_mpjpe_mm: if n == 0 { 0.0 } else { sum / n as f64 },
            frames: r.frames,
            actor_frames: r.actors.iter().map(|a| a.frames).sum(),
            frames_without_predictions: r.frames_without_predictions,
        }
    }
}

impl PcpTable {
    /// The paper's table as Markdown, then a line with recall, MPJPE and
    /// frame counts.
    pub fn table_markdown(&self) -> String {
        let mut s = String::new();
        s.push_str("| | ");
        for a in &self.actors {
            s.push_str(&format!("{} | ", a.name));
        }
        s.push_str("Average |\n|---|");
        s.push_str(&"---|".repeat(self.actors.len() + 1));
        s.push('\n');
        for (g, (name, _)) in PART_GROUPS.iter().enumerate() {
            s.push_str(&format!("| {name} | "));
            for a in &self.actors {
                s.push_str(&format!("{:.1} | ", a.groups[g].percent));
            }
            s.push_str(&format!("{:.1} |\n", self.average.groups[g].percent));
        }
        s.push_str("| **Total PCP** | ");
        for a in &self.actors {
            s.push_str(&format!("**{:.1}** | ", a.total_percent));
        }
        s.push_str(&format!("**{:.1}** |\n", self.average.total_percent));
        s.push_str(&format!(
            "\nRecall@500mm {:.1} %; mean best MPJPE {:.1} mm; {} frames, {} with ground truth poses.\n",
            self.recall_500_percent, self.mean_best_mpjpe_mm, self.frames, self.actor_frames,
        ));
        s
    }
}

impl crate::report::Report for PcpTable {
    /// A title line, then [`PcpTable::table_markdown`].
    fn to_markdown(&self) -> String {
        format!("{} PCP (%)\n\n{}", self.dataset, self.table_markdown())
    }
}

/// The result of `eval campus` and `eval shelf`: a method run on the
/// benchmark's detections, and its PCP.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchmarkResult {
    pub method: String,
    /// Frames run (those of the evaluated frames with detections).
    pub frames_run: usize,
    pub frames_per_second: f64,
    pub pcp: PcpTable,
}

impl crate::report::Report for BenchmarkResult {
    fn to_markdown(&self) -> String {
        format!(
            "{} PCP (%), {} ({:.0} frames/s)\n\n{}",
            self.pcp.dataset,
            self.method,
            self.frames_per_second,
            self.pcp.table_markdown()
        )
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

#[cfg(test)]
mod table_tests {
    use super::*;
    use crate::report::Report;

    /// Two actors: the first with every part right in 2 frames, the second
    /// with the head right in 1 of 2 and nothing else.
    fn report() -> PcpReport {
        let mut a =
            ActorScore { parts: [(2, 2); 10], frames: 2, recalled_500: 2, ..Default::default() };
        a.mpjpe_sum = 40.0;
        a.mpjpe_count = 2;
        let mut b =
            ActorScore { parts: [(0, 2); 10], frames: 2, recalled_500: 1, ..Default::default() };
        b.parts[8] = (1, 2);
        b.mpjpe_sum = 600.0;
        b.mpjpe_count = 1;
        PcpReport {
            dataset: Dataset::Shelf,
            actors: vec![a, b],
            frames: 3,
            frames_without_predictions: 1,
        }
    }

    #[test]
    fn the_table_holds_the_papers_columns() {
        let t = PcpTable::from(&report());
        assert_eq!(t.actors[1].groups[0], GroupPcp { group: "Head", percent: 50.0 });
        assert_eq!(t.average.groups[0].percent, 75.0);
        assert_eq!((t.actors[0].total_percent, t.actors[1].total_percent), (100.0, 5.0));
        assert_eq!(t.average.total_percent, 52.5);
        assert_eq!((t.recall_500_percent, t.mean_best_mpjpe_mm), (75.0, 640.0 / 3.0));
        assert_eq!((t.frames, t.actor_frames, t.frames_without_predictions), (3, 4, 1));
        let json = serde_json::to_value(&t).expect("json");
        assert_eq!(json["dataset"], "Shelf");
        assert_eq!(json["average"]["groups"][1]["group"], "Torso");
    }

    #[test]
    fn the_markdown_is_the_papers_table() {
        let md = report().to_markdown();
        let expected = "| | Actor 1 | Actor 2 | Average |\n|---|---|---|---|\n\
            | Head | 100.0 | 50.0 | 75.0 |\n\
            | Torso | 100.0 | 0.0 | 50.0 |\n\
            | Upper arms | 100.0 | 0.0 | 50.0 |\n\
            | Lower arms | 100.0 | 0.0 | 50.0 |\n\
            | Upper legs | 100.0 | 0.0 | 50.0 |\n\
            | Lower legs | 100.0 | 0.0 | 50.0 |\n\
            | **Total PCP** | **100.0** | **5.0** | **52.5** |\n\
            \nRecall@500mm 75.0 %; mean best MPJPE 213.3 mm; 3 frames, 4 with ground truth poses.\n";
        assert_eq!(md, expected);
        let t = PcpTable::from(&report());
        assert_eq!(t.to_markdown(), format!("Shelf PCP (%)\n\n{expected}"));
        let b = BenchmarkResult {
            method: "learning-free".into(),
            frames_run: 3,
            frames_per_second: 12.4,
            pcp: t,
        };
        assert!(
            b.to_markdown()
                .starts_with("Shelf PCP (%), learning-free (12 frames/s)\n\n| | Actor 1")
        );
    }
}
