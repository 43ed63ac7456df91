//! End-to-end tests of `sweeppose eval`: synthetic test sets from the shipped
//! MoCap clip on the shipped Shelf rig, scored through the binary, and the
//! benchmark folders where ../shared has them. Results are read from
//! `--json`; one test checks that the table says the same.

mod common;

use common::shared;
use serde_json::Value;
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

/// The one JSON document a `--json` run printed, after checking it succeeded.
fn json(o: &std::process::Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!("stdout is not one JSON document ({e}): {}", String::from_utf8_lossy(&o.stdout))
    })
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

#[test]
fn learning_free_scores_the_shelf_region_well() {
    let args =
        ["--no-model", "--frames", "12", "--persons", "2..3", "--region=-1000..2000,-1600..1600"];
    let r = json(&eval_on_shelf("synthetic", &[&args[..], &["--json"]].concat()));
    assert_eq!(r["rig"], "calibration_shelf.json");
    assert_eq!(r["method"], "learning-free");
    assert_eq!(r["frames"], 12);
    let people = r["people"].as_u64().expect("people");
    assert!((24..=36).contains(&people), "{r}");
    assert!(num(&r["mpjpe_mm"]) < 40.0 && num(&r["found_percent"]) > 90.0, "{r}");
    assert!(num(&r["pcp_percent"]) > 80.0 && num(&r["frames_per_second"]) > 0.0, "{r}");
    assert!(r.get("kernels").is_none(), "no kernel comparison asked: {r}");

    // Without --json the same run prints the table of the docs, same figures.
    let o = eval_on_shelf("synthetic", &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    assert!(lines[0].starts_with("| rig | method | frames | people | MPJPE (mm) |"), "{stdout}");
    let cells: Vec<&str> = lines[2].split('|').map(str::trim).collect();
    assert_eq!(cells[1..5], ["calibration_shelf.json", "learning-free", "12", &people.to_string()]);
    assert_eq!(cells[5], format!("{:.1}", num(&r["mpjpe_mm"])), "{stdout}");
    assert_eq!(cells[6], format!("{:.1} %", num(&r["found_percent"])), "{stdout}");
    assert_eq!(cells[7], format!("{:.1}", num(&r["pcp_percent"])), "{stdout}");
    assert_eq!(cells[8], format!("{:.2}", num(&r["ghosts_per_frame"])), "{stdout}");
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
            "--json",
        ],
    );
    let t = json(&o);
    assert_eq!(t["frames"], 10);
    assert_eq!(t["thresholds_mm"], serde_json::json!([25.0, 50.0, 100.0, 200.0, 500.0]));
    let rows = t["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 2, "{t}");
    assert_eq!(
        (&rows[0]["method"], &rows[1]["method"]),
        (&"shelf".into(), &"learning-free".into())
    );
    assert_eq!(rows[0]["detections"], rows[1]["detections"], "same detections for both");
    assert!(rows[0]["detections"].as_u64().expect("count") > 0);
    let at_100 = |r: &Value| num(&r["recall_percent"][2]);
    assert!(at_100(&rows[0]) > 90.0 && at_100(&rows[0]) > at_100(&rows[1]), "{t}");
    for r in rows {
        let recall: Vec<f64> =
            r["recall_percent"].as_array().expect("list").iter().map(num).collect();
        assert!(recall.windows(2).all(|w| w[0] <= w[1]), "recall grows with the threshold: {t}");
        assert!(num(&r["median_error_mm"]) > 0.0);
    }
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);

    let o = eval_on_shelf("depth-recall", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--learning-free"));
}

