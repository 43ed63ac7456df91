//! The method's options, in one place: what every front end (the library's
//! callers, `sweeppose infer` / `stream` / `pose2sim`, Python's `Pipeline`
//! and its Ray batch) asks for, and the one home of their defaults.
//!
//! [`Options`] is what a user says (ripgrep's "low-level arguments"): plain
//! values, serde, every field optional in a file or a dict. [`Options::pipeline`]
//! (`build`) checks it in one step (`check`) and turns it into a
//! [`crate::Pipeline`] (the "high-level" form), refusing a combination that
//! would be ignored with an [`OptionsError`] that names the option. The CLI's flags and Python's
//! keyword arguments only map onto these fields; a front end never writes a
//! default of its own.
//!
//! The defaults are the most accurate setting measured (docs/results.md,
//! "Defaults"): the shipped generic model, fusion and refinement as the model
//! file says, and for a whole recording ([`Pipeline::run`](crate::Pipeline::run)) people tracked and
//! each track smoothed over the run. One frame ([`Pipeline::estimate`](crate::Pipeline::estimate)) and a
//! live stream ([`Pipeline::stream`](crate::Pipeline::stream)) get the causal stages only: a stream
//! cannot look ahead.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::ScoreFunction;
use crate::names::named_choices;
use crate::nets::shipped::shipped_names;
use crate::nets::{Kernel, Model, ModelError};
use crate::pipeline::PipelineError;
use crate::temporal::OfflineSmoothing;
use crate::track::{OneEuroConfig, TrackerConfig};

mod build;
mod check;

/// The environment variable that picks the engine's kernel where
/// [`Options::kernel`] is not given: read here and nowhere else.
pub const KERNEL_ENV: &str = "SWEEPPOSE_KERNEL";

/// Above this many cameras a rig's default is [`LARGE_RIG_JOINT_VIEWS`]
/// joint views per person ([`Options::joint_views`]): on the Panoptic dome's
/// 16 and 31 cameras it costs at most 0.5 mm MPJPE in any cell of `bench
/// --scale` and no recall, and runs 1.4-2x faster; on 8 it changes nothing
/// measured, and every real set we have has 3-5 cameras (docs/performance.md,
/// "Less work where views are many").
pub const LARGE_RIG_CAMERAS: usize = 8;

/// The joint views per person of a rig of more than [`LARGE_RIG_CAMERAS`].
pub const LARGE_RIG_JOINT_VIEWS: usize = 5;

/// The seed cameras ([`Options::target_views`]) of a rig of more than
/// [`LARGE_RIG_CAMERAS`].
pub const LARGE_RIG_TARGET_VIEWS: usize = 8;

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
    /// (`None`: [`SweepConfig::default`](crate::config::SweepConfig::default)'s).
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
    /// paper; `None`: every view on a rig of up to [`LARGE_RIG_CAMERAS`]
    /// cameras, [`LARGE_RIG_JOINT_VIEWS`] on a larger one; a K of at least
    /// the rig's cameras is every view).
    pub joint_views: Option<usize>,
    /// Sweep each target view against at most this many reference views,
    /// those whose optical axes are nearest perpendicular to its own: less
    /// work on a rig of many cameras (beyond the paper; `None`: every other
    /// view).
    pub reference_views: Option<usize>,
    /// Sweep first the detections of this many seed cameras, spread over the
    /// rig, then only those of other cameras that the seeds' poses do not
    /// explain: less work on a rig of many cameras (beyond the paper;
    /// `None`: every camera on a rig of up to [`LARGE_RIG_CAMERAS`] cameras,
    /// [`LARGE_RIG_TARGET_VIEWS`] on a larger one; a K of at least the rig's
    /// cameras is every camera).
    pub target_views: Option<usize>,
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
    /// The joint set written to files ([`Pipeline::run_source`](crate::Pipeline::run_source)).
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
            reference_views: None,
            target_views: None,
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

impl Options {
    /// The options of the fast model a stream's latency budget falls back
    /// on ([`crate::budget`]): the same with `fast`, where these run the
    /// sweep on a model's full networks; `None` where there is nothing to
    /// fall back to (no networks, or already the fast ones).
    pub fn fast_fallback(&self) -> Option<Options> {
        (self.method == Method::Sweep && !self.fast).then(|| Options { fast: true, ..self.clone() })
    }

    /// The joint views a rig of `cameras` cameras runs with: the option
    /// where given, else the rig-size rule ([`LARGE_RIG_CAMERAS`]); `None`
    /// is every view. The triangulation baseline has no joint stage.
    pub fn joint_views_on(&self, cameras: usize) -> Option<usize> {
        match (self.joint_views, self.method) {
            (Some(k), _) => Some(k),
            (None, Method::Triangulation) => None,
            (None, _) if cameras > LARGE_RIG_CAMERAS => Some(LARGE_RIG_JOINT_VIEWS),
            (None, _) => None,
        }
    }

    /// The seed cameras a rig of `cameras` cameras runs with: the option
    /// where given, else the rig-size rule ([`LARGE_RIG_CAMERAS`]); `None`
    /// is every camera. The triangulation baseline has no sweep.
    pub fn target_views_on(&self, cameras: usize) -> Option<usize> {
        match (self.target_views, self.method) {
            (Some(k), _) => Some(k),
            (None, Method::Triangulation) => None,
            (None, _) if cameras > LARGE_RIG_CAMERAS => Some(LARGE_RIG_TARGET_VIEWS),
            (None, _) => None,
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

    /// Each combination that would be ignored, and the option its error names.

    #[test]
    fn a_stream_refuses_offline_smoothing_asked_for_and_leaves_out_the_default() {
        assert!(Options::default().check_stream().is_ok());
        let asked = Options { smooth_offline: Some(true), ..Options::default() };
        assert!(matches!(asked.check_stream(), Err(OptionsError::OfflineInStream { .. })));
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
