//! Lifts a file of 2D detections to 3D with the library alone (no CLI):
//!
//! ```sh
//! cargo run --release --example lift -- CALIBRATION DETECTIONS [SKELETON] > poses.jsonl
//! ```
//!
//! Any calibration and detections format `sweeppose infer` reads (decided by
//! content; SKELETON names the detector's joint set where the joint count
//! does not, e.g. body25b); the shipped generic model; JSON Lines on stdout, the same bytes
//! as `sweeppose infer --model models/generic.safetensors --out poses.jsonl`.

use std::io::Write;
use std::path::Path;

use sweeppose_core::{Model, Pipeline, Skeleton};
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
    let frames = read_detections(Path::new(detections), &rig, &options)?.frames;
    let model = Model::load(concat!(env!("CARGO_MANIFEST_DIR"), "/models/generic.safetensors"))?;
    let pipeline = Pipeline::builder(rig).model(model).build()?;
    let mut out = JsonlWriter::new(std::io::stdout().lock());
    for frame in pipeline.run(&frames)? {
        out.write_frame(&frame, Skeleton::Coco17)?;
    }
    out.finish()?;
    std::io::stdout().flush()?;
    Ok(())
}
