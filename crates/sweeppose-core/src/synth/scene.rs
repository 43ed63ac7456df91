//! Random multi-person scenes for a rig, by the release's rules (PAPER-NOTES §7)
//! plus the detector failures real inputs have.
//!
//! A scene draws 1..N people from a pool of 3D COCO-17 poses (world mm, z up,
//! feet near the floor), turns each about the vertical through its hip centre
//! by a uniform random yaw, and places it on the floor: the first person (and
//! each later one with probability 0.7) uniformly in the ground region, the
//! others next to an already placed person (offset N(500, 50) mm per axis with
//! a random sign). A placement is accepted when the point one metre above it
//! is seen by at least 2 cameras (10 px margin) and its floor box overlaps no
//! other person's (IoU < 0.01); after 100 failures the scene stops growing.
//!
//! [`observe_scene`] then makes each camera's detections: 2D noise, the
//! release's intended confidences (`0.5 + 0.5 exp(-|δ|²/4σ²)`, randomly
//! lowered for distal joints), and, each at its configured rate, missed
//! joints, missed people, left/right swaps and false-positive partial poses.
//! With a fitted [`DetectorModel`] (`SceneConfig::detector`) the model draws
//! each detection instead: its noise, confidences, misses and swaps, and its
//! rate of false positives.

use crate::pose::{Frame, Joints, Keypoint2d, Pose2d};
use crate::rig::Rig;
use crate::skeleton::coco;
use crate::synth::detector::{DetectorModel, LEFT_RIGHT};
use nalgebra::{Point2, Point3};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::sync::Arc;

/// Where people stand: an axis-aligned floor rectangle, world mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundRegion {
    pub x: [f64; 2],
    pub y: [f64; 2],
}

/// How scenes are drawn and seen.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneConfig {
    /// People per scene, uniform in `min..=max`.
    pub persons: [usize; 2],
    /// `None`: derived from the rig ([`derive_ground_region`]).
    pub region: Option<GroundRegion>,
    /// Probability that a later person is placed next to an earlier one.
    pub near_probability: f64,
    /// 2D noise, pixels per axis (release: 1).
    pub noise_px: f64,
    /// Per joint: probability of being missed by the detector.
    pub missed_joint_rate: f64,
    /// Per person and view: probability of not being detected at all.
    pub missed_person_rate: f64,
    /// Per person and view: probability that left and right are swapped.
    pub swap_rate: f64,
    /// Per view: expected number of false-positive partial poses.
    pub false_positives: f64,
    /// A detector error model fitted on real detections: when set, it stands
    /// in for the five figures above.
    pub detector: Option<Arc<DetectorModel>>,
    /// Per detected joint: probability that it is another person's, the
    /// one whose same joint lies nearest in the image (a bottom-up
    /// detector's limb given to the wrong body where people overlap). Added
    /// to either kind of noise; 0 by default.
    pub wrong_person_joint_rate: f64,
}

impl Default for SceneConfig {
    /// The release's Shelf rules (1-5 people, 1 px noise) with mild detector
    /// failures.
    fn default() -> Self {
        SceneConfig {
            persons: [1, 5],
            region: None,
            near_probability: 0.3,
            noise_px: 1.0,
            missed_joint_rate: 0.02,
            missed_person_rate: 0.02,
            swap_rate: 0.01,
            false_positives: 0.1,
            detector: None,
            wrong_person_joint_rate: 0.0,
        }
    }
}

/// A scene: the people in 3D, and per camera which person each detection is
/// (`None` for a false positive).
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub people: Vec<Joints>,
    pub frame: Frame,
    pub who: Vec<Vec<Option<usize>>>,
}

const MARGIN_PX: f64 = 10.0;
const PLACEMENT_TRIES: usize = 100;

/// Number of cameras that see `p` with a margin.
pub fn cameras_seeing(rig: &Rig, p: &Point3<f64>, margin_px: f64) -> usize {
    rig.cameras
        .iter()
        .filter(|c| {
            let q = c.project(p);
            q.in_front
                && q.pixel.x >= margin_px
                && q.pixel.y >= margin_px
                && q.pixel.x <= f64::from(c.width) - 1.0 - margin_px
                && q.pixel.y <= f64::from(c.height) - 1.0 - margin_px
        })
        .count()
}

