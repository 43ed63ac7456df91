//! Similarity transforms between world frames, and the comparison of a rig
//! found by calibration with a reference rig: the best common rotation, the
//! similarity that aligns the camera centres (its scale is the rig's scale),
//! and per camera rotation and centre errors.
//!
//! A calibration from people fixes its world frame only up to a similarity,
//! so a found rig can only be judged after bringing it into the reference's
//! frame; everything here is about doing that without favouring any camera.

use crate::CalibError;
use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Serialize, Serializer};
use sweeppose_core::camera::Camera;
use sweeppose_core::rig::Rig;

/// y = scale * rotation * x + translation
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Positive for every similarity this crate makes.
    pub scale: f64,
    /// A proper rotation (orthonormal, determinant 1).
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Similarity {
    /// The map that leaves every point where it is.
    pub fn identity() -> Self {
        Similarity { scale: 1.0, rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }

    /// `scale * rotation * p + translation`.
    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.scale * (self.rotation * p.coords) + self.translation)
    }

    /// The map back: `x = (1/scale) rotation^T (y - translation)`. The scale
    /// must not be zero (no similarity made here has one).
    pub fn inverse(&self) -> Self {
        let scale = 1.0 / self.scale;
        let rotation = self.rotation.transpose();
        Similarity { scale, rotation, translation: -(scale * (rotation * self.translation)) }
    }

    /// `next ∘ self`: first this map, then `next`.
    pub fn then(&self, next: &Similarity) -> Similarity {
        Similarity {
            scale: next.scale * self.scale,
            rotation: next.rotation * self.rotation,
            translation: next.scale * (next.rotation * self.translation) + next.translation,
        }
    }
}

/// The JSON form: `rotation` as three rows, so that a reader sees the matrix
/// as it is written on paper (nalgebra itself stores columns).
impl Serialize for Similarity {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Form {
            scale: f64,
            rotation: [[f64; 3]; 3],
            translation: [f64; 3],
        }
        let r = &self.rotation;
        let rows = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
        let t = &self.translation;
        Form { scale: self.scale, rotation: rows, translation: [t.x, t.y, t.z] }
            .serialize(serializer)
    }
}

/// Singular values of a cross-covariance below this fraction of the largest
/// count as zero: the points then lie on a line (or a point) and the rotation
/// about that line is not determined.
const RANK_TOLERANCE: f64 = 1e-10;

/// A finite, strictly positive number (NaN is neither).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// SVD iterations before giving up; a 3x3 converges in far fewer.
const SVD_MAX_ITERATIONS: usize = 500;

/// The SVD of a 3x3, singular values in decreasing order; None for
/// non-finite input or no convergence.
fn svd3(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    // `try_svd` sorts the singular values, which the sign fix below relies on
    // (the flipped axis must be the least determined one).
    let svd = m.try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS)?;
    Some((svd.u?, svd.singular_values, svd.v_t?))
}

/// The rotation nearest to `m` in the Frobenius norm (its projection onto
/// SO(3)): `U diag(1, 1, det(U V^T)) V^T`. None when `m` has rank < 2, where
/// the nearest rotation is not unique.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (u, d, v_t) = svd3(m)?;
    if d[0] <= 0.0 || d[1] <= RANK_TOLERANCE * d[0] {
        return None;
    }
    let sign = if (u * v_t).determinant() < 0.0 { -1.0 } else { 1.0 };
    Some(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign)) * v_t)
}

/// The angle of a rotation matrix, in radians. `atan2(2 sin θ, 2 cos θ)`
/// from the skew part and the trace keeps full precision near zero, where
/// `acos` of the trace alone would lose half the digits (errors of 1e-8 rad
/// from rounding).
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let skew = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    skew.norm().atan2(r.trace() - 1.0)
}

