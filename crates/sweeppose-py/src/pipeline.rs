//! `sweeppose.Pipeline`: the core's `Pipeline`, built from keyword options
//! as `sweeppose infer` builds it from its flags.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sweeppose_core::config::{ScoreFunction, SweepConfig};
use sweeppose_core::nets::{Kernel, Model};
use sweeppose_core::pipeline::Pipeline;
use sweeppose_core::pose::{Frame, Pose2d};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::track::{OneEuroConfig, TrackerConfig};
use sweeppose_core::{FullSkeletonConfig, OfflineSmoothing};

use crate::convert::{parse_skeleton, views_from_dict};
use crate::errors::{guard, model_error, pipeline_error, value_error};
use crate::frames::{PyDetections, PyFrame, PyFrame3d};
use crate::rig::PyRig;
use crate::stream::PyStream;

use sweeppose_core::nets::SHIPPED_MODELS;

/// The `model=` argument: left out (the generic model), None (learning-free),
/// a shipped model's name, or a path to a model file.
pub enum ModelArg {
    Default,
    LearningFree,
    Shipped(&'static str),
    Path(PathBuf),
}

impl<'a, 'py> FromPyObject<'a, 'py> for ModelArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_none() {
            return Ok(ModelArg::LearningFree);
        }
        if let Ok(s) = obj.cast::<PyString>() {
            let s = s.to_cow()?;
            if let Some((name, _)) = SHIPPED_MODELS.iter().find(|(n, _)| *n == s.as_ref()) {
                return Ok(ModelArg::Shipped(name));
            }
            return Ok(ModelArg::Path(PathBuf::from(s.as_ref())));
        }
        let path: PathBuf = obj.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "model: a shipped model's name (\"generic\", \"shelf\", \"campus\"), a path to a \
                 model file, or None (learning-free)",
            )
        })?;
        Ok(ModelArg::Path(path))
    }
}

/// `model`'s fast variant (`fast=True`, as the command line's `--fast`): a
/// shipped name's `-fast` model, or the `<stem>-fast.safetensors` beside a file.
fn fast_model(model: ModelArg, triangulation: bool) -> PyResult<ModelArg> {
    use sweeppose_core::nets::shipped::{FastVariant, fast_variant_of};
    let given = match model {
        _ if triangulation => {
            return Err(value_error("fast=True is for the sweep's networks, not triangulation"));
        }
        ModelArg::LearningFree => {
            return Err(value_error(
                "fast=True needs a model (it swaps in the model's fast variant)",
            ));
        }
        ModelArg::Default => PathBuf::from("generic"),
        ModelArg::Shipped(n) => PathBuf::from(n),
        ModelArg::Path(p) => p,
    };
    match fast_variant_of(&given) {
        Some(FastVariant::File(path)) => Ok(ModelArg::Path(path)),
        Some(FastVariant::Shipped(name)) => Ok(ModelArg::Shipped(name)),
        None => Err(value_error(format!(
            "fast=True: {} has no fast variant; give the fast model as model=",
            given.display()
        ))),
    }
}

/// A shipped model by name.
pub fn shipped_model(name: &str) -> PyResult<Model> {
    match sweeppose_core::nets::shipped_model(name) {
        Some(model) => model.map_err(model_error),
        None => Err(value_error(format!(
            "no shipped model '{name}' (shipped: {})",
            sweeppose_core::nets::shipped::shipped_names().join(", ")
        ))),
    }
}

/// A model file (a training checkpoint needs the CLI's `train` feature).
fn model_file(path: &Path) -> PyResult<Model> {
    if path.extension().is_some_and(|e| e == "ckpt") {
        return Err(value_error(format!(
            "{}: training checkpoints (.ckpt) are read by the command line built with the train \
             feature; export a model file (.safetensors) to use it here",
            path.display()
        )));
    }
    Model::load(path).map_err(|e| {
        let missing = matches!(&e, sweeppose_core::nets::ModelError::Io { source, .. }
            if source.kind() == std::io::ErrorKind::NotFound);
        if missing && path.components().count() == 1 && path.extension().is_none() {
            // A bare word that is no file: most likely a misspelt shipped name.
            pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                "{}: no such model file, and not a shipped model (generic, shelf, campus)",
                path.display()
            ))
        } else {
            model_error(e)
        }
    })
}

