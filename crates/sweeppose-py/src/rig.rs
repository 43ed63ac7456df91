//! `sweeppose.Rig`: a calibrated camera rig, read by `sweeppose-io`.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use sweeppose_core::rig::Rig;
use sweeppose_io::calibration::{CalibrationFormat, CalibrationOptions, read_calibration};

use crate::errors::{read_error, value_error};

/// A calibrated camera rig: the cameras' names, intrinsics, distortion and
/// poses in world millimetres.
///
/// Read one with `Rig.load(path)`; every calibration format the command line
/// reads is decided by content (VoxelPose JSON, CMU Panoptic JSON,
/// EasyMocap/OpenCV YAML, Pose2Sim/Anipose TOML).
#[pyclass(name = "Rig", module = "sweeppose", frozen)]
pub struct PyRig {
    pub rig: Arc<Rig>,
    pub format: CalibrationFormat,
    pub notes: Vec<String>,
}

impl PyRig {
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
        Ok(PyRig { rig: Arc::new(cal.rig), format: cal.format, notes: cal.notes })
    }

    /// The camera names, in rig order.
    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.names()
    }

    /// The format the file was read as ("voxelpose", "panoptic",
    /// "opencv-yaml" or "pose2sim").
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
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
            self.format.name()
        )
    }
}
