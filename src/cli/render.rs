//! `sweeppose render`: one frame of a poses file as a PNG (3D view plus one
//! panel per camera with the 2D detections and the reprojected skeletons), and
//! with `--rerun` the whole file as a rerun recording.

use super::args::DetectionArgs;
use super::args::RigArgs;
use super::output::Output;
use anyhow::bail;
use std::path::PathBuf;
use sweeppose_core::pose::Frame;
use sweeppose_io::detections::read_detections;
use sweeppose_io::output::jsonl::read_poses;
use sweeppose_render::{RenderOptions, frame_png};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    rig: RigArgs,
    /// 3D poses (JSON Lines, as `infer` writes them).
    #[arg(long)]
    poses: PathBuf,
    /// 2D detections to draw in grey under the reprojections (any detection format).
    #[arg(long)]
    detections: Option<PathBuf>,
    #[command(flatten)]
    input: DetectionArgs,
    /// The frame number to draw (as in the poses file, not a line number).
    #[arg(long)]
    frame: u64,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Width of one camera panel, px.
    #[arg(long, default_value_t = RenderOptions::default().panel_width)]
    panel_width: u32,
    /// Also write every frame as a rerun recording (.rrd); needs `--features rerun`.
    #[arg(long)]
    rerun: Option<PathBuf>,
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    // Settled before any reading, so a missing feature costs the user nothing.
    if args.rerun.is_some() && !cfg!(feature = "rerun") {
        bail!(
            "--rerun needs a sweeppose built with the rerun feature: \
             cargo build --release --features rerun"
        );
    }
    let cal = args.rig.read(out)?;
    let poses = read_poses(&args.poses)?;
    let Some(frame3d) = poses.iter().find(|f| f.number == args.frame) else {
        let have = match (poses.first(), poses.last()) {
            (Some(a), Some(b)) => format!("{} frames, {}..{}", poses.len(), a.number, b.number),
            _ => "no frames".to_string(),
        };
        bail!("{}: no frame {} ({have})", args.poses.display(), args.frame);
    };
    let detections = match &args.detections {
        Some(path) => {
            let mut options = args.input.options();
            // The picture needs one frame; the recording needs them all.
            if args.rerun.is_none() {
                options.frames = Some(args.frame..=args.frame);
            }
            let det = read_detections(path, &cal.rig, &options)?;
            for (from, to) in &det.camera_map {
                if from != to {
                    out.note(&format!("camera map: {from} -> {to}"));
                }
            }
            Some((path, det))
        }
        None => None,
    };
    let det_frame: Option<&Frame> = match &detections {
        Some((path, det)) => {
            let f = det.frames.iter().find(|f| f.number == args.frame);
            if f.is_none() {
                out.note(&format!(
                    "note: {} has no frame {}; the panels show no detections",
                    path.display(),
                    args.frame
                ));
            }
            f
        }
        None => None,
    };
    let options = RenderOptions { panel_width: args.panel_width, ..RenderOptions::default() };
    frame_png(&args.out, &cal.rig, frame3d, det_frame, &options)?;
    out.note(&format!(
        "wrote {} (frame {}, {} poses, {} cameras)",
        args.out.display(),
        frame3d.number,
        frame3d.poses.len(),
        cal.rig.len()
    ));
    if let Some(rrd) = &args.rerun {
        write_rerun(rrd, &cal.rig, &poses, detections.as_ref().map(|(_, d)| d), out)?;
    }
    Ok(())
}

#[cfg(feature = "rerun")]
fn write_rerun(
    path: &std::path::Path,
    rig: &sweeppose_core::rig::Rig,
    poses: &[sweeppose_core::pose::Frame3d],
    detections: Option<&sweeppose_core::pose::Detections>,
    out: Output,
) -> anyhow::Result<()> {
    use anyhow::Context;
    let frames = detections.map(|d| d.frames.as_slice()).unwrap_or(&[]);
    sweeppose_render::rerun_export::write_recording(path, rig, poses, frames)
        .with_context(|| format!("writing {}", path.display()))?;
    out.note(&format!("wrote {} ({} frames)", path.display(), poses.len()));
    Ok(())
}

#[cfg(not(feature = "rerun"))]
fn write_rerun(
    path: &std::path::Path,
    _: &sweeppose_core::rig::Rig,
    _: &[sweeppose_core::pose::Frame3d],
    _: Option<&sweeppose_core::pose::Detections>,
    _: Output,
) -> anyhow::Result<()> {
    // Unreachable in practice: `run` refuses --rerun up front in this build.
    bail!("{}: this build has no rerun support (--features rerun)", path.display())
}
