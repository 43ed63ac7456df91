//! Joint sets, their conversion to COCO-17, limb lists and the head heuristics.
//!
//! This module is the one home of every joint order in the crate. COCO-17 is
//! the networks' joint set: detections of other detectors are converted to it
//! when read ([`Skeleton::to_coco17`]). The TUM 14-joint set (Shelf, Campus)
//! and Panoptic's sets serve evaluation; converting COCO-17 to them needs the
//! head heuristics of the benchmark protocols ([`coco17_to_tum14`]).
//!
//! BODY_25 and BODY_25B both have 25 joints in different orders, so a wrong
//! guess silently swaps limbs: [`Skeleton::infer_from_joint_count`] refuses to
//! choose between them and the user must say which.

use std::fmt;
use std::str::FromStr;

/// A 2D/3D joint set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Skeleton {
    /// COCO-17 (MMPose, HRNet, the networks).
    Coco17,
    /// OpenPose's 18-joint COCO model (with a neck at 1).
    OpenPoseCoco18,
    /// OpenPose BODY_25 (neck 1, mid-hip 8, feet 19..24).
    Body25,
    /// OpenPose BODY_25B (COCO-17 first, then neck 17, head 18, feet).
    Body25B,
    /// Halpe-26 (AlphaPose; COCO-17 first, then head, neck, hip, feet).
    Halpe26,
    /// TUM Shelf/Campus 14 joints (ground truth and PCP).
    Tum14,
    /// CMU Panoptic joints19, first 15 (ground truth).
    Panoptic15,
    /// The release's 13 joints shared by COCO and Panoptic.
    Unified13,
}

/// Every joint set, for listing in help texts and errors.
pub const ALL_SKELETONS: [Skeleton; 8] = [
    Skeleton::Coco17,
    Skeleton::OpenPoseCoco18,
    Skeleton::Body25,
    Skeleton::Body25B,
    Skeleton::Halpe26,
    Skeleton::Tum14,
    Skeleton::Panoptic15,
    Skeleton::Unified13,
];

pub const COCO17_NAMES: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// The COCO-17 joint a marker name stands for, in sweeppose's names
/// (`left_shoulder`) or OpenPose's and Pose2Sim's (`LShoulder`, `Nose`).
pub fn coco17_index_of_marker(name: &str) -> Option<usize> {
    let name = name.trim();
    let mut snake = String::with_capacity(name.len() + 8);
    let rest = if let Some(r) = name.strip_prefix('L').filter(|r| r.starts_with(char::is_uppercase))
    {
        snake.push_str("left");
        r
    } else if let Some(r) = name.strip_prefix('R').filter(|r| r.starts_with(char::is_uppercase)) {
        snake.push_str("right");
        r
    } else {
        name
    };
    for c in rest.chars() {
        if c.is_uppercase() && !snake.is_empty() && !snake.ends_with('_') {
            snake.push('_');
        }
        snake.extend(c.to_lowercase());
    }
    COCO17_NAMES.iter().position(|n| *n == snake)
}

/// COCO-17 indices by name, for code that needs particular joints.
pub mod coco {
    pub const NOSE: usize = 0;
    pub const LEFT_EYE: usize = 1;
    pub const RIGHT_EYE: usize = 2;
    pub const LEFT_EAR: usize = 3;
    pub const RIGHT_EAR: usize = 4;
    pub const LEFT_SHOULDER: usize = 5;
    pub const RIGHT_SHOULDER: usize = 6;
    pub const LEFT_ELBOW: usize = 7;
    pub const RIGHT_ELBOW: usize = 8;
    pub const LEFT_WRIST: usize = 9;
    pub const RIGHT_WRIST: usize = 10;
    pub const LEFT_HIP: usize = 11;
    pub const RIGHT_HIP: usize = 12;
    pub const LEFT_KNEE: usize = 13;
    pub const RIGHT_KNEE: usize = 14;
    pub const LEFT_ANKLE: usize = 15;
    pub const RIGHT_ANKLE: usize = 16;
}

