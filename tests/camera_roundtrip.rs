//! Property: for every real calibration we have, exact back-projection of any
//! pixel of the image at any depth projects back onto that pixel and depth.
//! This exercises `Distortion::undistort_exact` on real lenses (Panoptic's
//! strong barrel distortion, Pose2Sim's scene calibration) up to the corners.

use nalgebra::Point2;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::path::{Path, PathBuf};
use sweeppose_core::{Camera, Undistortion};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

const SHARED: [&str; 8] = [
    "calibration/voxelpose/calibration_shelf.json",
    "calibration/voxelpose/calibration_campus.json",
    "panoptic/160906_band1/calibration_160906_band1.json",
    "panoptic/160906_band2/calibration_160906_band2.json",
    "panoptic/160422_ultimatum1/calibration_160422_ultimatum1.json",
    "real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session/S00_Calibration/Calib_qualisys.toml",
    "real/pose2sim_Demo_SinglePerson_Calib_scene/Pose2Sim/Demo_SinglePerson/calibration/Calib_scene.toml",
    "real/easymocap_yaml_calib_sample_A-NeRF",
];

const FIXTURES: [&str; 5] = [
    "calibration_shelf.json",
    "calibration_campus.json",
    "calibration_160906_band1_hd5.json",
    "Calib_qualisys.toml",
    "easymocap",
];

fn calibrations() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut paths: Vec<PathBuf> =
        FIXTURES.iter().map(|f| root.join("tests/data").join(f)).collect();
    let shared = root.join("../shared/data");
    if shared.exists() {
        paths.extend(SHARED.iter().map(|f| shared.join(f)));
    } else {
        eprintln!("skipping: {} not found; fixtures only", shared.display());
    }
    paths
}

/// Every camera, labelled by file, read with the default options (so Panoptic
/// gives its five HD cameras, with their distortion).
fn cameras() -> Vec<(String, Camera)> {
    let mut out = Vec::new();
    for path in calibrations() {
        let cal = read_calibration(&path, &CalibrationOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        for cam in cal.rig.cameras {
            out.push((path.display().to_string(), cam));
        }
    }
    out
}

fn check(file: &str, cam: &Camera, pixel: Point2<f64>, depth: f64) -> Result<(), String> {
    let x = cam.back_project(&pixel, depth, Undistortion::Exact);
    let p = cam.project(&x);
    let err = (p.pixel - pixel).norm();
    if err < 1e-6 && (p.depth - depth).abs() < 1e-6 && p.in_front {
        Ok(())
    } else {
        Err(format!(
            "{file} camera \"{}\": pixel {pixel:?} depth {depth} -> {:?} depth {} (error {err:e} px)",
            cam.name, p.pixel, p.depth
        ))
    }
}

#[test]
fn exact_back_projection_round_trips_on_every_real_camera() {
    let cams = cameras();
    let expected = 5 + 3 + 5 + 4 + 6;
    assert!(cams.len() >= expected, "{} cameras", cams.len());
    let mut runner = TestRunner::new(Config { cases: 512, ..Config::default() });
    let result = runner.run(&(0.0..=1.0f64, 0.0..=1.0f64, 500.0..20000.0f64), |(u, v, depth)| {
        for (file, cam) in &cams {
            let pixel =
                Point2::new(u * (f64::from(cam.width) - 1.0), v * (f64::from(cam.height) - 1.0));
            check(file, cam, pixel, depth).map_err(TestCaseError::fail)?;
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn corners_and_edges_round_trip() {
    // Random sampling rarely hits the exact corners, where distortion is strongest.
    for (file, cam) in cameras() {
        let (w, h) = (f64::from(cam.width) - 1.0, f64::from(cam.height) - 1.0);
        for (x, y) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h), (w / 2.0, 0.0), (0.0, h / 2.0)] {
            for depth in [500.0, 20000.0] {
                if let Err(e) = check(&file, &cam, Point2::new(x, y), depth) {
                    panic!("{e}");
                }
            }
        }
    }
}