/// The engine's kernel: `name` if given, else `SWEEPPOSE_KERNEL` if set (as
/// the command line reads it), else the fastest this CPU has.
fn kernel(name: Option<&str>) -> PyResult<Kernel> {
    let (name, from) = match name {
        Some(n) => (n.to_string(), "kernel"),
        None => match std::env::var("SWEEPPOSE_KERNEL") {
            Ok(n) => (n.trim().to_string(), "SWEEPPOSE_KERNEL"),
            Err(_) => return Ok(Kernel::best()),
        },
    };
    let kernel = Kernel::from_name(&name).ok_or_else(|| {
        value_error(format!(
            "{from}={name:?}: unknown kernel (kernels: {})",
            Kernel::ALL.map(|k| k.name()).join(", ")
        ))
    })?;
    if !kernel.is_available() {
        return Err(value_error(format!(
            "{from}={name:?}: this CPU lacks the features it needs (available: {})",
            Kernel::available().iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
        )));
    }
    Ok(kernel)
}

fn score_function(name: &str) -> PyResult<ScoreFunction> {
    match name {
        "release-gaussian" => Ok(ScoreFunction::ReleaseGaussian),
        "paper-gaussian" => Ok(ScoreFunction::PaperGaussian),
        "laplacian" => Ok(ScoreFunction::Laplacian),
        _ => Err(value_error(format!(
            "unknown score function '{name}' (release-gaussian, paper-gaussian, laplacian)"
        ))),
    }
}

fn positive(what: &str, v: f64) -> PyResult<f64> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(value_error(format!("{what}={v}: must be a positive number")))
    }
}

fn planes(what: &str, v: usize) -> PyResult<usize> {
    if (2..=1024).contains(&v) {
        Ok(v)
    } else {
        Err(value_error(format!("{what}={v}: must be in 2..=1024")))
    }
}

/// Frames as `run` takes them: shared with a `Detections`, or made here.
enum Frames {
    Shared(Arc<Vec<Frame>>),
    Owned(Vec<Frame>),
}

impl Frames {
    fn as_slice(&self) -> &[Frame] {
        match self {
            Frames::Shared(f) => f,
            Frames::Owned(f) => f,
        }
    }
}

