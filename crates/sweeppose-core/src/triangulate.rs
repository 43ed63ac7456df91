//! The baseline a triangulation toolkit gives its users: greedy cross-view
//! matching of 2D poses, then confidence-weighted triangulation of each match.
//!
//! Matching: for every pair of poses in two different views, each joint both
//! see is triangulated from the two rays and the pair costs the mean of the
//! reprojection errors (px). Pairs are taken cheapest first, below a gate,
//! and merged into groups as long as a group holds at most one pose per view
//! (union of the two groups). Each group of two or more views becomes one 3D
//! pose: per joint, the point nearest to all its rays in the least-squares
//! sense, each ray weighted by its 2D confidence; a joint seen by fewer than
//! two views is missing (confidence 0, placed at the pose's centroid so no
//! coordinate is ever NaN). No plane sweep, no networks: it is what the
//! method is measured against.

use crate::camera::{Camera, Undistortion};
use crate::pose::{Frame, Frame3d, Keypoint2d, Keypoint3d, Pose3d};
use crate::rig::Rig;
use crate::union_find::one_per_camera;
use nalgebra::{Matrix3, Point2, Point3, Vector3};

/// How poses are matched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangulationConfig {
    /// Largest mean reprojection error (px) of a pair of poses that match.
    pub gate_px: f64,
    /// Fewest joints two poses must share to be compared.
    pub min_shared_joints: usize,
}

impl Default for TriangulationConfig {
    fn default() -> Self {
        TriangulationConfig { gate_px: 25.0, min_shared_joints: 5 }
    }
}

/// A ray from a camera centre through a detected joint, world mm.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ray {
    pub(crate) origin: Point3<f64>,
    pub(crate) dir: Vector3<f64>,
    pub(crate) weight: f64,
}

impl Ray {
    /// The ray of keypoint `k` of camera `cam` (exact undistortion), weighted
    /// by its confidence; `None` when `k` is missing.
    pub(crate) fn through(cam: &Camera, k: &Keypoint2d) -> Option<Ray> {
        k.is_present().then(|| {
            let far = cam.back_project(&Point2::new(k.x, k.y), 1000.0, Undistortion::Exact);
            Ray { origin: cam.center, dir: (far - cam.center).normalize(), weight: k.confidence }
        })
    }
}

/// The rays of every joint of every pose: `[view][pose][joint]`.
fn rays(rig: &Rig, frame: &Frame) -> Vec<Vec<Vec<Option<Ray>>>> {
    frame
        .views
        .iter()
        .zip(&rig.cameras)
        .map(|(poses, cam)| {
            poses
                .iter()
                .map(|p| p.keypoints.iter().map(|k| Ray::through(cam, k)).collect())
                .collect()
        })
        .collect()
}

/// The point nearest to `rays` in the weighted least-squares sense; `None`
/// for fewer than two rays or (near-)parallel ones.
pub(crate) fn nearest_point(rays: &[Ray]) -> Option<Point3<f64>> {
    if rays.len() < 2 {
        return None;
    }
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for r in rays {
        let m = Matrix3::identity() - r.dir * r.dir.transpose();
        let w = r.weight.max(1e-6);
        a += w * m;
        b += w * m * r.origin.coords;
    }
    // Parallel rays leave A singular along their direction.
    let det = a.determinant();
    if det.abs() < 1e-9 * a.norm().powi(3).max(1e-12) {
        return None;
    }
    a.try_inverse().map(|inv| Point3::from(inv * b))
}

/// Mean reprojection error (px) of two poses' shared joints triangulated
/// from their two rays; `None` if they share too few joints.
fn pair_cost(
    rig: &Rig,
    frame: &Frame,
    rays: &[Vec<Vec<Option<Ray>>>],
    (va, pa): (usize, usize),
    (vb, pb): (usize, usize),
    config: &TriangulationConfig,
) -> Option<f64> {
    let (ka, kb) = (&frame.views[va][pa].keypoints, &frame.views[vb][pb].keypoints);
    let (mut sum, mut n) = (0.0, 0usize);
    for j in 0..ka.len().min(kb.len()) {
        let (Some(ra), Some(rb)) = (rays[va][pa][j], rays[vb][pb][j]) else { continue };
        let Some(x) = nearest_point(&[ra, rb]) else { continue };
        let (qa, qb) = (rig.cameras[va].project(&x), rig.cameras[vb].project(&x));
        if !(qa.in_front && qb.in_front) {
            return None;
        }
        sum += (qa.pixel - Point2::new(ka[j].x, ka[j].y)).norm();
        sum += (qb.pixel - Point2::new(kb[j].x, kb[j].y)).norm();
        n += 2;
    }
    (n / 2 >= config.min_shared_joints).then(|| sum / n as f64)
}

