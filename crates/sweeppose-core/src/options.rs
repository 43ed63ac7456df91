//! The method's options, in one place: what every front end (the library's
//! callers, `sweeppose infer` / `stream` / `pose2sim`, Python's `Pipeline`
//! and its Ray batch) asks for, and the one home of their defaults.
//!
//! [`Options`] is what a user says (ripgrep's "low-level arguments"): plain
//! values, serde, every field optional in a file or a dict. [`Options::pipeline`]
//! checks it in one step and turns it into a [`Pipeline`] (the "high-level"
//! form), refusing a combination that would be ignored with an
//! [`OptionsError`] that names the option. The CLI's flags and Python's
//! keyword arguments only map onto these fields; a front end never writes a
//! default of its own.
//!
//! The defaults are the most accurate setting measured (docs/results.md,
//! "Defaults"): the shipped generic model, fusion and refinement as the model
//! file says, and for a whole recording ([`Pipeline::run`]) people tracked and
//! each track smoothed over the run. One frame ([`Pipeline::estimate`]) and a
//! live stream ([`Pipeline::stream`]) get the causal stages only: a stream
//! cannot look ahead.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::{ScoreFunction, SweepConfig};
use crate::names::named_choices;
use crate::nets::shipped::{FastVariant, fast_variant_of, shipped_model, shipped_names};
use crate::nets::{Kernel, Model, ModelError};
use crate::pipeline::{Pipeline, PipelineError};
use crate::rig::Rig;
use crate::temporal::OfflineSmoothing;
use crate::track::{OneEuroConfig, TrackerConfig};
use crate::triangulate::TriangulationConfig;

/// The environment variable that picks the engine's kernel where
/// [`Options::kernel`] is not given: read here and nowhere else.
pub const KERNEL_ENV: &str = "SWEEPPOSE_KERNEL";

/// Where the 3D poses come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The plane sweep with a trained model's networks (the paper).
    #[default]
    Sweep,
    /// The plane sweep without networks: depths at the argmax of the score
    /// volumes.
    LearningFree,
    /// The baseline: greedy cross-view matching and triangulation, no sweep.
    Triangulation,
}

named_choices!(Method, "method", {
    Sweep => "sweep",
    LearningFree => "learning-free",
    Triangulation => "triangulation",
});

/// The joint set written where a run's poses are written to a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputSkeleton {
    /// The detections' own joint set: the method's COCO-17 joints with the
    /// detector's others (BODY_25B's feet, neck, head) triangulated beside
    /// them ([`crate::full_skeleton`]).
    #[default]
    Input,
    /// COCO-17, the joint set the method works in.
    Coco17,
}

named_choices!(OutputSkeleton, "output skeleton", { Input => "input", Coco17 => "coco17" });

