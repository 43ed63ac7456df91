//! `examples/lift.rs`, the library used without the CLI, gives the same
//! bytes as `sweeppose infer` on the same input, with the default options
//! and with a set of others (given to the example as JSON, to `infer` as
//! flags).

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// The example's binary, built beside this test by `cargo test` (examples
/// are built with the tests): `target/<profile>/examples/lift`.
fn lift_binary() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let p = profile_dir.join("examples").join(format!("lift{}", std::env::consts::EXE_SUFFIX));
    assert!(p.exists(), "examples/lift was not built beside the tests (cargo test builds it)");
    p
}

/// `infer`'s bytes with `flags`, and the example's with the detections'
/// joint set `skeleton` and, where given, the options file `options`.
fn both(
    calibration: &Path,
    detections: &Path,
    flags: &[&str],
    skeleton: &str,
    options: Option<&str>,
) -> [Vec<u8>; 2] {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("poses.jsonl");
    let infer = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["--quiet", "infer", "--calibration"])
        .arg(calibration)
        .arg("--detections")
        .arg(detections)
        .args(["--skeleton", skeleton])
        .args(flags)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(infer.status.success(), "{}", String::from_utf8_lossy(&infer.stderr));
    let mut lift = Command::new(lift_binary());
    lift.arg(calibration).arg(detections).arg(skeleton);
    if let Some(json) = options {
        let file = dir.path().join("options.json");
        std::fs::write(&file, json).unwrap();
        lift.arg(file);
    }
    let got = lift.output().unwrap();
    assert!(got.status.success(), "{}", String::from_utf8_lossy(&got.stderr));
    [std::fs::read(&out).unwrap(), got.stdout]
}

#[test]
fn the_lift_example_prints_what_infer_writes_by_default_and_with_other_options() {
    let calibration = data("Calib_qualisys.toml");
    let detections = data("openpose_pose2sim");
    let [want, got] = both(&calibration, &detections, &[], "body25b", None);
    assert!(want.len() > 100 && want.iter().filter(|b| **b == b'\n').count() == 3, "three frames");
    assert!(String::from_utf8_lossy(&want).contains("\"track_id\":"), "tracked by default");
    assert_eq!(String::from_utf8_lossy(&got), String::from_utf8_lossy(&want));
    let flags = ["--per-frame", "--fusion-threshold", "60", "--no-refine"];
    let json = r#"{"track": false, "fusion_threshold": 60, "refine": false}"#;
    let [want_other, got] = both(&calibration, &detections, &flags, "body25b", Some(json));
    assert_ne!(want_other, want, "the options change the output");
    assert_eq!(String::from_utf8_lossy(&got), String::from_utf8_lossy(&want_other));
}
