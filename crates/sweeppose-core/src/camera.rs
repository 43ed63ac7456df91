//! One calibrated camera: intrinsics, lens distortion and pose in the world.
//!
//! Frames and units, stated once for the whole crate:
//! - **World**: millimetres, the calibration's world frame (z up for every reader
//!   that can make it so; see each reader in `io::calibration`).
//! - **Camera frame**: `x_cam = R (X - C)` with `R` = [`Camera::rotation`]
//!   (camera from world) and `C` = [`Camera::center`] (the camera centre in world
//!   mm). The camera looks along +z, x to the right of the image, y down.
//! - **Depth** is the camera-frame z of a point (not the length of the ray), as in
//!   the paper's depth planes.
//! - **Pixels** are distorted pixels of the original image, (0, 0) at the centre of
//!   the top-left pixel. "Normalised" coordinates are `(x/z, y/z)` before
//!   distortion; "distorted normalised" are after distortion, before `K`.
//!
//! Distortion follows OpenCV: Brown-Conrady with radial k1 k2 k3 and tangential
//! p1 p2, or the OpenCV fisheye model with k1..k4. Undistortion is exact by
//! Newton iteration ([`Undistortion::Exact`]) or the authors' release one-step
//! approximation ([`Undistortion::ReleaseFirstOrder`]) for parity with it.

use nalgebra::{Matrix2, Matrix3, Point2, Point3, Vector2, Vector3};

/// Lens distortion, in OpenCV's conventions and coefficient names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distortion {
    /// Brown-Conrady: radial `k1 k2 k3`, tangential `p1 p2` (OpenCV order
    /// `[k1, k2, p1, p2, k3]`).
    BrownConrady { k1: f64, k2: f64, k3: f64, p1: f64, p2: f64 },
    /// OpenCV fisheye (equidistant): `theta_d = theta (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)`.
    Fisheye { k1: f64, k2: f64, k3: f64, k4: f64 },
}

impl Distortion {
    /// No distortion at all.
    pub const NONE: Distortion =
        Distortion::BrownConrady { k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0 };

    /// True when the model maps every point to itself.
    pub fn is_none(&self) -> bool {
        match *self {
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => {
                k1 == 0.0 && k2 == 0.0 && k3 == 0.0 && p1 == 0.0 && p2 == 0.0
            }
            Distortion::Fisheye { k1, k2, k3, k4 } => {
                k1 == 0.0 && k2 == 0.0 && k3 == 0.0 && k4 == 0.0
            }
        }
    }

    /// Coefficients as a flat list: `[k1, k2, k3, p1, p2]` or `[k1, k2, k3, k4]`.
    pub fn coefficients(&self) -> Vec<f64> {
        match *self {
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => vec![k1, k2, k3, p1, p2],
            Distortion::Fisheye { k1, k2, k3, k4 } => vec![k1, k2, k3, k4],
        }
    }

