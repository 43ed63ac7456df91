//! `sweeppose.Pose2SimTrial`: a Pose2Sim trial folder, its settings resolved
//! by `sweeppose_io::pose2sim`, and its TRC files written as Pose2Sim's
//! triangulation writes them; `triangulate` runs the whole step
//! (`sweeppose_io::pose2sim::triangulate`, as `sweeppose pose2sim` does).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sweeppose_io::pose2sim::{
    Settings, Trial, TriangulateError, Written, default_min_track_frames, triangulate, write_trcs,
};

use crate::errors::{guard, io_error, options_error, read_error, value_error};
use crate::frames::frames_from_results;
use crate::options::PyOptions;
use crate::pipeline::{ModelArg, options_of};

/// A Pose2Sim trial folder as Pose2Sim lays it out: the `Config.toml` files
/// of session, participant and trial (inner ones overriding), the session's
/// calibration folder (name containing "calib") and the trial's `pose/`
/// folder of OpenPose JSON.
///
/// Args:
///     path: the trial folder.
///
/// Raises:
///     OSError: the folder cannot be read.
///     sweeppose.Error: a setting is wrong or a folder is missing (the
///         message names the file and the key).
#[pyclass(name = "Pose2SimTrial", module = "sweeppose", frozen)]
pub struct PyPose2SimTrial {
    trial: Trial,
}

#[pymethods]
impl PyPose2SimTrial {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let trial =
            py.detach(|| guard(|| Trial::open(&path))).map_err(|f| f.into_py(read_error))?;
        Ok(PyPose2SimTrial { trial })
    }

    /// The trial folder (absolute).
    #[getter]
    fn dir(&self) -> String {
        self.trial.dir.display().to_string()
    }

    /// The trial folder's name, which starts the TRC file names.
    #[getter]
    fn name(&self) -> &str {
        &self.trial.name
    }

    /// The `Config.toml` files read, outermost first.
    #[getter]
    fn configs(&self) -> Vec<String> {
        self.trial.configs.iter().map(|p| p.display().to_string()).collect()
    }

    /// The calibration file found.
    #[getter]
    fn calibration(&self) -> String {
        self.trial.calibration.display().to_string()
    }

    /// The `pose/` folder of 2D detections.
    #[getter]
    fn pose_dir(&self) -> String {
        self.trial.pose_dir.display().to_string()
    }

    /// `pose.pose_model` as the settings spell it ("BODY_25B").
    #[getter]
    fn pose_model(&self) -> &str {
        &self.trial.pose_model_name
    }

    /// The joint set of `pose_model`, as `read_detections(skeleton=...)`
    /// takes it ("body25b").
    #[getter]
    fn skeleton(&self) -> &'static str {
        self.trial.pose_model.name()
    }

    /// `project.frame_rate` in Hz, or None for 'auto'.
    #[getter]
    fn frame_rate(&self) -> Option<f64> {
        self.trial.frame_rate
    }

    /// `project.frame_range` as (start, end), end excluded; None for all.
    #[getter]
    fn frame_range(&self) -> Option<(u64, u64)> {
        self.trial.frame_range
    }

    /// `project.multi_person`.
    #[getter]
    fn multi_person(&self) -> bool {
        self.trial.multi_person
    }

    /// What was chosen where there was a choice (several calibration files).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.trial.notes.clone()
    }

    /// Writes tracked results as the trial's Pose2Sim TRC files: with
    /// `multi_person`, each track with at least `min_track_frames` poses
    /// (that does not follow a longer track's person within 150 mm) as
    /// `<trial>_P0_<first>-<last>.trc`, `_P1_`, ... in the order they first
    /// appear; else the longest track as `<trial>_<first>-<last>.trc` (first
    /// and last: the person's frames). Y-up metres, Pose2Sim's markers of
    /// `pose_model` less those the person never has; gaps filled as the
    /// trial's `[triangulation]` settings say (Pose2Sim's defaults: linear
    /// up to 20 frames, then the last value).
    ///
    /// Args:
    ///     results: the `Frame3d`s of `Pipeline(...).run` (tracked, as by default).
    ///     fps: the frame rate, Hz (default: the settings' `frame_rate`; 30
    ///         where that is 'auto').
    ///     min_track_frames: poses a track needs (default: half the frames).
    ///     out_dir: the folder (default: the trial's `pose-3d/`).
    ///
    /// Returns:
    ///     dict: "persons": a dict per file written ("track_id", "frames",
    ///     "file", "missing_markers": markers the person never has, left out
    ///     of the file; "interpolated", "filled", "empty": marker values by
    ///     how the gaps were filled), "left_out": [(track_id, frames,
    ///     duplicate_of)] (tracks too short, or the same person as track
    ///     `duplicate_of`), "fps".
    ///
    /// Raises:
    ///     sweeppose.Error: untracked results, or no track long enough.
    ///     OSError: a file cannot be written.
    #[pyo3(signature = (results, *, fps = None, min_track_frames = None, out_dir = None))]
    fn write_trcs<'py>(
        &self,
        py: Python<'py>,
        results: &Bound<'py, PyAny>,
        fps: Option<f64>,
        min_track_frames: Option<usize>,
        out_dir: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (frames, skeleton, tracked) = frames_from_results(results)?;
        if !tracked {
            return Err(value_error(
                "the results are not tracked: Pose2Sim's files hold one person each; run \
                 Pipeline(...) without track=False",
            ));
        }
        if frames.is_empty() {
            return Err(value_error("no frames to write"));
        }
        let (rate_hz, _) = self.trial.rate_hz(fps);
        if !(rate_hz > 0.0 && rate_hz.is_finite()) {
            return Err(value_error(format!("fps {rate_hz}: must be a positive number")));
        }
        let min_frames = min_track_frames.unwrap_or(default_min_track_frames(frames.len()));
        let out_dir = out_dir.unwrap_or_else(|| self.trial.output_dir());
        let written = py
            .detach(|| {
                guard(|| write_trcs(&self.trial, &frames, skeleton, rate_hz, min_frames, &out_dir))
            })
            .map_err(|f| f.into_py(io_error))?;
        written_dict(py, &written, rate_hz)
    }

    /// Pose2Sim's triangulation step on this trial, done by the plane sweep
    /// (`sweeppose_io::pose2sim::triangulate`, what `sweeppose pose2sim`
    /// runs): the calibration and `pose/` read, the method run over the
    /// whole trial at its frame rate, the persons written as `write_trcs`
    /// writes them.
    ///
    /// Args:
    ///     model, options, **kwargs: as `Pipeline` takes them (default: the
    ///         library's options: the generic model, tracked and smoothed).
    ///     fps, min_track_frames, out_dir: as `write_trcs`.
    ///
    /// Returns:
    ///     dict: as `write_trcs`, and "frames" (how many were estimated).
    ///
    /// Raises:
    ///     sweeppose.Error: a setting, the calibration, the detections or an
    ///         option is wrong (the message names the file and the place).
    ///     OSError: a file cannot be read or written.
    #[pyo3(signature = (model = ModelArg::Default, *, options = None, fps = None, min_track_frames = None, out_dir = None, **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn triangulate<'py>(
        &self,
        py: Python<'py>,
        model: ModelArg,
        options: Option<Bound<'py, PyOptions>>,
        fps: Option<f64>,
        min_track_frames: Option<usize>,
        out_dir: Option<PathBuf>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let options = options_of(&model, options.as_ref(), kwargs)?;
        let settings = Settings { fps, min_track_frames, out_dir };
        let done = py
            .detach(|| guard(|| triangulate(&self.trial, &options, &settings, None, &|_| {})))
            .map_err(|f| f.into_py(triangulate_error))?;
        let out = written_dict(py, &done.written, done.rate_hz)?;
        out.set_item("frames", done.frames)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Pose2SimTrial('{}', pose_model='{}', multi_person={})",
            self.trial.dir.display(),
            self.trial.pose_model_name,
            if self.trial.multi_person { "True" } else { "False" }
        )
    }
}

