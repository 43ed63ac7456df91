#![no_main]
//! COCO keypoint results JSON.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("results.json", data);
    let opts = sweeppose_io::detections::DetectionOptions {
        coco_pattern: Some("{camera}/{frame}.jpg".into()),
        ..Default::default()
    };
    let _ = sweeppose_io::detections::coco::read(&path, sweeppose_fuzz::rig(), &opts);
});