    /// The model's short name, as printed by `sweeppose cameras`.
    pub fn model_name(&self) -> &'static str {
        match self {
            Distortion::BrownConrady { .. } => "brown-conrady",
            Distortion::Fisheye { .. } => "fisheye",
        }
    }

    /// Normalised -> distorted normalised coordinates.
    pub fn distort(&self, n: Vector2<f64>) -> Vector2<f64> {
        match *self {
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => {
                let (x, y) = (n.x, n.y);
                let r2 = x * x + y * y;
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                Vector2::new(
                    x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * radial + 2.0 * p2 * x * y + p1 * (r2 + 2.0 * y * y),
                )
            }
            Distortion::Fisheye { k1, k2, k3, k4 } => {
                let r = n.norm();
                if r < 1e-12 {
                    return n;
                }
                let theta = r.atan();
                let t2 = theta * theta;
                let theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
                n * (theta_d / r)
            }
        }
    }

    /// Jacobian of [`Distortion::distort`] at `n`, for Newton undistortion.
    fn jacobian(&self, n: Vector2<f64>) -> Matrix2<f64> {
        match *self {
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => {
                let (x, y) = (n.x, n.y);
                let r2 = x * x + y * y;
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                // d(radial)/d(r2)
                let dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
                let dxx = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
                let dxy = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
                let dyx = 2.0 * x * y * dradial + 2.0 * p2 * y + 2.0 * p1 * x;
                let dyy = radial + 2.0 * y * y * dradial + 2.0 * p2 * x + 6.0 * p1 * y;
                Matrix2::new(dxx, dxy, dyx, dyy)
            }
            Distortion::Fisheye { .. } => {
                // Central differences: the fisheye map is smooth and this is only
                // used to steer Newton steps; the residual test decides convergence.
                let h = 1e-7;
                let dx = (self.distort(n + Vector2::new(h, 0.0))
                    - self.distort(n - Vector2::new(h, 0.0)))
                    / (2.0 * h);
                let dy = (self.distort(n + Vector2::new(0.0, h))
                    - self.distort(n - Vector2::new(0.0, h)))
                    / (2.0 * h);
                Matrix2::from_columns(&[dx, dy])
            }
        }
    }

    /// Distorted normalised -> normalised coordinates, by Newton's method.
    ///
    /// Stops when the distorted residual is below `tol` (normalised units) or
    /// after a fixed number of steps; returns the best estimate either way.
    pub fn undistort_exact(&self, d: Vector2<f64>, tol: f64) -> Vector2<f64> {
        if self.is_none() {
            return d;
        }
        let mut n = d;
        let mut best = n;
        let mut best_err = f64::INFINITY;
        for _ in 0..50 {
            let residual = self.distort(n) - d;
            let err = residual.norm();
            if err < best_err {
                best_err = err;
                best = n;
            }
            if err < tol {
                break;
            }
            let step = match self.jacobian(n).try_inverse() {
                Some(inv) => inv * residual,
                None => residual,
            };
            // Damp huge steps: far outside the image the polynomial can turn back.
            let limit = 0.5 * (1.0 + n.norm());
            let step = if step.norm() > limit { step * (limit / step.norm()) } else { step };
            n -= step;
        }
        best
    }

    /// The authors' release: one first-order step (`k = 1 - k1 r - k2 r² - k3 r³`).
    /// Only defined for Brown-Conrady; a fisheye model falls back to the exact inverse.
    pub fn undistort_release(&self, d: Vector2<f64>) -> Vector2<f64> {
        match *self {
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => {
                let (x, y) = (d.x, d.y);
                let r = x * x + y * y;
                let k = 1.0 - k1 * r - k2 * r * r - k3 * r * r * r;
                Vector2::new(
                    x * k - 2.0 * p1 * x * y - p2 * (r + 2.0 * x * x),
                    y * k - 2.0 * p2 * x * y - p1 * (r + 2.0 * y * y),
                )
            }
            Distortion::Fisheye { .. } => self.undistort_exact(d, 1e-12),
        }
    }
}

/// How [`Camera::back_project`] removes lens distortion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Undistortion {
    /// Newton iteration to a residual far below 1e-6 px.
    #[default]
    Exact,
    /// The release's one-step approximation (parity with its numbers).
    ReleaseFirstOrder,
}

/// Where a world point lands in a camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Distorted pixel coordinates.
    pub pixel: Point2<f64>,
    /// Camera-frame z, mm.
    pub depth: f64,
    /// `depth > 0`: the point is in front of the camera. Pixels of points
    /// behind it are still computed (mirrored), as the release does.
    pub in_front: bool,
}

/// A calibrated pinhole camera with lens distortion.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The name the calibration gives it; detections refer to cameras by it.
    pub name: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// `K[0][1]`; 0 for almost every calibration.
    pub skew: f64,
    pub distortion: Distortion,
    /// Camera from world rotation `R` (`x_cam = R (X - C)`).
    pub rotation: Matrix3<f64>,
    /// Camera centre `C` in world mm.
    pub center: Point3<f64>,
}

/// Residual tolerance of exact undistortion, in normalised units. With focal
/// lengths of at most a few thousand pixels this is far below 1e-6 px.
const UNDISTORT_TOL: f64 = 1e-13;

impl Camera {
    /// Builds a camera from the OpenCV convention `x_cam = R X + t` (t in mm).
    pub fn center_from_opencv(rotation: &Matrix3<f64>, t_mm: &Vector3<f64>) -> Point3<f64> {
        Point3::from(-(rotation.transpose() * t_mm))
    }

    /// The OpenCV translation `t = -R C` (mm).
    pub fn translation(&self) -> Vector3<f64> {
        -(self.rotation * self.center.coords)
    }

    /// World point (mm) -> camera frame (mm).
    #[inline]
    pub fn camera_from_world(&self, point_in_world: &Point3<f64>) -> Vector3<f64> {
        self.rotation * (point_in_world - self.center)
    }

    /// Camera frame (mm) -> world point (mm).
    #[inline]
    pub fn world_from_camera(&self, point_in_camera: &Vector3<f64>) -> Point3<f64> {
        self.center + self.rotation.transpose() * point_in_camera
    }

