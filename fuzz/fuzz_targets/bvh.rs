#![no_main]
//! BVH MoCap: parse, recognise the naming convention, forward kinematics.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new("fuzz.bvh");
        if let Ok(bvh) = sweeppose_io::mocap::bvh::parse(path, text) {
            let _ = sweeppose_io::mocap::bvh::to_motion(path, &bvh);
        }
    }
});