/// Least-squares similarity from -> to (Umeyama 1991), None when fewer than 3 points or degenerate (collinear).
///
/// Minimises `Σ |to_i - (s R from_i + t)|²`. Also None when the two slices
/// differ in length or hold non-finite coordinates.
pub fn umeyama(from: &[Point3<f64>], to: &[Point3<f64>]) -> Option<Similarity> {
    let n = from.len();
    if n < 3 || to.len() != n {
        return None;
    }
    let mean =
        |pts: &[Point3<f64>]| pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let (mu_from, mu_to) = (mean(from), mean(to));
    let mut cross = Matrix3::zeros();
    let mut spread_from = 0.0;
    for (f, t) in from.iter().zip(to) {
        let df = f.coords - mu_from;
        cross += (t.coords - mu_to) * df.transpose();
        spread_from += df.norm_squared();
    }
    cross /= n as f64;
    spread_from /= n as f64;
    if !positive(spread_from) {
        return None;
    }
    let (u, d, v_t) = svd3(&cross)?;
    // Rank < 2: the points are collinear in one of the frames (or the map
    // collapses them), and the rotation about that line is free.
    if d[0] <= 0.0 || d[1] <= RANK_TOLERANCE * d[0] {
        return None;
    }
    // A reflection would fit better than any rotation only through the least
    // determined axis; flipping that axis keeps the result a proper rotation.
    let sign = if u.determinant() * v_t.determinant() < 0.0 { -1.0 } else { 1.0 };
    let signs = Vector3::new(1.0, 1.0, sign);
    let rotation = u * Matrix3::from_diagonal(&signs) * v_t;
    let scale = d.component_mul(&signs).sum() / spread_from;
    if !positive(scale) {
        return None;
    }
    let translation = mu_to - scale * (rotation * mu_from);
    Some(Similarity { scale, rotation, translation })
}

/// The rig seen in the new world frame: centres mapped by s, rotations R_cam' = R_cam * s.rotation^T. Intrinsics untouched.
///
/// The camera frame keeps its units: a scaled world changes where the camera
/// is, not how it turns, so the scale enters the centres only.
pub fn transform_rig(rig: &Rig, s: &Similarity) -> Rig {
    let cameras = rig
        .cameras
        .iter()
        .map(|c| Camera {
            center: s.apply(&c.center),
            rotation: c.rotation * s.rotation.transpose(),
            ..c.clone()
        })
        .collect();
    Rig::new(cameras)
}

/// How far one camera of a found rig is from its reference.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CameraError {
    pub name: String,
    /// Angle of `R_est Q^T R_ref^T` (Q: the best common rotation), degrees.
    pub rotation_deg: f64,
    /// `|s Q C_est + t - C_ref|` after the centres' similarity, reference mm.
    pub center_mm: f64,
}

/// A found rig against a reference rig.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RigComparison {
    /// Estimated world -> reference world: the similarity that aligns the centres.
    pub similarity: Similarity,
    /// The alignment's scale (reference mm per estimated unit).
    pub scale: f64,
    /// In the order of the estimated rig.
    pub cameras: Vec<CameraError>,
    pub worst_rotation_deg: f64,
    pub worst_center_mm: f64,
}

