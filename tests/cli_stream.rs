//! End-to-end tests of `sweeppose stream`: synthetic frames on the shipped
//! Shelf rig piped in as detection JSON Lines, one broken line among them.

mod common;
use common::data;
use nalgebra::Point3;
use rand::SeedableRng;
use std::io::Write;
use std::process::{Command, Stdio};
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

fn people(frame: u64) -> Vec<[Point3<f64>; 17]> {
    let t = frame as f64;
    vec![
        Figure::standing(-600.0 + 30.0 * t, -900.0, 0.4).joints(),
        Figure::standing(900.0, 600.0 - 30.0 * t, 2.5).joints(),
    ]
}

/// Three frames of detection JSON Lines with a broken line after the second.
fn input() -> String {
    let rig = read_calibration(&data("calibration_shelf.json"), &CalibrationOptions::default())
        .unwrap()
        .rig;
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let frames: Vec<_> = (0..3)
        .map(|f| observe(&rig, &people(f), &ObserveParams { noise_px: 0.5 }, 10 + f, &mut rng).0)
        .collect();
    let mut buf = Vec::new();
    sweeppose_io::detections::jsonl::write(&mut buf, &rig, &frames).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    format!("{}\n{}\n{{\"frame\": 99, \"views\": \n{}\n", lines[0], lines[1], lines[2])
}

fn stream(extra: &[&str], stdin: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["stream", "--no-model", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A stream that refuses its flags exits before it reads: a closed pipe then.
    match child.stdin.take().unwrap().write_all(stdin.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r.unwrap(),
    }
    child.wait_with_output().unwrap()
}

#[test]
fn frames_flow_through_and_a_broken_line_is_reported_once() {
    let out = stream(&["--track", "--track-birth", "1"], &input());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<serde_json::Value> =
        stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3, "one line per good frame: {stdout}");
    for (line, frame) in lines.iter().zip([10, 11, 12]) {
        assert_eq!(line["frame"], frame);
        let poses = line["poses"].as_array().unwrap();
        assert_eq!(poses.len(), 2, "frame {frame}: two people");
        let mut ids: Vec<u64> = poses.iter().map(|p| p["track_id"].as_u64().unwrap()).collect();
        ids.sort_unstable();
        assert_eq!(ids, [1, 2], "frame {frame}: stable ids");
    }
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(errors[0].contains("<stdin>") && errors[0].contains("line 3"), "{stderr}");
    let latency = stderr.lines().find(|l| l.contains("latency")).unwrap_or_default();
    assert!(
        latency.contains("3 frames") && latency.contains("p50") && latency.contains("p99"),
        "{stderr}"
    );
    assert!(latency.contains("frames/s"), "{latency}");
}

#[test]
fn quiet_keeps_only_errors_and_csv_streams_rows() {
    let out = stream(&["--quiet", "--format", "csv"], &input());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "only the error line: {stderr}");
    let rows: Vec<&str> = stdout.lines().collect();
    assert_eq!(rows[0], sweeppose_io::output::csv::HEADER);
    assert_eq!(rows.len(), 1 + 3 * 2 * 17, "3 frames x 2 people x 17 joints");
    assert!(rows[1].starts_with("10,0,,nose,"), "{}", rows[1]);
}

