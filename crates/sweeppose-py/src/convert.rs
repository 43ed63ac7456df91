//! numpy arrays in and out: 2D keypoints `(N, K, 3)` of a detector's joint
//! set to COCO-17 [`Pose2d`]s, and 3D poses to `(P, 17, 4)` arrays.

use numpy::ndarray::{Array1, Array3, ArrayView3};
use numpy::{
    IntoPyArray, PyArray1, PyArray3, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sweeppose_core::pipeline::JOINT_SET;
use sweeppose_core::pose::{Frame3d, Keypoint2d, Pose2d};
use sweeppose_core::skeleton::{ALL_SKELETONS, Skeleton};

use crate::errors::value_error;

/// The detector joint sets (those that convert to COCO-17), by name.
pub fn detector_skeleton_names() -> Vec<&'static str> {
    ALL_SKELETONS.iter().filter(|s| s.is_detector_set()).map(|s| s.name()).collect()
}

/// A skeleton name as the readers take it: any detector joint set.
pub fn parse_skeleton(name: &str) -> PyResult<Skeleton> {
    let skeleton: Skeleton = name.parse().map_err(value_error)?;
    if !skeleton.is_detector_set() {
        return Err(value_error(format!(
            "skeleton '{name}' is not a 2D detector's joint set (detector sets: {})",
            detector_skeleton_names().join(", ")
        )));
    }
    Ok(skeleton)
}

/// The joint set of `joints` joints per person: the given one, whose count
/// must match, or the only one with that count.
fn resolve(given: Option<Skeleton>, joints: usize, camera: &str) -> PyResult<Skeleton> {
    match given {
        Some(s) if s.joint_count() == joints => Ok(s),
        Some(s) => Err(value_error(format!(
            "camera \"{camera}\": keypoints have {joints} joints per person, but skeleton '{}' has {}",
            s.name(),
            s.joint_count()
        ))),
        None if joints == 25 => Err(value_error(format!(
            "camera \"{camera}\": 25 joints per person is BODY_25 or BODY_25B, whose joint orders \
             differ; say which with skeleton=\"body25\" or skeleton=\"body25b\""
        ))),
        None => Skeleton::infer_from_joint_count(joints).map_err(|e| {
            value_error(format!(
                "camera \"{camera}\": {e}; give skeleton=... (known: {})",
                detector_skeleton_names().join(", ")
            ))
        }),
    }
}

/// One camera's poses from `(N, K, 3)` values `x, y, confidence` of the
/// joint set `skeleton` (or the one K implies), as COCO-17.
fn poses_from_view(
    view: ArrayView3<'_, f64>,
    skeleton: Option<Skeleton>,
    camera: &str,
) -> PyResult<Vec<Pose2d>> {
    let (n, k, _) = view.dim();
    let skeleton = resolve(skeleton, k, camera)?;
    let mut poses = Vec::with_capacity(n);
    for p in 0..n {
        let mut keypoints = Vec::with_capacity(k);
        for j in 0..k {
            let (x, y, c) = (view[[p, j, 0]], view[[p, j, 1]], view[[p, j, 2]]);
            if !(x.is_finite() && y.is_finite() && c.is_finite()) {
                return Err(value_error(format!(
                    "camera \"{camera}\", person {p}, joint {j} ({}): keypoint ({x}, {y}, {c}) is \
                     not finite; mark a missing joint with confidence 0",
                    skeleton.joint_names().get(j).copied().unwrap_or("?")
                )));
            }
            keypoints.push(Keypoint2d::from_raw(x, y, c));
        }
        let keypoints = skeleton.to_coco17(&keypoints).ok_or_else(|| {
            value_error(format!(
                "camera \"{camera}\": skeleton '{}' does not convert to COCO-17",
                skeleton.name()
            ))
        })?;
        poses.push(Pose2d { keypoints });
    }
    Ok(poses)
}

