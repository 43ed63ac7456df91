//! The joint adjustment's linear algebra: the normal equations at an
//! estimate (IRLS weights of the Cauchy loss), the reduced camera system
//! with the points eliminated by the Schur complement, and the spread the
//! images leave a refined focal length.

use nalgebra::{DMatrix, DVector, Matrix2x3, Matrix3, SMatrix, Vector2, Vector3};

use super::Point;
use crate::geometry::CamPose;
use crate::observations::Observations;

/// Parameters per camera: rotation (3), centre (3), focal scale.
pub(super) const P: usize = 7;
type MatrixP = SMatrix<f64, P, P>;
type MatrixPx3 = SMatrix<f64, P, 3>;
type VectorP = SMatrix<f64, P, 1>;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// One point's blocks of the normal equations.
pub(super) struct PointBlocks {
    pub(super) v: Matrix3<f64>,
    pub(super) g: Vector3<f64>,
    /// Per sighting by a free camera: (its index among the free, W = Jc^T Jp).
    pub(super) w: Vec<(usize, MatrixPx3)>,
}

/// The cameras in the system and which of their parameters are held.
pub(super) struct Layout {
    /// Cameras in the system, numbered 0..k.
    pub(super) free: Vec<usize>,
    /// Per camera, its number among `free`.
    pub(super) slot: Vec<Option<usize>>,
    pub(super) gauge: usize,
    pub(super) refine_focal: bool,
}

impl Layout {
    /// The gauge's pose is held, and every focal scale unless refined.
    fn pinned(&self, camera: usize, d: usize) -> bool {
        if d < 6 { camera == self.gauge } else { !self.refine_focal }
    }
}

/// The normal equations at the current estimate, IRLS weights: per camera in
/// the system its block `U` and gradient, per point its blocks; and the
/// weighted squared residuals with their count.
pub(super) struct Normal {
    pub(super) u: Vec<MatrixP>,
    pub(super) gc: Vec<VectorP>,
    pub(super) blocks: Vec<PointBlocks>,
    pub(super) weighted_sq: f64,
    pub(super) residuals: usize,
}

pub(super) fn normal_equations(
    obs: &Observations,
    cams: &[Option<CamPose>],
    zoom: &[f64],
    points: &[Point],
    layout: &Layout,
    s: f64,
) -> Normal {
    let k = layout.free.len();
    let mut normal = Normal {
        u: vec![MatrixP::zeros(); k],
        gc: vec![VectorP::zeros(); k],
        blocks: Vec::with_capacity(points.len()),
        weighted_sq: 0.0,
        residuals: 0,
    };
    for p in points {
        let mut b = PointBlocks { v: Matrix3::zeros(), g: Vector3::zeros(), w: Vec::new() };
        for v in &p.seen {
            let Some(cam) = cams[v.camera] else { continue };
            let q = cam.rotation * (p.x - cam.center);
            if q.z <= 1e-9 {
                continue;
            }
            let (f, z) = (obs.focal_px[v.camera], zoom[v.camera]);
            let projected = Vector2::new(q.x / q.z, q.y / q.z);
            let r = f * (z * projected - v.ray);
            let omega = v.weight / (1.0 + r.norm_squared() / (s * s));
            normal.weighted_sq += omega * r.norm_squared();
            normal.residuals += 2;
            let a = Matrix2x3::new(1.0, 0.0, -q.x / q.z, 0.0, 1.0, -q.y / q.z) * (f * z / q.z);
            let jp = a * cam.rotation;
            b.v += omega * jp.transpose() * jp;
            b.g += omega * jp.transpose() * r;
            if let Some(c) = layout.slot[v.camera] {
                // d q / d ω = -[q]x (left-multiplied update), d q / d C = -R,
                // d r / d s = f π(q).
                let mut jc = SMatrix::<f64, 2, P>::zeros();
                jc.fixed_view_mut::<2, 3>(0, 0).copy_from(&(a * -skew(&q)));
                jc.fixed_view_mut::<2, 3>(0, 3).copy_from(&(-jp));
                jc.fixed_view_mut::<2, 1>(0, 6).copy_from(&(f * projected));
                for d in 0..P {
                    if layout.pinned(v.camera, d) {
                        jc.column_mut(d).fill(0.0);
                    }
                }
                normal.u[c] += omega * jc.transpose() * jc;
                normal.gc[c] += omega * jc.transpose() * r;
                b.w.push((c, omega * jc.transpose() * jp));
            }
        }
        normal.blocks.push(b);
    }
    normal
}

