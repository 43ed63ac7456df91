//! End to end: the built `sweeppose cameras` on the fixtures in tests/data.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

fn sweeppose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(args)
        .output()
        .expect("running the sweeppose binary")
}

/// Runs `sweeppose cameras ARGS`, expects success, returns the parsed JSON.
fn cameras_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["cameras"];
    all.extend_from_slice(args);
    let out = sweeppose(&all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{all:?} failed: {stderr}");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{all:?}: bad JSON: {e}"))
}

fn camera_count(json: &serde_json::Value) -> usize {
    json["cameras"].as_array().map_or(0, Vec::len)
}

#[test]
fn shelf_camera_0_centre() {
    let json = cameras_json(&[data("calibration_shelf.json").to_str().unwrap()]);
    assert_eq!(json["units"], "mm");
    assert_eq!(camera_count(&json), 5);
    let cam = &json["cameras"][0];
    assert_eq!(cam["name"], "0");
    let c: Vec<f64> =
        cam["center"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let expect = [-1586.45, -2109.47, 1104.21];
    for (a, b) in c.iter().zip(expect) {
        assert!((a - b).abs() < 0.01, "{c:?}");
    }
}

#[test]
fn panoptic_fixture_gives_five_cameras() {
    let json = cameras_json(&[data("calibration_160906_band1_hd5.json").to_str().unwrap()]);
    assert_eq!(camera_count(&json), 5);
    assert_eq!(json["cameras"][3]["name"], "00_13");
    // Default z-up swap: 00_13's native centre (-183.4, -339.6, 12.3) cm -> (x, z, -y) mm.
    let z = json["cameras"][3]["center"][2].as_f64().unwrap();
    assert!((z - 3396.0).abs() < 1.0, "{z}");
    let keep = cameras_json(&[
        data("calibration_160906_band1_hd5.json").to_str().unwrap(),
        "--panoptic-keep-axes",
        "--panoptic-cameras",
        "00_13",
    ]);
    assert_eq!(camera_count(&keep), 1);
    let y = keep["cameras"][0]["center"][1].as_f64().unwrap();
    assert!((y + 3396.0).abs() < 1.0, "{y}");
}

#[test]
fn every_format_loads_with_format_auto() {
    for (rel, n) in [
        ("calibration_shelf.json", 5),
        ("calibration_campus.json", 3),
        ("calibration_160906_band1_hd5.json", 5),
        ("Calib_qualisys.toml", 4),
        ("easymocap", 6),
        ("easymocap/intri.yml", 6),
        ("easymocap/extri.yml", 6),
    ] {
        let json = cameras_json(&[data(rel).to_str().unwrap(), "--format", "auto"]);
        assert_eq!(camera_count(&json), n, "{rel}");
    }
}

#[test]
fn broken_files_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("cut.json", "{\"0\": {\"R\": [[1, 0, 0], [0, 1"),
        ("cut.toml", "[cam_01]\nmatrix = [ [ 1.0, 0.0"),
        (
            "cut.yml",
            "%YAML:1.0\n---\nK_a: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1.,",
        ),
        (
            "nan.toml",
            "[c]\nsize = [10, 10]\nmatrix = [[1, 0, 5], [0, 1, 5], [0, 0, 1]]\ndistortions = [0, 0, 0, 0]\nrotation = [0, nan, 0]\ntranslation = [0, 0, 1]\n",
        ),
        ("unknown.txt", "hello"),
    ];
    for (name, text) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = sweeppose(&["cameras", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} succeeded");
        assert!(stderr.contains(path.to_str().unwrap()), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    // A Panoptic camera that is not in the file.
    let out = sweeppose(&[
        "cameras",
        data("calibration_160906_band1_hd5.json").to_str().unwrap(),
        "--panoptic-cameras",
        "00_03,00_99",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("camera \"00_99\""), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_rig_with_more_cameras_than_the_cap_is_a_clear_error() {
    let cal = data("calibration_shelf.json");
    let out = sweeppose(&["cameras", cal.to_str().unwrap(), "--max-cameras", "3"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("calibration_shelf.json") && stderr.contains("5 cameras; the cap is 3"),
        "{stderr}"
    );
}
