//! `sweeppose detections PATH --calibration F`: reads detections, prints a
//! summary, and with `--out frames.jsonl` writes them as sweeppose JSON Lines.

use super::{CalibrationArgs, Output};
use anyhow::Context;
use std::path::PathBuf;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::detections::{DetectionFormat, DetectionOptions, read_detections};

#[derive(clap::Args)]
pub struct Args {
    /// Detections: OpenPose folder, release .pkl/.json, COCO results .json, or .jsonl.
    path: PathBuf,
    /// The rig the detections belong to.
    #[arg(long)]
    calibration: PathBuf,
    #[command(flatten)]
    calib: CalibrationArgs,
    #[command(flatten)]
    input: DetectionArgs,
    /// Write the detections as sweeppose JSON Lines.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Detection options shared by every subcommand that reads detections
/// (defaults: `DetectionOptions::default()`).
#[derive(clap::Args, Debug, Clone)]
pub struct DetectionArgs {
    /// Detection format: auto, openpose, release, coco, jsonl.
    #[arg(long, default_value_t = DetectionOptions::default().format)]
    pub format: DetectionFormat,
    /// Detector joint set: coco17, coco18, body25, body25b, halpe26.
    #[arg(long)]
    pub skeleton: Option<Skeleton>,
    /// Input camera names to rig camera names: folder=name,...
    #[arg(long, value_delimiter = ',', value_parser = parse_pair)]
    pub camera_map: Vec<(String, String)>,
    /// COCO results: pattern of file_name with {camera} and {frame}.
    #[arg(long)]
    pub coco_pattern: Option<String>,
    /// Frames A..B (inclusive).
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<std::ops::RangeInclusive<u64>>,
    /// A view with more 2D poses than this in one frame is refused.
    #[arg(long, default_value_t = DetectionOptions::default().max_persons)]
    pub max_persons: usize,
}

impl DetectionArgs {
    pub fn options(&self) -> DetectionOptions {
        DetectionOptions {
            format: self.format,
            skeleton: self.skeleton,
            camera_map: self.camera_map.clone(),
            coco_pattern: self.coco_pattern.clone(),
            frames: self.frames.clone(),
            max_persons: self.max_persons,
        }
    }
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (a, b) = s.split_once('=').ok_or_else(|| format!("'{s}' is not folder=name"))?;
    Ok((a.trim().to_string(), b.trim().to_string()))
}

pub fn parse_range(s: &str) -> Result<std::ops::RangeInclusive<u64>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("'{s}' is not A..B"))?;
    let a: u64 = a.trim().parse().map_err(|_| format!("'{s}': bad start"))?;
    let b: u64 = b.trim().trim_start_matches('=').parse().map_err(|_| format!("'{s}': bad end"))?;
    if b < a {
        return Err(format!("'{s}': end before start"));
    }
    Ok(a..=b)
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let cal = read_calibration(&args.calibration, &args.calib.options())?;
    for n in &cal.notes {
        out.note(&format!("note: {n}"));
    }
    let det = read_detections(&args.path, &cal.rig, &args.input.options())?;
    for (from, to) in &det.camera_map {
        if from != to {
            out.note(&format!("camera map: {from} -> {to}"));
        }
    }
    let mut per_camera = vec![0usize; cal.rig.len()];
    for f in &det.frames {
        for (c, v) in f.views.iter().enumerate() {
            per_camera[c] += v.len();
        }
    }
    println!(
        "{} frames ({}), skeleton {} -> coco17",
        det.frames.len(),
        match (det.frames.first(), det.frames.last()) {
            (Some(a), Some(b)) => format!("{}..{}", a.number, b.number),
            _ => "none".to_string(),
        },
        det.source_skeleton
    );
    for (cam, n) in cal.rig.cameras.iter().zip(&per_camera) {
        println!("camera {}: {} poses", cam.name, n);
    }
    if let Some(path) = args.out {
        let file =
            std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        sweeppose_io::detections::jsonl::write(&mut w, &cal.rig, &det.frames)
            .with_context(|| format!("writing {}", path.display()))?;
        out.note(&format!("wrote {}", path.display()));
    }
    Ok(())
}
