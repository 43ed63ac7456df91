//! End-to-end tests of `sweeppose render`: a synthetic Shelf scene written as a
//! poses file and detections, drawn by the binary; broken input fails cleanly.

use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use sweeppose_core::pose::{Frame3d, Keypoint3d, Pose3d};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// Writes poses (frames 10 and 11) and their detections; returns their paths.
fn write_scene(dir: &Path) -> (PathBuf, PathBuf) {
    let calibration = data("calibration_shelf.json");
    let rig = read_calibration(&calibration, &CalibrationOptions::default()).unwrap().rig;
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut frames3d = Vec::new();
    let mut frames2d = Vec::new();
    for f in 10..12u64 {
        let people = vec![
            Figure::standing(-500.0 + 30.0 * f as f64, -800.0, 0.3).joints(),
            Figure { arm_raise: 1.2, ..Figure::standing(1400.0, 600.0, 2.2) }.joints(),
        ];
        frames2d.push(observe(&rig, &people, &ObserveParams { noise_px: 2.0 }, f, &mut rng).0);
        let poses = people
            .iter()
            .enumerate()
            .map(|(i, joints)| Pose3d {
                keypoints: joints
                    .iter()
                    .map(|p| Keypoint3d { x: p.x, y: p.y + 40.0, z: p.z, confidence: 0.8 })
                    .collect(),
                score: 0.8,
                track_id: Some(i as u64),
            })
            .collect();
        frames3d.push(Frame3d { number: f, poses });
    }
    let poses = dir.join("poses.jsonl");
    let mut w = JsonlWriter::new(std::fs::File::create(&poses).unwrap());
    for f in &frames3d {
        w.write_frame(f, Skeleton::Coco17).unwrap();
    }
    w.finish().unwrap();
    let detections = dir.join("detections.jsonl");
    let mut file = std::fs::File::create(&detections).unwrap();
    sweeppose_io::detections::jsonl::write(&mut file, &rig, &frames2d).unwrap();
    (poses, detections)
}

fn render(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .arg("render")
        .arg("--calibration")
        .arg(data("calibration_shelf.json"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn render_writes_a_png_of_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (poses, detections) = write_scene(dir.path());
    let png = dir.path().join("frame.png");
    let out = render(&[
        "--poses".as_ref(),
        poses.as_os_str(),
        "--detections".as_ref(),
        detections.as_os_str(),
        "--frame".as_ref(),
        "11".as_ref(),
        "--out".as_ref(),
        png.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("frame 11"), "{stderr}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    // IHDR: width and height, big-endian, right after the signature and chunk header.
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert!(width >= 1200 && height >= 500, "{width}x{height}");
    assert!(bytes.len() > 10_000, "a picture with content, not a blank: {} bytes", bytes.len());
}

#[test]
fn a_missing_frame_is_a_clean_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (poses, _) = write_scene(dir.path());
    let png = dir.path().join("frame.png");
    let out = render(&[
        "--poses".as_ref(),
        poses.as_os_str(),
        "--frame".as_ref(),
        "99".as_ref(),
        "--out".as_ref(),
        png.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&poses.display().to_string()), "{stderr}");
    assert!(stderr.contains("no frame 99") && stderr.contains("10..11"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!png.exists(), "no picture for a missing frame");
}

#[test]
fn a_broken_poses_file_is_a_clean_error_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("broken.jsonl");
    std::fs::write(&poses, "{\"frame\": 1, \"poses\": []}\n{\"frame\": 2, \"poses\": [\n").unwrap();
    let png = dir.path().join("frame.png");
    let out = render(&[
        "--poses".as_ref(),
        poses.as_os_str(),
        "--frame".as_ref(),
        "1".as_ref(),
        "--out".as_ref(),
        png.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&poses.display().to_string()) && stderr.contains("line 2"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[cfg(not(feature = "rerun"))]
#[test]
fn rerun_without_the_feature_says_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let (poses, _) = write_scene(dir.path());
    let png = dir.path().join("frame.png");
    let rrd = dir.path().join("out.rrd");
    let out = render(&[
        "--poses".as_ref(),
        poses.as_os_str(),
        "--frame".as_ref(),
        "10".as_ref(),
        "--out".as_ref(),
        png.as_os_str(),
        "--rerun".as_ref(),
        rrd.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--features rerun"), "{stderr}");
    assert!(!rrd.exists());
}
