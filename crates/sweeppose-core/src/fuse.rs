//! Fusion: merging the per-view 3D poses of one frame into one pose per person.
//!
//! Every target view yields a 3D pose per 2D detection, so each person appears
//! once per camera that saw them. Poses are clustered by single linkage on the
//! mean per-joint distance (joints present in both), cut at a threshold
//! (PAPER-NOTES §6); each cluster is averaged. Unlike the release, clusters
//! supported by fewer than `min_views` cameras are dropped by default: a
//! person seen by one camera has no cross-view evidence and is usually a
//! far-off ghost. A camera supports a cluster when it is a member's target
//! view or when a member's 3D pose reprojects onto one of its detections
//! ([`ViewPose::support`], computed by `estimate`).

use crate::config::{FusionConfig, FusionWeighting};
use crate::pose::{Keypoint3d, Pose3d, mean_shared_joint_distance_mm};
use crate::rig::Rig;
use crate::skeleton::coco;
use crate::union_find::UnionFind;
use nalgebra::{Point3, Vector3};

/// A 3D pose estimated from one target view.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPose {
    /// The target camera (index into the rig).
    pub camera: usize,
    pub pose: Pose3d,
    /// Cameras whose detections agree with this pose, the target included
    /// (sorted rig indices).
    pub support: Vec<usize>,
}

/// The median pixel distance between a 3D pose's reprojection into `cam` and
/// a detection there, over the joints placed in both and in front of the
/// camera; `None` with fewer than 4 such joints (a few could agree by
/// chance). `scratch` is reused between calls.
pub fn reprojection_median_px(
    cam: &crate::camera::Camera,
    keypoints: &[Keypoint3d],
    detection: &crate::pose::Pose2d,
    scratch: &mut Vec<f64>,
) -> Option<f64> {
    scratch.clear();
    for (k, d) in keypoints.iter().zip(&detection.keypoints) {
        if k.confidence > 0.0 && d.is_present() {
            let p = cam.project(&Point3::new(k.x, k.y, k.z));
            if p.in_front {
                scratch.push((p.pixel.x - d.x).hypot(p.pixel.y - d.y));
            }
        }
    }
    if scratch.len() < 4 {
        return None;
    }
    let mid = scratch.len() / 2;
    let (_, median, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*median)
}

/// In `cam`, the detection onto which `keypoints` reproject nearest
/// ([`reprojection_median_px`]) and that error, if it is at most
/// `support_px`; the first of equals. A pose's support in one camera, as
/// refinement (`retriangulate::refine`) and the seed cameras
/// (`target_views::explained`) both read it.
pub fn nearest_supporting(
    cam: &crate::camera::Camera,
    keypoints: &[Keypoint3d],
    detections: &[crate::pose::Pose2d],
    support_px: f64,
    scratch: &mut Vec<f64>,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for (i, detection) in detections.iter().enumerate() {
        let Some(e) = reprojection_median_px(cam, keypoints, detection, scratch) else {
            continue;
        };
        if e <= support_px && best.is_none_or(|(_, b)| e < b) {
            best = Some((i, e));
        }
    }
    best
}

/// Single-linkage clusters at `threshold_mm`: the connected components of
/// "distance <= threshold", which is what cutting the single-linkage tree
/// at that height gives. Clusters are listed by their first member.
pub fn cluster(poses: &[ViewPose], threshold_mm: f64) -> Vec<Vec<usize>> {
    let n = poses.len();
    let mut sets = UnionFind::new(n);
    for i in 0..n {
        for j in i + 1..n {
            // Fusion's rule for poses sharing no joint: infinitely far apart,
            // so only an infinite threshold joins them.
            let d =
                mean_shared_joint_distance_mm(&poses[i].pose.keypoints, &poses[j].pose.keypoints)
                    .unwrap_or(f64::INFINITY);
            if d <= threshold_mm {
                sets.union(i, j);
            }
        }
    }
    sets.groups()
}

