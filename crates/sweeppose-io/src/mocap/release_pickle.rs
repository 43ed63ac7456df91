//! The release's MoCap pose pool, `panoptic_training_pose.pkl` (from
//! VoxelPose; PAPER-NOTES §7).
//!
//! Wire format: a pickle (protocol 2+) of a list of dicts
//! `{'pose': ndarray float64 (17, 3), 'vis': ndarray bool (17, 3)}`: COCO-17
//! joints in **mm, world z up** (feet near z ≈ 100), so no conversion is
//! needed. The arrays are decoded by [`crate::numpy_pickle`] (float64 or
//! float32 for `pose`, bool for `vis`; either byte order, C or Fortran
//! order, Python 2 or 3 pickles).
//!
//! [`read`] returns every pose with its per-joint visibility (a joint is
//! visible when all three of its `vis` entries are true); [`read_motion`]
//! applies the release's rule, keeping only poses visible in every joint.

use super::Motion;
use crate::numpy_pickle::{self, Arrays};
use crate::{ReadError, read_bytes};
use nalgebra::Point3;
use serde_pickle::{DeOptions, HashableValue, Value};
use std::path::Path;

/// One pose of the pool.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingPose {
    /// COCO-17, mm, z up.
    pub pose: [Point3<f64>; 17],
    /// Per joint: all three `vis` entries true.
    pub vis: [bool; 17],
}

fn field<'a>(
    dict: &'a std::collections::BTreeMap<HashableValue, Value>,
    key: &str,
) -> Result<&'a Value, String> {
    numpy_pickle::dict_get(dict, key).ok_or_else(|| format!("no '{key}' key"))
}

fn pose_of(arrays: &Arrays, v: &Value) -> Result<TrainingPose, String> {
    let Value::Dict(d) = v else {
        return Err(format!("entry is {}, not a dict", numpy_pickle::kind(v)));
    };
    let pose = arrays.decode(field(d, "pose")?).map_err(|e| format!("'pose': {e}"))?;
    let vis = arrays.decode(field(d, "vis")?).map_err(|e| format!("'vis': {e}"))?;
    if pose.shape != [17, 3] {
        return Err(format!("'pose' has shape {:?}, expected (17, 3)", pose.shape));
    }
    let p = pose.f64s().map_err(|e| format!("'pose': {e}"))?;
    if let Some(i) = p.iter().position(|x| !x.is_finite()) {
        return Err(format!("'pose' joint {} is not finite", i / 3));
    }
    let vis_flat = vis.bools().map_err(|e| format!("'vis': {e}"))?;
    let vis_joint: [bool; 17] = match vis.shape.as_slice() {
        [17, 3] => std::array::from_fn(|j| vis_flat[3 * j..3 * j + 3].iter().all(|&b| b)),
        [17] => std::array::from_fn(|j| vis_flat[j]),
        s => return Err(format!("'vis' has shape {s:?}, expected (17, 3)")),
    };
    Ok(TrainingPose {
        pose: std::array::from_fn(|j| Point3::new(p[3 * j], p[3 * j + 1], p[3 * j + 2])),
        vis: vis_joint,
    })
}

/// Every pose of the pool, with its visibility.
pub fn read(path: &Path) -> Result<Vec<TrainingPose>, ReadError> {
    let bytes = read_bytes(path)?;
    let value =
        serde_pickle::value_from_slice(&bytes, DeOptions::new().replace_unresolved_globals())
            .map_err(|e| {
                ReadError::format(path, "whole file", format!("not a readable pickle: {e}"))
            })?;
    let Value::List(items) = &value else {
        return Err(ReadError::format(
            path,
            "top level",
            "expected a list of {'pose', 'vis'} dicts",
        ));
    };
    let arrays = Arrays::of(&value);
    items
        .iter()
        .enumerate()
        .map(|(i, v)| {
            pose_of(&arrays, v).map_err(|e| ReadError::format(path, format!("pose {i}"), e))
        })
        .collect()
}

/// The pool as one [`Motion`] (`fps` 0: the poses are unrelated), keeping
/// only poses visible in every joint, as the release does.
pub fn read_motion(path: &Path) -> Result<Motion, ReadError> {
    let frames =
        read(path)?.into_iter().filter(|p| p.vis.iter().all(|&v| v)).map(|p| p.pose).collect();
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(Motion::all_valid(
        name,
        0.0,
        frames,
        "release panoptic_training_pose.pkl (all-visible poses)".to_string(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::test_util::{shared, write_tmp};
    use sweeppose_core::skeleton::coco;

    #[test]
    fn fixtures_decode_to_upright_poses() {
        for set in ["shelf", "campus"] {
            let Some(p) = shared(&format!("mmpose-testdata/{set}/panoptic_training_pose.pkl"))
            else {
                return;
            };
            let poses = read(&p).unwrap();
            assert_eq!(poses.len(), 3, "{set}");
            for tp in &poses {
                let j = &tp.pose;
                let feet = j[coco::LEFT_ANKLE].z.min(j[coco::RIGHT_ANKLE].z);
                let hips = (j[coco::LEFT_HIP].z + j[coco::RIGHT_HIP].z) / 2.0;
                // mm, z up: hips well above the feet, head above the hips.
                assert!(hips - feet > 500.0 && hips - feet < 1200.0, "{set}: {j:?}");
                assert!(j[coco::NOSE].z > hips + 300.0, "{set}");
                eprintln!(
                    "{set}: feet z {feet:.0} mm, hips z {hips:.0} mm, vis {:?}",
                    tp.vis.iter().all(|&v| v)
                );
            }
            let m = read_motion(&p).unwrap();
            assert_eq!(m.frames.len(), poses.iter().filter(|t| t.vis.iter().all(|&v| v)).count());
        }
    }

    #[test]
    fn broken_pickles_are_errors() {
        let (_d, p) = write_tmp("x.pkl", "not a pickle");
        let err = read(&p).unwrap_err().to_string();
        assert!(err.contains("x.pkl") && err.contains("pickle"), "{err}");
        // A pickled list holding a dict without 'vis': protocol 2, by hand.
        let bytes: &[u8] = b"\x80\x02]q\x00}q\x01X\x04\x00\x00\x00poseq\x02K\x01sa.";
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("y.pkl");
        std::fs::write(&p, bytes).unwrap();
        let err = read(&p).unwrap_err().to_string();
        assert!(err.contains("pose 0") && err.contains("not a numpy array"), "{err}");
    }
}
