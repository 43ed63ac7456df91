//! `sweeppose.calibrate` and `sweeppose.check_calibration`: every camera's
//! pose from the people in 2D detections (`sweeppose_calib::calibrate`), and
//! how well a rig as it is explains them (`sweeppose_calib::check`).
//!
//! The arguments are `sweeppose calibrate`'s flags and are checked as the
//! command checks them (src/cli/calibrate.rs), with the same messages under
//! the keywords' names; every default is `CalibrateOptions::default()`'s, so
//! the same request gives the same rig as the command.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sweeppose_calib::adjust::AdjustOptions;
use sweeppose_calib::report::Report;
use sweeppose_calib::world::ScaleSource;
use sweeppose_calib::{CalibrateOptions, calibrate as calib_calibrate, check as calib_check};
use sweeppose_core::pipeline::PipelineError;
use sweeppose_core::pose::{Frame, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_io::detections::{DetectionOptions, read_detections as io_read_detections};

use crate::convert::{parse_skeleton, views_from_dict};
use crate::errors::{calib_error, guard, read_error, value_error};
use crate::frames::{Frames, PyDetections, PyFrame};
use crate::rig::PyRig;

/// The options `sweeppose calibrate` makes of the same flags, checked as it
/// checks them (`Args::options` there), the keywords named as in Python.
#[allow(clippy::too_many_arguments)] // one per keyword of `calibrate`
fn calibrate_options(
    rig: &Rig,
    person_height: Option<f64>,
    distance: Option<&Bound<'_, PyAny>>,
    min_confidence: Option<f64>,
    hypotheses: Option<i64>,
    seed: Option<u64>,
    refine: bool,
    refine_focal: bool,
    sync: Option<i64>,
) -> PyResult<CalibrateOptions> {
    let defaults = CalibrateOptions::default();
    // What clap refuses before the command runs: flags that do not go together.
    if person_height.is_some() && distance.is_some() {
        return Err(value_error("person_height and distance both set the scale: give one of them"));
    }
    if refine && (person_height.is_some() || distance.is_some()) {
        return Err(value_error(format!(
            "refine keeps the starting calibration's scale: it does not go with {}",
            if person_height.is_some() { "person_height" } else { "distance" }
        )));
    }
    let scale = match (distance, person_height) {
        (Some(d), _) => {
            let (name_a, name_b, metres) = distance_of(d)?;
            let index = |name: &str| {
                rig.camera_index(name).ok_or_else(|| {
                    value_error(format!(
                        "distance: no camera '{name}' in the rig ({})",
                        rig.names().join(", ")
                    ))
                })
            };
            if !(metres.is_finite() && metres > 0.0) {
                return Err(value_error(format!(
                    "distance: '{metres}' is not a positive length in metres"
                )));
            }
            let (a, b) = (index(&name_a)?, index(&name_b)?);
            if a == b {
                return Err(value_error("distance: the two cameras must differ"));
            }
            ScaleSource::CameraDistance { a, b, distance_mm: metres * 1000.0 }
        }
        (None, Some(h)) => {
            if !(h.is_finite() && (0.5..=2.5).contains(&h)) {
                return Err(value_error(format!(
                    "person_height {h}: give the height in metres (0.5 to 2.5)"
                )));
            }
            ScaleSource::Proportions { height_mm: h * 1000.0 }
        }
        (None, None) => defaults.scale,
    };
    let hypotheses = match hypotheses {
        None => defaults.hypotheses,
        Some(h) => usize::try_from(h)
            .ok()
            .filter(|&h| h >= 1)
            .ok_or_else(|| value_error(format!("hypotheses {h}: give at least 1")))?,
    };
    let min_confidence = min_confidence_of(min_confidence)?;
    let sync_max_frames = match sync {
        None => None,
        Some(n) => Some(
            usize::try_from(n)
                .map_err(|_| value_error(format!("sync {n}: give the frames to search, >= 0")))?,
        ),
    };
    Ok(CalibrateOptions {
        scale,
        min_confidence,
        seed: seed.unwrap_or(defaults.seed),
        hypotheses,
        refine,
        sync_max_frames,
        adjust: AdjustOptions { refine_focal, ..defaults.adjust },
        ..defaults
    })
}

/// `min_confidence` as given (in [0, 1)), or the library's default.
fn min_confidence_of(given: Option<f64>) -> PyResult<f64> {
    let Some(m) = given else {
        return Ok(CalibrateOptions::default().min_confidence);
    };
    if !(0.0..1.0).contains(&m) {
        return Err(value_error(format!("min_confidence {m}: give a value in [0, 1)")));
    }
    Ok(m)
}

/// The keywords' values a calibration was made with, defaults filled in, as
/// `calibrate` takes them (`Calibration.options`).
fn options_to_python<'py>(
    py: Python<'py>,
    options: &CalibrateOptions,
    cameras: &[String],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (height, distance) = match options.scale {
        _ if options.refine => (None, None),
        ScaleSource::Proportions { height_mm } => (Some(height_mm / 1000.0), None),
        ScaleSource::CameraDistance { a, b, distance_mm } => {
            (None, Some((cameras[a].clone(), cameras[b].clone(), distance_mm / 1000.0)))
        }
    };
    d.set_item("person_height", height)?;
    d.set_item("distance", distance)?;
    d.set_item("min_confidence", options.min_confidence)?;
    d.set_item("hypotheses", options.hypotheses)?;
    d.set_item("seed", options.seed)?;
    d.set_item("refine", options.refine)?;
    d.set_item("refine_focal", options.adjust.refine_focal)?;
    d.set_item("sync", options.sync_max_frames)?;
    Ok(d)
}

