//! A rig: the ordered cameras of one calibration, in one world frame.
//!
//! Every calibration reader ends in a [`Rig`]. Lengths are millimetres; the
//! world frame is the calibration's own (z up for Shelf, Campus, Pose2Sim and
//! EasyMocap rigs, and for Panoptic after its axis swap). Camera order is the
//! order of the file; detections refer to cameras by [`Camera::name`].

use crate::camera::Camera;
use nalgebra::{Matrix3, Point3, Vector3};
use serde::Serialize;

/// Camera centres closer than this are "at one spot" ([`Rig::warnings`]).
pub const MIN_BASELINE_MM: f64 = 10.0;

/// A problem of a rig's geometry that does not stop the method
/// ([`Rig::warnings`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RigWarning {
    /// Two camera centres closer than [`MIN_BASELINE_MM`]: depth between
    /// their views is ill-posed.
    CamerasAtOneSpot { first: String, second: String, distance_mm: f64 },
}

impl std::fmt::Display for RigWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RigWarning::CamerasAtOneSpot { first, second, distance_mm } => write!(
                f,
                "cameras \"{first}\" and \"{second}\" are {distance_mm:.1} mm apart: \
                 depth between them is ill-posed"
            ),
        }
    }
}

/// The cameras of one calibration, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    pub cameras: Vec<Camera>,
}

impl Rig {
    /// A rig from cameras; names must be unique (readers check this).
    pub fn new(cameras: Vec<Camera>) -> Self {
        Rig { cameras }
    }

    /// The same cameras in another world frame, where a point `X` of this
    /// one is `rotation * X + translation` (mm): each centre moves with the
    /// world and each camera's rotation turns with it. `rotation` must be a
    /// rotation (orthonormal, determinant 1).
    pub fn moved(&self, rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> Rig {
        let cameras = self
            .cameras
            .iter()
            .map(|c| Camera {
                center: Point3::from(rotation * c.center.coords + translation),
                rotation: c.rotation * rotation.transpose(),
                ..c.clone()
            })
            .collect();
        Rig { cameras }
    }

    /// Index of the camera with this name.
    pub fn camera_index(&self, name: &str) -> Option<usize> {
        self.cameras.iter().position(|c| c.name == name)
    }

    /// Number of cameras.
    pub fn len(&self) -> usize {
        self.cameras.len()
    }

    /// True for a rig without cameras (readers never return one).
    pub fn is_empty(&self) -> bool {
        self.cameras.is_empty()
    }

    /// Camera names in order.
    pub fn names(&self) -> Vec<&str> {
        self.cameras.iter().map(|c| c.name.as_str()).collect()
    }

    /// Mean of the camera centres, a rough middle of the scene's surroundings.
    pub fn centroid(&self) -> Point3<f64> {
        let n = self.cameras.len().max(1) as f64;
        let sum =
            self.cameras.iter().fold(nalgebra::Vector3::zeros(), |acc, c| acc + c.center.coords);
        Point3::from(sum / n)
    }

    /// What about this rig makes depth ill-posed: cameras whose centres are
    /// within [`MIN_BASELINE_MM`] of each other see the scene from one spot,
    /// so their views add no depth. Nothing is refused: the estimator still
    /// runs, and relies on the other cameras.
    pub fn warnings(&self) -> Vec<RigWarning> {
        let mut out = Vec::new();
        for (i, a) in self.cameras.iter().enumerate() {
            for b in &self.cameras[i + 1..] {
                let distance_mm = (a.center - b.center).norm();
                if distance_mm < MIN_BASELINE_MM {
                    out.push(RigWarning::CamerasAtOneSpot {
                        first: a.name.clone(),
                        second: b.name.clone(),
                        distance_mm,
                    });
                }
            }
        }
        out
    }

    /// The summary that `sweeppose cameras` prints.
    pub fn summary(&self) -> RigSummary {
        RigSummary {
            units: "mm",
            cameras: self
                .cameras
                .iter()
                .map(|c| CameraSummary {
                    name: c.name.clone(),
                    width: c.width,
                    height: c.height,
                    center: [c.center.x, c.center.y, c.center.z],
                    fx: c.fx,
                    fy: c.fy,
                    cx: c.cx,
                    cy: c.cy,
                    skew: c.skew,
                    distortion_model: c.distortion.model_name(),
                    distortion: c.distortion.coefficients(),
                    rotation: [
                        [c.rotation[(0, 0)], c.rotation[(0, 1)], c.rotation[(0, 2)]],
                        [c.rotation[(1, 0)], c.rotation[(1, 1)], c.rotation[(1, 2)]],
                        [c.rotation[(2, 0)], c.rotation[(2, 1)], c.rotation[(2, 2)]],
                    ],
                })
                .collect(),
        }
    }
}

/// A rig as JSON for people to check: `{"units": "mm", "cameras": [...]}`.
#[derive(Debug, Clone, Serialize)]
pub struct RigSummary {
    pub units: &'static str,
    pub cameras: Vec<CameraSummary>,
}

/// One camera of a [`RigSummary`]. `distortion` is `[k1, k2, k3, p1, p2]` for
/// Brown-Conrady, `[k1, k2, k3, k4]` for fisheye.
#[derive(Debug, Clone, Serialize)]
pub struct CameraSummary {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub center: [f64; 3],
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub skew: f64,
    pub distortion_model: &'static str,
    pub distortion: Vec<f64>,
    /// Camera from world, row-major.
    pub rotation: [[f64; 3]; 3],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_moved_rig_sees_the_moved_world_as_before() {
        let rig = crate::test_support::shelf_rig();
        let rotation = *nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).matrix();
        let translation = Vector3::new(120.0, -3400.0, 980.0);
        let moved = rig.moved(&rotation, &translation);
        let x = Point3::new(400.0, -250.0, 1300.0);
        let x_moved = Point3::from(rotation * x.coords + translation);
        for (a, b) in rig.cameras.iter().zip(&moved.cameras) {
            let (p, q) = (a.project(&x), b.project(&x_moved));
            assert!((p.pixel - q.pixel).norm() < 1e-6 && (p.depth - q.depth).abs() < 1e-6);
        }
    }
    use crate::test_support::rig_of;

    #[test]
    fn cameras_at_one_spot_are_warned_about_in_todays_words() {
        let mut rig = rig_of(&["a", "b", "c"]);
        rig.cameras[1].center = rig.cameras[0].center + nalgebra::Vector3::new(3.0, 4.0, 0.0);
        rig.cameras[2].center = rig.cameras[0].center + nalgebra::Vector3::new(0.0, 0.0, 2000.0);
        let warnings = rig.warnings();
        assert_eq!(
            warnings,
            [RigWarning::CamerasAtOneSpot {
                first: "a".into(),
                second: "b".into(),
                distance_mm: 5.0
            }]
        );
        assert_eq!(
            warnings[0].to_string(),
            "cameras \"a\" and \"b\" are 5.0 mm apart: depth between them is ill-posed"
        );
        rig.cameras[1].center.x += 20.0;
        assert!(rig.warnings().is_empty());
    }
}
