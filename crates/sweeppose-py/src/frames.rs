//! Frames in and out: 2D detections as read (`Frame`, `Detections`), 3D poses
//! as estimated (`Frame3d`), and the functions that read and write them.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sweeppose_core::pose::{Frame, Frame3d};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_io::detections::{DetectionOptions, read_detections as io_read_detections};
use sweeppose_io::output::jsonl::read_poses_as_written;
use sweeppose_io::output::trc::TrcOptions;
use sweeppose_io::output::{OutputFormat, write_poses};

use crate::convert::{parse_skeleton, poses2d_to_array, poses3d_to_array, scores_to_array};
use crate::errors::{guard, io_error, read_error, value_error};
use crate::rig::PyRig;

/// One frame of 2D detections, as read by `read_detections`: per camera of
/// the rig, the people it sees, in COCO-17.
#[pyclass(name = "Frame", module = "sweeppose", frozen)]
pub struct PyFrame {
    pub frame: Frame,
    /// The rig's camera names: `frame.views[c]` is camera `cameras[c]`'s.
    pub cameras: Arc<Vec<String>>,
}

#[pymethods]
impl PyFrame {
    /// The frame number the input gives.
    #[getter]
    fn number(&self) -> u64 {
        self.frame.number
    }

    /// The detections by camera name: a dict of float64 arrays (N, 17, 3),
    /// x, y in pixels and confidence (0 for a missing joint), COCO-17 order;
    /// every camera of the rig, in rig order (N = 0 where it sees nobody).
    #[getter]
    fn views<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for (name, poses) in self.cameras.iter().zip(&self.frame.views) {
            dict.set_item(name, poses2d_to_array(py, poses))?;
        }
        Ok(dict)
    }

    /// The number of 2D poses over all cameras.
    fn __len__(&self) -> usize {
        self.frame.pose_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Frame(number={}, poses per camera: {})",
            self.frame.number,
            self.frame.views.iter().map(|v| v.len().to_string()).collect::<Vec<_>>().join(", ")
        )
    }
}

/// The frames of a detections file or folder, in increasing frame order, as
/// `read_detections` returns them: a sequence of `Frame` (`len`, indexing,
/// iteration) that `Pipeline.run` takes as it is.
#[pyclass(name = "Detections", module = "sweeppose", frozen)]
pub struct PyDetections {
    pub frames: Arc<Vec<Frame>>,
    /// The same frames with the poses in `source_skeleton`, as read (for
    /// `Pipeline.run(output_skeleton="input")`).
    pub source_frames: Arc<Vec<Frame>>,
    pub cameras: Arc<Vec<String>>,
    pub source_skeleton: Skeleton,
    pub camera_map: Vec<(String, String)>,
}

impl PyDetections {
    fn frame(&self, i: usize) -> PyFrame {
        PyFrame { frame: self.frames[i].clone(), cameras: self.cameras.clone() }
    }
}

#[pymethods]
impl PyDetections {
    /// The joint set found in the input (poses are converted to COCO-17).
    #[getter]
    fn source_skeleton(&self) -> &'static str {
        self.source_skeleton.name()
    }

    /// Input names (folders, keys) -> rig camera names, as used.
    #[getter]
    fn camera_map(&self) -> Vec<(String, String)> {
        self.camera_map.clone()
    }

    /// The rig's camera names the frames are laid out for.
    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.cameras.as_ref().clone()
    }

    /// The frame numbers, in order.
    #[getter]
    fn numbers(&self) -> Vec<u64> {
        self.frames.iter().map(|f| f.number).collect()
    }

    fn __len__(&self) -> usize {
        self.frames.len()
    }

    fn __getitem__(&self, index: isize) -> PyResult<PyFrame> {
        let n = self.frames.len() as isize;
        let i = if index < 0 { index + n } else { index };
        if i < 0 || i >= n {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "frame index {index} out of range ({n} frames)"
            )));
        }
        Ok(self.frame(i as usize))
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let frames: Vec<PyFrame> = (0..self.frames.len()).map(|i| self.frame(i)).collect();
        Ok(PyList::new(py, frames)?.as_any().try_iter()?.into_any())
    }

    fn __repr__(&self) -> String {
        let people: usize = self.frames.iter().map(Frame::pose_count).sum();
        format!(
            "Detections({} frames, {} 2D poses, {} cameras, from {})",
            self.frames.len(),
            people,
            self.cameras.len(),
            self.source_skeleton.name()
        )
    }
}

/// One frame's 3D poses, as `Pipeline.estimate` and `Pipeline.run` return
/// them.
#[pyclass(name = "Frame3d", module = "sweeppose", frozen)]
pub struct PyFrame3d {
    pub frame: Frame3d,
    /// The poses' joint set: COCO-17, or the input's
    /// (`Pipeline.run(output_skeleton="input")`).
    pub skeleton: Skeleton,
    /// Whether the pipeline tracked (`write` then makes one TRC or C3D per track).
    pub tracked: bool,
}

