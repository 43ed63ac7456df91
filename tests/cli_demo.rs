//! End-to-end test of `sweeppose demo`: the built-in scene, model and rig,
//! a few frames, every output written and the accuracy table printed (as
//! JSON with `--json`, as the Markdown table without).

use std::process::Command;

fn demo(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["demo", "--frames", "6", "--persons", "3", "--out", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn demo_runs_from_built_in_data_and_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = demo(&out, &["--json"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for f in ["poses.jsonl", "detections.jsonl", "frame_0003.png"] {
        assert!(out.join(f).is_file(), "{f} missing; {stderr}");
    }
    let lines = std::fs::read_to_string(out.join("poses.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON document");
    assert_eq!((&r["frames"], &r["persons"], &r["cameras"]), (&6.into(), &3.into(), &5.into()));
    let rows = r["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 2, "{r}");
    assert_eq!(rows[0]["method"], "models/shelf.safetensors (built in)");
    assert_eq!(rows[1]["method"], "learning-free");
    for row in rows {
        let f = |k: &str| row[k].as_f64().unwrap_or_else(|| panic!("{k}: {row}"));
        assert!(f("mpjpe_mm") < 40.0 && f("found_percent") > 90.0, "{r}");
        assert!(f("pcp_percent") > 80.0 && f("frames_per_second") > 0.0, "{r}");
        assert!(f("ghosts_per_frame") >= 0.0);
    }

    // The table: the same figures, rounded.
    let o = demo(&dir.path().join("again"), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let table: Vec<&str> = stdout.lines().collect();
    assert_eq!(table.len(), 4, "{stdout}");
    assert_eq!(
        table[0],
        "| method | MPJPE (mm) | PCP (%) | people found | ghosts per frame | frames/s |"
    );
    for (line, row) in table[2..].iter().zip(rows) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let f = |k: &str| row[k].as_f64().expect("number");
        assert_eq!(cells[1], row["method"]);
        assert_eq!(cells[2], format!("{:.1}", f("mpjpe_mm")), "{stdout}");
        assert_eq!(cells[3], format!("{:.1}", f("pcp_percent")), "{stdout}");
        assert_eq!(cells[4], format!("{:.1} %", f("found_percent")), "{stdout}");
        assert_eq!(cells[5], format!("{:.2}", f("ghosts_per_frame")), "{stdout}");
    }
}