#[test]
fn campus_runs_end_to_end_on_the_mmpose_fixture_folder() {
    let Some(dir) = shared("mmpose-testdata/campus") else { return };
    let args =
        ["eval", "campus", "--data", dir.to_str().unwrap(), "--no-model", "--frames", "0..2"];
    let o = sweeppose(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("Campus PCP (%), learning-free"), "{stdout}");
    assert!(stdout.contains("| **Total PCP** |"), "{stdout}");
    let r = json(&sweeppose(&[&args[..], &["--json"]].concat()));
    assert_eq!((&r["method"], &r["pcp"]["dataset"]), (&"learning-free".into(), &"Campus".into()));
    assert_eq!(r["pcp"]["frames"], 3);
    assert_eq!(r["pcp"]["average"]["name"], "Average");
    let groups = r["pcp"]["average"]["groups"].as_array().expect("groups");
    assert_eq!(groups.len(), 6);
    assert_eq!(groups[0]["group"], "Head");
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
    let r = json(&sweeppose(&[
        "--quiet",
        "eval",
        "campus",
        "--data",
        tmp.path().to_str().unwrap(),
        "--triangulate",
        "--json",
    ]));
    assert_eq!(r["method"], "triangulation (baseline)");
    let average = num(&r["pcp"]["average"]["total_percent"]);
    // docs/results.md: the triangulation baseline scores 95.8.
    assert!((average - 95.8).abs() < 0.05, "{r}");
    assert_eq!(r["pcp"]["actors"].as_array().map(Vec::len), Some(3));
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
    assert!(String::from_utf8_lossy(&o.stdout).contains("| calibration_shelf.json [0,1,2] |"));
    let flags = ["--no-model", "--cameras", "0,1,2", "--frames", "3", "--json"];
    let r = json(&run(&[&flags[..], &["--depth-planes", "16"]].concat()));
    assert_eq!((&r["rig"], &r["frames"]), (&"calibration_shelf.json [0,1,2]".into(), &3.into()));
    let o = run(&["--no-model", "--persons", "0..2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--persons"));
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
    let r = json(&sweeppose(&[&args[..], &["--y-up", "--json"]].concat()));
    assert_eq!(r["reference"], "S00_P01_T02_Participants1-2_P1_0-100.trc");
    assert_eq!(r["frames_compared"], 100);
    assert!(r["markers"].as_array().expect("markers").len() >= 8, "{r}");
    // Pose2Sim's file is itself a triangulation of these detections.
    assert!(num(&r["median_mm"]) < 5.0, "{r}");
    assert!(num(&r["median_mm"]) <= num(&r["p90_mm"]), "{r}");
    // Without --y-up the axes do not line up and nothing matches within reason.
    let o = sweeppose(&[&args[..], &["--json"]].concat());
    assert!(!o.status.success() || num(&json(&o)["median_mm"]) > 300.0);
}

