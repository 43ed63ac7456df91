//! The training loop: batches -> steps -> validation, checkpoints and a log.
//!
//! The loop never prints; it reports each step through a callback, so the
//! CLI can drive a progress bar and tests can stay silent. Batches are a pure
//! function of (seed, step) and the checkpoint holds the whole optimiser
//! state, so a run stopped and resumed gives the same weights as one that
//! never stopped.

use super::data::BatchMaker;
use super::step::Trainer;
use crate::nets::BurnModel;
use std::io::Write;
use std::path::{Path, PathBuf};
use sweeppose_core::estimate::{Estimator, Workspace};
use sweeppose_core::pose::{Frame, Joints, mpjpe_mm};
use sweeppose_core::rig::Rig;
use sweeppose_io::mocap::pool::Pools;

/// How long and how to train.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    pub steps: u64,
    pub batch_size: usize,
    pub seed: u64,
    /// Validate every this many steps (and at the end).
    pub validate_every: u64,
    pub validation_frames: usize,
    /// Write the checkpoint every this many steps (and at the end).
    pub checkpoint_every: u64,
    pub checkpoint: Option<PathBuf>,
    /// CSV log, appended to on resume.
    pub log: Option<PathBuf>,
}

/// What one step reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    pub step: u64,
    pub steps: u64,
    pub person_loss_mm: f64,
    pub relative_loss_mm: f64,
    /// Present on validation steps.
    pub validation: Option<Validation>,
}

/// Validation figures of the full pipeline on the fixed validation set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Validation {
    /// Mean per-joint error of the fused pose nearest each true person, mm
    /// (people with no fused pose within 500 mm are not counted here).
    pub mpjpe_mm: f64,
    /// Share of true people with a fused pose within 500 mm.
    pub recall_500: f64,
}

/// Why training stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("the training pool is empty: no MoCap pose to place in scenes")]
    EmptyPool,
    #[error("writing {}: {source}", path.display())]
    Log { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Checkpoint(#[from] sweeppose_core::nets::ModelError),
}

/// Runs the current model over a validation set.
pub fn validate(model: &BurnModel, set: &[(Rig, Frame, Vec<Joints>)]) -> Validation {
    let (mut sum, mut found, mut total) = (0.0, 0usize, 0usize);
    let mut ws = Workspace::default();
    for (rig, frame, people) in set {
        let Ok(estimator) = Estimator::new(rig, model.config.clone(), model.clone()) else {
            continue;
        };
        let out = estimator.estimate(frame, &mut ws);
        for truth in people {
            total += 1;
            let best = out.poses.iter().map(|p| mpjpe_mm(truth, p)).fold(f64::INFINITY, f64::min);
            if best < 500.0 {
                sum += best;
                found += 1;
            }
        }
    }
    Validation {
        mpjpe_mm: if found == 0 { f64::NAN } else { sum / found as f64 },
        recall_500: if total == 0 { 0.0 } else { found as f64 / total as f64 },
    }
}

fn append_log(path: &Path, line: &str, header: bool) -> Result<(), RunError> {
    let wrap = |source| RunError::Log { path: path.to_path_buf(), source };
    let fresh = !path.exists();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path).map_err(wrap)?;
    if fresh && header {
        writeln!(f, "step,person_loss_mm,relative_loss_mm,val_mpjpe_mm,val_recall_500")
            .map_err(wrap)?;
    }
    writeln!(f, "{line}").map_err(wrap)
}

/// Cuts the log back to the steps the trainer has done: a run killed after
/// its last checkpoint logged steps the resumed run will do again, and may
/// have left half a line. A fresh run (step 0) starts a fresh log.
fn trim_log(path: &Path, steps_done: u64) -> Result<(), RunError> {
    let wrap = |source| RunError::Log { path: path.to_path_buf(), source };
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(wrap(e)),
    };
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.split_inclusive('\n').enumerate() {
        // Only whole lines, and only steps done.
        let whole = line.ends_with('\n');
        let step = line.split(',').next().and_then(|s| s.trim().parse::<u64>().ok());
        if whole && (i == 0 && step.is_none() || step.is_some_and(|s| s <= steps_done)) {
            kept.push_str(line);
        }
    }
    if kept.len() == text.len() {
        return Ok(());
    }
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, kept).map_err(wrap)?;
    std::fs::rename(&tmp, path).map_err(wrap)
}

/// Trains from the trainer's current step up to `options.steps`.
pub fn run(
    trainer: &mut Trainer,
    maker: &BatchMaker,
    pools: &Pools,
    options: &RunOptions,
    report: &mut dyn FnMut(&StepReport),
) -> Result<(), RunError> {
    if pools.train.is_empty() {
        return Err(RunError::EmptyPool);
    }
    let val_pool = if pools.validation.is_empty() { &pools.train } else { &pools.validation };
    let val_set = maker.validation_set(val_pool, options.seed, options.validation_frames);
    if let Some(log) = &options.log {
        trim_log(log, trainer.steps_done())?;
    }
    while trainer.steps_done() < options.steps {
        let step = trainer.steps_done();
        let batch = maker.batch(&pools.train, options.seed, step, options.batch_size);
        let losses = trainer.step(&batch);
        let done = trainer.steps_done();
        let last = done >= options.steps;
        let validation = (last
            || (options.validate_every > 0 && done.is_multiple_of(options.validate_every)))
        .then(|| validate(&trainer.model(), &val_set));
        let r = StepReport {
            step: done,
            steps: options.steps,
            person_loss_mm: f64::from(losses.person_mm),
            relative_loss_mm: f64::from(losses.relative_mm),
            validation,
        };
        if let Some(log) = &options.log {
            let (m, rc) = validation.map_or((String::new(), String::new()), |v| {
                (format!("{:.2}", v.mpjpe_mm), format!("{:.4}", v.recall_500))
            });
            append_log(
                log,
                &format!("{done},{:.3},{:.3},{m},{rc}", r.person_loss_mm, r.relative_loss_mm),
                true,
            )?;
        }
        let checkpoint_now =
            last || (options.checkpoint_every > 0 && done.is_multiple_of(options.checkpoint_every));
        if let Some(path) = options.checkpoint.as_ref().filter(|_| checkpoint_now) {
            trainer.save_checkpoint(path)?;
        }
        report(&r);
    }
    Ok(())
}
