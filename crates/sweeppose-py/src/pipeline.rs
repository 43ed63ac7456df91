//! `sweeppose.Pipeline`: the core's `Pipeline`, built from keyword options
//! as `sweeppose infer` builds it from its flags.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sweeppose_core::options::{Method, Options, OutputSkeleton};
use sweeppose_core::pipeline::Pipeline;
use sweeppose_core::pose::{Frame, Pose2d};
use sweeppose_core::skeleton::Skeleton;

use crate::convert::{parse_skeleton, views_from_dict};
use crate::errors::{guard, options_error, pipeline_error, value_error};
use crate::frames::{Frames, PyDetections, PyFrame, PyFrame3d};
use crate::options::{PyOptions, to_python, with_kwargs};
use crate::rig::PyRig;
use crate::stream::PyStream;

/// The `model=` argument: left out (the options' model: the generic one by
/// default), None (learning-free), or a shipped model's name or a path.
pub enum ModelArg {
    Default,
    LearningFree,
    Given(PathBuf),
}

impl<'a, 'py> FromPyObject<'a, 'py> for ModelArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_none() {
            return Ok(ModelArg::LearningFree);
        }
        if let Ok(s) = obj.cast::<PyString>() {
            return Ok(ModelArg::Given(PathBuf::from(s.to_cow()?.as_ref())));
        }
        let path: PathBuf = obj.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "model: a shipped model's name (\"generic\", \"shelf\", \"campus\"), a path to a \
                 model file, or None (learning-free)",
            )
        })?;
        Ok(ModelArg::Given(path))
    }
}

/// The options the arguments of `Pipeline(rig, model, *, options, **kwargs)`
/// ask for: `options` (or the defaults), the model, then each keyword.
///
/// # Errors
/// An unknown keyword or a value its option does not take.
pub(crate) fn options_of(
    model: &ModelArg,
    options: Option<&Bound<'_, PyOptions>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Options> {
    let mut base = options.map_or_else(Options::default, |o| o.get().inner.clone());
    match model {
        ModelArg::Default => {}
        ModelArg::LearningFree => base.method = Method::LearningFree,
        ModelArg::Given(path) => base.model = Some(path.clone()),
    }
    let mut options = with_kwargs(base, kwargs)?;
    // model=None is the learning-free sweep, whatever `method` says of the
    // sweep (it cannot be the model's).
    if matches!(model, ModelArg::LearningFree) && options.method == Method::Sweep {
        options.method = Method::LearningFree;
    }
    Ok(options)
}

/// The method set up for one rig: lifts frames of 2D detections (a dict of
/// numpy arrays per camera) to fused 3D poses in world millimetres.
///
/// Args:
///     rig: the `Rig`.
///     model: "generic" (default: serves any rig), "shelf" or "campus" (the
///         shipped models), a path to a model file (.safetensors), or None
///         for the learning-free mode (depths read off the score volumes).
///     options: an `Options` to start from (default: `Options()`, the
///         library's defaults).
///     **kwargs: any option of `Options` by name (`method`, `refine`,
///         `track`, `smooth_offline`, `fusion_threshold`, `kernel`,
///         `joint_views`, `fast`, ...; `Options().to_dict()` lists them with
///         their defaults, docs/python.md says what each does), on top of
///         `options`.
///
/// The defaults are the library's and the command line's: the generic
/// model; for `run`, people tracked and each track smoothed over the run
/// (as `sweeppose infer`); `estimate` and `stream` get the causal stages
/// only. The same options give the same poses as `sweeppose infer`, bit for
/// bit.
///
/// Raises:
///     sweeppose.Error: an unknown option or value, an option given where it
///         would be ignored (`fusion_threshold` with
///         `method="triangulation"`), a model that does not fit, or a rig
///         the method cannot run on.
///     OSError: a model file cannot be read.
#[pyclass(name = "Pipeline", module = "sweeppose", frozen)]
pub struct PyPipeline {
    inner: Pipeline,
    options: Options,
    rig: Py<PyRig>,
    cameras: Arc<Vec<String>>,
    /// `output_skeleton` where it was given: what `run` gives unless told
    /// (else COCO-17, the arrays' contract).
    output_skeleton: Option<OutputSkeleton>,
}