const OPENPOSE_COCO18_NAMES: [&str; 18] = [
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
];

const BODY25_NAMES: [&str; 25] = [
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "mid_hip",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
    "left_big_toe",
    "left_small_toe",
    "left_heel",
    "right_big_toe",
    "right_small_toe",
    "right_heel",
];

const BODY25B_NAMES: [&str; 25] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "neck",
    "head",
    "left_big_toe",
    "left_small_toe",
    "left_heel",
    "right_big_toe",
    "right_small_toe",
    "right_heel",
];

const HALPE26_NAMES: [&str; 26] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
    "head",
    "neck",
    "hip",
    "left_big_toe",
    "right_big_toe",
    "left_small_toe",
    "right_small_toe",
    "left_heel",
    "right_heel",
];

pub const TUM14_NAMES: [&str; 14] = [
    "right_ankle",
    "right_knee",
    "right_hip",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_wrist",
    "right_elbow",
    "right_shoulder",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "bottom_head",
    "top_head",
];

pub const PANOPTIC15_NAMES: [&str; 15] = [
    "neck",
    "nose",
    "mid_hip",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
];

pub const UNIFIED13_NAMES: [&str; 13] = [
    "nose",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
];

/// For each COCO-17 joint, its index in the source joint set.
const COCO17_FROM_OPENPOSE_COCO18: [usize; 17] =
    [0, 15, 14, 17, 16, 5, 2, 6, 3, 7, 4, 11, 8, 12, 9, 13, 10];
const COCO17_FROM_BODY25: [usize; 17] =
    [0, 16, 15, 18, 17, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11];
/// BODY_25B and Halpe-26 start with COCO-17 in COCO order.
const COCO17_FROM_COCO_PREFIX: [usize; 17] =
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16];

/// Unified-13 from COCO-17 (release, Panoptic network input).
pub const UNIFIED13_FROM_COCO17: [usize; 13] = [0, 5, 7, 9, 11, 13, 15, 6, 8, 10, 12, 14, 16];
/// Unified-13 from Panoptic-15.
pub const UNIFIED13_FROM_PANOPTIC15: [usize; 13] = [1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14];
/// TUM-14 joints 0..11 from COCO-17 (the head joints 12, 13 need [`HeadRule`]).
pub const TUM14_BODY_FROM_COCO17: [usize; 12] = [16, 14, 12, 11, 13, 15, 10, 8, 6, 5, 7, 9];

/// COCO-17 limbs, for drawing.
pub const COCO17_LIMBS: [(usize, usize); 19] = [
    (15, 13),
    (13, 11),
    (16, 14),
    (14, 12),
    (11, 12),
    (5, 11),
    (6, 12),
    (5, 6),
    (5, 7),
    (6, 8),
    (7, 9),
    (8, 10),
    (1, 2),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (3, 5),
    (4, 6),
];

/// The ten PCP body parts on TUM-14 (the benchmark protocol; the torso part
/// runs from the mid-hip, the mean of joints 2 and 3, to joint 12, see
/// `eval`). Listed as (start, end); `None` start means mid-hip.
pub const TUM14_PCP_PARTS: [(Option<usize>, usize); 10] = [
    (Some(0), 1),
    (Some(1), 2),
    (Some(3), 4),
    (Some(4), 5),
    (Some(6), 7),
    (Some(7), 8),
    (Some(9), 10),
    (Some(10), 11),
    (Some(12), 13),
    (None, 12),
];

/// TUM-14 limbs, for drawing ground truth.
pub const TUM14_LIMBS: [(usize, usize); 13] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 4),
    (4, 5),
    (6, 7),
    (7, 8),
    (8, 12),
    (9, 12),
    (9, 10),
    (10, 11),
    (12, 13),
    (2, 8),
];

