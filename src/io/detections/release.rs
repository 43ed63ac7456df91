//! Placeholder: the release reader is being written.

use super::DetectionOptions;
use crate::io::ReadError;
use crate::pose::Detections;
use crate::rig::Rig;
use std::path::Path;

pub fn read(path: &Path, _rig: &Rig, _options: &DetectionOptions) -> Result<Detections, ReadError> {
    Err(ReadError::format(
        path,
        "whole file",
        "the release reader is not written yet",
    ))
}
