//! Re-triangulation of a person's joints from the detections that support
//! it, robust to a wrong view: what refinement and the full-skeleton stage
//! share.
//!
//! Owns:
//! - **Sights** (`Sight`): one supporting view's detection of one joint, a
//!   ray weighted by its confidence, taken only above
//!   [`ViewAgreement::min_confidence`].
//! - **Agreement** (`robust_point`): the confidence-weighted least-squares
//!   point of the sights' rays (`triangulate`; one copy of that math).
//!   Residuals are reprojection errors over the person's size in each view
//!   (`person_size`), so that one setting serves a person near the camera
//!   and one far from it. While the views disagree (mean residual above
//!   [`ViewAgreement::outlier_residual`]), the view whose leaving makes the
//!   others agree best is wrong, and dropped, if it lies farther than
//!   [`ViewAgreement::outlier_gap`] from their point, or farther than
//!   [`ViewAgreement::outlier_ratio`] times their own residual (a biased
//!   view among views that agree closely), and at least
//!   [`ViewAgreement::min_views_left`] others remain. Views that still disagree
//!   (mean residual above [`ViewAgreement::max_residual`]) give no point.
//! - **Refinement** ([`refine`]): a fused pose's joints re-triangulated that
//!   way from its supporting detections, each held within a bound of the
//!   network's estimate.

use nalgebra::{Point2, Point3};

use crate::camera::Camera;
use crate::pose::{Frame, Keypoint2d, Keypoint3d, Pose3d};
use crate::rig::Rig;
use crate::triangulate::{Ray, nearest_point};

/// When views agree on a joint; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewAgreement {
    /// A view's joint takes part in triangulation above this confidence.
    pub min_confidence: f64,
    /// Views whose mean residual (in units of the person's size) is above
    /// this are checked for a wrong one.
    pub outlier_residual: f64,
    /// The view whose leaving makes the others agree best is wrong, and
    /// dropped, when the point they agree on reprojects farther than this
    /// from its detection (in units of the person's size).
    pub outlier_gap: f64,
    /// The view is also wrong when that point reprojects farther than this
    /// many times the others' own mean residual from its detection (the
    /// others' residual taken as at least [`ViewAgreement::scatter_floor`]).
    pub outlier_ratio: f64,
    /// The least residual (in units of the person's size) that
    /// [`ViewAgreement::outlier_ratio`] measures from.
    pub scatter_floor: f64,
    /// A view is dropped only while at least this many others remain.
    pub min_views_left: usize,
    /// Views (the wrong ones dropped) with a larger mean residual give no
    /// point: they disagree and none of them is to blame.
    pub max_residual: f64,
}

impl Default for ViewAgreement {
    fn default() -> Self {
        ViewAgreement {
            // Pose2Sim's default likelihood threshold for triangulation:
            // OpenPose's feet below it are mostly guesses. On Pose2Sim's
            // demo it took participant 2's IK marker RMS from 34.2 to
            // 28.9 mm; Campus PCP did not move.
            min_confidence: 0.3,
            // 2 % of the person's size (8 px for a person of 400 px) is
            // about a detector's own scatter on feet and neck: views that
            // agree this well have no wrong one worth looking for.
            outlier_residual: 0.02,
            // A wrong view (another person's joint, a left/right swap) is a
            // large part of the person away; a right one is within the
            // detector's scatter of the others' point. At 5 % Pose2Sim's
            // demo lost good views (participant 1's IK marker RMS 12.6 ->
            // 16.2 mm).
            outlier_gap: 0.1,
            // A view four times farther from the others' point than they
            // are from it is biased (an occluded joint, a limb's wrong
            // edge), not scattered, even within `outlier_gap`. On Pose2Sim's
            // demo camera 2 puts participant 2's hips 7 % of the person
            // from where the other three agree within 1.2 % (Pose2Sim's own
            // triangulation leaves it out too). With it kept, participant 2
            // read 27.3 mm from Pose2Sim's triangulation; at a ratio of 4,
            // 25.6; at 5, 26.0. At 3 participant 1 lost good views (a view
            // 8 % off where the others agree within 2.4 %) and read 18.2 mm
            // for 2.9.
            outlier_ratio: 4.0,
            // 1 % of the person (4 px for a person of 400 px): views never
            // agree more closely than the detector's scatter, so a smaller
            // residual of the others is no evidence against a view.
            scatter_floor: 0.01,
            // Two views always agree up to their epipolar error, so leaving
            // one of three out proves nothing: on Campus (3 cameras) it cost
            // 1.5 to 2.5 PCP.
            min_views_left: 3,
            // 10 % (40 px for a person of 400 px; Pose2Sim's default is
            // 15 px): beyond a detector's error, views this far apart see
            // different things.
            max_residual: 0.1,
        }
    }
}