    /// Distorted normalised coordinates -> pixels.
    #[inline]
    fn pixel_from_distorted(&self, d: Vector2<f64>) -> Point2<f64> {
        Point2::new(self.fx * d.x + self.skew * d.y + self.cx, self.fy * d.y + self.cy)
    }

    /// Pixels -> distorted normalised coordinates.
    #[inline]
    fn distorted_from_pixel(&self, pixel: &Point2<f64>) -> Vector2<f64> {
        let y = (pixel.y - self.cy) / self.fy;
        let x = (pixel.x - self.cx - self.skew * y) / self.fx;
        Vector2::new(x, y)
    }

    /// Projects a world point (mm) to a distorted pixel.
    pub fn project(&self, point_in_world: &Point3<f64>) -> Projection {
        self.project_from_camera(&self.camera_from_world(point_in_world))
    }

    /// Projects a point given in this camera's frame (mm) to a distorted pixel.
    pub fn project_from_camera(&self, pc: &Vector3<f64>) -> Projection {
        // Keep a point on the camera plane finite, like the release's 1e-5 guard.
        let z = if pc.z.abs() < 1e-9 { 1e-9_f64.copysign(pc.z) } else { pc.z };
        let n = Vector2::new(pc.x / z, pc.y / z);
        Projection {
            pixel: self.pixel_from_distorted(self.distortion.distort(n)),
            depth: pc.z,
            in_front: pc.z > 0.0,
        }
    }

    /// The point on `pixel`'s ray at camera depth `depth_mm`, in world mm.
    pub fn back_project(
        &self,
        pixel: &Point2<f64>,
        depth_mm: f64,
        undistortion: Undistortion,
    ) -> Point3<f64> {
        let n = self.normalised_from_pixel(pixel, undistortion);
        self.world_from_camera(&Vector3::new(n.x * depth_mm, n.y * depth_mm, depth_mm))
    }

    /// Removes `K` and the distortion from a pixel: the ray direction `(x, y, 1)`.
    pub fn normalised_from_pixel(
        &self,
        pixel: &Point2<f64>,
        undistortion: Undistortion,
    ) -> Vector2<f64> {
        let d = self.distorted_from_pixel(pixel);
        match undistortion {
            Undistortion::Exact => self.distortion.undistort_exact(d, UNDISTORT_TOL),
            Undistortion::ReleaseFirstOrder => self.distortion.undistort_release(d),
        }
    }

    /// True when a pixel lies inside `[0, W-1] x [0, H-1]` (the release's test).
    #[inline]
    pub fn contains(&self, pixel: &Point2<f64>) -> bool {
        pixel.x >= 0.0
            && pixel.y >= 0.0
            && pixel.x <= f64::from(self.width) - 1.0
            && pixel.y <= f64::from(self.height) - 1.0
    }

    /// Batch [`Camera::project`]: `out[i]` = projection of `points[i]`.
    ///
    /// # Panics
    /// If the slices differ in length (a programming error, not user input).
    pub fn project_many(&self, points: &[Point3<f64>], out: &mut [Projection]) {
        assert_eq!(points.len(), out.len(), "project_many: length mismatch");
        for (p, o) in points.iter().zip(out.iter_mut()) {
            *o = self.project(p);
        }
    }

    /// Batch [`Camera::normalised_from_pixel`]: undistort once, then
    /// [`Camera::world_from_normalised`] places the rays at any depth cheaply.
    ///
    /// # Panics
    /// If the slices differ in length.
    pub fn normalised_from_pixels(
        &self,
        pixels: &[Point2<f64>],
        undistortion: Undistortion,
        out: &mut [Vector2<f64>],
    ) {
        assert_eq!(pixels.len(), out.len(), "normalised_from_pixels: length mismatch");
        for (p, o) in pixels.iter().zip(out.iter_mut()) {
            *o = self.normalised_from_pixel(p, undistortion);
        }
    }

    /// The world point at camera depth `depth_mm` on the ray of normalised `n`.
    #[inline]
    pub fn world_from_normalised(&self, n: &Vector2<f64>, depth_mm: f64) -> Point3<f64> {
        self.world_from_camera(&Vector3::new(n.x * depth_mm, n.y * depth_mm, depth_mm))
    }

