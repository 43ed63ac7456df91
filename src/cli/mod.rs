//! Command-line interface: one file per subcommand. Only this layer prints
//! and chooses exit codes; errors reach the user as one line each.

mod bench;
mod cameras;
mod demo;
mod detections;
mod eval;
mod eval_depth;
mod eval_panoptic;
mod fit_noise;
mod infer;
mod plot;
mod pose2sim;
mod render;
mod scene_args;
mod stream;
#[cfg(feature = "train")]
mod train;

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use sweeppose_core::temporal::OfflineSmoothing;
use sweeppose_core::track::{OneEuroConfig, TrackerConfig};
use sweeppose_io::calibration::CalibrationOptions;

/// Multi-view multi-person 3D human pose by plane sweep stereo.
#[derive(Parser)]
#[command(name = "sweeppose", version, about, long_about = None)]
struct Cli {
    /// No progress bars or messages on stderr (errors are still printed).
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the whole pipeline on built-in data: no arguments needed.
    Demo(demo::Args),
    /// Print a calibration as JSON (mm) so it can be checked.
    Cameras(cameras::Args),
    /// Read 2D detections for a rig, print a summary, optionally convert to JSON Lines.
    Detections(detections::Args),
    /// Estimate 3D poses from calibrated 2D detections.
    Infer(infer::Args),
    /// Evaluate predictions with the published protocols.
    Eval(eval::Args),
    /// Fit a detector error model on real detections against 3D ground truth.
    FitNoise(fit_noise::Args),
    /// Train PoseNet and JointNet on synthetic scenes from MoCap.
    #[cfg(feature = "train")]
    Train(train::Args),
    /// Estimate 3D poses frame by frame from detection JSON Lines on stdin.
    Stream(stream::Args),
    /// Pose2Sim's triangulation step on a Pose2Sim trial folder: pose/ in, pose-3d/*.trc out.
    Pose2sim(pose2sim::Args),
    /// Draw one frame of a poses file as a PNG: 3D view and reprojections per camera.
    Render(render::Args),
    /// Draw a training log as curves (PNG).
    Plot(plot::Args),
    /// Measure the inference engine per kernel, and whole frames.
    Bench(bench::Args),
}

/// `--noise`: 2D noise in pixels per axis, or a fitted detector error model.
#[derive(Debug, Clone)]
pub enum Noise {
    Pixels(f64),
    Fitted(std::sync::Arc<sweeppose_core::synth::detector::DetectorModel>),
}

impl Noise {
    /// The pixel noise (a fitted model brings its own; 0 stands beside it).
    pub fn pixels(&self) -> f64 {
        match self {
            Noise::Pixels(px) => *px,
            Noise::Fitted(_) => 0.0,
        }
    }

    pub fn fitted(&self) -> Option<std::sync::Arc<sweeppose_core::synth::detector::DetectorModel>> {
        match self {
            Noise::Pixels(_) => None,
            Noise::Fitted(m) => Some(m.clone()),
        }
    }
}

/// Parses `--noise`: a non-negative number of pixels, or `fitted:FILE`,
/// read and checked here so that a bad file stops before any work.
pub fn parse_noise(s: &str) -> Result<Noise, String> {
    if let Some(path) = s.strip_prefix("fitted:") {
        let model = sweeppose_eval::detector_fit::read_model(std::path::Path::new(path))
            .map_err(|e| e.to_string())?;
        return Ok(Noise::Fitted(std::sync::Arc::new(model)));
    }
    match s.parse::<f64>() {
        Ok(px) if px >= 0.0 && px.is_finite() => Ok(Noise::Pixels(px)),
        _ => Err(format!("'{s}' is neither a non-negative number of pixels nor fitted:FILE")),
    }
}

/// Settled once: whether messages go to stderr.
#[derive(Clone, Copy)]
pub struct Output {
    pub quiet: bool,
}

impl Output {
    /// A message for the user on stderr, unless quiet.
    pub fn note(&self, msg: &str) {
        if !self.quiet {
            eprintln!("{msg}");
        }
    }

