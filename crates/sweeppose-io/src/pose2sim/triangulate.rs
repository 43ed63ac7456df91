//! Pose2Sim's triangulation step done by the plane sweep, as one workflow:
//! the trial's calibration and `pose/` read, the method run over the whole
//! recording with the caller's [`Options`] (at the trial's frame rate), and
//! the persons written as the trial's TRC files. `sweeppose pose2sim` and
//! Python's `sweeppose.pose2sim.triangulate` both call [`triangulate`], so
//! that they cannot drift apart.

use std::path::PathBuf;

use sweeppose_core::options::{CheckpointReader, Options, OptionsError};

use super::{Trial, Written, default_min_track_frames, write_trcs};
use crate::ReadError;
use crate::calibration::{Calibration, CalibrationOptions, read_calibration};
use crate::detections::{DetectionOptions, read_detections};
use sweeppose_core::pose::Detections;

/// What the trial's settings do not decide, or the caller overrides.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Settings {
    /// Frame rate, Hz, instead of the settings' `frame_rate` (needed where
    /// that is 'auto': sweeppose does not read the videos).
    pub fps: Option<f64>,
    /// Poses a track needs to be written as a person (default: half the
    /// trial's frames).
    pub min_track_frames: Option<usize>,
    /// Folder for the TRC files (default: the trial's `pose-3d/`).
    pub out_dir: Option<PathBuf>,
}

/// Where a run is, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// The detections are read: this many frames to go.
    Start { frames: usize },
    /// One more frame estimated (from any thread).
    Frame,
}

/// What [`triangulate`] did.
#[derive(Debug, Clone)]
pub struct Triangulated {
    /// Frames estimated.
    pub frames: usize,
    /// The frame rate used, Hz, and whether it was assumed ('auto' and no
    /// `fps` given).
    pub rate_hz: f64,
    pub rate_assumed: bool,
    /// The fewest poses a written person has.
    pub min_track_frames: usize,
    /// Where the files went.
    pub out_dir: PathBuf,
    /// The files, and the tracks left out.
    pub written: Written,
    /// Seconds the method took (reading and writing not counted).
    pub seconds: f64,
    /// The calibration's notes and the rig's warnings, for the user.
    pub notes: Vec<String>,
}

/// Why a trial cannot be triangulated.
#[derive(Debug, thiserror::Error)]
pub enum TriangulateError {
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Options the method refuses, or a frame it refuses
    /// ([`OptionsError::Pipeline`]).
    #[error(transparent)]
    Options(#[from] OptionsError),
    #[error(
        "options without tracking (--per-frame, track=False): Pose2Sim's files hold one person each, made from tracks"
    )]
    Untracked,
    #[error("{}: no frames to triangulate", dir.display())]
    NoFrames { dir: PathBuf },
    #[error("writing the TRC files of {}: {source}", dir.display())]
    Write { dir: PathBuf, source: std::io::Error },
}

/// The trial's calibration and its `pose/` detections (the settings'
/// `pose_model` and `frame_range`), as every step on a trial reads them.
///
/// # Errors
/// The calibration or detections cannot be read; no frames.
pub fn trial_input(trial: &Trial) -> Result<(Calibration, Detections), TriangulateError> {
    let cal = read_calibration(&trial.calibration, &CalibrationOptions::default())?;
    let input = DetectionOptions {
        skeleton: Some(trial.pose_model),
        frames: trial.frame_range.map(|(s, e)| s..=e - 1),
        ..DetectionOptions::default()
    };
    let det = read_detections(&trial.pose_dir, &cal.rig, &input)?;
    if det.frames.is_empty() {
        return Err(TriangulateError::NoFrames { dir: trial.pose_dir.clone() });
    }
    Ok((cal, det))
}

/// Triangulates `trial` with `options` (their `fps` set to the trial's
/// rate), writing its TRC files; see the module doc.
///
/// # Errors
/// Options without tracking; the calibration or detections cannot be read;
/// no frames; options the method refuses; files that cannot be written.
pub fn triangulate(
    trial: &Trial,
    options: &Options,
    settings: &Settings,
    checkpoint: Option<CheckpointReader<'_>>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Triangulated, TriangulateError> {
    if !options.track {
        return Err(TriangulateError::Untracked);
    }
    let (rate_hz, rate_assumed) = trial.rate_hz(settings.fps);
    let (cal, det) = trial_input(trial)?;
    let options = Options { fps: rate_hz, ..options.clone() };
    let mut notes = cal.notes.clone();
    notes.extend(cal.rig.warnings().into_iter().map(|w| format!("warning: {w}")));
    let pipeline = options.pipeline_with(cal.rig, checkpoint)?;
    progress(Progress::Start { frames: det.frames.len() });
    let started = std::time::Instant::now();
    // Pose2Sim's markers need the input's own joints (heels, toes, neck,
    // head), which the network's COCO-17 poses lack: the output skeleton's
    // default, the input's.
    let (frames, skeleton) =
        pipeline.run_detections(&det, &|| progress(Progress::Frame)).map_err(OptionsError::from)?;
    let seconds = started.elapsed().as_secs_f64();
    let min_track_frames =
        settings.min_track_frames.unwrap_or(default_min_track_frames(frames.len()));
    let out_dir = settings.out_dir.clone().unwrap_or_else(|| trial.output_dir());
    let written = write_trcs(trial, &frames, skeleton, rate_hz, min_track_frames, &out_dir)
        .map_err(|source| TriangulateError::Write { dir: trial.dir.clone(), source })?;
    Ok(Triangulated {
        frames: frames.len(),
        rate_hz,
        rate_assumed,
        min_track_frames,
        out_dir,
        written,
        seconds,
        notes,
    })
}
