//! Synthetic scenes: 3D people placed in a rig and seen by its cameras.
//!
//! This is where training data and test scenes come from. A scene is a list
//! of 3D COCO-17 poses (world mm, z up); [`observe`] turns it into the 2D
//! detections each camera would give, with pixel noise and the release's
//! visibility rules (PAPER-NOTES §7): a joint outside the image is missing,
//! and a person whose hips are outside is not detected in that view.

pub mod figure;

use crate::pose::{Frame, Keypoint2d, Pose2d};
use crate::rig::Rig;
use crate::skeleton::coco;
use nalgebra::{Point2, Point3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// How cameras see a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserveParams {
    /// Standard deviation of the 2D noise per axis, pixels.
    pub noise_px: f64,
}

/// The 2D detections of `people` (3D COCO-17, world mm) in every camera.
/// Returns the frame and, per camera, which person each detection is.
pub fn observe<R: Rng>(
    rig: &Rig,
    people: &[[Point3<f64>; 17]],
    params: &ObserveParams,
    frame_number: u64,
    rng: &mut R,
) -> (Frame, Vec<Vec<usize>>) {
    let noise = Normal::new(0.0, params.noise_px.max(0.0))
        .unwrap_or_else(|_| Normal::new(0.0, 0.0).expect("a zero standard deviation is valid"));
    let mut frame = Frame::empty(frame_number, rig.len());
    let mut who = vec![Vec::new(); rig.len()];
    for (c, cam) in rig.cameras.iter().enumerate() {
        for (person, joints) in people.iter().enumerate() {
            let mut keypoints = Vec::with_capacity(17);
            let mut hips_seen = true;
            for (j, x) in joints.iter().enumerate() {
                let p = cam.project(x);
                let pixel =
                    Point2::new(p.pixel.x + noise.sample(rng), p.pixel.y + noise.sample(rng));
                let visible = p.in_front && cam.contains(&pixel);
                if !visible && (j == coco::LEFT_HIP || j == coco::RIGHT_HIP) {
                    hips_seen = false;
                }
                keypoints.push(if visible {
                    Keypoint2d::from_raw(pixel.x, pixel.y, 1.0)
                } else {
                    Keypoint2d::MISSING
                });
            }
            if hips_seen {
                frame.views[c].push(Pose2d { keypoints });
                who[c].push(person);
            }
        }
    }
    (frame, who)
}

/// Camera depth of a person: mean camera z of the two hips (PAPER-NOTES §7).
pub fn person_depth(rig: &Rig, camera: usize, joints: &[Point3<f64>; 17]) -> f64 {
    let cam = &rig.cameras[camera];
    let l = cam.camera_from_world(&joints[coco::LEFT_HIP]).z;
    let r = cam.camera_from_world(&joints[coco::RIGHT_HIP]).z;
    (l + r) / 2.0
}
