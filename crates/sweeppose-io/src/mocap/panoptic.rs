//! CMU Panoptic ground truth: `hdPose3d_stage1_coco19/body3DScene_<frame>.json`.
//!
//! Wire format: `{"version", "univTime", "fpsType": "hd_29_97", "bodies": [{"id",
//! "joints19": [x, y, z, conf] × 19}]}`, positions in **cm**, world **y down**,
//! `conf = −1` for a missing joint. joints19 order: 0 Neck, 1 Nose,
//! 2 BodyCenter, 3 lShoulder, 4 lElbow, 5 lWrist, 6 lHip, 7 lKnee, 8 lAnkle,
//! 9 rShoulder, 10 rElbow, 11 rWrist, 12 rHip, 13 rKnee, 14 rAnkle, 15 lEye,
//! 16 lEar, 17 rEye, 18 rEar (l/r = the person's own side).
//!
//! Output: COCO-17 in mm, z up, by the release's axis change
//! `X' = 10·(x, z, −y)` (a proper rotation, PAPER-NOTES §8), so Panoptic
//! poses share the frame of the MoCap readers and the release pickle. A joint
//! is valid when `conf > 0.1` (the release's threshold for the root); invalid
//! joints keep their (converted) coordinates.

use super::Motion;
use crate::{ReadError, parse_json, read_text};
use nalgebra::Point3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// For each COCO-17 joint, its index in joints19.
pub const COCO17_FROM_JOINTS19: [usize; 17] =
    [1, 15, 17, 16, 18, 3, 9, 4, 10, 5, 11, 6, 12, 7, 13, 8, 14];

/// The confidence a joint needs to count as valid.
pub const MIN_CONFIDENCE: f64 = 0.1;

/// Panoptic HD frame rate (`fpsType` "hd_29_97").
pub const HD_FPS: f64 = 29.97;

/// One person in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub id: i64,
    /// COCO-17, mm, z up.
    pub joints: [Point3<f64>; 17],
    pub valid: [bool; 17],
}

/// One frame: its number (from the file name) and its people.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub frame: u64,
    pub bodies: Vec<Body>,
}

#[derive(Deserialize)]
struct FileBody {
    id: i64,
    joints19: Vec<f64>,
}

#[derive(Deserialize)]
struct FileFrame {
    bodies: Vec<FileBody>,
}

/// The frame number in `body3DScene_00000168.json`.
fn frame_number(path: &Path) -> Result<u64, ReadError> {
    path.file_stem()
        .and_then(|s| s.to_str())
        .and_then(|s| s.strip_prefix("body3DScene_"))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            ReadError::format(path, "file name", "expected body3DScene_<frame number>.json")
        })
}

/// Reads one frame file.
pub fn read_frame(path: &Path) -> Result<Frame, ReadError> {
    let frame = frame_number(path)?;
    let text = read_text(path)?;
    let file: FileFrame = parse_json(path, &text)?;
    let mut bodies = Vec::with_capacity(file.bodies.len());
    for (b, fb) in file.bodies.iter().enumerate() {
        let place = format!("bodies[{b}] (id {})", fb.id);
        if fb.joints19.len() != 19 * 4 {
            return Err(ReadError::format(
                path,
                place,
                format!(
                    "joints19 has {} numbers, expected 76 (19 × x, y, z, conf)",
                    fb.joints19.len()
                ),
            ));
        }
        if let Some(i) = fb.joints19.iter().position(|v| !v.is_finite()) {
            return Err(ReadError::format(
                path,
                place,
                format!("joints19 value {i} is not finite"),
            ));
        }
        let j = |k: usize| &fb.joints19[4 * k..4 * k + 4];
        let joints = COCO17_FROM_JOINTS19.map(|k| {
            let v = j(k);
            Point3::new(10.0 * v[0], 10.0 * v[2], -10.0 * v[1])
        });
        let valid = COCO17_FROM_JOINTS19.map(|k| j(k)[3] > MIN_CONFIDENCE);
        bodies.push(Body { id: fb.id, joints, valid });
    }
    Ok(Frame { frame, bodies })
}

/// Every `body3DScene_*.json` in `dir` (not recursive), by frame number.
pub fn read_sequence(dir: &Path) -> Result<Vec<Frame>, ReadError> {
    let io = |source| ReadError::Io { path: dir.to_path_buf(), source };
    let mut files: Vec<PathBuf> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io)? {
        let p = e.map_err(io)?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("body3DScene_") && name.ends_with(".json") {
            files.push(p);
        }
    }
    let mut frames = files.iter().map(|f| read_frame(f)).collect::<Result<Vec<_>, _>>()?;
    frames.sort_by_key(|f| f.frame);
    Ok(frames)
}