/// One supporting view's sight of a joint.
pub(crate) struct Sight {
    view: usize,
    ray: Ray,
    pixel: Keypoint2d,
    /// The person's size in that view (px), residuals are measured by.
    size: f64,
}

impl Sight {
    /// Camera `view`'s detection `k` of a joint of a person `size` px large
    /// there; `None` when missing or not above the agreement's confidence.
    pub(crate) fn new(
        rig: &Rig,
        view: usize,
        k: &Keypoint2d,
        size: f64,
        agreement: &ViewAgreement,
    ) -> Option<Sight> {
        if k.confidence <= agreement.min_confidence {
            return None;
        }
        let ray = Ray::through(&rig.cameras[view], k)?;
        Some(Sight { view, ray, pixel: *k, size })
    }

    /// The reprojection residual of `x` here, in units of the person's size;
    /// infinite for a point behind the camera (it contradicts the sight).
    fn residual(&self, rig: &Rig, x: &Point3<f64>) -> f64 {
        let q = rig.cameras[self.view].project(x);
        if q.in_front {
            (q.pixel - Point2::new(self.pixel.x, self.pixel.y)).norm() / self.size
        } else {
            f64::INFINITY
        }
    }
}

/// The size (px, bounding-box diagonal) of the placed joints of `keypoints`
/// as `cam` sees them; `None` when none is placed in front of it.
pub(crate) fn person_size(cam: &Camera, keypoints: &[Keypoint3d]) -> Option<f64> {
    diagonal(
        keypoints
            .iter()
            .filter(|k| k.confidence > 0.0)
            .map(|k| cam.project(&Point3::new(k.x, k.y, k.z)))
            .filter(|p| p.in_front)
            .map(|p| p.pixel),
    )
}

/// The diagonal of the bounding box of `pixels`; `None` for no pixel, or all
/// on one (no size to measure by).
pub(crate) fn diagonal(pixels: impl Iterator<Item = Point2<f64>>) -> Option<f64> {
    let (x0, x1, y0, y1) = pixels.fold(
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
        |(x0, x1, y0, y1), q| (x0.min(q.x), x1.max(q.x), y0.min(q.y), y1.max(q.y)),
    );
    Some((x1 - x0).hypot(y1 - y0)).filter(|s| s.is_finite() && *s > 0.0)
}

fn mean_residual<'a>(
    rig: &Rig,
    sights: impl ExactSizeIterator<Item = &'a Sight>,
    x: &Point3<f64>,
) -> f64 {
    let n = sights.len();
    sights.map(|s| s.residual(rig, x)).sum::<f64>() / n as f64
}