/// One camera's keypoints: a float32 or float64 numpy array `(N, K, 3)`.
pub fn poses_from_array(
    obj: &Bound<'_, PyAny>,
    skeleton: Option<Skeleton>,
    camera: &str,
) -> PyResult<Vec<Pose2d>> {
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        let type_name = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
        return Err(value_error(format!(
            "camera \"{camera}\": keypoints must be a numpy array of shape (N, K, 3) \
             (x, y, confidence), not {type_name}"
        )));
    };
    let shape = untyped.shape().to_vec();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(value_error(format!(
            "camera \"{camera}\": keypoints have shape {shape:?}; expected (N, K, 3): N people, \
             K joints, (x, y, confidence)"
        )));
    }
    if let Ok(a) = obj.cast::<PyArray3<f64>>() {
        let ro = a.try_readonly().map_err(|e| value_error(format!("camera \"{camera}\": {e}")))?;
        return poses_from_view(ro.as_array(), skeleton, camera);
    }
    if let Ok(a) = obj.cast::<PyArray3<f32>>() {
        let ro = a.try_readonly().map_err(|e| value_error(format!("camera \"{camera}\": {e}")))?;
        let view = ro.as_array().mapv(f64::from);
        return poses_from_view(view.view(), skeleton, camera);
    }
    let dtype = obj.getattr("dtype").and_then(|d| d.str()).map(|s| s.to_string());
    Err(value_error(format!(
        "camera \"{camera}\": keypoints have dtype {}; expected float32 or float64 (native byte \
         order)",
        dtype.unwrap_or_else(|_| "?".into())
    )))
}

/// Views keyed by camera name -> (name, COCO-17 poses), in the dict's order.
pub fn views_from_dict(
    views: &Bound<'_, PyDict>,
    skeleton: Option<Skeleton>,
) -> PyResult<Vec<(String, Vec<Pose2d>)>> {
    let mut out = Vec::with_capacity(views.len());
    for (key, value) in views.iter() {
        let Ok(name) = key.extract::<String>() else {
            return Err(value_error(format!(
                "views are keyed by camera name (str), not {}",
                key.repr().map(|r| r.to_string()).unwrap_or_default()
            )));
        };
        let poses = poses_from_array(&value, skeleton, &name)?;
        out.push((name, poses));
    }
    Ok(out)
}

/// COCO-17 2D poses as a `(N, 17, 3)` float64 array.
pub fn poses2d_to_array<'py>(py: Python<'py>, poses: &[Pose2d]) -> Bound<'py, PyArray3<f64>> {
    let joints = JOINT_SET.joint_count();
    let mut data = Array3::<f64>::zeros((poses.len(), joints, 3));
    for (p, pose) in poses.iter().enumerate() {
        for (j, k) in pose.keypoints.iter().take(joints).enumerate() {
            data[[p, j, 0]] = k.x;
            data[[p, j, 1]] = k.y;
            data[[p, j, 2]] = k.confidence;
        }
    }
    data.into_pyarray(py)
}

/// A frame's 3D poses of `joints` joints as a `(P, joints, 4)` float64
/// array: x, y, z (world mm), confidence.
pub fn poses3d_to_array<'py>(
    py: Python<'py>,
    frame: &Frame3d,
    joints: usize,
) -> Bound<'py, PyArray3<f64>> {
    let mut data = Array3::<f64>::zeros((frame.poses.len(), joints, 4));
    for (p, pose) in frame.poses.iter().enumerate() {
        for (j, k) in pose.keypoints.iter().take(joints).enumerate() {
            data[[p, j, 0]] = k.x;
            data[[p, j, 1]] = k.y;
            data[[p, j, 2]] = k.z;
            data[[p, j, 3]] = k.confidence;
        }
    }
    data.into_pyarray(py)
}

/// Each pose's score, `(P,)` float64.
pub fn scores_to_array<'py>(py: Python<'py>, frame: &Frame3d) -> Bound<'py, PyArray1<f64>> {
    Array1::from_iter(frame.poses.iter().map(|p| p.score)).into_pyarray(py)
}
