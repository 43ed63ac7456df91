//! Lifts a file of 2D detections to 3D with the library alone (no CLI):
//!
//! ```sh
//! cargo run --release --example lift -- CALIBRATION DETECTIONS [SKELETON] [OPTIONS.json] > poses.jsonl
//! ```
//!
//! Any calibration and detections format `sweeppose infer` reads (decided by
//! content; SKELETON names the detector's joint set where the joint count
//! does not, e.g. body25b); the default [`Options`] (the shipped generic
//! model, people tracked and smoothed over the run); JSON Lines on stdout in
//! the detections' joint set, the same bytes as
//! `sweeppose infer --out poses.jsonl` (or `--model models/generic.safetensors`).
//! OPTIONS.json, where given, holds the [`Options`] fields to change, by the
//! names the CLI's flags and Python's keywords use (`{"fusion_threshold": 60,
//! "track": false}` is `--fusion-threshold 60 --per-frame`).

use std::io::Write;
use std::path::Path;

use sweeppose_core::{Options, Pipeline, Skeleton};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::detections::{DetectionOptions, read_detections};
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (calibration, detections, rest) = match args.as_slice() {
        [c, d, rest @ ..] if rest.len() <= 2 => (c, d, rest),
        _ => return Err("usage: lift CALIBRATION DETECTIONS [SKELETON] [OPTIONS.json]".into()),
    };
    let (skeleton, options) = match rest {
        [] => (None, Options::default()),
        [one] if one.ends_with(".json") => (None, read_options(one)?),
        [s] => (Some(s.parse::<Skeleton>()?), Options::default()),
        [s, o, ..] => (Some(s.parse::<Skeleton>()?), read_options(o)?),
    };
    let rig = read_calibration(Path::new(calibration), &Default::default())?.rig;
    let input = DetectionOptions { skeleton, ..Default::default() };
    let det = read_detections(Path::new(detections), &rig, &input)?;
    let pipeline = Pipeline::new(rig, &options)?;
    // The method works in COCO-17; the detector's other joints (feet, neck)
    // are triangulated beside them.
    let (poses, skeleton) = pipeline.run_detections(&det, &|| {})?;
    let mut out = JsonlWriter::new(std::io::stdout().lock());
    for frame in poses {
        out.write_frame(&frame, skeleton)?;
    }
    out.finish()?;
    std::io::stdout().flush()?;
    Ok(())
}

/// Options from a JSON file: the fields it names, the defaults for the rest.
fn read_options(path: &str) -> Result<Options, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    Ok(serde_json::from_str(&text).map_err(|e| format!("{path}: {e}"))?)
}