impl Skeleton {
    /// The name used on the command line and in files.
    pub fn name(&self) -> &'static str {
        match self {
            Skeleton::Coco17 => "coco17",
            Skeleton::OpenPoseCoco18 => "coco18",
            Skeleton::Body25 => "body25",
            Skeleton::Body25B => "body25b",
            Skeleton::Halpe26 => "halpe26",
            Skeleton::Tum14 => "tum14",
            Skeleton::Panoptic15 => "panoptic15",
            Skeleton::Unified13 => "unified13",
        }
    }

    /// Joint names in order.
    pub fn joint_names(&self) -> &'static [&'static str] {
        match self {
            Skeleton::Coco17 => &COCO17_NAMES,
            Skeleton::OpenPoseCoco18 => &OPENPOSE_COCO18_NAMES,
            Skeleton::Body25 => &BODY25_NAMES,
            Skeleton::Body25B => &BODY25B_NAMES,
            Skeleton::Halpe26 => &HALPE26_NAMES,
            Skeleton::Tum14 => &TUM14_NAMES,
            Skeleton::Panoptic15 => &PANOPTIC15_NAMES,
            Skeleton::Unified13 => &UNIFIED13_NAMES,
        }
    }

    /// Number of joints.
    pub fn joint_count(&self) -> usize {
        self.joint_names().len()
    }

    /// For each COCO-17 joint, its index here; `None` for sets that lack some
    /// COCO joints (TUM-14, Panoptic-15, Unified-13 have no eyes or ears).
    pub fn coco17_source_indices(&self) -> Option<&'static [usize; 17]> {
        match self {
            Skeleton::Coco17 | Skeleton::Body25B | Skeleton::Halpe26 => {
                Some(&COCO17_FROM_COCO_PREFIX)
            }
            Skeleton::OpenPoseCoco18 => Some(&COCO17_FROM_OPENPOSE_COCO18),
            Skeleton::Body25 => Some(&COCO17_FROM_BODY25),
            Skeleton::Tum14 | Skeleton::Panoptic15 | Skeleton::Unified13 => None,
        }
    }

    /// Reorders one pose of this joint set into COCO-17. `joints` must have
    /// [`Skeleton::joint_count`] entries (readers check before calling).
    pub fn to_coco17<T: Copy>(&self, joints: &[T]) -> Option<Vec<T>> {
        let idx = self.coco17_source_indices()?;
        if joints.len() != self.joint_count() {
            return None;
        }
        Some(idx.iter().map(|&i| joints[i]).collect())
    }

    /// The 2D detector joint sets a reader accepts.
    pub fn is_detector_set(&self) -> bool {
        self.coco17_source_indices().is_some()
    }

    /// Guesses a detector joint set from the number of joints per person. 25
    /// is refused: BODY_25 and BODY_25B share it.
    pub fn infer_from_joint_count(joints: usize) -> Result<Skeleton, String> {
        match joints {
            17 => Ok(Skeleton::Coco17),
            18 => Ok(Skeleton::OpenPoseCoco18),
            26 => Ok(Skeleton::Halpe26),
            25 => Err("25 joints per person is BODY_25 or BODY_25B, whose joint orders differ; \
                       say which with --skeleton body25 or --skeleton body25b"
                .to_string()),
            n => Err(format!(
                "{n} joints per person matches no known joint set (coco17: 17, coco18: 18, \
                 body25/body25b: 25, halpe26: 26)"
            )),
        }
    }
}

impl fmt::Display for Skeleton {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Skeleton {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key = s.to_ascii_lowercase().replace(['-', '_'], "");
        ALL_SKELETONS
            .iter()
            .find(|k| k.name() == key)
            .copied()
            .or(match key.as_str() {
                "coco" => Some(Skeleton::Coco17),
                "shelf14" | "campus14" => Some(Skeleton::Tum14),
                _ => None,
            })
            .ok_or_else(|| {
                let names: Vec<_> = ALL_SKELETONS.iter().map(|k| k.name()).collect();
                format!("unknown skeleton '{s}' (known: {})", names.join(", "))
            })
    }
}

