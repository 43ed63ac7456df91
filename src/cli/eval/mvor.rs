//! `sweeppose eval mvor`: a method on MVOR (`../shared/data/mvor`: a real
//! operating room, 3 cameras, OpenPose detections, manual upper-body 3D) beside
//! the triangulation baseline, scored per number of people in the frame
//! (`sweeppose_eval::mvor`). Frames are sampled, not video: each is estimated
//! on its own.

use crate::cli::args::{MethodArgs, pipeline};
use crate::cli::output::{Output, print_report, run_pipeline};
use std::path::PathBuf;
use sweeppose_core::{Method, Options};
use sweeppose_eval::mvor::{MvorTable, score};
use sweeppose_io::mvor::{read_calibration, read_detections, read_ground_truth};

#[derive(clap::Args)]
pub struct MvorArgs {
    /// The MVOR folder: camma_mvor_2018.json and the detections.
    #[arg(long)]
    data: PathBuf,
    /// Detections: a file, or the name of one in the folder (openpose_kps.json,
    /// rtpose_kps.json).
    #[arg(long, default_value = "openpose_kps.json")]
    detections: PathBuf,
    #[command(flatten)]
    method: MethodArgs,
}

pub fn run(a: MvorArgs, json: bool, out: Output) -> anyhow::Result<()> {
    let annotations = a.data.join("camma_mvor_2018.json");
    let rig = read_calibration(&annotations)?;
    let truth = read_ground_truth(&annotations)?;
    let detections =
        if a.detections.exists() { a.detections.clone() } else { a.data.join(&a.detections) };
    let frames: Vec<_> = read_detections(&detections, &rig)?.into_iter().map(|(_, f)| f).collect();
    out.note(&format!(
        "mvor: {} frames with 3D truth, {} with detections in {}",
        truth.len(),
        frames.len(),
        detections.display()
    ));
    let options = super::per_frame(&a.method);
    let mut runs = vec![options.clone()];
    if options.method != Method::Triangulation {
        runs.push(Options { method: Method::Triangulation, ..Options::default().per_frame() });
    }
    let mut results = Vec::new();
    for options in &runs {
        let (estimates, _) = run_pipeline(&pipeline(options, &rig)?, &frames, out)?;
        results.push(score(&options.method_name(), &truth, &estimates));
    }
    let name = detections.file_name().map_or_else(String::new, |n| n.to_string_lossy().into());
    print_report(&MvorTable { detections: name, results }, json)
}
