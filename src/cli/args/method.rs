//! The method's flags (`infer`, `stream`, `pose2sim`, `eval`): each maps onto
//! one field of the core's [`Options`], which holds every default. A flag
//! left out leaves the field as the base options have it, so the help's
//! defaults and the parsed ones are the library's.

use std::path::{Path, PathBuf};

use sweeppose_core::config::ScoreFunction;
use sweeppose_core::nets::Model;
use sweeppose_core::options::{CheckpointReader, Method, Options, OptionsError};

use super::parse::{parse_kernel, parse_positive, parse_range_mm, parse_sigmas};

/// Which depth source, and the settings on top of it.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct MethodArgs {
    /// The trained model whose networks read the depths: a safetensors file,
    /// a shipped model's name (generic, shelf, campus) or a training
    /// checkpoint (`.ckpt`). Default: the shipped generic model.
    #[arg(long, conflicts_with_all = ["no_model", "triangulate"])]
    pub model: Option<PathBuf>,
    /// The fast preset (beyond the paper): the model's `-fast` variant,
    /// narrower networks with 32 joint planes (docs/performance.md), for a
    /// shipped name or a file with `<name>-fast.safetensors` beside it.
    #[arg(long, conflicts_with_all = ["no_model", "triangulate"])]
    pub fast: bool,
    /// Run without networks: depths at the argmax of the score volumes.
    #[arg(long)]
    pub no_model: bool,
    /// The baseline instead of the plane sweep: greedy cross-view matching
    /// and confidence-weighted triangulation.
    #[arg(long, conflicts_with = "no_model")]
    pub triangulate: bool,
    /// Person depth range in mm, A..B (default: derived from the rig).
    #[arg(long, value_parser = parse_range_mm)]
    pub depth_range: Option<[f64; 2]>,
    /// Fusion distance threshold, mean per-joint mm (default: the model's).
    #[arg(long)]
    pub fusion_threshold: Option<f64>,
    /// Keep people seen by at least this many target cameras (1 keeps all;
    /// default: the model's).
    #[arg(long)]
    pub min_views: Option<usize>,
    /// After fusion, re-triangulate each joint from the detections that
    /// support the pose (beyond the paper). The shipped models do by
    /// default; this asks for it where a model file says otherwise.
    #[arg(long)]
    pub refine: bool,
    /// Keep the method's joints as fusion gives them: no re-triangulation
    /// from the supporting detections.
    #[arg(long, conflicts_with = "refine")]
    pub no_refine: bool,
    /// Run the joint stage (JointNet) on at most K target views per person,
    /// the best by 2D confidence: less work per frame (beyond the paper;
    /// default: every view on a rig of up to 8 cameras, 5 on a larger one; 64
    /// is every view on any rig).
    #[arg(long, value_name = "K")]
    pub joint_views: Option<usize>,
    /// Sweep each target view against at most K reference views, those whose
    /// optical axes are nearest perpendicular to its own: less work on a rig
    /// of many cameras (beyond the paper; default: every other view).
    #[arg(long, value_name = "K")]
    pub reference_views: Option<usize>,
    /// Sweep first the detections of K seed cameras spread over the rig,
    /// then only those of other cameras that the seeds' people do not
    /// explain: less work on a rig of many cameras (beyond the paper;
    /// default: every camera on a rig of up to 8 cameras, 8 on a larger one;
    /// 64 is every camera on any rig).
    #[arg(long, value_name = "K")]
    pub target_views: Option<usize>,
    /// The engine's kernel: portable, avx2, avx512, avx512bf16, avx2int8
    /// (default: SWEEPPOSE_KERNEL where set, else the fastest fp32 kernel of
    /// this CPU).
    #[arg(long, value_parser = parse_kernel)]
    pub kernel: Option<sweeppose_core::nets::Kernel>,
    /// Learning-free only (a model fixes these): person depth planes D.
    #[arg(long)]
    pub depth_planes: Option<usize>,
    /// Learning-free only: joint-level planes D_rel.
    #[arg(long)]
    pub relative_planes: Option<usize>,
    /// Learning-free only: score function release-gaussian, paper-gaussian, laplacian.
    #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<ScoreFunction>))]
    pub score_function: Option<ScoreFunction>,
    /// Learning-free only: person and joint sigmas in px, P,J.
    #[arg(long, value_parser = parse_sigmas)]
    pub sigmas: Option<[f64; 2]>,
}

