//! Evaluation: the published metrics and the benchmark protocols around them.
//!
//! `pcp` scores 3D poses against TUM-14 ground truth (Shelf, Campus) as
//! PAPER-NOTES §9 describes; `benchmark` loads the ground truth as users
//! download it; `synthetic` makes test scenes from held-out MoCap with exact
//! truth and scores poses against it, and `scenes` builds such a set from
//! files; `depth_recall` measures the first stage on it; `kernels` compares
//! two engine kernels on it; `panoptic` has the CMU Panoptic protocol, AP
//! and MPJPE; `trc` compares poses with a reference TRC file; `demo` makes
//! and scores the demo's scene; `calibration` scores the rig calibration on
//! synthetic scenes; `cpu` names the CPU beside speed figures.
//!
//! Every result is data ([`Report`]): a serde struct the CLI prints as a
//! Markdown table or as JSON.

pub mod benchmark;
pub mod calibration;
pub mod cpu;
pub mod demo;
pub mod depth_recall;
pub mod detector_fit;
pub mod kernels;
pub mod mvor;
pub mod panoptic;
pub mod pcp;
pub mod report;
pub mod scenes;
pub mod speed;
pub mod suite;
pub mod synthetic;
pub mod trc;

pub use report::Report;