/// Pose2Sim's name of a joint set (`pose_model` in its `Config.toml`, the
/// skeletons of its `skeletons.py`), and the markers its triangulation writes
/// to TRC: the joints of that skeleton's tree that have a keypoint id, in the
/// tree's pre-order, as `(marker name, joint index in this set)`. OpenSim's
/// marker files (`Markers_*.xml`) use the same names, which is why the
/// Pose2Sim drop-in writes them and not ours.
pub struct Pose2SimModel {
    pub name: &'static str,
    pub markers: &'static [(&'static str, usize)],
}

impl Pose2SimModel {
    /// The marker name of joint `joint` of this set; `None` for a joint
    /// Pose2Sim writes no marker for (the eyes and ears of BODY_25B, ...).
    pub fn marker_of(&self, joint: usize) -> Option<&'static str> {
        self.markers.iter().find(|&&(_, j)| j == joint).map(|&(name, _)| name)
    }
}

// Transcribed from Pose2Sim 0.10.49 `Pose2Sim/skeletons.py` (BSD-3-Clause):
// names and ids only, in the order `RenderTree` visits them.
const POSE2SIM_HALPE_26: [(&str, usize); 22] = [
    ("Hip", 19),
    ("RHip", 12),
    ("RKnee", 14),
    ("RAnkle", 16),
    ("RBigToe", 21),
    ("RSmallToe", 23),
    ("RHeel", 25),
    ("LHip", 11),
    ("LKnee", 13),
    ("LAnkle", 15),
    ("LBigToe", 20),
    ("LSmallToe", 22),
    ("LHeel", 24),
    ("Neck", 18),
    ("Head", 17),
    ("Nose", 0),
    ("RShoulder", 6),
    ("RElbow", 8),
    ("RWrist", 10),
    ("LShoulder", 5),
    ("LElbow", 7),
    ("LWrist", 9),
];
const POSE2SIM_BODY_25B: [(&str, usize); 21] = [
    ("RHip", 12),
    ("RKnee", 14),
    ("RAnkle", 16),
    ("RBigToe", 22),
    ("RSmallToe", 23),
    ("RHeel", 24),
    ("LHip", 11),
    ("LKnee", 13),
    ("LAnkle", 15),
    ("LBigToe", 19),
    ("LSmallToe", 20),
    ("LHeel", 21),
    ("Neck", 17),
    ("Head", 18),
    ("Nose", 0),
    ("RShoulder", 6),
    ("RElbow", 8),
    ("RWrist", 10),
    ("LShoulder", 5),
    ("LElbow", 7),
    ("LWrist", 9),
];
const POSE2SIM_BODY_25: [(&str, usize); 21] = [
    ("CHip", 8),
    ("RHip", 9),
    ("RKnee", 10),
    ("RAnkle", 11),
    ("RBigToe", 22),
    ("RSmallToe", 23),
    ("RHeel", 24),
    ("LHip", 12),
    ("LKnee", 13),
    ("LAnkle", 14),
    ("LBigToe", 19),
    ("LSmallToe", 20),
    ("LHeel", 21),
    ("Neck", 1),
    ("Nose", 0),
    ("RShoulder", 2),
    ("RElbow", 3),
    ("RWrist", 4),
    ("LShoulder", 5),
    ("LElbow", 6),
    ("LWrist", 7),
];
const POSE2SIM_COCO_17: [(&str, usize); 13] = [
    ("RHip", 12),
    ("RKnee", 14),
    ("RAnkle", 16),
    ("LHip", 11),
    ("LKnee", 13),
    ("LAnkle", 15),
    ("Nose", 0),
    ("RShoulder", 6),
    ("RElbow", 8),
    ("RWrist", 10),
    ("LShoulder", 5),
    ("LElbow", 7),
    ("LWrist", 9),
];
const POSE2SIM_COCO: [(&str, usize); 14] = [
    ("RHip", 8),
    ("RKnee", 9),
    ("RAnkle", 10),
    ("LHip", 11),
    ("LKnee", 12),
    ("LAnkle", 13),
    ("Neck", 1),
    ("Nose", 0),
    ("RShoulder", 2),
    ("RElbow", 3),
    ("RWrist", 4),
    ("LShoulder", 5),
    ("LElbow", 6),
    ("LWrist", 7),
];

