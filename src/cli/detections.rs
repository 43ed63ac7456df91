//! `sweeppose detections PATH --calibration F`: reads detections, prints a
//! summary, and with `--out frames.jsonl` writes them as sweeppose JSON Lines.

use super::args::{DetectionArgs, RigArgs};
use super::output::Output;
use anyhow::Context;
use std::path::PathBuf;
use sweeppose_io::detections::read_detections;

#[derive(clap::Args)]
pub struct Args {
    /// Detections: OpenPose folder, release .pkl/.json, COCO results .json, or .jsonl.
    path: PathBuf,
    #[command(flatten)]
    rig: RigArgs,
    #[command(flatten)]
    input: DetectionArgs,
    /// Write the detections as sweeppose JSON Lines.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let cal = args.rig.read(out)?;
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
