//! A whole training session, as `sweeppose train` runs it: rigs and MoCap
//! read, pose pools and the batch maker built, a fresh trainer or one
//! resumed from the checkpoint, [`crate::run::run`] to the last step, and
//! the model written.
//!
//! Beside the model file `<out>` a session keeps `<out>.ckpt` (the
//! checkpoint, written every `checkpoint_every` steps and at the end) and
//! `<out>.csv` (the log). It never prints: what a front end may want to show
//! comes through the [`Progress`] callback.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::adam::AdamSettings;
use crate::data::{BatchMaker, RigSource, StageError};
use crate::nets::BurnModel;
use crate::run::{RunError, RunOptions, StepReport, run};
use crate::step::Trainer;
use sweeppose_core::config::SweepConfig;
use sweeppose_core::nets::ModelError;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::rigs::RandomRigConfig;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_io::ReadError;
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::mocap::pool::{Pools, build_pools};
use sweeppose_io::mocap::read_motion_dir;

/// The rigs to train for.
#[derive(Debug, Clone, PartialEq)]
pub enum Rigs {
    /// The rig of one calibration file (a rig-specific model).
    Calibration { path: PathBuf, options: CalibrationOptions },
    /// Random rigs (a generic model for any rig).
    Random(RandomRigConfig),
}

/// Everything a training session needs.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    pub rigs: Rigs,
    /// MoCap folders, searched recursively.
    pub mocap: Vec<PathBuf>,
    /// Motions whose name contains one of these go to validation.
    pub hold_out: Vec<String>,
    /// Poses kept per second of motion.
    pub pose_rate: f64,
    /// The model file to write; the checkpoint and log go beside it.
    pub out: PathBuf,
    pub steps: u64,
    pub seed: u64,
    pub batch_size: usize,
    /// Continue from the checkpoint beside `out` if there is one.
    pub resume: bool,
    /// Validate every this many steps (and at the end); 0: only at the end.
    pub validate_every: u64,
    pub validation_frames: usize,
    /// Checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    /// People per scene and the floor they stand on.
    pub scene: SceneConfig,
    /// The method settings the networks are trained for (D, D_rel, sigmas,
    /// score function, soft-argmax).
    pub sweep: SweepConfig,
    /// Channels of the networks' hidden layers.
    pub hidden: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Decay lr along a cosine over all steps down to `lr * final_lr_ratio`;
    /// 1 keeps it constant (the release).
    pub final_lr_ratio: f64,
    /// Saved in the model file, for the record.
    pub training_command: String,
}