    /// A progress bar on a terminal; hidden when quiet or stderr is a pipe,
    /// so callers never branch.
    pub fn progress(&self, len: u64, what: &str) -> indicatif::ProgressBar {
        use std::io::IsTerminal;
        if self.quiet || !std::io::stderr().is_terminal() {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::new(len);
        let template = format!(
            "{{bar:40}} {{pos}}/{{len}} {what} [{{elapsed_precise}} < {{eta_precise}}] {{msg}}"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style);
        }
        bar
    }
}

pub fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let out = Output { quiet: cli.quiet };
    let result = match cli.command {
        Command::Demo(args) => demo::run(args, out),
        Command::Cameras(args) => cameras::run(args, out),
        Command::Detections(args) => detections::run(args, out),
        Command::Infer(args) => infer::run(args, out),
        Command::Eval(args) => eval::run(args, out),
        Command::FitNoise(args) => fit_noise::run(args, out),
        #[cfg(feature = "train")]
        Command::Train(args) => train::run_train(args, out),
        Command::Stream(args) => stream::run(args, out),
        Command::Pose2sim(args) => pose2sim::run(args, out),
        Command::Render(args) => render::run(args, out),
        Command::Plot(args) => plot::run(args, out),
        Command::Bench(args) => bench::run(args, out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Ends the process quietly where stdout's reader has gone (`sweeppose bench
/// --json | head -c 100`): `println!` panics on a closed pipe, and a closed
/// pipe is the reader's choice, not an error of ours.
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if message.contains("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info)
    }));
}

/// Shared calibration options of every subcommand that reads a rig
/// (defaults: `sweeppose_io::calibration::CalibrationOptions::default()`).
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrationArgs {
    /// Calibration format: auto, voxelpose, panoptic, opencv-yaml, pose2sim.
    #[arg(long, default_value_t = CalibrationOptions::default().format)]
    pub calibration_format: sweeppose_io::calibration::CalibrationFormat,
    /// Panoptic: cameras to use, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = CalibrationOptions::default().panoptic_cameras)]
    pub panoptic_cameras: Vec<String>,
    /// Panoptic: keep the file's y-down axes instead of the release's z-up swap.
    #[arg(long)]
    pub panoptic_keep_axes: bool,
    /// A calibration with more cameras than this is refused.
    #[arg(long, default_value_t = CalibrationOptions::default().max_cameras)]
    pub max_cameras: usize,
    /// OpenCV YAML: the file's length unit (m, cm, mm).
    #[arg(long, default_value = unit_name(CalibrationOptions::default().yaml_mm_per_unit), value_parser = parse_unit)]
    pub yaml_unit: f64,
    /// Image size WxH for every camera, for formats without one (VoxelPose JSON).
    #[arg(long, value_parser = parse_size)]
    pub image_size: Option<(u32, u32)>,
}

impl CalibrationArgs {
    pub fn options(&self) -> sweeppose_io::calibration::CalibrationOptions {
        sweeppose_io::calibration::CalibrationOptions {
            format: self.calibration_format,
            panoptic_cameras: self.panoptic_cameras.clone(),
            panoptic_z_up: !self.panoptic_keep_axes,
            yaml_mm_per_unit: self.yaml_unit,
            image_size: self.image_size,
            max_cameras: self.max_cameras,
        }
    }
}

/// The length units `--yaml-unit` takes, with their millimetres.
const UNITS: [(&str, f64); 3] = [("m", 1000.0), ("cm", 10.0), ("mm", 1.0)];

fn parse_unit(s: &str) -> Result<f64, String> {
    UNITS
        .iter()
        .find(|(name, _)| *name == s)
        .map(|&(_, mm)| mm)
        .ok_or_else(|| format!("unknown unit '{s}' (m, cm or mm)"))
}

/// The name of a unit of `mm_per_unit` millimetres (the help's default);
/// a number clap's parsing refuses when it is none of [`UNITS`].
fn unit_name(mm_per_unit: f64) -> &'static str {
    UNITS.iter().find(|&&(_, mm)| mm == mm_per_unit).map_or("(no unit)", |&(name, _)| name)
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{s}': bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{s}': bad height"))?;
    if w == 0 || h == 0 {
        return Err(format!("'{s}': size must be positive"));
    }
    Ok((w, h))
}

