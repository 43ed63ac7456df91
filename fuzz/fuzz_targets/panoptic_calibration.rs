#![no_main]
//! CMU Panoptic calibration JSON.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("calibration_seq.json", data);
    let opts = sweeppose_io::calibration::CalibrationOptions::default();
    let _ = sweeppose_io::calibration::panoptic::read(&path, &opts);
});