/// The floor rectangle whose points one metre up are seen by at least two
/// cameras, sampled on a grid spanning the cameras' footprint (plus margin).
pub fn derive_ground_region(rig: &Rig) -> Option<GroundRegion> {
    let xs = rig.cameras.iter().map(|c| c.center.x);
    let ys = rig.cameras.iter().map(|c| c.center.y);
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let pad = ((x1 - x0).max(y1 - y0) * 0.25).max(2000.0);
    let n = 60;
    let mut region: Option<GroundRegion> = None;
    for i in 0..=n {
        for j in 0..=n {
            let x = x0 - pad + (x1 - x0 + 2.0 * pad) * i as f64 / n as f64;
            let y = y0 - pad + (y1 - y0 + 2.0 * pad) * j as f64 / n as f64;
            if cameras_seeing(rig, &Point3::new(x, y, 1000.0), MARGIN_PX) >= 2 {
                let r = region.get_or_insert(GroundRegion { x: [x, x], y: [y, y] });
                r.x = [r.x[0].min(x), r.x[1].max(x)];
                r.y = [r.y[0].min(y), r.y[1].max(y)];
            }
        }
    }
    region
}

fn hip_centre(j: &Joints) -> Point3<f64> {
    Point3::from((j[coco::LEFT_HIP].coords + j[coco::RIGHT_HIP].coords) / 2.0)
}

/// Turns a pose by `yaw` about the vertical through its hip centre and moves
/// that centre to `(x, y)`; heights are kept.
pub fn place(pose: &Joints, yaw: f64, x: f64, y: f64) -> Joints {
    let c = hip_centre(pose);
    let (s, co) = yaw.sin_cos();
    let mut out = *pose;
    for p in out.iter_mut() {
        let (dx, dy) = (p.x - c.x, p.y - c.y);
        *p = Point3::new(x + co * dx - s * dy, y + s * dx + co * dy, p.z);
    }
    out
}

fn floor_box(j: &Joints) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for p in j {
        b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
    }
    b
}

/// Intersection over union of two floor boxes (disjoint boxes give 0; the
/// release's quirk of counting some disjoint boxes is not kept).
fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let area = |r: [f64; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union <= 0.0 { 0.0 } else { inter / union }
}

/// Draws the people of one scene from `pool` (returns fewer than asked when
/// placements keep failing; never none if the region allows one).
pub fn sample_people<R: Rng>(
    rig: &Rig,
    pool: &[Joints],
    region: &GroundRegion,
    config: &SceneConfig,
    rng: &mut R,
) -> Vec<Joints> {
    let count = rng
        .random_range(config.persons[0].max(1)..=config.persons[1].max(config.persons[0]).max(1));
    let near = Normal::new(500.0, 50.0).expect("valid normal");
    let mut people: Vec<Joints> = Vec::with_capacity(count);
    let mut centres: Vec<(f64, f64)> = Vec::with_capacity(count);
    'person: for _ in 0..count {
        for _ in 0..PLACEMENT_TRIES {
            let pose = &pool[rng.random_range(0..pool.len())];
            let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let (x, y) = if centres.is_empty() || rng.random_bool(1.0 - config.near_probability) {
                (
                    rng.random_range(region.x[0]..=region.x[1]),
                    rng.random_range(region.y[0]..=region.y[1]),
                )
            } else {
                let (cx, cy) = centres[rng.random_range(0..centres.len())];
                let sx = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                let sy = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                (cx + sx * near.sample(rng), cy + sy * near.sample(rng))
            };
            if cameras_seeing(rig, &Point3::new(x, y, 1000.0), MARGIN_PX) < 2 {
                continue;
            }
            let placed = place(pose, yaw, x, y);
            let bx = floor_box(&placed);
            if people.iter().any(|p| iou(floor_box(p), bx) >= 0.01) {
                continue;
            }
            people.push(placed);
            centres.push((x, y));
            continue 'person;
        }
        break;
    }
    people
}

/// The detector's view of a joint's agreement: `0.5 + 0.5 exp(-|δ|²/4σ²)`,
/// lowered at random for distal joints (the release's intent, PAPER-NOTES §7).
fn confidence<R: Rng>(joint: usize, delta2: f64, sigma: f64, rng: &mut R) -> f64 {
    let mut s = 0.5 + 0.5 * (-delta2 / (4.0 * sigma * sigma).max(1e-12)).exp();
    let drop = match joint {
        coco::LEFT_ELBOW | coco::RIGHT_ELBOW | coco::LEFT_KNEE | coco::RIGHT_KNEE => 0.1,
        coco::LEFT_WRIST | coco::RIGHT_WRIST | coco::LEFT_ANKLE | coco::RIGHT_ANKLE => 0.2,
        _ => 0.05,
    };
    if rng.random_bool(drop) {
        s *= rng.random_range(0.5..1.0);
    }
    s
}

