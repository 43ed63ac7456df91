#![no_main]
//! One OpenPose JSON frame file in a camera folder.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let rig = sweeppose_fuzz::rig();
    let folder = format!("openpose/{}", rig.cameras[0].name);
    let path = sweeppose_fuzz::file(&format!("{folder}/frame_000000000001_keypoints.json"), data);
    let opts = sweeppose_io::detections::DetectionOptions::default();
    let _ = sweeppose_io::detections::openpose::read(path.parent().and_then(|p| p.parent()).expect("folder"), rig, &opts);
});
