//! What the solver sees of the people: per frame, camera and 2D pose, each
//! joint as an undistorted normalised ray `(x, y)` (so that `(x, y, 1)` is its
//! direction in the camera frame) with a weight, and each camera's focal length
//! to turn normalised errors into pixels.
//!
//! Only the intrinsics of the starting rig are used here; its extrinsics are
//! never read, so a scrambled or absent starting pose changes nothing.

use nalgebra::{Point2, Vector2};
use sweeppose_core::camera::Undistortion;
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;

use crate::CalibError;

/// COCO-17 joints per pose.
pub const JOINTS: usize = 17;

/// One 2D pose in one camera, as rays.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseRays {
    /// Undistorted normalised coordinates per joint (zero where missing).
    pub rays: [Vector2<f64>; JOINTS],
    /// The detector's confidence where at least the threshold, 0 otherwise.
    pub weight: [f64; JOINTS],
    /// Its index in the input frame's view (poses with too few joints are left out).
    pub index: usize,
}

impl PoseRays {
    /// Joints both poses see, with the smaller of the two weights.
    pub fn shared<'a>(&'a self, other: &'a PoseRays) -> impl Iterator<Item = (usize, f64)> + 'a {
        (0..JOINTS).filter_map(move |j| {
            let w = self.weight[j].min(other.weight[j]);
            (w > 0.0).then_some((j, w))
        })
    }

    /// The diagonal of the seen joints' bounding box, in normalised image
    /// units (× the focal length: px): how large the person looks.
    pub fn extent(&self) -> f64 {
        let (mut lo, mut hi) = (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY));
        for (ray, &w) in self.rays.iter().zip(&self.weight) {
            if w > 0.0 {
                lo = lo.inf(ray);
                hi = hi.sup(ray);
            }
        }
        if lo.x.is_finite() { (hi - lo).norm() } else { 0.0 }
    }

    /// Number of joints seen.
    pub fn seen(&self) -> usize {
        self.weight.iter().filter(|&&w| w > 0.0).count()
    }
}

/// Every usable pose of the input, `poses[frame][camera][person]`.
#[derive(Debug, Clone)]
pub struct Observations {
    /// The input's frame numbers, one per entry of `poses`.
    pub frame_numbers: Vec<u64>,
    pub poses: Vec<Vec<Vec<PoseRays>>>,
    /// Mean focal length per camera, px per normalised unit.
    pub focal_px: Vec<f64>,
    /// Image diagonal per camera, px (thresholds scale with it).
    pub diagonal_px: Vec<f64>,
    pub camera_names: Vec<String>,
}

/// A pose counts only with at least this many joints above the threshold:
/// fewer say too little about where the person is.
pub const MIN_JOINTS_PER_POSE: usize = 6;

impl Observations {
    /// Rays of every pose of `frames` (COCO-17, rig order) whose joints pass
    /// `min_confidence`; poses with fewer than [`MIN_JOINTS_PER_POSE`] are left out.
    pub fn new(rig: &Rig, frames: &[Frame], min_confidence: f64) -> Result<Self, CalibError> {
        if rig.len() < 2 {
            return Err(CalibError::Input(format!(
                "calibrating needs at least 2 cameras; the rig has {}",
                rig.len()
            )));
        }
        if let Some((frame, pose)) = frames
            .iter()
            .flat_map(|f| f.views.iter().flatten().map(move |p| (f.number, p)))
            .find(|(_, p)| p.keypoints.len() != JOINTS)
        {
            return Err(CalibError::Input(format!(
                "frame {frame}: a pose has {} joints; calibration reads COCO-17 poses \
                 (convert the detections with their skeleton first)",
                pose.keypoints.len()
            )));
        }
        let mut poses = Vec::with_capacity(frames.len());
        for frame in frames {
            if frame.views.len() != rig.len() {
                return Err(CalibError::Input(format!(
                    "frame {} has {} views for a rig of {} cameras",
                    frame.number,
                    frame.views.len(),
                    rig.len()
                )));
            }
            let per_camera = frame
                .views
                .iter()
                .zip(&rig.cameras)
                .map(|(view, camera)| {
                    view.iter()
                        .enumerate()
                        .filter_map(|(index, pose)| {
                            if pose.keypoints.len() != JOINTS {
                                return None;
                            }
                            let mut rays = [Vector2::zeros(); JOINTS];
                            let mut weight = [0.0; JOINTS];
                            for (j, k) in pose.keypoints.iter().enumerate() {
                                if k.is_present() && k.confidence >= min_confidence {
                                    rays[j] = camera.normalised_from_pixel(
                                        &Point2::new(k.x, k.y),
                                        Undistortion::Exact,
                                    );
                                    weight[j] = k.confidence.min(1.0);
                                }
                            }
                            let p = PoseRays { rays, weight, index };
                            (p.seen() >= MIN_JOINTS_PER_POSE).then_some(p)
                        })
                        .collect()
                })
                .collect();
            poses.push(per_camera);
        }
        Ok(Observations {
            frame_numbers: frames.iter().map(|f| f.number).collect(),
            poses,
            focal_px: rig.cameras.iter().map(|c| 0.5 * (c.fx.abs() + c.fy.abs())).collect(),
            diagonal_px: rig
                .cameras
                .iter()
                .map(|c| (c.width as f64).hypot(c.height as f64))
                .collect(),
            camera_names: rig.cameras.iter().map(|c| c.name.clone()).collect(),
        })
    }

    pub fn cameras(&self) -> usize {
        self.focal_px.len()
    }

    /// Poses seen per camera over all frames.
    pub fn poses_per_camera(&self) -> Vec<usize> {
        let mut n = vec![0; self.cameras()];
        for frame in &self.poses {
            for (c, view) in frame.iter().enumerate() {
                n[c] += view.len();
            }
        }
        n
    }
}
