#![no_main]
//! MATLAB v5 MAT-files, and actorsGT.mat on top of them.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = sweeppose_fuzz::file("actorsGT.mat", data);
    let _ = sweeppose_io::mat::parse_mat(&path, data);
    let _ = sweeppose_eval::benchmark::read_actors_gt(&path);
});
