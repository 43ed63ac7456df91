//! `sweeppose eval`: the benchmark tables.

mod calibration;
mod depth;
mod mvor;
mod panoptic;
mod suite;

use crate::cli::args::{MethodArgs, SceneArgs, pipeline, scene_set};
use crate::cli::output::{Output, print_report, run_pipeline};
use anyhow::Context;
use std::path::PathBuf;
use sweeppose_core::Options;
use sweeppose_eval::benchmark::{EVALUATED_ACTORS, read_actors_gt};
use sweeppose_eval::kernels::compare_kernels;
use sweeppose_eval::pcp::{BenchmarkResult, Dataset, PcpTable, evaluate};
use sweeppose_eval::synthetic::{SyntheticResult, SyntheticScore};
use sweeppose_eval::trc::{TrcError, TrcOptions, compare_trc};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::output::jsonl::read_poses;

#[derive(clap::Args)]
pub struct Args {
    /// Print the result as one JSON document instead of a Markdown table.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Score a predictions file (JSON Lines) against Shelf/Campus ground truth.
    Pcp(PcpArgs),
    /// Score a method on synthetic scenes of held-out MoCap people in a rig.
    Synthetic(Box<SyntheticArgs>),
    /// Compare a poses file with a reference TRC file (e.g. Pose2Sim's triangulation).
    Trc(TrcArgs),
    /// Run a method on Campus as downloaded (a folder) and print its PCP table.
    Campus(Box<BenchmarkArgs>),
    /// Run a method on Shelf as downloaded (a folder) and print its PCP table.
    Shelf(Box<BenchmarkArgs>),
    /// Run a method on a CMU Panoptic sequence (projected ground truth plus
    /// noise as detections) and print AP, MPJPE and recall.
    Panoptic(Box<panoptic::PanopticArgs>),
    /// How often the person depth (the first stage) lands within a threshold
    /// of the truth, per model, on synthetic scenes; a table and a PNG curve.
    DepthRecall(Box<depth::DepthRecallArgs>),
    /// Run a method on MVOR (a real operating room, 3 cameras; its folder as
    /// published) beside the triangulation baseline: MPJPE, PCP and recall per
    /// number of people.
    Mvor(Box<mvor::MvorArgs>),
    /// Candidate settings on every set with a reference (real Campus, its
    /// camera pairs, MVOR, the Pose2Sim demo; synthetic people on every rig
    /// with the fitted detector noise, with and without swaps and wrong-person
    /// joints): each set's change against the first candidate, and the worst.
    Suite(Box<suite::SuiteArgs>),
    /// The rig calibration (`sweeppose calibrate`) on synthetic scenes of
    /// every rig, 2 to 8 cameras, 1 to 6 people, the fitted detector: rotation
    /// and centre errors against the truth.
    Calibration(Box<calibration::CalibrationArgs>),
}

#[derive(clap::Args)]
struct TrcArgs {
    /// Predictions, sweeppose JSON Lines.
    #[arg(long)]
    pred: PathBuf,
    /// The reference, one person's markers (OpenPose/Pose2Sim or COCO-17 names).
    #[arg(long)]
    reference: PathBuf,
    /// The TRC is in Pose2Sim's Y-up axes: (X, Y, Z) = world (y, z, x).
    #[arg(long)]
    y_up: bool,
    /// Frame number of TRC row `Frame#` is `Frame#` + this (Pose2Sim: -1).
    #[arg(long, default_value_t = TrcOptions::default().frame_offset, allow_hyphen_values = true)]
    frame_offset: i64,
}

#[derive(clap::Args)]
struct BenchmarkArgs {
    /// The dataset folder: calibration_<name>.json, actorsGT.mat and the
    /// detections (pred_<name>_maskrcnn_hrnet_coco.pkl, or .json).
    #[arg(long)]
    data: PathBuf,
    /// Detections to use instead of the folder's.
    #[arg(long)]
    detections: Option<PathBuf>,
    #[command(flatten)]
    method: MethodArgs,
    /// Frames A..B instead of the protocol's test frames.
    #[arg(long, value_parser = crate::cli::args::parse::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
    /// Also write the poses (JSON Lines).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SyntheticArgs {
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Also run the model on this engine kernel (e.g. avx512bf16), every
    /// other option the same, and report how far its per-view joints move
    /// from the first run's.
    #[arg(long, value_parser = crate::cli::args::parse::parse_kernel)]
    compare_kernel: Option<sweeppose_core::Kernel>,
}

