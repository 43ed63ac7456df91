//! Score volume computation (see the parent module for the method).
//!
//! A point of the target ray at depth `d` is `C_t + d r_j` in the world, with
//! `r_j` the joint's ray scaled to unit camera depth; in reference camera `v`
//! that is `a_v + d b_vj` with `a_v = R_v (C_t - C_v)` and `b_vj = R_v r_j`.
//! Both are computed once per target pose, so each plane costs one division
//! and one distortion per joint and view.
//!
//! Deviations from the release, each harmless on its inputs and needed on
//! real ones: target joints that are missing get a zero row and take no part
//! in matching (the release's HRNet inputs have no missing joints); points
//! behind a reference camera get no weight (the release projects them
//! mirrored); a reference pose with no usable joint is never matched.

use crate::camera::{Camera, Undistortion};
use crate::config::{Matching, ScoreFunction, SigmaUnit};
use crate::pose::Pose2d;
use nalgebra::{Point2, Vector3};

/// The release's gate on the matching distance: its padding slots have
/// distance 1e5 px², so a view whose real poses are all farther (RMS ≈ 316 px)
/// contributes nothing at that plane.
pub const MATCH_GATE_PX2: f64 = 1e5;

/// Keeps empty weight sums from dividing by zero, as the release does.
const EPS: f64 = 1e-8;

/// One reference view: its camera and its 2D poses (COCO-17).
#[derive(Debug, Clone, Copy)]
pub struct ReferenceView<'a> {
    pub camera: &'a Camera,
    pub poses: &'a [Pose2d],
}

/// How agreement is scored at one level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepParams {
    /// In `sigma_unit`s (pixels by default).
    pub sigma_px: f64,
    pub sigma_unit: SigmaUnit,
    pub score_function: ScoreFunction,
    pub matching: Matching,
    pub undistortion: Undistortion,
}

impl SweepParams {
    #[inline]
    fn score(&self, dist2: f64) -> f64 {
        let s = self.sigma_px;
        match self.score_function {
            ScoreFunction::ReleaseGaussian => (-dist2 / (s * s)).exp(),
            ScoreFunction::PaperGaussian => (-dist2 / (2.0 * s * s)).exp(),
            ScoreFunction::Laplacian => (-dist2.sqrt() / s).exp(),
        }
    }
}

/// A projected target joint in one reference view at one plane.
#[derive(Debug, Clone, Copy, Default)]
struct Projected {
    pixel: Point2<f64>,
    /// Millimetres per pixel at the point's depth in the reference camera.
    mm_per_px: f64,
    /// In front of the reference camera and inside its image.
    visible: bool,
}

/// Reusable buffers: one per thread, no allocation per plane or pose.
#[derive(Debug, Default)]
pub struct Sweeper {
    rays: Vec<Vector3<f64>>,
    present: Vec<bool>,
    b: Vec<Vector3<f64>>,
    projected: Vec<Projected>,
    numerator: Vec<f64>,
    denominator: Vec<f64>,
}

impl Sweeper {
    pub fn new() -> Self {
        Sweeper::default()
    }

    /// Writes the score volume of `target_pose` (seen by `target`) at the
    /// given plane depths into `out` (`[J, depths.len()]`, row-major).
    ///
    /// # Panics
    /// If `out.len() != J * depths.len()` (a programming error).
    pub fn score_volume(
        &mut self,
        target: &Camera,
        target_pose: &Pose2d,
        references: &[ReferenceView<'_>],
        depths_mm: &[f64],
        params: &SweepParams,
        out: &mut [f32],
    ) {
        let joints = target_pose.keypoints.len();
        let planes = depths_mm.len();
        assert_eq!(out.len(), joints * planes, "score volume buffer has the wrong size");
        out.fill(0.0);
        self.rays.clear();
        self.present.clear();
        for k in &target_pose.keypoints {
            let n = target.normalised_from_pixel(&Point2::new(k.x, k.y), params.undistortion);
            self.rays.push(target.rotation.transpose() * Vector3::new(n.x, n.y, 1.0));
            self.present.push(k.is_present());
        }
        self.projected.resize(joints, Projected::default());
        self.numerator.resize(joints, 0.0);
        self.denominator.resize(joints, 0.0);

        for (i, &depth) in depths_mm.iter().enumerate() {
            self.numerator.fill(0.0);
            self.denominator.fill(0.0);
            for view in references {
                if view.poses.is_empty() {
                    continue;
                }
                let cam = view.camera;
                let a = cam.rotation * (target.center - cam.center);
                self.b.clear();
                self.b.extend(self.rays.iter().map(|r| cam.rotation * r));
                let focal = (cam.fx + cam.fy) / 2.0;
                for j in 0..joints {
                    let p = cam.project_from_camera(&(a + self.b[j] * depth));
                    self.projected[j] = Projected {
                        pixel: p.pixel,
                        mm_per_px: p.depth / focal,
                        visible: p.in_front && cam.contains(&p.pixel),
                    };
                }
                let Some(best) = self.nearest_pose(view.poses, params.matching) else {
                    continue;
                };
                let matched = &view.poses[best];
                for j in 0..joints {
                    let q = &self.projected[j];
                    let m = &matched.keypoints[j];
                    if !(self.present[j] && q.visible && m.is_present()) {
                        continue;
                    }
                    let mut d2 = (q.pixel.x - m.x).powi(2) + (q.pixel.y - m.y).powi(2);
                    if params.sigma_unit == SigmaUnit::Millimetres {
                        d2 *= q.mm_per_px * q.mm_per_px;
                    }
                    self.numerator[j] += m.confidence * params.score(d2);
                    self.denominator[j] += m.confidence;
                }
            }
            for j in 0..joints {
                out[j * planes + i] = (self.numerator[j] / (self.denominator[j] + EPS)) as f32;
            }
        }
    }

    /// The reference pose nearest to the projected target joints, or `None`
    /// when no pose is within [`MATCH_GATE_PX2`].
    fn nearest_pose(&self, poses: &[Pose2d], matching: Matching) -> Option<usize> {
        let mut best = None;
        let mut best_cost = f64::INFINITY;
        for (r, pose) in poses.iter().enumerate() {
            let (mut sum, mut weight) = (0.0, 0.0);
            for (j, k) in pose.keypoints.iter().enumerate() {
                if !(k.is_present() && self.present[j]) {
                    continue;
                }
                let q = &self.projected[j].pixel;
                let d2 = (q.x - k.x).powi(2) + (q.y - k.y).powi(2);
                match matching {
                    Matching::ReleaseWeightedSquared => {
                        sum += k.confidence * d2;
                        weight += k.confidence;
                    }
                    Matching::PaperSumDistance => {
                        sum += d2.sqrt();
                        weight += 1.0;
                    }
                }
            }
            if weight == 0.0 {
                continue;
            }
            // Both costs gate on the same mean squared distance.
            let (cost, mean_d2) = match matching {
                Matching::ReleaseWeightedSquared => {
                    let c = sum / (weight + EPS);
                    (c, c)
                }
                Matching::PaperSumDistance => (sum, (sum / weight).powi(2)),
            };
            if mean_d2 <= MATCH_GATE_PX2 && cost < best_cost {
                best_cost = cost;
                best = Some(r);
            }
        }
        best
    }
}
