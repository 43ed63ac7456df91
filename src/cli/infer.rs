//! `sweeppose infer`: detections + calibration -> 3D poses per frame, written
//! as JSON Lines, CSV or TRC by the extension of `--out`, optionally tracked.
//! The poses are in the input's joint set by default (`--output-skeleton
//! input`: the method's COCO-17 poses completed by the core's
//! `full_skeleton` stage), or in COCO-17 as the method makes them. Every
//! flag of the method maps onto the core's `Options`, whose defaults these are.

use super::args::{DetectionArgs, MethodArgs, RigArgs, TrackArgs};
use super::output::{Output, run_detections};
use anyhow::Context;
use std::path::PathBuf;
use sweeppose_core::options::{Options, OutputSkeleton};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_io::detections::read_detections;
use sweeppose_io::output::trc::{TrcOptions, TrcUnits};
use sweeppose_io::output::{OutputFormat, write_poses};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    rig: RigArgs,
    /// 2D detections (OpenPose folder, release .pkl/.json, COCO results, .jsonl).
    #[arg(long)]
    detections: PathBuf,
    #[command(flatten)]
    input: DetectionArgs,
    #[command(flatten)]
    method: MethodArgs,
    #[command(flatten)]
    tracking: TrackArgs,
    /// TRC length unit: m (what OpenSim reads) or mm.
    #[arg(long, default_value_t = TrcOptions::default().units)]
    trc_units: TrcUnits,
    /// TRC axes as Pose2Sim and OpenSim take them, Y up: (X, Y, Z) = world
    /// (y, z, x). The default; kept for the scripts that ask for it.
    #[arg(long, conflicts_with = "trc_z_up")]
    trc_y_up: bool,
    /// TRC axes as the world's, Z up, instead of Y up.
    #[arg(long)]
    trc_z_up: bool,
    /// TRC marker names and order as Pose2Sim's skeleton of the output's
    /// joint set has them (`RHip`, ..., `LWrist`; BODY_25B: 21 markers, no
    /// eyes or ears) instead of sweeppose's joint names.
    #[arg(long)]
    trc_pose2sim_markers: bool,
    /// Output file: .jsonl, .csv, .trc or .c3d (with --track, one .trc or .c3d per track).
    #[arg(long)]
    out: PathBuf,
    /// Joint set of the output: `input`, the detections' own (BODY_25B's feet,
    /// neck and head triangulated beside the method's 17 joints), or
    /// `coco17`, the method's joints alone.
    #[arg(long, default_value_t = Options::default().output_skeleton, value_parser = clap::builder::ValueParser::new(str::parse::<OutputSkeleton>))]
    output_skeleton: OutputSkeleton,
}

impl Args {
    /// The method's options these flags ask for.
    pub fn options(&self) -> Options {
        let options = self.tracking.apply(self.method.apply(Options::default()));
        Options { output_skeleton: self.output_skeleton, ..options }
    }
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    // Before any work: an output nobody can write is known from its name.
    let format = OutputFormat::from_path(&args.out).map_err(anyhow::Error::msg)?;
    let cal = args.rig.read(out)?;
    let det = read_detections(&args.detections, &cal.rig, &args.input.options())?;
    for (from, to) in &det.camera_map {
        if from != to {
            out.note(&format!("camera map: {from} -> {to}"));
        }
    }
    let options = args.options();
    let pipeline = super::args::pipeline(&options, &cal.rig)?;
    let (frames, skeleton, elapsed) = run_detections(&pipeline, &det, out)?;
    let tracking = pipeline.tracking();
    let trc = TrcOptions {
        rate_hz: options.fps,
        units: args.trc_units,
        y_up: !args.trc_z_up,
        per_track: tracking.is_some(),
        pose2sim_markers: args.trc_pose2sim_markers,
    };
    let written = write_poses(&args.out, format, trc, &frames, skeleton)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let people: usize = frames.iter().map(|f| f.poses.len()).sum();
    let tracks = frames
        .iter()
        .flat_map(|f| f.poses.iter().filter_map(|p| p.track_id))
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    // COCO-17 output is named as it always was: only another set is said.
    let joint_set =
        if skeleton == Skeleton::Coco17 { String::new() } else { format!(" ({skeleton})") };
    out.note(&format!(
        "wrote {} frames, {} poses{joint_set}{} to {} ({:.1} frames/s)",
        frames.len(),
        people,
        if tracking.is_some() { format!(", {tracks} tracks") } else { String::new() },
        names.join(", "),
        frames.len() as f64 / elapsed.max(1e-9)
    ));
    Ok(())
}