/// Left and right swapped, as a detector confuses them (COCO pairs).
fn swap_sides(keypoints: &mut [Keypoint2d]) {
    for (l, r) in LEFT_RIGHT {
        keypoints.swap(l, r);
    }
}

/// Every camera's detections of `people`.
pub fn observe_scene<R: Rng>(
    rig: &Rig,
    people: &[Joints],
    config: &SceneConfig,
    number: u64,
    rng: &mut R,
) -> Scene {
    let sigma = config.noise_px.max(0.0);
    let noise = Normal::new(0.0, sigma).expect("non-negative standard deviation");
    let mut frame = Frame::empty(number, rig.len());
    let mut who = vec![Vec::new(); rig.len()];
    for (c, cam) in rig.cameras.iter().enumerate() {
        for (person, joints) in people.iter().enumerate() {
            if let Some(model) = &config.detector {
                if let Some(keypoints) = fitted_detection(cam, joints, model, rng) {
                    frame.views[c].push(Pose2d { keypoints });
                    who[c].push(Some(person));
                }
                continue;
            }
            if rng.random_bool(config.missed_person_rate.clamp(0.0, 1.0)) {
                continue;
            }
            let mut keypoints = Vec::with_capacity(17);
            let mut hips_seen = true;
            for (j, x) in joints.iter().enumerate() {
                let p = cam.project(x);
                let (dx, dy) = (noise.sample(rng), noise.sample(rng));
                let pixel = Point2::new(p.pixel.x + dx, p.pixel.y + dy);
                let visible = p.in_front && cam.contains(&pixel);
                if !visible && (j == coco::LEFT_HIP || j == coco::RIGHT_HIP) {
                    hips_seen = false;
                }
                let missed = rng.random_bool(config.missed_joint_rate.clamp(0.0, 1.0));
                keypoints.push(if visible && !missed {
                    Keypoint2d::from_raw(
                        pixel.x,
                        pixel.y,
                        confidence(j, dx * dx + dy * dy, sigma, rng),
                    )
                } else {
                    Keypoint2d::MISSING
                });
            }
            if !hips_seen {
                continue;
            }
            if rng.random_bool(config.swap_rate.clamp(0.0, 1.0)) {
                swap_sides(&mut keypoints);
            }
            frame.views[c].push(Pose2d { keypoints });
            who[c].push(Some(person));
        }
        if config.wrong_person_joint_rate > 0.0 && people.len() > 1 {
            give_joints_to_the_wrong_person(
                cam,
                people,
                &mut frame.views[c],
                &who[c],
                config.wrong_person_joint_rate.min(1.0),
                rng,
            );
        }
        // False positives: a random person's pose, shifted in the image and
        // cut to a random subset of joints, with low confidences.
        let mut expected = match &config.detector {
            Some(model) => model.false_positives_per_view,
            None => config.false_positives,
        }
        .max(0.0);
        while expected > 0.0 && !people.is_empty() {
            if !rng.random_bool(expected.min(1.0)) {
                break;
            }
            expected -= 1.0;
            let donor = &people[rng.random_range(0..people.len())];
            let shift = Point2::new(
                rng.random_range(-0.3..0.3) * f64::from(cam.width),
                rng.random_range(-0.3..0.3) * f64::from(cam.height),
            );
            let keep = rng.random_range(0.3..1.0);
            let keypoints: Vec<Keypoint2d> = donor
                .iter()
                .map(|x| {
                    let p = cam.project(x);
                    let px = Point2::new(p.pixel.x + shift.x, p.pixel.y + shift.y);
                    if p.in_front && cam.contains(&px) && rng.random_bool(keep) {
                        Keypoint2d::from_raw(px.x, px.y, rng.random_range(0.1..0.6))
                    } else {
                        Keypoint2d::MISSING
                    }
                })
                .collect();
            if keypoints.iter().filter(|k| k.is_present()).count() >= 4 {
                frame.views[c].push(Pose2d { keypoints });
                who[c].push(None);
            }
        }
    }
    Scene { people: people.to_vec(), frame, who }
}

