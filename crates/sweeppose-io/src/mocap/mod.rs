//! Motion-capture readers: skeleton motion files turned into COCO-17 poses.
//!
//! Every reader returns [`Motion`]: COCO-17 joints in **world millimetres,
//! z up, right-handed**, the frame the release's `panoptic_training_pose.pkl`
//! uses (PAPER-NOTES §7), so that synthetic scenes can be built from any of
//! them. What each reader does with its source's axes and units:
//!
//! | reader | files | source units, axes | to z-up mm |
//! |---|---|---|---|
//! | [`bvh`] | `.bvh` (MotionBuilder, 3dsMax, Daz, Perfume, Bandai, ASF-named) | per convention, Y up | `(x, y, z) ↦ s·(x, −z, y)` |
//! | [`asf_amc`] | `.asf` + `.amc` (CMU Acclaim) | inches·0.45 (`length`), Y up | `(x, y, z) ↦ (25.4/length)·(x, −z, y)` |
//! | [`panoptic`] | `hdPose3d_stage1_coco19/body3DScene_*.json` | cm, y down | `10·(x, z, −y)` (the release's) |
//! | [`release_pickle`] | `panoptic_training_pose.pkl` | mm, z up | as is |
//!
//! `(x, y, z) ↦ (x, −z, y)` is a +90° rotation about x (determinant +1), so
//! a person's left stays on their left; the tests check it on real files.
//! Face joints (nose, eyes, ears) are not in any MoCap skeleton; they are made
//! by one rule, [`face_from_head`], for every skeleton convention. The whole
//! mapping is written up in `docs/mocap.md`.

pub mod asf_amc;
pub mod bvh;
pub mod panoptic;
pub mod pool;
pub mod release_pickle;

use super::ReadError;
use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};

/// One motion: a sequence of COCO-17 poses of one person.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The file stem, plus `#<id>` for one body of a Panoptic frame.
    pub name: String,
    /// Frames per second; `0.0` when the poses are not a sequence (the
    /// release pickle is a pool of unrelated poses).
    pub fps: f64,
    /// COCO-17 joints per frame, world mm, z up.
    pub frames: Vec<[Point3<f64>; 17]>,
    /// Per frame and joint: is the joint known. MoCap files know every joint
    /// (the face joints are derived, see [`face_from_head`]); Panoptic marks
    /// low-confidence joints; the pickle has its `vis`.
    pub valid: Vec<[bool; 17]>,
    /// The convention recognised, e.g. `"cgspeed MotionBuilder-friendly BVH"`.
    pub source: String,
}

impl Motion {
    /// A motion whose joints are all valid.
    pub(crate) fn all_valid(
        name: String,
        fps: f64,
        frames: Vec<[Point3<f64>; 17]>,
        source: String,
    ) -> Self {
        let valid = vec![[true; 17]; frames.len()];
        Motion { name, fps, frames, valid, source }
    }
}

/// Y-up source coordinates in `mm_per_unit` units to z-up mm: `(x, −z, y)`.
/// The sources put the character's left on +x and forward on +z; after this
/// left is still +x and forward is −y, and up is +z.
pub(crate) fn yup_to_zup_mm(p: &Vector3<f64>, mm_per_unit: f64) -> Point3<f64> {
    Point3::new(p.x, -p.z, p.y) * mm_per_unit
}

/// The face-joint rule, in units of the shoulder width `w` = |L − R|
/// (shoulder joint centres), in a head frame with origin at the head joint
/// (where the skull sits on the neck):
/// `up` = unit(head − neck), `left` = the shoulder line L − R made
/// perpendicular to `up`, `forward` = left × up.
/// Each row: (along up, along forward, along left). Left-side joints use
/// `+left`; the right-side twin mirrors it.
const FACE_RULE: [(f64, f64, f64); 5] = [
    // nose tip: a little above the head joint, well forward.
    (0.08, 0.31, 0.0),
    // left eye (right eye mirrored): higher, forward, half the eye distance out.
    (0.17, 0.25, 0.09),
    (0.17, 0.25, -0.09),
    // left ear (right ear mirrored): about the head joint's height, at the sides.
    (0.08, 0.0, 0.21),
    (0.08, 0.0, -0.21),
];

/// Nose, left eye, right eye, left ear, right ear (COCO-17 joints 0..4)
/// from the neck joint, the head joint and the two shoulders, all in z-up mm.
/// The same rule for every convention (see [`FACE_RULE`] and
/// `docs/mocap.md`); it does not see the head's own yaw, only the neck's
/// lean and the shoulders' facing. Degenerate input (head on the neck,
/// shoulders on one point or along the neck) puts the face joints at the
/// head joint rather than producing NaN.
pub fn face_from_head(
    neck: &Point3<f64>,
    head: &Point3<f64>,
    left_shoulder: &Point3<f64>,
    right_shoulder: &Point3<f64>,
) -> [Point3<f64>; 5] {
    let mut out = [*head; 5];
    let Some(up) = (head - neck).try_normalize(1e-9) else {
        return out;
    };
    let across = left_shoulder - right_shoulder;
    let w = across.norm();
    let Some(left) = (across - up * across.dot(&up)).try_normalize(1e-9) else {
        return out;
    };
    let forward = left.cross(&up);
    for (o, (u, f, l)) in out.iter_mut().zip(FACE_RULE) {
        *o = head + (up * u + forward * f + left * l) * w;
    }
    out
}

