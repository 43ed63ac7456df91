//! The plane sweep: score volumes of one target pose against the reference views.
//!
//! For a 2D pose in the target view and a set of depths, each joint is placed
//! on its ray at every depth, projected into every reference view, matched to
//! the nearest reference pose, and scored by how well the two agree (PAPER-NOTES
//! §2, §3). The result is a score volume `S[j][i]` in [0, 1], joints by planes,
//! row-major: the layout the networks read (`[J, D]`, joints as channels).
//!
//! The same routine serves both levels: person level (planes spread over the
//! scene, `pose_sigma`) and joint level (planes around the person depth,
//! `joint_sigma`).

pub mod planes;
pub mod simd;
mod volume;

pub use planes::{DerivedRange, Planes, derive_depth_range};
pub use simd::Simd;
pub use volume::{MATCH_GATE_PX2, ReferenceView, SweepParams, Sweeper};
