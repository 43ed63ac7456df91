//! sweeppose-core: the plane-sweep method itself (Lin & Lee, CVPR 2021), with
//! no file formats, no training and no printing.
//!
//! Data flows one way:
//! 1. a [`Rig`] of calibrated cameras (readers live in `sweeppose-io`);
//! 2. a [`Frame`] of 2D detections: per camera, COCO-17 poses;
//! 3. per target view, the plane sweep ([`sweep`]) scores each 2D pose against
//!    the reference views into score volumes;
//! 4. the networks ([`nets`], run by their own inference engine) turn score
//!    volumes into person and joint depths, back-projected to 3D ([`estimate`]);
//! 5. the per-view 3D poses of a frame are fused ([`fuse`]), then tracked and
//!    smoothed ([`track`]; offline and zero-lag for files: [`temporal`]).
//!
//! Units: world millimetres, pixels of the original image. Frames and camera
//! conventions are stated once, in [`camera`]. Joint orders live in [`skeleton`].
//! [`triangulate`] is the baseline the method is compared with (greedy
//! cross-view matching and triangulation, no sweep). [`synth`] makes
//! synthetic scenes (3D people seen by a rig), for training data and tests.
//!
//! # Lifting a frame to 3D
//!
//! A [`Pipeline`] is the one way to run the method. The rig and the 2D
//! poses come from any reader of `sweeppose-io`; here they are made in code:
//!
//! ```
//! use sweeppose_core::{Model, Pipeline};
//! # use rand::SeedableRng;
//! # let rig = sweeppose_core::test_support::shelf_rig();
//! # let people = sweeppose_core::test_support::shelf_people();
//! # let params = sweeppose_core::synth::ObserveParams { noise_px: 1.0 };
//! # let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! # let (seen, _) = sweeppose_core::synth::observe(&rig, &people, &params, 0, &mut rng);
//! # let poses_seen_by = |camera: usize| seen.views[camera].clone();
//! # let model_file = sweeppose_core::test_support::repo_root().join("models/generic.safetensors");
//! let model = Model::load(&model_file)?; // J, D, sigmas: all from the file
//! let pipeline = Pipeline::builder(rig).model(model).build()?;
//! // 2D poses (COCO-17: x, y in pixels, confidence) of each camera, by name:
//! let views = ["0", "1", "2", "3", "4"].into_iter().enumerate().map(|(c, name)| (name, poses_seen_by(c)));
//! let frame = pipeline.frame(0, views)?;
//! let people_3d = pipeline.estimate(&frame)?; // fused poses, world mm
//! assert_eq!(people_3d.poses.len(), 3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Owns: geometry, the method's settings, the sweep, the model file and its
//! inference engine, estimation, fusion, tracking, synthetic scenes, and the
//! [`Pipeline`] that runs them in order.
//! Depends on nalgebra, rayon, serde, safetensors, rand and thiserror only.

pub mod budget;
pub mod camera;
pub mod config;
pub mod estimate;
pub mod full_skeleton;
pub mod fuse;
mod joint_views;
mod names;
pub mod nets;
pub mod options;
pub mod pipeline;
pub mod pose;
pub mod reference_views;
pub mod retriangulate;
pub mod rig;
pub mod skeleton;
pub mod softargmax;
pub mod sweep;
pub mod synth;
pub mod target_views;
pub mod temporal;
#[cfg(any(test, feature = "test-support"))]
#[doc(hidden)]
pub mod test_support;
pub mod track;
pub mod triangulate;
mod union_find;

pub use camera::{Camera, Distortion, Projection, Undistortion};
pub use config::SweepConfig;
pub use full_skeleton::{FullSkeletonConfig, FullSkeletonError, complete_frame};
pub use nets::{Kernel, Model};
pub use options::{Method, Options, OptionsError, OutputSkeleton};
pub use pipeline::{Pipeline, PipelineBuilder, PipelineError, Stream};
pub use pose::{Detections, Frame, Frame3d, Keypoint2d, Keypoint3d, Pose2d, Pose3d};
pub use retriangulate::ViewAgreement;
pub use rig::Rig;
pub use skeleton::Skeleton;
pub use temporal::OfflineSmoothing;
pub use track::TrackerConfig;
