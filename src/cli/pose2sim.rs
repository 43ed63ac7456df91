//! `sweeppose pose2sim TRIAL_DIR`: Pose2Sim's triangulation step, done by the
//! plane sweep. Reads the trial as Pose2Sim lays it out (settings, calibration
//! folder, `pose/`) and writes `pose-3d/*.trc` as Pose2Sim names them, so that
//! Pose2Sim's filtering, marker augmentation and kinematics run on them.

use super::args::{MethodArgs, TrackArgs, checkpoint_reader};
use super::output::Output;
use anyhow::Context;
use std::path::{Path, PathBuf};
use sweeppose_core::Options;
use sweeppose_io::pose2sim::{Progress, Settings, Trial, trial_input, triangulate};

#[derive(clap::Args)]
pub struct Args {
    /// The trial folder (with `pose/`; its settings and the session's
    /// calibration folder are found around it as Pose2Sim finds them).
    trial: PathBuf,
    #[command(flatten)]
    method: MethodArgs,
    /// `--fps`: the frame rate instead of the settings' `frame_rate`
    /// (needed where that is 'auto': sweeppose does not read the videos).
    #[command(flatten)]
    tracking: TrackArgs,
    /// Poses a track needs to be written as a person (default: half the
    /// trial's frames); shorter tracks are listed, not written.
    #[arg(long)]
    min_track_frames: Option<usize>,
    /// Folder for the TRC files (default: the trial's `pose-3d/`).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Instead of triangulating: calibrate the rig from the people in the
    /// trial's own `pose/` (intrinsics from the trial's calibration, camera
    /// poses solved, as `sweeppose calibrate`), and write it as
    /// `Calib_keypoints.toml` in the calibration folder, where Pose2Sim and
    /// the next `sweeppose pose2sim` take it (the newest file there).
    #[arg(long)]
    calibrate: bool,
    /// With --calibrate: write here instead.
    #[arg(long, requires = "calibrate")]
    calibrate_out: Option<PathBuf>,
}

impl Args {
    /// The method's options these flags ask for: a Pose2Sim trial is a
    /// whole recording (tracked and smoothed by default, people from tracks).
    pub fn options(&self) -> Options {
        self.tracking.apply(self.method.apply(Options::default()))
    }
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let trial = Trial::open(&args.trial)?;
    for n in &trial.notes {
        out.note(&format!("note: {n}"));
    }
    out.note(&format!(
        "trial {}: pose_model {}, multi_person {}, calibration {}",
        trial.name,
        trial.pose_model_name,
        trial.multi_person,
        trial.calibration.display()
    ));
    if args.calibrate {
        return calibrate_trial(&trial, args.calibrate_out.as_deref(), out);
    }
    let settings = Settings {
        fps: args.tracking.fps,
        min_track_frames: args.min_track_frames,
        out_dir: args.out_dir.clone(),
    };
    let (rate_hz, assumed) = trial.rate_hz(args.tracking.fps);
    if assumed {
        out.note(&format!(
            "note: frame_rate is 'auto' (read from the videos by Pose2Sim); {rate_hz} fps \
             assumed, as Pose2Sim does without videos; give --fps"
        ));
    }
    let bar = std::sync::OnceLock::new();
    let progress = |p: Progress| match p {
        Progress::Start { frames } => {
            let _ = bar.set(out.progress(frames as u64, "frames"));
        }
        Progress::Frame => {
            if let Some(b) = bar.get() {
                b.inc(1);
            }
        }
    };
    let done = triangulate(&trial, &args.options(), &settings, checkpoint_reader(), &progress)?;
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    for n in &done.notes {
        out.note(n);
    }
    let (written, min_frames, elapsed) = (&done.written, done.min_track_frames, done.seconds);
    for p in &written.persons {
        if let Some(file) = &p.file {
            let missing = if p.missing_markers.is_empty() {
                String::new()
            } else {
                format!("; never seen, left out: {}", p.missing_markers.join(", "))
            };
            let g = &p.gaps;
            out.note(&format!(
                "track {} ({} frames): {} (marker values interpolated {}, filled {}, empty {}{missing})",
                p.track_id,
                p.frames,
                file.display(),
                g.interpolated,
                g.filled,
                g.empty
            ));
        }
    }
    if !written.left_out.is_empty() {
        let list: Vec<String> = written
            .left_out
            .iter()
            .map(|p| match p.duplicate_of {
                Some(of) => {
                    format!("{} ({} frames, the same person as track {of})", p.track_id, p.frames)
                }
                None => format!("{} ({} frames)", p.track_id, p.frames),
            })
            .collect();
        out.note(&format!(
            "left out {} track(s) {}: {}",
            list.len(),
            if trial.multi_person {
                format!("under {min_frames} frames (--min-track-frames) or duplicates")
            } else {
                "besides the main person (multi_person = false)".to_string()
            },
            list.join(", ")
        ));
    }
    out.note(&format!(
        "{} frames in {:.1} s ({:.1} frames/s)",
        done.frames,
        elapsed,
        done.frames as f64 / elapsed.max(1e-9)
    ));
    Ok(())
}

/// `--calibrate`: the trial's rig from its people, written as Pose2Sim TOML.
fn calibrate_trial(trial: &Trial, to: Option<&Path>, out: Output) -> anyhow::Result<()> {
    use sweeppose_calib::{CalibrateOptions, calibrate};
    use sweeppose_io::calibration::{CalibrationFormat, write_calibration};
    let (cal, det) = trial_input(trial)?;
    out.note(&format!(
        "calibrating {} cameras from {} frames of {}",
        cal.rig.len(),
        det.frames.len(),
        trial.pose_dir.display()
    ));
    let found = calibrate(&cal.rig, &det.frames, &CalibrateOptions::default())
        .with_context(|| format!("calibrating from {}", trial.pose_dir.display()))?;
    for c in &found.report.cameras {
        out.note(&format!(
            "camera {}: median {:.2} px, p90 {:.2} px, {} frames",
            c.name, c.median_px, c.p90_px, c.frames
        ));
    }
    for w in &found.report.warnings {
        out.note(&format!("warning: {w}"));
    }
    found.report.check()?;
    let path = match to {
        Some(p) => p.to_path_buf(),
        None => trial.calibration.parent().map_or_else(
            || PathBuf::from("Calib_keypoints.toml"),
            |d| d.join("Calib_keypoints.toml"),
        ),
    };
    write_calibration(&path, &found.rig, CalibrationFormat::Pose2SimToml)?;
    out.note(&format!("wrote {} (scale from {})", path.display(), found.report.scale_from));
    Ok(())
}
