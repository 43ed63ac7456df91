//! Poses: 2D detections per view and frame, and the 3D poses the method outputs.
//!
//! Every detection reader ends in [`Detections`]: per frame, per camera of the
//! rig (in rig order), a list of [`Pose2d`] in COCO-17 joint order (the
//! networks' joint set; see `skeleton`). A keypoint whose confidence is <= 0
//! or whose values are NaN or infinite is **missing**: it is stored as
//! `(0, 0, 0)` and has weight 0 everywhere downstream, so no NaN ever passes.

use nalgebra::Point3;

use crate::skeleton::Skeleton;

/// One 2D keypoint: distorted pixels and detector confidence in (0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Keypoint2d {
    pub x: f64,
    pub y: f64,
    /// 0 means missing.
    pub confidence: f64,
}

impl Keypoint2d {
    /// The missing keypoint.
    pub const MISSING: Keypoint2d = Keypoint2d { x: 0.0, y: 0.0, confidence: 0.0 };

    /// A keypoint from raw detector values, applying the missing rule.
    pub fn from_raw(x: f64, y: f64, confidence: f64) -> Self {
        if confidence > 0.0 && confidence.is_finite() && x.is_finite() && y.is_finite() {
            Keypoint2d { x, y, confidence }
        } else {
            Keypoint2d::MISSING
        }
    }

    /// True unless missing.
    pub fn is_present(&self) -> bool {
        self.confidence > 0.0
    }
}

/// One person's 2D pose in one view, COCO-17 order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pose2d {
    pub keypoints: Vec<Keypoint2d>,
}

impl Pose2d {
    /// Number of keypoints that are not missing.
    pub fn present_count(&self) -> usize {
        self.keypoints.iter().filter(|k| k.is_present()).count()
    }
}

/// All 2D poses of one frame: `views[c]` belongs to camera `c` of the rig.
/// A camera with no entry for the frame has an empty list.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// The frame number the input gives (not a position in a list).
    pub number: u64,
    pub views: Vec<Vec<Pose2d>>,
}

impl Frame {
    /// An empty frame for a rig of `cameras` cameras.
    pub fn empty(number: u64, cameras: usize) -> Self {
        Frame { number, views: vec![Vec::new(); cameras] }
    }

    /// Total number of 2D poses over all views.
    pub fn pose_count(&self) -> usize {
        self.views.iter().map(Vec::len).sum()
    }

    /// This frame with each pose, of detector joint set `skeleton`, in
    /// COCO-17 order; `None` for a set without the COCO joints or a pose of
    /// another joint count.
    pub fn to_coco17(&self, skeleton: crate::skeleton::Skeleton) -> Option<Frame> {
        let views = self
            .views
            .iter()
            .map(|poses| {
                poses
                    .iter()
                    .map(|p| Some(Pose2d { keypoints: skeleton.to_coco17(&p.keypoints)? }))
                    .collect::<Option<Vec<_>>>()
            })
            .collect::<Option<Vec<_>>>()?;
        Some(Frame { number: self.number, views })
    }
}

/// What a detection reader returns: frames in increasing frame order plus
/// what it decided on the way (for the CLI to print).
#[derive(Debug, Clone, PartialEq)]
pub struct Detections {
    /// The poses in COCO-17 order (the networks' joint set).
    pub frames: Vec<Frame>,
    /// The joint set found in the input (`frames` are converted to COCO-17).
    pub source_skeleton: Skeleton,
    /// The same frames (numbers, cameras, poses in the same order per view)
    /// with every pose in `source_skeleton` order, as read: the joints
    /// COCO-17 lacks (neck, mid-hip, head, heels, toes) are kept here for
    /// `full_skeleton`. Equal to `frames` for COCO-17 input.
    pub source_frames: Vec<Frame>,
    /// Input names (folders, keys) -> rig camera names, as used.
    pub camera_map: Vec<(String, String)>,
}

/// One 3D joint in world mm with a confidence in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Keypoint3d {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub confidence: f64,
}