/// The reduced camera system (the points eliminated) damped by `lambda`,
/// its right-hand side, and each point's damped `V⁻¹`.
pub(super) fn reduced_system(
    normal: &Normal,
    layout: &Layout,
    lambda: f64,
) -> (DMatrix<f64>, DVector<f64>, Vec<Matrix3<f64>>) {
    let k = layout.free.len();
    let mut sys = DMatrix::<f64>::zeros(P * k, P * k);
    let mut rhs = DVector::<f64>::zeros(P * k);
    for c in 0..k {
        let mut uc = normal.u[c];
        for d in 0..P {
            uc[(d, d)] += lambda * uc[(d, d)].max(1e-9);
        }
        sys.fixed_view_mut::<P, P>(P * c, P * c).copy_from(&uc);
        rhs.fixed_rows_mut::<P>(P * c).copy_from(&(-normal.gc[c]));
    }
    let mut v_inv = Vec::with_capacity(normal.blocks.len());
    for b in &normal.blocks {
        let mut v = b.v;
        for d in 0..3 {
            v[(d, d)] += lambda * v[(d, d)].max(1e-9);
        }
        let inv = v.try_inverse().unwrap_or_else(Matrix3::zeros);
        for (c1, w1) in &b.w {
            let wv = w1 * inv;
            let mut r = rhs.fixed_rows_mut::<P>(P * c1);
            r += wv * b.g;
            for (c2, w2) in &b.w {
                let mut blk = sys.fixed_view_mut::<P, P>(P * c1, P * c2);
                blk -= wv * w2.transpose();
            }
        }
        v_inv.push(inv);
    }
    // A pinned parameter: its row and column cleared, 1 on the diagonal.
    for (c, &camera) in layout.free.iter().enumerate() {
        for d in (0..P).filter(|&d| layout.pinned(camera, d)) {
            let i = P * c + d;
            sys.row_mut(i).fill(0.0);
            sys.column_mut(i).fill(0.0);
            sys[(i, i)] = 1.0;
            rhs[i] = 0.0;
        }
    }
    (sys, rhs, v_inv)
}

/// The relative damping that makes the reduced system regular along the
/// scale for [`focal_sigma`].
const GAUGE_DAMPING: f64 = 1e-8;

/// Per camera, the standard deviation of its focal scale at the estimate
/// whose normal equations `normal` holds
/// (`None` where the system is singular; called only with `refine_focal`): the reduced
/// system's inverse times the residuals' weighted variance. This
/// is the spread the images leave the focal length once every other
/// parameter has taken up what it can (the points marginalised by the Schur
/// complement), so a focal length that trades off with the distance to the
/// people shows a large one.
pub(super) fn focal_sigma(normal: &Normal, layout: &Layout, cameras: usize) -> Vec<Option<f64>> {
    let mut sigma = vec![None; cameras];
    let params = layout.free.len() * P + 3 * normal.blocks.len();
    if normal.residuals <= params {
        return sigma;
    }
    let variance = normal.weighted_sq / (normal.residuals - params) as f64;
    // Damped a hair: the scale is a gauge freedom (of the centres and points,
    // not of a focal length), which leaves the undamped system singular.
    let (sys, _, _) = reduced_system(normal, layout, GAUGE_DAMPING);
    let Some(inverse) = sys.cholesky().map(|c| c.inverse()) else { return sigma };
    for (c, &camera) in layout.free.iter().enumerate() {
        let i = P * c + 6;
        sigma[camera] = Some((inverse[(i, i)] * variance).max(0.0).sqrt());
    }
    sigma
}
