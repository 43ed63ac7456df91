//! Synthetic scenes: 3D people placed in a rig and seen by its cameras.
//!
//! This is where training data and test scenes come from. A scene is a list
//! of 3D COCO-17 poses (world mm, z up); [`observe`] turns it into the 2D
//! detections each camera would give, with pixel noise and the release's
//! visibility rules (PAPER-NOTES §7): a joint outside the image is missing,
//! and a person whose hips are outside is not detected in that view.
//! [`scene`] draws whole scenes for training and adds detector failures;
//! [`sequence`] places MoCap clips for scenes that move.

pub mod detector;
pub mod figure;
pub mod rigs;
pub mod scene;
pub mod sequence;

use crate::pose::Frame;
use crate::rig::Rig;
use crate::skeleton::coco;
use nalgebra::Point3;
use rand::Rng;

/// How cameras see a scene in the simplest case: noise only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserveParams {
    /// Standard deviation of the 2D noise per axis, pixels.
    pub noise_px: f64,
}

/// The 2D detections of `people` (3D COCO-17, world mm) in every camera,
/// with noise but no detector failures. Returns the frame and, per camera,
/// which person each detection is.
pub fn observe<R: Rng>(
    rig: &Rig,
    people: &[[Point3<f64>; 17]],
    params: &ObserveParams,
    frame_number: u64,
    rng: &mut R,
) -> (Frame, Vec<Vec<usize>>) {
    let config = scene::SceneConfig {
        noise_px: params.noise_px,
        missed_joint_rate: 0.0,
        missed_person_rate: 0.0,
        swap_rate: 0.0,
        false_positives: 0.0,
        ..Default::default()
    };
    let scene = scene::observe_scene(rig, people, &config, frame_number, rng);
    // Without false positives every detection is somebody.
    let who = scene.who.iter().map(|w| w.iter().flatten().copied().collect()).collect();
    (scene.frame, who)
}

/// Camera depth of a person: mean camera z of the two hips (PAPER-NOTES §7).
pub fn person_depth(rig: &Rig, camera: usize, joints: &[Point3<f64>; 17]) -> f64 {
    let cam = &rig.cameras[camera];
    let l = cam.camera_from_world(&joints[coco::LEFT_HIP]).z;
    let r = cam.camera_from_world(&joints[coco::RIGHT_HIP]).z;
    (l + r) / 2.0
}
