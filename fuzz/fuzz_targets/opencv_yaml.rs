#![no_main]
//! OpenCV FileStorage YAML (EasyMocap intri/extri).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("intri.yml", data);
    let opts = sweeppose_io::calibration::CalibrationOptions::default();
    let _ = sweeppose_io::calibration::opencv_yaml::read(&path, &opts);
});
