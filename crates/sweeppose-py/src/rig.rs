//! `sweeppose.Rig`: a calibrated camera rig, read and written by
//! `sweeppose-io`, or built from and given back as numpy arrays in OpenCV's
//! convention (`x_cam = R X + t`, t in mm).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};
use numpy::ndarray::{Array2, Array3, ArrayD};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;
use sweeppose_io::calibration::{
    CalibrationFormat, CalibrationOptions, nearest_rotation, read_calibration, write_calibration,
};

use crate::errors::{read_error, value_error, write_error};

/// A calibrated camera rig: the cameras' names, intrinsics, distortion and
/// poses in world millimetres.
///
/// Read one with `Rig.load(path)`; every calibration format the command line
/// reads is decided by content (VoxelPose JSON, CMU Panoptic JSON,
/// EasyMocap/OpenCV YAML, Pose2Sim/Anipose TOML). Or build one from arrays
/// with `Rig.from_arrays(...)`; `rig.to_arrays()` gives them back, and
/// `rig.save(path)` writes Pose2Sim TOML, VoxelPose JSON or EasyMocap YAML.
#[pyclass(name = "Rig", module = "sweeppose", frozen)]
pub struct PyRig {
    pub rig: Arc<Rig>,
    /// The format read; `None` for a rig built from arrays or calibrated.
    pub format: Option<CalibrationFormat>,
    pub notes: Vec<String>,
    /// How a rig not read from a file was made ("from arrays",
    /// "calibrated"), for its repr.
    pub origin: &'static str,
}

impl PyRig {
    /// A rig `sweeppose.calibrate` found.
    pub fn calibrated(rig: Rig) -> PyRig {
        PyRig { rig: Arc::new(rig), format: None, notes: Vec::new(), origin: "calibrated" }
    }

    /// The camera names, in rig order.
    pub fn names(&self) -> Vec<String> {
        self.rig.cameras.iter().map(|c| c.name.clone()).collect()
    }
}

#[pymethods]
impl PyRig {
    /// Reads a calibration file (or an EasyMocap folder with `intri.yml` and
    /// `extri.yml`).
    ///
    /// Args:
    ///     path: the calibration file or folder.
    ///     format: "auto" (default: by content), "voxelpose", "panoptic",
    ///         "opencv-yaml" or "pose2sim".
    ///     image_size: (width, height) of every camera, for formats without
    ///         one (VoxelPose JSON), or to override the file's.
    ///     panoptic_cameras: Panoptic: the cameras to take, by name (default:
    ///         the release's five HD cameras).
    ///     panoptic_keep_axes: Panoptic: keep the file's y-down axes instead
    ///         of the release's z-up swap.
    ///     yaml_unit: OpenCV YAML: the file's length unit, "m" (default),
    ///         "cm" or "mm".
    ///     max_cameras: a calibration with more cameras is refused
    ///         (default 1000).
    ///
    /// Raises:
    ///     OSError: the file cannot be read.
    ///     sweeppose.Error: its content is wrong (the message names the file
    ///         and the place).
    #[staticmethod]
    #[pyo3(signature = (path, *, format = None, image_size = None, panoptic_cameras = None, panoptic_keep_axes = false, yaml_unit = None, max_cameras = None))]
    #[allow(clippy::too_many_arguments)]
    fn load(
        py: Python<'_>,
        path: PathBuf,
        format: Option<&str>,
        image_size: Option<(u32, u32)>,
        panoptic_cameras: Option<Vec<String>>,
        panoptic_keep_axes: bool,
        yaml_unit: Option<&str>,
        max_cameras: Option<usize>,
    ) -> PyResult<PyRig> {
        let mut options = CalibrationOptions::default();
        if let Some(f) = format {
            options.format = f.parse().map_err(value_error)?;
        }
        if let Some((w, h)) = image_size {
            if w == 0 || h == 0 {
                return Err(value_error(format!("image_size ({w}, {h}): must be positive")));
            }
            options.image_size = Some((w, h));
        }
        if let Some(c) = panoptic_cameras {
            options.panoptic_cameras = c;
        }
        options.panoptic_z_up = !panoptic_keep_axes;
        if let Some(u) = yaml_unit {
            options.yaml_mm_per_unit = match u {
                "m" => 1000.0,
                "cm" => 10.0,
                "mm" => 1.0,
                _ => return Err(value_error(format!("unknown unit '{u}' (m, cm or mm)"))),
            };
        }
        if let Some(m) = max_cameras {
            options.max_cameras = m;
        }
        let cal = py.detach(|| read_calibration(&path, &options)).map_err(read_error)?;
        Ok(PyRig {
            rig: Arc::new(cal.rig),
            format: Some(cal.format),
            notes: cal.notes,
            origin: "read",
        })
    }