/// What a session reports while it runs, in this order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress<'a> {
    /// A note from reading the calibration.
    CalibrationNote(&'a str),
    /// The pose pools, built.
    Pools(&'a Pools),
    /// Training continues from the checkpoint at this step.
    Resumed { checkpoint: &'a Path, step: u64 },
    /// The first step is about to run; `step` steps are done already.
    Started { step: u64, steps: u64 },
    /// A step is done.
    Step(&'a StepReport),
}

/// Where a finished session left its files.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub model: PathBuf,
    pub checkpoint: PathBuf,
    pub log: PathBuf,
    pub steps_done: u64,
    /// Wall time of the training loop and the model's save.
    pub seconds: f64,
}

/// Why a session stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{0}")]
    Options(&'static str),
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("setting up the rig for training: {0}")]
    Rig(#[from] StageError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Run(#[from] RunError),
}

/// `<out>` with `suffix` appended to its file name (`model.safetensors` ->
/// `model.safetensors.ckpt`).
pub fn beside(out: &Path, suffix: &str) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(suffix);
    PathBuf::from(p)
}

impl TrainOptions {
    /// The checkpoint beside the model file.
    pub fn checkpoint_path(&self) -> PathBuf {
        beside(&self.out, ".ckpt")
    }

    /// The CSV log beside the model file.
    pub fn log_path(&self) -> PathBuf {
        beside(&self.out, ".csv")
    }

    /// Rejects settings no session can run with.
    pub fn check(&self) -> Result<(), TrainError> {
        if self.batch_size == 0 || self.steps == 0 {
            return Err(TrainError::Options("the batch size and the step count must be positive"));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(TrainError::Options("the learning rate must be a positive number"));
        }
        if !(0.0..=1.0).contains(&self.final_lr_ratio) {
            return Err(TrainError::Options("the final learning-rate ratio must lie in 0..1"));
        }
        Ok(())
    }

    /// Adam's settings: the lr, with the cosine decay over all steps unless
    /// the ratio is 1.
    pub fn adam(&self) -> AdamSettings {
        AdamSettings {
            lr: self.lr,
            decay_steps: if self.final_lr_ratio == 1.0 { 0 } else { self.steps },
            final_lr_ratio: self.final_lr_ratio,
            ..AdamSettings::default()
        }
    }

    /// The options of the training loop.
    fn run_options(&self) -> RunOptions {
        RunOptions {
            steps: self.steps,
            batch_size: self.batch_size,
            seed: self.seed,
            validate_every: self.validate_every,
            validation_frames: self.validation_frames,
            checkpoint_every: self.checkpoint_every,
            checkpoint: Some(self.checkpoint_path()),
            log: Some(self.log_path()),
        }
    }
}

/// The rig source of `rigs`, reading a calibration.
fn rig_source(rigs: &Rigs, progress: &mut dyn FnMut(Progress)) -> Result<RigSource, ReadError> {
    Ok(match rigs {
        Rigs::Calibration { path, options } => {
            let cal = read_calibration(path, options)?;
            for n in &cal.notes {
                progress(Progress::CalibrationNote(n));
            }
            RigSource::Fixed(cal.rig)
        }
        Rigs::Random(config) => RigSource::Random(config.clone()),
    })
}

/// The pose pools from every motion in the MoCap folders.
fn pools(options: &TrainOptions) -> Result<Pools, ReadError> {
    let mut motions = Vec::new();
    for dir in &options.mocap {
        motions.extend(read_motion_dir(dir)?);
    }
    Ok(build_pools(&motions, &options.hold_out, options.pose_rate))
}

/// The trainer resumed from the checkpoint (with `resume` and a checkpoint
/// on disk), else a fresh COCO-17 model seeded with `seed`.
fn trainer(
    options: &TrainOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<Trainer, TrainError> {
    let checkpoint = options.checkpoint_path();
    if options.resume && checkpoint.exists() {
        let t = Trainer::load_checkpoint(&checkpoint)?;
        progress(Progress::Resumed { checkpoint: &checkpoint, step: t.steps_done() });
        return Ok(t);
    }
    let mut model =
        BurnModel::new(options.seed, Skeleton::Coco17, options.hidden, options.sweep.clone());
    model.training_command = options.training_command.clone();
    Ok(Trainer::with_adam(model, options.adam()))
}

/// Runs a training session (module doc) and writes the model to `options.out`.
pub fn train(
    options: &TrainOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<Outcome, TrainError> {
    options.check()?;
    let rigs = rig_source(&options.rigs, progress)?;
    let pools = pools(options)?;
    progress(Progress::Pools(&pools));
    let maker = BatchMaker::new(options.sweep.clone(), options.scene.clone(), rigs)?;
    let mut trainer = trainer(options, progress)?;
    progress(Progress::Started { step: trainer.steps_done(), steps: options.steps });
    let started = Instant::now();
    run(&mut trainer, &maker, &pools, &options.run_options(), &mut |r| {
        progress(Progress::Step(r))
    })?;
    trainer.model().save(&options.out)?;
    Ok(Outcome {
        model: options.out.clone(),
        checkpoint: options.checkpoint_path(),
        log: options.log_path(),
        steps_done: trainer.steps_done(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(out: &Path) -> TrainOptions {
        TrainOptions {
            rigs: Rigs::Random(RandomRigConfig::default()),
            mocap: Vec::new(),
            hold_out: Vec::new(),
            pose_rate: 10.0,
            out: out.to_path_buf(),
            steps: 10,
            seed: 0,
            batch_size: 4,
            resume: false,
            validate_every: 0,
            validation_frames: 1,
            checkpoint_every: 5,
            scene: SceneConfig::default(),
            sweep: SweepConfig::default(),
            hidden: 8,
            lr: 1e-4,
            final_lr_ratio: 1.0,
            training_command: "test".into(),
        }
    }

    #[test]
    fn files_go_beside_the_model() {
        let o = options(Path::new("dir/m.safetensors"));
        assert_eq!(o.checkpoint_path(), Path::new("dir/m.safetensors.ckpt"));
        assert_eq!(o.log_path(), Path::new("dir/m.safetensors.csv"));
        let r = o.run_options();
        assert_eq!(r.checkpoint.as_deref(), Some(Path::new("dir/m.safetensors.ckpt")));
        assert_eq!(r.log.as_deref(), Some(Path::new("dir/m.safetensors.csv")));
        assert_eq!((r.steps, r.batch_size, r.checkpoint_every), (10, 4, 5));
    }

    #[test]
    fn the_lr_decays_only_below_a_ratio_of_one() {
        let mut o = options(Path::new("m"));
        assert_eq!(o.adam().decay_steps, 0);
        assert_eq!(o.adam().lr_at(1), o.adam().lr_at(10));
        o.final_lr_ratio = 0.1;
        assert_eq!(o.adam().decay_steps, 10);
        assert!((o.adam().lr_at(11) - 1e-5).abs() < 1e-15);
    }

    #[test]
    fn settings_no_session_runs_with_are_errors_before_any_work() {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("m.safetensors");
        let bad = [
            TrainOptions { steps: 0, ..options(&out) },
            TrainOptions { batch_size: 0, ..options(&out) },
            TrainOptions { lr: 0.0, ..options(&out) },
            TrainOptions { lr: f64::NAN, ..options(&out) },
            TrainOptions { final_lr_ratio: 1.5, ..options(&out) },
        ];
        for o in bad {
            let mut events = 0;
            let err = train(&o, &mut |_| events += 1).expect_err("rejected");
            assert!(matches!(err, TrainError::Options(_)), "{err}");
            assert_eq!(events, 0);
        }
        assert!(!out.exists());
    }

    #[test]
    fn a_session_without_poses_stops_with_the_empty_pool_error() {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("m.safetensors");
        let mut pools_seen = None;
        let err = train(&options(&out), &mut |p| {
            if let Progress::Pools(pools) = p {
                pools_seen = Some(pools.train.len());
            }
        })
        .expect_err("no MoCap, no training");
        assert!(matches!(err, TrainError::Run(RunError::EmptyPool)), "{err}");
        assert_eq!(pools_seen, Some(0));
        assert!(!out.exists());
    }
}
