//! The output in the input's joint set: fused COCO-17 poses completed with
//! the joints the detector gave beyond COCO-17 (neck, mid-hip, head, heels,
//! toes, ...).
//!
//! Why a stage of its own: the sweep and the networks work in COCO-17 (the
//! joint set the models are trained on), so detections of BODY_25, BODY_25B,
//! Halpe-26 or OpenPose COCO-18 lose their other joints when read. Users of
//! those detectors (Pose2Sim, OpenSim) need the feet and the neck, and the
//! detections hold them. This stage puts them back after fusion, without
//! touching the method: the 17 fused joints are copied as they are, and
//! every other joint is triangulated from the views that support the fused
//! person.
//!
//! Owns, per frame ([`complete_frame`]):
//! - **Support**: in each view, the source detection whose COCO-17 joints lie
//!   closest to the fused pose's reprojection (mean pixel distance over the
//!   joints both have, relative to the projected person's size, below
//!   [`FullSkeletonConfig::max_support_distance`]); each detection supports
//!   at most one person and each person takes at most one detection per view,
//!   pairs taken nearest first.
//! - **Triangulation** of each other joint from the supporting views
//!   (`retriangulate`, with refinement: sights above a confidence, wrong
//!   views dropped, a joint the views disagree on, or that fewer than two
//!   saw, absent), by [`FullSkeletonConfig::agreement`].
//! - **The bound** ([`ANCHORS`]): a joint farther from its anchor on the fused
//!   pose (heel and toes: the ankle; neck: the shoulders' midpoint; head: the
//!   nose; mid-hip: the hips' midpoint) than the table allows is a wrong
//!   detection and is absent.
//!
//! An absent joint has confidence 0 and sits at the origin (as fusion's
//! missing joints do): no position is presented as data. A placed joint's
//! confidence is the mean confidence of the views it was triangulated from.
//! Score and track id are the fused pose's.

use nalgebra::{Point2, Point3};

use crate::pose::{Keypoint3d, Pose2d, Pose3d};
use crate::retriangulate::{Sight, ViewAgreement, diagonal, robust_point};
use crate::rig::Rig;
use crate::skeleton::{Skeleton, coco};

/// How the joints beyond COCO-17 are found; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullSkeletonConfig {
    /// Largest mean pixel distance between a detection's COCO-17 joints and
    /// the fused pose's reprojection, over the diagonal of the reprojection's
    /// bounding box, for the detection to support the person.
    pub max_support_distance: f64,
    /// Fewest COCO-17 joints a detection and the reprojection must share to
    /// be compared.
    pub min_support_joints: usize,
    /// When the supporting views agree on a joint.
    pub agreement: ViewAgreement,
}

impl Default for FullSkeletonConfig {
    fn default() -> Self {
        FullSkeletonConfig {
            // A fused pose 5 cm off reprojects about 3 % of the person's
            // size away; a neighbour standing beside the person is 20 % or
            // more away. 10 % takes the first and leaves the second.
            max_support_distance: 0.1,
            // As fusion's cross-view support: a few joints could agree by
            // chance.
            min_support_joints: 4,
            agreement: ViewAgreement::default(),
        }
    }
}

/// Where a joint beyond COCO-17 is expected: one fused joint, or the midpoint
/// of two.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    Joint(usize),
    Midpoint(usize, usize),
}