/// Moves each detected joint with probability `rate` onto the same joint of
/// the other person whose projection lies nearest the detection, keeping
/// the detection's own error and confidence: the detection now reads another
/// body's joint, with nothing in 2D to tell.
fn give_joints_to_the_wrong_person<R: Rng>(
    cam: &crate::camera::Camera,
    people: &[Joints],
    view: &mut [Pose2d],
    who: &[Option<usize>],
    rate: f64,
    rng: &mut R,
) {
    let projected: Vec<Vec<Option<Point2<f64>>>> = people
        .iter()
        .map(|joints| {
            joints
                .iter()
                .map(|x| {
                    let p = cam.project(x);
                    p.in_front.then_some(p.pixel)
                })
                .collect()
        })
        .collect();
    for (pose, person) in view.iter_mut().zip(who) {
        let Some(person) = *person else { continue };
        for (j, k) in pose.keypoints.iter_mut().enumerate() {
            if !k.is_present() || !rng.random_bool(rate) {
                continue;
            }
            let Some(own) = projected[person][j] else { continue };
            let here = Point2::new(k.x, k.y);
            let nearest = (0..people.len())
                .filter(|&q| q != person)
                .filter_map(|q| projected[q][j].map(|p| (q, p)))
                .min_by(|a, b| (a.1 - here).norm().total_cmp(&(b.1 - here).norm()));
            if let Some((_, other)) = nearest {
                let moved = other + (here - own);
                if cam.contains(&moved) {
                    (k.x, k.y) = (moved.x, moved.y);
                }
            }
        }
    }
}