/// Parses a floor rectangle `X0..X1,Y0..Y1` in world mm.
pub fn parse_region(s: &str) -> Result<sweeppose_core::synth::scene::GroundRegion, String> {
    let bad = || format!("'{s}' is not X0..X1,Y0..Y1 (mm, X0 < X1, Y0 < Y1)");
    let axis = |t: &str| -> Result<[f64; 2], String> {
        let (a, b) = t.split_once("..").ok_or_else(bad)?;
        let a: f64 = a.trim().parse().map_err(|_| bad())?;
        let b: f64 = b.trim().parse().map_err(|_| bad())?;
        if a.is_finite() && b.is_finite() && a < b { Ok([a, b]) } else { Err(bad()) }
    };
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    Ok(sweeppose_core::synth::scene::GroundRegion { x: axis(x)?, y: axis(y)? })
}

/// The method's options shared by `infer` and `stream`: which depth reader,
/// and the configuration overrides.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct MethodArgs {
    /// The trained model whose networks read the depths: a safetensors file,
    /// a shipped model's name (generic, shelf, campus) or a training
    /// checkpoint (`.ckpt`).
    #[arg(long, conflicts_with = "no_model")]
    pub model: Option<std::path::PathBuf>,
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
    #[arg(long, conflicts_with_all = ["model", "no_model"])]
    pub triangulate: bool,
    /// Person depth range in mm, A..B (default: derived from the rig).
    #[arg(long, value_parser = parse_range_mm)]
    pub depth_range: Option<[f64; 2]>,
    /// Fusion distance threshold, mm.
    #[arg(long)]
    pub fusion_threshold: Option<f64>,
    /// Keep people seen by at least this many target cameras (1 keeps all).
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
    /// the best by 2D confidence: less work per frame (beyond the paper).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..=64))]
    pub joint_views: Option<u64>,
    /// Learning-free only (a model fixes these): person depth planes D.
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..=1024))]
    pub depth_planes: Option<u64>,
    /// Learning-free only: joint-level planes D_rel.
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..=1024))]
    pub relative_planes: Option<u64>,
    /// Learning-free only: score function release-gaussian, paper-gaussian, laplacian.
    #[arg(long, value_parser = parse_score_function)]
    pub score_function: Option<sweeppose_core::config::ScoreFunction>,
    /// Learning-free only: person and joint sigmas in px, P,J.
    #[arg(long, value_parser = parse_sigmas)]
    pub sigmas: Option<[f64; 2]>,
}

fn parse_score_function(s: &str) -> Result<sweeppose_core::config::ScoreFunction, String> {
    use sweeppose_core::config::ScoreFunction;
    match s {
        "release-gaussian" => Ok(ScoreFunction::ReleaseGaussian),
        "paper-gaussian" => Ok(ScoreFunction::PaperGaussian),
        "laplacian" => Ok(ScoreFunction::Laplacian),
        _ => Err(format!(
            "unknown score function '{s}' (release-gaussian, paper-gaussian, laplacian)"
        )),
    }
}

fn parse_sigmas(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("'{s}' is not P,J"))?;
    let p: f64 = a.trim().parse().map_err(|_| format!("'{s}': bad person sigma"))?;
    let j: f64 = b.trim().parse().map_err(|_| format!("'{s}': bad joint sigma"))?;
    if p > 0.0 && j > 0.0 && p.is_finite() && j.is_finite() {
        Ok([p, j])
    } else {
        Err(format!("'{s}': sigmas must be positive"))
    }
}

/// The engine's kernel: `SWEEPPOSE_KERNEL` (portable, avx2, avx512,
/// avx512bf16, avx2int8) if set, else the fastest fp32 kernel this CPU has.
pub fn kernel_from_env() -> anyhow::Result<sweeppose_core::nets::Kernel> {
    use sweeppose_core::nets::Kernel;
    let Ok(name) = std::env::var("SWEEPPOSE_KERNEL") else {
        return Ok(Kernel::best());
    };
    let kernel = Kernel::from_name(name.trim()).ok_or_else(|| {
        anyhow::anyhow!(
            "SWEEPPOSE_KERNEL={name}: unknown kernel (kernels: {})",
            Kernel::ALL.map(|k| k.name()).join(", ")
        )
    })?;
    anyhow::ensure!(
        kernel.is_available(),
        "SWEEPPOSE_KERNEL={name}: this CPU lacks the features it needs (available: {})",
        Kernel::available().iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
    );
    Ok(kernel)
}

