#![no_main]
//! The release pickles: 2D detections and MoCap training poses.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("pred.pkl", data);
    let opts = sweeppose_io::detections::DetectionOptions::default();
    let _ = sweeppose_io::detections::release::read(&path, sweeppose_fuzz::rig(), &opts);
    let _ = sweeppose_io::mocap::release_pickle::read(&path);
});