/// Builds a COCO-17 pose from the twelve body joints (COCO order 5..16) and
/// the neck and head joints the face rule needs.
pub(crate) fn coco_from_body(
    body: &[Point3<f64>; 12],
    neck: &Point3<f64>,
    head: &Point3<f64>,
) -> [Point3<f64>; 17] {
    let mut out = [Point3::origin(); 17];
    out[5..].copy_from_slice(body);
    let face = face_from_head(neck, head, &body[0], &body[1]);
    out[..5].copy_from_slice(&face);
    out
}

/// Reads one motion file, deciding by extension:
/// `.bvh` → [`bvh::read`]; `.amc` → [`asf_amc::read`] with the skeleton
/// found beside it ([`asf_amc::find_asf`]); `.json` → one motion per body of
/// a Panoptic frame ([`panoptic::read_motions`]); `.pkl` → the release pool
/// with its all-visible rule ([`release_pickle::read_motion`]).
pub fn read_motion(path: &Path) -> Result<Vec<Motion>, ReadError> {
    let ext = lower_extension(path);
    match ext.as_str() {
        "bvh" => Ok(vec![bvh::read(path)?]),
        "amc" => {
            let asf = asf_amc::find_asf(path)?;
            Ok(vec![asf_amc::read(&asf, path)?])
        }
        "json" => panoptic::read_motions(path),
        "pkl" => Ok(vec![release_pickle::read_motion(path)?]),
        _ => Err(ReadError::format(
            path,
            "file name",
            format!(
                "unknown motion file extension '.{ext}' (known: .bvh, .amc with its .asf, \
                 .json Panoptic hdPose3d, .pkl release pose pool)"
            ),
        )),
    }
}

/// The file's extension in lower case ("" for none).
fn lower_extension(path: &Path) -> String {
    path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default()
}

/// Is this a file [`read_motion_dir`] collects? `.json` only when named like
/// Panoptic's `body3DScene_*.json`, so that manifests and calibrations in the
/// same tree are left alone; `.asf` is read through its `.amc`.
fn is_motion_file(path: &Path) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let ext = lower_extension(path);
    match ext.as_str() {
        "bvh" | "amc" | "pkl" => true,
        "json" => name.starts_with("body3DScene_"),
        _ => false,
    }
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), ReadError> {
    let io = |source| ReadError::Io { path: dir.to_path_buf(), source };
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.is_dir() {
            collect(&path, out)?;
        } else if is_motion_file(&path) {
            out.push(path);
        }
    }
    Ok(())
}

