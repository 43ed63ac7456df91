//! The calibration on exact synthetic detections: a known rig comes back.

use nalgebra::{Matrix3, Point3};
use sweeppose_calib::align::compare_rigs;
use sweeppose_calib::world::ScaleSource;
use sweeppose_calib::{CalibError, CalibrateOptions, calibrate};
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::test_support::{exact_views, shelf_rig};

/// `people` figures walking about the Shelf floor for `frames` frames.
fn walking(frames: usize, people: usize) -> Vec<Vec<[Point3<f64>; 17]>> {
    (0..frames)
        .map(|k| {
            (0..people)
                .map(|i| {
                    let t = k as f64 * 0.13 + i as f64 * 1.7;
                    let (x0, y0) =
                        [(-500.0, -800.0), (800.0, 700.0), (1600.0, -1000.0), (0.0, 300.0)][i % 4];
                    Figure {
                        arm_raise: 0.3 + 0.5 * (t * 1.3).sin().abs(),
                        stride: 0.3 * (t * 2.0).sin(),
                        height_mm: 1650.0 + 40.0 * i as f64,
                        ..Figure::standing(x0 + 600.0 * t.sin(), y0 + 500.0 * (0.7 * t).cos(), t)
                    }
                    .joints()
                })
                .collect()
        })
        .collect()
}

fn frames_of(rig: &Rig, scene: &[Vec<[Point3<f64>; 17]>]) -> Vec<Frame> {
    scene
        .iter()
        .enumerate()
        .map(|(k, people)| Frame { number: k as u64, views: exact_views(rig, people, 0.9) })
        .collect()
}

/// The rig's intrinsics with its extrinsics thrown away.
fn scrambled(rig: &Rig) -> Rig {
    let mut out = rig.clone();
    for c in &mut out.cameras {
        c.rotation = Matrix3::identity();
        c.center = Point3::origin();
    }
    out
}

#[test]
fn a_known_rig_comes_back_from_exact_detections() {
    let truth = shelf_rig();
    let frames = frames_of(&truth, &walking(60, 4));
    let found =
        calibrate(&scrambled(&truth), &frames, &CalibrateOptions::default()).expect("calibrated");
    found.report.check().expect("residuals within the limit");
    let cmp = compare_rigs(&found.rig, &truth).expect("comparison");
    eprintln!("{cmp:?}");
    assert!(cmp.worst_rotation_deg < 1e-6, "rotation error {}°", cmp.worst_rotation_deg);
    assert!(cmp.worst_center_mm < 1e-3, "centre error {} mm", cmp.worst_center_mm);
    for c in &found.report.cameras {
        assert!(c.median_px < 1e-6, "camera {}: {} px", c.name, c.median_px);
    }
}

#[test]
fn the_distance_between_two_cameras_gives_the_exact_scale() {
    let truth = shelf_rig();
    let frames = frames_of(&truth, &walking(40, 3));
    let d = (truth.cameras[0].center - truth.cameras[3].center).norm();
    let options = CalibrateOptions {
        scale: ScaleSource::CameraDistance { a: 0, b: 3, distance_mm: d },
        ..CalibrateOptions::default()
    };
    let found = calibrate(&scrambled(&truth), &frames, &options).expect("calibrated");
    let cmp = compare_rigs(&found.rig, &truth).expect("comparison");
    assert!((cmp.scale - 1.0).abs() < 1e-9, "scale {}", cmp.scale);
}

#[test]
fn a_single_camera_is_refused() {
    let truth = shelf_rig();
    let one = Rig::new(vec![truth.cameras[0].clone()]);
    let frames = frames_of(&one, &walking(5, 1));
    let err = calibrate(&one, &frames, &CalibrateOptions::default()).expect_err("one camera");
    assert!(matches!(err, CalibError::Input(_)), "{err}");
    assert!(err.to_string().contains("at least 2 cameras"), "{err}");
}

#[test]
fn a_camera_nobody_reaches_is_named_not_misplaced() {
    let truth = shelf_rig();
    let mut frames = frames_of(&truth, &walking(40, 3));
    for f in &mut frames {
        f.views[2].clear();
    }
    let err = calibrate(&scrambled(&truth), &frames, &CalibrateOptions::default())
        .expect_err("camera 2 unseen");
    match err {
        CalibError::Camera { camera, .. } => assert_eq!(camera, truth.cameras[2].name),
        other => panic!("expected a camera error, got {other}"),
    }
}

/// Turns every camera by `deg` about a fixed tilted axis and moves it by
/// `mm` along another, each camera by a different sign pattern.
fn perturbed(rig: &Rig, deg: f64, mm: f64) -> Rig {
    let mut out = rig.clone();
    for (i, c) in out.cameras.iter_mut().enumerate() {
        let s = if i % 2 == 0 { 1.0 } else { -1.0 };
        let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(1.0, s * 0.5, 0.3));
        let turn = nalgebra::Rotation3::from_axis_angle(&axis, deg.to_radians());
        c.rotation = turn.matrix() * c.rotation;
        c.center += nalgebra::Vector3::new(s * 0.6, 0.8, -s * 0.2).normalize() * mm;
    }
    out
}