#[pymethods]
impl PyFrame3d {
    /// The frame number.
    #[getter]
    fn number(&self) -> u64 {
        self.frame.number
    }

    /// The poses: a new float64 array (P, J, 4) on each access; x, y, z in
    /// world millimetres and the joint's confidence (0: not placed), in the
    /// order of `skeleton` (J = 17 for COCO-17).
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        poses3d_to_array(py, &self.frame, self.skeleton.joint_count())
    }

    /// The poses' joint set: "coco17", or the input's ("body25b", ...).
    #[getter]
    fn skeleton(&self) -> &'static str {
        self.skeleton.name()
    }

    /// Each pose's score in [0, 1], float64 (P,).
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        scores_to_array(py, &self.frame)
    }

    /// Each pose's track id (an int) when the pipeline tracks and the track
    /// is confirmed, else None; one per pose. `run` labels a track from its
    /// first sighting; a stream only from its confirmation on.
    #[getter]
    fn track_ids(&self) -> Vec<Option<u64>> {
        self.frame.poses.iter().map(|p| p.track_id).collect()
    }

    /// The number of poses.
    fn __len__(&self) -> usize {
        self.frame.poses.len()
    }

    fn __repr__(&self) -> String {
        format!("Frame3d(number={}, {} poses)", self.frame.number, self.frame.poses.len())
    }
}

/// Reads 2D detections for a rig: every format the command line reads
/// (OpenPose/Pose2Sim JSON folders, the release's pickles, COCO keypoint
/// results, sweeppose JSON Lines), decided by the path and content.
///
/// Args:
///     path: the detections file or folder.
///     rig: the `Rig` the detections are for (cameras are matched by name).
///     skeleton: the detector's joint set ("coco17", "coco18", "body25",
///         "body25b", "halpe26"); inferred from the joint count when that is
///         unambiguous (never for 25 joints).
///     format: "auto" (default), "openpose", "release", "coco" or "jsonl".
///     camera_map: input camera names (folders, keys) -> rig camera names.
///     coco_pattern: COCO results: a pattern of each image's `file_name` with
///         `{camera}` and `{frame}`.
///     frames: keep only frame numbers first..=last, given as (first, last).
///     max_persons: a view with more 2D poses than this is refused (1000).
///
/// Returns:
///     Detections: the frames, in increasing frame order.
///
/// Raises:
///     OSError: a file cannot be read.
///     sweeppose.Error: bad content (the message names the file and place),
///         an unknown skeleton or format.
#[pyfunction]
#[pyo3(signature = (path, rig, *, skeleton = None, format = None, camera_map = None, coco_pattern = None, frames = None, max_persons = None))]
#[allow(clippy::too_many_arguments)]
pub fn read_detections(
    py: Python<'_>,
    path: PathBuf,
    rig: &PyRig,
    skeleton: Option<&str>,
    format: Option<&str>,
    camera_map: Option<Vec<(String, String)>>,
    coco_pattern: Option<String>,
    frames: Option<(u64, u64)>,
    max_persons: Option<usize>,
) -> PyResult<PyDetections> {
    let mut options = DetectionOptions {
        skeleton: skeleton.map(parse_skeleton).transpose()?,
        camera_map: camera_map.unwrap_or_default(),
        coco_pattern,
        ..Default::default()
    };
    if let Some(f) = format {
        options.format = f.parse().map_err(value_error)?;
    }
    if let Some((first, last)) = frames {
        if last < first {
            return Err(value_error(format!("frames ({first}, {last}): last before first")));
        }
        options.frames = Some(first..=last);
    }
    if let Some(m) = max_persons {
        options.max_persons = m;
    }
    let the_rig = rig.rig.clone();
    let det = py
        .detach(|| guard(|| io_read_detections(&path, &the_rig, &options)))
        .map_err(|f| f.into_py(read_error))?;
    Ok(PyDetections {
        frames: Arc::new(det.frames),
        source_frames: Arc::new(det.source_frames),
        cameras: Arc::new(rig.names()),
        source_skeleton: det.source_skeleton,
        camera_map: det.camera_map,
    })
}

/// Reads 3D poses back from a sweeppose JSON Lines file (as `write` or
/// `sweeppose infer` write it).
///
/// Raises:
///     OSError: the file cannot be read.
///     sweeppose.Error: bad content (file, line and column).
#[pyfunction]
pub fn read_poses(py: Python<'_>, path: PathBuf) -> PyResult<Vec<PyFrame3d>> {
    let (skeleton, frames) = py.detach(|| read_poses_as_written(&path)).map_err(read_error)?;
    let tracked = frames.iter().any(|f| f.poses.iter().any(|p| p.track_id.is_some()));
    Ok(frames.into_iter().map(|frame| PyFrame3d { frame, skeleton, tracked }).collect())
}

