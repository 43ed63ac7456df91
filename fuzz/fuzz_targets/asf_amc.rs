#![no_main]
//! ASF skeletons, and AMC motions on the CMU fixture skeleton.
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;
use sweeppose_io::mocap::asf_amc::{AsfSkeleton, parse_amc, parse_asf};

/// The fixture skeleton, parsed once (not per input).
fn skeleton() -> &'static AsfSkeleton {
    static SKELETON: OnceLock<AsfSkeleton> = OnceLock::new();
    SKELETON.get_or_init(|| {
        let asf = include_str!("../../tests/data/mocap/11.asf");
        parse_asf(std::path::Path::new("11.asf"), asf).expect("fixture")
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = parse_asf(std::path::Path::new("fuzz.asf"), text);
    let _ = parse_amc(std::path::Path::new("fuzz.amc"), text, skeleton());
});