/// What a user asks of the method; see the module doc. Field names are the
/// Python keyword arguments' and (with `-` for `_`) the command line's flags.
/// Lengths are world millimetres, times seconds, rates Hz.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Options {
    /// Where the 3D poses come from.
    pub method: Method,
    /// The sweep's model: a model file (`.safetensors`), a shipped model's
    /// name where no file has that name (generic, shelf, campus), or a
    /// training checkpoint (`.ckpt`, where a checkpoint reader is given:
    /// [`Options::pipeline_with`]). `None`: the shipped generic model, which
    /// serves any rig. The sweep only.
    pub model: Option<PathBuf>,
    /// The model's fast variant (beyond the paper): `<name>-fast`, narrower
    /// networks with 32 joint planes (docs/performance.md), shipped or beside
    /// the model's file. The sweep only.
    pub fast: bool,
    /// Learning-free only (a model fixes it): person depth planes D, 2..=1024
    /// (`None`: [`SweepConfig::default`]'s).
    pub depth_planes: Option<usize>,
    /// Learning-free only: joint-level planes D_rel, 2..=1024.
    pub relative_planes: Option<usize>,
    /// Learning-free only: how a reprojection distance becomes a score.
    pub score_function: Option<ScoreFunction>,
    /// Learning-free only: the person and joint sigmas, pixels.
    pub sigmas: Option<[f64; 2]>,
    /// Person depth range `[lo, hi]`, mm (`None`: derived per camera from
    /// the rig). The sweep and learning-free.
    pub depth_range: Option<[f64; 2]>,
    /// Fusion's single-linkage cut, mean per-joint mm (`None`: the model's).
    pub fusion_threshold: Option<f64>,
    /// Keep people seen by at least this many target cameras (`None`: the
    /// model's; 1 keeps all).
    pub min_views: Option<usize>,
    /// After fusion, re-triangulate each joint from the detections that
    /// support the pose (beyond the paper; `None`: the model's setting, on
    /// for every shipped model).
    pub refine: Option<bool>,
    /// Run the joint stage (JointNet) on at most this many target views per
    /// person, the best by 2D confidence: less work per frame (beyond the
    /// paper; `None`: every view).
    pub joint_views: Option<usize>,
    /// The inference engine's kernel (portable, avx2, avx512, avx512bf16,
    /// avx2int8). `None`: `SWEEPPOSE_KERNEL` where set, else the fastest fp32
    /// kernel this CPU has ([`Kernel::best`]).
    #[serde(with = "kernel_name")]
    pub kernel: Option<Kernel>,
    /// Give each person a stable track id over frames (whole runs and
    /// streams; one frame alone has nothing to track against).
    pub track: bool,
    /// Tracking gate: largest mean per-joint distance for a match, mm.
    pub track_max_distance: f64,
    /// Matched frames in a row before a track gets an id (>= 1).
    pub track_birth: u32,
    /// Missed frames a track survives and can be re-identified after.
    pub track_max_gap: u32,
    /// One-Euro smoothing of each track's joints (causal; needs `track`).
    pub smooth: bool,
    /// One-Euro cutoff at rest, Hz.
    pub smooth_min_cutoff: f64,
    /// One-Euro speed coefficient, s/mm.
    pub smooth_beta: f64,
    /// One-Euro cutoff of the speed estimate, Hz.
    pub smooth_d_cutoff: f64,
    /// Zero-lag smoothing of each track over the whole run (a
    /// Rauch-Tung-Striebel smoother, [`crate::temporal`]). `None`: on for a
    /// whole run where people are tracked, off for a stream (which cannot
    /// look ahead); `Some(true)` with a stream, or without `track`, is an
    /// error.
    pub smooth_offline: Option<bool>,
    /// The offline smoother's joint acceleration, mm/s² (`None`: fitted per
    /// joint to the run's tracks, and to each long track on its own).
    pub smooth_accel: Option<f64>,
    /// The offline smoother's measurement error of a joint, mm (`None`:
    /// fitted per joint to the run's tracks).
    pub smooth_noise: Option<f64>,
    /// With offline smoothing: hold each track's thigh, shin, upper-arm and
    /// forearm lengths at their median.
    pub limb_lengths: bool,
    /// Frame rate of the input, Hz: the smoothers' time step, a TRC's rate.
    pub fps: f64,
    /// The joint set written to files ([`Pipeline::run_source`]).
    pub output_skeleton: OutputSkeleton,
}

impl Default for Options {
    fn default() -> Self {
        let tracker = TrackerConfig::default();
        let one_euro = OneEuroConfig::default();
        Options {
            method: Method::Sweep,
            model: None,
            fast: false,
            depth_planes: None,
            relative_planes: None,
            score_function: None,
            sigmas: None,
            depth_range: None,
            fusion_threshold: None,
            min_views: None,
            refine: None,
            joint_views: None,
            kernel: None,
            // Tracked and smoothed: measured better than each frame on its
            // own on every real set with a ground truth (docs/results.md,
            // "Defaults").
            track: true,
            track_max_distance: tracker.max_distance_mm,
            track_birth: tracker.birth_frames,
            track_max_gap: tracker.max_gap,
            smooth: false,
            smooth_min_cutoff: one_euro.min_cutoff_hz,
            smooth_beta: one_euro.beta,
            smooth_d_cutoff: one_euro.d_cutoff_hz,
            smooth_offline: None,
            smooth_accel: None,
            smooth_noise: None,
            limb_lengths: false,
            fps: one_euro.rate_hz,
            output_skeleton: OutputSkeleton::Input,
        }
    }
}

