//! Properties of the whole estimator on hostile and degenerate inputs
//! (issue 10): finite in, finite out; the order of persons and cameras does
//! not matter; missing cameras, coincident cameras, people behind cameras
//! and zero confidences give no garbage.

use nalgebra::Point3;
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sweeppose_core::config::SweepConfig;
use sweeppose_core::estimate::{Estimator, LearningFree, Workspace};
use sweeppose_core::nets::{Engine, Kernel, Model};
use sweeppose_core::pose::{Frame, Frame3d, Keypoint2d, Pose2d};
use sweeppose_core::rig::{Rig, RigWarning};
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::rigs::{RandomRigConfig, random_rig};
use sweeppose_core::synth::{ObserveParams, observe};

fn rig(cameras: usize, seed: u64) -> Rig {
    let config = RandomRigConfig { cameras: [cameras, cameras], ..Default::default() };
    random_rig(&config, &mut StdRng::seed_from_u64(seed))
}

fn people(n: usize, rng: &mut StdRng) -> Vec<[Point3<f64>; 17]> {
    (0..n)
        .map(|_| {
            let (x, y) = (rng.random_range(-1500.0..1500.0), rng.random_range(-1500.0..1500.0));
            Figure::standing(x, y, rng.random_range(-3.0..3.0)).joints()
        })
        .collect()
}

/// A pose of finite garbage: anywhere (far outside the image too), any
/// confidence in [0, 1] including exactly 0.
fn garbage_pose(rng: &mut StdRng) -> Pose2d {
    let keypoints = (0..17)
        .map(|_| {
            let c = if rng.random_bool(0.2) { 0.0 } else { rng.random_range(0.0..1.0) };
            Keypoint2d {
                x: rng.random_range(-1e6..1e6),
                y: rng.random_range(-1e4..1e4),
                confidence: c,
            }
        })
        .collect();
    Pose2d { keypoints }
}

fn frame(rig: &Rig, persons: usize, garbage: usize, noise: f64, seed: u64) -> Frame {
    let mut rng = StdRng::seed_from_u64(seed);
    let people = people(persons, &mut rng);
    let (mut frame, _) = observe(rig, &people, &ObserveParams { noise_px: noise }, 0, &mut rng);
    for _ in 0..garbage {
        let v = rng.random_range(0..frame.views.len());
        frame.views[v].push(garbage_pose(&mut rng));
    }
    frame
}

fn assert_finite(out: &Frame3d) {
    for p in &out.poses {
        assert!(p.score.is_finite());
        for k in &p.keypoints {
            assert!(k.x.is_finite() && k.y.is_finite() && k.z.is_finite(), "{k:?}");
            assert!(k.confidence.is_finite() && (0.0..=1.0).contains(&k.confidence), "{k:?}");
        }
    }
}

/// Poses in a canonical order, to compare outputs whose order may differ.
fn sorted(mut out: Frame3d) -> Vec<Vec<[f64; 4]>> {
    let mut poses: Vec<Vec<[f64; 4]>> = out
        .poses
        .drain(..)
        .map(|p| p.keypoints.iter().map(|k| [k.x, k.y, k.z, k.confidence]).collect())
        .collect();
    let key = |p: &Vec<[f64; 4]>| p.iter().map(|k| k[0] + 1e-3 * k[1]).sum::<f64>();
    poses.sort_by(|a, b| key(a).total_cmp(&key(b)));
    poses
}

