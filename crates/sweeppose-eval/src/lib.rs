//! Evaluation: the published metrics and the benchmark protocols around them.
//!
//! `pcp` scores 3D poses against TUM-14 ground truth (Shelf, Campus) as
//! PAPER-NOTES §9 describes; `benchmark` loads the ground truth as users
//! download it; `synthetic` makes test scenes from held-out MoCap with exact
//! truth and scores poses against it; `panoptic` has the CMU Panoptic AP and
//! MPJPE.

pub mod benchmark;
pub mod panoptic;
pub mod pcp;
pub mod speed;
pub mod synthetic;
