//! Data built into the binary, for the commands that run with no files: the
//! Shelf rig and two MoCap clips of CMU subject 13, held out of training
//! (assets/demo/README.md). `demo` moves people with them; `eval suite`
//! moves its synthetic people with them on every rig.

use anyhow::Context;
use std::path::Path;
use sweeppose_core::pose::Joints;
use sweeppose_core::rig::Rig;
use sweeppose_eval::demo::clip_poses;
use sweeppose_io::calibration::{CalibrationOptions, voxelpose};

/// The Shelf rig's file name (errors name it).
const RIG_NAME: &str = "calibration_shelf.json";
const RIG: &str = include_str!("../../tests/data/calibration_shelf.json");
const CLIPS: [(&str, &str); 2] = [
    ("13_11.bvh", include_str!("../../assets/demo/13_11.bvh")),
    ("13_39.bvh", include_str!("../../assets/demo/13_39.bvh")),
];

/// The built-in Shelf rig.
pub fn shelf_rig() -> anyhow::Result<Rig> {
    Ok(voxelpose::parse(Path::new(RIG_NAME), RIG, &CalibrationOptions::default())?.rig)
}

/// The built-in clips' poses at the demo's rate.
pub fn clips() -> anyhow::Result<Vec<Vec<Joints>>> {
    CLIPS
        .iter()
        .map(|(name, text)| clip_poses(name, text).with_context(|| format!("built-in clip {name}")))
        .collect()
}
