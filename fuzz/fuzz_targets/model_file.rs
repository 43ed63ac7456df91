#![no_main]
//! safetensors model files.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = sweeppose_core::nets::Model::from_bytes(std::path::Path::new("fuzz.safetensors"), data);
});
