#![no_main]
//! CMU Panoptic calibration JSON.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("calibration_seq.json", data);
    let opts = sweeppose::io::calibration::CalibrationOptions::default();
    let _ = sweeppose::io::calibration::panoptic::read(&path, &opts);
});