/// The point `sights` agree on, wrong views dropped, with the mean
/// confidence of the views it was triangulated from; `None` when fewer than
/// two views remain or they disagree (see the module doc).
pub(crate) fn robust_point(
    rig: &Rig,
    mut sights: Vec<Sight>,
    agreement: &ViewAgreement,
) -> Option<(Point3<f64>, f64)> {
    let rays = |s: &[&Sight]| -> Vec<Ray> { s.iter().map(|s| s.ray).collect() };
    let point = loop {
        let all: Vec<&Sight> = sights.iter().collect();
        let x = nearest_point(&rays(&all))?;
        let residual = mean_residual(rig, sights.iter(), &x);
        if sights.len() > agreement.min_views_left && residual > agreement.outlier_residual {
            // The view whose leaving makes the others agree best, and how
            // far it is from the point they agree on.
            let suspect = (0..sights.len())
                .filter_map(|i| {
                    let mut others = all.clone();
                    let left_out = others.swap_remove(i);
                    let y = nearest_point(&rays(&others))?;
                    let rest = mean_residual(rig, others.into_iter(), &y);
                    Some((i, rest, left_out.residual(rig, &y)))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, rest, gap)) = suspect
                && (gap > agreement.outlier_gap
                    || gap > agreement.outlier_ratio * rest.max(agreement.scatter_floor))
            {
                sights.swap_remove(i);
                continue;
            }
        }
        if residual > agreement.max_residual {
            return None;
        }
        break x;
    };
    let confidence = sights.iter().map(|s| s.pixel.confidence).sum::<f64>() / sights.len() as f64;
    Some((point, confidence))
}

/// Fewest views whose point may replace a joint in [`refine`] (fewer on a
/// rig of fewer cameras). Two views always agree up to their epipolar error,
/// so a pair cannot show that one of them is wrong, and the network's
/// estimate is then the better guess: on the synthetic Campus rig with
/// detector failures, two views read 45.0 mm MPJPE and three 39.2, with the
/// fitted detector noise 89.8 and 82.6 (docs/results.md, session 11).
pub const REFINE_MIN_VIEWS: usize = 3;