impl PyPipeline {
    /// `frames` as core frames for this pipeline's rig.
    fn frames(&self, frames: &Bound<'_, PyAny>, skeleton: Option<&str>) -> PyResult<Frames> {
        if let Ok(d) = frames.cast::<PyDetections>() {
            let d = d.get();
            self.check_cameras(&d.cameras)?;
            return Ok(Frames::Shared(d.frames.clone()));
        }
        let skeleton = skeleton.map(parse_skeleton).transpose()?;
        let mut out = Vec::new();
        for (i, item) in frames.try_iter()?.enumerate() {
            let item = item?;
            if let Ok(f) = item.cast::<PyFrame>() {
                let f = f.get();
                self.check_cameras(&f.cameras)?;
                out.push(f.frame.clone());
            } else if let Ok(views) = item.cast::<PyDict>() {
                out.push(self.frame_of(i as u64, views_from_dict(views, skeleton)?)?);
            } else {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "frames: each item is a Frame or a dict of camera name -> keypoints, not {}",
                    item.get_type().name()?
                )));
            }
        }
        Ok(Frames::Owned(out))
    }

    /// A core frame from views by camera name.
    fn frame_of(&self, number: u64, views: Vec<(String, Vec<Pose2d>)>) -> PyResult<Frame> {
        let (names, poses): (Vec<String>, Vec<Vec<Pose2d>>) = views.into_iter().unzip();
        self.inner
            .frame(number, names.iter().map(String::as_str).zip(poses))
            .map_err(pipeline_error)
    }

    fn check_cameras(&self, cameras: &[String]) -> PyResult<()> {
        if cameras == self.cameras.as_slice() {
            return Ok(());
        }
        Err(value_error(format!(
            "the frames were read for a rig of cameras [{}], but this pipeline's rig has [{}]",
            cameras.join(", "),
            self.cameras.join(", ")
        )))
    }

    /// One frame's 3D poses as the binding returns them (COCO-17).
    pub(crate) fn result(&self, frame: sweeppose_core::pose::Frame3d) -> PyFrame3d {
        PyFrame3d { frame, skeleton: Skeleton::Coco17, tracked: self.tracked() }
    }

    fn tracked(&self) -> bool {
        self.inner.tracking().is_some()
    }

    /// The core's pipeline.
    pub(crate) fn core(&self) -> &Pipeline {
        &self.inner
    }

    /// The `views` argument of `estimate` and `Stream.push` as a core frame,
    /// and whether it carries its own number (a `Frame`); a dict's frame is
    /// numbered `number` (which its errors name).
    pub(crate) fn one_frame(
        &self,
        views: &Bound<'_, PyAny>,
        skeleton: Option<&str>,
        number: u64,
    ) -> PyResult<(Frame, bool)> {
        if let Ok(f) = views.cast::<PyFrame>() {
            let f = f.get();
            self.check_cameras(&f.cameras)?;
            return Ok((f.frame.clone(), true));
        }
        let Ok(views) = views.cast::<PyDict>() else {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "views: a dict of camera name -> keypoints (N, K, 3), or a Frame; not {}",
                views.get_type().name()?
            )));
        };
        let skeleton = skeleton.map(parse_skeleton).transpose()?;
        Ok((self.frame_of(number, views_from_dict(views, skeleton)?)?, false))
    }
}

#[pymethods]
impl PyPipeline {
    #[new]
    #[pyo3(signature = (rig, model = ModelArg::Default, *, options = None, **kwargs))]
    #[pyo3(text_signature = "(rig, model='generic', *, options=None, **kwargs)")]
    fn new(
        py: Python<'_>,
        rig: Bound<'_, PyRig>,
        model: ModelArg,
        options: Option<Bound<'_, PyOptions>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyPipeline> {
        let options = options_of(&model, options.as_ref(), kwargs)?;
        let asked = kwargs.and_then(|k| k.get_item("output_skeleton").ok().flatten()).is_some();
        let core_rig = rig.get().rig.clone();
        let inner = py
            .detach(|| guard(|| options.pipeline(core_rig)))
            .map_err(|f| f.into_py(options_error))?;
        let cameras = Arc::new(rig.get().names());
        Ok(PyPipeline {
            inner,
            output_skeleton: asked.then_some(options.output_skeleton),
            options,
            rig: rig.unbind(),
            cameras,
        })
    }

