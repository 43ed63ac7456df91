//! End to end: `sweeppose calibrate` on real Campus detections (skipped where
//! ../shared/data is absent): the rig written reads back, works in `infer`,
//! and its report says what it rests on; bad flags and files fail cleanly.

mod common;

use std::process::{Command, Output};

fn sweeppose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(args)
        .output()
        .expect("running the sweeppose binary")
}

#[test]
fn campus_calibrates_writes_reads_back_and_infers() {
    let Some(det) = common::shared("campus/pred_campus_maskrcnn_hrnet_coco.testframes.json") else {
        return;
    };
    let cal = common::data("calibration_campus.json");
    let dir = tempfile::tempdir().expect("temp dir");
    let rig = dir.path().join("rig.toml");
    let report = dir.path().join("report.json");
    let png = dir.path().join("rig.png");
    let (cal, det) = (cal.to_str().unwrap(), det.to_str().unwrap());
    let out = sweeppose(&[
        "--quiet",
        "calibrate",
        "--calibration",
        cal,
        "--detections",
        det,
        "--out",
        rig.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--reference",
        cal,
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "calibrate failed: {}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| camera | median px"), "{table}");

    // The report: every camera within the limit, resting on most frames.
    let text = std::fs::read_to_string(&report).expect("report written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("report is JSON");
    let limit = json["limit_px"].as_f64().expect("limit_px");
    let cameras = json["cameras"].as_array().expect("cameras");
    assert_eq!(cameras.len(), 3);
    for c in cameras {
        let median = c["median_px"].as_f64().expect("median_px");
        assert!(median.is_finite() && median < limit, "{c}");
        assert!(c["frames"].as_u64().unwrap_or(0) > 200, "{c}");
    }
    // Against the reference: rotations agree to a degree (measured 0.34°).
    let worst = json["reference"]["worst_rotation_deg"].as_f64().expect("comparison");
    assert!(worst < 1.0, "worst rotation error {worst}°");
    assert!(std::fs::read(&png).expect("png written").starts_with(b"\x89PNG"));

    // It reads back, and infer runs on it.
    let listed = sweeppose(&["cameras", rig.to_str().unwrap()]);
    assert!(listed.status.success(), "{}", String::from_utf8_lossy(&listed.stderr));
    let poses = dir.path().join("poses.jsonl");
    let inferred = sweeppose(&[
        "--quiet",
        "infer",
        "--calibration",
        rig.to_str().unwrap(),
        "--detections",
        det,
        "--out",
        poses.to_str().unwrap(),
    ]);
    assert!(inferred.status.success(), "{}", String::from_utf8_lossy(&inferred.stderr));
    let lines = std::fs::read_to_string(&poses).expect("poses written");
    assert_eq!(lines.lines().count(), 222);
}

#[test]
fn bad_flags_and_files_fail_with_a_message_naming_them() {
    let cal = common::data("calibration_campus.json");
    let cal = cal.to_str().unwrap();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("rig.toml");
    let out = out.to_str().unwrap();
    let missing = dir.path().join("nothing.json");
    let cases: [(Vec<&str>, &str); 4] = [
        (vec!["--detections", missing.to_str().unwrap()], "nothing.json"),
        (vec!["--detections", missing.to_str().unwrap(), "--person-height", "3"], "person-height"),
        (
            vec!["--detections", missing.to_str().unwrap(), "--distance", "0", "9", "2.0"],
            "no camera '9'",
        ),
        (vec!["--detections", missing.to_str().unwrap(), "--hypotheses", "0"], "hypotheses"),
    ];
    for (extra, expect) in cases {
        let mut args = vec!["calibrate", "--calibration", cal, "--out", out];
        args.extend(extra.iter().copied());
        let result = sweeppose(&args);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(!result.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert!(!std::path::Path::new(out).exists(), "nothing is written on failure");
}

/// Issue 30's synthetic dome cut to 5 cameras, 3 people, the fitted detector
/// (skipped where ../shared/data is absent). A camera placed through two
/// pairs gets its rotation chained from both, about a degree off, and a near
/// camera sees the far cameras' triangulation errors magnified: scored with
/// that rotation held and the plain threshold (the placement before), this
/// rig came out 0.84° off; with the whole pose refitted, 0.13°.
#[test]
fn cameras_placed_through_chained_pairs_come_out_within_the_limit() {
    let Some(panoptic) = common::shared("panoptic/160906_band1/calibration_160906_band1.json")
    else {
        return;
    };
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/models/detector-noise.json");
    let out = sweeppose(&[
        "--quiet",
        "eval",
        "calibration",
        "--json",
        "--no-real",
        "--persons",
        "3",
        "--only",
        "Panoptic dome 5",
        "--panoptic",
        panoptic.to_str().unwrap(),
        "--detector",
        models,
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let row = &table["rows"][0];
    assert_eq!(row["rig"], "Panoptic dome 5 spread", "{table}");
    assert_eq!(row["passed"], true, "{row}");
    let worst = row["worst_rotation_deg"].as_f64().expect("a rotation error");
    assert!(worst < 0.3, "worst rotation {worst}° (limit 0.3°)");
}
