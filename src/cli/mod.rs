//! Command-line interface: one file per subcommand, the argument groups they
//! share in [`args`], what they print through [`output`]. This file only
//! dispatches. Only this layer prints and chooses exit codes; errors reach
//! the user as one line each.

mod args;
mod bench;
mod builtin;
mod calibrate;
mod cameras;
mod demo;
mod detections;
mod eval;
mod fit_noise;
mod infer;
mod output;
mod plot;
mod pose2sim;
mod render;
mod stream;
#[cfg(feature = "train")]
mod train;

use clap::{Parser, Subcommand};
use output::Output;
use std::process::ExitCode;

/// Multi-view multi-person 3D human pose by plane sweep stereo.
#[derive(Parser)]
#[command(name = "sweeppose", version, about, long_about = None)]
struct Cli {
    /// No progress bars or messages on stderr (errors are still printed).
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the whole pipeline on built-in data: no arguments needed.
    Demo(demo::Args),
    /// Print a calibration as JSON (mm) so it can be checked.
    Cameras(cameras::Args),
    /// Solve every camera's pose from the people in the detections (no board).
    Calibrate(calibrate::Args),
    /// Read 2D detections for a rig, print a summary, optionally convert to JSON Lines.
    Detections(detections::Args),
    /// Estimate 3D poses from calibrated 2D detections.
    Infer(infer::Args),
    /// Evaluate predictions with the published protocols.
    Eval(eval::Args),
    /// Fit a detector error model on real detections against 3D ground truth.
    FitNoise(fit_noise::Args),
    /// Train PoseNet and JointNet on synthetic scenes from MoCap.
    #[cfg(feature = "train")]
    Train(train::Args),
    /// Estimate 3D poses frame by frame from detection JSON Lines on stdin.
    Stream(stream::Args),
    /// Pose2Sim's triangulation step on a Pose2Sim trial folder: pose/ in, pose-3d/*.trc out.
    Pose2sim(pose2sim::Args),
    /// Draw one frame of a poses file as a PNG: 3D view and reprojections per camera.
    Render(render::Args),
    /// Draw a training log as curves (PNG).
    Plot(plot::Args),
    /// Measure the inference engine per kernel, and whole frames.
    Bench(bench::Args),
}

pub fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let out = Output { quiet: cli.quiet };
    let result = match cli.command {
        Command::Demo(args) => demo::run(args, out),
        Command::Cameras(args) => cameras::run(args, out),
        Command::Calibrate(args) => calibrate::run(args, out),
        Command::Detections(args) => detections::run(args, out),
        Command::Infer(args) => infer::run(args, out),
        Command::Eval(args) => eval::run(args, out),
        Command::FitNoise(args) => fit_noise::run(args, out),
        #[cfg(feature = "train")]
        Command::Train(args) => train::run_train(args, out),
        Command::Stream(args) => stream::run(args, out),
        Command::Pose2sim(args) => pose2sim::run(args, out),
        Command::Render(args) => render::run(args, out),
        Command::Plot(args) => plot::run(args, out),
        Command::Bench(args) => bench::run(args, out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Ends the process quietly where stdout's reader has gone (`sweeppose bench
/// --json | head -c 100`): `println!` panics on a closed pipe, and a closed
/// pipe is the reader's choice, not an error of ours.
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if message.contains("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info)
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;
    use sweeppose_core::Options;

    fn parse(args: &[&str]) -> Command {
        Cli::try_parse_from(std::iter::once("sweeppose").chain(args.iter().copied()))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .command
    }

    /// What each front end of a whole run and of a stream asks for when no
    /// flag is given is the library's `Options::default()`, read from it
    /// rather than restated.
    #[test]
    fn every_subcommand_s_default_options_are_the_librarys() {
        Cli::command().debug_assert();
        let io = ["--calibration", "c.json", "--detections", "d", "--out", "o.jsonl"];
        let Command::Infer(infer) = parse(&[&["infer"][..], &io].concat()) else { unreachable!() };
        assert_eq!(infer.options(), Options::default());
        let Command::Stream(stream) = parse(&["stream", "--calibration", "c.json"]) else {
            unreachable!()
        };
        assert_eq!(stream.options(), Options::default());
        let Command::Pose2sim(p2s) = parse(&["pose2sim", "trial"]) else { unreachable!() };
        assert_eq!(p2s.options(), Options::default());
        // A flag changes its field and no other.
        let flags =
            ["--fusion-threshold", "60", "--no-refine", "--per-frame", "--kernel", "portable"];
        let Command::Infer(infer) = parse(&[&["infer"][..], &io, &flags].concat()) else {
            unreachable!()
        };
        let want = Options {
            fusion_threshold: Some(60.0),
            refine: Some(false),
            kernel: Some(sweeppose_core::Kernel::Portable),
            ..Options::default().per_frame()
        };
        assert_eq!(infer.options(), want);
    }
}
