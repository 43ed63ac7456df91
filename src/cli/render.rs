//! `sweeppose render`: one frame of a poses file as a PNG (3D view plus one
//! panel per camera with the 2D detections and the reprojected skeletons), and
//! with `--rerun` the whole file as a rerun recording. With `--rig`, the rig
//! instead: every camera from above and from the side, with the poses of every
//! frame between them, to check a calibration.

use super::args::DetectionArgs;
use super::args::RigArgs;
use super::output::Output;
use anyhow::bail;
use nalgebra::Point3;
use std::path::PathBuf;
use sweeppose_core::pose::{Frame, Frame3d};
use sweeppose_io::detections::read_detections;
use sweeppose_io::output::jsonl::read_poses;
use sweeppose_render::{RenderOptions, RigOptions, frame_png, render_rig, write_png};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    rig: RigArgs,
    /// Draw the rig instead of a frame: every camera (position, frustum, name)
    /// from above and from the side, with the poses of all frames of `--poses`
    /// (optional here) between them.
    #[arg(long = "rig")]
    rig_picture: bool,
    /// 3D poses (JSON Lines, as `infer` writes them).
    #[arg(long, required_unless_present = "rig_picture")]
    poses: Option<PathBuf>,
    /// 2D detections to draw in grey under the reprojections (any detection format).
    #[arg(long, conflicts_with = "rig_picture")]
    detections: Option<PathBuf>,
    #[command(flatten)]
    input: DetectionArgs,
    /// The frame number to draw (as in the poses file, not a line number).
    #[arg(long, required_unless_present = "rig_picture", conflicts_with = "rig_picture")]
    frame: Option<u64>,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Width of one camera panel, px.
    #[arg(long, default_value_t = RenderOptions::default().panel_width)]
    panel_width: u32,
    /// Also write every frame as a rerun recording (.rrd); needs `--features rerun`.
    #[arg(long, conflicts_with = "rig_picture")]
    rerun: Option<PathBuf>,
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    if args.rig_picture {
        return run_rig(&args, out);
    }
    // Clap requires both without --rig; this only keeps a misuse from panicking.
    let (Some(poses_path), Some(frame_number)) = (args.poses.clone(), args.frame) else {
        bail!("--poses and --frame are needed to draw a frame (or --rig to draw the rig)");
    };
    // Settled before any reading, so a missing feature costs the user nothing.
    if args.rerun.is_some() && !cfg!(feature = "rerun") {
        bail!(
            "--rerun needs a sweeppose built with the rerun feature: \
             cargo build --release --features rerun"
        );
    }
    let cal = args.rig.read(out)?;
    let poses = read_poses(&poses_path)?;
    let Some(frame3d) = poses.iter().find(|f| f.number == frame_number) else {
        let have = match (poses.first(), poses.last()) {
            (Some(a), Some(b)) => format!("{} frames, {}..{}", poses.len(), a.number, b.number),
            _ => "no frames".to_string(),
        };
        bail!("{}: no frame {frame_number} ({have})", poses_path.display());
    };
    let detections = match &args.detections {
        Some(path) => {
            let mut options = args.input.options();
            // The picture needs one frame; the recording needs them all.
            if args.rerun.is_none() {
                options.frames = Some(frame_number..=frame_number);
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
            let f = det.frames.iter().find(|f| f.number == frame_number);
            if f.is_none() {
                out.note(&format!(
                    "note: {} has no frame {}; the panels show no detections",
                    path.display(),
                    frame_number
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

/// `render --rig`: the rig from above and from the side, with the poses of
/// every frame of `--poses` when given.
fn run_rig(args: &Args, out: Output) -> anyhow::Result<()> {
    let cal = args.rig.read(out)?;
    let people = match &args.poses {
        Some(path) => {
            let people = people_of(&read_poses(path)?);
            if people.is_empty() {
                out.note(&format!(
                    "note: {} has no poses; the picture shows the cameras alone",
                    path.display()
                ));
            }
            people
        }
        None => Vec::new(),
    };
    let rendered = render_rig(&cal.rig, &people, &RigOptions::default())?;
    write_png(&args.out, &rendered.image)?;
    let layout = &rendered.layout;
    let mut what = format!("{} cameras", cal.rig.len());
    if !people.is_empty() {
        let frames = people_frames(&people);
        what += &format!(", {} poses in {frames} frames", people.len());
        if layout.dot_frames.len() < frames {
            what += &format!(" (joints of {} of them drawn)", layout.dot_frames.len());
        }
        let skeletons: Vec<String> = layout.skeletons.iter().map(|s| s.0.to_string()).collect();
        what += &format!(", skeletons of frames {}", skeletons.join(", "));
    }
    out.note(&format!("wrote {} ({what})", args.out.display()));
    Ok(())
}

/// Every pose of `frames` as `(frame number, COCO-17 joints)`, a joint of
/// confidence 0 (not placed) as `None`.
fn people_of(frames: &[Frame3d]) -> Vec<(u64, [Option<Point3<f64>>; 17])> {
    frames
        .iter()
        .flat_map(|f| f.poses.iter().map(move |p| (f.number, p)))
        .map(|(number, pose)| {
            let joints = std::array::from_fn(|j| {
                pose.keypoints
                    .get(j)
                    .filter(|k| k.confidence > 0.0)
                    .map(|k| Point3::new(k.x, k.y, k.z))
            });
            (number, joints)
        })
        .collect()
}

/// How many distinct frames `people` come from.
fn people_frames(people: &[(u64, [Option<Point3<f64>>; 17])]) -> usize {
    let mut frames: Vec<u64> = people.iter().map(|p| p.0).collect();
    frames.sort_unstable();
    frames.dedup();
    frames.len()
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(args: &[&str]) -> Result<Args, clap::Error> {
        Cli::try_parse_from(std::iter::once("render").chain(args.iter().copied())).map(|c| c.args)
    }

    #[test]
    fn rig_needs_no_frame_nor_poses_and_a_frame_needs_both() {
        let rig = parse(&["--rig", "--calibration", "c.json", "--out", "r.png"]).unwrap();
        assert!(rig.rig_picture && rig.poses.is_none() && rig.frame.is_none());
        let with_poses =
            ["--rig", "--calibration", "c.json", "--poses", "p.jsonl", "--out", "r.png"];
        assert_eq!(parse(&with_poses).unwrap().poses, Some(PathBuf::from("p.jsonl")));
        // Without --rig, a frame needs --poses and --frame.
        assert!(parse(&["--calibration", "c.json", "--out", "f.png"]).is_err());
        assert!(
            parse(&["--calibration", "c.json", "--poses", "p.jsonl", "--out", "f.png"]).is_err()
        );
        let frame =
            ["--calibration", "c.json", "--poses", "p.jsonl", "--frame", "3", "--out", "f.png"];
        assert_eq!(parse(&frame).unwrap().frame, Some(3));
        // What --rig does not use is refused, not silently ignored.
        let both = ["--rig", "--calibration", "c.json", "--frame", "3", "--out", "r.png"];
        assert!(parse(&both).is_err());
    }
}
