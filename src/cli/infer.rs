//! `sweeppose infer`: detections + calibration -> 3D poses per frame (JSON Lines).

use super::detections::DetectionArgs;
use super::{CalibrationArgs, Output};
use anyhow::{Context, bail};
use rayon::prelude::*;
use std::path::PathBuf;
use sweeppose::config::SweepConfig;
use sweeppose::estimate::{DepthReader, Estimator, LearningFree, Workspace};
use sweeppose::io::calibration::read_calibration;
use sweeppose::io::detections::read_detections;
use sweeppose::io::output::PoseWriter;
use sweeppose::io::output::jsonl::JsonlWriter;
use sweeppose::nets::Model;
use sweeppose::pose::{Frame, Frame3d};
use sweeppose::skeleton::Skeleton;

#[derive(clap::Args)]
pub struct Args {
    /// The rig's calibration file.
    #[arg(long)]
    calibration: PathBuf,
    #[command(flatten)]
    calib: CalibrationArgs,
    /// 2D detections (OpenPose folder, release .pkl/.json, COCO results, .jsonl).
    #[arg(long)]
    detections: PathBuf,
    #[command(flatten)]
    input: DetectionArgs,
    /// The trained model (safetensors) whose networks read the depths.
    #[arg(long, conflicts_with = "no_model")]
    model: Option<PathBuf>,
    /// Run without networks: depths at the argmax of the score volumes.
    #[arg(long)]
    no_model: bool,
    /// Person depth range in mm, A..B (default: derived from the rig).
    #[arg(long, value_parser = parse_range_mm)]
    depth_range: Option<[f64; 2]>,
    /// Fusion distance threshold, mm.
    #[arg(long)]
    fusion_threshold: Option<f64>,
    /// Keep people seen by at least this many target cameras (1 keeps all).
    #[arg(long)]
    min_views: Option<usize>,
    /// Output file (.jsonl).
    #[arg(long)]
    out: PathBuf,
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

/// Runs every frame through the estimator, in parallel, in frame order.
fn estimate_all<R: DepthReader + Sync>(
    estimator: Estimator<'_, R>,
    frames: &[Frame],
    out: Output,
) -> anyhow::Result<Vec<Frame3d>> {
    for (cam, planes) in estimator.rig().cameras.iter().zip(estimator.person_planes()) {
        out.note(&format!(
            "camera {}: person depth planes {:.0}..{:.0} mm ({} planes{})",
            cam.name,
            planes.first_mm,
            planes.last_mm,
            planes.count,
            if estimator.config().depth_range_mm.is_some() { "" } else { ", derived from the rig" }
        ));
    }
    let bar = out.progress(frames.len() as u64, "frames");
    let result = frames
        .par_iter()
        .map_init(Workspace::default, |ws, frame| {
            let f = estimator.estimate(frame, ws);
            bar.inc(1);
            f
        })
        .collect();
    bar.finish_and_clear();
    Ok(result)
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let model = match (&args.model, args.no_model) {
        (Some(path), _) => Some(Model::load(path)?),
        (None, true) => None,
        (None, false) => bail!("give --model FILE, or --no-model for the learning-free mode"),
    };
    let cal = read_calibration(&args.calibration, &args.calib.options())?;
    for n in &cal.notes {
        out.note(&format!("note: {n}"));
    }
    let det = read_detections(&args.detections, &cal.rig, &args.input.options())?;
    for (from, to) in &det.camera_map {
        if from != to {
            out.note(&format!("camera map: {from} -> {to}"));
        }
    }
    let mut config = SweepConfig { depth_range_mm: args.depth_range, ..SweepConfig::default() };
    if let Some(t) = args.fusion_threshold {
        config.fusion.threshold_mm = t;
    }
    if let Some(m) = args.min_views {
        config.fusion.min_views = m.max(1);
    }
    let started = std::time::Instant::now();
    let frames = match model {
        Some(m) => estimate_all(Estimator::new(&cal.rig, config, m)?, &det.frames, out)?,
        None => estimate_all(Estimator::new(&cal.rig, config, LearningFree)?, &det.frames, out)?,
    };
    let elapsed = started.elapsed().as_secs_f64();
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut writer = JsonlWriter::new(std::io::BufWriter::new(file));
    for f in &frames {
        writer
            .write_frame(f, Skeleton::Coco17)
            .with_context(|| format!("writing {}", args.out.display()))?;
    }
    writer.finish().with_context(|| format!("writing {}", args.out.display()))?;
    let people: usize = frames.iter().map(|f| f.poses.len()).sum();
    out.note(&format!(
        "wrote {} frames, {} poses to {} ({:.1} frames/s)",
        frames.len(),
        people,
        args.out.display(),
        frames.len() as f64 / elapsed.max(1e-9)
    ));
    Ok(())
}