    /// Estimates one frame (untracked: tracking needs the frames before; see
    /// `run`).
    ///
    /// Args:
    ///     views: camera name -> keypoints, a float32 or float64 numpy array
    ///         (N, K, 3): N people, K joints of `skeleton`, (x, y, confidence)
    ///         in pixels of the original image. Confidence 0 marks a missing
    ///         joint. Cameras left out see nobody. Or a `Frame` of
    ///         `read_detections` for this rig.
    ///     skeleton: the detector's joint set ("coco17", "coco18", "body25",
    ///         "body25b", "halpe26"); default: the one K implies (never 25).
    ///     frame: the frame number the result carries (default: the
    ///         `Frame`'s, else 0).
    ///
    /// Returns:
    ///     Frame3d: `.poses` (P, 17, 4) float64 (x, y, z world mm,
    ///     confidence; COCO-17), `.scores`, `.track_ids`.
    ///
    /// Raises:
    ///     sweeppose.Error: a wrong shape or dtype, a NaN or infinite value,
    ///         an unknown camera or skeleton.
    #[pyo3(signature = (views, *, skeleton = None, frame = None))]
    fn estimate(
        &self,
        py: Python<'_>,
        views: &Bound<'_, PyAny>,
        skeleton: Option<&str>,
        frame: Option<u64>,
    ) -> PyResult<PyFrame3d> {
        let (mut input, _) = self.one_frame(views, skeleton, frame.unwrap_or(0))?;
        if let Some(n) = frame {
            input.number = n;
        }
        let out = py
            .detach(|| guard(|| self.inner.estimate(&input)))
            .map_err(|f| f.into_py(pipeline_error))?;
        Ok(self.result(out))
    }

    /// Estimates every frame, in parallel on all cores with the GIL
    /// released, then tracks them in order and smooths each track over the
    /// run (by default; `track=False` leaves each frame on its own).
    ///
    /// Args:
    ///     frames: `Detections` (from `read_detections`), or a sequence of
    ///         `Frame`s or of dicts as `estimate` takes them (numbered by
    ///         position).
    ///     skeleton: the joint set of the dicts' keypoints (as `estimate`).
    ///     output_skeleton: "coco17" (the method's 17 joints; the default
    ///         unless the pipeline was given `output_skeleton`) or "input":
    ///         `Detections` in their own joint set (BODY_25B's neck, head,
    ///         heels and toes triangulated from the views that support each
    ///         person, as `sweeppose infer` does by default).
    ///
    /// Returns:
    ///     list[Frame3d]: one per frame, in order.
    ///
    /// Raises:
    ///     sweeppose.Error: as `estimate`, frames read for another rig, or
    ///         `output_skeleton="input"` for frames that are not `Detections`.
    #[pyo3(signature = (frames, *, skeleton = None, output_skeleton = None))]
    fn run(
        &self,
        py: Python<'_>,
        frames: &Bound<'_, PyAny>,
        skeleton: Option<&str>,
        output_skeleton: Option<&str>,
    ) -> PyResult<Vec<PyFrame3d>> {
        let joint_set = match output_skeleton {
            Some(name) => name.parse::<OutputSkeleton>().map_err(value_error)?,
            None => self.output_skeleton.unwrap_or(OutputSkeleton::Coco17),
        };
        let source = match joint_set {
            OutputSkeleton::Coco17 => None,
            OutputSkeleton::Input => {
                let Ok(det) = frames.cast::<PyDetections>() else {
                    return Err(value_error(
                        "output_skeleton=\"input\" needs the Detections of read_detections \
                         (they keep the detector's own joints)",
                    ));
                };
                let det = det.get();
                (det.source_skeleton != Skeleton::Coco17)
                    .then(|| (det.source_skeleton, det.source_frames.clone()))
            }
        };
        let frames = self.frames(frames, skeleton)?;
        let inner = &self.inner;
        let (out, joint_set) = py
            .detach(|| {
                guard(|| {
                    let frames = frames.as_slice();
                    match &source {
                        None => Ok((inner.run(frames)?, Skeleton::Coco17)),
                        Some((sk, src)) => inner.run_source(frames, *sk, src, &|| {}),
                    }
                })
            })
            .map_err(|f| f.into_py(pipeline_error))?;
        Ok(out
            .into_iter()
            .map(|frame| PyFrame3d { frame, skeleton: joint_set, tracked: self.tracked() })
            .collect())
    }