/// `distance=(camera_a, camera_b, metres)`: any sequence of those three.
fn distance_of(obj: &Bound<'_, PyAny>) -> PyResult<(String, String, f64)> {
    let usage = "distance: give (camera_a, camera_b, metres), the two cameras by name";
    if obj.is_instance_of::<PyString>() {
        return Err(value_error(usage));
    }
    let items: Vec<Bound<'_, PyAny>> = obj
        .try_iter()
        .and_then(|it| it.collect::<PyResult<_>>())
        .map_err(|_| value_error(usage))?;
    let [a, b, m] = items.as_slice() else {
        return Err(value_error(format!("{usage} ({} values given)", items.len())));
    };
    let name = |o: &Bound<'_, PyAny>| o.extract::<String>().map_err(|_| value_error(usage));
    let metres = m.extract::<f64>().map_err(|_| value_error(usage))?;
    Ok((name(a)?, name(b)?, metres))
}

/// The frames `detections` gives for `rig`, as `Pipeline.run` takes them, or
/// a path to a detections file or folder (read as `read_detections(path,
/// rig, skeleton=skeleton)` reads it, and as `sweeppose calibrate
/// --detections` does with its defaults).
fn frames_of(
    py: Python<'_>,
    rig: &PyRig,
    detections: &Bound<'_, PyAny>,
    skeleton: Option<&str>,
) -> PyResult<Frames> {
    if let Ok(d) = detections.cast::<PyDetections>() {
        let d = d.get();
        same_cameras(rig, &d.cameras)?;
        return Ok(Frames::Shared(d.frames.clone()));
    }
    let skeleton = skeleton.map(parse_skeleton).transpose()?;
    if let Ok(path) = detections.extract::<PathBuf>() {
        let options = DetectionOptions { skeleton, ..DetectionOptions::default() };
        let core = Arc::clone(&rig.rig);
        let det = py
            .detach(|| guard(|| io_read_detections(&path, &core, &options)))
            .map_err(|f| f.into_py(read_error))?;
        return Ok(Frames::Owned(det.frames));
    }
    let items = detections.try_iter().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "detections: a path to a detections file or folder, Detections (from \
             read_detections), or a sequence of Frames or of dicts of camera name -> keypoints; \
             not {}",
            detections.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })?;
    let mut out = Vec::new();
    for (i, item) in items.enumerate() {
        let item = item?;
        if let Ok(f) = item.cast::<PyFrame>() {
            let f = f.get();
            same_cameras(rig, &f.cameras)?;
            out.push(f.frame.clone());
        } else if let Ok(views) = item.cast::<PyDict>() {
            out.push(frame_of(&rig.rig, i as u64, views_from_dict(views, skeleton)?)?);
        } else {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "detections: each item is a Frame or a dict of camera name -> keypoints, not {}",
                item.get_type().name()?
            )));
        }
    }
    Ok(Frames::Owned(out))
}

/// A frame of `rig` from views by camera name (cameras left out see nobody);
/// an unknown camera is the pipeline's error.
fn frame_of(rig: &Rig, number: u64, views: Vec<(String, Vec<Pose2d>)>) -> PyResult<Frame> {
    let mut frame = Frame { number, views: vec![Vec::new(); rig.len()] };
    for (name, poses) in views {
        let Some(c) = rig.camera_index(&name) else {
            let known = rig.names().join(", ");
            let e = PipelineError::UnknownCamera { frame: number, camera: name, known };
            return Err(value_error(e.to_string()));
        };
        frame.views[c] = poses;
    }
    Ok(frame)
}

fn same_cameras(rig: &PyRig, cameras: &[String]) -> PyResult<()> {
    let names = rig.names();
    if cameras == names.as_slice() {
        return Ok(());
    }
    Err(value_error(format!(
        "the detections were read for a rig of cameras [{}], but this rig has [{}]",
        cameras.join(", "),
        names.join(", ")
    )))
}