#[test]
fn panoptic_runs_end_to_end_on_the_mmpose_fixture_folders() {
    for seq in ["160906_band1", "160906_band2"] {
        let Some(dir) = shared(&format!("mmpose-testdata/panoptic_body3d/{seq}")) else { return };
        let args = ["eval", "panoptic", "--data", dir.to_str().unwrap(), "--no-model"];
        let r = json(&sweeppose(&[&args[..], &["--json"]].concat()));
        assert_eq!(r["sequence"], seq, "{r}");
        assert_eq!(r["frames"], 2, "two frame files: {r}");
        assert!(r["bodies"].as_u64().expect("bodies") >= 2, "{r}");
        let ap = r["ap"].as_array().expect("ap");
        assert_eq!(ap.len(), 4);
        assert_eq!(ap[3]["threshold_mm"], 150.0);
        assert!(num(&ap[3]["percent"]) > 90.0, "projected ground truth is found: {r}");
        // The table has the same row.
        let out = sweeppose(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let last = stdout.lines().last().expect("a row");
        assert!(last.starts_with(&format!("| {seq} | ")), "{stdout}");
        assert!(last.contains(&format!(" | {:.1} | ", num(&ap[3]["percent"]))), "{stdout}");
    }
}

/// `--compare-kernel portable` runs the model on the reference kernel too:
/// one JSON document with both, or the two tables one after the other.
#[test]
fn kernel_comparison_is_part_of_the_synthetic_result() {
    let model = shelf_model();
    let args = [
        "--model",
        model.to_str().unwrap(),
        "--frames",
        "3",
        "--region=-1000..2000,-1600..1600",
        "--compare-kernel",
        "portable",
    ];
    let r = json(&eval_on_shelf("synthetic", &[&args[..], &["--json"]].concat()));
    let k = &r["kernels"];
    assert_eq!(k["other"]["kernel"], "portable", "{r}");
    assert!(k["base"]["kernel"].is_string());
    assert!(k["joints"].as_u64().expect("joints") > 0, "{r}");
    // fp32 kernels differ in rounding only.
    assert!(num(&k["mean_move_mm"]) < 1.0, "{r}");
    assert!(num(&k["max_move_mm"]) >= num(&k["p999_move_mm"]));
    assert_eq!(k["base"]["mpjpe_mm"], r["mpjpe_mm"], "the base run is the scored run");

    let o = eval_on_shelf("synthetic", &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 7, "{stdout}");
    assert_eq!(lines[3], "");
    assert!(lines[4].starts_with("| kernels | per-view joints |"), "{stdout}");
    assert!(lines[6].contains(" → portable | "), "{stdout}");

    let o = eval_on_shelf("synthetic", &["--no-model", "--compare-kernel", "portable"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("compares a model's engine kernels"));
}

#[test]
fn mvor_scores_the_method_beside_the_triangulation_baseline() {
    let Some(mvor) = shared("mvor/camma_mvor_2018.json") else {
        return;
    };
    let data = mvor.parent().unwrap().to_str().unwrap().to_string();
    let o = sweeppose(&["--quiet", "eval", "mvor", "--data", &data, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = json(&o);
    assert_eq!(r["detections"], "openpose_kps.json");
    let results = r["results"].as_array().unwrap();
    let methods: Vec<&str> = results.iter().map(|x| x["method"].as_str().unwrap()).collect();
    // Tracked (frames numbered by when they were taken), each frame on its
    // own, and the baseline.
    assert_eq!(methods, ["generic", "generic, per frame", "triangulation (baseline), per frame"]);
    for x in results {
        let rows = x["rows"].as_array().unwrap();
        let groups: Vec<&str> =
            rows.iter().map(|g| g["people_in_frame"].as_str().unwrap()).collect();
        assert_eq!(groups, ["1", "2", "3", "4+", "all"]);
        let all = &rows[4];
        // Every frame of the truth is scored, found or not (the reader's counts).
        assert_eq!((all["frames"].as_u64(), all["people"].as_u64()), (Some(629), Some(1058)));
        for key in ["mpjpe_mm", "pcp_percent", "recall_percent"] {
            let v = num(&all[key]);
            assert!(v > 0.0 && v < if key == "mpjpe_mm" { 500.0 } else { 100.0 }, "{key} {v}");
        }
    }
}

#[test]
fn the_suite_ranks_candidates_by_their_worst_set() {
    let args = [
        "eval",
        "suite",
        "--data",
        "/nonexistent",
        "--only",
        "synthetic Shelf",
        "--frames",
        "6",
        "--candidate",
        "--per-frame --no-refine",
        "--candidate",
        "",
        "--json",
    ];
    let o = sweeppose(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("Campus left out") && stderr.contains("MVOR left out"), "{stderr}");
    let r = json(&o);
    let sets: Vec<&str> =
        r["sets"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(sets, ["synthetic Shelf, fitted", "synthetic Shelf, fitted + swaps + wrong person"]);
    let rows = r["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[1]["label"], "");
    // Changes are against the first row; the worst set is one of the sets.
    assert!(r["changes"][0].as_array().unwrap().iter().all(|d| num(d) == 0.0));
    for (i, row) in rows.iter().enumerate() {
        for (s, score) in row["scores"].as_array().unwrap().iter().enumerate() {
            let d = num(&score["pcp_percent"]) - num(&rows[0]["scores"][s]["pcp_percent"]);
            assert!((num(&r["changes"][i][s]) - d).abs() < 1e-9);
        }
    }
    assert!(sets.contains(&r["worst"][1][0].as_str().unwrap()));
    let chosen = r["chosen"].as_str().unwrap();
    assert!(chosen.is_empty() || chosen == "--per-frame --no-refine", "{chosen}");

    // A candidate is parsed as infer's flags, and a bad one is named.
    let o = sweeppose(&[
        "--quiet",
        "eval",
        "suite",
        "--data",
        "/nonexistent",
        "--candidate",
        "--fusion-treshold 3",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("--candidate \"--fusion-treshold 3\"")
            && stderr.contains("fusion-threshold"),
        "{stderr}"
    );
}
