//! The sweep from the target views that matter: on a rig of many cameras a
//! person seen by all of them needs not be swept from every one. The
//! estimator sweeps the detections of `K` seed cameras first, spread over the
//! rig; a detection of another camera becomes a target only where none of
//! the seeds' 3D poses reprojects onto it (a person the seeds missed, or saw
//! badly). The person stage, the dearest one, then runs about `K` times per
//! person instead of once per camera that sees them, and fusion and the
//! refinement still use every camera's detections through the poses'
//! support. Opt-in through [`crate::SweepConfig::target_views`]; the
//! options turn it on above [`crate::options::LARGE_RIG_CAMERAS`].
//!
//! The seeds are chosen once per rig by farthest-point sampling on the
//! camera centres from the first camera: every part of the rig has a seed
//! near it, so every part of the scene is seen by one. Ties go to the lower
//! rig index.

use crate::config::FusionConfig;
use crate::fuse::{ViewPose, average, cluster, nearest_supporting};
use crate::pose::Frame;
use crate::retriangulate::{ViewAgreement, refine};
use crate::rig::Rig;

/// How many seed poses must agree in 3D (one fusion group) before their
/// person explains detections. One is not enough: a pose at a wrong depth
/// still reprojects onto the detections of the cameras beside its target (a
/// small baseline hardly sees depth), and those would never be swept; two
/// seeds far apart rarely share one wrong depth.
pub const EXPLAIN_VOTES: usize = 2;

/// Whether each camera of the rig is a seed: all of them without `k` or
/// with `k` at least the rig's cameras, else `k` (see the module doc).
pub fn seed_cameras(rig: &Rig, k: Option<usize>) -> Vec<bool> {
    let n = rig.len();
    let Some(k) = k.filter(|&k| k < n) else {
        return vec![true; n];
    };
    let mut seed = vec![false; n];
    // Distance of each camera to its nearest seed so far.
    let mut nearest = vec![f64::INFINITY; n];
    let mut next = 0;
    for _ in 0..k {
        seed[next] = true;
        let chosen = rig.cameras[next].center;
        for (c, d) in nearest.iter_mut().enumerate() {
            *d = d.min((rig.cameras[c].center - chosen).norm());
        }
        // The camera farthest from every seed; the first such on ties.
        next = (0..n)
            .filter(|&c| !seed[c])
            .fold(None, |best: Option<usize>, c| match best {
                Some(b) if nearest[b] >= nearest[c] => Some(b),
                _ => Some(c),
            })
            .unwrap_or(next);
    }
    seed
}

/// Per view, per detection of `frame`: whether the seed poses explain it.
/// The poses are grouped and averaged as fusion does them; each group of at
/// least [`EXPLAIN_VOTES`] poses, refined from every camera's detections
/// where `fusion.refine` is on (as the fused person will be), explains in
/// each camera the nearest detection within `fusion.support_px` of its
/// reprojection, unless that detection sees a joint the person lacks (the
/// seeds all missed it): swept, it brings the joint in.
pub fn explained(
    rig: &Rig,
    frame: &Frame,
    poses: &[ViewPose],
    fusion: &FusionConfig,
    refine_max_move_mm: f64,
) -> Vec<Vec<bool>> {
    let views = &frame.views[..frame.views.len().min(rig.len())];
    let mut out: Vec<Vec<bool>> = views.iter().map(|poses| vec![false; poses.len()]).collect();
    let mut errors = Vec::new();
    for group in cluster(poses, fusion.threshold_mm) {
        if group.len() < EXPLAIN_VOTES {
            continue;
        }
        let members: Vec<&ViewPose> = group.iter().map(|&i| &poses[i]).collect();
        let mut person = average(rig, &members, fusion.weighting);
        if fusion.refine {
            person = refine(
                rig,
                frame,
                &person,
                fusion.support_px,
                refine_max_move_mm,
                &ViewAgreement::default(),
            );
        }
        for ((cam, detections), out) in rig.cameras.iter().zip(views).zip(&mut out) {
            let support = fusion.support_px;
            let nearest =
                nearest_supporting(cam, &person.keypoints, detections, support, &mut errors);
            if let Some((n, _)) = nearest {
                let lacks = person
                    .keypoints
                    .iter()
                    .zip(&detections[n].keypoints)
                    .any(|(k, d)| k.confidence <= 0.0 && d.is_present());
                out[n] |= !lacks;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::ring_camera as ring;

    #[test]
    fn the_seeds_spread_over_the_ring_and_are_all_without_k() {
        // Eight cameras, 45 degrees apart: four seeds are every other one.
        let rig = Rig::new((0..8).map(|i| ring(45.0 * i as f64)).collect());
        let four = seed_cameras(&rig, Some(4));
        assert_eq!(four, [true, false, true, false, true, false, true, false]);
        let two = seed_cameras(&rig, Some(2));
        assert_eq!(two.iter().filter(|&&s| s).count(), 2);
        assert!(two[0] && two[4], "the second seed faces the first: {two:?}");
        assert_eq!(seed_cameras(&rig, None), vec![true; 8]);
        assert_eq!(seed_cameras(&rig, Some(8)), vec![true; 8]);
        assert_eq!(seed_cameras(&rig, Some(20)), vec![true; 8]);
    }

    /// A detection one person explains stays explained when another
    /// person, who lacks a joint it sees, finds it nearest too; that other
    /// person alone does not explain it.
    #[test]
    fn a_detection_stays_explained_whoever_else_finds_it_nearest() {
        use crate::pose::Pose3d;
        use crate::test_support::{exact_views, shelf_people, shelf_rig};
        let rig = shelf_rig();
        let a = shelf_people()[0];
        let frame = Frame { number: 0, views: exact_views(&rig, &[a], 0.9) };
        // B: A pushed 400 mm along camera 0's rays (the same picture there,
        // another person in 3D), without a nose.
        let c0 = rig.cameras[0].center;
        let pushed: Vec<_> = a.iter().map(|x| x + (x - c0).normalize() * 400.0).collect();
        let mut b = Pose3d::certain(&pushed, None);
        b.keypoints[0].confidence = 0.0;
        let a = Pose3d::certain(&a, None);
        let view = |camera, pose: &Pose3d| ViewPose { camera, pose: pose.clone(), support: vec![] };
        let poses = [view(1, &a), view(2, &a), view(3, &b), view(4, &b)];
        let fusion = FusionConfig { refine: false, ..FusionConfig::default() };
        assert!(explained(&rig, &frame, &poses, &fusion, 100.0)[0][0], "A explains it");
        assert!(!explained(&rig, &frame, &poses[2..], &fusion, 100.0)[0][0], "B alone does not");
    }
}
