//! `sweeppose eval mvor`: a method on MVOR (`../shared/data/mvor`: a real
//! operating room, 3 cameras, OpenPose detections, manual upper-body 3D) beside
//! the triangulation baseline, scored per number of people in the frame
//! (`sweeppose_eval::mvor`). The method runs as `infer` would, tracked by
//! default, on frames numbered by when they were taken (`mvor::read_moments`):
//! MVOR's frames are sampled, a median of 75 s apart, and the tracker must see
//! that. Beside it: the same options each frame on its own, and the baseline.

use crate::cli::args::{MethodArgs, TrackArgs, pipeline};
use crate::cli::output::{Output, print_report, run_pipeline};
use std::path::PathBuf;
use sweeppose_core::{Method, Options};
use sweeppose_eval::mvor::{MvorTable, score};
use sweeppose_io::mvor::{
    RATE_HZ, read_calibration, read_detections, read_ground_truth, read_moments,
};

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
    #[command(flatten)]
    track: TrackArgs,
}

pub fn run(a: MvorArgs, json: bool, out: Output) -> anyhow::Result<()> {
    let annotations = a.data.join("camma_mvor_2018.json");
    let rig = read_calibration(&annotations)?;
    let truth = read_ground_truth(&annotations)?;
    let detections =
        if a.detections.exists() { a.detections.clone() } else { a.data.join(&a.detections) };
    let mut frames: Vec<_> =
        read_detections(&detections, &rig)?.into_iter().map(|(_, f)| f).collect();
    out.note(&format!(
        "mvor: {} frames with 3D truth, {} with detections in {}",
        truth.len(),
        frames.len(),
        detections.display()
    ));
    // Each frame numbered by its moment for the run, and back for scoring.
    let moments = read_moments(&annotations)?;
    let mut numbers = std::collections::HashMap::new();
    for f in &mut frames {
        let moment = *moments.get(&f.number).ok_or_else(|| {
            anyhow::anyhow!("{}: frame {} has no time stamp", annotations.display(), f.number)
        })?;
        numbers.insert(moment, f.number);
        f.number = moment;
    }
    let mut options = a.track.apply(a.method.apply(Options::default()));
    options.fps = a.track.fps.unwrap_or(RATE_HZ);
    let mut runs = vec![options.clone()];
    if options != options.clone().per_frame() {
        runs.push(options.clone().per_frame());
    }
    if options.method != Method::Triangulation {
        runs.push(Options { method: Method::Triangulation, ..Options::default().per_frame() });
    }
    let mut results = Vec::new();
    for options in &runs {
        let (mut estimates, _) = run_pipeline(&pipeline(options, &rig)?, &frames, out)?;
        for e in &mut estimates {
            e.number = numbers[&e.number];
        }
        let name = if options.track && options.method != Method::Triangulation {
            options.method_name()
        } else {
            format!("{}, per frame", options.method_name())
        };
        results.push(score(&name, &truth, &estimates));
    }
    let name = detections.file_name().map_or_else(String::new, |n| n.to_string_lossy().into());
    print_report(&MvorTable { detections: name, results }, json)
}
