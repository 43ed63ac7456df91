//! End-to-end tests of `sweeppose fit-noise` and of `--noise fitted:FILE`:
//! fitting on the real Campus detections where ../shared has them, and the
//! shipped model file driving a synthetic test set everywhere.

mod common;

use common::shared;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn sweeppose(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose")).args(args).output().expect("runs")
}

#[test]
fn campus_detections_fit_a_model_that_reads_back_and_draws() {
    let Some(dir) = shared("campus") else { return };
    let tmp = tempfile::tempdir().unwrap();
    let (model, png) = (tmp.path().join("m.json"), tmp.path().join("m.png"));
    let o = sweeppose(&[
        "--quiet",
        "fit-noise",
        "--calibration",
        root("tests/data/calibration_campus.json").to_str().unwrap(),
        "--detections",
        dir.join("pred_campus_maskrcnn_hrnet_coco.testframes.json").to_str().unwrap(),
        "--truth",
        dir.join("actorsGT.mat").to_str().unwrap(),
        "--fit-frames",
        "350..470",
        "--out",
        model.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| left_wrist |"), "{stdout}");
    // The second test range (650-750: 100 frames with truth), 3 cameras: all held out.
    assert!(stdout.contains("Held out: 300 views"), "{stdout}");
    let m: Value = serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let joints = m["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 17);
    // Campus has no truth for the face: those joints stand in, the body is fitted.
    assert_eq!(joints[0]["fitted_on"], 0);
    assert!(joints[9]["fitted_on"].as_u64().unwrap() > 300);
    // HRNet on Campus: wrists err more than shoulders (the limb-specific failure).
    let sigma = |j: usize| joints[j]["core_px"].as_f64().unwrap();
    assert!(sigma(9) > sigma(5), "wrist {} shoulder {}", sigma(9), sigma(5));
    assert!(m["source"].as_str().unwrap().contains("fit-noise"));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
}

/// `sweeppose eval synthetic` with the baseline on the shipped Shelf rig and
/// clip, `--noise noise`, then `extra`.
fn synthetic(noise: &str, extra: &[&str]) -> std::process::Output {
    let (cal, mocap) = (root("tests/data/calibration_shelf.json"), root("tests/data/mocap"));
    let mut args = vec!["eval", "synthetic", "--calibration", cal.to_str().unwrap()];
    args.extend(["--mocap", mocap.to_str().unwrap(), "--triangulate", "--noise", noise]);
    args.extend(extra);
    sweeppose(&args)
}

#[test]
fn the_shipped_noise_model_drives_a_synthetic_test_set() {
    let noise = format!("fitted:{}", root("models/detector-noise.json").display());
    let args = |noise: &str| synthetic(noise, &["--quiet", "--frames", "5", "--json"]);
    let o = args(&noise);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_slice(&o.stdout).unwrap();
    let fitted = r["mpjpe_mm"].as_f64().expect("an MPJPE");
    let o = args("0");
    let exact: Value = serde_json::from_slice(&o.stdout).unwrap();
    // Real detector errors, not none: the fitted model moves the joints.
    assert!(fitted > exact["mpjpe_mm"].as_f64().unwrap() + 1.0, "{r}");
}

#[test]
fn a_bad_noise_file_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("noise.json");
    std::fs::write(&bad, "{\"source\": 3}").unwrap();
    let o = synthetic(&format!("fitted:{}", bad.display()), &[]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("noise.json") && stderr.contains("line 1"), "{stderr}");
    let o = sweeppose(&[
        "fit-noise",
        "--calibration",
        "a",
        "--detections",
        "b",
        "--out",
        "c",
        "--truth",
        "d",
        "--truth",
        "e",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("once per set"));
}
