//! End-to-end tests of `sweeppose eval`: synthetic test sets from the shipped
//! MoCap clip on the shipped Shelf rig, scored through the binary, and the
//! benchmark folders where ../shared has them.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

fn sweeppose(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose")).args(args).output().expect("runs")
}

/// `sweeppose --quiet eval <what>` on the shipped Shelf rig and MoCap clip,
/// then `extra`.
fn eval_on_shelf(what: &str, extra: &[&str]) -> std::process::Output {
    let (cal, mocap) = (data("calibration_shelf.json"), data("mocap"));
    let mut args = vec!["--quiet", "eval", what, "--calibration", cal.to_str().unwrap()];
    args.extend(["--mocap", mocap.to_str().unwrap()]);
    args.extend(extra);
    sweeppose(&args)
}

fn shelf_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models/shelf.safetensors")
}

/// The numbers of the table's one result row.
fn row(stdout: &str) -> Vec<String> {
    let line = stdout.lines().last().expect("a row");
    line.split('|').map(|c| c.trim().trim_end_matches(" %").to_string()).collect()
}

#[test]
fn learning_free_scores_the_shelf_region_well() {
    let o = eval_on_shelf(
        "synthetic",
        &["--no-model", "--frames", "12", "--persons", "2..3", "--region=-1000..2000,-1600..1600"],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = row(&stdout);
    // | rig | method | frames | people | MPJPE | found | PCP | ghosts | fps |
    assert_eq!(r[1], "calibration_shelf.json");
    assert_eq!(r[3], "12");
    let people: usize = r[4].parse().unwrap();
    assert!((24..=36).contains(&people), "{stdout}");
    let mpjpe: f64 = r[5].parse().unwrap();
    let found: f64 = r[6].parse().unwrap();
    assert!(mpjpe < 40.0 && found > 90.0, "{stdout}");
}

#[test]
fn bad_region_and_empty_pool_fail_cleanly() {
    let o = eval_on_shelf("synthetic", &["--no-model", "--region=5..1,0..1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("X0..X1,Y0..Y1"));
    let o = eval_on_shelf("synthetic", &["--no-model", "--hold-out", "no-such-motion"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("matching --hold-out"));
}

/// The shipped Shelf model reads person depth far better than the
/// learning-free argmax; the table has a row per method and the PNG is drawn.
#[test]
fn depth_recall_compares_methods_and_draws_the_curve() {
    let model = shelf_model();
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("recall.png");
    let o = eval_on_shelf(
        "depth-recall",
        &[
            "--frames",
            "10",
            "--region=-1000..2000,-1600..1600",
            "--models",
            model.to_str().unwrap(),
            "--names",
            "shelf",
            "--learning-free",
            "--png",
            png.to_str().unwrap(),
        ],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: Vec<Vec<String>> = stdout
        .lines()
        .skip(2)
        .map(|l| l.split('|').map(|c| c.trim().trim_end_matches(" %").to_string()).collect())
        .collect();
    // | method | detections | <=25 | <=50 | <=100 | <=200 | <=500 | median |
    assert_eq!(rows.len(), 2, "{stdout}");
    assert_eq!((rows[0][1].as_str(), rows[1][1].as_str()), ("shelf", "learning-free"));
    assert_eq!(rows[0][2], rows[1][2], "same detections for both");
    let at_100 = |r: &Vec<String>| r[5].parse::<f64>().unwrap();
    assert!(at_100(&rows[0]) > 90.0 && at_100(&rows[0]) > at_100(&rows[1]), "{stdout}");
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);

    let o = eval_on_shelf("depth-recall", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--learning-free"));
}

/// `../shared/data/<rel>`, or `None` (with a note) when this clone has none.
fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (shared data is not part of a clone)", p.display());
        None
    }
}

#[test]
fn campus_runs_end_to_end_on_the_mmpose_fixture_folder() {
    let Some(dir) = shared("mmpose-testdata/campus") else { return };
    let o = sweeppose(&[
        "eval",
        "campus",
        "--data",
        dir.to_str().unwrap(),
        "--no-model",
        "--frames",
        "0..2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Campus PCP (%), learning-free"), "{stdout}");
    assert!(stdout.contains("| **Total PCP** |"), "{stdout}");
}

#[test]
fn campus_with_real_detections_scores_like_the_documented_table() {
    let Some(dir) = shared("campus") else { return };
    let cal = data("calibration_campus.json");
    // The shared folder holds the test-frame detections but not the calibration.
    let tmp = tempfile::tempdir().unwrap();
    for f in ["actorsGT.mat", "pred_campus_maskrcnn_hrnet_coco.testframes.json"] {
        std::fs::copy(dir.join(f), tmp.path().join(f)).unwrap();
    }
    std::fs::copy(&cal, tmp.path().join("calibration_campus.json")).unwrap();
    let o = sweeppose(&[
        "--quiet",
        "eval",
        "campus",
        "--data",
        tmp.path().to_str().unwrap(),
        "--triangulate",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let total = stdout.lines().find(|l| l.starts_with("| **Total PCP**")).expect("total row");
    let average: f64 = total.rsplit('|').nth(1).unwrap().trim().trim_matches('*').parse().unwrap();
    // docs/results.md: the triangulation baseline scores 95.8.
    assert!((average - 95.8).abs() < 0.05, "{stdout}");
}

#[test]
fn a_dataset_folder_without_detections_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let o = sweeppose(&["eval", "shelf", "--data", tmp.path().to_str().unwrap(), "--no-model"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give --detections"));
}

#[test]
fn camera_subsets_and_shape_flags_are_checked() {
    let model = shelf_model();
    let run = |extra: &[&str]| eval_on_shelf("synthetic", extra);
    let o = run(&["--no-model", "--cameras", "0,9"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no camera \"9\""));
    let o = run(&["--model", model.to_str().unwrap(), "--depth-planes", "16"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("fixed by the model"));
    let o = run(&["--no-model", "--cameras", "0,1,2", "--frames", "3", "--depth-planes", "16"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("calibration_shelf.json [0,1,2]"));
}

#[test]
fn trc_comparison_agrees_with_pose2sim_on_its_demo() {
    let Some(session) = shared("real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session") else {
        return;
    };
    let trial = session.join("S00_P01_MultiParticipants/S00_P01_T02_Participants1-2");
    let tmp = tempfile::tempdir().unwrap();
    let poses = tmp.path().join("p.jsonl");
    let calibration = session.join("S00_Calibration/Calib_qualisys.toml");
    let o = sweeppose(&[
        "--quiet",
        "infer",
        "--calibration",
        calibration.to_str().unwrap(),
        "--detections",
        trial.join("pose").to_str().unwrap(),
        "--skeleton",
        "body25b",
        "--triangulate",
        "--out",
        poses.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = trial.join("pose-3d/S00_P01_T02_Participants1-2_P1_0-100.trc");
    let args = [
        "--quiet",
        "eval",
        "trc",
        "--pred",
        poses.to_str().unwrap(),
        "--reference",
        reference.to_str().unwrap(),
    ];
    let o = sweeppose(&[&args[..], &["--y-up"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = row(&String::from_utf8_lossy(&o.stdout));
    // | reference | compared | without | median | mean | p90 | poses/frame |
    assert_eq!(r[2], "100");
    let median: f64 = r[4].parse().unwrap();
    // Pose2Sim's file is itself a triangulation of these detections.
    assert!(median < 5.0, "{r:?}");
    // Without --y-up the axes do not line up and nothing matches within reason.
    let o = sweeppose(&args);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!o.status.success() || row(&stdout)[4].parse::<f64>().unwrap() > 300.0, "{stdout}");
}

#[test]
fn panoptic_runs_end_to_end_on_the_mmpose_fixture_folders() {
    for seq in ["160906_band1", "160906_band2"] {
        let Some(dir) = shared(&format!("mmpose-testdata/panoptic_body3d/{seq}")) else { return };
        let out = sweeppose(&["eval", "panoptic", "--data", dir.to_str().unwrap(), "--no-model"]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let r = row(&stdout);
        // | seq | cameras | method | frames | bodies | AP25 | AP50 | AP100 | AP150 | MPJPE | recall | fps |
        assert_eq!(r[1], seq, "{stdout}");
        assert_eq!(r[4], "2", "two frame files: {stdout}");
        let bodies: usize = r[5].parse().unwrap();
        assert!(bodies >= 2, "{stdout}");
        let ap150: f64 = r[9].parse().unwrap();
        assert!(ap150 > 90.0, "projected ground truth is found: {stdout}");
    }
}