/// A report as a Python dict: its serde JSON (`sweeppose calibrate
/// --report`'s), through `json.loads` (NaN, a camera with no joints, is None).
fn report_to_python<'py>(py: Python<'py>, report: &Report) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(report).map_err(|e| value_error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A calibration found by `calibrate`: the rig and its report.
///
/// `rig` is a new `Rig`: the starting rig's cameras (names, intrinsics,
/// distortion, image sizes) with the poses solved, in world millimetres.
/// `report` is `sweeppose calibrate --report`'s JSON as a dict. `ok` says
/// whether every camera's median reprojection error is within the report's
/// `limit_px`; `calibrate(..., check=False)` is the only way to get one that
/// is not (by default such a calibration raises `sweeppose.Error`).
#[pyclass(name = "Calibration", module = "sweeppose", frozen)]
pub struct PyCalibration {
    rig: Py<PyRig>,
    report: Report,
    options: CalibrateOptions,
    cameras: Vec<String>,
}

#[pymethods]
impl PyCalibration {
    /// The rig found: a `Rig` (the start's cameras, poses solved, world mm;
    /// z up from the floor, or the start's frame with `refine=True`).
    #[getter]
    fn rig(&self, py: Python<'_>) -> Py<PyRig> {
        self.rig.clone_ref(py)
    }

    /// The report, a new dict on each access (`sweeppose calibrate
    /// --report`'s JSON): `cameras` (per camera `name`, `median_px`,
    /// `p90_px`, `inlier_joints`, `joints`, `frames`, `time_offset_frames`,
    /// `focal_scale`),
    /// `pairs`, `seed`, `people`, `frames`, `scale_from`, `world_frame`,
    /// `adjustment_rounds`, `limit_px` (the median error a camera fails
    /// at), `warnings`.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        report_to_python(py, &self.report)
    }

    /// The keywords the calibration was made with, every one, defaults
    /// filled in (the library's, which are `sweeppose calibrate`'s):
    /// `person_height` (metres; None with `distance` or `refine`),
    /// `distance`, `min_confidence`, `hypotheses`, `seed`, `refine`,
    /// `refine_focal`, `sync`.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        options_to_python(py, &self.options, &self.cameras)
    }

    /// Whether every camera's median reprojection error is within the
    /// report's `limit_px` (what `sweeppose calibrate` requires to write the
    /// rig).
    #[getter]
    fn ok(&self) -> bool {
        self.report.check().is_ok()
    }

    /// Why the calibration is not trusted (the message `calibrate` raises
    /// with by default, naming the worst camera), or None when `ok`.
    #[getter]
    fn error(&self) -> Option<String> {
        self.report.check().err().map(|e| e.to_string())
    }

    fn __repr__(&self) -> String {
        let worst = self
            .report
            .cameras
            .iter()
            .max_by(|a, b| a.median_px.total_cmp(&b.median_px))
            .map(|c| format!("worst median {:.2} px (camera '{}')", c.median_px, c.name))
            .unwrap_or_default();
        format!(
            "Calibration({} cameras, {}, {worst}, limit {:.2} px)",
            self.report.cameras.len(),
            if self.ok() { "ok" } else { "NOT ok" },
            self.report.limit_px
        )
    }
}