/// Pose2Sim's `pose_model` names that sweeppose reads, with their joint set
/// (Pose2Sim's aliases `BODY_WITH_FEET` and `BODY` included).
const POSE2SIM_MODEL_NAMES: [(&str, Skeleton); 7] = [
    ("HALPE_26", Skeleton::Halpe26),
    ("BODY_WITH_FEET", Skeleton::Halpe26),
    ("BODY_25B", Skeleton::Body25B),
    ("BODY_25", Skeleton::Body25),
    ("COCO_17", Skeleton::Coco17),
    ("BODY", Skeleton::Coco17),
    ("COCO", Skeleton::OpenPoseCoco18),
];

impl Skeleton {
    /// Pose2Sim's skeleton of this joint set, for the detector sets.
    pub fn pose2sim(&self) -> Option<Pose2SimModel> {
        let (name, markers): (&str, &'static [(&str, usize)]) = match self {
            Skeleton::Halpe26 => ("HALPE_26", &POSE2SIM_HALPE_26),
            Skeleton::Body25B => ("BODY_25B", &POSE2SIM_BODY_25B),
            Skeleton::Body25 => ("BODY_25", &POSE2SIM_BODY_25),
            Skeleton::Coco17 => ("COCO_17", &POSE2SIM_COCO_17),
            Skeleton::OpenPoseCoco18 => ("COCO", &POSE2SIM_COCO),
            Skeleton::Tum14 | Skeleton::Panoptic15 | Skeleton::Unified13 => return None,
        };
        Some(Pose2SimModel { name, markers })
    }

    /// The joint set of a Pose2Sim `pose_model` name (any case). Whole-body,
    /// hand, face and custom models are refused, naming the ones read.
    pub fn from_pose2sim_model(name: &str) -> Result<Skeleton, String> {
        let key = name.trim().to_ascii_uppercase();
        POSE2SIM_MODEL_NAMES.iter().find(|(n, _)| *n == key).map(|(_, s)| *s).ok_or_else(|| {
            let known: Vec<&str> = POSE2SIM_MODEL_NAMES.iter().map(|(n, _)| *n).collect();
            format!(
                "Pose2Sim pose_model '{name}' is not one sweeppose reads ({})",
                known.join(", ")
            )
        })
    }
}

/// How the benchmark protocols make TUM-14's head joints from COCO-17.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadRule {
    /// Campus: bottom-head = mid of mid-shoulder and mid-ear, top-head beyond it.
    Campus,
    /// Shelf: blends a nose-based estimate (z up) with the Campus rule.
    Shelf,
}

type P3 = [f64; 3];

fn mid(a: P3, b: P3) -> P3 {
    [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0]
}

fn lerp(a: P3, b: P3, t: [f64; 3]) -> P3 {
    [a[0] + (b[0] - a[0]) * t[0], a[1] + (b[1] - a[1]) * t[1], a[2] + (b[2] - a[2]) * t[2]]
}

fn blend(a: P3, wa: f64, b: P3, wb: f64) -> P3 {
    [a[0] * wa + b[0] * wb, a[1] * wa + b[1] * wb, a[2] * wa + b[2] * wb]
}

