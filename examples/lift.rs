//! Lifts a file of 2D detections to 3D with the library alone (no CLI):
//!
//! ```sh
//! cargo run --release --example lift -- CALIBRATION DETECTIONS [SKELETON] > poses.jsonl
//! ```
//!
//! Any calibration and detections format `sweeppose infer` reads (decided by
//! content; SKELETON names the detector's joint set where the joint count
//! does not, e.g. body25b); the shipped generic model; JSON Lines on stdout in
//! the detections' joint set, the same bytes as
//! `sweeppose infer --model models/generic.safetensors --out poses.jsonl`.

use std::io::Write;
use std::path::Path;

use sweeppose_core::{FullSkeletonConfig, Model, Pipeline, Skeleton};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::detections::{DetectionOptions, read_detections};
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (calibration, detections, skeleton) = match args.as_slice() {
        [c, d] => (c, d, None),
        [c, d, s] => (c, d, Some(s.parse::<Skeleton>()?)),
        _ => return Err("usage: lift CALIBRATION DETECTIONS [SKELETON]".into()),
    };
    let rig = read_calibration(Path::new(calibration), &Default::default())?.rig;
    let options = DetectionOptions { skeleton, ..Default::default() };
    let det = read_detections(Path::new(detections), &rig, &options)?;
    let model = Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/models/generic.safetensors"))?;
    let pipeline = Pipeline::builder(rig).model(model).build()?;
    // The method works in COCO-17; the detector's other joints (feet, neck)
    // are triangulated beside them.
    let poses = pipeline.run(&det.frames)?;
    let skeleton = det.source_skeleton;
    let poses = if skeleton == Skeleton::Coco17 {
        poses
    } else {
        let config = FullSkeletonConfig::default();
        pipeline.full_skeleton(skeleton, &det.source_frames, poses, &config)?
    };
    let mut out = JsonlWriter::new(std::io::stdout().lock());
    for frame in poses {
        out.write_frame(&frame, skeleton)?;
    }
    out.finish()?;
    std::io::stdout().flush()?;
    Ok(())
}