/// Cameras matched by name (error naming the missing camera if a name of `estimated` is absent in `reference`).
///
/// The rotation errors are measured after the best common rotation Q
/// (chordal mean: the projection onto SO(3) of `Σ R_ref_i^T R_est_i`), so no
/// camera serves as the anchor and an error is not moved onto the others.
/// The centre errors are measured after the least-squares similarity of the
/// centres (Umeyama) when three or more centres span a plane; two cameras or
/// collinear centres cannot fix a rotation, so Q is used with a
/// least-squares scale and translation.
pub fn compare_rigs(estimated: &Rig, reference: &Rig) -> Result<RigComparison, CalibError> {
    if estimated.cameras.len() < 2 {
        return Err(CalibError::Input(format!(
            "comparing rigs needs at least 2 cameras; the estimated rig has {}",
            estimated.cameras.len()
        )));
    }
    let mut pairs: Vec<(&Camera, &Camera)> = Vec::with_capacity(estimated.cameras.len());
    for est in &estimated.cameras {
        let reference_camera =
            reference.cameras.iter().find(|c| c.name == est.name).ok_or_else(|| {
                CalibError::Camera {
                    camera: est.name.clone(),
                    reason: "not in the reference rig".into(),
                }
            })?;
        pairs.push((est, reference_camera));
    }

    // R_est = R_ref Q for a perfect rig (a reference-world point X_ref =
    // s Q X_est + t is seen by x_cam = R_ref (X_ref - C_ref) = s R_ref Q (X_est - C_est)),
    // so each camera votes R_ref^T R_est for Q.
    let votes = pairs
        .iter()
        .fold(Matrix3::zeros(), |acc, (e, r)| acc + r.rotation.transpose() * e.rotation);
    let common = nearest_rotation(&votes).ok_or_else(|| {
        CalibError::Degenerate("the cameras' rotations give no common rotation".into())
    })?;

    let from: Vec<Point3<f64>> = pairs.iter().map(|(e, _)| e.center).collect();
    let to: Vec<Point3<f64>> = pairs.iter().map(|(_, r)| r.center).collect();
    let similarity = match umeyama(&from, &to) {
        Some(s) => s,
        None => scale_and_shift(&from, &to, &common)?,
    };

    let cameras: Vec<CameraError> = pairs
        .iter()
        .map(|(e, r)| CameraError {
            name: e.name.clone(),
            rotation_deg: rotation_angle(
                &(e.rotation * common.transpose() * r.rotation.transpose()),
            )
            .to_degrees(),
            center_mm: (similarity.apply(&e.center) - r.center).norm(),
        })
        .collect();
    let worst_rotation_deg = cameras.iter().map(|c| c.rotation_deg).fold(0.0, f64::max);
    let worst_center_mm = cameras.iter().map(|c| c.center_mm).fold(0.0, f64::max);
    Ok(RigComparison {
        similarity,
        scale: similarity.scale,
        cameras,
        worst_rotation_deg,
        worst_center_mm,
    })
}

