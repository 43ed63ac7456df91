//! End-to-end tests of `sweeppose detections` on the committed fixtures.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(args)
        .output()
        .expect("the sweeppose binary runs")
}

fn detections(path: &Path, calibration: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "detections".as_ref(),
        path.as_os_str(),
        "--calibration".as_ref(),
        calibration.as_os_str(),
    ];
    args.extend(extra.iter().map(|s| std::ffi::OsStr::new(*s)));
    run(&args)
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn shelf_pickle_summary() {
    let out = detections(&data("shelf_pred.pkl"), &data("calibration_shelf.json"), &[]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(stdout.starts_with("3 frames (0..2), skeleton coco17 -> coco17"), "{stdout}");
    // Per-camera totals over the 3 frames, counted with numpy.
    for line in [
        "camera 0: 11 poses",
        "camera 1: 9 poses",
        "camera 2: 15 poses",
        "camera 3: 12 poses",
        "camera 4: 12 poses",
    ] {
        assert!(stdout.contains(line), "expected '{line}' in: {stdout}");
    }
}

#[test]
fn out_jsonl_reads_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let jsonl = dir.path().join("shelf.jsonl");
    let jsonl_arg = jsonl.to_str().unwrap();
    let out =
        detections(&data("shelf_pred.pkl"), &data("calibration_shelf.json"), &["--out", jsonl_arg]);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert_eq!(std::fs::read_to_string(&jsonl).unwrap().lines().count(), 3);

    let first = text(&out.stdout);
    let again = detections(&jsonl, &data("calibration_shelf.json"), &[]);
    assert!(again.status.success(), "stderr: {}", text(&again.stderr));
    assert_eq!(text(&again.stdout), first);

    // The same frames through the library, pose for pose.
    use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
    use sweeppose_io::detections::{DetectionOptions, read_detections};
    let rig = read_calibration(&data("calibration_shelf.json"), &CalibrationOptions::default())
        .unwrap()
        .rig;
    let a = read_detections(&data("shelf_pred.pkl"), &rig, &DetectionOptions::default()).unwrap();
    let b = read_detections(&jsonl, &rig, &DetectionOptions::default()).unwrap();
    assert_eq!(a.frames, b.frames);
}

#[test]
fn openpose_fixture_with_skeleton_and_camera_map() {
    let out = detections(
        &data("openpose_pose2sim"),
        &data("calibration_shelf.json"),
        &[
            "--skeleton",
            "body25b",
            "--camera-map",
            "cam01_json=0,cam02_json=1,cam03_json=2,cam04_json=3",
            "--frames",
            "1..2",
        ],
    );
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "stderr: {}", text(&out.stderr));
    assert!(stdout.starts_with("2 frames (1..2), skeleton body25b -> coco17"), "{stdout}");
    // cam01 frames 1, 2: 2 + 3 poses (frame 1's emptied person skipped).
    assert!(stdout.contains("camera 0: 5 poses"), "{stdout}");
    assert!(stdout.contains("camera 4: 0 poses"), "{stdout}");
}

#[test]
fn broken_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.pkl");
    let bytes = std::fs::read(data("shelf_pred.pkl")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let bad_json = dir.path().join("bad.jsonl");
    std::fs::write(&bad_json, "{\"frame\": 0, \"views\": {\"0\": [{\"keypoints\": 3}]}}\n")
        .unwrap();
    let cases: Vec<(PathBuf, Vec<&str>, &str)> = vec![
        (cut.clone(), vec![], "pickle stream"),
        (bad_json.clone(), vec![], "line 1, camera \"0\""),
        (data("release/p5.pkl"), vec![], "protocol 5"),
        (data("openpose_pose2sim"), vec![], "--skeleton body25b"),
        (data("shelf_pred.pkl"), vec!["--format", "coco"], "--coco-pattern"),
    ];
    for (path, extra, expect) in cases {
        let out = detections(&path, &data("calibration_shelf.json"), &extra);
        let stderr = text(&out.stderr);
        assert!(!out.status.success(), "{} succeeded", path.display());
        assert!(
            stderr.contains(&path.display().to_string()),
            "stderr should name {}: {stderr}",
            path.display()
        );
        assert!(stderr.contains(expect), "expected '{expect}' in: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn a_view_with_more_poses_than_the_cap_is_a_clear_error() {
    // The Shelf fixture has up to 5 poses in a view; a cap of 2 refuses it.
    let out = detections(
        &data("shelf_pred.pkl"),
        &data("calibration_shelf.json"),
        &["--max-persons", "2"],
    );
    let stderr = text(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("shelf_pred.pkl") && stderr.contains("the cap is 2"), "{stderr}");
    assert!(stderr.contains("frame ") && stderr.contains("camera "), "{stderr}");
}