    /// A live stream through this pipeline: push frames one at a time, as a
    /// camera delivers them, and get each frame's poses at once, tracked
    /// over the pushes when the pipeline tracks (the default; smoothed
    /// with `smooth=True`).
    ///
    /// Pushing the frames of a sequence one by one gives what `run` gives
    /// for the whole sequence. Each call makes a new stream with no tracks;
    /// the pipeline can serve many streams at once.
    ///
    /// A frame's work is bounded, as `sweeppose stream`'s is: at most
    /// `max_poses_per_view` poses of a view go in (the most confident), and
    /// with `max_latency_ms` a frame the model would not finish within the
    /// budget runs on the model's fast variant, then with fewer poses.
    /// `Stream.dropped` says what the last frame left out.
    ///
    /// Args:
    ///     max_latency_ms: the budget per frame, ms (default: none).
    ///     max_poses_per_view: default 100 (`sweeppose stream`'s).
    ///
    /// Returns:
    ///     Stream: `push(views, *, skeleton, frame)` per frame.
    ///
    /// Raises:
    ///     sweeppose.Error: the pipeline was asked to smooth offline
    ///         (`smooth_offline=True`), which needs the whole run: use
    ///         `smooth=True` for a stream. (By default a stream leaves the
    ///         offline smoothing of `run` out.) A budget that is not a
    ///         positive number.
    #[pyo3(signature = (*, max_latency_ms = None, max_poses_per_view = None))]
    fn stream(
        slf: &Bound<'_, Self>,
        max_latency_ms: Option<f64>,
        max_poses_per_view: Option<usize>,
    ) -> PyResult<PyStream> {
        use sweeppose_core::budget::FrameBudget;
        let this = slf.get();
        this.options.check_stream().map_err(options_error)?;
        if let Some(ms) = max_latency_ms
            && !(ms > 0.0 && ms.is_finite())
        {
            return Err(value_error(format!("max_latency_ms = {ms}: must be a positive number")));
        }
        if max_poses_per_view == Some(0) {
            return Err(value_error("max_poses_per_view = 0: must be at least 1".to_string()));
        }
        let budget = FrameBudget {
            max_poses_per_view: max_poses_per_view
                .unwrap_or(FrameBudget::default().max_poses_per_view),
            max_latency_ms,
        };
        // The fast variant to fall back on, as the command line's stream has.
        let fallback = max_latency_ms.and(this.options.fast_fallback());
        let fast = match fallback.map(|o| o.pipeline(this.inner.rig().clone())) {
            Some(Ok(p)) => Some(std::sync::Arc::new(p)),
            Some(Err(e)) => {
                let py = slf.py();
                let warning = py.get_type::<pyo3::exceptions::PyUserWarning>();
                let text = format!(
                    "max_latency_ms: no fast model to fall back on ({e}); frames over the budget leave poses out"
                );
                PyErr::warn(py, &warning, &std::ffi::CString::new(text)?, 1)?;
                None
            }
            None => None,
        };
        Ok(PyStream::new(slf, budget, fast))
    }

    /// The rig this pipeline runs on.
    #[getter]
    fn rig(&self, py: Python<'_>) -> Py<PyRig> {
        self.rig.clone_ref(py)
    }

    /// The rig's camera names, in rig order.
    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.cameras.as_ref().clone()
    }

    /// "sweep" (a model), "learning-free" or "triangulation": as `method=`
    /// takes it.
    #[getter]
    fn method(&self) -> &'static str {
        self.options.method.name()
    }

    /// The model: a shipped model's name or the file's path (the fast
    /// variant's with `fast=True`); None without one.
    #[getter]
    fn model(&self) -> Option<String> {
        self.options.model_path().ok().flatten().map(|p| p.display().to_string())
    }

    /// The options the pipeline was made with, every one (as
    /// `Options().to_dict()` lists them).
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.options)
    }

    /// The inference engine's kernel in use.
    #[getter]
    fn kernel(&self) -> &'static str {
        self.inner.kernel().name()
    }

    /// Whether `run` tracks people over frames.
    #[getter]
    fn tracking(&self) -> bool {
        self.tracked()
    }

    /// The sweep's settings as a dict (None for the triangulation baseline):
    /// depth_planes, relative_planes, pose_sigma, joint_sigma,
    /// depth_range (None: derived), fusion_threshold, min_views, refine.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(c) = self.inner.config() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("depth_planes", c.depth_planes)?;
        d.set_item("relative_planes", c.relative_planes)?;
        d.set_item("pose_sigma", c.pose_sigma)?;
        d.set_item("joint_sigma", c.joint_sigma)?;
        d.set_item("depth_range", c.depth_range_mm.map(|[a, b]| (a, b)))?;
        d.set_item("fusion_threshold", c.fusion.threshold_mm)?;
        d.set_item("min_views", c.fusion.min_views)?;
        d.set_item("refine", c.fusion.refine)?;
        Ok(Some(d))
    }

    fn __repr__(&self) -> String {
        format!(
            "Pipeline({} cameras, method={:?}, model={}, kernel={:?}{})",
            self.cameras.len(),
            self.method(),
            self.model().map_or("None".to_string(), |m| format!("{m:?}")),
            self.inner.kernel().name(),
            if self.tracked() { ", track=True" } else { "" }
        )
    }
}