/// What was written, as the dict `write_trcs` and `triangulate` return.
fn written_dict<'py>(
    py: Python<'py>,
    written: &Written,
    rate_hz: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let persons = PyList::empty(py);
    for p in &written.persons {
        let person = PyDict::new(py);
        person.set_item("track_id", p.track_id)?;
        person.set_item("frames", p.frames)?;
        person.set_item("file", p.file.as_ref().map(|f| f.display().to_string()))?;
        person.set_item("missing_markers", p.missing_markers.clone())?;
        person.set_item("interpolated", p.gaps.interpolated)?;
        person.set_item("filled", p.gaps.filled)?;
        person.set_item("empty", p.gaps.empty)?;
        persons.append(person)?;
    }
    let left_out: Vec<(u64, usize, Option<u64>)> =
        written.left_out.iter().map(|p| (p.track_id, p.frames, p.duplicate_of)).collect();
    out.set_item("persons", persons)?;
    out.set_item("left_out", left_out)?;
    out.set_item("fps", rate_hz)?;
    Ok(out)
}

/// A failed triangulation as the exception its cause calls for.
fn triangulate_error(e: TriangulateError) -> PyErr {
    match e {
        TriangulateError::Read(r) => read_error(r),
        TriangulateError::Options(o) => options_error(o),
        TriangulateError::Write { source, .. } => io_error(source),
        e @ (TriangulateError::NoFrames { .. } | TriangulateError::Untracked) => {
            value_error(e.to_string())
        }
    }
}
