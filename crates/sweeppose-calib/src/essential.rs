//! Two-view geometry of normalised rays: the essential matrix by the
//! normalised eight-point algorithm (Hartley 1997), its decomposition into a
//! relative pose checked by cheirality, the Sampson distance, and two-view
//! triangulation.
//!
//! Convention: a pair `(a, b)` relates camera frames by `X_b = R X_a + t`, so
//! `E = [t]x R` and `x_b^T E x_a = 0` for rays `x = (x, y, 1)`.

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector2, Vector3};

/// One joint seen by both cameras: normalised image points in camera a and
/// camera b, and its weight (the detector confidences).
pub type Correspondence = (Vector2<f64>, Vector2<f64>, f64);

/// A relative pose `X_b = rotation * X_a + translation`, `|translation| = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativePose {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl RelativePose {
    /// The pose of camera `b` relative to `a` from their world poses
    /// (`x_cam = R (X - C)`); `None` when the centres coincide.
    pub fn between(
        (rotation_a, center_a): (&Matrix3<f64>, &nalgebra::Point3<f64>),
        (rotation_b, center_b): (&Matrix3<f64>, &nalgebra::Point3<f64>),
    ) -> Option<RelativePose> {
        let t = rotation_b * (center_a - center_b);
        let norm = t.norm();
        (norm.is_finite() && norm > 0.0).then(|| RelativePose {
            rotation: rotation_b * rotation_a.transpose(),
            translation: t / norm,
        })
    }

    pub fn essential(&self) -> Matrix3<f64> {
        skew(&self.translation) * self.rotation
    }
}

/// Hartley's conditioning: centroid to the origin, mean distance sqrt(2).
fn conditioning(points: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector2<f64>>() / n;
    let mean = points.iter().map(|p| (p - centroid).norm()).sum::<f64>() / n;
    if mean.is_nan() || mean <= 1e-12 {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean;
    Some(Matrix3::new(s, 0.0, -s * centroid.x, 0.0, s, -s * centroid.y, 0.0, 0.0, 1.0))
}

fn apply(t: &Matrix3<f64>, p: &Vector2<f64>) -> Vector3<f64> {
    t * Vector3::new(p.x, p.y, 1.0)
}

/// The essential matrix of weighted correspondences `(x_a, x_b, w)` (at least
/// 8), least squares on the algebraic error, projected onto the essential
/// manifold (singular values 1, 1, 0). `None` when degenerate.
pub fn eight_point(pairs: &[Correspondence]) -> Option<Matrix3<f64>> {
    if pairs.len() < 8 {
        return None;
    }
    let a: Vec<Vector2<f64>> = pairs.iter().map(|p| p.0).collect();
    let b: Vec<Vector2<f64>> = pairs.iter().map(|p| p.1).collect();
    let ta = conditioning(&a)?;
    let tb = conditioning(&b)?;
    // Normal equations of the 9-vector f (row-major F): 9x9, so that thousands
    // of correspondences cost no more than eight.
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (pa, pb, w) in pairs {
        let xa = apply(&ta, pa);
        let xb = apply(&tb, pb);
        let row = SMatrix::<f64, 9, 1>::from_column_slice(&[
            xb.x * xa.x,
            xb.x * xa.y,
            xb.x * xa.z,
            xb.y * xa.x,
            xb.y * xa.y,
            xb.y * xa.z,
            xb.z * xa.x,
            xb.z * xa.y,
            xb.z * xa.z,
        ]);
        ata += row * row.transpose() * *w;
    }
    let eig = SymmetricEigen::new(ata);
    let (imin, _) = eig.eigenvalues.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1))?;
    let f = eig.eigenvectors.column(imin);
    let fc = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    let e = tb.transpose() * fc * ta;
    project_essential(&e)
}

/// The nearest essential matrix (Frobenius), scaled to singular values (1, 1, 0).
pub fn project_essential(e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = e.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let (second, first) = (svd.singular_values[order[1]], svd.singular_values[order[0]]);
    if second.is_nan() || second <= 1e-12 * first.max(1e-300) {
        return None;
    }
    let mut out = Matrix3::zeros();
    for &k in &order[..2] {
        out += u.column(k) * vt.row(k);
    }
    Some(out)
}