/// The frames of a `Frame3d` or a sequence of them, and whether any was
/// tracked.
pub fn frames_from_results(results: &Bound<'_, PyAny>) -> PyResult<(Vec<Frame3d>, Skeleton, bool)> {
    let mut frames = Vec::new();
    let mut tracked = false;
    let mut skeleton: Option<Skeleton> = None;
    let mut take = |f: &PyFrame3d| -> PyResult<()> {
        match skeleton {
            Some(s) if s != f.skeleton => {
                return Err(value_error(format!(
                    "results in two joint sets ({s} and {}): write them apart",
                    f.skeleton
                )));
            }
            _ => skeleton = Some(f.skeleton),
        }
        tracked |= f.tracked;
        frames.push(f.frame.clone());
        Ok(())
    };
    if let Ok(one) = results.cast::<PyFrame3d>() {
        take(one.get())?;
    } else {
        for item in results.try_iter()? {
            let item = item?;
            let Ok(f) = item.cast::<PyFrame3d>() else {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "results must be Frame3d objects (as Pipeline.run returns), not {}",
                    item.get_type().name()?
                )));
            };
            take(f.get())?;
        }
    }
    Ok((frames, skeleton.unwrap_or(Skeleton::Coco17), tracked))
}

/// Writes 3D poses to a file whose extension picks the format, as
/// `sweeppose infer --out` writes them: `.jsonl` (sweeppose JSON Lines),
/// `.csv` (one row per joint), `.trc` (OpenSim markers) or `.c3d` (C3D points,
/// mm, world axes).
///
/// Args:
///     path: the output file.
///     results: a `Frame3d` or a sequence of them (as `Pipeline.run` returns).
///     fps: TRC and C3D: the frame rate, Hz (default: the writers', 30).
///     trc_units: TRC: "m" (default: what OpenSim and Pose2Sim read) or "mm".
///     trc_y_up: TRC: Pose2Sim's and OpenSim's axes, Y up: (X, Y, Z) = world
///         (y, z, x) (default); False keeps the world's, Z up.
///     trc_pose2sim_markers: TRC: Pose2Sim's marker names and order for the
///         poses' joint set (`RHip`, ..., `LWrist`) instead of sweeppose's.
///     per_track: TRC and C3D: one file per track id (named after `path`); default:
///         when the results were tracked.
///
/// Returns:
///     list[str]: the files written.
///
/// Raises:
///     sweeppose.Error: an unknown extension.
///     OSError: the file cannot be written.
#[pyfunction]
#[pyo3(signature = (path, results, *, fps = None, trc_units = None, trc_y_up = None, trc_pose2sim_markers = false, per_track = None))]
#[allow(clippy::too_many_arguments)]
pub fn write(
    py: Python<'_>,
    path: PathBuf,
    results: &Bound<'_, PyAny>,
    fps: Option<f64>,
    trc_units: Option<&str>,
    trc_y_up: Option<bool>,
    trc_pose2sim_markers: bool,
    per_track: Option<bool>,
) -> PyResult<Vec<String>> {
    let format = OutputFormat::from_path(&path).map_err(value_error)?;
    let defaults = TrcOptions::default();
    let fps = fps.unwrap_or(defaults.rate_hz);
    if !(fps > 0.0 && fps.is_finite()) {
        return Err(value_error(format!("fps {fps}: must be a positive number")));
    }
    let units = trc_units.map_or(Ok(defaults.units), str::parse).map_err(value_error)?;
    let (frames, skeleton, tracked) = frames_from_results(results)?;
    let trc = TrcOptions {
        rate_hz: fps,
        units,
        y_up: trc_y_up.unwrap_or(defaults.y_up),
        per_track: per_track.unwrap_or(tracked),
        pose2sim_markers: trc_pose2sim_markers,
    };
    let written = py
        .detach(|| guard(|| write_poses(&path, format, trc, &frames, skeleton)))
        .map_err(|f| f.into_py(io_error))?;
    Ok(written.iter().map(|p| p.display().to_string()).collect())
}

/// Frames of detections as the library takes them (`Pipeline.run`,
/// `calibrate`): shared with a `Detections`, or read or made for the call.
pub(crate) enum Frames {
    Shared(Arc<Vec<Frame>>),
    Owned(Vec<Frame>),
}

impl Frames {
    pub(crate) fn as_slice(&self) -> &[Frame] {
        match self {
            Frames::Shared(f) => f,
            Frames::Owned(f) => f,
        }
    }
}
