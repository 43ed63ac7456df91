//! End-to-end test of `sweeppose demo`: the built-in scene, model and rig,
//! a few frames, every output written and the accuracy table printed.

use std::process::Command;

#[test]
fn demo_runs_from_built_in_data_and_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["demo", "--frames", "6", "--persons", "3", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for f in ["poses.jsonl", "detections.jsonl", "frame_0003.png"] {
        assert!(out.join(f).is_file(), "{f} missing; {stderr}");
    }
    let lines = std::fs::read_to_string(out.join("poses.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6);
    // One row per method: | name | MPJPE | PCP | found | ghosts | fps |
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .filter(|l| l.contains("shelf.safetensors") || l.contains("learning-free"))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    for r in &rows {
        let mpjpe: f64 = r[2].parse().unwrap();
        let found: f64 = r[4].trim_end_matches(" %").parse().unwrap();
        assert!(mpjpe < 40.0 && found > 90.0, "{stdout}");
    }
}
