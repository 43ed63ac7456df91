#![no_main]
//! Pose2Sim / Anipose calibration TOML.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("Calib.toml", data);
    let opts = sweeppose_io::calibration::CalibrationOptions::default();
    let _ = sweeppose_io::calibration::pose2sim_toml::read(&path, &opts);
});