/// The release's view weight: `90° - a`, `a` the angle between the torso
/// normal and the ray from the camera to the mid-shoulder, folded to [0°, 90°].
/// Frontal and back views weigh most. 0 when the torso is incomplete.
pub fn camera_angle_weight(pose: &Pose3d, camera_center: &Point3<f64>) -> f64 {
    let k = &pose.keypoints;
    let needed = [coco::LEFT_SHOULDER, coco::RIGHT_SHOULDER, coco::LEFT_HIP, coco::RIGHT_HIP];
    if needed.iter().any(|&j| k[j].confidence <= 0.0) {
        return 0.0;
    }
    let v = |j: usize| Vector3::new(k[j].x, k[j].y, k[j].z);
    let mid_sho = (v(coco::LEFT_SHOULDER) + v(coco::RIGHT_SHOULDER)) / 2.0;
    let mid_hip = (v(coco::LEFT_HIP) + v(coco::RIGHT_HIP)) / 2.0;
    let normal = (v(coco::RIGHT_SHOULDER) - v(coco::LEFT_SHOULDER)).cross(&(mid_hip - mid_sho));
    let ray = mid_sho - camera_center.coords;
    let denom = normal.norm() * ray.norm();
    if denom <= 0.0 {
        return 0.0;
    }
    let mut a = (normal.dot(&ray) / denom).clamp(-1.0, 1.0).acos().to_degrees();
    if a > 90.0 {
        a = 180.0 - a;
    }
    90.0 - a
}

/// Averages one cluster. Per joint, only members that placed the joint count;
/// the joint's confidence is the mean over members (missing = 0).
pub fn average(rig: &Rig, members: &[&ViewPose], weighting: FusionWeighting) -> Pose3d {
    let joints = members.first().map_or(0, |m| m.pose.keypoints.len());
    let pose_weights: Vec<f64> = match weighting {
        FusionWeighting::Confidence => vec![1.0; members.len()],
        FusionWeighting::CameraAngle => members
            .iter()
            .map(|m| camera_angle_weight(&m.pose, &rig.cameras[m.camera].center))
            .collect(),
    };
    let mut keypoints = Vec::with_capacity(joints);
    for j in 0..joints {
        let (mut sum, mut wsum, mut csum) = (Vector3::zeros(), 0.0, 0.0);
        for (m, &pw) in members.iter().zip(&pose_weights) {
            let k = &m.pose.keypoints[j];
            if k.confidence <= 0.0 {
                continue;
            }
            let w = match weighting {
                FusionWeighting::Confidence => k.confidence,
                FusionWeighting::CameraAngle => pw,
            };
            sum += Vector3::new(k.x, k.y, k.z) * w;
            wsum += w;
            csum += k.confidence;
        }
        keypoints.push(if csum <= 0.0 {
            Keypoint3d::default()
        } else if wsum > 0.0 {
            let p = sum / wsum;
            Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: csum / members.len() as f64 }
        } else {
            // Every member seen exactly side-on: fall back to a plain mean.
            let (mut s, mut n) = (Vector3::zeros(), 0.0);
            for m in members {
                let k = &m.pose.keypoints[j];
                if k.confidence > 0.0 {
                    s += Vector3::new(k.x, k.y, k.z);
                    n += 1.0;
                }
            }
            let p = s / n;
            Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: csum / members.len() as f64 }
        });
    }
    let score = if joints == 0 {
        0.0
    } else {
        keypoints.iter().map(|k| k.confidence).sum::<f64>() / joints as f64
    };
    Pose3d { keypoints, score, track_id: None }
}

