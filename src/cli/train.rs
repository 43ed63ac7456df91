//! `sweeppose train`: trains PoseNet and JointNet on synthetic scenes for one
//! rig (`--calibration`) or for random rigs (`--random-rigs`, a generic model).

use super::args::CalibrationArgs;
use super::output::Output;
use std::path::PathBuf;
use sweeppose_core::config::{SigmaUnit, SoftArgmax, SweepConfig};
use sweeppose_core::nets::DEFAULT_HIDDEN;
use sweeppose_core::synth::rigs::RandomRigConfig;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_io::mocap::pool::Pools;
use sweeppose_train::session::{Progress, Rigs, TrainOptions, beside, train};

#[derive(clap::Args)]
pub struct Args {
    /// Train for this rig.
    #[arg(long, required_unless_present = "random_rigs", conflicts_with = "random_rigs")]
    calibration: Option<PathBuf>,
    #[command(flatten)]
    calib: CalibrationArgs,
    /// Train on random rigs of 2-8 cameras (a generic model for any rig).
    #[arg(long)]
    random_rigs: bool,
    /// MoCap folders (BVH, ASF/AMC, Panoptic JSON, release pickle), searched recursively.
    #[arg(long, required = true, num_args = 1..)]
    mocap: Vec<PathBuf>,
    /// Motions whose name contains one of these go to validation, not training.
    #[arg(long, num_args = 1..)]
    hold_out: Vec<String>,
    /// The model file to write (safetensors).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 10_000)]
    steps: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// Continue from `<out>.ckpt` exactly where it stopped.
    #[arg(long)]
    resume: bool,
    #[arg(long, default_value_t = 500)]
    validate_every: u64,
    #[arg(long, default_value_t = 30)]
    validation_frames: usize,
    #[arg(long, default_value_t = 200)]
    checkpoint_every: u64,
    /// People per scene, MIN..MAX.
    #[arg(long, default_value = "1..5", value_parser = super::args::parse::parse_range)]
    persons: std::ops::RangeInclusive<u64>,
    /// Floor rectangle people stand in, X0..X1,Y0..Y1 in world mm (default:
    /// the area the rig sees with two cameras).
    #[arg(long, value_parser = super::args::parse::parse_region)]
    region: Option<sweeppose_core::synth::scene::GroundRegion>,
    /// Person depth range A..B in mm (default: derived from each rig).
    #[arg(long, value_parser = super::args::parse::parse_range_mm)]
    depth_range: Option<[f64; 2]>,
    /// Person-level sigma (in --sigma-unit).
    #[arg(long, default_value_t = 10.0)]
    pose_sigma: f64,
    /// Joint-level sigma (in --sigma-unit).
    #[arg(long, default_value_t = 8.0)]
    joint_sigma: f64,
    /// px (the release) or mm (at the reference camera's depth: one sigma for every rig).
    #[arg(long, default_value = "px", value_parser = parse_sigma_unit)]
    sigma_unit: SigmaUnit,
    /// Person-level soft-argmax: fixed (release, 4 windows), sliding (paper), plain.
    #[arg(long, default_value = "fixed", value_parser = parse_softargmax)]
    person_softargmax: SoftArgmax,
    /// Person depth planes D (the paper's ablation: 16 or 64).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(2..=1024))]
    depth_planes: u64,
    /// Joint-level planes D_rel (the paper's ablation: 16 or 64).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(2..=1024))]
    relative_planes: u64,
    /// Score function: release-gaussian, paper-gaussian, laplacian.
    #[arg(long, default_value = "release-gaussian", value_parser = clap::builder::ValueParser::new(str::parse::<sweeppose_core::config::ScoreFunction>))]
    score_function: sweeppose_core::config::ScoreFunction,
    #[arg(long, default_value_t = DEFAULT_HIDDEN)]
    hidden: usize,
    /// Adam learning rate (the release: 1e-4).
    #[arg(long, default_value_t = 1e-4)]
    lr: f64,
    /// Decay lr along a cosine over all --steps down to lr x this ratio
    /// (1 keeps it constant, as the release does).
    #[arg(long, default_value_t = 1.0)]
    final_lr_ratio: f64,
    /// Poses kept per second of motion.
    #[arg(long, default_value_t = 10.0)]
    pose_rate: f64,
    /// 2D noise of the training scenes: pixels per axis (with the default
    /// detector failures), or fitted:FILE (a `fit-noise` model).
    #[arg(long, default_value = "1", value_parser = super::args::parse::parse_noise)]
    noise: super::args::parse::Noise,
}

fn parse_sigma_unit(s: &str) -> Result<SigmaUnit, String> {
    match s {
        "px" => Ok(SigmaUnit::Pixels),
        "mm" => Ok(SigmaUnit::Millimetres),
        _ => Err(format!("unknown sigma unit '{s}' (px or mm)")),
    }
}