#[test]
fn refine_from_a_rough_board_calibration_comes_back_in_its_frame() {
    let truth = shelf_rig();
    let frames = frames_of(&truth, &walking(60, 4));
    let start = perturbed(&truth, 3.0, 200.0);
    let options = CalibrateOptions { refine: true, ..CalibrateOptions::default() };
    let found = calibrate(&start, &frames, &options).expect("refined");
    found.report.check().expect("residuals within the limit");
    let shape = compare_rigs(&found.rig, &truth).expect("comparison");
    assert!(shape.worst_rotation_deg < 1e-6, "rotation error {}°", shape.worst_rotation_deg);
    assert!(shape.worst_center_mm < 1e-3, "centre error {} mm", shape.worst_center_mm);
    // The start's frame is kept: the rig found sits where the start put it
    // (to within the start's own 200 mm per camera), not in a floor frame.
    let frame = compare_rigs(&found.rig, &start).expect("comparison");
    assert!((frame.scale - 1.0).abs() < 0.05, "scale against the start {}", frame.scale);
    for (f, s) in found.rig.cameras.iter().zip(&start.cameras) {
        let moved = (f.center - s.center).norm();
        assert!(moved < 400.0, "camera {} moved {moved} mm from the start", f.name);
    }
    assert!(
        found.report.world_frame.contains("starting calibration"),
        "{}",
        found.report.world_frame
    );
}

#[test]
fn check_scores_a_rig_as_it_is() {
    let truth = shelf_rig();
    let frames = frames_of(&truth, &walking(40, 3));
    let options = CalibrateOptions::default();
    let exact = sweeppose_calib::check(&truth, &frames, &options).expect("checked");
    for c in &exact.cameras {
        assert!(c.median_px < 1e-6, "camera {}: {} px on its own detections", c.name, c.median_px);
        assert!(c.frames == 40, "camera {} sees {} frames", c.name, c.frames);
    }
    exact.check().expect("the truth passes");
    let rough =
        sweeppose_calib::check(&perturbed(&truth, 0.3, 30.0), &frames, &options).expect("checked");
    let worst = rough.cameras.iter().map(|c| c.median_px).fold(0.0, f64::max);
    assert!(worst > 1.0, "a rig 0.3° and 30 mm off should reproject worse: {worst} px");
}

#[test]
fn detections_of_another_skeleton_are_refused() {
    let truth = shelf_rig();
    let mut frames = frames_of(&truth, &walking(10, 2));
    let extra = frames[3].views[1][0].keypoints[0];
    for _ in 0..8 {
        frames[3].views[1][0].keypoints.push(extra); // 25 joints, as BODY_25
    }
    let err = calibrate(&scrambled(&truth), &frames, &CalibrateOptions::default())
        .expect_err("BODY_25 given where COCO-17 is asked");
    let text = err.to_string();
    assert!(text.contains("25") && text.contains("17"), "{text}");
}

#[test]
fn a_camera_whose_detections_are_noise_fails_the_check_by_name() {
    use rand::{Rng, SeedableRng};
    let truth = shelf_rig();
    let mut frames = frames_of(&truth, &walking(60, 3));
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    // Camera 4's joints scattered by up to 60 px (its image diagonal is 1292
    // px, the limit 1 % of it): no pose of the rig explains them.
    for f in &mut frames {
        for pose in &mut f.views[4] {
            for k in &mut pose.keypoints {
                k.x += rng.random_range(-60.0..60.0);
                k.y += rng.random_range(-60.0..60.0);
            }
        }
    }
    let name = truth.cameras[4].name.clone();
    match calibrate(&scrambled(&truth), &frames, &CalibrateOptions::default()) {
        Ok(found) => {
            let err = found.report.check().expect_err("camera 4's residuals pass the limit");
            match err {
                CalibError::Residuals { camera, median_px, limit_px } => {
                    assert_eq!(camera, name);
                    assert!(median_px > limit_px);
                }
                other => panic!("expected a residuals error, got {other}"),
            }
        }
        Err(CalibError::Camera { camera, .. }) => assert_eq!(camera, name),
        Err(other) => panic!("expected camera {name} named, got {other}"),
    }
}

