//! Placeholder: the jsonl reader is being written.

use super::DetectionOptions;
use crate::io::ReadError;
use crate::pose::Detections;
use crate::rig::Rig;
use std::path::Path;

pub fn read(path: &Path, _rig: &Rig, _options: &DetectionOptions) -> Result<Detections, ReadError> {
    Err(ReadError::format(
        path,
        "whole file",
        "the jsonl reader is not written yet",
    ))
}

/// Writes frames as sweeppose detection JSON Lines.
pub fn write<W: std::io::Write>(
    out: &mut W,
    rig: &Rig,
    frames: &[crate::pose::Frame],
) -> std::io::Result<()> {
    let _ = (out, rig, frames);
    Err(std::io::Error::other("the jsonl writer is not written yet"))
}
