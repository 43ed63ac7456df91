//! End-to-end tests of `sweeppose infer --out` with CSV and TRC files, with
//! and without tracking, on a synthetic Shelf scene.

mod common;
use common::data;
use nalgebra::Point3;
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::process::Command;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

fn people(frame: u64) -> Vec<[Point3<f64>; 17]> {
    let t = frame as f64;
    vec![
        Figure::standing(-600.0 + 30.0 * t, -900.0, 0.4).joints(),
        Figure { height_mm: 1600.0, ..Figure::standing(1200.0, 500.0 - 30.0 * t, 2.5) }.joints(),
    ]
}

/// Writes 4 frames of detections; returns the temp dir and the file.
fn detections() -> (tempfile::TempDir, PathBuf) {
    let rig = read_calibration(&data("calibration_shelf.json"), &CalibrationOptions::default())
        .unwrap()
        .rig;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("detections.jsonl");
    let mut rng = rand::rngs::StdRng::seed_from_u64(8);
    let frames: Vec<_> = (0..4)
        .map(|f| observe(&rig, &people(f), &ObserveParams { noise_px: 0.5 }, f, &mut rng).0)
        .collect();
    let mut file = std::fs::File::create(&path).unwrap();
    sweeppose_io::detections::jsonl::write(&mut file, &rig, &frames).unwrap();
    (dir, path)
}

/// `infer` that must succeed: its stderr.
fn infer_ok(detections: &Path, out: &Path, extra: &[&str]) -> String {
    let o = infer(detections, out, extra);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{stderr}");
    stderr
}

fn infer(detections: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["infer", "--no-model", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .arg("--detections")
        .arg(detections)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn csv_has_a_row_per_frame_pose_and_joint() {
    let (dir, det) = detections();
    let out_path = dir.path().join("poses.csv");
    infer_ok(&det, &out_path, &["--track", "--track-birth", "1"]);
    let text = std::fs::read_to_string(&out_path).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(text.lines().next(), Some(sweeppose_io::output::csv::HEADER));
    assert_eq!(rows.len(), 4 * 2 * 17);
    assert!(rows.iter().all(|r| r.len() == 10));
    assert_eq!((rows[0][3], rows[0][4]), ("nose", "Nose"));
    assert_eq!((rows[16][3], rows[16][4]), ("right_ankle", "RAnkle"));
    let ids: std::collections::BTreeSet<&str> = rows.iter().map(|r| r[2]).collect();
    assert_eq!(ids.into_iter().collect::<Vec<_>>(), ["1", "2"], "two tracks, no blanks");
    // The first person's nose, frame 0, within 50 mm of the truth.
    let truth = people(0);
    let found = rows.iter().filter(|r| r[0] == "0" && r[3] == "nose").any(|r| {
        let p = Point3::new(r[5].parse().unwrap(), r[6].parse().unwrap(), r[7].parse().unwrap());
        (p - truth[0][0]).norm() < 50.0
    });
    assert!(found, "frame 0 has person 0's nose");
}

#[test]
fn trc_writes_the_best_pose_or_one_file_per_track() {
    let (dir, det) = detections();
    let out_path = dir.path().join("poses.trc");
    // The defaults: metres, Y up (what OpenSim reads as it is).
    infer_ok(&det, &out_path, &["--per-frame", "--fps", "60"]);
    let text = std::fs::read_to_string(&out_path).unwrap();
    let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split('\t').collect()).collect();
    assert_eq!(lines[0], ["PathFileType", "4", "(X/Y/Z)", "poses.trc"]);
    assert_eq!(lines[2], ["60", "60", "4", "17", "m", "60", "1", "4"]);
    assert_eq!(lines[3][2], "nose");
    assert_eq!(lines.len(), 5 + 4);
    // Y up, metres: TRC Y is world z: a nose is 1.4 to 1.8 m up.
    let y: f64 = lines[5][3].parse().unwrap();
    assert!((1.4..1.8).contains(&y), "nose height {y} m");

    let flags = ["--track-birth", "1", "--trc-units", "mm", "--trc-z-up"];
    let stderr = infer_ok(&det, &out_path, &flags);
    for id in [1, 2] {
        let p = dir.path().join(format!("poses_track{id}.trc"));
        assert!(stderr.contains(&p.display().to_string()), "{stderr}");
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().count(), 5 + 4, "{}", p.display());
        assert!(text.lines().nth(2).unwrap().starts_with("30\t30\t4\t17\tmm"));
        // The world's axes: Z is up, a nose 1400 to 1800 mm up.
        let nose_z: f64 = text.lines().nth(5).unwrap().split('\t').nth(4).unwrap().parse().unwrap();
        assert!((1400.0..1800.0).contains(&nose_z), "nose height {nose_z} mm");
    }
    assert!(!dir.path().join("poses_track3.trc").exists());
}

