//! The joint stage on the views that matter: after the person stage, a
//! frame's target poses grouped into persons by where their person depths
//! put them, and only each person's best K go on to the joint stage (its
//! score volumes and JointNet), which is most of a frame's work
//! (docs/performance.md). Opt-in through [`crate::SweepConfig::joint_views`].

use nalgebra::{Point2, Point3, Vector2, Vector3};

use crate::camera::Undistortion;
use crate::pose::Frame;
use crate::rig::Rig;
use crate::skeleton::coco;
use crate::softargmax::DepthReading;
use crate::union_find::one_per_camera;

/// Targets whose person depths put them within this distance (mm, between
/// the back-projected hips) are one person to [`best_views`]: a
/// person depth a few planes off moves the point by 100-200 mm, and people
/// stand farther apart than this.
const PERSON_GROUP_MM: f64 = 400.0;

/// What [`best_views`] makes of one target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Choice {
    /// One of its person's best `k` views: on to the joint stage.
    Kept,
    /// Its person has `k` better views.
    Left,
    /// The only target of its person: no other view's person depth puts a
    /// person where its own does (kept, unless the caller knows better).
    Alone,
}

/// Which of `targets` go on to the joint stage with at most `k` views per
/// person. Targets are grouped into persons by where their person depth
/// puts them: the hips' midpoint (else the mean of the placed joints)
/// back-projected at that depth; pairs nearest first, within
/// [`PERSON_GROUP_MM`], joined while a group holds one target per camera.
/// In each group the target with the largest quality (sum of 2D confidences
/// times person-depth peak) is kept, then, until `k` are, the one whose
/// quality times spread is largest, spread being how far from parallel its
/// camera's ray to the person is to the nearest ray already kept: a joint's
/// relative depth errs along its camera's ray, so views at right angles
/// cancel each other's errors where views side by side repeat them (Shelf,
/// K = 3: MPJPE 10.8 mm against 11.9 taking quality alone, 10.3 with every
/// view). Two people closer than the radius
/// whose views complement each other could be taken for one: the
/// one-per-camera rule keeps that to people that no camera sees both of.
pub(crate) fn best_views(
    rig: &Rig,
    undistortion: Undistortion,
    frame: &Frame,
    (targets, depths, readings): (&[(usize, usize)], &[f64], &[DepthReading]),
    k: usize,
) -> Vec<Choice> {
    let roots: Vec<Option<Point3<f64>>> = targets
        .iter()
        .zip(depths)
        .map(|(&(t, n), &depth)| {
            let kp = &frame.views[t][n].keypoints;
            let hips = [coco::LEFT_HIP, coco::RIGHT_HIP].map(|j| kp[j]);
            let pixels: Vec<Point2<f64>> = if hips.iter().all(|h| h.is_present()) {
                hips.iter().map(|h| Point2::new(h.x, h.y)).collect()
            } else {
                kp.iter().filter(|k| k.is_present()).map(|k| Point2::new(k.x, k.y)).collect()
            };
            if pixels.is_empty() {
                return None;
            }
            let c = pixels.iter().map(|p| p.coords).sum::<Vector2<f64>>() / pixels.len() as f64;
            Some(rig.cameras[t].back_project(&Point2::from(c), depth, undistortion))
        })
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..targets.len() {
        for j in i + 1..targets.len() {
            if let (Some(a), Some(b)) = (roots[i], roots[j]) {
                let d = (a - b).norm();
                if d <= PERSON_GROUP_MM {
                    pairs.push((d, i, j));
                }
            }
        }
    }
    let cameras: Vec<usize> = targets.iter().map(|&(t, _)| t).collect();
    let mut sets = one_per_camera(&cameras, pairs);
    let quality: Vec<f64> = targets
        .iter()
        .zip(readings)
        .map(|(&(t, n), r)| {
            let conf: f64 = frame.views[t][n].keypoints.iter().map(|k| k.confidence).sum();
            conf * r.peak
        })
        .collect();
    let mut keep = vec![Choice::Left; targets.len()];
    let ray = |i: usize| -> Option<Vector3<f64>> {
        let root = roots[i]?;
        Some((root - rig.cameras[targets[i].0].center).normalize())
    };
    for mut group in sets.groups() {
        if let [alone] = group[..] {
            keep[alone] = Choice::Alone;
            continue;
        }
        group.sort_by(|&a, &b| quality[b].total_cmp(&quality[a]));
        let mut taken: Vec<usize> = vec![group[0]];
        while taken.len() < k.max(1) && taken.len() < group.len() {
            let score = |i: usize| {
                // How far from parallel (either way) its ray is to the
                // nearest of those taken: 1 at right angles, 0 in line.
                let spread = taken
                    .iter()
                    .filter_map(|&t| Some(1.0 - ray(i)?.dot(&ray(t)?).abs()))
                    .fold(1.0, f64::min);
                quality[i] * spread
            };
            let next = group
                .iter()
                .copied()
                .filter(|i| !taken.contains(i))
                .max_by(|&a, &b| score(a).total_cmp(&score(b)));
            match next {
                Some(i) => taken.push(i),
                None => break,
            }
        }
        for i in taken {
            keep[i] = Choice::Kept;
        }
    }
    keep
}
