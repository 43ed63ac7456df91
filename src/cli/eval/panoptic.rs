//! `sweeppose eval panoptic`: a method on a CMU Panoptic sequence as
//! downloaded (`calibration_<seq>.json`, `hdPose3d_stage1_coco19/`), with the
//! ground truth projected into the chosen HD cameras plus noise standing in
//! for detections (there are no shipped Panoptic detections); prints AP at
//! 25/50/100/150 mm, MPJPE and recall as the release computes them.

use crate::cli::args::{CalibrationArgs, MethodArgs};
use crate::cli::output::{Output, print_report, run_pipeline};
use std::path::PathBuf;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_eval::panoptic::{PanopticResult, read_sequence_folder, score_sequence, test_frames};
use sweeppose_eval::synthetic::observation;

#[derive(clap::Args)]
pub struct PanopticArgs {
    /// The sequence folder: calibration_<seq>.json and hdPose3d_stage1_coco19/.
    #[arg(long)]
    data: PathBuf,
    /// Frames A..B (frame numbers of the body3DScene files).
    #[arg(long, value_parser = crate::cli::args::parse::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
    /// 2D noise of the projected ground truth: pixels per axis, or
    /// fitted:FILE (a `fit-noise` model, which brings its own failures).
    #[arg(long, default_value = "1", value_parser = crate::cli::args::parse::parse_noise)]
    noise: crate::cli::args::parse::Noise,
    /// Add the training's detector failures to the noise.
    #[arg(long)]
    detector_failures: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    calib: CalibrationArgs,
    #[command(flatten)]
    method: MethodArgs,
}

pub fn run(a: PanopticArgs, json: bool, out: Output) -> anyhow::Result<()> {
    let sequence = read_sequence_folder(&a.data, &a.calib.options(), a.frames.as_ref())?;
    let scene = SceneConfig {
        detector: a.noise.fitted(),
        ..observation(a.noise.pixels(), a.detector_failures)
    };
    let frames = test_frames(&sequence.rig, &sequence.frames, &scene, a.seed);
    let options = super::per_frame(&a.method);
    let pipeline = crate::cli::args::pipeline(&options, &sequence.rig)?;
    let (estimates, seconds) = run_pipeline(&pipeline, &frames, out)?;
    let report = score_sequence(&estimates, &sequence.frames);
    let result = PanopticResult::new(&sequence, options.method_name(), &report, seconds);
    print_report(&result, json)
}