impl MethodArgs {
    /// `base` with these flags applied.
    pub fn apply(&self, mut base: Options) -> Options {
        if self.no_model {
            base.method = Method::LearningFree;
        }
        if self.triangulate {
            base.method = Method::Triangulation;
        }
        /// A flag given replaces the field; one left out leaves it.
        fn set<T: Clone>(field: &mut Option<T>, flag: &Option<T>) {
            if flag.is_some() {
                field.clone_from(flag);
            }
        }
        set(&mut base.model, &self.model);
        base.fast |= self.fast;
        set(&mut base.depth_range, &self.depth_range);
        set(&mut base.fusion_threshold, &self.fusion_threshold);
        set(&mut base.min_views, &self.min_views);
        set(&mut base.joint_views, &self.joint_views);
        set(&mut base.reference_views, &self.reference_views);
        set(&mut base.target_views, &self.target_views);
        set(&mut base.depth_planes, &self.depth_planes);
        set(&mut base.relative_planes, &self.relative_planes);
        set(&mut base.sigmas, &self.sigmas);
        set(&mut base.score_function, &self.score_function);
        set(&mut base.kernel, &self.kernel);
        if self.refine || self.no_refine {
            base.refine = Some(self.refine);
        }
        base
    }
}

/// The temporal stage's flags: tracking, and smoothing causal or offline.
/// A whole run (`infer`, `pose2sim`) is tracked and smoothed by default, a
/// stream tracked (it cannot look ahead).
#[derive(clap::Args, Debug, Clone)]
pub struct TrackArgs {
    /// Each frame on its own: no tracking and no temporal smoothing (by
    /// default people are tracked, and in a whole run each track is
    /// smoothed over the run).
    #[arg(long, conflicts_with_all = ["smooth", "smooth_offline", "limb_lengths"])]
    pub per_frame: bool,
    /// Give each person a stable track_id over frames (the default; kept for
    /// the scripts that ask for it).
    #[arg(long, conflicts_with = "per_frame")]
    pub track: bool,
    /// Tracking gate: largest mean per-joint distance (mm) for a match.
    #[arg(long, default_value_t = Options::default().track_max_distance, value_parser = parse_positive)]
    pub track_max_distance: f64,
    /// Matched frames in a row before a track gets an id.
    #[arg(long, default_value_t = Options::default().track_birth, value_parser = clap::value_parser!(u32).range(1..))]
    pub track_birth: u32,
    /// Missed frames a track survives and can be re-identified after.
    #[arg(long, default_value_t = Options::default().track_max_gap)]
    pub track_max_gap: u32,
    /// One-Euro smoothing of each track's joints (causal).
    #[arg(long)]
    pub smooth: bool,
    /// One-Euro cutoff at rest, Hz.
    #[arg(long, default_value_t = Options::default().smooth_min_cutoff, value_parser = parse_positive)]
    pub smooth_min_cutoff: f64,
    /// One-Euro speed coefficient, s/mm.
    #[arg(long, default_value_t = Options::default().smooth_beta)]
    pub smooth_beta: f64,
    /// One-Euro cutoff of the speed estimate, Hz.
    #[arg(long, default_value_t = Options::default().smooth_d_cutoff, value_parser = parse_positive)]
    pub smooth_d_cutoff: f64,
    /// Zero-lag smoothing of each track over the whole run (a
    /// Rauch-Tung-Striebel smoother; files only, not stream; on by default
    /// for files).
    #[arg(long)]
    pub smooth_offline: bool,
    /// Track people but leave their joints as each frame gives them.
    #[arg(long, conflicts_with_all = ["smooth_offline", "per_frame", "limb_lengths"])]
    pub no_smooth_offline: bool,
    /// Offline smoothing: joint acceleration the smoother allows, mm/s^2
    /// (lower is smoother; default: fitted per joint to the run's tracks, and
    /// to each track of 30 frames or more on its own).
    #[arg(long, value_parser = parse_positive)]
    pub smooth_accel: Option<f64>,
    /// Offline smoothing: error of a measured joint, mm (default: fitted
    /// per joint to the run's tracks).
    #[arg(long, value_parser = parse_positive)]
    pub smooth_noise: Option<f64>,
    /// Offline smoothing: hold each track's thigh, shin, upper-arm and forearm lengths at their median.
    #[arg(long)]
    pub limb_lengths: bool,
    /// Frame rate of the input, Hz (smoothing time steps; TRC DataRate).
    /// `pose2sim`: the trial's `frame_rate` where not given.
    #[arg(long, value_parser = parse_positive, help = fps_help())]
    pub fps: Option<f64>,
}

