#![no_main]
//! CMU Panoptic hdPose3d body3DScene JSON (ground truth and MoCap).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("body3DScene_00000001.json", data);
    let _ = sweeppose_io::mocap::panoptic::read_frame(&path);
});