/// Converts a 3D COCO-17 pose (world, z up) to TUM-14 with the protocol's
/// head heuristic (PAPER-NOTES §9).
pub fn coco17_to_tum14(coco: &[P3; 17], rule: HeadRule) -> [P3; 14] {
    let mut out = [[0.0; 3]; 14];
    for (o, &i) in out.iter_mut().zip(TUM14_BODY_FROM_COCO17.iter()) {
        *o = coco[i];
    }
    let ms = mid(coco[coco::LEFT_SHOULDER], coco[coco::RIGHT_SHOULDER]);
    let hc = mid(coco[coco::LEFT_EAR], coco[coco::RIGHT_EAR]);
    let hb = mid(ms, hc);
    let ht = lerp(hb, hc, [2.0; 3]);
    match rule {
        HeadRule::Campus => {
            out[12] = hb;
            out[13] = ht;
        }
        HeadRule::Shelf => {
            let nose = coco[coco::NOSE];
            let t0 = lerp(ms, nose, [0.75, 0.75, 1.5]);
            let b0 = lerp(ms, nose, [0.5; 3]);
            out[13] = blend(t0, 0.75, ht, 0.25);
            out[12] = blend(b0, 0.75, hb, 0.25);
        }
    }
    out
}

/// Converts a 3D COCO-17 pose to the Panoptic evaluation joints: neck (mid of
/// the shoulders) followed by Unified-13.
pub fn coco17_to_panoptic_eval14(coco: &[P3; 17]) -> [P3; 14] {
    let mut out = [[0.0; 3]; 14];
    out[0] = mid(coco[coco::LEFT_SHOULDER], coco[coco::RIGHT_SHOULDER]);
    for (o, &i) in out[1..].iter_mut().zip(UNIFIED13_FROM_COCO17.iter()) {
        *o = coco[i];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marker_names_of_both_conventions_map_to_coco17() {
        assert_eq!(coco17_index_of_marker("LShoulder"), Some(coco::LEFT_SHOULDER));
        assert_eq!(coco17_index_of_marker("RAnkle"), Some(coco::RIGHT_ANKLE));
        assert_eq!(coco17_index_of_marker("Nose"), Some(coco::NOSE));
        assert_eq!(coco17_index_of_marker("left_eye"), Some(coco::LEFT_EYE));
        assert_eq!(coco17_index_of_marker("RBigToe"), None);
        assert_eq!(coco17_index_of_marker("Neck"), None);
        assert_eq!(coco17_index_of_marker("LHip"), Some(coco::LEFT_HIP));
    }

    #[test]
    fn conversions_map_joints_by_name() {
        for sk in ALL_SKELETONS.iter().filter(|s| s.is_detector_set()) {
            let names = sk.joint_names();
            let idx = sk.coco17_source_indices().unwrap();
            for (coco_i, &src_i) in idx.iter().enumerate() {
                assert_eq!(names[src_i], COCO17_NAMES[coco_i], "{sk}: joint {coco_i}");
            }
        }
    }

    #[test]
    fn pose2sim_markers_name_the_joints_they_index() {
        // Pose2Sim's spelling against ours: "LBigToe" is left_big_toe; its
        // roots "Hip" (Halpe-26) and "CHip" (BODY_25) are our hip joints.
        let ours = |marker: &str| -> String {
            match marker {
                "Hip" => "hip".into(),
                "CHip" => "mid_hip".into(),
                m => {
                    let (side, rest) = match m.split_at(1) {
                        ("L", r) if r.starts_with(char::is_uppercase) => ("left_", r),
                        ("R", r) if r.starts_with(char::is_uppercase) => ("right_", r),
                        _ => ("", m),
                    };
                    let mut s = side.to_string();
                    for (i, c) in rest.chars().enumerate() {
                        if c.is_uppercase() && i > 0 {
                            s.push('_');
                        }
                        s.extend(c.to_lowercase());
                    }
                    s
                }
            }
        };
        for sk in ALL_SKELETONS.iter().filter(|s| s.is_detector_set()) {
            let model = sk.pose2sim().unwrap();
            assert_eq!(Skeleton::from_pose2sim_model(model.name), Ok(*sk));
            for (marker, j) in model.markers {
                assert_eq!(sk.joint_names()[*j], ours(marker), "{sk} {marker}");
            }
            let mut seen: Vec<usize> = model.markers.iter().map(|m| m.1).collect();
            seen.sort_unstable();
            seen.dedup();
            assert_eq!(seen.len(), model.markers.len(), "{sk}: a joint twice");
        }
        assert_eq!(Skeleton::from_pose2sim_model("body_with_feet"), Ok(Skeleton::Halpe26));
        let err = Skeleton::from_pose2sim_model("COCO_133").unwrap_err();
        assert!(err.contains("COCO_133") && err.contains("BODY_25B"), "{err}");
        assert!(Skeleton::Tum14.pose2sim().is_none());
    }

    #[test]
    fn index_tables_match_names() {
        for (u, &c) in UNIFIED13_FROM_COCO17.iter().enumerate() {
            assert_eq!(UNIFIED13_NAMES[u], COCO17_NAMES[c]);
        }
        for (u, &p) in UNIFIED13_FROM_PANOPTIC15.iter().enumerate() {
            assert_eq!(UNIFIED13_NAMES[u], PANOPTIC15_NAMES[p]);
        }
        for (t, &c) in TUM14_BODY_FROM_COCO17.iter().enumerate() {
            assert_eq!(TUM14_NAMES[t], COCO17_NAMES[c]);
        }
    }

    #[test]
    fn body25_is_never_guessed() {
        assert!(Skeleton::infer_from_joint_count(25).is_err());
        assert_eq!(Skeleton::infer_from_joint_count(17), Ok(Skeleton::Coco17));
        assert_eq!(Skeleton::infer_from_joint_count(26), Ok(Skeleton::Halpe26));
        assert!(Skeleton::infer_from_joint_count(12).is_err());
    }

    #[test]
    fn parse_names() {
        assert_eq!("BODY_25B".parse::<Skeleton>(), Ok(Skeleton::Body25B));
        assert_eq!("body25".parse::<Skeleton>(), Ok(Skeleton::Body25));
        assert_eq!("halpe-26".parse::<Skeleton>(), Ok(Skeleton::Halpe26));
        assert!("body26".parse::<Skeleton>().is_err());
    }

    #[test]
    fn head_rules_by_hand() {
        let mut coco = [[0.0; 3]; 17];
        coco[coco::LEFT_SHOULDER] = [-200.0, 0.0, 1400.0];
        coco[coco::RIGHT_SHOULDER] = [200.0, 0.0, 1400.0];
        coco[coco::LEFT_EAR] = [-80.0, 0.0, 1600.0];
        coco[coco::RIGHT_EAR] = [80.0, 0.0, 1600.0];
        coco[coco::NOSE] = [0.0, 100.0, 1580.0];
        let campus = coco17_to_tum14(&coco, HeadRule::Campus);
        // ms = (0,0,1400), hc = (0,0,1600): hb = (0,0,1500), ht = (0,0,1700).
        assert_eq!(campus[12], [0.0, 0.0, 1500.0]);
        assert_eq!(campus[13], [0.0, 0.0, 1700.0]);
        let shelf = coco17_to_tum14(&coco, HeadRule::Shelf);
        // t0 = (0, 75, 1400 + 1.5*180 = 1670); top = 0.75 t0 + 0.25 ht.
        assert!((shelf[13][1] - 56.25).abs() < 1e-9);
        assert!((shelf[13][2] - (0.75 * 1670.0 + 0.25 * 1700.0)).abs() < 1e-9);
        // b0 = (0, 50, 1490); bottom = 0.75 b0 + 0.25 hb.
        assert!((shelf[12][1] - 37.5).abs() < 1e-9);
        assert!((shelf[12][2] - (0.75 * 1490.0 + 0.25 * 1500.0)).abs() < 1e-9);
    }
}
