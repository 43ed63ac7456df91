//! End-to-end test of `sweeppose infer --output-skeleton input` (the
//! default): Pose2Sim's demo, BODY_25B detections of two people by four
//! cameras, written in BODY_25B with the feet, neck and head the method's
//! COCO-17 lacks, checked against Pose2Sim's own triangulation of the same
//! detections (its reference TRC, Y-up metres).

use std::path::Path;
use std::process::Command;
use sweeppose_core::pose::{Frame3d, Pose3d};
use sweeppose_core::skeleton::{Skeleton, coco};
use sweeppose_core::test_support::shared;
use sweeppose_io::output::jsonl::{read_poses, read_poses_as_written};
use sweeppose_io::output::trc::read_trc;

const SESSION: &str = "real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session";
const TRIAL: &str = "S00_P01_MultiParticipants/S00_P01_T02_Participants1-2";
const REFERENCE: &str = "pose-3d/S00_P01_T02_Participants1-2_P1_0-100.trc";

/// `sweeppose infer` on the demo's trial with the shipped generic model.
fn infer(session: &Path, out: &Path, extra: &[&str]) {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/generic.safetensors");
    let o = Command::new(env!("CARGO_BIN_EXE_sweeppose"))
        .args(["--quiet", "infer", "--calibration"])
        .arg(session.join("S00_Calibration/Calib_qualisys.toml"))
        .arg("--detections")
        .arg(session.join(TRIAL).join("pose"))
        .args(["--skeleton", "body25b", "--model"])
        .arg(model)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A Pose2Sim marker name in sweeppose's joint names (`RBigToe` ->
/// `right_big_toe`, `Neck` -> `neck`).
fn joint_name(marker: &str) -> String {
    let (side, rest) = match marker.split_at(1) {
        ("L", r) if r.starts_with(char::is_uppercase) => ("left", r),
        ("R", r) if r.starts_with(char::is_uppercase) => ("right", r),
        _ => ("", marker),
    };
    let mut name = side.to_string();
    for c in rest.chars() {
        if c.is_uppercase() && !name.is_empty() {
            name.push('_');
        }
        name.extend(c.to_lowercase());
    }
    name
}

/// The reference's rows as (pose frame, per BODY_25B joint its world
/// position in mm where the reference has it).
fn reference_rows(path: &Path) -> Vec<(u64, Vec<Option<[f64; 3]>>)> {
    let trc = read_trc(path).unwrap();
    let names = Skeleton::Body25B.joint_names();
    let columns: Vec<Option<usize>> =
        trc.markers.iter().map(|m| names.iter().position(|n| *n == joint_name(m))).collect();
    assert!(columns.iter().all(Option::is_some), "every marker is a BODY_25B joint");
    trc.rows
        .iter()
        .map(|(frame, points)| {
            let mut joints = vec![None; names.len()];
            for (p, c) in points.iter().zip(&columns) {
                // Y-up: (X, Y, Z)_trc = (y, z, x)_world.
                joints[c.unwrap()] = p.map(|[x, y, z]| [z, x, y]);
            }
            // Pose2Sim's TRC frame 1 is its input's frame 0.
            (frame - 1, joints)
        })
        .collect()
}

fn distance(pose: &Pose3d, j: usize, r: [f64; 3]) -> Option<f64> {
    let k = pose.keypoints.get(j).filter(|k| k.confidence > 0.0)?;
    Some(((k.x - r[0]).powi(2) + (k.y - r[1]).powi(2) + (k.z - r[2]).powi(2)).sqrt())
}

/// The pose of `frame` nearest the reference person over the COCO-17
/// joints both have (at least 8).
fn matched<'a>(frame: &'a Frame3d, reference: &[Option<[f64; 3]>]) -> Option<&'a Pose3d> {
    let coco_at = Skeleton::Body25B.coco17_source_indices().unwrap();
    frame
        .poses
        .iter()
        .filter_map(|p| {
            let d: Vec<f64> =
                coco_at.iter().filter_map(|&j| distance(p, j, reference[j]?)).collect();
            (d.len() >= 8).then(|| (d.iter().sum::<f64>() / d.len() as f64, p))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| p)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn body25b_input_gives_body25b_poses_with_feet_where_pose2sim_puts_them() {
    let Some(session) = shared(SESSION) else {
        eprintln!("skipped: the Pose2Sim demo is not in ../shared/data");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("poses.jsonl");
    infer(&session, &out, &[]);
    let (skeleton, frames) = read_poses_as_written(&out).unwrap();
    assert_eq!(skeleton, Skeleton::Body25B);
    assert_eq!(frames.len(), 100);
    assert!(frames.iter().flat_map(|f| &f.poses).all(|p| p.keypoints.len() == 25));
    // The benchmarks' reader still sees COCO-17, the same 17 joints.
    let coco17 = read_poses(&out).unwrap();
    let coco_at = Skeleton::Body25B.coco17_source_indices().unwrap();
    for (a, b) in frames.iter().flat_map(|f| &f.poses).zip(coco17.iter().flat_map(|f| &f.poses)) {
        assert!(coco_at.iter().zip(&b.keypoints).all(|(&j, k)| a.keypoints[j] == *k));
    }

    let names = Skeleton::Body25B.joint_names();
    let feet: Vec<(usize, usize)> =
        (19..25).map(|j| (j, if j < 22 { coco::LEFT_ANKLE } else { coco::RIGHT_ANKLE })).collect();
    // Every heel and toe placed anywhere lies near its ankle.
    for pose in frames.iter().flat_map(|f| &f.poses) {
        for &(j, ankle) in &feet {
            let a = pose.keypoints[ankle];
            if pose.keypoints[j].confidence > 0.0 && a.confidence > 0.0 {
                let d = distance(pose, j, [a.x, a.y, a.z]).unwrap();
                assert!(d < 300.0, "{} {d:.0} mm from its ankle", names[j]);
            }
        }
    }

    // Against Pose2Sim's triangulation of person 1.
    let rows = reference_rows(&session.join(TRIAL).join(REFERENCE));
    let by_number: std::collections::HashMap<u64, &Frame3d> =
        frames.iter().map(|f| (f.number, f)).collect();
    let mut per_joint: Vec<Vec<f64>> = vec![Vec::new(); 25];
    let mut compared = 0usize;
    for (number, reference) in &rows {
        let Some(pose) = by_number.get(number).and_then(|f| matched(f, reference)) else {
            continue;
        };
        compared += 1;
        for (j, r) in reference.iter().enumerate() {
            if let Some(d) = r.and_then(|r| distance(pose, j, r)) {
                per_joint[j].push(d);
            }
        }
    }
    assert!(compared >= 95, "{compared} of {} reference rows have a pose", rows.len());
    // The figures of the report: run with --nocapture to see them.
    eprintln!("joint: frames placed (of {compared} compared), median distance to Pose2Sim's");
    for j in 17..25 {
        let (placed, m) = (per_joint[j].len(), median(per_joint[j].clone()));
        eprintln!("{}: {placed}, {m:.1} mm", names[j]);
        assert!(placed * 10 >= compared * 9, "{}: placed in {placed} of {compared}", names[j]);
        // Pose2Sim triangulates the same detections: where both keep the
        // same views the joints agree to the millimetre. For the head it
        // drops cam_01 (41 px off, twice that camera's error on the other
        // joints), which this stage keeps (without it the others agree less
        // than 3x better: `outlier_ratio`).
        let within = if names[j] == "head" { 30.0 } else { 5.0 };
        assert!(m < within, "{}: median {m:.1} mm from Pose2Sim's", names[j]);
    }

    // --output-skeleton coco17: the method's 17 joints, exactly those of the
    // BODY_25B output.
    let out17 = dir.path().join("poses17.jsonl");
    infer(&session, &out17, &["--output-skeleton", "coco17"]);
    let (skeleton17, frames17) = read_poses_as_written(&out17).unwrap();
    assert_eq!((skeleton17, &frames17), (Skeleton::Coco17, &coco17));
}