/// The 3D poses of one frame by greedy matching and triangulation.
pub fn triangulate_frame(rig: &Rig, frame: &Frame, config: &TriangulationConfig) -> Frame3d {
    let rays = rays(rig, frame);
    let nodes: Vec<(usize, usize)> = frame
        .views
        .iter()
        .enumerate()
        .flat_map(|(v, poses)| (0..poses.len()).map(move |p| (v, p)))
        .collect();
    let mut pairs = Vec::new();
    for (i, &a) in nodes.iter().enumerate() {
        for (j, &b) in nodes.iter().enumerate().skip(i + 1) {
            if a.0 == b.0 {
                continue;
            }
            if let Some(c) = pair_cost(rig, frame, &rays, a, b, config)
                && c <= config.gate_px
            {
                pairs.push((c, i, j));
            }
        }
    }
    let cameras: Vec<usize> = nodes.iter().map(|&(v, _)| v).collect();
    let mut sets = one_per_camera(&cameras, pairs);
    let mut groups: std::collections::BTreeMap<usize, Vec<(usize, usize)>> = Default::default();
    for (i, &n) in nodes.iter().enumerate() {
        let r = sets.find(i);
        groups.entry(r).or_default().push(n);
    }
    let joints = frame.views.iter().flatten().map(|p| p.keypoints.len()).max().unwrap_or(0);
    let mut poses = Vec::new();
    for members in groups.values().filter(|m| m.len() >= 2) {
        let mut points: Vec<Option<(Point3<f64>, f64)>> = Vec::with_capacity(joints);
        for j in 0..joints {
            let rs: Vec<Ray> =
                members.iter().filter_map(|&(v, p)| rays[v][p].get(j).copied().flatten()).collect();
            let conf = rs.iter().map(|r| r.weight).sum::<f64>() / members.len() as f64;
            points.push(nearest_point(&rs).map(|x| (x, conf)));
        }
        let present: Vec<Point3<f64>> = points.iter().flatten().map(|(x, _)| *x).collect();
        if present.is_empty() {
            continue;
        }
        let centroid = Point3::from(
            present.iter().map(|p| p.coords).sum::<Vector3<f64>>() / present.len() as f64,
        );
        let keypoints: Vec<Keypoint3d> = points
            .iter()
            .map(|p| match p {
                Some((x, c)) => Keypoint3d { x: x.x, y: x.y, z: x.z, confidence: *c },
                None => Keypoint3d { x: centroid.x, y: centroid.y, z: centroid.z, confidence: 0.0 },
            })
            .collect();
        let score = keypoints.iter().map(|k| k.confidence).sum::<f64>() / keypoints.len() as f64;
        poses.push(Pose3d { keypoints, score, track_id: None });
    }
    Frame3d { number: frame.number, poses }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{ObserveParams, observe};
    use crate::test_support::{shelf_people, shelf_rig};
    use rand::SeedableRng;

    #[test]
    fn rays_meet_at_the_point() {
        let x = Point3::new(100.0, -200.0, 900.0);
        let ray = |o: Point3<f64>| Ray { origin: o, dir: (x - o).normalize(), weight: 1.0 };
        let r = [ray(Point3::new(0.0, 0.0, 0.0)), ray(Point3::new(3000.0, 0.0, 0.0))];
        assert!((nearest_point(&r).unwrap() - x).norm() < 1e-9);
        assert!(nearest_point(&r[..1]).is_none());
        assert!(nearest_point(&[r[0], r[0]]).is_none());
    }

    #[test]
    fn every_person_is_found_once_from_clean_views() {
        let rig = shelf_rig();
        let people = shelf_people();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (frame, _) = observe(&rig, &people, &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
        let out = triangulate_frame(&rig, &frame, &TriangulationConfig::default());
        assert_eq!(out.poses.len(), people.len());
        for truth in &people {
            let best = out
                .poses
                .iter()
                .map(|p| {
                    p.keypoints
                        .iter()
                        .zip(truth)
                        .map(|(k, g)| (Point3::new(k.x, k.y, k.z) - g).norm())
                        .sum::<f64>()
                        / 17.0
                })
                .fold(f64::INFINITY, f64::min);
            assert!(best < 30.0, "best {best}");
        }
        assert!(out.poses.iter().flat_map(|p| &p.keypoints).all(|k| k.x.is_finite()));
    }
}