/// One single-frame [`Motion`] per body, named `<file stem>#<id>`.
pub fn read_motions(path: &Path) -> Result<Vec<Motion>, ReadError> {
    let frame = read_frame(path)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(frame
        .bodies
        .into_iter()
        .map(|b| Motion {
            name: format!("{stem}#{}", b.id),
            fps: HD_FPS,
            frames: vec![b.joints],
            valid: vec![b.valid],
            source: "CMU Panoptic hdPose3d_stage1_coco19".to_string(),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::test_util::{shared, write_tmp};
    use sweeppose_core::skeleton::coco;

    const DIR: &str = "panoptic/160906_band1/hdPose3d_stage1_coco19";

    #[test]
    fn band1_sequence_is_z_up_and_sided() {
        let Some(dir) = shared(DIR) else { return };
        let frames = read_sequence(&dir).unwrap();
        assert_eq!(frames.len(), 20);
        assert!(frames.windows(2).all(|w| w[0].frame < w[1].frame));
        let mut checked = 0;
        for f in &frames {
            for b in &f.bodies {
                let ok = |i: usize| b.valid[i];
                if ![
                    coco::NOSE,
                    coco::LEFT_SHOULDER,
                    coco::RIGHT_SHOULDER,
                    coco::LEFT_ANKLE,
                    coco::LEFT_HIP,
                ]
                .iter()
                .all(|&i| ok(i))
                {
                    continue;
                }
                let j = &b.joints;
                // z up: shoulders above hips above ankles (band1's
                // musicians sit, some with the head bowed below the
                // shoulders, so no standing heights are asked for).
                let sh = (j[coco::LEFT_SHOULDER].z + j[coco::RIGHT_SHOULDER].z) / 2.0;
                assert!(sh > j[coco::LEFT_HIP].z + 150.0, "{j:?}");
                assert!(j[coco::LEFT_HIP].z > j[coco::LEFT_ANKLE].z + 300.0, "{j:?}");
                // Left is on the person's left: facing = nose ahead of the
                // shoulder midpoint; left = up × facing points to the left shoulder.
                let mid = (j[coco::LEFT_SHOULDER].coords + j[coco::RIGHT_SHOULDER].coords) / 2.0;
                let mut fwd = j[coco::NOSE].coords - mid;
                fwd.z = 0.0;
                let left = nalgebra::Vector3::z().cross(&fwd);
                assert!(
                    (j[coco::LEFT_SHOULDER].coords - mid).dot(&left) > 0.0,
                    "body {} frame {}",
                    b.id,
                    f.frame
                );
                checked += 1;
            }
        }
        assert!(checked > 20, "only {checked} bodies checked");
    }

    #[test]
    fn axis_change_and_validity_by_hand() {
        let mut j = vec![0.0; 76];
        // Nose (joints19 #1) at (1, 2, 3) cm, conf 0.5; lEye (#15) conf −1.
        j[4..8].copy_from_slice(&[1.0, 2.0, 3.0, 0.5]);
        j[60..64].copy_from_slice(&[0.0, 0.0, 0.0, -1.0]);
        let text = format!(r#"{{"bodies": [{{"id": 7, "joints19": {j:?}}}]}}"#);
        let (_d, p) = write_tmp("body3DScene_00000042.json", &text);
        let f = read_frame(&p).unwrap();
        assert_eq!(f.frame, 42);
        let b = &f.bodies[0];
        assert_eq!(b.id, 7);
        assert_eq!(b.joints[coco::NOSE], Point3::new(10.0, 30.0, -20.0));
        assert!(b.valid[coco::NOSE]);
        assert!(!b.valid[coco::LEFT_EYE]);
        let m = read_motions(&p).unwrap();
        assert_eq!(m[0].name, "body3DScene_00000042#7");
    }

    #[test]
    fn broken_files_name_the_place() {
        let cases = [
            (r#"{"bodies": [{"id": 3, "joints19": [1, 2, 3]}]}"#, "bodies[0] (id 3)"),
            (r#"{"bodies": [{"id": 3, "joints19": "x"}]}"#, "line 1"),
            (r#"{"bodies": "#, "line 1"),
        ];
        for (text, want) in cases {
            let (_d, p) = write_tmp("body3DScene_00000001.json", text);
            let err = read_frame(&p).unwrap_err().to_string();
            assert!(err.contains(&p.display().to_string()) && err.contains(want), "{err}");
        }
        let (_d, p) = write_tmp("scene.json", r#"{"bodies": []}"#);
        assert!(read_frame(&p).unwrap_err().to_string().contains("body3DScene_"));
    }
}