    /// Builds a rig from arrays in OpenCV's convention, `x_cam = R X + t`.
    ///
    /// Args:
    ///     names: the camera names, unique, in rig order (n of them).
    ///     K: (n, 3, 3) camera matrices [[fx, s, cx], [0, fy, cy], [0, 0, 1]], px.
    ///     dist: (n, 5) OpenCV coefficients [k1, k2, p1, p2, k3], (n, 4)
    ///         [k1, k2, p1, p2], or a list of n rows of 4 or 5; a fisheye
    ///         camera's row is [k1, k2, k3, k4] (a fifth value must be 0).
    ///     R: (n, 3, 3) rotations, camera from world (to 1e-3; replaced by
    ///         the nearest rotation, as the readers do).
    ///     t: (n, 3) translations in world millimetres.
    ///     image_size: (n, 2) image (width, height) in pixels.
    ///     fisheye: n flags, True for OpenCV's fisheye model (default: none).
    ///
    /// Raises:
    ///     sweeppose.Error: a shape, value or name is wrong (the message
    ///         names the argument and the camera).
    #[staticmethod]
    #[pyo3(signature = (names, K, dist, R, t, image_size, *, fisheye = None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        names: Vec<String>,
        K: &Bound<'_, PyAny>,
        dist: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        t: &Bound<'_, PyAny>,
        image_size: &Bound<'_, PyAny>,
        fisheye: Option<Vec<bool>>,
    ) -> PyResult<PyRig> {
        let n = names.len();
        if n == 0 {
            return Err(value_error("names: a rig needs at least one camera"));
        }
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(value_error(format!("names[{i}]: a camera name must not be empty")));
            }
            if names[..i].contains(name) {
                return Err(value_error(format!("names[{i}]: \"{name}\" appears twice")));
            }
        }
        let k = shaped(py, K, "K", &[n, 3, 3])?;
        let r = shaped(py, R, "R", &[n, 3, 3])?;
        let t = shaped(py, t, "t", &[n, 3])?;
        let size = shaped(py, image_size, "image_size", &[n, 2])?;
        let dist = dist_rows(py, dist, n)?;
        let fisheye = fisheye.unwrap_or_else(|| vec![false; n]);
        if fisheye.len() != n {
            return Err(value_error(format!("fisheye: {} flags for {n} cameras", fisheye.len())));
        }
        let mut notes = Vec::new();
        let mut cameras = Vec::with_capacity(n);
        for (i, name) in names.iter().enumerate() {
            let at = |what: &str| format!("{what}[{i}] (camera \"{name}\")");
            let km = Matrix3::from_fn(|a, b| k[[i, a, b]]);
            let rm = Matrix3::from_fn(|a, b| r[[i, a, b]]);
            let tv = Vector3::new(t[[i, 0]], t[[i, 1]], t[[i, 2]]);
            if km.iter().chain(rm.iter()).chain(tv.iter()).any(|v| !v.is_finite()) {
                let what = if !km.iter().all(|v| v.is_finite()) {
                    "K"
                } else if !rm.iter().all(|v| v.is_finite()) {
                    "R"
                } else {
                    "t"
                };
                return Err(value_error(format!("{}: a value is not finite", at(what))));
            }
            // What Camera cannot represent is refused, not dropped: it would
            // move every projected pixel.
            if km[(1, 0)] != 0.0 || km[(2, 0)] != 0.0 || km[(2, 1)] != 0.0 || km[(2, 2)] != 1.0 {
                return Err(value_error(format!(
                    "{}: not a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]]",
                    at("K")
                )));
            }
            if !(km[(0, 0)] > 0.0 && km[(1, 1)] > 0.0) {
                return Err(value_error(format!(
                    "{}: focal lengths must be positive, got fx = {}, fy = {}",
                    at("K"),
                    km[(0, 0)],
                    km[(1, 1)]
                )));
            }
            let err = (rm * rm.transpose() - Matrix3::identity()).abs().max();
            let det = rm.determinant();
            if err > 1e-3 || (det - 1.0).abs() > 1e-3 {
                return Err(value_error(format!(
                    "{}: not a rotation matrix (|R Rᵀ - I| = {err:.2e}, det = {det:.4})",
                    at("R")
                )));
            }
            // Camera inverts R by its transpose; an R kept as given is exact
            // only when it is orthonormal. t stays as given.
            let rotation = if err > 1e-12 { nearest_rotation(&rm) } else { rm };
            if err > 1e-5 {
                notes.push(format!(
                    "camera \"{name}\": rotation was orthonormal only to {err:.1e}; replaced by \
                     the nearest rotation"
                ));
            }
            let side = |j: usize| -> PyResult<u32> {
                let v = size[[i, j]];
                if v.is_finite() && v >= 1.0 && v <= f64::from(u32::MAX) && v.fract() == 0.0 {
                    Ok(v as u32)
                } else {
                    Err(value_error(format!(
                        "{}: image sides must be positive whole numbers, got {v}",
                        at("image_size")
                    )))
                }
            };
            let (width, height) = (side(0)?, side(1)?);
            let d = &dist[i];
            if d.iter().any(|v| !v.is_finite()) {
                return Err(value_error(format!("{}: a value is not finite", at("dist"))));
            }
            let distortion = if fisheye[i] {
                if d.len() == 5 && d[4] != 0.0 {
                    return Err(value_error(format!(
                        "{}: a fisheye lens has four coefficients [k1, k2, k3, k4]; the fifth \
                         is {}, not 0",
                        at("dist"),
                        d[4]
                    )));
                }
                Distortion::Fisheye { k1: d[0], k2: d[1], k3: d[2], k4: d[3] }
            } else {
                Distortion::BrownConrady {
                    k1: d[0],
                    k2: d[1],
                    p1: d[2],
                    p2: d[3],
                    k3: d.get(4).copied().unwrap_or(0.0),
                }
            };
            cameras.push(Camera {
                name: name.clone(),
                width,
                height,
                fx: km[(0, 0)],
                fy: km[(1, 1)],
                cx: km[(0, 2)],
                cy: km[(1, 2)],
                skew: km[(0, 1)],
                distortion,
                rotation,
                center: Camera::center_from_opencv(&rotation, &tv),
            });
        }
        Ok(PyRig { rig: Arc::new(Rig::new(cameras)), format: None, notes, origin: "from arrays" })
    }

    /// Writes the rig as a calibration file and returns the format written.
    ///
    /// By extension (format=None): ".toml" Pose2Sim/Anipose TOML (metres, as
    /// Pose2Sim writes it), ".json" VoxelPose/Shelf/Campus JSON (mm), and a
    /// folder, a path without extension or a path named intri.yml/extri.yml:
    /// EasyMocap's intri.yml + extri.yml in that folder; any other ".yml" /
    /// ".yaml" path: one OpenCV YAML file with both key sets.
    /// Existing files are replaced.
    ///
    /// Args:
    ///     path: the file or folder to write.
    ///     format: "pose2sim", "voxelpose" or "opencv-yaml" to write that
    ///         whatever the extension.
    ///
    /// Raises:
    ///     OSError: a file cannot be written.
    ///     sweeppose.Error: the format cannot hold a camera (a fisheye lens
    ///         outside TOML, skew in JSON, a name YAML cannot spell), named
    ///         in the message; nothing is written then.
    #[pyo3(signature = (path, *, format = None))]
    fn save(&self, py: Python<'_>, path: PathBuf, format: Option<&str>) -> PyResult<&'static str> {
        let format = match format {
            Some(f) => f.parse().map_err(value_error)?,
            None => CalibrationFormat::Auto,
        };
        let rig = Arc::clone(&self.rig);
        let written = py.detach(|| write_calibration(&path, &rig, format)).map_err(write_error)?;
        Ok(written.name())
    }

    /// (n, 3, 3) float64 camera matrices [[fx, s, cx], [0, fy, cy], [0, 0, 1]], px.
    #[getter(K)]
    fn k<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let mut out = Array3::zeros((self.rig.len(), 3, 3));
        for (i, c) in self.rig.cameras.iter().enumerate() {
            let k = [[c.fx, c.skew, c.cx], [0.0, c.fy, c.cy], [0.0, 0.0, 1.0]];
            for (a, row) in k.iter().enumerate() {
                for (b, v) in row.iter().enumerate() {
                    out[[i, a, b]] = *v;
                }
            }
        }
        out.into_pyarray(py)
    }

    /// (n, 5) float64 distortion: OpenCV's [k1, k2, p1, p2, k3], or for a
    /// fisheye camera (see `fisheye`) [k1, k2, k3, k4, 0].
    #[getter]
    fn dist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let mut out = Array2::zeros((self.rig.len(), 5));
        for (i, c) in self.rig.cameras.iter().enumerate() {
            let row = match c.distortion {
                Distortion::BrownConrady { k1, k2, k3, p1, p2 } => [k1, k2, p1, p2, k3],
                Distortion::Fisheye { k1, k2, k3, k4 } => [k1, k2, k3, k4, 0.0],
            };
            for (j, v) in row.iter().enumerate() {
                out[[i, j]] = *v;
            }
        }
        out.into_pyarray(py)
    }

    /// Per camera, whether its lens is OpenCV's fisheye model.
    #[getter]
    fn fisheye(&self) -> Vec<bool> {
        self.rig
            .cameras
            .iter()
            .map(|c| matches!(c.distortion, Distortion::Fisheye { .. }))
            .collect()
    }

    /// (n, 3, 3) float64 rotations, camera from world (`x_cam = R X + t`).
    #[getter(R)]
    fn r<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let mut out = Array3::zeros((self.rig.len(), 3, 3));
        for (i, c) in self.rig.cameras.iter().enumerate() {
            for a in 0..3 {
                for b in 0..3 {
                    out[[i, a, b]] = c.rotation[(a, b)];
                }
            }
        }
        out.into_pyarray(py)
    }

    /// (n, 3) float64 translations in mm (`x_cam = R X + t`, t = -R C).
    #[getter(t)]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let mut out = Array2::zeros((self.rig.len(), 3));
        for (i, c) in self.rig.cameras.iter().enumerate() {
            let t = c.translation();
            for j in 0..3 {
                out[[i, j]] = t[j];
            }
        }
        out.into_pyarray(py)
    }

    /// The arrays of `Rig.from_arrays`, by its argument names: `names`, `K`,
    /// `dist`, `R`, `t`, `image_size` ((n, 2) int64 width, height) and
    /// `fisheye`, so that `Rig.from_arrays(**rig.to_arrays())` is the same rig.
    fn to_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("names", self.names())?;
        d.set_item("K", self.k(py))?;
        d.set_item("dist", self.dist(py))?;
        d.set_item("R", self.r(py))?;
        d.set_item("t", self.t(py))?;
        let mut size = Array2::<i64>::zeros((self.rig.len(), 2));
        for (i, c) in self.rig.cameras.iter().enumerate() {
            size[[i, 0]] = i64::from(c.width);
            size[[i, 1]] = i64::from(c.height);
        }
        d.set_item("image_size", size.into_pyarray(py))?;
        d.set_item("fisheye", self.fisheye())?;
        Ok(d)
    }

    /// The camera names, in rig order.
    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.names()
    }

    /// The format the file was read as ("voxelpose", "panoptic",
    /// "opencv-yaml" or "pose2sim"); None for a rig built from arrays or
    /// found by `calibrate`.
    #[getter]
    fn format(&self) -> Option<&'static str> {
        self.format.map(|f| f.name())
    }

    /// What the reader had to decide (e.g. an image size it estimated).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }

    /// Problems of the rig's geometry that do not stop it (e.g. a camera
    /// that shares no view with another).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.rig.warnings().iter().map(ToString::to_string).collect()
    }

    /// Each camera's image size (width, height) in pixels, in rig order.
    #[getter]
    fn image_sizes(&self) -> Vec<(u32, u32)> {
        self.rig.cameras.iter().map(|c| (c.width, c.height)).collect()
    }

    /// Each camera's centre in world mm, in rig order.
    #[getter]
    fn centers(&self) -> Vec<[f64; 3]> {
        self.rig.summary().cameras.iter().map(|c| c.center).collect()
    }

    /// The number of cameras.
    fn __len__(&self) -> usize {
        self.rig.len()
    }

    /// Whether a camera of this name is in the rig.
    fn __contains__(&self, name: &str) -> bool {
        self.rig.camera_index(name).is_some()
    }

    fn __repr__(&self) -> String {
        format!(
            "Rig({} cameras: {}; {})",
            self.rig.len(),
            self.names().join(", "),
            self.format.map_or(self.origin, |f| f.name())
        )
    }
}