/// The method set up for one rig: lifts frames of 2D detections (a dict of
/// numpy arrays per camera) to fused 3D poses in world millimetres.
///
/// Args:
///     rig: the `Rig`.
///     model: "generic" (default: serves any rig), "shelf" or "campus" (the
///         shipped models), a path to a model file (.safetensors), or None
///         for the learning-free mode (depths read off the score volumes).
///     method: "sweep" (default: the plane sweep) or "triangulation" (the
///         baseline: cross-view matching and triangulation; no model).
///     refine: after fusion, re-triangulate each joint from the detections
///         that support the pose; None: the model's setting (on for the
///         shipped models).
///     track: give each person a stable track id over frames (`run`).
///     smooth: One-Euro smoothing of each track's joints (needs track).
///     smooth_offline: zero-lag smoothing of each track over the whole run
///         (a Rauch-Tung-Striebel smoother; needs track; `run` only, a
///         stream cannot look ahead).
///     limb_lengths: with smooth_offline, hold each track's thigh, shin,
///         upper-arm and forearm lengths at their median.
///     fusion_threshold: fusion distance threshold, mean per-joint mm.
///     depth_range: person depth range (lo, hi) in mm (default: derived
///         per camera from the rig).
///     min_views: keep people seen by at least this many target cameras.
///     joint_views: run the joint stage (JointNet) on at most this many
///         target views per person, the best by 2D confidence: less work
///         per frame, less accurate (docs/performance.md).
///     kernel: the inference engine's kernel ("portable", "avx2",
///         "avx512", "avx512bf16", "avx2int8"; default: SWEEPPOSE_KERNEL
///         if set, else the fastest fp32 kernel of this CPU).
///     depth_planes, relative_planes, score_function, sigmas: the
///         learning-free mode's sweep (a model fixes these).
///     track_max_distance, track_birth, track_max_gap: tracking gate (mm),
///         frames before a track gets an id, frames a track survives unseen.
///     smooth_min_cutoff, smooth_beta, smooth_d_cutoff, fps: One-Euro
///         settings (Hz, s/mm, Hz) and the input's frame rate (Hz).
///     fast: the model's fast variant (`-fast`: narrower networks), as the
///         command line's `--fast`.
///     smooth_accel, smooth_noise: the offline smoother's joint
///         acceleration (mm/s²) and measurement error (mm); None: fitted
///         per joint to the run's tracks.
///
/// The defaults are those of `sweeppose infer --per-frame` (`infer` also
/// tracks and smooths by default: `track=True, smooth_offline=True` here);
/// the same options give the same poses, bit for bit.
///
/// Raises:
///     sweeppose.Error: an unknown option value, options that do not go
///         together, a model that does not fit, or a rig the method cannot
///         run on.
///     OSError: a model file cannot be read.
#[pyclass(name = "Pipeline", module = "sweeppose", frozen)]
pub struct PyPipeline {
    inner: Pipeline,
    rig: Py<PyRig>,
    cameras: Arc<Vec<String>>,
    tracked: bool,
    model: Option<String>,
    method: &'static str,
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
        PyFrame3d { frame, skeleton: Skeleton::Coco17, tracked: self.tracked }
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
    #[pyo3(signature = (rig, model = ModelArg::Default, *, method = "sweep", refine = None, track = false, smooth = false, fusion_threshold = None, depth_range = None, min_views = None, kernel = None, depth_planes = None, relative_planes = None, score_function = None, sigmas = None, track_max_distance = 500.0, track_birth = 2, track_max_gap = 10, smooth_min_cutoff = 1.0, smooth_beta = 0.005, smooth_d_cutoff = 1.0, fps = 30.0, smooth_offline = false, limb_lengths = false, smooth_accel = None, smooth_noise = None, joint_views = None, fast = false))]
    #[pyo3(
        text_signature = "(rig, model='generic', *, method='sweep', refine=None, track=False, smooth=False, fusion_threshold=None, depth_range=None, min_views=None, kernel=None, depth_planes=None, relative_planes=None, score_function=None, sigmas=None, track_max_distance=500.0, track_birth=2, track_max_gap=10, smooth_min_cutoff=1.0, smooth_beta=0.005, smooth_d_cutoff=1.0, fps=30.0, smooth_offline=False, limb_lengths=False, smooth_accel=None, smooth_noise=None, joint_views=None, fast=False)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        rig: Bound<'_, PyRig>,
        model: ModelArg,
        method: &str,
        refine: Option<bool>,
        track: bool,
        smooth: bool,
        fusion_threshold: Option<f64>,
        depth_range: Option<(f64, f64)>,
        min_views: Option<usize>,
        kernel: Option<&str>,
        depth_planes: Option<usize>,
        relative_planes: Option<usize>,
        score_function: Option<&str>,
        sigmas: Option<(f64, f64)>,
        track_max_distance: f64,
        track_birth: u32,
        track_max_gap: u32,
        smooth_min_cutoff: f64,
        smooth_beta: f64,
        smooth_d_cutoff: f64,
        fps: f64,
        smooth_offline: bool,
        limb_lengths: bool,
        smooth_accel: Option<f64>,
        smooth_noise: Option<f64>,
        joint_views: Option<usize>,
        fast: bool,
    ) -> PyResult<PyPipeline> {
        let triangulation = match method {
            "sweep" => false,
            "triangulation" => true,
            _ => {
                return Err(value_error(format!(
                    "method={method:?}: unknown method (\"sweep\" or \"triangulation\")"
                )));
            }
        };
        let shape_flags = depth_planes.is_some()
            || relative_planes.is_some()
            || score_function.is_some()
            || sigmas.is_some();
        let model = if fast { fast_model(model, triangulation)? } else { model };
        let mut builder = Pipeline::builder(rig.get().rig.clone()).kernel(self::kernel(kernel)?);
        let (model_name, method_name) = match (triangulation, &model) {
            (true, ModelArg::Default | ModelArg::LearningFree) => {
                if shape_flags {
                    return Err(value_error(
                        "depth_planes, relative_planes, score_function and sigmas are the sweep's; \
                         method=\"triangulation\" has none",
                    ));
                }
                builder = builder.triangulation(Default::default());
                (None, "triangulation")
            }
            (true, _) => {
                return Err(value_error(
                    "method=\"triangulation\" uses no model: leave model out (or give None)",
                ));
            }
            (false, ModelArg::LearningFree) => {
                let mut config = SweepConfig::default();
                if let Some(d) = depth_planes {
                    config.depth_planes = planes("depth_planes", d)?;
                }
                if let Some(d) = relative_planes {
                    config.relative_planes = planes("relative_planes", d)?;
                }
                if let Some(f) = score_function {
                    config.score_function = self::score_function(f)?;
                }
                if let Some((p, j)) = sigmas {
                    config.pose_sigma = positive("sigmas[0]", p)?;
                    config.joint_sigma = positive("sigmas[1]", j)?;
                }
                builder = builder.learning_free(config);
                (None, "learning-free")
            }
            (false, m) => {
                if shape_flags {
                    return Err(value_error(
                        "depth_planes, relative_planes, score_function and sigmas are fixed by the \
                         model's training; they apply to model=None (learning-free) only",
                    ));
                }
                let (loaded, name) = match m {
                    ModelArg::Shipped(n) => (shipped_model(n)?, n.to_string()),
                    ModelArg::Path(p) => (model_file(p)?, p.display().to_string()),
                    _ => (shipped_model("generic")?, "generic".to_string()),
                };
                builder = builder.model(loaded);
                (Some(name), "sweep")
            }
        };
        if let Some((lo, hi)) = depth_range {
            if !(lo > 0.0 && hi > lo && hi.is_finite()) {
                return Err(value_error(format!("depth_range=({lo}, {hi}): need 0 < lo < hi")));
            }
            builder = builder.depth_range_mm([lo, hi]);
        }
        if let Some(t) = fusion_threshold {
            builder = builder.fusion_threshold_mm(positive("fusion_threshold", t)?);
        }
        if let Some(m) = min_views {
            builder = builder.min_views(m);
        }
        if let Some(on) = refine {
            builder = builder.refine(on);
        }
        if let Some(k) = joint_views {
            if k == 0 {
                return Err(value_error("joint_views: must be at least 1"));
            }
            builder = builder.joint_views(k);
        }
        if smooth && !track {
            return Err(value_error("smooth=True needs track=True"));
        }
        if smooth_offline && !track {
            return Err(value_error("smooth_offline=True needs track=True"));
        }
        if limb_lengths && !smooth_offline {
            return Err(value_error("limb_lengths=True needs smooth_offline=True"));
        }
        if smooth_offline {
            builder = builder.offline_smoothing(OfflineSmoothing {
                rate_hz: positive("fps", fps)?,
                accel_mm_s2: smooth_accel.map(|v| positive("smooth_accel", v)).transpose()?,
                noise_mm: smooth_noise.map(|v| positive("smooth_noise", v)).transpose()?,
                limb_lengths,
            });
        }
        if track {
            if track_birth < 1 {
                return Err(value_error("track_birth: must be at least 1"));
            }
            builder = builder.tracking(TrackerConfig {
                max_distance_mm: positive("track_max_distance", track_max_distance)?,
                birth_frames: track_birth,
                max_gap: track_max_gap,
                smoothing: if smooth {
                    Some(OneEuroConfig {
                        min_cutoff_hz: positive("smooth_min_cutoff", smooth_min_cutoff)?,
                        beta: smooth_beta,
                        d_cutoff_hz: positive("smooth_d_cutoff", smooth_d_cutoff)?,
                        rate_hz: positive("fps", fps)?,
                    })
                } else {
                    None
                },
                ..TrackerConfig::default()
            });
        }
        let inner =
            py.detach(|| guard(|| builder.build())).map_err(|f| f.into_py(pipeline_error))?;
        let cameras = Arc::new(rig.get().names());
        Ok(PyPipeline {
            inner,
            rig: rig.unbind(),
            cameras,
            tracked: track,
            model: model_name,
            method: method_name,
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
    /// released, then tracks them in order (when `track=True`).
    ///
    /// Args:
    ///     frames: `Detections` (from `read_detections`), or a sequence of
    ///         `Frame`s or of dicts as `estimate` takes them (numbered by
    ///         position).
    ///     skeleton: the joint set of the dicts' keypoints (as `estimate`).
    ///     output_skeleton: "coco17" (default: the method's 17 joints) or
    ///         "input": `Detections` in their own joint set (BODY_25B's neck,
    ///         head, heels and toes triangulated from the views that support
    ///         each person, as `sweeppose infer` does by default).
    ///
    /// Returns:
    ///     list[Frame3d]: one per frame, in order.
    ///
    /// Raises:
    ///     sweeppose.Error: as `estimate`, frames read for another rig, or
    ///         `output_skeleton="input"` for frames that are not `Detections`.
    #[pyo3(signature = (frames, *, skeleton = None, output_skeleton = "coco17"))]
    fn run(
        &self,
        py: Python<'_>,
        frames: &Bound<'_, PyAny>,
        skeleton: Option<&str>,
        output_skeleton: &str,
    ) -> PyResult<Vec<PyFrame3d>> {
        let source = match output_skeleton {
            "coco17" => None,
            "input" => {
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
            other => {
                return Err(value_error(format!(
                    "output_skeleton \"{other}\": \"coco17\" or \"input\""
                )));
            }
        };
        let frames = self.frames(frames, skeleton)?;
        let inner = &self.inner;
        let (out, joint_set) = py
            .detach(|| {
                guard(|| {
                    let out = inner.run(frames.as_slice())?;
                    match &source {
                        None => Ok((out, Skeleton::Coco17)),
                        Some((sk, src)) => inner
                            .full_skeleton(*sk, src, out, &FullSkeletonConfig::default())
                            .map(|o| (o, *sk)),
                    }
                })
            })
            .map_err(|f| f.into_py(pipeline_error))?;
        Ok(out
            .into_iter()
            .map(|frame| PyFrame3d { frame, skeleton: joint_set, tracked: self.tracked })
            .collect())
    }

    /// A live stream through this pipeline: push frames one at a time, as a
    /// camera delivers them, and get each frame's poses at once, tracked
    /// over the pushes when the pipeline tracks (`track=True`; smoothed
    /// with `smooth=True`).
    ///
    /// Pushing the frames of a sequence one by one gives what `run` gives
    /// for the whole sequence. Each call makes a new stream with no tracks;
    /// the pipeline can serve many streams at once.
    ///
    /// Returns:
    ///     Stream: `push(views, *, skeleton, frame)` per frame.
    ///
    /// Raises:
    ///     sweeppose.Error: the pipeline smooths offline (`smooth_offline`),
    ///         which needs the whole run: use `smooth=True` for a stream.
    fn stream(slf: &Bound<'_, Self>) -> PyResult<PyStream> {
        if slf.borrow().inner.offline_smoothing().is_some() {
            return Err(value_error(
                "smooth_offline=True looks ahead over the whole run, which a stream cannot; \
                 use smooth=True (One-Euro, causal) for a stream",
            ));
        }
        Ok(PyStream::new(slf))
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

    /// "sweep" (a model), "learning-free" or "triangulation".
    #[getter]
    fn method(&self) -> &'static str {
        self.method
    }

    /// The model: a shipped model's name or the file's path; None without one.
    #[getter]
    fn model(&self) -> Option<String> {
        self.model.clone()
    }

    /// The inference engine's kernel in use.
    #[getter]
    fn kernel(&self) -> &'static str {
        self.inner.kernel().name()
    }

    /// Whether `run` tracks people over frames.
    #[getter]
    fn tracking(&self) -> bool {
        self.tracked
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
            self.method,
            self.model.as_deref().map_or("None".to_string(), |m| format!("{m:?}")),
            self.inner.kernel().name(),
            if self.tracked { ", track=True" } else { "" }
        )
    }
}
