//! Camera poses being solved and the small geometric pieces every stage uses:
//! projection of a point to a ray, multi-view triangulation of a joint, and a
//! camera centre from known rotation and 2D-3D correspondences.

use nalgebra::{Matrix3, Point3, Vector2, Vector3};

/// A camera's pose as solved: `x_cam = rotation (X - center)`, in the
/// solver's own frame (camera poses and people up to one similarity).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CamPose {
    pub rotation: Matrix3<f64>,
    pub center: Point3<f64>,
}

impl CamPose {
    pub const ORIGIN: CamPose = CamPose {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        center: Point3::new(0.0, 0.0, 0.0),
    };

    /// The normalised image point of `x`, or `None` behind the camera.
    #[inline]
    pub fn project(&self, x: &Point3<f64>) -> Option<Vector2<f64>> {
        let p = self.rotation * (x - self.center);
        (p.z > 1e-12).then(|| Vector2::new(p.x / p.z, p.y / p.z))
    }

    /// Distance in px between `x`'s image and the ray `ray` (∞ behind the camera).
    #[inline]
    pub fn error_px(&self, x: &Point3<f64>, ray: &Vector2<f64>, focal_px: f64) -> f64 {
        self.project(x).map_or(f64::INFINITY, |q| (q - ray).norm() * focal_px)
    }

    /// The world direction of a ray, unit length.
    pub fn direction(&self, ray: &Vector2<f64>) -> Vector3<f64> {
        (self.rotation.transpose() * Vector3::new(ray.x, ray.y, 1.0)).normalize()
    }
}

/// The point nearest (least squares on the image-plane rows) to weighted rays
/// `(camera pose, ray, weight)`, refined by Gauss-Newton on the reprojection
/// error; `None` with fewer than two views, parallel rays or a point behind a
/// camera.
pub fn triangulate(views: &[(CamPose, Vector2<f64>, f64)]) -> Option<Point3<f64>> {
    if views.len() < 2 {
        return None;
    }
    // Linear: rows (u r3 - r1) . (X - C) = 0 and (v r3 - r2) . (X - C) = 0.
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (cam, ray, w) in views {
        let r = &cam.rotation;
        for (coord, axis) in [(ray.x, 0), (ray.y, 1)] {
            let row: Vector3<f64> = (r.row(2) * coord - r.row(axis)).transpose();
            let n2 = row.norm_squared();
            if n2 == 0.0 {
                continue;
            }
            let m = row * row.transpose() * (*w / n2);
            a += m;
            b += m * cam.center.coords;
        }
    }
    let mut x = Point3::from(a.try_inverse()? * b);
    // A few Gauss-Newton steps on the true (normalised) reprojection error.
    for _ in 0..3 {
        let mut h = Matrix3::zeros();
        let mut g = Vector3::zeros();
        for (cam, ray, w) in views {
            let p = cam.rotation * (x - cam.center);
            if p.z <= 1e-12 {
                return None;
            }
            let iz = 1.0 / p.z;
            let res = Vector2::new(p.x * iz - ray.x, p.y * iz - ray.y);
            // d(proj)/dp, then chain through the rotation.
            let jp = nalgebra::Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz);
            let j = jp * cam.rotation;
            h += j.transpose() * j * *w;
            g += j.transpose() * res * *w;
        }
        let step = h.try_inverse()? * g;
        x -= step;
        if step.norm() < 1e-14 * (1.0 + x.coords.norm()) {
            break;
        }
    }
    views.iter().all(|(cam, _, _)| cam.project(&x).is_some()).then_some(x)
}

/// The centre of a camera of known rotation from weighted correspondences
/// `(world point, ray, weight)`: each ray's line through the point must pass
/// the centre, `(I - d dᵀ)(X - C) = 0`. `None` when they do not fix it.
pub fn center_from_rays(
    rotation: &Matrix3<f64>,
    points: &[(Point3<f64>, Vector2<f64>, f64)],
) -> Option<Point3<f64>> {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (x, ray, w) in points {
        let d = (rotation.transpose() * Vector3::new(ray.x, ray.y, 1.0)).normalize();
        let m = (Matrix3::identity() - d * d.transpose()) * *w;
        a += m;
        b += m * x.coords;
    }
    let eig = a.symmetric_eigen();
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if lo.is_nan() || lo <= 1e-9 * hi {
        return None;
    }
    Some(Point3::from(a.try_inverse()? * b))
}

/// The rotation `exp([w]x)` (Rodrigues).
pub fn rotation_from_vector(w: &Vector3<f64>) -> Matrix3<f64> {
    *nalgebra::Rotation3::new(*w).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cams() -> Vec<CamPose> {
        [(0.0, -3000.0), (2500.0, 0.0), (-2000.0, 2000.0)]
            .iter()
            .map(|&(x, y)| {
                let center = Point3::new(x, y, 1500.0);
                let look = (Point3::new(0.0, 0.0, 900.0) - center).normalize();
                let right = look.cross(&Vector3::z()).normalize();
                let down = look.cross(&right);
                let rotation =
                    Matrix3::from_rows(&[right.transpose(), down.transpose(), look.transpose()]);
                CamPose { rotation, center }
            })
            .collect()
    }

    #[test]
    fn triangulation_and_centre_are_exact_on_exact_rays() {
        let cams = cams();
        let x = Point3::new(120.0, -340.0, 1100.0);
        let views: Vec<_> = cams.iter().map(|c| (*c, c.project(&x).expect("front"), 1.0)).collect();
        let y = triangulate(&views).expect("point");
        assert!((y - x).norm() < 1e-9);
        let pts: Vec<_> = [x, Point3::new(-500.0, 200.0, 300.0), Point3::new(300.0, 400.0, 1700.0)]
            .iter()
            .map(|p| (*p, cams[1].project(p).expect("front"), 1.0))
            .collect();
        let c = center_from_rays(&cams[1].rotation, &pts).expect("centre");
        assert!((c - cams[1].center).norm() < 1e-7);
        assert!(center_from_rays(&cams[1].rotation, &pts[..1]).is_none());
    }
}
