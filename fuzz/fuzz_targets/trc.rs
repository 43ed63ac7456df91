#![no_main]
//! OpenSim TRC (the reference of eval trc).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("reference.trc", data);
    let _ = sweeppose_io::output::trc::read_trc(&path);
});