/// Why options cannot become a pipeline. Each names the option (as a field
/// of [`Options`], which is also the Python keyword and, with `-` for `_`,
/// the command line's flag).
#[derive(Debug, thiserror::Error)]
pub enum OptionsError {
    #[error("{option}: the {method} method does not use it{hint}")]
    NotUsed { option: &'static str, method: Method, hint: &'static str },
    #[error(
        "{option}: fixed by the model's training (its networks read volumes of one shape); it applies to the learning-free method only"
    )]
    FixedByModel { option: &'static str },
    #[error("{option}: needs {needs}")]
    Needs { option: &'static str, needs: &'static str },
    #[error("{option} = {value}: {why}")]
    Invalid { option: &'static str, value: String, why: &'static str },
    #[error(
        "{option}: looks ahead over the whole run, which a stream cannot; use smooth (One-Euro, causal)"
    )]
    OfflineInStream { option: &'static str },
    #[error(
        "fast: {} has no fast variant (no <name>-fast.safetensors beside it, and no shipped one); give the fast model as the model",
        model.display()
    )]
    NoFastVariant { model: PathBuf },
    #[error("{}: a training checkpoint; reading one needs the train feature (cargo build --features train), or export a model file", path.display())]
    Checkpoint { path: PathBuf },
    #[error("{}: no such model file, and not a shipped model ({})", path.display(), shipped_names().join(", "))]
    NoModel { path: PathBuf },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{from}={name}: unknown kernel (kernels: {})", Kernel::ALL.map(|k| k.name()).join(", "))]
    UnknownKernel { from: &'static str, name: String },
    #[error("{from}={name}: this CPU lacks the features it needs (available: {})", Kernel::available().iter().map(|k| k.name()).collect::<Vec<_>>().join(", "))]
    KernelUnavailable { from: &'static str, name: String },
    #[error("{source}")]
    Other { source: Box<dyn std::error::Error + Send + Sync> },
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

impl OptionsError {
    /// The option the error is about, where it is about one (every message
    /// then begins with its name, so that a front end can name it its way).
    pub fn option(&self) -> Option<&'static str> {
        match self {
            OptionsError::NotUsed { option, .. }
            | OptionsError::FixedByModel { option }
            | OptionsError::Needs { option, .. }
            | OptionsError::Invalid { option, .. }
            | OptionsError::OfflineInStream { option } => Some(option),
            _ => None,
        }
    }
}

/// Reads a training checkpoint (`.ckpt`) as a model: the train crate's, which
/// the core cannot depend on.
pub type CheckpointReader<'a> =
    &'a dyn Fn(&Path) -> Result<Model, Box<dyn std::error::Error + Send + Sync>>;

impl Options {
    /// Every frame on its own: no tracking, no temporal smoothing
    /// (`--per-frame`).
    pub fn per_frame(mut self) -> Self {
        self.track = false;
        self.smooth = false;
        self.smooth_offline = None;
        self
    }

    /// Whether a whole run smooths each track offline.
    pub fn offline_on(&self) -> bool {
        self.track && self.smooth_offline.unwrap_or(true)
    }

    /// Refuses what a stream would ignore: offline smoothing asked for.
    ///
    /// # Errors
    /// [`OptionsError::OfflineInStream`].
    pub fn check_stream(&self) -> Result<(), OptionsError> {
        if self.smooth_offline == Some(true) {
            return Err(OptionsError::OfflineInStream { option: "smooth_offline" });
        }
        if self.limb_lengths {
            return Err(OptionsError::OfflineInStream { option: "limb_lengths" });
        }
        Ok(())
    }

    /// The model the options name, resolved: the fast variant where asked,
    /// a file, a shipped name, a checkpoint through `checkpoint`. `None` for
    /// the methods without one.
    ///
    /// # Errors
    /// As [`Options::pipeline_with`], for the model.
    pub fn load_model(
        &self,
        checkpoint: Option<CheckpointReader<'_>>,
    ) -> Result<Option<Model>, OptionsError> {
        let Some(path) = self.model_path()? else {
            return Ok(None);
        };
        if !path.exists()
            && let Some(model) = path.to_str().and_then(shipped_model)
        {
            return Ok(Some(model?));
        }
        if path.extension().is_some_and(|e| e == "ckpt") {
            let Some(read) = checkpoint else {
                return Err(OptionsError::Checkpoint { path });
            };
            return read(&path).map(Some).map_err(|source| OptionsError::Other { source });
        }
        if !path.exists() && path.components().count() == 1 && path.extension().is_none() {
            // A bare word that is no file: most likely a misspelt shipped name.
            return Err(OptionsError::NoModel { path });
        }
        Ok(Some(Model::load(&path)?))
    }

    /// The model file or shipped name the sweep will load (the fast variant
    /// with `fast`); `None` for learning-free and triangulation.
    ///
    /// # Errors
    /// `fast` for a model with no fast variant.
    pub fn model_path(&self) -> Result<Option<PathBuf>, OptionsError> {
        if self.method != Method::Sweep {
            return Ok(None);
        }
        let given = self.model.clone().unwrap_or_else(|| PathBuf::from("generic"));
        if !self.fast {
            return Ok(Some(given));
        }
        match fast_variant_of(&given) {
            Some(FastVariant::File(path)) => Ok(Some(path)),
            Some(FastVariant::Shipped(name)) => Ok(Some(name.into())),
            None => Err(OptionsError::NoFastVariant { model: given }),
        }
    }

    /// The method's name for tables: the model's path or name, or the method.
    pub fn method_name(&self) -> String {
        match self.model_path() {
            Ok(Some(p)) => p.display().to_string(),
            _ if self.method == Method::Triangulation => "triangulation (baseline)".into(),
            _ => self.method.name().into(),
        }
    }

    /// The engine's kernel: [`Options::kernel`], else `SWEEPPOSE_KERNEL`,
    /// else [`Kernel::best`].
    ///
    /// # Errors
    /// An unknown kernel name in the environment, or a kernel this CPU lacks.
    pub fn resolve_kernel(&self) -> Result<Kernel, OptionsError> {
        let (kernel, from, name) = match self.kernel {
            Some(k) => (k, "kernel", k.name().to_string()),
            None => match std::env::var(KERNEL_ENV) {
                Ok(name) => {
                    let name = name.trim().to_string();
                    let Some(k) = Kernel::from_name(&name) else {
                        return Err(OptionsError::UnknownKernel { from: KERNEL_ENV, name });
                    };
                    (k, KERNEL_ENV, name)
                }
                Err(_) => return Ok(Kernel::best()),
            },
        };
        if !kernel.is_available() {
            return Err(OptionsError::KernelUnavailable { from, name });
        }
        Ok(kernel)
    }

    /// The tracking stage the options ask for (`None` without `track`).
    pub fn tracker(&self) -> Option<TrackerConfig> {
        self.track.then(|| TrackerConfig {
            max_distance_mm: self.track_max_distance,
            birth_frames: self.track_birth,
            max_gap: self.track_max_gap,
            smoothing: self.smooth.then_some(OneEuroConfig {
                min_cutoff_hz: self.smooth_min_cutoff,
                beta: self.smooth_beta,
                d_cutoff_hz: self.smooth_d_cutoff,
                rate_hz: self.fps,
            }),
            ..TrackerConfig::default()
        })
    }

    /// The offline smoothing of a whole run (`None` where it is off).
    pub fn offline_smoothing(&self) -> Option<OfflineSmoothing> {
        self.offline_on().then_some(OfflineSmoothing {
            rate_hz: self.fps,
            accel_mm_s2: self.smooth_accel,
            noise_mm: self.smooth_noise,
            limb_lengths: self.limb_lengths,
        })
    }

    /// Checks every option and every combination, without loading anything.
    ///
    /// # Errors
    /// The first option out of its range, or given where it would be ignored.
    pub fn check(&self) -> Result<(), OptionsError> {
        let not_used =
            |option, hint| Err(OptionsError::NotUsed { option, method: self.method, hint });
        let shape: [(&'static str, bool); 4] = [
            ("depth_planes", self.depth_planes.is_some()),
            ("relative_planes", self.relative_planes.is_some()),
            ("score_function", self.score_function.is_some()),
            ("sigmas", self.sigmas.is_some()),
        ];
        match self.method {
            Method::Sweep => {
                if let Some((option, _)) = shape.iter().find(|(_, set)| *set) {
                    return Err(OptionsError::FixedByModel { option });
                }
            }
            Method::LearningFree => {
                if self.model.is_some() {
                    return not_used("model", "");
                }
                if self.fast {
                    return not_used("fast", " (it swaps in a model's fast variant)");
                }
            }
            Method::Triangulation => {
                let sweep_only: [(&'static str, bool); 8] = [
                    ("model", self.model.is_some()),
                    ("fast", self.fast),
                    ("depth_range", self.depth_range.is_some()),
                    ("fusion_threshold", self.fusion_threshold.is_some()),
                    ("min_views", self.min_views.is_some()),
                    ("refine", self.refine.is_some()),
                    ("joint_views", self.joint_views.is_some()),
                    ("kernel", self.kernel.is_some()),
                ];
                if let Some((option, _)) = shape.iter().chain(&sweep_only).find(|(_, set)| *set) {
                    return not_used(option, " (it matches and triangulates; no sweep, no fusion)");
                }
            }
        }
        let positive = |option, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(OptionsError::Invalid {
                    option,
                    value: v.to_string(),
                    why: "must be a positive number",
                })
            }
        };
        let planes = |option, v: Option<usize>| match v {
            Some(d) if !(2..=1024).contains(&d) => Err(OptionsError::Invalid {
                option,
                value: d.to_string(),
                why: "must be in 2..=1024",
            }),
            _ => Ok(()),
        };
        planes("depth_planes", self.depth_planes)?;
        planes("relative_planes", self.relative_planes)?;
        if let Some([p, j]) = self.sigmas {
            positive("sigmas", p)?;
            positive("sigmas", j)?;
        }
        if let Some([lo, hi]) = self.depth_range
            && !(lo > 0.0 && hi > lo && hi.is_finite())
        {
            return Err(OptionsError::Invalid {
                option: "depth_range",
                value: format!("[{lo}, {hi}]"),
                why: "need 0 < lo < hi",
            });
        }
        if let Some(t) = self.fusion_threshold {
            positive("fusion_threshold", t)?;
        }
        if self.min_views == Some(0) {
            return Err(OptionsError::Invalid {
                option: "min_views",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        if let Some(k) = self.joint_views
            && !(1..=64).contains(&k)
        {
            return Err(OptionsError::Invalid {
                option: "joint_views",
                value: k.to_string(),
                why: "must be in 1..=64",
            });
        }
        positive("fps", self.fps)?;
        positive("track_max_distance", self.track_max_distance)?;
        if self.track_birth < 1 {
            return Err(OptionsError::Invalid {
                option: "track_birth",
                value: "0".into(),
                why: "must be at least 1",
            });
        }
        positive("smooth_min_cutoff", self.smooth_min_cutoff)?;
        positive("smooth_d_cutoff", self.smooth_d_cutoff)?;
        if !self.smooth_beta.is_finite() {
            return Err(OptionsError::Invalid {
                option: "smooth_beta",
                value: self.smooth_beta.to_string(),
                why: "must be a finite number",
            });
        }
        if let Some(a) = self.smooth_accel {
            positive("smooth_accel", a)?;
        }
        if let Some(n) = self.smooth_noise {
            positive("smooth_noise", n)?;
        }
        if !self.track {
            if self.smooth {
                return Err(OptionsError::Needs {
                    option: "smooth",
                    needs: "track (it smooths tracks)",
                });
            }
            if self.smooth_offline == Some(true) {
                return Err(OptionsError::Needs {
                    option: "smooth_offline",
                    needs: "track (it smooths tracks)",
                });
            }
        }
        if !self.offline_on() {
            let offline_only: [(&'static str, bool); 3] = [
                ("limb_lengths", self.limb_lengths),
                ("smooth_accel", self.smooth_accel.is_some()),
                ("smooth_noise", self.smooth_noise.is_some()),
            ];
            if let Some((option, _)) = offline_only.iter().find(|(_, set)| *set) {
                return Err(OptionsError::Needs {
                    option,
                    needs: "offline smoothing (track, and smooth_offline not off)",
                });
            }
        }
        Ok(())
    }

    /// The pipeline these options ask for on `rig`; `.ckpt` models are
    /// refused (see [`Options::pipeline_with`]).
    ///
    /// # Errors
    /// As [`Options::check`]; a model that cannot be read; a kernel this
    /// CPU lacks; a rig the method cannot run on ([`PipelineError`]).
    pub fn pipeline(&self, rig: impl Into<std::sync::Arc<Rig>>) -> Result<Pipeline, OptionsError> {
        self.pipeline_with(rig, None)
    }

    /// [`Options::pipeline`], reading training checkpoints with `checkpoint`.
    ///
    /// # Errors
    /// As [`Options::pipeline`].
    pub fn pipeline_with(
        &self,
        rig: impl Into<std::sync::Arc<Rig>>,
        checkpoint: Option<CheckpointReader<'_>>,
    ) -> Result<Pipeline, OptionsError> {
        self.check()?;
        let mut builder = Pipeline::builder(rig).kernel(self.resolve_kernel()?);
        builder = match self.method {
            Method::Sweep => {
                let model = self
                    .load_model(checkpoint)?
                    .ok_or(OptionsError::Needs { option: "method", needs: "a model" })?;
                builder.model(model)
            }
            Method::LearningFree => builder.learning_free(self.learning_free_config()),
            Method::Triangulation => builder.triangulation(TriangulationConfig::default()),
        };
        if let Some(range) = self.depth_range {
            builder = builder.depth_range_mm(range);
        }
        if let Some(t) = self.fusion_threshold {
            builder = builder.fusion_threshold_mm(t);
        }
        if let Some(m) = self.min_views {
            builder = builder.min_views(m);
        }
        if let Some(on) = self.refine {
            builder = builder.refine(on);
        }
        if let Some(k) = self.joint_views {
            builder = builder.joint_views(k);
        }
        if let Some(t) = self.tracker() {
            builder = builder.tracking(t);
        }
        if let Some(o) = self.offline_smoothing() {
            builder = builder.offline_smoothing(o);
        }
        Ok(builder.output_skeleton(self.output_skeleton).options(self.clone()).build()?)
    }

    /// The learning-free sweep: [`SweepConfig::default`] with the shape
    /// options applied.
    fn learning_free_config(&self) -> SweepConfig {
        let mut config = SweepConfig::default();
        if let Some(d) = self.depth_planes {
            config.depth_planes = d;
        }
        if let Some(d) = self.relative_planes {
            config.relative_planes = d;
        }
        if let Some(f) = self.score_function {
            config.score_function = f;
        }
        if let Some([p, j]) = self.sigmas {
            config.pose_sigma = p;
            config.joint_sigma = j;
        }
        config
    }
}

/// `Option<Kernel>` as the kernel's name (`"avx2"`) or null.
mod kernel_name {
    use super::Kernel;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(k: &Option<Kernel>, s: S) -> Result<S::Ok, S::Error> {
        match k {
            Some(k) => s.serialize_some(k.name()),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Kernel>, D::Error> {
        let Some(name) = Option::<String>::deserialize(d)? else {
            return Ok(None);
        };
        Kernel::from_name(&name).map(Some).ok_or_else(|| {
            D::Error::custom(format!(
                "unknown kernel '{name}' (kernels: {})",
                Kernel::ALL.map(|k| k.name()).join(", ")
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::shelf_rig;

    #[test]
    fn the_defaults_round_trip_and_a_partial_file_fills_in_the_rest() {
        let d = Options::default();
        let text = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<Options>(&text).unwrap(), d);
        let some: Options =
            serde_json::from_str(r#"{"method": "learning-free", "kernel": "portable"}"#).unwrap();
        assert_eq!(
            some,
            Options { method: Method::LearningFree, kernel: Some(Kernel::Portable), ..d }
        );
        let err = serde_json::from_str::<Options>(r#"{"fusion_treshold": 3}"#).unwrap_err();
        assert!(err.to_string().contains("fusion_treshold"), "{err}");
        let err = serde_json::from_str::<Options>(r#"{"kernel": "avx9"}"#).unwrap_err();
        assert!(err.to_string().contains("avx9"), "{err}");
    }

    #[test]
    fn the_default_pipeline_is_the_generic_model_tracked_and_smoothed() {
        let pipe = Options::default().pipeline(shelf_rig()).unwrap();
        let generic = shipped_model("generic").unwrap().unwrap();
        let config = pipe.config().unwrap();
        assert_eq!(config.depth_planes, generic.config.depth_planes);
        assert_eq!(config.fusion, generic.config.fusion);
        assert_eq!(pipe.tracking(), Some(&TrackerConfig::default()));
        assert_eq!(pipe.offline_smoothing(), Some(&OfflineSmoothing::default()));
        assert_eq!(pipe.output_skeleton(), OutputSkeleton::Input);
        let per_frame = Options::default().per_frame().pipeline(shelf_rig()).unwrap();
        assert!(per_frame.tracking().is_none() && per_frame.offline_smoothing().is_none());
    }

    /// Each combination that would be ignored, and the option its error names.
    #[test]
    fn what_would_be_ignored_is_refused_by_name() {
        let tri = Options { method: Method::Triangulation, ..Options::default() };
        let free = Options { method: Method::LearningFree, ..Options::default() };
        let cases: Vec<(Options, &str)> = vec![
            (Options { fusion_threshold: Some(100.0), ..tri.clone() }, "fusion_threshold"),
            (Options { min_views: Some(2), ..tri.clone() }, "min_views"),
            (Options { refine: Some(true), ..tri.clone() }, "refine"),
            (Options { depth_range: Some([1000.0, 9000.0]), ..tri.clone() }, "depth_range"),
            (Options { joint_views: Some(2), ..tri.clone() }, "joint_views"),
            (Options { model: Some("shelf".into()), ..tri.clone() }, "model"),
            (Options { depth_planes: Some(32), ..tri.clone() }, "depth_planes"),
            (Options { fast: true, ..free.clone() }, "fast"),
            (Options { model: Some("shelf".into()), ..free.clone() }, "model"),
            (Options { sigmas: Some([5.0, 5.0]), ..Options::default() }, "sigmas"),
            (Options { depth_planes: Some(32), ..Options::default() }, "depth_planes"),
            (Options { smooth: true, ..Options::default().per_frame() }, "smooth"),
            (
                Options { smooth_offline: Some(true), ..Options::default().per_frame() },
                "smooth_offline",
            ),
            (
                Options { limb_lengths: true, smooth_offline: Some(false), ..Options::default() },
                "limb_lengths",
            ),
            (
                Options { smooth_accel: Some(3000.0), ..Options::default().per_frame() },
                "smooth_accel",
            ),
            (Options { depth_planes: Some(1), ..free.clone() }, "depth_planes"),
            (Options { fusion_threshold: Some(-1.0), ..Options::default() }, "fusion_threshold"),
            (Options { joint_views: Some(0), ..Options::default() }, "joint_views"),
            (Options { fps: 0.0, ..Options::default() }, "fps"),
            (Options { track_birth: 0, ..Options::default() }, "track_birth"),
        ];
        for (options, name) in cases {
            let err = options.check().expect_err(name);
            assert!(err.to_string().starts_with(name), "{name}: {err}");
            assert!(options.pipeline(shelf_rig()).is_err(), "{name}");
        }
        // What is used goes through.
        for ok in [
            Options { fusion_threshold: Some(100.0), refine: Some(false), ..free.clone() },
            Options { depth_planes: Some(32), ..free },
            Options { limb_lengths: true, smooth_accel: Some(3000.0), ..Options::default() },
            tri,
        ] {
            ok.check().unwrap_or_else(|e| panic!("{ok:?}: {e}"));
        }
    }

    #[test]
    fn a_stream_refuses_offline_smoothing_asked_for_and_leaves_out_the_default() {
        assert!(Options::default().check_stream().is_ok());
        let asked = Options { smooth_offline: Some(true), ..Options::default() };
        assert!(matches!(asked.check_stream(), Err(OptionsError::OfflineInStream { .. })));
    }

    #[test]
    fn models_resolve_by_file_shipped_name_fast_variant_and_checkpoint() {
        let root = crate::test_support::repo_root();
        let file =
            Options { model: Some(root.join("models/shelf.safetensors")), ..Options::default() };
        assert_eq!(
            file.load_model(None).unwrap().unwrap().config,
            shipped_model("shelf").unwrap().unwrap().config
        );
        let fast = Options { model: Some("shelf".into()), fast: true, ..Options::default() };
        assert_eq!(fast.model_path().unwrap(), Some(PathBuf::from("shelf-fast")));
        let none =
            Options { model: Some("mine.safetensors".into()), fast: true, ..Options::default() };
        assert!(matches!(none.model_path(), Err(OptionsError::NoFastVariant { .. })));
        let typo = Options { model: Some("genric".into()), ..Options::default() };
        let err = typo.load_model(None).unwrap_err();
        assert!(err.to_string().contains("not a shipped model"), "{err}");
        let ckpt = Options { model: Some("run/step.ckpt".into()), ..Options::default() };
        assert!(matches!(ckpt.load_model(None), Err(OptionsError::Checkpoint { .. })));
        let read: CheckpointReader = &|_| Ok(shipped_model("campus").unwrap().unwrap());
        assert!(ckpt.load_model(Some(read)).unwrap().is_some());
        let free = Options { method: Method::LearningFree, ..Options::default() };
        assert!(free.load_model(None).unwrap().is_none());
    }

    #[test]
    fn names_parse_back() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
        }
        assert_eq!("coco17".parse::<OutputSkeleton>(), Ok(OutputSkeleton::Coco17));
        assert!("nope".parse::<Method>().is_err());
    }
}
