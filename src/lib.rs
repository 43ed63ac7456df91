//! sweeppose: multi-view multi-person 3D human pose by plane sweep stereo
//! (Lin & Lee, CVPR 2021).
//!
//! Data flows one way:
//! 1. a calibration file becomes a [`rig::Rig`] (`io::calibration`);
//! 2. 2D detections become [`pose::Detections`]: per frame, per camera, COCO-17 poses (`io::detections`);
//! 3. per target view, the plane sweep scores each 2D pose against the reference views;
//! 4. the networks turn score volumes into person and joint depths, back-projected to 3D;
//! 5. the per-view 3D poses of a frame are fused, tracked, and written (`io::output`).
//!
//! Units: world millimetres, pixels of the original image. Frames and camera
//! conventions are stated once, in [`camera`]. Joint orders live in [`skeleton`].
//! [`triangulate`] is the baseline the method is compared with (greedy
//! cross-view matching and triangulation, no sweep).

pub mod camera;
pub mod config;
pub mod estimate;
pub mod eval;
pub mod fuse;
pub mod io;
pub mod nets;
pub mod pose;
pub mod render;
pub mod rig;
pub mod skeleton;
pub mod softargmax;
pub mod sweep;
pub mod synth;
#[cfg(test)]
pub(crate) mod testutil;
pub mod track;
pub mod train;
pub mod triangulate;

pub use camera::{Camera, Distortion, Projection, Undistortion};
pub use pose::{Detections, Frame, Frame3d, Keypoint2d, Keypoint3d, Pose2d, Pose3d};
pub use rig::Rig;
pub use skeleton::Skeleton;