/// One camera's detection of a person by a fitted model; `None` when the
/// model misses the person or its hips lie outside the image (the release's
/// rule: no detection without hips).
fn fitted_detection<R: Rng>(
    cam: &crate::camera::Camera,
    joints: &Joints,
    model: &DetectorModel,
    rng: &mut R,
) -> Option<Vec<Keypoint2d>> {
    let truth = joints.map(|x| {
        let p = cam.project(&x);
        p.in_front.then_some(p.pixel)
    });
    let hips_in = [coco::LEFT_HIP, coco::RIGHT_HIP]
        .iter()
        .all(|&h| truth[h].is_some_and(|p| cam.contains(&p)));
    if !hips_in {
        return None;
    }
    model.detect(&truth, |p| cam.contains(p), rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::figure::Figure;
    use crate::test_support::shelf_rig;
    use rand::SeedableRng;

    #[test]
    fn shelf_region_covers_the_release_region() {
        let rig = shelf_rig();
        let r = derive_ground_region(&rig).unwrap();
        // The release places Shelf people in [-1000, 2000] x [-1600, 1600].
        assert!(r.x[0] <= -1000.0 && r.x[1] >= 2000.0, "{r:?}");
        assert!(r.y[0] <= -1600.0 && r.y[1] >= 1600.0, "{r:?}");
    }

    #[test]
    fn scenes_are_seen_and_do_not_overlap() {
        let rig = shelf_rig();
        let pool: Vec<Joints> =
            (0..5).map(|i| Figure::standing(0.0, 0.0, i as f64).joints()).collect();
        let region = GroundRegion { x: [-1000.0, 2000.0], y: [-1600.0, 1600.0] };
        let config = SceneConfig { persons: [3, 5], ..Default::default() };
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for n in 0..20 {
            let people = sample_people(&rig, &pool, &region, &config, &mut rng);
            assert!(!people.is_empty());
            for (i, a) in people.iter().enumerate() {
                assert!(
                    cameras_seeing(
                        &rig,
                        &Point3::new(hip_centre(a).x, hip_centre(a).y, 1000.0),
                        10.0
                    ) >= 2
                );
                for b in &people[i + 1..] {
                    assert!(iou(floor_box(a), floor_box(b)) < 0.01);
                }
            }
            let scene = observe_scene(&rig, &people, &config, n, &mut rng);
            let detections: usize = scene.frame.views.iter().map(Vec::len).sum();
            assert!(detections >= people.len(), "each person is seen somewhere");
            for (view, w) in scene.frame.views.iter().zip(&scene.who) {
                assert_eq!(view.len(), w.len());
            }
        }
    }

    #[test]
    fn wrong_person_joints_land_on_the_other_persons_joints() {
        let rig = shelf_rig();
        let people = vec![
            Figure::standing(0.0, -400.0, 0.0).joints(),
            Figure::standing(0.0, 400.0, 0.0).joints(),
        ];
        let clean = SceneConfig { persons: [2, 2], ..observation_free() };
        let wrong = SceneConfig { wrong_person_joint_rate: 0.3, ..clean.clone() };
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let scene = observe_scene(&rig, &people, &wrong, 0, &mut rng);
        let (mut own, mut other) = (0, 0);
        for (c, (view, who)) in scene.frame.views.iter().zip(&scene.who).enumerate() {
            let cam = &rig.cameras[c];
            for (pose, person) in view.iter().zip(who) {
                let p = person.expect("no false positives here");
                for (j, k) in pose.keypoints.iter().enumerate().filter(|(_, k)| k.is_present()) {
                    let at = |q: usize| {
                        let t = cam.project(&people[q][j]).pixel;
                        (t.x - k.x).hypot(t.y - k.y)
                    };
                    if at(p) < 1e-9 {
                        own += 1;
                    } else {
                        assert!(at(1 - p) < 1e-9, "view {c} joint {j}: on neither person");
                        other += 1;
                    }
                }
            }
        }
        let share = other as f64 / (own + other) as f64;
        assert!((0.2..0.4).contains(&share), "{other} of {} moved", own + other);
    }

    /// No noise and no detector failures: every joint exactly where it
    /// projects.
    fn observation_free() -> SceneConfig {
        SceneConfig {
            noise_px: 0.0,
            missed_joint_rate: 0.0,
            missed_person_rate: 0.0,
            swap_rate: 0.0,
            false_positives: 0.0,
            ..SceneConfig::default()
        }
    }

    #[test]
    fn a_fitted_detector_model_draws_the_detections() {
        use crate::synth::detector::{CONFIDENCE_BINS, ERROR_BANDS, JointErrors};
        let rig = shelf_rig();
        let people = vec![Figure::standing(0.0, 0.0, 0.0).joints()];
        let mut confidence = [[0.0; CONFIDENCE_BINS]; ERROR_BANDS.len() + 1];
        for h in &mut confidence {
            h[CONFIDENCE_BINS - 1] = 1.0;
        }
        let joint = |missed_rate| JointErrors {
            joint: "j".into(),
            core_px: 3.0,
            tail_rate: 1e-4,
            tail_px: 3.0,
            missed_rate,
            confidence,
            fitted_on: 1,
        };
        let mut joints = vec![joint(0.0); 17];
        joints[coco::NOSE] = joint(1.0);
        let model = DetectorModel {
            source: "test".into(),
            reference_size_px: 300.0,
            size_exponent: 0.0,
            joints,
            swap_rate: 0.0,
            missed_person_rate: 0.0,
            false_positives_per_view: 0.0,
        };
        let config = SceneConfig { detector: Some(Arc::new(model)), ..SceneConfig::default() };
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (mut sq, mut n) = (0.0, 0);
        for f in 0..50 {
            let scene = observe_scene(&rig, &people, &config, f, &mut rng);
            for (c, view) in scene.frame.views.iter().enumerate() {
                for pose in view {
                    // The nose is always missed, the rest carry the model's confidence.
                    assert!(!pose.keypoints[coco::NOSE].is_present());
                    for (k, x) in pose.keypoints.iter().zip(&people[0]).skip(1) {
                        if k.is_present() {
                            assert!(k.confidence >= 0.9);
                            let p = rig.cameras[c].project(x).pixel;
                            sq += (k.x - p.x).powi(2) + (k.y - p.y).powi(2);
                            n += 1;
                        }
                    }
                }
            }
        }
        // 3 px per axis: a mean squared distance of 18 px^2.
        let ms = sq / f64::from(n);
        assert!((ms - 18.0).abs() < 2.0, "{ms} over {n}");
    }

    #[test]
    fn place_keeps_height_and_moves_the_hips() {
        let pose = Figure::standing(100.0, 200.0, 0.0).joints();
        let moved = place(&pose, 1.0, 1500.0, -700.0);
        let c = hip_centre(&moved);
        assert!((c.x - 1500.0).abs() < 1e-9 && (c.y + 700.0).abs() < 1e-9);
        for (a, b) in pose.iter().zip(&moved) {
            assert_eq!(a.z, b.z);
        }
    }
}