fn assert_same(a: Frame3d, b: Frame3d) {
    let (a, b) = (sorted(a), sorted(b));
    assert_eq!(a.len(), b.len(), "pose counts differ");
    for (pa, pb) in a.iter().zip(&b) {
        for (ka, kb) in pa.iter().zip(pb) {
            for (x, y) in ka.iter().zip(kb) {
                assert!((x - y).abs() <= 1e-6 * (1.0 + x.abs()), "{ka:?} vs {kb:?}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn finite_inputs_give_finite_outputs(
        cameras in 2usize..6,
        persons in 0usize..5,
        garbage in 0usize..6,
        noise in 0.0f64..30.0,
        seed in any::<u64>(),
    ) {
        let rig = rig(cameras, seed);
        let frame = frame(&rig, persons, garbage, noise, seed);
        let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("rig overlaps");
        assert_finite(&est.estimate(&frame, &mut Workspace::default()));
    }

    #[test]
    fn the_order_of_persons_in_a_view_changes_nothing(
        cameras in 2usize..5,
        persons in 1usize..4,
        seed in any::<u64>(),
    ) {
        let rig = rig(cameras, seed);
        let frame = frame(&rig, persons, 1, 1.0, seed);
        let mut shuffled = frame.clone();
        for view in &mut shuffled.views {
            view.reverse();
        }
        let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("rig overlaps");
        let mut ws = Workspace::default();
        assert_same(est.estimate(&frame, &mut ws), est.estimate(&shuffled, &mut ws));
    }

    #[test]
    fn the_order_of_cameras_changes_nothing(
        cameras in 2usize..5,
        persons in 1usize..4,
        seed in any::<u64>(),
    ) {
        let rig = rig(cameras, seed);
        let frame = frame(&rig, persons, 0, 1.0, seed);
        let order: Vec<usize> = (0..cameras).rev().collect();
        let reversed = Rig::new(order.iter().map(|&c| rig.cameras[c].clone()).collect());
        let reordered =
            Frame { number: 0, views: order.iter().map(|&c| frame.views[c].clone()).collect() };
        let a = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("overlap");
        let b = Estimator::new(&reversed, SweepConfig::default(), LearningFree).expect("overlap");
        assert_same(
            a.estimate(&frame, &mut Workspace::default()),
            b.estimate(&reordered, &mut Workspace::default()),
        );
    }
}

#[test]
fn the_networks_give_finite_outputs_on_garbage_too() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/generic.safetensors");
    let model = Model::load(&path).expect("shipped generic model");
    let engine = Engine::new(&model, Kernel::best()).expect("best kernel runs here");
    for seed in 0..4 {
        let rig = rig(4, seed);
        let frame = frame(&rig, 3, 6, 5.0, seed);
        let est = Estimator::new(&rig, model.config.clone(), &engine).expect("rig overlaps");
        assert_finite(&est.estimate(&frame, &mut Workspace::default()));
    }
}

#[test]
fn a_camera_missing_from_a_frame_is_handled() {
    let rig = rig(4, 3);
    let full = frame(&rig, 3, 0, 1.0, 3);
    let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("overlap");
    let mut ws = Workspace::default();
    // One camera saw nothing, or is not in the frame at all (fewer views).
    let mut empty = full.clone();
    empty.views[1].clear();
    let mut fewer = full.clone();
    fewer.views.truncate(3);
    for f in [&empty, &fewer] {
        let out = est.estimate(f, &mut ws);
        assert_finite(&out);
        assert!(!out.poses.is_empty(), "three cameras still see the people");
    }
    // More views than cameras: the extra ones are not the rig's; ignored.
    let mut more = full.clone();
    more.views.push(full.views[0].clone());
    assert_finite(&est.estimate(&more, &mut ws));
}

#[test]
fn all_confidences_zero_give_no_poses() {
    let rig = rig(3, 4);
    let mut f = frame(&rig, 2, 0, 1.0, 4);
    for view in &mut f.views {
        for pose in view {
            for k in &mut pose.keypoints {
                k.confidence = 0.0;
            }
        }
    }
    let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("overlap");
    assert!(est.estimate(&f, &mut Workspace::default()).poses.is_empty());
}

#[test]
fn two_cameras_at_one_spot_are_warned_about_and_give_no_garbage() {
    let base = rig(3, 5);
    let mut twin = base.cameras[0].clone();
    twin.name = "twin".into();
    let rig = Rig::new(vec![base.cameras[0].clone(), twin]);
    let warnings = rig.warnings();
    assert!(
        warnings
            .iter()
            .any(|w| matches!(w, RigWarning::CamerasAtOneSpot { second, .. } if second == "twin")),
        "{warnings:?}"
    );
    assert!(warnings.iter().any(|w| w.to_string().contains("twin")), "{warnings:?}");
    let f = frame(&rig, 2, 0, 1.0, 5);
    let config = SweepConfig { depth_range_mm: Some([500.0, 15000.0]), ..Default::default() };
    let est = Estimator::new(&rig, config, LearningFree).expect("a range is given");
    let out = est.estimate(&f, &mut Workspace::default());
    assert_finite(&out);
}

#[test]
fn a_person_behind_a_camera_gives_no_garbage() {
    let rig = rig(3, 6);
    let cam = &rig.cameras[0];
    // A person 2 m behind camera 0, on its optical axis, seen by the others.
    let back = cam.center - cam.rotation.transpose() * nalgebra::Vector3::z() * 2000.0;
    let person = Figure::standing(back.x, back.y, 0.0).joints();
    let mut rng = StdRng::seed_from_u64(6);
    let (mut f, _) = observe(&rig, &[person], &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
    // And a detection in camera 0 that could only be the person behind it.
    f.views[0].push(garbage_pose(&mut rng));
    let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("overlap");
    assert_finite(&est.estimate(&f, &mut Workspace::default()));
}