/// `pose` with each joint re-triangulated from the detections that support
/// it: in every camera, the detection onto which the pose reprojects with the
/// smallest median joint error, if that is at most `support_px`. A joint
/// keeps its position (and, when re-triangulated, its confidence) unless at
/// least [`REFINE_MIN_VIEWS`] of those detections (every camera, on a
/// smaller rig) agree on it (`robust_point`) at most `max_move_mm` from it:
/// farther is a wrong detection, not a better estimate.
pub fn refine(
    rig: &Rig,
    frame: &Frame,
    pose: &Pose3d,
    support_px: f64,
    max_move_mm: f64,
    agreement: &ViewAgreement,
) -> Pose3d {
    let mut chosen: Vec<(usize, usize, f64)> = Vec::new();
    let mut errors = Vec::new();
    for (v, (cam, poses)) in rig.cameras.iter().zip(&frame.views).enumerate() {
        let Some(size) = person_size(cam, &pose.keypoints) else { continue };
        let nearest =
            crate::fuse::nearest_supporting(cam, &pose.keypoints, poses, support_px, &mut errors);
        if let Some((i, _)) = nearest {
            chosen.push((v, i, size));
        }
    }
    let mut out = pose.clone();
    let min_views = REFINE_MIN_VIEWS.min(rig.len()).max(2);
    if chosen.len() < min_views {
        return out;
    }
    for (j, k) in out.keypoints.iter_mut().enumerate() {
        if k.confidence <= 0.0 {
            continue;
        }
        let sights: Vec<Sight> = chosen
            .iter()
            .filter_map(|&(v, i, size)| {
                Sight::new(rig, v, frame.views[v][i].keypoints.get(j)?, size, agreement)
            })
            .collect();
        if sights.len() < min_views {
            continue;
        }
        if let Some((x, _)) = robust_point(rig, sights, agreement)
            && (x - Point3::new(k.x, k.y, k.z)).norm() <= max_move_mm
        {
            (k.x, k.y, k.z) = (x.x, x.y, x.z);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{exact_views, shelf_people, shelf_rig};

    /// Every camera's exact detection of every Shelf person, confidence 0.9.
    fn clean_frame(rig: &Rig, people: &[[Point3<f64>; 17]]) -> Frame {
        Frame { number: 0, views: exact_views(rig, people, 0.9) }
    }

    fn pose_of(joints: &[Point3<f64>; 17]) -> Pose3d {
        let keypoints =
            joints.iter().map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 });
        Pose3d { keypoints: keypoints.collect(), score: 0.7, track_id: Some(3) }
    }

    fn at(k: &Keypoint3d) -> Point3<f64> {
        Point3::new(k.x, k.y, k.z)
    }

    /// The sights of joint `j` of person `p` in `views`.
    fn sights(rig: &Rig, frame: &Frame, p: usize, j: usize, views: &[usize]) -> Vec<Sight> {
        let pose = pose_of(&shelf_people()[p]);
        views
            .iter()
            .filter_map(|&v| {
                let k = &frame.views[v][p].keypoints[j];
                let size = person_size(&rig.cameras[v], &pose.keypoints)?;
                Sight::new(rig, v, k, size, &ViewAgreement::default())
            })
            .collect()
    }

    #[test]
    fn clean_views_agree_on_the_point() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let frame = clean_frame(&rig, &people);
        let all: Vec<usize> = (0..rig.len()).collect();
        let (x, confidence) =
            robust_point(&rig, sights(&rig, &frame, 1, 9, &all), &ViewAgreement::default())
                .unwrap();
        assert!((x - people[1][9]).norm() < 1e-6);
        assert!((confidence - 0.9).abs() < 1e-12);
    }

    #[test]
    fn a_wrong_view_is_dropped_while_three_remain() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let mut frame = clean_frame(&rig, &people);
        // Camera 2 puts person 0's left wrist 80 px off: a wrong detection.
        frame.views[2][0].keypoints[9].x += 80.0;
        let agreement = ViewAgreement::default();
        let four = sights(&rig, &frame, 0, 9, &[0, 1, 2, 3]);
        let (x, _) = robust_point(&rig, four, &agreement).unwrap();
        assert!((x - people[0][9]).norm() < 1e-6, "{} mm", (x - people[0][9]).norm());
        // Of three views none is dropped (two always agree): the point
        // moves, or the views disagree and give none.
        let three = sights(&rig, &frame, 0, 9, &[0, 1, 2]);
        let moved = robust_point(&rig, three, &agreement).map(|(x, _)| (x - people[0][9]).norm());
        assert!(moved.is_none_or(|d| d > 1.0), "{moved:?}");
    }

    #[test]
    fn a_view_far_from_where_the_others_closely_agree_is_dropped_within_the_gap() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let agreement = ViewAgreement::default();
        let pose = pose_of(&people[0]);
        let size = |v: usize| person_size(&rig.cameras[v], &pose.keypoints).unwrap();
        let views = [0, 1, 2, 3];
        let all_rays = |frame: &Frame| -> Vec<Ray> {
            sights(&rig, frame, 0, 9, &views).iter().map(|s| s.ray).collect()
        };
        // Camera 2 puts the left wrist 6 % of the person off: inside the
        // absolute gap, so only the others' close agreement can show it.
        let off = 0.6 * agreement.outlier_gap;
        let mut frame = clean_frame(&rig, &people);
        frame.views[2][0].keypoints[9].x += off * size(2);
        let x = nearest_point(&all_rays(&frame)).unwrap();
        let four = sights(&rig, &frame, 0, 9, &views);
        assert!(mean_residual(&rig, four.iter(), &x) > agreement.outlier_residual);
        let (x, _) = robust_point(&rig, four, &agreement).unwrap();
        assert!((x - people[0][9]).norm() < 1e-6, "{} mm", (x - people[0][9]).norm());
        // Where the others scatter by 4 % each, the same offset is scatter too:
        // all four views are kept.
        for (v, (dx, dy)) in [(0, (-1.0, 0.0)), (1, (0.0, 1.0)), (3, (1.0, 1.0))] {
            let k = &mut frame.views[v][0].keypoints[9];
            k.x += 0.04 * dx * size(v);
            k.y += 0.04 * dy * size(v);
        }
        let four = sights(&rig, &frame, 0, 9, &views);
        let (x, _) = robust_point(&rig, four, &agreement).unwrap();
        let kept = nearest_point(&all_rays(&frame)).unwrap();
        assert!((x - kept).norm() < 1e-9, "{} mm from the four views' point", (x - kept).norm());
    }

    #[test]
    fn low_confidence_detections_take_no_part() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let mut frame = clean_frame(&rig, &people);
        for v in 1..rig.len() {
            frame.views[v][2].keypoints[5].confidence = 0.2;
        }
        let all: Vec<usize> = (0..rig.len()).collect();
        assert_eq!(sights(&rig, &frame, 2, 5, &all).len(), 1);
        assert!(
            robust_point(&rig, sights(&rig, &frame, 2, 5, &all), &Default::default()).is_none()
        );
    }

    #[test]
    fn refinement_moves_joints_to_what_the_views_agree_on_within_its_bound() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let frame = clean_frame(&rig, &people);
        let truth = pose_of(&people[0]);
        let mut estimate = truth.clone();
        // The network's estimate: 40 mm off at the left knee, 500 mm off at
        // the right ankle (beyond the bound: kept), and the nose missing.
        estimate.keypoints[13].x += 40.0;
        estimate.keypoints[16].z += 500.0;
        estimate.keypoints[0].confidence = 0.0;
        let out = refine(&rig, &frame, &estimate, 30.0, 200.0, &ViewAgreement::default());
        assert!((at(&out.keypoints[13]) - people[0][13]).norm() < 1e-6);
        assert_eq!(out.keypoints[16], estimate.keypoints[16], "beyond the bound: kept");
        assert_eq!(out.keypoints[0], estimate.keypoints[0], "a missing joint stays missing");
        assert_eq!((out.score, out.track_id), (estimate.score, estimate.track_id));
        // A person no camera's detection supports is left as it is.
        let mut ghost = truth.clone();
        for k in &mut ghost.keypoints {
            k.x += 3000.0;
        }
        assert_eq!(refine(&rig, &frame, &ghost, 30.0, 200.0, &Default::default()), ghost);
    }

    #[test]
    fn a_joint_that_only_two_views_see_keeps_the_networks_position() {
        let (rig, people) = (shelf_rig(), shelf_people());
        assert!(rig.len() > REFINE_MIN_VIEWS);
        let mut frame = clean_frame(&rig, &people);
        let mut estimate = pose_of(&people[0]);
        estimate.keypoints[13].x += 40.0;
        estimate.keypoints[14].x += 40.0;
        // The left knee below the confidence taken in all but two views; the
        // right knee in all but three.
        for v in 2..rig.len() {
            frame.views[v][0].keypoints[13].confidence = 0.2;
        }
        for v in 3..rig.len() {
            frame.views[v][0].keypoints[14].confidence = 0.2;
        }
        let out = refine(&rig, &frame, &estimate, 30.0, 200.0, &ViewAgreement::default());
        assert_eq!(out.keypoints[13], estimate.keypoints[13], "two views: kept");
        assert!((at(&out.keypoints[14]) - people[0][14]).norm() < 1e-6, "three views: moved");
        // On a rig of two cameras, two is all there can be.
        let two = Rig { cameras: rig.cameras[..2].to_vec() };
        let pair = Frame { number: 0, views: frame.views[..2].to_vec() };
        let out = refine(&two, &pair, &estimate, 30.0, 200.0, &ViewAgreement::default());
        assert!((at(&out.keypoints[13]) - people[0][13]).norm() < 1e-6, "a rig of two: moved");
    }
}