/// Each joint beyond COCO-17, by name: its anchor on the fused COCO-17 pose
/// and the farthest (mm) a triangulated position may lie from it. Bounds are
/// about twice an adult's largest distance (heel 6-9 cm and toes 15-20 cm
/// from the ankle; neck within 10 cm of the shoulders' midpoint; head top
/// 12-18 cm from the nose; the pelvis centre within a few cm of the hips'
/// midpoint) plus the fused pose's own few centimetres of error: only a
/// wrong detection lies beyond.
pub const ANCHORS: [(&str, Anchor, f64); 10] = [
    ("neck", Anchor::Midpoint(coco::LEFT_SHOULDER, coco::RIGHT_SHOULDER), 250.0),
    ("head", Anchor::Joint(coco::NOSE), 300.0),
    ("mid_hip", Anchor::Midpoint(coco::LEFT_HIP, coco::RIGHT_HIP), 150.0),
    // Halpe-26's name for the mid-hip.
    ("hip", Anchor::Midpoint(coco::LEFT_HIP, coco::RIGHT_HIP), 150.0),
    ("left_big_toe", Anchor::Joint(coco::LEFT_ANKLE), 300.0),
    ("left_small_toe", Anchor::Joint(coco::LEFT_ANKLE), 300.0),
    ("left_heel", Anchor::Joint(coco::LEFT_ANKLE), 200.0),
    ("right_big_toe", Anchor::Joint(coco::RIGHT_ANKLE), 300.0),
    ("right_small_toe", Anchor::Joint(coco::RIGHT_ANKLE), 300.0),
    ("right_heel", Anchor::Joint(coco::RIGHT_ANKLE), 200.0),
];

/// The anchor and bound of joint `name` ([`ANCHORS`]).
pub fn anchor_of(name: &str) -> Option<(Anchor, f64)> {
    ANCHORS.iter().find(|(n, _, _)| *n == name).map(|&(_, a, b)| (a, b))
}

/// Why a frame cannot be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FullSkeletonError {
    #[error("{skeleton} is not a 2D detector joint set (coco17, coco18, body25, body25b, halpe26)")]
    NotDetectorSet { skeleton: Skeleton },
    #[error("source poses for {views} views, but the rig has {cameras} cameras")]
    ViewCount { views: usize, cameras: usize },
    #[error(
        "camera \"{camera}\", source person {person}: {joints} joints, but {skeleton} has {expected}"
    )]
    SourcePoseLength {
        camera: String,
        person: usize,
        joints: usize,
        skeleton: Skeleton,
        expected: usize,
    },
    #[error("fused pose {pose}: {joints} joints, but fused poses are COCO-17 (17 joints)")]
    FusedPoseLength { pose: usize, joints: usize },
}

/// The fused poses of one frame in joint set `skeleton`: per fused COCO-17
/// pose (in order), a pose of `skeleton.joint_count()` joints, the 17 COCO
/// joints copied and the others triangulated from `source_views` (per rig
/// camera, the frame's detections in `skeleton` order); see the module doc.
/// For COCO-17 the fused poses come back unchanged.
///
/// # Errors
/// A joint set that is not a detector's, `source_views` not one per camera,
/// a source pose of the wrong length, a fused pose that is not COCO-17.
pub fn complete_frame(
    rig: &Rig,
    skeleton: Skeleton,
    source_views: &[Vec<Pose2d>],
    fused: &[Pose3d],
    config: &FullSkeletonConfig,
) -> Result<Vec<Pose3d>, FullSkeletonError> {
    let Some(coco_at) = skeleton.coco17_source_indices() else {
        return Err(FullSkeletonError::NotDetectorSet { skeleton });
    };
    if source_views.len() != rig.len() {
        return Err(FullSkeletonError::ViewCount { views: source_views.len(), cameras: rig.len() });
    }
    let joints = skeleton.joint_count();
    for (v, poses) in source_views.iter().enumerate() {
        if let Some((person, p)) =
            poses.iter().enumerate().find(|(_, p)| p.keypoints.len() != joints)
        {
            return Err(FullSkeletonError::SourcePoseLength {
                camera: rig.cameras[v].name.clone(),
                person,
                joints: p.keypoints.len(),
                skeleton,
                expected: joints,
            });
        }
    }
    if let Some((pose, p)) = fused.iter().enumerate().find(|(_, p)| p.keypoints.len() != 17) {
        return Err(FullSkeletonError::FusedPoseLength { pose, joints: p.keypoints.len() });
    }
    if skeleton == Skeleton::Coco17 {
        return Ok(fused.to_vec());
    }
    let extra: Vec<usize> = (0..joints).filter(|j| !coco_at.contains(j)).collect();
    let projections: Vec<Vec<Projected>> = rig
        .cameras
        .iter()
        .map(|cam| fused.iter().map(|p| Projected::of(cam, p)).collect())
        .collect();
    let support = supporting_views(source_views, &projections, coco_at, config);
    Ok(fused
        .iter()
        .enumerate()
        .map(|(p, pose)| {
            let mut keypoints = vec![Keypoint3d::default(); joints];
            for (c, &j) in coco_at.iter().enumerate() {
                keypoints[j] = pose.keypoints[c];
            }
            for &j in &extra {
                let seen: Vec<Sight> = support[p]
                    .iter()
                    .filter_map(|&(v, d)| {
                        let k = &source_views[v][d].keypoints[j];
                        Sight::new(rig, v, k, projections[v][p].size?, &config.agreement)
                    })
                    .collect();
                let bound = anchor_of(skeleton.joint_names()[j]);
                keypoints[j] =
                    triangulate_joint(rig, seen, pose, bound, config).unwrap_or_default();
            }
            Pose3d { keypoints, score: pose.score, track_id: pose.track_id }
        })
        .collect())
}

