//! Evaluation: the published metrics and the benchmark protocols around them.
//!
//! `pcp` scores 3D poses against TUM-14 ground truth (Shelf, Campus) as
//! PAPER-NOTES §9 describes; `benchmark` loads the ground truth as users
//! download it.

pub mod benchmark;
pub mod pcp;