#[derive(clap::Args)]
struct PcpArgs {
    /// shelf or campus (decides the head rule and the test frames).
    #[arg(long)]
    dataset: Dataset,
    /// actorsGT.mat.
    #[arg(long)]
    gt: PathBuf,
    /// Predictions, sweeppose JSON Lines.
    #[arg(long)]
    pred: PathBuf,
    /// Frames A..B instead of the protocol's test frames.
    #[arg(long, value_parser = crate::cli::args::parse::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
}

/// The options `method` asks for, each frame on its own: the protocols
/// score frames, and synthetic scenes are independent frames with nothing
/// to track between them.
fn per_frame(method: &MethodArgs) -> Options {
    method.apply(Options::default().per_frame())
}

/// `options` on `kernel`: every other option carried.
fn on_kernel(options: &Options, kernel: sweeppose_core::Kernel) -> Options {
    Options { kernel: Some(kernel), ..options.clone() }
}

fn run_synthetic(a: SyntheticArgs, json: bool, out: Output) -> anyhow::Result<()> {
    let options = per_frame(&a.method);
    let scenes = scene_set(&a.scene, out)?;
    let pipeline = pipeline(&options, &scenes.rig)?;
    let frames: Vec<_> = scenes.frames.iter().map(|f| f.frame.clone()).collect();
    let (estimates, elapsed) = run_pipeline(&pipeline, &frames, out)?;
    let mut score = SyntheticScore::default();
    for (f, e) in scenes.frames.iter().zip(&estimates) {
        score.add_frame(&f.people, &e.poses);
    }
    let rig_name = a.scene.options().rig_name();
    let mut result = SyntheticResult::new(rig_name, options.method_name(), &score, elapsed);
    if let Some(kernel) = a.compare_kernel {
        // The same options on the other kernel: only the kernel differs.
        anyhow::ensure!(
            options.method == sweeppose_core::Method::Sweep,
            "--compare-kernel compares a model's engine kernels; not for --no-model or --triangulate"
        );
        let other = crate::cli::args::pipeline(&on_kernel(&options, kernel), &scenes.rig)?;
        result.kernels = Some(compare_kernels(&pipeline, &other, &scenes.frames)?);
    }
    print_report(&result, json)
}