/// A shipped model by name (`generic`, `shelf`, `campus`).
pub fn shipped(name: &str) -> anyhow::Result<sweeppose_core::nets::Model> {
    match sweeppose_core::nets::shipped_model(name) {
        Some(model) => Ok(model?),
        None => anyhow::bail!(
            "no shipped model '{name}' (shipped: {})",
            sweeppose_core::nets::shipped::shipped_names().join(", ")
        ),
    }
}

/// A model file, a shipped model's name where no file has that name, or a
/// training checkpoint (`.ckpt`): a run can be scored while it goes on.
pub fn load_model(path: &std::path::Path) -> anyhow::Result<sweeppose_core::nets::Model> {
    if !path.exists()
        && let Some(model) = path.to_str().and_then(sweeppose_core::nets::shipped_model)
    {
        return Ok(model?);
    }
    if path.extension().is_some_and(|e| e == "ckpt") {
        #[cfg(feature = "train")]
        return Ok(sweeppose_train::step::Trainer::load_checkpoint(path)?.model().to_model()?);
        #[cfg(not(feature = "train"))]
        anyhow::bail!(
            "{}: reading training checkpoints needs the `train` feature (cargo build --features train)",
            path.display()
        );
    }
    Ok(sweeppose_core::nets::Model::load(path)?)
}

impl MethodArgs {
    /// The model to load: `--model`, or its fast variant with `--fast` (the
    /// shipped generic model's where no model is given).
    pub fn model_path(&self) -> anyhow::Result<Option<std::path::PathBuf>> {
        use sweeppose_core::nets::shipped::{FastVariant, fast_variant_of};
        if !self.fast {
            return Ok(self.model.clone());
        }
        let given = self.model.clone().unwrap_or_else(|| "generic".into());
        match fast_variant_of(&given) {
            Some(FastVariant::File(path)) => Ok(Some(path)),
            Some(FastVariant::Shipped(name)) => Ok(Some(name.into())),
            None => anyhow::bail!(
                "--fast: {} has no fast variant (no <name>-fast.safetensors beside it, and no shipped one); give the fast model with --model",
                given.display()
            ),
        }
    }

    /// `--refine` or `--no-refine`, where one is given (else the model's
    /// own setting).
    pub fn refine_choice(&self) -> Option<bool> {
        (self.refine || self.no_refine).then_some(self.refine)
    }

