//! The MVOR protocol (a real 3-camera operating room, `sweeppose_io::mvor`):
//! predicted 3D poses scored against the manual upper-body truth, per number
//! of people in the frame.
//!
//! MVOR annotates 10 joints; the method's COCO-17 has 8 of them (shoulders,
//! elbows, wrists, hips: `MvorJoint::coco17_index`), and those 8 are what is
//! scored here. Head and neck are left out rather than made up from other
//! joints, so these figures are not the MVOR paper's 10-joint ones.
//!
//! Each ground-truth person is matched one to one with a predicted pose,
//! nearest first by the mean distance over the joints both have; a match
//! farther than [`MATCH_MM`] is a miss. Per group: recall (matched people),
//! MPJPE (over the matched), and PCP over [`LIMBS`] (a limb is correct when
//! the mean of its two end errors is at most half its true length; a missed
//! person's limbs are all wrong).

use serde::Serialize;
use sweeppose_core::pose::{Frame3d, Keypoint3d};
use sweeppose_io::mvor::{MvorFrame, MvorJoint};

use crate::report::Report;

/// A ground-truth person and a prediction farther apart than this are no
/// match (the Panoptic protocol's recall threshold).
pub const MATCH_MM: f64 = 500.0;

/// The limbs scored: MVOR's limbs whose two ends COCO-17 has.
pub const LIMBS: [(MvorJoint, MvorJoint); 6] = [
    (MvorJoint::LeftShoulder, MvorJoint::LeftElbow),
    (MvorJoint::LeftElbow, MvorJoint::LeftWrist),
    (MvorJoint::RightShoulder, MvorJoint::RightElbow),
    (MvorJoint::RightElbow, MvorJoint::RightWrist),
    (MvorJoint::LeftShoulder, MvorJoint::LeftHip),
    (MvorJoint::RightShoulder, MvorJoint::RightHip),
];

/// The groups frames are scored in, by how many people the truth has.
const GROUPS: [&str; 5] = ["1", "2", "3", "4+", "all"];

/// Sums of one group, turned into a [`MvorRow`] at the end.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    frames: usize,
    people: usize,
    matched: usize,
    error_mm: f64,
    limbs: usize,
    limbs_correct: usize,
}

/// One group's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MvorRow {
    /// People in the frame: "1", "2", "3", "4+" or "all".
    pub people_in_frame: String,
    pub frames: usize,
    pub people: usize,
    /// Over the matched people; NaN (JSON `null`) where none was matched.
    pub mpjpe_mm: f64,
    pub pcp_percent: f64,
    pub recall_percent: f64,
}

/// One method's result on MVOR.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MvorResult {
    pub method: String,
    pub rows: Vec<MvorRow>,
}

/// Every method run, side by side (what `sweeppose eval mvor` prints).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MvorTable {
    /// The detections scored (file name).
    pub detections: String,
    pub results: Vec<MvorResult>,
}

