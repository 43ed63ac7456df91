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