#[test]
fn calibrate_write_read_infer_round_trip() {
    use sweeppose_core::pipeline::Pipeline;
    use sweeppose_core::triangulate::TriangulationConfig;
    use sweeppose_io::calibration::write_calibration;
    use sweeppose_io::calibration::{CalibrationFormat, CalibrationOptions, read_calibration};

    let truth = shelf_rig();
    let scene = walking(40, 3);
    let frames = frames_of(&truth, &scene);
    let found =
        calibrate(&scrambled(&truth), &frames, &CalibrateOptions::default()).expect("calibrated");
    let dir = tempfile::tempdir().expect("temp dir");
    for name in ["rig.toml", "rig.json", "rig.yml"] {
        let path = dir.path().join(name);
        write_calibration(&path, &found.rig, CalibrationFormat::Auto).expect("written");
        let back = read_calibration(&path, &CalibrationOptions::default()).expect("read back").rig;
        let same = compare_rigs(&back, &found.rig).expect("comparison");
        assert!(same.worst_rotation_deg < 1e-6, "{name}: {}°", same.worst_rotation_deg);
        assert!((same.scale - 1.0).abs() < 1e-9, "{name}: scale {}", same.scale);
        for (b, f) in back.cameras.iter().zip(&found.rig.cameras) {
            assert!((b.center - f.center).norm() < 1e-3, "{name}: camera {} centre", b.name);
            assert_eq!(b.name, f.name);
        }

        // Infer with the rig read back: the people come back, up to the
        // calibration's similarity.
        let pipeline = Pipeline::builder(back.clone())
            .triangulation(TriangulationConfig::default())
            .build()
            .expect("pipeline");
        let cmp = compare_rigs(&back, &truth).expect("comparison");
        let out = pipeline.run(&frames).expect("inferred");
        for (frame, people) in out.iter().zip(&scene) {
            assert_eq!(frame.poses.len(), people.len(), "{name}: frame {}", frame.number);
            for pose in &frame.poses {
                let head = &pose.keypoints[0];
                let mapped = cmp.similarity.apply(&Point3::new(head.x, head.y, head.z));
                let nearest =
                    people.iter().map(|p| (p[0] - mapped).norm()).fold(f64::INFINITY, f64::min);
                assert!(nearest < 1e-3, "{name}: frame {} nose {nearest} mm off", frame.number);
            }
        }
    }
}

#[test]
fn refine_focal_brings_back_focal_lengths_started_off() {
    let mut truth = shelf_rig();
    // Lens distortion on some cameras: their rays must be undistorted again
    // with the focal length found for the result to be exact.
    for c in truth.cameras.iter_mut().step_by(2) {
        c.distortion = sweeppose_core::camera::Distortion::BrownConrady {
            k1: -0.12,
            k2: 0.03,
            k3: 0.0,
            p1: 0.0,
            p2: 0.0,
        };
    }
    let frames = frames_of(&truth, &walking(30, 3));
    let mut start = scrambled(&truth);
    for (i, c) in start.cameras.iter_mut().enumerate() {
        let s = [1.04, 0.97, 1.02, 0.95, 1.03][i];
        c.fx *= s;
        c.fy *= s;
    }
    let mut options = CalibrateOptions::default();
    // Without the refinement the focal lengths stay as started, and the rig
    // bends to make up for them.
    let plain = calibrate(&start, &frames, &options).expect("calibrated");
    let bent = compare_rigs(&plain.rig, &truth).expect("comparison");
    assert!(bent.worst_rotation_deg > 0.1, "rotation error {}°", bent.worst_rotation_deg);
    options.adjust.refine_focal = true;
    let found = calibrate(&start, &frames, &options).expect("calibrated");
    found.report.check().expect("residuals within the limit");
    let cmp = compare_rigs(&found.rig, &truth).expect("comparison");
    assert!(cmp.worst_rotation_deg < 1e-6, "rotation error {}°", cmp.worst_rotation_deg);
    assert!(cmp.worst_center_mm < 1e-3, "centre error {} mm", cmp.worst_center_mm);
    for (i, c) in found.rig.cameras.iter().enumerate() {
        let t = &truth.cameras[i];
        for (found_f, true_f, axis) in [(c.fx, t.fx, "fx"), (c.fy, t.fy, "fy")] {
            let e = found_f / true_f - 1.0;
            assert!(e.abs() < 1e-9, "camera {}: {axis} {found_f} against {true_f}", c.name);
        }
        let scale = found.report.cameras[i].focal_scale;
        assert!((scale - c.fx / start.cameras[i].fx).abs() < 1e-12, "camera {}: {scale}", c.name);
        // Exact detections leave no spread.
        let sigma = found.report.cameras[i].focal_sigma.expect("a standard deviation");
        assert!(sigma < 1e-6, "camera {}: σ {sigma}", c.name);
    }
}

#[test]
fn refine_focal_with_two_cameras_is_refused() {
    let truth = shelf_rig();
    let two = Rig::new(truth.cameras[..2].to_vec());
    let frames = frames_of(&two, &walking(5, 1));
    let mut options = CalibrateOptions::default();
    options.adjust.refine_focal = true;
    let err = calibrate(&scrambled(&two), &frames, &options).expect_err("two cameras");
    assert!(matches!(err, CalibError::Input(_)), "{err}");
    assert!(err.to_string().contains("at least 3 cameras"), "{err}");
}