    /// The learning-free configuration the flags give (the defaults, with
    /// the shape flags applied).
    fn learning_free_config(&self) -> sweeppose_core::config::SweepConfig {
        let mut config = sweeppose_core::config::SweepConfig::default();
        if let Some(d) = self.depth_planes {
            config.depth_planes = d as usize;
        }
        if let Some(d) = self.relative_planes {
            config.relative_planes = d as usize;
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

    /// The pipeline these flags ask for on `rig`, tracked when `tracking` is
    /// given. A model's own settings (planes, sigmas) are the base, since its
    /// networks read volumes of that shape; the flags that shape volumes are
    /// for `--no-model` only.
    pub fn pipeline(
        &self,
        rig: &sweeppose_core::rig::Rig,
        tracking: Option<sweeppose_core::track::TrackerConfig>,
    ) -> anyhow::Result<sweeppose_core::Pipeline> {
        self.smoothed_pipeline(rig, tracking, None)
    }

    /// [`MethodArgs::pipeline`], each track then smoothed over the whole run
    /// when `offline` is given (files only).
    pub fn smoothed_pipeline(
        &self,
        rig: &sweeppose_core::rig::Rig,
        tracking: Option<sweeppose_core::track::TrackerConfig>,
        offline: Option<OfflineSmoothing>,
    ) -> anyhow::Result<sweeppose_core::Pipeline> {
        let shape_flags = self.depth_planes.is_some()
            || self.relative_planes.is_some()
            || self.score_function.is_some()
            || self.sigmas.is_some();
        if shape_flags && (self.model.is_some() || self.fast) {
            anyhow::bail!(
                "--depth-planes, --relative-planes, --score-function and --sigmas are fixed by the model's training; they apply to --no-model only"
            );
        }
        let mut builder = sweeppose_core::Pipeline::builder(rig.clone()).kernel(kernel_from_env()?);
        builder = match (&self.model_path()?, self.no_model, self.triangulate) {
            (Some(path), _, _) => builder.model(load_model(path)?),
            (None, true, _) => builder.learning_free(self.learning_free_config()),
            (None, false, true) => builder.triangulation(Default::default()),
            (None, false, false) => {
                anyhow::bail!("give --model FILE, or --no-model for the learning-free mode")
            }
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
        if let Some(on) = self.refine_choice() {
            builder = builder.refine(on);
        }
        if let Some(k) = self.joint_views {
            builder = builder.joint_views(k as usize);
        }
        if let Some(t) = tracking {
            builder = builder.tracking(t);
        }
        if let Some(o) = offline {
            builder = builder.offline_smoothing(o);
        }
        Ok(builder.build()?)
    }
}

/// Runs `pipeline` over `frames` (in parallel, in frame order) with a
/// progress bar; returns the poses and the seconds it took.
pub fn run_pipeline(
    pipeline: &sweeppose_core::Pipeline,
    frames: &[sweeppose_core::pose::Frame],
    out: Output,
) -> anyhow::Result<(Vec<sweeppose_core::pose::Frame3d>, f64)> {
    note_planes(pipeline, out);
    let bar = out.progress(frames.len() as u64, "frames");
    let started = std::time::Instant::now();
    let poses = pipeline.run_with_progress(frames, &|| bar.inc(1))?;
    let elapsed = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((poses, elapsed))
}

/// Runs the method chosen by `method` over `frames` (in parallel, in frame
/// order, untracked); returns the poses and the seconds it took.
pub fn run_method(
    method: &MethodArgs,
    rig: &sweeppose_core::rig::Rig,
    frames: &[sweeppose_core::pose::Frame],
    out: Output,
) -> anyhow::Result<(Vec<sweeppose_core::pose::Frame3d>, f64)> {
    run_pipeline(&method.pipeline(rig, None)?, frames, out)
}

/// The name of the method chosen by `method`, for tables.
pub fn method_name(method: &MethodArgs) -> String {
    match (&method.model_path().ok().flatten(), method.triangulate) {
        (Some(p), _) => p.display().to_string(),
        (None, true) => "triangulation (baseline)".into(),
        (None, false) => "learning-free".into(),
    }
}

/// Prints the rig's warnings and the person depth planes each target camera uses.
pub fn note_planes(pipeline: &sweeppose_core::Pipeline, out: Output) {
    for w in pipeline.rig().warnings() {
        out.note(&format!("warning: {w}"));
    }
    let (Some(config), Some(planes)) = (pipeline.config(), pipeline.person_planes()) else {
        return;
    };
    for (cam, planes) in pipeline.rig().cameras.iter().zip(planes) {
        out.note(&format!(
            "camera {}: person depth planes {:.0}..{:.0} mm ({} planes{})",
            cam.name,
            planes.first_mm,
            planes.last_mm,
            planes.count,
            if config.depth_range_mm.is_some() { "" } else { ", derived from the rig" }
        ));
    }
}

/// Tracking options shared by `infer` and `stream` (defaults: `sweeppose_core::track`).
#[derive(clap::Args, Debug, Clone)]
pub struct TrackArgs {
    /// Give each person a stable track_id over frames.
    #[arg(long)]
    pub track: bool,
    /// Tracking gate: largest mean per-joint distance (mm) for a match.
    #[arg(long, default_value_t = TrackerConfig::default().max_distance_mm, value_parser = parse_positive)]
    pub track_max_distance: f64,
    /// Matched frames in a row before a track gets an id.
    #[arg(long, default_value_t = TrackerConfig::default().birth_frames, value_parser = clap::value_parser!(u32).range(1..))]
    pub track_birth: u32,
    /// Missed frames a track survives and can be re-identified after.
    #[arg(long, default_value_t = TrackerConfig::default().max_gap)]
    pub track_max_gap: u32,
    /// One-Euro smoothing of each track's joints (causal; needs tracking).
    #[arg(long)]
    pub smooth: bool,
    /// One-Euro cutoff at rest, Hz.
    #[arg(long, default_value_t = OneEuroConfig::default().min_cutoff_hz, value_parser = parse_positive)]
    pub smooth_min_cutoff: f64,
    /// One-Euro speed coefficient, s/mm.
    #[arg(long, default_value_t = OneEuroConfig::default().beta)]
    pub smooth_beta: f64,
    /// One-Euro cutoff of the speed estimate, Hz.
    #[arg(long, default_value_t = OneEuroConfig::default().d_cutoff_hz, value_parser = parse_positive)]
    pub smooth_d_cutoff: f64,
    /// Zero-lag smoothing of each track over the whole run (a
    /// Rauch-Tung-Striebel smoother; files only, not stream; `infer` does
    /// it by default).
    #[arg(long)]
    pub smooth_offline: bool,
    /// With --smooth-offline: joint acceleration the smoother allows, mm/s^2
    /// (lower is smoother; default: fitted per joint to the run's tracks, and
    /// to each track of 30 frames or more on its own).
    #[arg(long, value_parser = parse_positive)]
    pub smooth_accel: Option<f64>,
    /// With --smooth-offline: error of a measured joint, mm (default: fitted
    /// per joint to the run's tracks).
    #[arg(long, value_parser = parse_positive)]
    pub smooth_noise: Option<f64>,
    /// With --smooth-offline: hold each track's thigh, shin, upper-arm and forearm lengths at their median.
    #[arg(long)]
    pub limb_lengths: bool,
    /// Frame rate of the input, Hz (smoothing time steps; TRC DataRate).
    #[arg(long, default_value_t = OneEuroConfig::default().rate_hz, value_parser = parse_positive)]
    pub fps: f64,
}

impl TrackArgs {
    /// The offline smoothing these flags set, asked for or not.
    pub fn offline_settings(&self) -> OfflineSmoothing {
        OfflineSmoothing {
            rate_hz: self.fps,
            accel_mm_s2: self.smooth_accel,
            noise_mm: self.smooth_noise,
            limb_lengths: self.limb_lengths,
        }
    }

    /// The tracking stage's settings, when --track is given.
    pub fn config(&self) -> Option<TrackerConfig> {
        self.track.then(|| self.tracker())
    }

    /// The tracking stage these flags set, asked for or not.
    pub fn tracker(&self) -> TrackerConfig {
        TrackerConfig {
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
        }
    }
}

pub fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("'{s}' is not a positive number")),
    }
}

