#![no_main]
//! ASF skeletons, and AMC motions on the CMU fixture skeleton.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = std::path::Path::new("fuzz.asf");
    let _ = sweeppose::io::mocap::asf_amc::parse_asf(path, text);
    let asf = include_str!("../../tests/data/mocap/11.asf");
    let skeleton = sweeppose::io::mocap::asf_amc::parse_asf(path, asf).expect("fixture");
    let _ = sweeppose::io::mocap::asf_amc::parse_amc(std::path::Path::new("fuzz.amc"), text, &skeleton);
});