/// One person's 3D pose in a frame, COCO-17 order, world mm.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pose3d {
    pub keypoints: Vec<Keypoint3d>,
    /// Pose score in [0, 1] (mean joint confidence unless stated otherwise).
    pub score: f64,
    /// Stable identity over frames, when tracking is on.
    pub track_id: Option<u64>,
}

impl Pose3d {
    /// A pose known for certain (a ground truth written as poses): every
    /// point placed with confidence 1, score 1.
    pub fn certain(points: &[Point3<f64>], track_id: Option<u64>) -> Pose3d {
        let keypoints =
            points.iter().map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 }).collect();
        Pose3d { keypoints, score: 1.0, track_id }
    }

    /// Joint `j` as a world point, mm (a joint of confidence 0 is at the origin).
    pub fn point(&self, j: usize) -> Point3<f64> {
        let k = &self.keypoints[j];
        Point3::new(k.x, k.y, k.z)
    }
}

/// Mean distance (mm) between the joints placed in both poses (confidence
/// above 0 in each), over those joints; `None` when no joint is placed in
/// both. Keypoints pair up by index; extra joints of the longer pose are
/// ignored.
pub fn mean_shared_joint_distance_mm(a: &[Keypoint3d], b: &[Keypoint3d]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, q) in a.iter().zip(b) {
        if p.confidence > 0.0 && q.confidence > 0.0 {
            sum += ((p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.z - q.z).powi(2)).sqrt();
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// A true 3D pose: the 17 COCO joints in world mm, z up (synthetic scenes,
/// MoCap, ground truth).
pub type Joints = [Point3<f64>; 17];

/// Each joint's distance from the truth, mm (COCO-17 order).
///
/// # Panics
/// If `pose` has fewer than 17 keypoints.
pub fn joint_errors_mm(truth: &Joints, pose: &Pose3d) -> [f64; 17] {
    std::array::from_fn(|j| (truth[j] - pose.point(j)).norm())
}

/// Mean per-joint position error (MPJPE) of `pose` against the truth, mm.
pub fn mpjpe_mm(truth: &Joints, pose: &Pose3d) -> f64 {
    joint_errors_mm(truth, pose).iter().sum::<f64>() / 17.0
}

/// The frames with each camera's views taken from its own frame `n +
/// offsets[c]` (cameras not started together: camera `c`'s frame `n + d` shows
/// the moment the first camera's frame `n` shows), numbered as the first
/// camera's; a view whose source frame is absent is empty. Cameras past the
/// end of `offsets` are not shifted.
pub fn shift_views(frames: &[Frame], offsets: &[i64]) -> Vec<Frame> {
    let by_number: std::collections::HashMap<u64, usize> =
        frames.iter().enumerate().map(|(i, f)| (f.number, i)).collect();
    frames
        .iter()
        .map(|f| Frame {
            number: f.number,
            views: (0..f.views.len())
                .map(|c| {
                    let d = offsets.get(c).copied().unwrap_or(0);
                    if d == 0 {
                        return f.views[c].clone();
                    }
                    let source = f.number as i64 + d;
                    u64::try_from(source)
                        .ok()
                        .and_then(|n| by_number.get(&n))
                        .and_then(|&i| frames[i].views.get(c).cloned())
                        .unwrap_or_default()
                })
                .collect(),
        })
        .collect()
}

/// The 3D poses of one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame3d {
    pub number: u64,
    pub poses: Vec<Pose3d>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_converts_to_coco17_pose_by_pose_or_not_at_all() {
        use crate::skeleton::Skeleton;
        // BODY_25: joint j at x = j, so each COCO joint shows where it came from.
        let pose = |n: usize| Pose2d {
            keypoints: (0..n).map(|j| Keypoint2d::from_raw(j as f64, 0.0, 1.0)).collect(),
        };
        let frame = Frame { number: 7, views: vec![vec![pose(25)], vec![]] };
        let coco = frame.to_coco17(Skeleton::Body25).unwrap();
        assert_eq!(coco.number, 7);
        assert_eq!(coco.views[1].len(), 0);
        let xs: Vec<f64> = coco.views[0][0].keypoints.iter().map(|k| k.x).collect();
        let want = Skeleton::Body25.coco17_source_indices().unwrap().map(|i| i as f64);
        assert_eq!(xs, want);
        let short = Frame { number: 7, views: vec![vec![pose(25), pose(24)]] };
        assert!(short.to_coco17(Skeleton::Body25).is_none());
        assert!(frame.to_coco17(Skeleton::Tum14).is_none());
    }

    #[test]
    fn missing_rule_never_keeps_nan_or_nonpositive() {
        assert_eq!(Keypoint2d::from_raw(f64::NAN, 1.0, 0.9), Keypoint2d::MISSING);
        assert_eq!(Keypoint2d::from_raw(1.0, f64::INFINITY, 0.9), Keypoint2d::MISSING);
        assert_eq!(Keypoint2d::from_raw(1.0, 2.0, f64::NAN), Keypoint2d::MISSING);
        assert_eq!(Keypoint2d::from_raw(1.0, 2.0, 0.0), Keypoint2d::MISSING);
        assert_eq!(Keypoint2d::from_raw(1.0, 2.0, -1.0), Keypoint2d::MISSING);
        let k = Keypoint2d::from_raw(1.0, 2.0, 0.5);
        assert!(k.is_present());
        assert_eq!((k.x, k.y, k.confidence), (1.0, 2.0, 0.5));
    }

    #[test]
    fn joint_errors_and_mpjpe_against_the_truth() {
        let truth: Joints = std::array::from_fn(|j| Point3::new(j as f64, 10.0, 100.0));
        // Joint j is off by j mm along y; joint 16 is also missing (at the
        // origin, confidence 0), and still counts at its position.
        let mut keypoints: Vec<Keypoint3d> = (0..17)
            .map(|j| Keypoint3d { x: j as f64, y: 10.0 + j as f64, z: 100.0, confidence: 1.0 })
            .collect();
        keypoints[16] = Keypoint3d::default();
        let pose = Pose3d { keypoints, score: 1.0, track_id: None };
        assert_eq!(pose.point(3), Point3::new(3.0, 13.0, 100.0));
        let errors = joint_errors_mm(&truth, &pose);
        for (j, e) in errors.iter().enumerate().take(16) {
            assert_eq!(*e, j as f64, "joint {j}");
        }
        let far = (16.0f64 * 16.0 + 10.0 * 10.0 + 100.0 * 100.0).sqrt();
        assert_eq!(errors[16], far);
        // (0 + 1 + ... + 15 + far) / 17.
        assert!((mpjpe_mm(&truth, &pose) - (120.0 + far) / 17.0).abs() < 1e-12);
        let exact = Pose3d {
            keypoints: truth
                .iter()
                .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 0.5 })
                .collect(),
            ..Default::default()
        };
        assert_eq!(mpjpe_mm(&truth, &exact), 0.0);
    }

    #[test]
    fn shared_joint_distance_skips_joints_missing_in_either() {
        let k = |x: f64, confidence: f64| Keypoint3d { x, y: 0.0, z: 0.0, confidence };
        let a = [k(0.0, 1.0), k(0.0, 1.0), k(0.0, 0.0), k(0.0, 1.0)];
        let b = [k(3.0, 1.0), k(5.0, 0.5), k(100.0, 1.0), k(7.0, 0.0)];
        // Joints 0 and 1 are placed in both: (3 + 5) / 2.
        assert_eq!(mean_shared_joint_distance_mm(&a, &b), Some(4.0));
        assert_eq!(mean_shared_joint_distance_mm(&a[2..], &b[2..]), None);
        assert_eq!(mean_shared_joint_distance_mm(&[], &b), None);
        // 3D: a (3, 4, 12) offset is 13 mm.
        let p = Keypoint3d { x: 1.0, y: 2.0, z: 3.0, confidence: 0.2 };
        let q = Keypoint3d { x: 4.0, y: 6.0, z: 15.0, confidence: 0.9 };
        assert_eq!(mean_shared_joint_distance_mm(&[p], &[q]), Some(13.0));
    }
}
