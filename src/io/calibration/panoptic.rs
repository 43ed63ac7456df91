//! Placeholder: the panoptic reader is being written.

use super::{Calibration, CalibrationOptions};
use crate::io::ReadError;
use std::path::Path;

pub fn read(path: &Path, _options: &CalibrationOptions) -> Result<Calibration, ReadError> {
    Err(ReadError::format(
        path,
        "whole file",
        "the panoptic reader is not written yet",
    ))
}