    /// Batch [`Camera::back_project`] with one depth per pixel.
    ///
    /// # Panics
    /// If the slices differ in length.
    pub fn back_project_many(
        &self,
        pixels: &[Point2<f64>],
        depths_mm: &[f64],
        undistortion: Undistortion,
        out: &mut [Point3<f64>],
    ) {
        assert_eq!(pixels.len(), out.len(), "back_project_many: length mismatch");
        assert_eq!(depths_mm.len(), out.len(), "back_project_many: length mismatch");
        for ((p, &z), o) in pixels.iter().zip(depths_mm).zip(out.iter_mut()) {
            *o = self.back_project(p, z, undistortion);
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn test_camera(distortion: Distortion) -> Camera {
        Camera {
            name: "t".into(),
            width: 1920,
            height: 1080,
            fx: 1400.0,
            fy: 1390.0,
            cx: 950.0,
            cy: 560.0,
            skew: 0.0,
            distortion,
            rotation: *nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.9).matrix(),
            center: Point3::new(1000.0, -2000.0, 1500.0),
        }
    }

    #[test]
    fn project_back_project_round_trip_without_distortion() {
        let cam = test_camera(Distortion::NONE);
        let x = cam.world_from_camera(&Vector3::new(200.0, 300.0, 2900.0));
        let p = cam.project(&x);
        assert!(p.in_front);
        let back = cam.back_project(&p.pixel, p.depth, Undistortion::Exact);
        assert!((back - x).norm() < 1e-9);
    }

    #[test]
    fn exact_undistortion_inverts_panoptic_like_lens_at_the_corner() {
        let cam = test_camera(Distortion::BrownConrady {
            k1: -0.28,
            k2: 0.17,
            k3: -0.037,
            p1: -0.0002,
            p2: 0.00002,
        });
        for pixel in [Point2::new(0.0, 0.0), Point2::new(1919.0, 1079.0), Point2::new(3.0, 1070.0)]
        {
            let x = cam.back_project(&pixel, 3000.0, Undistortion::Exact);
            let p = cam.project(&x);
            assert!((p.pixel - pixel).norm() < 1e-6, "{:?} -> {:?}", pixel, p.pixel);
            assert!((p.depth - 3000.0).abs() < 1e-9);
        }
    }

    #[test]
    fn release_first_order_is_close_for_mild_distortion() {
        let mild = Distortion::BrownConrady { k1: -0.01, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0 };
        let cam = test_camera(mild);
        let pixel = Point2::new(1500.0, 800.0);
        let exact = cam.back_project(&pixel, 3000.0, Undistortion::Exact);
        let approx = cam.back_project(&pixel, 3000.0, Undistortion::ReleaseFirstOrder);
        // First order: error of order k1² r⁵, far below a millimetre here.
        assert!((exact - approx).norm() < 0.5, "{}", (exact - approx).norm());
        assert!((exact - approx).norm() > 0.0);
    }

    #[test]
    fn fisheye_round_trip() {
        let cam = test_camera(Distortion::Fisheye { k1: -0.02, k2: 0.003, k3: 0.0, k4: 0.0 });
        let pixel = Point2::new(100.0, 1000.0);
        let x = cam.back_project(&pixel, 2500.0, Undistortion::Exact);
        assert!((cam.project(&x).pixel - pixel).norm() < 1e-6);
    }

    #[test]
    fn points_behind_are_flagged() {
        let cam = test_camera(Distortion::NONE);
        let behind = cam.world_from_camera(&Vector3::new(10.0, 20.0, -500.0));
        let p = cam.project(&behind);
        assert!(!p.in_front);
        assert!((p.depth + 500.0).abs() < 1e-9);
    }

    #[test]
    fn opencv_translation_round_trip() {
        let cam = test_camera(Distortion::NONE);
        let t = cam.translation();
        let c = Camera::center_from_opencv(&cam.rotation, &t);
        assert!((c - cam.center).norm() < 1e-9);
    }

    #[test]
    fn batch_forms_match_single_calls() {
        let cam = test_camera(Distortion::BrownConrady {
            k1: -0.2,
            k2: 0.1,
            k3: 0.0,
            p1: 0.001,
            p2: -0.001,
        });
        let pts = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(500.0, 100.0, 1700.0)];
        let mut out = vec![cam.project(&pts[0]); 2];
        cam.project_many(&pts, &mut out);
        assert_eq!(out[1], cam.project(&pts[1]));
        let pixels: Vec<_> = out.iter().map(|p| p.pixel).collect();
        let depths: Vec<_> = out.iter().map(|p| p.depth).collect();
        let mut back = vec![Point3::origin(); 2];
        cam.back_project_many(&pixels, &depths, Undistortion::Exact, &mut back);
        for (b, p) in back.iter().zip(&pts) {
            assert!((b - p).norm() < 1e-6);
        }
    }
}