/// Mean distance over the joints both poses have, and how many.
fn distance(truth: &[Keypoint3d], pred: &[Keypoint3d]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (t, p) in truth.iter().zip(pred) {
        if t.confidence > 0.0 && p.confidence > 0.0 {
            sum += joint_error(t, p);
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

fn joint_error(a: &Keypoint3d, b: &Keypoint3d) -> f64 {
    ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt()
}

/// Ground truth index -> matched prediction index, one to one, nearest first.
fn match_people(truth: &[Vec<Keypoint3d>], pred: &[Vec<Keypoint3d>]) -> Vec<Option<usize>> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (g, t) in truth.iter().enumerate() {
        for (p, q) in pred.iter().enumerate() {
            if let Some(d) = distance(t, q).filter(|d| *d <= MATCH_MM) {
                pairs.push((d, g, p));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut of_truth = vec![None; truth.len()];
    let mut taken = vec![false; pred.len()];
    for (_, g, p) in pairs {
        if of_truth[g].is_none() && !taken[p] {
            of_truth[g] = Some(p);
            taken[p] = true;
        }
    }
    of_truth
}

/// Correct limbs of `pred` against `truth` (COCO-17 joints), and limbs scored.
fn pcp(truth: &[Keypoint3d], pred: Option<&[Keypoint3d]>) -> (usize, usize) {
    let (mut correct, mut scored) = (0, 0);
    for (a, b) in LIMBS {
        let (Some(i), Some(j)) = (a.coco17_index(), b.coco17_index()) else { continue };
        let (ta, tb) = (&truth[i], &truth[j]);
        if ta.confidence <= 0.0 || tb.confidence <= 0.0 {
            continue;
        }
        scored += 1;
        if let Some(p) = pred
            && p[i].confidence > 0.0
            && p[j].confidence > 0.0
        {
            let err = 0.5 * (joint_error(ta, &p[i]) + joint_error(tb, &p[j]));
            if err <= 0.5 * joint_error(ta, tb) {
                correct += 1;
            }
        }
    }
    (correct, scored)
}

/// Scores `predicted` (frames numbered as `MvorFrame::number`) against
/// `truth` for `method`; a frame of the truth with no prediction finds nobody.
pub fn score(method: &str, truth: &[MvorFrame], predicted: &[Frame3d]) -> MvorResult {
    let by_number: std::collections::HashMap<u64, &Frame3d> =
        predicted.iter().map(|f| (f.number, f)).collect();
    let mut sums = [Sums::default(); GROUPS.len()];
    for frame in truth {
        let people: Vec<Vec<Keypoint3d>> = frame.people.iter().map(|p| p.to_coco17()).collect();
        let pred: Vec<Vec<Keypoint3d>> = by_number
            .get(&frame.number())
            .map(|f| f.poses.iter().map(|p| p.keypoints.clone()).collect())
            .unwrap_or_default();
        let matches = match_people(&people, &pred);
        let group = people.len().clamp(1, 4) - 1;
        for s in [group, GROUPS.len() - 1] {
            sums[s].frames += 1;
        }
        for (truth, m) in people.iter().zip(&matches) {
            let matched = m.map(|p| pred[p].as_slice());
            let (correct, scored) = pcp(truth, matched);
            for s in [group, GROUPS.len() - 1] {
                let sum = &mut sums[s];
                sum.people += 1;
                sum.limbs += scored;
                sum.limbs_correct += correct;
                if let Some(p) = matched {
                    sum.matched += 1;
                    sum.error_mm += distance(truth, p).unwrap_or(0.0);
                }
            }
        }
    }
    let percent = |a: usize, b: usize| if b == 0 { f64::NAN } else { 100.0 * a as f64 / b as f64 };
    let rows = GROUPS
        .iter()
        .zip(sums)
        .filter(|(_, s)| s.frames > 0)
        .map(|(name, s)| MvorRow {
            people_in_frame: name.to_string(),
            frames: s.frames,
            people: s.people,
            mpjpe_mm: if s.matched == 0 { f64::NAN } else { s.error_mm / s.matched as f64 },
            pcp_percent: percent(s.limbs_correct, s.limbs),
            recall_percent: percent(s.matched, s.people),
        })
        .collect();
    MvorResult { method: method.to_string(), rows }
}

impl Report for MvorTable {
    fn to_markdown(&self) -> String {
        let mut out = format!(
            "MVOR, {} (8 of the 10 joints: COCO-17's; head and neck left out)\n\n\
             | method | people in frame | frames | people | MPJPE (mm) | PCP (%) | recall@{MATCH_MM:.0}mm (%) |\n\
             |---|---|---:|---:|---:|---:|---:|\n",
            self.detections
        );
        for r in &self.results {
            for row in &r.rows {
                let MvorRow { people_in_frame: group, frames, people, .. } = row;
                let (mm, pcp, recall) = (row.mpjpe_mm, row.pcp_percent, row.recall_percent);
                let line =
                    format!("| {group} | {frames} | {people} | {mm:.1} | {pcp:.1} | {recall:.1} |");
                out.push_str(&format!("| {} {line}\n", r.method));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use sweeppose_core::pose::Pose3d;
    use sweeppose_io::mvor::{MvorKeypoint3d, MvorPerson};

    /// A person standing at `x` mm, arms down: the 10 MVOR joints.
    fn person(id: i64, x: f64) -> MvorPerson {
        let at = |dx: f64, z: f64| MvorKeypoint3d {
            position: Point3::new(x + dx, 0.0, z),
            visibility: 2,
        };
        MvorPerson {
            person_id: id,
            joints: [
                at(0.0, 1700.0),
                at(0.0, 1500.0),
                at(-200.0, 1450.0),
                at(200.0, 1450.0),
                at(-120.0, 950.0),
                at(120.0, 950.0),
                at(-220.0, 1150.0),
                at(220.0, 1150.0),
                at(-230.0, 880.0),
                at(230.0, 880.0),
            ],
        }
    }

    fn pose(p: &MvorPerson, shift_mm: f64) -> Pose3d {
        let mut keypoints = p.to_coco17();
        for k in keypoints.iter_mut().filter(|k| k.confidence > 0.0) {
            k.x += shift_mm;
        }
        Pose3d { keypoints, ..Pose3d::default() }
    }

    #[test]
    fn matches_one_to_one_and_scores_each_group() {
        let (a, b) = (person(0, 0.0), person(1, 1500.0));
        let truth = vec![
            MvorFrame { day: 1, frame: 5, people: vec![a.clone()] },
            MvorFrame { day: 1, frame: 9, people: vec![a.clone(), b.clone()] },
        ];
        // Frame 5 exact; frame 9: a 30 mm off, b missed, and a ghost near a
        // that must not take b's place.
        let predicted = vec![
            Frame3d { number: truth[0].number(), poses: vec![pose(&a, 0.0)] },
            Frame3d { number: truth[1].number(), poses: vec![pose(&a, 30.0), pose(&a, 40.0)] },
        ];
        let r = score("test", &truth, &predicted);
        let row = |g: &str| r.rows.iter().find(|x| x.people_in_frame == g).expect(g).clone();
        let one = row("1");
        assert_eq!((one.frames, one.people), (1, 1));
        assert_eq!((one.mpjpe_mm, one.pcp_percent, one.recall_percent), (0.0, 100.0, 100.0));
        let two = row("2");
        assert_eq!((two.frames, two.people), (1, 2));
        assert!((two.mpjpe_mm - 30.0).abs() < 1e-9, "{two:?}");
        assert_eq!((two.pcp_percent, two.recall_percent), (50.0, 50.0), "b's limbs all wrong");
        let all = row("all");
        assert_eq!((all.frames, all.people), (2, 3));
        assert!((all.mpjpe_mm - 15.0).abs() < 1e-9);
        assert!(r.rows.iter().all(|x| x.people_in_frame != "3"), "no empty group");
        // A pose far off is no match at all.
        let far = vec![Frame3d { number: truth[0].number(), poses: vec![pose(&a, 900.0)] }];
        let r = score("far", &truth[..1], &far);
        assert_eq!(r.rows[0].recall_percent, 0.0);
        assert!(r.rows[0].mpjpe_mm.is_nan());
        let table = MvorTable { detections: "x.json".into(), results: vec![r] };
        assert!(table.to_markdown().contains("| far | 1 | 1 | 1 | NaN | 0.0 | 0.0 |"));
    }

    #[test]
    fn a_limb_half_its_length_off_is_still_correct_and_beyond_is_not() {
        let a = person(0, 0.0);
        let truth = a.to_coco17();
        let mut near = truth.clone();
        let mut far = truth.clone();
        // The left forearm (elbow to wrist) is 270 mm: both ends 130 mm off is
        // within half of it, 140 mm is not.
        let (e, w) = (MvorJoint::LeftElbow.coco17_index(), MvorJoint::LeftWrist.coco17_index());
        for j in [e.unwrap(), w.unwrap()] {
            near[j].y += 130.0;
            far[j].y += 140.0;
        }
        assert_eq!(pcp(&truth, Some(&near)), (6, 6));
        // The upper arm shares the elbow: only its one end is off (70 mm mean).
        assert_eq!(pcp(&truth, Some(&far)), (5, 6));
        assert_eq!(pcp(&truth, None), (0, 6));
    }
}
