#![no_main]
//! sweeppose JSON Lines: detections and poses.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("frames.jsonl", data);
    let opts = sweeppose::io::detections::DetectionOptions::default();
    let _ = sweeppose::io::detections::jsonl::read(&path, sweeppose_fuzz::rig(), &opts);
    let _ = sweeppose::io::output::jsonl::read_poses(&path);
});