fn run_benchmark(
    dataset: Dataset,
    a: BenchmarkArgs,
    json: bool,
    out: Output,
) -> anyhow::Result<()> {
    use sweeppose_eval::benchmark::{BenchmarkFolder, FolderError, evaluated_frames, in_ranges};
    use sweeppose_io::detections::{DetectionOptions, read_detections};
    let folder = BenchmarkFolder::locate(dataset, &a.data, a.detections.as_deref()).map_err(
        |e| match e {
            FolderError::NoDetections { .. } => anyhow::anyhow!("{e}; give --detections"),
            e => e.into(),
        },
    )?;
    let cal = read_calibration(&folder.calibration, &Default::default())?;
    let gt = read_actors_gt(&folder.ground_truth)?;
    let ranges = evaluated_frames(dataset, a.frames.as_ref());
    let det = read_detections(&folder.detections, &cal.rig, &DetectionOptions::default())?;
    let frames: Vec<_> = det.frames.into_iter().filter(|f| in_ranges(&ranges, f.number)).collect();
    out.note(&format!(
        "{}: {} of the evaluated frames have detections in {}",
        dataset.name(),
        frames.len(),
        folder.detections.display()
    ));
    let options = per_frame(&a.method);
    let (poses, elapsed) = run_pipeline(&pipeline(&options, &cal.rig)?, &frames, out)?;
    if let Some(path) = &a.out {
        use sweeppose_io::output::{OutputFormat, trc::TrcOptions, write_poses};
        let coco = sweeppose_core::skeleton::Skeleton::Coco17;
        write_poses(path, OutputFormat::Jsonl, TrcOptions::default(), &poses, coco)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let report = evaluate(dataset, &gt, &poses, &ranges, EVALUATED_ACTORS);
    let result = BenchmarkResult {
        method: options.method_name(),
        frames_run: frames.len(),
        frames_per_second: frames.len() as f64 / elapsed.max(1e-9),
        pcp: PcpTable::from(&report),
    };
    print_report(&result, json)
}

fn run_trc(a: TrcArgs, json: bool, out: Output) -> anyhow::Result<()> {
    use sweeppose_io::output::trc::read_trc;
    let trc = read_trc(&a.reference)?;
    let pred = read_poses(&a.pred)?;
    let name =
        a.reference.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let options = TrcOptions { y_up: a.y_up, frame_offset: a.frame_offset };
    let result = compare_trc(&name, &trc, &pred, &options).map_err(|e| match e {
        TrcError::TooFewMarkers { .. } => anyhow::anyhow!("{}: {e}", a.reference.display()),
        TrcError::NothingCompared => anyhow::anyhow!(
            "no frame of {} has a pose in {} to compare (check --frame-offset and --y-up)",
            a.reference.display(),
            a.pred.display()
        ),
    })?;
    out.note(&format!("comparing {} joints: {}", result.markers.len(), result.markers.join(", ")));
    print_report(&result, json)
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let json = args.json;
    match args.what {
        What::Trc(a) => run_trc(a, json, out),
        What::Campus(a) => run_benchmark(Dataset::Campus, *a, json, out),
        What::Shelf(a) => run_benchmark(Dataset::Shelf, *a, json, out),
        What::Synthetic(a) => run_synthetic(*a, json, out),
        What::Panoptic(a) => panoptic::run(*a, json, out),
        What::DepthRecall(a) => depth::run(*a, json, out),
        What::Mvor(a) => mvor::run(*a, json, out),
        What::Suite(a) => suite::run(*a, json, out),
        What::Calibration(a) => calibration::run(*a, json, out),
        What::Pcp(a) => {
            let gt = read_actors_gt(&a.gt)?;
            let pred = read_poses(&a.pred)?;
            let frames = sweeppose_eval::benchmark::evaluated_frames(a.dataset, a.frames.as_ref());
            let report = evaluate(a.dataset, &gt, &pred, &frames, EVALUATED_ACTORS);
            if report.frames_without_predictions > 0 {
                out.note(&format!(
                    "note: {} of {} evaluated frames have no line in {} (counted as no detection)",
                    report.frames_without_predictions,
                    report.frames,
                    a.pred.display()
                ));
            }
            print_report(&PcpTable::from(&report), json)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Flags {
        #[command(flatten)]
        method: MethodArgs,
    }

    /// `--compare-kernel` runs the same set-up on another kernel: every
    /// option the first run was given, `--joint-views` among them.
    #[test]
    fn the_compared_kernel_carries_every_other_option() {
        let flags = [
            "x",
            "--model",
            "shelf",
            "--joint-views",
            "2",
            "--fusion-threshold",
            "80",
            "--no-refine",
            "--min-views",
            "1",
            "--depth-range",
            "1000..9000",
            "--kernel",
            "avx2",
        ];
        let options = per_frame(&Flags::try_parse_from(flags).unwrap().method);
        let other = on_kernel(&options, sweeppose_core::Kernel::Portable);
        assert_eq!(other.kernel, Some(sweeppose_core::Kernel::Portable));
        assert_eq!(Options { kernel: options.kernel, ..other.clone() }, options);
        assert_eq!(other.joint_views, Some(2));
        let rig = sweeppose_core::test_support::shelf_rig();
        let a = pipeline(&Options { kernel: None, ..options }, &rig).unwrap();
        let b = pipeline(&other, &rig).unwrap();
        assert_eq!(a.config(), b.config(), "the same sweep on both kernels");
    }
}