/// With the rotation given, the least-squares scale and translation of
/// `to ≈ s R from + t` (closed form: centre both sets, project).
fn scale_and_shift(
    from: &[Point3<f64>],
    to: &[Point3<f64>],
    rotation: &Matrix3<f64>,
) -> Result<Similarity, CalibError> {
    let n = from.len().max(1) as f64;
    let mu_from = from.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mu_to = to.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let (mut num, mut den) = (0.0, 0.0);
    for (f, t) in from.iter().zip(to) {
        let df = rotation * (f.coords - mu_from);
        num += df.dot(&(t.coords - mu_to));
        den += df.norm_squared();
    }
    let scale = num / den;
    if !positive(den) || !positive(scale) {
        return Err(CalibError::Degenerate(
            "the estimated camera centres coincide (or point the wrong way): no scale".into(),
        ));
    }
    Ok(Similarity { scale, rotation: *rotation, translation: mu_to - scale * (rotation * mu_from) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};
    use sweeppose_core::test_support::shelf_rig;

    fn random_rotation(rng: &mut StdRng) -> Matrix3<f64> {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let angle = rng.random_range(-3.1..3.1);
        Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner()
    }

    fn random_similarity(rng: &mut StdRng) -> Similarity {
        Similarity {
            scale: 10f64.powf(rng.random_range(-3.0..1.0)),
            rotation: random_rotation(rng),
            translation: Vector3::new(
                rng.random_range(-5000.0..5000.0),
                rng.random_range(-5000.0..5000.0),
                rng.random_range(-5000.0..5000.0),
            ),
        }
    }

    #[test]
    fn similarity_algebra() {
        let mut rng = StdRng::seed_from_u64(1);
        let (a, b) = (random_similarity(&mut rng), random_similarity(&mut rng));
        let p = Point3::new(120.0, -40.0, 900.0);
        let ab = a.then(&b);
        assert!((ab.apply(&p) - b.apply(&a.apply(&p))).norm() < 1e-9 * (1.0 + p.coords.norm()));
        assert!((a.inverse().apply(&a.apply(&p)) - p).norm() < 1e-9);
        let id = a.then(&a.inverse());
        assert!((id.scale - 1.0).abs() < 1e-12);
        assert!((id.rotation - Matrix3::identity()).norm() < 1e-12);
        assert!(id.translation.norm() < 1e-9);
        assert_eq!(Similarity::identity().apply(&p), p);
    }

    #[test]
    fn umeyama_recovers_a_similarity_and_refuses_lines() {
        let mut rng = StdRng::seed_from_u64(2);
        let s = random_similarity(&mut rng);
        let from: Vec<Point3<f64>> = (0..6)
            .map(|_| {
                Point3::new(
                    rng.random_range(-2000.0..2000.0),
                    rng.random_range(-2000.0..2000.0),
                    rng.random_range(0.0..2000.0),
                )
            })
            .collect();
        let to: Vec<Point3<f64>> = from.iter().map(|p| s.apply(p)).collect();
        let fit = umeyama(&from, &to).expect("a fit");
        assert!((fit.scale / s.scale - 1.0).abs() < 1e-12);
        assert!((fit.rotation - s.rotation).norm() < 1e-12);
        for (f, t) in from.iter().zip(&to) {
            assert!((fit.apply(f) - t).norm() < 1e-9 * (1.0 + t.coords.norm()));
        }
        // Three coplanar points still fix a rotation.
        assert!(umeyama(&from[..3], &to[..3]).is_some());

        let line: Vec<Point3<f64>> = (0..5)
            .map(|i| Point3::new(1.0, 2.0, 3.0) + Vector3::new(1.0, -2.0, 0.5) * i as f64)
            .collect();
        let line_to: Vec<Point3<f64>> = line.iter().map(|p| s.apply(p)).collect();
        assert!(umeyama(&line, &line_to).is_none());
        assert!(umeyama(&from[..2], &to[..2]).is_none());
        assert!(umeyama(&from, &to[..4]).is_none());
        assert!(umeyama(&[Point3::origin(); 4], &to[..4]).is_none());
    }

    #[test]
    fn a_moved_rig_compares_as_equal_with_its_scale() {
        let reference = shelf_rig();
        let mut rng = StdRng::seed_from_u64(3);
        for _ in 0..5 {
            // The "estimated" rig lives in a frame where the reference's
            // points are `s X_ref`; the comparison must find `s^-1`.
            let s = random_similarity(&mut rng);
            let estimated = transform_rig(&reference, &s);
            let cmp = compare_rigs(&estimated, &reference).expect("comparable");
            assert!(
                (cmp.scale * s.scale - 1.0).abs() < 1e-9,
                "scale {} vs {}",
                cmp.scale,
                1.0 / s.scale
            );
            assert!(cmp.worst_rotation_deg < 1e-9, "{}", cmp.worst_rotation_deg);
            assert!(cmp.worst_center_mm < 1e-9 * 1e4, "{}", cmp.worst_center_mm);
            assert!((cmp.similarity.rotation - s.rotation.transpose()).norm() < 1e-9);
            assert_eq!(cmp.cameras.len(), reference.cameras.len());
        }
    }

    #[test]
    fn the_common_rotation_has_the_right_direction() {
        // A pure rotation of the world: Q must be the map estimated -> reference.
        let reference = shelf_rig();
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7).into_inner();
        let s = Similarity { scale: 1.0, rotation: turn, translation: Vector3::zeros() };
        let estimated = transform_rig(&reference, &s);
        let votes = estimated
            .cameras
            .iter()
            .zip(&reference.cameras)
            .fold(Matrix3::zeros(), |acc, (e, r)| acc + r.rotation.transpose() * e.rotation);
        let q = nearest_rotation(&votes).expect("rotation");
        assert!((q - turn.transpose()).norm() < 1e-12);
        // Q maps an estimated-world direction to the reference world.
        let d_ref = Vector3::new(1.0, 0.0, 0.0);
        assert!((q * (turn * d_ref) - d_ref).norm() < 1e-12);
    }

    #[test]
    fn a_perturbed_camera_shows_its_angle() {
        let reference = shelf_rig();
        let mut estimated =
            transform_rig(&reference, &random_similarity(&mut StdRng::seed_from_u64(4)));
        let angle_deg: f64 = 2.0;
        let tilt = Rotation3::from_axis_angle(
            &Unit::new_normalize(Vector3::new(0.3, -1.0, 0.2)),
            angle_deg.to_radians(),
        );
        estimated.cameras[2].rotation = tilt.into_inner() * estimated.cameras[2].rotation;
        let cmp = compare_rigs(&estimated, &reference).expect("comparable");
        // The common rotation shifts by about a fifth of the error (5 cameras),
        // so the perturbed camera keeps about 4/5 of its angle, the others 1/5.
        let err = &cmp.cameras[2];
        assert!(
            err.rotation_deg > 0.75 * angle_deg && err.rotation_deg < 1.01 * angle_deg,
            "{err:?}"
        );
        for (i, c) in cmp.cameras.iter().enumerate() {
            if i != 2 {
                assert!(c.rotation_deg < 0.25 * angle_deg, "{c:?}");
            }
            // Centres were not moved.
            assert!(c.center_mm < 1e-6, "{c:?}");
        }
        assert_eq!(cmp.worst_rotation_deg, err.rotation_deg);
        let expected = rotation_angle(&tilt.into_inner()).to_degrees();
        assert!((expected - angle_deg).abs() < 1e-12);
    }

    #[test]
    fn two_cameras_use_the_common_rotation() {
        let full = shelf_rig();
        let reference = Rig::new(full.cameras[..2].to_vec());
        let s = random_similarity(&mut StdRng::seed_from_u64(5));
        let mut estimated = transform_rig(&reference, &s);
        let cmp = compare_rigs(&estimated, &reference).expect("comparable");
        assert!((cmp.scale * s.scale - 1.0).abs() < 1e-9);
        assert!(cmp.worst_rotation_deg < 1e-9);
        assert!(cmp.worst_center_mm < 1e-6);
        assert!((cmp.similarity.rotation - s.rotation.transpose()).norm() < 1e-9);

        // Moving one centre along the baseline: the least-squares scale takes
        // it up, and each centre keeps half of the residual difference.
        let baseline = estimated.cameras[1].center - estimated.cameras[0].center;
        let side = baseline.cross(&Vector3::new(0.3, 0.5, 0.7)).normalize();
        estimated.cameras[1].center += side * (0.1 * baseline.norm());
        let cmp = compare_rigs(&estimated, &reference).expect("comparable");
        assert!((cmp.cameras[0].center_mm - cmp.cameras[1].center_mm).abs() < 1e-6);
        assert!(cmp.worst_center_mm > 1.0);
    }

    #[test]
    fn a_missing_camera_is_named() {
        let reference = shelf_rig();
        let mut estimated = reference.clone();
        estimated.cameras[3].name = "nowhere".into();
        match compare_rigs(&estimated, &reference) {
            Err(CalibError::Camera { camera, .. }) => assert_eq!(camera, "nowhere"),
            other => panic!("expected a camera error, got {other:?}"),
        }
        // A reference with more cameras is fine: only the estimated ones count.
        let fewer = Rig::new(reference.cameras[1..4].to_vec());
        let cmp = compare_rigs(&fewer, &reference).expect("comparable");
        assert_eq!(cmp.cameras.len(), 3);
        assert!(matches!(
            compare_rigs(&Rig::new(reference.cameras[..1].to_vec()), &reference),
            Err(CalibError::Input(_))
        ));
    }

    #[test]
    fn comparison_serialises() {
        let reference = shelf_rig();
        let cmp = compare_rigs(&reference, &reference).expect("comparable");
        let json = serde_json::to_value(&cmp).expect("json");
        let r00 = json["similarity"]["rotation"][0][0].as_f64().unwrap_or(f64::NAN);
        assert!((r00 - 1.0).abs() < 1e-12, "{r00}");
        assert_eq!(json["cameras"].as_array().map(|a| a.len()), Some(5));
    }
}