/// Calibrates a rig from the people in it: every camera's pose from 2D
/// detections of people moving in the scene, no board (`sweeppose
/// calibrate`). The starting rig gives the intrinsics (K, distortion, image
/// sizes); its camera poses are ignored unless `refine=True`.
///
/// The keywords are the command's flags, checked as it checks them. One
/// left out (or None) takes the command's default, which is the library's
/// (`CalibrateOptions::default()`; none is restated here):
/// `Calibration.options` lists the values used. The same request gives the
/// same rig as `sweeppose calibrate`.
///
/// Args:
///     rig: the starting `Rig`.
///     detections: a path to a detections file or folder (any format
///         `read_detections` reads, with its defaults and `skeleton`), the
///         `Detections` of `read_detections`, or a sequence of `Frame`s or
///         of dicts camera name -> keypoints (N, K, 3) (as `Pipeline.run`
///         takes them).
///     person_height: the people's mean body height in metres (0.5 to 2.5),
///         which sets the scale from adult proportions (default: the
///         library's height). Not with `distance`.
///     distance: (camera_a, camera_b, metres): the exact scale from two
///         cameras' distance. Not with `person_height`.
///     min_confidence: joints below this detector confidence are not used,
///         in [0, 1) (default: the library's).
///     hypotheses: RANSAC hypotheses drawn per camera pair, at least 1
///         (default: the library's).
///     seed: seed of the RANSAC draws; the result is deterministic for one
///         (default: the library's).
///     refine: start from the rig's camera poses (a roughly right board
///         calibration) and keep its world frame and scale; not with
///         `person_height` or `distance`.
///     refine_focal: also refine each camera's focal length (fx and fy by
///         one factor) in the bundle adjustment (`--refine-focal`); the
///         report's cameras give the factor (`focal_scale`).
///     sync: also solve each camera's frame offset against the first,
///         searched within this many frames either way (`--sync N`; None:
///         the cameras are in step); the offsets are in the report's
///         cameras (`time_offset_frames`).
///     check: raise when a camera's median reprojection error passes the
///         limit (default True, as the command fails); False returns the
///         `Calibration` all the same, with `ok` False and `error` saying why.
///     skeleton: the detector's joint set of a path's or dicts' keypoints
///         (as `read_detections` and `Pipeline.run` take it).
///
/// Returns:
///     Calibration: `.rig` (a new `Rig`), `.report` (a dict), `.ok`,
///     `.error`, `.options`.
///
/// Raises:
///     sweeppose.Error: an argument out of range or arguments that do not go
///         together (named), an unknown camera in `distance`, input that
///         cannot give a rig (fewer than 2 cameras, no frames, a camera too
///         few sightings reach, named), or, with `check=True`, residuals
///         too large (naming the worst camera; `check=False` to keep the
///         report).
///     OSError: a detections file cannot be read.
#[pyfunction]
#[pyo3(signature = (
    rig,
    detections,
    *,
    person_height = None,
    distance = None,
    min_confidence = None,
    hypotheses = None,
    seed = None,
    refine = false,
    refine_focal = false,
    sync = None,
    check = true,
    skeleton = None,
))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate(
    py: Python<'_>,
    rig: &PyRig,
    detections: &Bound<'_, PyAny>,
    person_height: Option<f64>,
    distance: Option<Bound<'_, PyAny>>,
    min_confidence: Option<f64>,
    hypotheses: Option<i64>,
    seed: Option<u64>,
    refine: bool,
    refine_focal: bool,
    sync: Option<i64>,
    check: bool,
    skeleton: Option<&str>,
) -> PyResult<PyCalibration> {
    let options = calibrate_options(
        &rig.rig,
        person_height,
        distance.as_ref(),
        min_confidence,
        hypotheses,
        seed,
        refine,
        refine_focal,
        sync,
    )?;
    let frames = frames_of(py, rig, detections, skeleton)?;
    let start = Arc::clone(&rig.rig);
    let found = py
        .detach(|| guard(|| calib_calibrate(&start, frames.as_slice(), &options)))
        .map_err(|f| f.into_py(calib_error))?;
    if check {
        found.report.check().map_err(calib_error)?;
    }
    let calibrated = PyRig::calibrated(found.rig);
    Ok(PyCalibration {
        rig: Py::new(py, calibrated)?,
        report: found.report,
        options,
        cameras: rig.names(),
    })
}

/// How well a rig as it is (intrinsics and camera poses) explains 2D
/// detections: people associated and triangulated with the cameras held,
/// then the per camera report `calibrate` gives (`sweeppose calibrate
/// --reference`'s `reference_residuals`). To judge an existing calibration
/// on detections, or compare a reference with a rig found.
///
/// Large residuals do not raise: compare each camera's `median_px` with
/// `limit_px`.
///
/// Args:
///     rig: the `Rig` to check.
///     detections: as `calibrate` takes them.
///     min_confidence: joints below this detector confidence are not used,
///         in [0, 1) (default: `calibrate`'s, the library's).
///     skeleton: as `calibrate`.
///
/// Returns:
///     dict: the report, as `Calibration.report`.
///
/// Raises:
///     sweeppose.Error: a value out of range, input that cannot be checked
///         (fewer than 2 cameras, poses that are not COCO-17).
///     OSError: a detections file cannot be read.
#[pyfunction]
#[pyo3(signature = (rig, detections, *, min_confidence = None, skeleton = None))]
pub fn check_calibration<'py>(
    py: Python<'py>,
    rig: &PyRig,
    detections: &Bound<'py, PyAny>,
    min_confidence: Option<f64>,
    skeleton: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let min_confidence = min_confidence_of(min_confidence)?;
    let options = CalibrateOptions { min_confidence, ..CalibrateOptions::default() };
    let frames = frames_of(py, rig, detections, skeleton)?;
    let core = Arc::clone(&rig.rig);
    let report = py
        .detach(|| guard(|| calib_check(&core, frames.as_slice(), &options)))
        .map_err(|f| f.into_py(calib_error))?;
    report_to_python(py, &report)
}