/// A fused pose seen by one camera: its COCO-17 joints' pixels (placed and in
/// front) and its size there (bounding-box diagonal, px).
struct Projected {
    pixels: [Option<Point2<f64>>; 17],
    size: Option<f64>,
}

impl Projected {
    fn of(cam: &crate::camera::Camera, pose: &Pose3d) -> Projected {
        let pixels: [Option<Point2<f64>>; 17] = std::array::from_fn(|c| {
            let k = &pose.keypoints[c];
            let p = cam.project(&Point3::new(k.x, k.y, k.z));
            (k.confidence > 0.0 && p.in_front).then_some(p.pixel)
        });
        let size = diagonal(pixels.iter().flatten().copied());
        Projected { pixels, size }
    }
}

/// Per fused person, the (view, detection) pairs that support it; see the
/// module doc.
fn supporting_views(
    source_views: &[Vec<Pose2d>],
    projections: &[Vec<Projected>],
    coco_at: &[usize; 17],
    config: &FullSkeletonConfig,
) -> Vec<Vec<(usize, usize)>> {
    let people = projections.first().map_or(0, Vec::len);
    let mut support = vec![Vec::new(); people];
    for (v, (detections, projected)) in source_views.iter().zip(projections).enumerate() {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (p, proj) in projected.iter().enumerate() {
            let Some(size) = proj.size else { continue };
            for (d, det) in detections.iter().enumerate() {
                let (mut sum, mut n) = (0.0, 0usize);
                for (px, &j) in proj.pixels.iter().zip(coco_at) {
                    let k = &det.keypoints[j];
                    if let Some(px) = px
                        && k.is_present()
                    {
                        sum += (px - Point2::new(k.x, k.y)).norm();
                        n += 1;
                    }
                }
                if n >= config.min_support_joints {
                    let distance = sum / n as f64 / size;
                    if distance <= config.max_support_distance {
                        pairs.push((distance, p, d));
                    }
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut person_taken, mut detection_taken) =
            (vec![false; people], vec![false; detections.len()]);
        for (_, p, d) in pairs {
            if !person_taken[p] && !detection_taken[d] {
                person_taken[p] = true;
                detection_taken[d] = true;
                support[p].push((v, d));
            }
        }
    }
    support
}

/// A joint triangulated from `seen`, outlier views dropped, held to its
/// anchor on `fused`; `None` when absent (see the module doc).
fn triangulate_joint(
    rig: &Rig,
    seen: Vec<Sight>,
    fused: &Pose3d,
    bound: Option<(Anchor, f64)>,
    config: &FullSkeletonConfig,
) -> Option<Keypoint3d> {
    let (point, confidence) = robust_point(rig, seen, &config.agreement)?;
    if let Some((anchor, max_mm)) = bound {
        let at = |j: usize| {
            let k = &fused.keypoints[j];
            (k.confidence > 0.0).then(|| Point3::new(k.x, k.y, k.z))
        };
        // Without its anchor a joint cannot be held near the fused pose.
        let anchor = match anchor {
            Anchor::Joint(j) => at(j)?,
            Anchor::Midpoint(a, b) => nalgebra::center(&at(a)?, &at(b)?),
        };
        if (point - anchor).norm() > max_mm {
            return None;
        }
    }
    Some(Keypoint3d { x: point.x, y: point.y, z: point.z, confidence })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pose::{Frame, Keypoint2d};
    use crate::skeleton::ALL_SKELETONS;
    use crate::test_support::{exact_views, shelf_people, shelf_rig};
    use nalgebra::Vector3;

    // BODY_25B's joints beyond COCO-17.
    const NECK: usize = 17;
    const HEAD: usize = 18;
    const L_BIG_TOE: usize = 19;
    const L_HEEL: usize = 21;
    const R_HEEL: usize = 24;

    /// A BODY_25B person (world mm): the COCO-17 joints and, beyond them,
    /// neck, head top, toes and heels where a body has them.
    pub(crate) fn body25b_of(coco17: &[Point3<f64>; 17]) -> Vec<Point3<f64>> {
        let up = Vector3::z();
        let left = (coco17[coco::LEFT_HIP] - coco17[coco::RIGHT_HIP]).normalize();
        let ahead = left.cross(&up).normalize();
        let foot = |ankle: usize, side: f64| {
            let a = coco17[ankle];
            let lateral = left * side;
            [
                a + ahead * 150.0 - up * 60.0 - lateral * 20.0,
                a + ahead * 120.0 - up * 60.0 + lateral * 40.0,
                a - ahead * 60.0 - up * 60.0,
            ]
        };
        let mut out = coco17.to_vec();
        let shoulders =
            nalgebra::center(&coco17[coco::LEFT_SHOULDER], &coco17[coco::RIGHT_SHOULDER]);
        out.push(shoulders + up * 80.0);
        out.push(coco17[coco::NOSE] + up * 110.0 - ahead * 60.0);
        out.extend(foot(coco::LEFT_ANKLE, 1.0));
        out.extend(foot(coco::RIGHT_ANKLE, -1.0));
        out
    }

    /// The people of the Shelf test scene in BODY_25B.
    pub(crate) fn people() -> Vec<Vec<Point3<f64>>> {
        shelf_people().iter().map(body25b_of).collect()
    }

    /// Every person seen by every camera, exactly, at confidence 0.9; the
    /// order of people differs from view to view (matching is by place).
    pub(crate) fn source_frame(rig: &Rig, people: &[Vec<Point3<f64>>], number: u64) -> Frame {
        let mut views = exact_views(rig, people, 0.9);
        for (v, poses) in views.iter_mut().enumerate() {
            poses.rotate_left(v % people.len().max(1));
        }
        Frame { number, views }
    }

    /// Where [`source_frame`] puts person `p` of `n` in view `v`.
    fn index_in_view(v: usize, p: usize, n: usize) -> usize {
        (p + n - v % n) % n
    }

    /// The fused pose of a person: the truth's COCO-17 joints.
    fn fused(joints: &[Point3<f64>], track_id: Option<u64>) -> Pose3d {
        let keypoints =
            joints[..17].iter().map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 });
        Pose3d { keypoints: keypoints.collect(), score: 0.8, track_id }
    }

    fn all_fused(people: &[Vec<Point3<f64>>]) -> Vec<Pose3d> {
        people.iter().enumerate().map(|(i, p)| fused(p, Some(i as u64 + 7))).collect()
    }

    fn distance(k: &Keypoint3d, x: &Point3<f64>) -> f64 {
        (Point3::new(k.x, k.y, k.z) - x).norm()
    }

    fn complete(frame: &Frame, fused: &[Pose3d]) -> Vec<Pose3d> {
        let config = FullSkeletonConfig::default();
        complete_frame(&shelf_rig(), Skeleton::Body25B, &frame.views, fused, &config).unwrap()
    }

    #[test]
    fn extra_joints_are_recovered_without_noise_and_the_fused_ones_copied() {
        let rig = shelf_rig();
        let people = people();
        let fused = all_fused(&people);
        let out = complete(&source_frame(&rig, &people, 0), &fused);
        assert_eq!(out.len(), people.len());
        for ((got, truth), f) in out.iter().zip(&people).zip(&fused) {
            assert_eq!(got.keypoints.len(), 25);
            assert_eq!(got.keypoints[..17], f.keypoints[..], "COCO-17 joints are the fused ones");
            assert_eq!((got.score, got.track_id), (f.score, f.track_id));
            for (j, (k, x)) in got.keypoints.iter().zip(truth).enumerate().skip(17) {
                assert!(distance(k, x) < 1.0, "joint {j}: {} mm", distance(k, x));
                assert!((k.confidence - 0.9).abs() < 1e-12, "mean of the views' confidences");
            }
        }
    }

    #[test]
    fn a_wrong_view_is_dropped() {
        let rig = shelf_rig();
        let people = people();
        let mut frame = source_frame(&rig, &people, 0);
        // Camera 2's detection of person 0 puts the left heel 60 px off.
        frame.views[2][index_in_view(2, 0, people.len())].keypoints[L_HEEL].x += 60.0;
        let out = complete(&frame, &all_fused(&people));
        let heel = &out[0].keypoints[L_HEEL];
        assert!(heel.confidence > 0.0);
        assert!(distance(heel, &people[0][L_HEEL]) < 1.0, "{}", distance(heel, &people[0][L_HEEL]));
    }

    #[test]
    fn a_joint_fewer_than_two_views_saw_is_absent() {
        let rig = shelf_rig();
        let people = people();
        let mut frame = source_frame(&rig, &people, 0);
        // Person 1's left big toe: one view sees it, one more below the
        // confidence threshold, the rest not at all.
        for (v, view) in frame.views.iter_mut().enumerate() {
            let k = &mut view[index_in_view(v, 1, people.len())].keypoints[L_BIG_TOE];
            match v {
                0 => {}
                1 => k.confidence = 0.2,
                _ => *k = Keypoint2d::MISSING,
            }
        }
        let out = complete(&frame, &all_fused(&people));
        assert_eq!(out[1].keypoints[L_BIG_TOE], Keypoint3d::default(), "absent: confidence 0");
        assert!(distance(&out[1].keypoints[L_HEEL], &people[1][L_HEEL]) < 1.0, "others placed");
    }

    #[test]
    fn a_far_off_detection_is_rejected_by_the_bound() {
        let rig = shelf_rig();
        let mut people = people();
        let ankle = people[2][coco::RIGHT_ANKLE];
        // Every view agrees on a "heel" 120 mm behind the ankle (within the
        // 200 mm bound), or on one 500 mm away (a wrong detection).
        for (offset, placed) in [(120.0, true), (500.0, false)] {
            people[2][R_HEEL] = ankle + Vector3::new(0.0, -offset, 0.0);
            let out = complete(&source_frame(&rig, &people, 0), &all_fused(&people));
            let heel = &out[2].keypoints[R_HEEL];
            assert_eq!(heel.confidence > 0.0, placed, "{offset} mm from the ankle");
            if placed {
                assert!(distance(heel, &people[2][R_HEEL]) < 1.0);
            }
        }
    }

    #[test]
    fn a_fused_person_no_detection_supports_has_no_extra_joints() {
        let rig = shelf_rig();
        let people = people();
        let mut fused = all_fused(&people);
        // A ghost 3 m from everyone.
        let ghost: Vec<Point3<f64>> =
            people[0].iter().map(|p| p + Vector3::new(3000.0, 0.0, 0.0)).collect();
        fused.push(self::fused(&ghost, None));
        let out = complete(&source_frame(&rig, &people, 0), &fused);
        assert!(out[3].keypoints[17..].iter().all(|k| *k == Keypoint3d::default()));
        assert_eq!(out[3].keypoints[..17], fused[3].keypoints[..]);
        assert!(distance(&out[0].keypoints[NECK], &people[0][NECK]) < 1.0);
        assert!(distance(&out[0].keypoints[HEAD], &people[0][HEAD]) < 1.0);
    }

    #[test]
    fn coco17_input_gives_the_fused_poses_back_unchanged() {
        let rig = shelf_rig();
        let people = people();
        let frame = source_frame(&rig, &people, 0);
        let coco_views = frame.to_coco17(Skeleton::Body25B).unwrap().views;
        let fused = all_fused(&people);
        let config = FullSkeletonConfig::default();
        let out = complete_frame(&rig, Skeleton::Coco17, &coco_views, &fused, &config).unwrap();
        assert_eq!(out, fused);
    }

    #[test]
    fn other_joint_sets_put_the_coco_joints_in_their_places() {
        // BODY_25 from the same people: its own order, neck at 1, mid-hip at 8.
        let rig = shelf_rig();
        let people = people();
        let names = Skeleton::Body25.joint_names();
        let b25b = Skeleton::Body25B.joint_names();
        let by_name = |joints: &Vec<Point3<f64>>| -> Vec<Point3<f64>> {
            names
                .iter()
                .map(|n| match b25b.iter().position(|m| m == n) {
                    Some(i) => joints[i],
                    // BODY_25's mid-hip, which BODY_25B lacks.
                    None => nalgebra::center(&joints[coco::LEFT_HIP], &joints[coco::RIGHT_HIP]),
                })
                .collect()
        };
        let body25: Vec<Vec<Point3<f64>>> = people.iter().map(by_name).collect();
        let frame = source_frame(&rig, &body25, 0);
        let fused = all_fused(&people);
        let config = FullSkeletonConfig::default();
        let out = complete_frame(&rig, Skeleton::Body25, &frame.views, &fused, &config).unwrap();
        for (got, truth) in out.iter().zip(&body25) {
            assert_eq!(got.keypoints.len(), 25);
            for (j, x) in truth.iter().enumerate() {
                assert!(distance(&got.keypoints[j], x) < 1.0, "{}", names[j]);
            }
        }
    }

    #[test]
    fn every_joint_beyond_coco17_has_an_anchor() {
        for sk in ALL_SKELETONS.iter().filter(|s| s.is_detector_set()) {
            let coco_at = sk.coco17_source_indices().unwrap();
            for (j, name) in sk.joint_names().iter().enumerate() {
                assert_eq!(anchor_of(name).is_some(), !coco_at.contains(&j), "{sk}: {name}");
            }
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let rig = shelf_rig();
        let people = people();
        let mut frame = source_frame(&rig, &people, 0);
        let fused = all_fused(&people);
        let c = FullSkeletonConfig::default();
        let err = complete_frame(&rig, Skeleton::Tum14, &frame.views, &fused, &c).unwrap_err();
        assert!(err.to_string().contains("tum14"), "{err}");
        let err = complete_frame(&rig, Skeleton::Body25B, &frame.views[..2], &fused, &c);
        assert_eq!(err, Err(FullSkeletonError::ViewCount { views: 2, cameras: 5 }));
        let err = complete_frame(&rig, Skeleton::Body25B, &frame.views, &fused[..0], &c);
        assert_eq!(err, Ok(Vec::new()));
        frame.views[3][1].keypoints.truncate(17); // any person of camera 3
        let err = complete_frame(&rig, Skeleton::Body25B, &frame.views, &fused, &c).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("camera \"3\"") && text.contains("person 1"), "{text}");
    }
}