fn parse_softargmax(s: &str) -> Result<SoftArgmax, String> {
    match s {
        "fixed" => Ok(SoftArgmax::FixedWindows { window: 16 }),
        "sliding" => Ok(SoftArgmax::Sliding { window: 16 }),
        "plain" => Ok(SoftArgmax::Plain),
        _ => Err(format!("unknown soft-argmax '{s}' (fixed, sliding or plain)")),
    }
}

impl Args {
    /// The library's options for these arguments.
    fn options(&self) -> TrainOptions {
        TrainOptions {
            rigs: match &self.calibration {
                Some(path) => {
                    Rigs::Calibration { path: path.clone(), options: self.calib.options() }
                }
                None => Rigs::Random(RandomRigConfig::default()),
            },
            mocap: self.mocap.clone(),
            hold_out: self.hold_out.clone(),
            pose_rate: self.pose_rate,
            out: self.out.clone(),
            steps: self.steps,
            seed: self.seed,
            batch_size: self.batch,
            resume: self.resume,
            validate_every: self.validate_every,
            validation_frames: self.validation_frames,
            checkpoint_every: self.checkpoint_every,
            scene: SceneConfig {
                persons: [*self.persons.start() as usize, *self.persons.end() as usize],
                region: self.region,
                noise_px: self.noise.pixels(),
                detector: self.noise.fitted(),
                ..Default::default()
            },
            sweep: SweepConfig {
                depth_range_mm: self.depth_range,
                pose_sigma: self.pose_sigma,
                joint_sigma: self.joint_sigma,
                sigma_unit: self.sigma_unit,
                person_softargmax: self.person_softargmax,
                depth_planes: self.depth_planes as usize,
                relative_planes: self.relative_planes as usize,
                score_function: self.score_function,
                ..SweepConfig::default()
            },
            hidden: self.hidden,
            lr: self.lr,
            final_lr_ratio: self.final_lr_ratio,
            training_command: std::env::args().collect::<Vec<_>>().join(" "),
        }
    }
}

fn pools_note(pools: &Pools) -> String {
    format!(
        "pose pool: {} training poses from {} motions, {} validation poses from {} motions{}",
        pools.train.len(),
        pools.train_motions.len(),
        pools.validation.len(),
        pools.validation_motions.len(),
        if pools.validation.is_empty() {
            " (validating on training poses: give --hold-out)"
        } else {
            ""
        }
    )
}

pub fn run_train(args: Args, out: Output) -> anyhow::Result<()> {
    let options = args.options();
    // Made once the notes before the first step are out.
    let mut bar = None;
    let mut last_val = String::from("-");
    let outcome = train(&options, &mut |p| match p {
        Progress::CalibrationNote(n) => out.note(&format!("note: {n}")),
        Progress::Pools(pools) => out.note(&pools_note(pools)),
        Progress::Resumed { checkpoint, step } => {
            out.note(&format!("resuming from {} at step {step}", checkpoint.display()))
        }
        Progress::Started { step, steps } => {
            let b = out.progress(steps, "steps");
            b.set_position(step);
            bar = Some(b);
        }
        Progress::Step(r) => {
            let Some(bar) = &bar else { return };
            if let Some(v) = r.validation {
                last_val = format!("{:.1} mm ({:.0} % found)", v.mpjpe_mm, v.recall_500 * 100.0);
                if bar.is_hidden() {
                    out.note(&format!(
                        "step {}/{}: loss {:.1} + {:.1} mm, validation MPJPE {last_val}",
                        r.step, r.steps, r.person_loss_mm, r.relative_loss_mm
                    ));
                }
            }
            bar.set_message(format!(
                "loss {:.1}+{:.1} mm, val {last_val}",
                r.person_loss_mm, r.relative_loss_mm
            ));
            bar.set_position(r.step);
        }
    })?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let png = beside(&outcome.model, ".png");
    // The model is saved: a picture that cannot be drawn is a note, not a failure.
    let drawn = sweeppose_render::curves::read_training_log(&outcome.log)
        .map_err(anyhow::Error::from)
        .and_then(|c| {
            sweeppose_render::curves::training_curves_png(
                &c,
                &outcome.model.display().to_string(),
                &png,
            )
            .map_err(anyhow::Error::from)
        });
    if let Err(e) = drawn {
        out.note(&format!("note: no curves drawn: {e:#}"));
    }
    out.note(&format!(
        "wrote {} after {} steps in {:.0} s; log {} (curves {}), checkpoint {}",
        outcome.model.display(),
        outcome.steps_done,
        outcome.seconds,
        outcome.log.display(),
        png.display(),
        outcome.checkpoint.display()
    ));
    Ok(())
}
