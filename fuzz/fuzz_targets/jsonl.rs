#![no_main]
//! sweeppose JSON Lines: detections and poses.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("frames.jsonl", data);
    let opts = sweeppose_io::detections::DetectionOptions::default();
    let _ = sweeppose_io::detections::jsonl::read(&path, sweeppose_fuzz::rig(), &opts);
    let _ = sweeppose_io::output::jsonl::read_poses(&path);
});
