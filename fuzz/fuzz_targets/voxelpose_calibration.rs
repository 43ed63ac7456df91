#![no_main]
//! VoxelPose / release calibration JSON.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("calibration.json", data);
    let opts = sweeppose_io::calibration::CalibrationOptions::default();
    let _ = sweeppose_io::calibration::voxelpose::read(&path, &opts);
});
