//! End-to-end tests of `sweeppose infer`: synthetic scenes on the shipped
//! Shelf rig, written as detection JSON Lines, run through the binary.

mod common;
use common::data;
use nalgebra::Point3;
use rand::SeedableRng;
use std::process::Command;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::output::jsonl::read_poses;

fn people(frame: u64) -> Vec<[Point3<f64>; 17]> {
    // Three people walking slowly through the shelf area.
    let t = frame as f64;
    vec![
        Figure::standing(-600.0 + 20.0 * t, -900.0, 0.4).joints(),
        Figure { arm_raise: 1.1, stride: -0.3, ..Figure::standing(900.0, 600.0 - 15.0 * t, 2.5) }
            .joints(),
        Figure { height_mm: 1600.0, ..Figure::standing(1700.0, -1100.0, -1.3) }.joints(),
    ]
}

#[test]
fn learning_free_infer_reconstructs_every_person_within_50_mm() {
    let calibration = data("calibration_shelf.json");
    let rig = read_calibration(&calibration, &CalibrationOptions::default()).unwrap().rig;
    let dir = tempfile::tempdir().unwrap();
    let detections = dir.path().join("detections.jsonl");
    let mut rng = rand::rngs::StdRng::seed_from_u64(21);
    let frames: Vec<_> = (0..5)
        .map(|f| observe(&rig, &people(f), &ObserveParams { noise_px: 1.0 }, 100 + f, &mut rng).0)
        .collect();
    let mut file = std::fs::File::create(&detections).unwrap();
    sweeppose_io::detections::jsonl::write(&mut file, &rig, &frames).unwrap();
    drop(file);

    let out_path = dir.path().join("poses.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .arg("infer")
        .arg("--calibration")
        .arg(&calibration)
        .arg("--detections")
        .arg(&detections)
        .arg("--no-model")
        .arg("--out")
        .arg(&out_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("derived from the rig"), "the depth range used is printed: {stderr}");

    let poses = read_poses(&out_path).unwrap();
    assert_eq!(poses.len(), 5, "one line per frame");
    for (f, frame) in poses.iter().enumerate() {
        assert_eq!(frame.number, 100 + f as u64);
        assert_eq!(frame.poses.len(), 3, "frame {f}: three people, no ghosts");
        for (p, truth) in people(f as u64).iter().enumerate() {
            let best = frame
                .poses
                .iter()
                .map(|pose| {
                    truth
                        .iter()
                        .zip(&pose.keypoints)
                        .map(|(g, k)| (g - Point3::new(k.x, k.y, k.z)).norm())
                        .sum::<f64>()
                        / 17.0
                })
                .fold(f64::INFINITY, f64::min);
            assert!(best < 50.0, "frame {f} person {p}: MPJPE {best:.1} mm");
        }
    }
}

#[test]
fn infer_errors_are_clean() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.jsonl");
    std::fs::write(&bad, "{\"frame\": 1, \"views\": {\"0\": [{\"keypoints\": [[1, 2]]}]}}\n")
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["infer", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .arg("--detections")
        .arg(&bad)
        .args(["--no-model", "--out"])
        .arg(dir.path().join("out.jsonl"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("bad.jsonl") && stderr.contains("line 1"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // An option where it would be ignored: refused by its flag's name.
    let out = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["infer", "--triangulate", "--fusion-threshold", "100", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .arg("--detections")
        .arg(data("shelf_pred.pkl"))
        .args(["--out"])
        .arg(dir.path().join("out.jsonl"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("error: --fusion-threshold: the triangulation method"), "{stderr}");
}