/// `--fps`'s help, with the library's default (the flag is optional so that
/// `pose2sim` can tell a rate given from the trial's own).
fn fps_help() -> String {
    format!(
        "Frame rate of the input, Hz (smoothing time steps; TRC DataRate) [default: {}; pose2sim: the trial's frame_rate]",
        Options::default().fps
    )
}

impl TrackArgs {
    /// `base` with these flags applied.
    pub fn apply(&self, mut base: Options) -> Options {
        if self.per_frame {
            base = base.per_frame();
        }
        base.track |= self.track;
        base.track_max_distance = self.track_max_distance;
        base.track_birth = self.track_birth;
        base.track_max_gap = self.track_max_gap;
        base.smooth |= self.smooth;
        base.smooth_min_cutoff = self.smooth_min_cutoff;
        base.smooth_beta = self.smooth_beta;
        base.smooth_d_cutoff = self.smooth_d_cutoff;
        if self.smooth_offline {
            base.smooth_offline = Some(true);
        }
        if self.no_smooth_offline {
            base.smooth_offline = Some(false);
        }
        base.smooth_accel = self.smooth_accel.or(base.smooth_accel);
        base.smooth_noise = self.smooth_noise.or(base.smooth_noise);
        base.limb_lengths |= self.limb_lengths;
        base.fps = self.fps.unwrap_or(base.fps);
        base
    }
}

/// How the command line reads a training checkpoint: through the train
/// crate where the binary has it.
pub fn checkpoint_reader() -> Option<CheckpointReader<'static>> {
    #[cfg(feature = "train")]
    return Some(&|path: &Path| {
        Ok(sweeppose_train::step::Trainer::load_checkpoint(path)?.model().to_model()?)
    });
    #[cfg(not(feature = "train"))]
    None
}

/// A model as `--model` names it: a file, a shipped name or a checkpoint.
pub fn load_model(path: &Path) -> anyhow::Result<Model> {
    let options = Options { model: Some(path.to_path_buf()), ..Options::default() };
    let model = options.load_model(checkpoint_reader())?;
    model.ok_or_else(|| anyhow::anyhow!("{}: no model", path.display()))
}

/// The pipeline `options` ask for on `rig`, checkpoints read as this binary can.
pub fn pipeline(
    options: &Options,
    rig: &sweeppose_core::rig::Rig,
) -> anyhow::Result<sweeppose_core::Pipeline> {
    options.pipeline_with(rig.clone(), checkpoint_reader()).map_err(flag_error)
}

/// An options error as the command line says it: the option by its flag
/// (`fusion_threshold` -> `--fusion-threshold`).
pub fn flag_error(e: OptionsError) -> anyhow::Error {
    let text = e.to_string();
    match e.option().and_then(|o| text.strip_prefix(o).map(|rest| (o, rest))) {
        Some((option, rest)) => anyhow::anyhow!("--{}{rest}", option.replace('_', "-")),
        None => e.into(),
    }
}