/// Clusters and averages the per-view poses of one frame.
pub fn fuse(rig: &Rig, poses: &[ViewPose], config: &FusionConfig) -> Vec<Pose3d> {
    cluster(poses, config.threshold_mm)
        .into_iter()
        .filter_map(|members| {
            let mut cameras: Vec<usize> = members
                .iter()
                .flat_map(|&i| poses[i].support.iter().copied().chain([poses[i].camera]))
                .collect();
            cameras.sort_unstable();
            cameras.dedup();
            if cameras.len() < config.min_views {
                return None;
            }
            let refs: Vec<&ViewPose> = members.iter().map(|&i| &poses[i]).collect();
            Some(average(rig, &refs, config.weighting))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;
    use crate::camera::tests::test_camera;
    use crate::synth::figure::Figure;

    fn view_pose(camera: usize, fig: &Figure, offset: f64) -> ViewPose {
        let keypoints = fig
            .joints()
            .iter()
            .map(|p| Keypoint3d { x: p.x + offset, y: p.y, z: p.z, confidence: 0.8 })
            .collect();
        ViewPose {
            camera,
            pose: Pose3d { keypoints, score: 0.8, track_id: None },
            support: vec![camera],
        }
    }

    fn rig(n: usize) -> Rig {
        Rig::new((0..n).map(|_| test_camera(Distortion::NONE)).collect())
    }

    #[test]
    fn duplicates_merge_and_single_view_ghosts_drop() {
        let a = Figure::standing(0.0, 0.0, 0.0);
        let b = Figure::standing(2000.0, 0.0, 1.0);
        let ghost = Figure::standing(-9000.0, 4000.0, 0.0);
        let poses = vec![
            view_pose(0, &a, 0.0),
            view_pose(1, &a, 20.0),
            view_pose(2, &a, -10.0),
            view_pose(0, &b, 0.0),
            view_pose(1, &b, 30.0),
            view_pose(2, &ghost, 0.0),
        ];
        let config = FusionConfig { threshold_mm: 100.0, ..Default::default() };
        let fused = fuse(&rig(3), &poses, &config);
        assert_eq!(fused.len(), 2, "two people, ghost dropped");
        // A lone view pose that another camera's detections support is kept.
        let mut supported = poses.clone();
        supported[5].support = vec![0, 2];
        assert_eq!(fuse(&rig(3), &supported, &config).len(), 3);
        // Confidence-weighted mean of offsets 0, 20, -10 is 10/3 mm.
        let expected = a.joints()[0].x + 10.0 / 3.0;
        assert!((fused[0].keypoints[0].x - expected).abs() < 1e-9);
        let keep_all = FusionConfig { min_views: 1, ..config };
        assert_eq!(fuse(&rig(3), &poses, &keep_all).len(), 3);
    }

    #[test]
    fn single_linkage_chains() {
        let a = Figure::standing(0.0, 0.0, 0.0);
        // 0 - 80 - 160: neighbours within 100 chain into one cluster.
        let poses = vec![view_pose(0, &a, 0.0), view_pose(1, &a, 80.0), view_pose(2, &a, 160.0)];
        assert_eq!(cluster(&poses, 100.0).len(), 1);
        assert_eq!(cluster(&poses, 50.0).len(), 3);
    }

    #[test]
    fn poses_sharing_no_joint_join_only_at_an_infinite_threshold() {
        let a = Figure::standing(0.0, 0.0, 0.0);
        let (mut p0, mut p1) = (view_pose(0, &a, 0.0), view_pose(1, &a, 0.0));
        for k in &mut p0.pose.keypoints[..8] {
            k.confidence = 0.0;
        }
        for k in &mut p1.pose.keypoints[8..] {
            k.confidence = 0.0;
        }
        let poses = [p0, p1];
        assert_eq!(cluster(&poses, 1e12), vec![vec![0], vec![1]]);
        assert_eq!(cluster(&poses, f64::INFINITY), vec![vec![0, 1]]);
    }

    #[test]
    fn missing_joints_never_make_nan() {
        let a = Figure::standing(0.0, 0.0, 0.0);
        let mut p0 = view_pose(0, &a, 0.0);
        let mut p1 = view_pose(1, &a, 10.0);
        p0.pose.keypoints[3].confidence = 0.0;
        p1.pose.keypoints[3].confidence = 0.0;
        p1.pose.keypoints[4].confidence = 0.0;
        let fused = fuse(&rig(2), &[p0, p1], &FusionConfig::default());
        assert_eq!(fused.len(), 1);
        let k = &fused[0].keypoints;
        assert_eq!(k[3].confidence, 0.0);
        assert!(k[4].confidence > 0.0 && (k[4].x - a.joints()[4].x).abs() < 1e-9);
        assert!(k.iter().all(|k| k.x.is_finite() && k.y.is_finite() && k.z.is_finite()));
    }

    #[test]
    fn camera_angle_weight_prefers_frontal_views() {
        let fig = Figure::standing(0.0, 0.0, 0.0); // faces +y
        let pose = view_pose(0, &fig, 0.0).pose;
        let front = camera_angle_weight(&pose, &Point3::new(0.0, 5000.0, 1400.0));
        let side = camera_angle_weight(&pose, &Point3::new(5000.0, 0.0, 1400.0));
        assert!(front > 80.0, "{front}");
        assert!(side < 10.0, "{side}");
    }
}
