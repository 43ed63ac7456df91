//! The release's MoCap pose pool, `panoptic_training_pose.pkl` (from
//! VoxelPose; PAPER-NOTES §7).
//!
//! Wire format: a pickle (protocol 2+) of a list of dicts
//! `{'pose': ndarray float64 (17, 3), 'vis': ndarray bool (17, 3)}`: COCO-17
//! joints in **mm, world z up** (feet near z ≈ 100), so no conversion is
//! needed. numpy arrays are pickled as `_reconstruct(ndarray, (0,), b'b')`
//! followed by BUILD with the state `(version, shape, dtype, fortran, raw
//! bytes)`. serde-pickle with `replace_unresolved_globals` keeps that state
//! tuple (BUILD replaces the stand-in object by its state); the dtype comes
//! back as *its* state `(3, byteorder, ...)`, which has lost the type name,
//! so the element type is told from the item size (bytes / element count):
//! 8 → float64, 4 → float32 for `pose`, 1 → bool for `vis`.
//!
//! [`read`] returns every pose with its per-joint visibility (a joint is
//! visible when all three of its `vis` entries are true); [`read_motion`]
//! applies the release's rule, keeping only poses visible in every joint.

use super::Motion;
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

/// A decoded numpy array: shape, item size, byte order, raw bytes.
struct NdArray {
    shape: Vec<usize>,
    item_size: usize,
    big_endian: bool,
    fortran: bool,
    data: Vec<u8>,
}

fn int(v: &Value) -> Option<i64> {
    match v {
        Value::I64(i) => Some(*i),
        _ => None,
    }
}

/// Reads an ndarray from its BUILD state as serde-pickle leaves it. Kept in
/// one function so that a shared decoder can replace it.
fn decode_ndarray(v: &Value) -> Result<NdArray, String> {
    let Value::Tuple(state) = v else {
        return Err("not a numpy array (expected its pickled state tuple)".into());
    };
    let [_version, shape, dtype, fortran, data] = state.as_slice() else {
        return Err(format!("numpy array state has {} fields, expected 5", state.len()));
    };
    let shape = match shape {
        Value::Tuple(s) | Value::List(s) => s
            .iter()
            .map(|d| int(d).and_then(|d| usize::try_from(d).ok()))
            .collect::<Option<Vec<usize>>>()
            .ok_or("array shape is not a tuple of sizes")?,
        _ => return Err("array shape is not a tuple".into()),
    };
    let big_endian = match dtype {
        Value::Tuple(d) => matches!(d.get(1), Some(Value::String(s)) if s == ">"),
        _ => false,
    };
    let fortran = matches!(fortran, Value::Bool(true));
    let data = match data {
        Value::Bytes(b) => b.clone(),
        // Python 2 pickles carry the raw data as a latin-1 str.
        Value::String(s) => s.chars().map(|c| c as u32 as u8).collect(),
        _ => return Err("array data is not bytes (object arrays are not supported)".into()),
    };
    let count: usize = shape.iter().product();
    if count == 0 || data.len() % count != 0 {
        return Err(format!("array of shape {shape:?} has {} data bytes", data.len()));
    }
    Ok(NdArray { shape, item_size: data.len() / count, big_endian, fortran, data })
}

impl NdArray {
    /// Element at C-order index `i` of a 2D array.
    fn flat_index(&self, i: usize) -> usize {
        if self.fortran && self.shape.len() == 2 {
            let (r, c) = (i / self.shape[1], i % self.shape[1]);
            c * self.shape[0] + r
        } else {
            i
        }
    }

    fn f64s(&self) -> Result<Vec<f64>, String> {
        let n = self.data.len() / self.item_size;
        let raw: Vec<f64> = match self.item_size {
            8 => self
                .data
                .chunks_exact(8)
                .map(|c| {
                    let b: [u8; 8] = c.try_into().unwrap_or([0; 8]);
                    if self.big_endian { f64::from_be_bytes(b) } else { f64::from_le_bytes(b) }
                })
                .collect(),
            4 => self
                .data
                .chunks_exact(4)
                .map(|c| {
                    let b: [u8; 4] = c.try_into().unwrap_or([0; 4]);
                    f64::from(if self.big_endian {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    })
                })
                .collect(),
            s => return Err(format!("{s}-byte elements are not float32/float64")),
        };
        Ok((0..n).map(|i| raw[self.flat_index(i)]).collect())
    }

    fn bools(&self) -> Result<Vec<bool>, String> {
        if self.item_size != 1 {
            return Err(format!("{}-byte elements are not bool", self.item_size));
        }
        Ok((0..self.data.len()).map(|i| self.data[self.flat_index(i)] != 0).collect())
    }
}

fn field<'a>(
    dict: &'a std::collections::BTreeMap<HashableValue, Value>,
    key: &str,
) -> Result<&'a Value, String> {
    dict.get(&HashableValue::String(key.to_string())).ok_or_else(|| format!("no '{key}' key"))
}

fn pose_of(v: &Value) -> Result<TrainingPose, String> {
    let Value::Dict(d) = v else {
        return Err("entry is not a dict".into());
    };
    let pose = decode_ndarray(field(d, "pose")?).map_err(|e| format!("'pose': {e}"))?;
    let vis = decode_ndarray(field(d, "vis")?).map_err(|e| format!("'vis': {e}"))?;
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
    let Value::List(items) = value else {
        return Err(ReadError::format(
            path,
            "top level",
            "expected a list of {'pose', 'vis'} dicts",
        ));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, v)| pose_of(v).map_err(|e| ReadError::format(path, format!("pose {i}"), e)))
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