/// Every motion file under `dir`, recursively, read in sorted path order (so
/// the result does not depend on the file system's listing order).
pub fn read_motion_dir(dir: &Path) -> Result<Vec<Motion>, ReadError> {
    let mut files = Vec::new();
    collect(dir, &mut files)?;
    files.sort();
    let mut out = Vec::new();
    for f in &files {
        out.extend(read_motion(f)?);
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::PathBuf;

    /// A file under ../shared/data, or `None` (with a note) when absent.
    pub use sweeppose_core::test_support::shared;

    /// A file of this crate's own test data.
    pub fn local(rel: &str) -> PathBuf {
        sweeppose_core::test_support::repo_root().join("tests/data/mocap").join(rel)
    }

    pub fn write_tmp(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::skeleton::coco;

    #[test]
    fn face_rule_by_hand() {
        // Facing −y, z up, left on +x (the BVH rest pose after conversion);
        // shoulders 400 mm apart, so the units of FACE_RULE are 400 mm.
        let neck = Point3::new(0.0, 0.0, 1400.0);
        let head = Point3::new(0.0, 0.0, 1500.0);
        let l = Point3::new(200.0, 0.0, 1400.0);
        let r = Point3::new(-200.0, 0.0, 1400.0);
        let f = face_from_head(&neck, &head, &l, &r);
        let nose = f[coco::NOSE];
        assert!((nose - Point3::new(0.0, -0.31 * 400.0, 1500.0 + 0.08 * 400.0)).norm() < 1e-9);
        // Eyes and ears on the person's side: left on +x.
        assert!((f[coco::LEFT_EYE].x - 36.0).abs() < 1e-9);
        assert!((f[coco::RIGHT_EYE].x + 36.0).abs() < 1e-9);
        assert!((f[coco::LEFT_EAR].x - 84.0).abs() < 1e-9);
        assert!((f[coco::RIGHT_EAR].x + 84.0).abs() < 1e-9);
        assert!((f[coco::LEFT_EYE].z - 1568.0).abs() < 1e-9);
        // The shoulders need not be perpendicular to the neck: a raised left
        // shoulder does not tilt the face sideways.
        let l2 = Point3::new(200.0, 0.0, 1450.0);
        let f2 = face_from_head(&neck, &head, &l2, &r);
        assert!((f2[coco::LEFT_EAR].z - f2[coco::RIGHT_EAR].z).abs() < 1e-9);
        // Degenerate: no NaN.
        let d = face_from_head(&neck, &neck, &l, &r);
        assert!(d.iter().all(|p| p == &neck));
    }

    #[test]
    fn axis_change_keeps_handedness() {
        // left (+x), up (+y), forward (+z) in the source ...
        let left = yup_to_zup_mm(&Vector3::x(), 1.0).coords;
        let up = yup_to_zup_mm(&Vector3::y(), 1.0).coords;
        let fwd = yup_to_zup_mm(&Vector3::z(), 1.0).coords;
        // ... map to a frame where up is +z and left = up × forward still.
        assert_eq!(up, Vector3::z());
        assert_eq!(left, up.cross(&fwd));
        assert_eq!(
            yup_to_zup_mm(&Vector3::new(1.0, 2.0, 3.0), 10.0).coords,
            Vector3::new(10.0, -30.0, 20.0)
        );
    }

    #[test]
    fn unknown_extension_is_an_error() {
        let err = read_motion(Path::new("x/walk.fbx")).unwrap_err().to_string();
        assert!(err.contains("walk.fbx") && err.contains(".bvh"), "{err}");
    }

    #[test]
    fn local_dir_reads_sorted() {
        let dir = test_util::local("");
        let a = read_motion_dir(&dir).unwrap();
        let b = read_motion_dir(&dir).unwrap();
        assert!(!a.is_empty());
        assert_eq!(a, b);
        for m in &a {
            assert!(!m.frames.is_empty(), "{}", m.name);
        }
    }
}

#[cfg(test)]
mod corpus {
    use super::*;
    use sweeppose_core::skeleton::coco;

    /// Frames dropped at the start, per manifest convention.
    fn dropped(convention: &str) -> usize {
        match convention {
            "cgspeed-motionbuilder" | "cgspeed-daz" | "perfume" => 1,
            _ => 0,
        }
    }

    /// Every motion file of shared/data/mocap: the frame count and rate of
    /// manifest.json (less the dropped first frame), z up, and the face
    /// joints' height over the shoulders, to compare with the release pool.
    #[test]
    fn whole_mocap_folder_matches_the_manifest() {
        let Some(dir) = test_util::shared("mocap") else {
            return;
        };
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap())
                .unwrap();
        let motions = read_motion_dir(&dir).unwrap();
        // read_motion_dir reads in sorted path order, one motion per file
        // here (no Panoptic or pickle files in this folder).
        let mut entries: Vec<&serde_json::Value> = manifest["files"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["frames"].as_u64().is_some())
            .collect();
        entries.sort_by_key(|e| dir.join(e["file"].as_str().unwrap()));
        assert_eq!(motions.len(), entries.len());
        let mut checked = 0;
        for (entry, m) in entries.iter().zip(&motions) {
            let file = entry["file"].as_str().unwrap();
            let frames = entry["frames"].as_u64().unwrap();
            let conv = entry["convention"].as_str().unwrap();
            let stem = Path::new(file).file_stem().unwrap().to_str().unwrap();
            assert_eq!(m.name, stem);
            let word = match conv {
                "cgspeed-motionbuilder" => "MotionBuilder",
                "cgspeed-3dsmax" => "3dsMax",
                "cgspeed-daz" => "Daz",
                "perfume" => "Perfume",
                "bandai-namco" => "Bandai",
                _ => "ASF/AMC",
            };
            assert!(m.source.contains(word), "{file}: {}", m.source);
            assert_eq!(m.frames.len() as u64, frames - dropped(conv) as u64, "{file}");
            assert_eq!(m.fps, entry["fps_effective"].as_f64().unwrap(), "{file}");
            let mut nose_up = Vec::new();
            for f in m.frames.iter().step_by(10) {
                let ms = (f[coco::LEFT_SHOULDER].z + f[coco::RIGHT_SHOULDER].z) / 2.0;
                let hips = (f[coco::LEFT_HIP].z + f[coco::RIGHT_HIP].z) / 2.0;
                let w = (f[coco::LEFT_SHOULDER] - f[coco::RIGHT_SHOULDER]).norm();
                assert!(ms > hips, "{file}");
                nose_up.push((f[coco::NOSE].z - ms) / w);
            }
            nose_up.sort_by(|a, b| a.total_cmp(b));
            eprintln!(
                "{file}: {} frames, {}; nose above shoulders {:.2} shoulder widths",
                m.frames.len(),
                m.source,
                nose_up[nose_up.len() / 2]
            );
            checked += 1;
        }
        assert_eq!(checked, 61);
        assert_eq!(motions.len(), 61);
    }
}