#[test]
fn outputs_are_written_as_frames_arrive() {
    // Write one frame, read its line back before sending the next: the
    // output is flushed per frame, not at the end.
    use std::io::BufRead;
    let text = input();
    let mut child = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["--quiet", "stream", "--no-model", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    for (i, line) in text.lines().take(2).enumerate() {
        writeln!(stdin, "{line}").unwrap();
        stdin.flush().unwrap();
        let mut got = String::new();
        stdout.read_line(&mut got).unwrap();
        let v: serde_json::Value = serde_json::from_str(&got).unwrap();
        assert_eq!(v["frame"], 10 + i as u64);
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
}

/// A malformed line of one of several kinds, for line `n`.
fn malformed(n: usize, good: &str) -> Vec<u8> {
    match n % 6 {
        0 => good.as_bytes()[..good.len() / 2].to_vec(), // cut short
        1 => vec![b'{', 0xff, 0xfe, b'}'],               // not UTF-8
        2 => br#"{"frame": "seven", "views": {}}"#.to_vec(),
        3 => br#"{"frame": 1, "views": {"no such camera": []}}"#.to_vec(),
        4 => br#"{"frame": 1, "views": {"0": [{"keypoints": [[1, 2]]}]}}"#.to_vec(),
        _ => b"[1, 2, 3]".to_vec(),
    }
}

#[test]
fn under_load_every_good_frame_is_answered_and_every_bad_line_reported() {
    // 400 lines, every 20th malformed (5 %), fed from another thread so that
    // neither pipe can fill while the other waits.
    let rig = read_calibration(&data("calibration_shelf.json"), &CalibrationOptions::default())
        .unwrap()
        .rig;
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let frames: Vec<_> = (0..400)
        .map(|f| observe(&rig, &people(f % 20), &ObserveParams { noise_px: 0.5 }, f, &mut rng).0)
        .collect();
    let mut buf = Vec::new();
    sweeppose_io::detections::jsonl::write(&mut buf, &rig, &frames).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut input = Vec::new();
    let (mut good, mut bad) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        if line_no % 20 == 7 {
            input.extend(malformed(line_no / 20, line));
            bad.push(line_no);
        } else {
            input.extend(line.as_bytes());
            good.push(i as u64);
        }
        input.push(b'\n');
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["stream", "--no-model", "--calibration"])
        .arg(data("calibration_shelf.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let feeder = std::thread::spawn(move || stdin.write_all(&input).unwrap());
    let out = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let answered: Vec<u64> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(answered, good, "every good frame, in order, once");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), bad.len(), "{stderr}");
    for (e, n) in errors.iter().zip(&bad) {
        assert!(e.contains(&format!("line {n}")), "line {n} reported as: {e}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn offline_smoothing_is_refused_by_a_stream_and_named() {
    let out = stream(&["--track", "--smooth-offline"], &input());
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--smooth-offline") && stderr.contains("--smooth"), "{stderr}");
    assert!(out.stdout.is_empty(), "nothing written before the refusal");
}

#[test]
fn a_view_over_the_pose_bound_is_cut_to_its_most_confident_and_each_line_says_so() {
    // Frame 0 of the input with view "0" holding 150 weak copies of its first
    // pose beside its people: over the default bound of 100 a view.
    let line = input().lines().next().unwrap().to_string();
    let mut frame: serde_json::Value = serde_json::from_str(&line).unwrap();
    let view = frame["views"]["0"].as_array_mut().unwrap();
    let people = view.len();
    let mut copy = view[0].clone();
    for k in copy["keypoints"].as_array_mut().unwrap() {
        k[2] = serde_json::json!(k[2].as_f64().unwrap() * 0.01);
    }
    view.extend(std::iter::repeat_n(copy, 150));
    let crowded = format!("{frame}\n{line}\n");
    let out = stream(&[], &crowded);
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> =
        stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    let left_out = 150 + people - 100;
    assert_eq!(lines[0]["dropped"]["poses"]["0"], left_out, "{}", lines[0]);
    assert_eq!(lines[0]["dropped"]["fast_model"], false);
    assert!(lines[1].get("dropped").is_none(), "the second frame ran whole");
    // Bound at the people's count, every copy (the least confident) is left
    // out and the frame gives what the frame without them gives.
    let bound = people.to_string();
    let exact = stream(&["--max-poses-per-view", &bound], &crowded);
    let exact: Vec<serde_json::Value> = String::from_utf8(exact.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(exact[0]["dropped"]["poses"]["0"], 150);
    let keypoints = |l: &serde_json::Value| -> Vec<serde_json::Value> {
        l["poses"].as_array().unwrap().iter().map(|p| p["keypoints"].clone()).collect()
    };
    assert_eq!(keypoints(&exact[0]), keypoints(&exact[1]));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let first = format!("warning: frame {}: not run whole", lines[0]["frame"]);
    assert!(stderr.contains(&first), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "1 frames not run whole (0 on the fast model, {left_out} poses left out)"
        )),
        "{stderr}"
    );
    // Flags out of range are refused before any line is read.
    for bad in [["--max-poses-per-view", "0"], ["--max-latency-ms", "0"]] {
        let out = stream(&bad, &crowded);
        assert!(!out.status.success(), "{bad:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(bad[0]), "{bad:?}");
    }
}