#[test]
fn an_unknown_output_extension_is_named_before_any_work() {
    let (dir, det) = detections();
    let out = infer(&det, &dir.path().join("poses.xlsx"), &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("\".xlsx\"") && stderr.contains(".trc"), "{stderr}");
    assert!(!stderr.contains("depth planes"), "no estimation ran: {stderr}");
    assert!(!dir.path().join("poses.xlsx").exists());
}

#[test]
fn offline_smoothing_keeps_every_track_and_placed_joint() {
    let (dir, det) = detections();
    let plain = dir.path().join("plain.jsonl");
    let smoothed = dir.path().join("smoothed.jsonl");
    let track = ["--track", "--track-birth", "1"];
    assert!(infer(&det, &plain, &[&track[..], &["--no-smooth-offline"]].concat()).status.success());
    let out =
        infer(&det, &smoothed, &[&track[..], &["--smooth-offline", "--limb-lengths"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a = sweeppose_io::output::jsonl::read_poses(&plain).unwrap();
    let b = sweeppose_io::output::jsonl::read_poses(&smoothed).unwrap();
    assert_eq!(a.len(), b.len());
    let mut moved: f64 = 0.0;
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(fa.poses.len(), fb.poses.len());
        for (pa, pb) in fa.poses.iter().zip(&fb.poses) {
            assert_eq!(pa.track_id, pb.track_id);
            for (ka, kb) in pa.keypoints.iter().zip(&pb.keypoints) {
                assert_eq!(ka.confidence > 0.0, kb.confidence > 0.0);
                moved = moved.max((ka.x - kb.x).abs().max((ka.z - kb.z).abs()));
            }
        }
    }
    assert!(moved > 0.0 && moved < 200.0, "{moved} mm");
    // Without tracking there is nothing to smooth: refused, not ignored.
    let out = infer(&det, &smoothed, &["--per-frame", "--smooth-offline"]);
    assert!(!out.status.success());
    // Tracked and smoothed is what infer does unasked (the fitted noise).
    let default = dir.path().join("default.jsonl");
    infer_ok(&det, &default, &["--track-birth", "1"]);
    let c = sweeppose_io::output::jsonl::read_poses(&default).unwrap();
    assert!(c.iter().flat_map(|f| &f.poses).all(|p| p.track_id.is_some()));
    assert_ne!(a, c, "smoothed by default");
}

#[test]
fn fast_runs_the_models_fast_variant_or_says_it_has_none() {
    let (dir, det) = detections();
    let run = |extra: &[&str], out: &Path| {
        Command::new(env!("CARGO_BIN_EXE_sweeppose"))
            .args(["infer", "--per-frame", "--calibration"])
            .arg(data("calibration_shelf.json"))
            .arg("--detections")
            .arg(&det)
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    let fast = dir.path().join("fast.jsonl");
    let out = run(&["--model", "shelf", "--fast"], &fast);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Both people of every frame, as the full model finds them.
    let poses = sweeppose_io::output::jsonl::read_poses(&fast).unwrap();
    assert_eq!(poses.len(), 4);
    assert!(poses.iter().all(|f| f.poses.len() == 2), "{poses:?}");
    // A file beside which no fast variant lies, and which no shipped model
    // is named after, is refused by name.
    let own = dir.path().join("mine.safetensors");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/shelf.safetensors"), &own)
        .unwrap();
    let out = run(&["--model", own.to_str().unwrap(), "--fast"], &fast);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("mine.safetensors") && stderr.contains("no fast variant"), "{stderr}");
}
