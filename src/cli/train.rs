//! `sweeppose train`: trains PoseNet and JointNet on synthetic scenes for one
//! rig (`--calibration`) or for random rigs (`--random-rigs`, a generic model).

use super::{CalibrationArgs, Output};
use anyhow::{Context, bail};
use std::path::PathBuf;
use sweeppose_core::config::{SigmaUnit, SoftArgmax, SweepConfig};
use sweeppose_core::nets::DEFAULT_HIDDEN;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::rigs::RandomRigConfig;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::mocap::pool::build_pools;
use sweeppose_io::mocap::read_motion_dir;
use sweeppose_train::data::{BatchMaker, RigSource};
use sweeppose_train::nets::BurnModel;
use sweeppose_train::run::{RunOptions, run};
use sweeppose_train::step::{AdamSettings, Trainer};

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
    #[arg(long, default_value = "1..5", value_parser = super::detections::parse_range)]
    persons: std::ops::RangeInclusive<u64>,
    /// Floor rectangle people stand in, X0..X1,Y0..Y1 in world mm (default:
    /// the area the rig sees with two cameras).
    #[arg(long, value_parser = super::parse_region)]
    region: Option<sweeppose_core::synth::scene::GroundRegion>,
    /// Person depth range A..B in mm (default: derived from each rig).
    #[arg(long, value_parser = super::parse_range_mm)]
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
    #[arg(long, default_value = "release-gaussian", value_parser = super::parse_score_function)]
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

fn checkpoint_path(out: &std::path::Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".ckpt");
    PathBuf::from(p)
}

pub fn run_train(args: Args, out: Output) -> anyhow::Result<()> {
    if args.batch == 0 || args.steps == 0 {
        bail!("--batch and --steps must be positive");
    }
    if !(args.lr > 0.0 && args.lr.is_finite()) {
        bail!("--lr must be a positive number");
    }
    if !(0.0..=1.0).contains(&args.final_lr_ratio) {
        bail!("--final-lr-ratio must lie in 0..1");
    }
    let sweep = SweepConfig {
        depth_range_mm: args.depth_range,
        pose_sigma: args.pose_sigma,
        joint_sigma: args.joint_sigma,
        sigma_unit: args.sigma_unit,
        person_softargmax: args.person_softargmax,
        depth_planes: args.depth_planes as usize,
        relative_planes: args.relative_planes as usize,
        score_function: args.score_function,
        ..SweepConfig::default()
    };
    let rigs = match &args.calibration {
        Some(path) => {
            let cal = read_calibration(path, &args.calib.options())?;
            for n in &cal.notes {
                out.note(&format!("note: {n}"));
            }
            RigSource::Fixed(cal.rig)
        }
        None => RigSource::Random(RandomRigConfig::default()),
    };
    let mut motions = Vec::new();
    for dir in &args.mocap {
        motions.extend(read_motion_dir(dir)?);
    }
    let pools = build_pools(&motions, &args.hold_out, args.pose_rate);
    out.note(&format!(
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
    ));
    let scene = SceneConfig {
        persons: [*args.persons.start() as usize, *args.persons.end() as usize],
        region: args.region,
        ..Default::default()
    };
    let maker =
        BatchMaker::new(sweep.clone(), scene, rigs).context("setting up the rig for training")?;
    let ckpt = checkpoint_path(&args.out);
    let mut trainer = if args.resume && ckpt.exists() {
        let t = Trainer::load_checkpoint(&ckpt)?;
        out.note(&format!("resuming from {} at step {}", ckpt.display(), t.steps_done()));
        t
    } else {
        let mut model = BurnModel::new(args.seed, Skeleton::Coco17, args.hidden, sweep);
        model.training_command = std::env::args().collect::<Vec<_>>().join(" ");
        Trainer::with_adam(
            model,
            AdamSettings {
                lr: args.lr,
                decay_steps: if args.final_lr_ratio == 1.0 { 0 } else { args.steps },
                final_lr_ratio: args.final_lr_ratio,
                ..AdamSettings::default()
            },
        )
    };
    let log = {
        let mut p = args.out.as_os_str().to_owned();
        p.push(".csv");
        PathBuf::from(p)
    };
    let options = RunOptions {
        steps: args.steps,
        batch_size: args.batch,
        seed: args.seed,
        validate_every: args.validate_every,
        validation_frames: args.validation_frames,
        checkpoint_every: args.checkpoint_every,
        checkpoint: Some(ckpt.clone()),
        log: Some(log.clone()),
    };
    let bar = out.progress(args.steps, "steps");
    bar.set_position(trainer.steps_done());
    let mut last_val = String::from("-");
    let started = std::time::Instant::now();
    run(&mut trainer, &maker, &pools, &options, &mut |r| {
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
    })?;
    bar.finish_and_clear();
    let model = trainer.model();
    model.save(&args.out)?;
    let png = {
        let mut p = args.out.as_os_str().to_owned();
        p.push(".png");
        PathBuf::from(p)
    };
    // The model is saved: a picture that cannot be drawn is a note, not a failure.
    let drawn = sweeppose_render::curves::read_training_log(&log)
        .map_err(anyhow::Error::from)
        .and_then(|c| {
            sweeppose_render::curves::training_curves_png(&c, &args.out.display().to_string(), &png)
                .map_err(anyhow::Error::from)
        });
    if let Err(e) = drawn {
        out.note(&format!("note: no curves drawn: {e:#}"));
    }
    out.note(&format!(
        "wrote {} after {} steps in {:.0} s; log {} (curves {}), checkpoint {}",
        args.out.display(),
        trainer.steps_done(),
        started.elapsed().as_secs_f64(),
        log.display(),
        png.display(),
        ckpt.display()
    ));
    Ok(())
}