/// `obj` as a float64 array (any array-like numpy takes), or an error
/// naming the argument.
fn float_array(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<ArrayD<f64>> {
    let not_numbers = |e: PyErr| value_error(format!("{what}: not an array of numbers ({e})"));
    if obj.is_instance_of::<PyString>() {
        return Err(value_error(format!("{what}: not an array of numbers (a str)")));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array =
        py.import("numpy")?.call_method("asarray", (obj,), Some(&kwargs)).map_err(not_numbers)?;
    let array = array.cast::<PyArrayDyn<f64>>().map_err(|e| not_numbers(e.into()))?;
    let view = array.try_readonly().map_err(|e| value_error(format!("{what}: {e}")))?;
    Ok(view.as_array().to_owned())
}

/// `obj` as a float64 array of exactly `shape`.
fn shaped(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    what: &str,
    shape: &[usize],
) -> PyResult<ArrayD<f64>> {
    let a = float_array(py, obj, what)?;
    if a.shape() != shape {
        return Err(value_error(format!(
            "{what}: shape {:?}, expected {shape:?} (one per camera name)",
            a.shape()
        )));
    }
    Ok(a)
}

/// The distortion rows: an (n, 4|5) array, or a list of n rows of 4 or 5
/// (rows may differ, e.g. fisheye and Brown-Conrady cameras mixed).
fn dist_rows(py: Python<'_>, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<Vec<f64>>> {
    let expected = "expected (n, 5) or (n, 4), or a list of n rows of 4 or 5 coefficients";
    // A ragged list is no array; it is read row by row below.
    if let Ok(a) = float_array(py, obj, "dist") {
        let shape = a.shape().to_vec();
        if shape.len() == 2 {
            if shape[0] != n || !(shape[1] == 4 || shape[1] == 5) {
                return Err(value_error(format!("dist: shape {shape:?}; {expected}, n = {n}")));
            }
            return Ok(a.outer_iter().map(|row| row.iter().copied().collect()).collect());
        }
        if shape.len() != 1 {
            return Err(value_error(format!("dist: shape {shape:?}; {expected}, n = {n}")));
        }
    }
    let rows: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .and_then(|it| it.collect::<PyResult<_>>())
        .map_err(|e| value_error(format!("dist: {expected} ({e})")))?;
    if rows.len() != n {
        return Err(value_error(format!("dist: {} rows for {n} cameras", rows.len())));
    }
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let what = format!("dist[{i}]");
            let a = float_array(py, row, &what)?;
            if a.ndim() != 1 || !(a.len() == 4 || a.len() == 5) {
                return Err(value_error(format!(
                    "{what}: shape {:?}, expected 4 or 5 coefficients",
                    a.shape()
                )));
            }
            Ok(a.iter().copied().collect())
        })
        .collect()
}