/// The four poses an essential matrix allows, `|t| = 1`.
pub fn decompose(e: &Matrix3<f64>) -> Option<[RelativePose; 4]> {
    let svd = e.svd(true, true);
    let (mut u, mut vt) = (svd.u?, svd.v_t?);
    // Order singular values descending so the null direction is the third.
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let (u0, vt0) = (u, vt);
    for (dst, &src) in order.iter().enumerate() {
        u.set_column(dst, &u0.column(src));
        vt.set_row(dst, &vt0.row(src));
    }
    if u.determinant() < 0.0 {
        u = -u;
    }
    if vt.determinant() < 0.0 {
        vt = -vt;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let r1 = u * w * vt;
    let r2 = u * w.transpose() * vt;
    let t: Vector3<f64> = u.column(2).into();
    Some([
        RelativePose { rotation: r1, translation: t },
        RelativePose { rotation: r1, translation: -t },
        RelativePose { rotation: r2, translation: t },
        RelativePose { rotation: r2, translation: -t },
    ])
}

/// Depths `(z_a, z_b)` of the point both rays see, by least squares on
/// `z_b x_b = z_a R x_a + t`. `None` for (nearly) parallel rays.
pub fn triangulate_depths(
    pose: &RelativePose,
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
) -> Option<(f64, f64)> {
    let ra = pose.rotation * Vector3::new(xa.x, xa.y, 1.0);
    let rb = Vector3::new(xb.x, xb.y, 1.0);
    // [ra, -rb] [za, zb]^T = -t
    let a11 = ra.dot(&ra);
    let a12 = -ra.dot(&rb);
    let a22 = rb.dot(&rb);
    let b1 = -ra.dot(&pose.translation);
    let b2 = rb.dot(&pose.translation);
    let det = a11 * a22 - a12 * a12;
    if det.abs() < 1e-12 * a11 * a22 {
        return None;
    }
    let za = (b1 * a22 - a12 * b2) / det;
    let zb = (a11 * b2 - a12 * b1) / det;
    Some((za, zb))
}

/// Of the four decompositions of `e`, the one that puts most of the weighted
/// correspondences in front of both cameras, with that weight's share.
pub fn pose_by_cheirality(
    e: &Matrix3<f64>,
    pairs: &[Correspondence],
) -> Option<(RelativePose, f64)> {
    let total: f64 = pairs.iter().map(|p| p.2).sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    decompose(e)?
        .into_iter()
        .map(|pose| {
            let front: f64 = pairs
                .iter()
                .filter(|(xa, xb, _)| {
                    triangulate_depths(&pose, xa, xb).is_some_and(|(za, zb)| za > 0.0 && zb > 0.0)
                })
                .map(|p| p.2)
                .sum();
            (pose, front / total)
        })
        .max_by(|x, y| x.1.total_cmp(&y.1))
}

/// The Sampson distance of a correspondence to `e`, in normalised units (a
/// first-order approximation of the reprojection error).
#[inline]
pub fn sampson(e: &Matrix3<f64>, xa: &Vector2<f64>, xb: &Vector2<f64>) -> f64 {
    let a = Vector3::new(xa.x, xa.y, 1.0);
    let b = Vector3::new(xb.x, xb.y, 1.0);
    let ea = e * a;
    let etb = e.transpose() * b;
    let r = b.dot(&ea);
    let d = ea.x * ea.x + ea.y * ea.y + etb.x * etb.x + etb.y * etb.y;
    if d <= 0.0 { f64::INFINITY } else { r.abs() / d.sqrt() }
}

/// The signed Sampson residual: `sampson` with the epipolar constraint's sign.
#[inline]
fn signed_sampson(e: &Matrix3<f64>, xa: &Vector2<f64>, xb: &Vector2<f64>) -> f64 {
    let a = Vector3::new(xa.x, xa.y, 1.0);
    let b = Vector3::new(xb.x, xb.y, 1.0);
    let ea = e * a;
    let etb = e.transpose() * b;
    let d = ea.x * ea.x + ea.y * ea.y + etb.x * etb.x + etb.y * etb.y;
    if d <= 0.0 { 0.0 } else { b.dot(&ea) / d.sqrt() }
}

/// The pose minimising the weighted Sampson distances of `pairs`
/// (Levenberg-Marquardt over the five degrees of freedom: a rotation
/// increment and the translation direction in its tangent plane), started
/// from `start`. The linear fit minimises an algebraic error that weighs
/// far points more; this is the geometric fit. Returns `start` if the solve
/// does not improve it.
pub fn refine_pose(start: &RelativePose, pairs: &[Correspondence]) -> RelativePose {
    use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
    use nalgebra34 as na;

    struct Problem<'a> {
        r0: Matrix3<f64>,
        t0: Vector3<f64>,
        u: Vector3<f64>,
        v: Vector3<f64>,
        x: [f64; 5],
        pairs: &'a [Correspondence],
    }
    impl Problem<'_> {
        fn pose(&self, x: &[f64; 5]) -> RelativePose {
            let w = Vector3::new(x[0], x[1], x[2]);
            RelativePose {
                rotation: *nalgebra::Rotation3::new(w).matrix() * self.r0,
                translation: (self.t0 + self.u * x[3] + self.v * x[4]).normalize(),
            }
        }
        fn residuals_at(&self, x: &[f64; 5]) -> Vec<f64> {
            let e = self.pose(x).essential();
            self.pairs.iter().map(|(a, b, w)| w.sqrt() * signed_sampson(&e, a, b)).collect()
        }
    }
    impl LeastSquaresProblem<f64, na::Dyn, na::U5> for Problem<'_> {
        type ResidualStorage = na::VecStorage<f64, na::Dyn, na::U1>;
        type JacobianStorage = na::VecStorage<f64, na::Dyn, na::U5>;
        type ParameterStorage = na::ArrayStorage<f64, 5, 1>;
        fn set_params(&mut self, p: &na::Vector5<f64>) {
            self.x = [p[0], p[1], p[2], p[3], p[4]];
        }
        fn params(&self) -> na::Vector5<f64> {
            na::Vector5::from_column_slice(&self.x)
        }
        fn residuals(&self) -> Option<na::DVector<f64>> {
            let r = self.residuals_at(&self.x);
            r.iter().all(|v| v.is_finite()).then(|| na::DVector::from_vec(r))
        }
        fn jacobian(&self) -> Option<na::OMatrix<f64, na::Dyn, na::U5>> {
            let mut jac = na::OMatrix::<f64, na::Dyn, na::U5>::zeros(self.pairs.len());
            for k in 0..5 {
                let h = 1e-7;
                let (mut xp, mut xm) = (self.x, self.x);
                xp[k] += h;
                xm[k] -= h;
                let (rp, rm) = (self.residuals_at(&xp), self.residuals_at(&xm));
                for i in 0..self.pairs.len() {
                    jac[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
                }
            }
            jac.iter().all(|v| v.is_finite()).then_some(jac)
        }
    }

    if pairs.len() < 6 {
        return *start;
    }
    let t0 = start.translation.normalize();
    let helper = if t0.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = t0.cross(&helper).normalize();
    let v = t0.cross(&u);
    let problem = Problem { r0: start.rotation, t0, u, v, x: [0.0; 5], pairs };
    let before: f64 = problem.residuals_at(&[0.0; 5]).iter().map(|r| r * r).sum();
    let (solved, report) = LevenbergMarquardt::new().with_patience(30).minimize(problem);
    let after = 2.0 * report.objective_function;
    if after.is_finite() && after <= before { solved.pose(&solved.x) } else { *start }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn scene() -> (RelativePose, Vec<Correspondence>) {
        let rotation = *Rotation3::from_euler_angles(0.1, -0.7, 0.2).matrix();
        let translation = Vector3::new(1.0, 0.2, 0.3).normalize();
        let pose = RelativePose { rotation, translation };
        let mut pairs = Vec::new();
        for i in 0..30 {
            let f = i as f64;
            let xa = Vector3::new((f * 0.37).sin(), (f * 0.71).cos() * 0.8, 4.0 + (f * 0.13).sin());
            let xb = rotation * xa + translation;
            pairs.push((xa.xy() / xa.z, xb.xy() / xb.z, 1.0));
        }
        (pose, pairs)
    }

    #[test]
    fn eight_point_recovers_the_exact_pose() {
        let (truth, pairs) = scene();
        let e = eight_point(&pairs).expect("essential");
        for (xa, xb, _) in &pairs {
            assert!(sampson(&e, xa, xb) < 1e-10);
        }
        let (pose, front) = pose_by_cheirality(&e, &pairs).expect("pose");
        assert_eq!(front, 1.0);
        assert!((pose.rotation - truth.rotation).norm() < 1e-8);
        assert!((pose.translation - truth.translation).norm() < 1e-8);
    }

    #[test]
    fn too_few_or_degenerate_correspondences_give_none() {
        let (_, pairs) = scene();
        assert!(eight_point(&pairs[..7]).is_none());
        let same = vec![(Vector2::new(0.1, 0.2), Vector2::new(0.3, 0.1), 1.0); 10];
        assert!(eight_point(&same).is_none());
    }
}