pub fn parse_range_mm(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not A..B"))?;
    let a: f64 = a.trim().parse().map_err(|_| format!("'{s}': bad start"))?;
    let b: f64 = b.trim().parse().map_err(|_| format!("'{s}': bad end"))?;
    if !(a > 0.0 && b > a && b.is_finite()) {
        return Err(format!("'{s}': need 0 < A < B"));
    }
    Ok([a, b])
}

/// Prints a result on stdout: with `json` as one JSON document, else as
/// the Markdown table it stands for.
pub fn print_report(report: &impl sweeppose_eval::Report, json: bool) -> anyhow::Result<()> {
    if json {
        let text = serde_json::to_string_pretty(report)
            .map_err(|e| anyhow::anyhow!("writing the result as JSON: {e}"))?;
        println!("{text}");
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// The shared argument groups alone, to parse their defaults.
    #[derive(Parser)]
    struct Shared {
        #[command(flatten)]
        calib: CalibrationArgs,
        #[command(flatten)]
        input: detections::DetectionArgs,
        #[command(flatten)]
        tracking: TrackArgs,
    }

    #[test]
    fn cli_defaults_are_the_librarys() {
        Cli::command().debug_assert();
        let args = Shared::try_parse_from(["x", "--track", "--smooth"]).unwrap();
        assert_eq!(args.calib.options(), CalibrationOptions::default());
        assert_eq!(args.input.options(), sweeppose_io::detections::DetectionOptions::default());
        assert_eq!(
            args.tracking.config(),
            Some(TrackerConfig { smoothing: Some(OneEuroConfig::default()), ..Default::default() })
        );
        let help = Shared::command().render_long_help().to_string();
        for shown in ["[default: auto]", "[default: m]", "[default: 500]", "[default: 0.005]"] {
            assert!(help.contains(shown), "{shown} in:\n{help}");
        }
        assert_eq!(unit_name(1000.0), "m");
        assert_eq!(parse_unit(unit_name(10.0)), Ok(10.0));
    }
}
