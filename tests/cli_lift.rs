//! `examples/lift.rs`, the library used without the CLI, gives the same
//! bytes as `sweeppose infer` on the same input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// The example's binary, built beside this test by `cargo test` (examples
/// are built with the tests): `target/<profile>/examples/lift`.
fn lift_binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let profile_dir = exe.parent()?.parent()?;
    let p = profile_dir.join("examples").join(format!("lift{}", std::env::consts::EXE_SUFFIX));
    p.exists().then_some(p)
}

#[test]
fn the_lift_example_prints_what_infer_writes() {
    let Some(lift) = lift_binary() else {
        panic!("examples/lift was not built beside the tests (cargo test builds it)");
    };
    let calibration = data("Calib_qualisys.toml");
    let detections = data("openpose_pose2sim");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("poses.jsonl");
    let infer = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["--quiet", "infer", "--calibration"])
        .arg(&calibration)
        .arg("--detections")
        .arg(&detections)
        .args(["--skeleton", "body25b", "--per-frame", "--model"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/generic.safetensors"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(infer.status.success(), "{}", String::from_utf8_lossy(&infer.stderr));
    let want = std::fs::read(&out).unwrap();
    let got =
        Command::new(lift).arg(&calibration).arg(&detections).arg("body25b").output().unwrap();
    assert!(got.status.success(), "{}", String::from_utf8_lossy(&got.stderr));
    assert!(want.len() > 100 && want.iter().filter(|b| **b == b'\n').count() == 3, "three frames");
    assert_eq!(String::from_utf8_lossy(&got.stdout), String::from_utf8_lossy(&want));
}
