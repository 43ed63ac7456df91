//! End-to-end tests of `sweeppose bench` and of `SWEEPPOSE_KERNEL`: the JSON
//! object has the documented shape with positive figures, and a kernel that
//! does not exist or cannot run is a clear error.

use std::process::Command;
use sweeppose_core::nets::Kernel;

fn sweeppose() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sweeppose"));
    c.env_remove("SWEEPPOSE_KERNEL");
    c
}

#[test]
fn bench_json_has_every_figure_for_the_kernel_asked_for() {
    let kernel = Kernel::best().name();
    let o = sweeppose()
        .args(["bench", "--json", "--quiet", "--seconds", "0.01", "--kernels", kernel])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(doc["kernel"], kernel);
    // The CPU it ran on, with the flags the kernels choose by.
    assert!(doc["cpu"]["model"].is_string(), "{doc}");
    assert!(doc["cpu"]["flags"].is_array(), "{doc}");
    let k = &doc["kernels"][kernel];
    for net in ["jointnet_poses_per_s", "posenet_poses_per_s"] {
        for batch in ["1", "15", "64"] {
            let v = k[net][batch].as_f64().unwrap_or(0.0);
            assert!(v > 0.0, "{net} at batch {batch}: {v}");
        }
    }
    for frames in ["fps_shelf", "fps_campus"] {
        for mode in ["stream", "batched"] {
            assert!(k[frames][mode].as_f64().unwrap_or(0.0) > 0.0, "{frames} {mode}");
        }
        let shares = &k[frames]["stream_shares"];
        let sum: f64 = ["score_volumes", "posenet", "jointnet", "fusion"]
            .iter()
            .map(|s| shares[s].as_f64().unwrap_or(-1.0))
            .sum();
        assert!((sum - 1.0).abs() < 1e-6, "{frames} shares sum to {sum}");
        // The fast preset (the built-in Shelf model's fast variant).
        assert!(doc["fast"][frames]["stream"].as_f64().unwrap_or(0.0) > 0.0, "fast {frames}");
    }
    assert_eq!(doc["fast"]["model"], "shelf-fast");
}

#[test]
fn a_reader_that_goes_away_ends_the_output_without_a_panic() {
    let mut child = sweeppose()
        .args(["bench", "--json", "--quiet", "--seconds", "0.01", "--kernels", "portable"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Nobody reads: the JSON is printed into a closed pipe.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(o.status.success(), "{stderr}");
}

#[test]
fn an_unknown_or_unavailable_kernel_is_a_clear_error() {
    let o = sweeppose()
        .env("SWEEPPOSE_KERNEL", "quantum")
        .args(["bench", "--frame", "2,1", "--seconds", "0.01"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("SWEEPPOSE_KERNEL=quantum") && stderr.contains("avx2"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let o = sweeppose().args(["bench", "--kernels", "nope", "--seconds", "0.01"]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown kernel 'nope'"));
    if let Some(missing) = Kernel::ALL.into_iter().find(|k| !k.is_available()) {
        let o = sweeppose()
            .env("SWEEPPOSE_KERNEL", missing.name())
            .args(["bench", "--frame", "2,1"])
            .output()
            .unwrap();
        assert!(!o.status.success());
        assert!(String::from_utf8_lossy(&o.stderr).contains("lacks the features"));
    }
}

#[test]
fn a_single_frame_reports_time_and_memory() {
    let o = sweeppose().args(["bench", "--frame", "3,2", "--seconds", "0.01"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("3 cameras, 2 persons") && stdout.contains("ms per frame"), "{stdout}");
}
