//! Depth planes: where the sweep places the target pose.
//!
//! Person level: `D` fronto-parallel planes of the target camera at depths
//! `d_i = dmin + i (dmax - dmin) / (D - 1)`, both ends included. Joint level:
//! `D_rel` planes at `d̂ + d_k`, `d_k = -r + k 2r / (D_rel - 1)`. Depth is the
//! target camera's z, in mm.
//!
//! When no range is configured, [`derive_depth_range`] derives one per target
//! camera from the rig: the depths at which rays of the target image are also
//! seen by at least one other camera, up to a little beyond the farthest other
//! camera (people stand inside the rig, not behind its cameras). A rig whose
//! cameras do not stand around the point they look at (two cameras, a row,
//! an arc) has no inside: there the range reaches [`FOCUS_FACTOR`] times that
//! point's depth where that is farther.
//!
//! [`person_planes`] makes every camera's person-level planes: the one
//! constructor that inference (`Estimator`) and training share.

use crate::camera::{Camera, Undistortion};
use crate::config::SweepConfig;
use crate::rig::Rig;
use nalgebra::Point2;

/// Why depth planes, and so an estimator, cannot be made for a rig.
#[derive(Debug, thiserror::Error)]
pub enum EstimateError {
    #[error("the rig has {0} camera(s); the plane sweep needs at least 2")]
    TooFewCameras(usize),
    #[error("camera \"{0}\" shares no field of view with any other camera; give a depth range")]
    NoOverlap(String),
    #[error("invalid depth range [{0}, {1}] mm: need 0 < dmin < dmax")]
    BadRange(f64, f64),
}

/// Evenly spaced depths, both ends included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planes {
    pub first_mm: f64,
    pub last_mm: f64,
    pub count: usize,
}

impl Planes {
    /// `count` planes from `first_mm` to `last_mm`.
    pub fn new(first_mm: f64, last_mm: f64, count: usize) -> Self {
        Planes { first_mm, last_mm, count }
    }

    /// Plane spacing, mm (0 for a single plane).
    pub fn step_mm(&self) -> f64 {
        if self.count > 1 { (self.last_mm - self.first_mm) / (self.count - 1) as f64 } else { 0.0 }
    }

    /// Depth of plane `i` (fractional indices interpolate linearly).
    #[inline]
    pub fn depth_at(&self, index: f64) -> f64 {
        self.first_mm + index * self.step_mm()
    }

    /// The plane index of a depth (fractional, not clamped).
    pub fn index_of(&self, depth_mm: f64) -> f64 {
        let step = self.step_mm();
        if step == 0.0 { 0.0 } else { (depth_mm - self.first_mm) / step }
    }

    /// All depths in order, written into `out` (cleared first).
    pub fn fill(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend((0..self.count).map(|i| self.depth_at(i as f64)));
    }

    /// Joint-level planes around a person depth.
    pub fn relative(person_depth_mm: f64, half_range_mm: f64, count: usize) -> Self {
        Planes::new(person_depth_mm - half_range_mm, person_depth_mm + half_range_mm, count)
    }
}

/// A depth range derived for one target camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivedRange {
    pub min_mm: f64,
    pub max_mm: f64,
}

/// Samples per image axis and along each ray when deriving ranges.
const RAY_GRID: usize = 17;
const DEPTH_SAMPLES: usize = 200;
/// Nobody stands closer to a lens than this.
const NEAREST_MM: f64 = 300.0;

/// The person-depth range of `rig.cameras[target]` (see module doc). `None`
/// when no other camera sees anything the target sees.
pub fn derive_depth_range(rig: &Rig, target: usize) -> Option<DerivedRange> {
    let cam = &rig.cameras[target];
    let others: Vec<&Camera> =
        rig.cameras.iter().enumerate().filter(|(i, _)| *i != target).map(|(_, c)| c).collect();
    let farthest = others.iter().map(|o| (o.center - cam.center).norm()).fold(0.0, f64::max);
    if others.is_empty() || farthest <= 0.0 {
        return None;
    }
    // A margin beyond the farthest camera for people standing near it; and
    // where the cameras do not surround the scene (two of them, a row, an
    // arc), no camera stands beyond the people: they stand around the point
    // the optical axes meet, up to `FOCUS_FACTOR` times its depth.
    let far = match rig_focus(rig) {
        Some(focus) if !surrounds(rig, &focus) => {
            (farthest * 1.1).max(FOCUS_FACTOR * (focus - cam.center).dot(&axis(cam)))
        }
        _ => farthest * 1.1,
    };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for gy in 0..RAY_GRID {
        for gx in 0..RAY_GRID {
            let pixel = Point2::new(
                (cam.width as f64 - 1.0) * gx as f64 / (RAY_GRID - 1) as f64,
                (cam.height as f64 - 1.0) * gy as f64 / (RAY_GRID - 1) as f64,
            );
            let n = cam.normalised_from_pixel(&pixel, Undistortion::Exact);
            for s in 0..DEPTH_SAMPLES {
                let z = NEAREST_MM + (far - NEAREST_MM) * s as f64 / (DEPTH_SAMPLES - 1) as f64;
                let x = cam.world_from_normalised(&n, z);
                let seen = others.iter().any(|o| {
                    let p = o.project(&x);
                    p.in_front && o.contains(&p.pixel)
                });
                if seen {
                    lo = lo.min(z);
                    hi = hi.max(z);
                }
            }
        }
    }
    if lo.is_finite() { Some(DerivedRange { min_mm: lo, max_mm: hi }) } else { None }
}

/// How far beyond the point a rig looks at ([`rig_focus`]) people may
/// stand, as a multiple of its depth, where the cameras do not surround it.
/// Chosen by the worst set of `sweeppose eval suite` among 1.25, 1.5, 1.75
/// and 2 (docs/results.md, "Two cameras"): 1.25 is the only one that loses
/// on no set; it takes real Campus cameras 0+2 from 76.3 to 83.5 PCP.
pub const FOCUS_FACTOR: f64 = 1.25;

/// A camera's optical axis, a unit vector in the world.
fn axis(c: &Camera) -> nalgebra::Vector3<f64> {
    c.rotation.row(2).transpose()
}

/// The point nearest every optical axis of the rig (least squares): where
/// the rig looks. `None` where the axes are too near parallel to meet.
fn rig_focus(rig: &Rig) -> Option<nalgebra::Point3<f64>> {
    let mut m = nalgebra::Matrix3::zeros();
    let mut b = nalgebra::Vector3::zeros();
    for c in &rig.cameras {
        let d = axis(c);
        let p = nalgebra::Matrix3::identity() - d * d.transpose();
        m += p;
        b += p * c.center.coords;
    }
    // Parallel axes leave the system singular: no meeting point.
    if m.determinant().abs() < 1e-6 {
        return None;
    }
    m.try_inverse().map(|inv| nalgebra::Point3::from(inv * b))
}

/// Whether the cameras stand around `focus`: it lies inside the convex hull
/// of the camera centres, seen in the plane that fits them best. Two cameras
/// have no inside; neither has a row or an arc of cameras on one side.
fn surrounds(rig: &Rig, focus: &nalgebra::Point3<f64>) -> bool {
    if rig.len() < 3 {
        return false;
    }
    let n = rig.len() as f64;
    let centroid = rig.cameras.iter().map(|c| c.center.coords).sum::<nalgebra::Vector3<f64>>() / n;
    let mut cov = nalgebra::Matrix3::zeros();
    for c in &rig.cameras {
        let d = c.center.coords - centroid;
        cov += d * d.transpose();
    }
    // The plane's axes: the two directions the centres spread most along.
    let eig = cov.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let (u, v) = (eig.eigenvectors.column(order[0]), eig.eigenvectors.column(order[1]));
    let flat = |p: &nalgebra::Vector3<f64>| ((p - centroid).dot(&u), (p - centroid).dot(&v));
    let mut points: Vec<(f64, f64)> = rig.cameras.iter().map(|c| flat(&c.center.coords)).collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let hull = convex_hull(&points);
    if hull.len() < 3 {
        return false;
    }
    let q = flat(&focus.coords);
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], q) >= 0.0)
}

/// The convex hull of `points` (sorted by x, then y), counter-clockwise
/// (Andrew's monotone chain).
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Checks a person-level depth range, mm: `0 < dmin < dmax`.
pub fn check_depth_range(dmin_mm: f64, dmax_mm: f64) -> Result<(), EstimateError> {
    if dmin_mm > 0.0 && dmax_mm > dmin_mm {
        Ok(())
    } else {
        Err(EstimateError::BadRange(dmin_mm, dmax_mm))
    }
}

/// The person-level planes of every camera of `rig`, in rig order:
/// `config.depth_planes` planes over the config's depth range, else over the
/// range derived for that camera ([`derive_depth_range`]). Each range must
/// pass [`check_depth_range`]; a camera that shares no view with another
/// needs a configured range.
pub fn person_planes(rig: &Rig, config: &SweepConfig) -> Result<Vec<Planes>, EstimateError> {
    if rig.len() < 2 {
        return Err(EstimateError::TooFewCameras(rig.len()));
    }
    let mut planes = Vec::with_capacity(rig.len());
    for (c, cam) in rig.cameras.iter().enumerate() {
        let (lo, hi) = match config.depth_range_mm {
            Some([lo, hi]) => (lo, hi),
            None => {
                let r = derive_depth_range(rig, c)
                    .ok_or_else(|| EstimateError::NoOverlap(cam.name.clone()))?;
                (r.min_mm, r.max_mm)
            }
        };
        check_depth_range(lo, hi)?;
        planes.push(Planes::new(lo, hi, config.depth_planes));
    }
    Ok(planes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at `at` looking at `target` (z up), 1920x1080, 60° wide.
    fn looking(name: &str, at: [f64; 3], target: [f64; 3]) -> Camera {
        let c = nalgebra::Point3::from(at);
        let z = (nalgebra::Point3::from(target) - c).normalize();
        let x = z.cross(&nalgebra::Vector3::z()).normalize();
        let y = z.cross(&x);
        let rotation = nalgebra::Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
        let f = 960.0 / (30f64).to_radians().tan();
        Camera {
            name: name.into(),
            width: 1920,
            height: 1080,
            fx: f,
            fy: f,
            cx: 960.0,
            cy: 540.0,
            skew: 0.0,
            distortion: crate::camera::Distortion::NONE,
            rotation,
            center: c,
        }
    }

    #[test]
    fn two_cameras_side_by_side_reach_the_people_they_look_at() {
        // 2 m apart, both on a person 10 m ahead: "beyond the farthest
        // camera" would stop at 2.2 m.
        let rig = Rig::new(vec![
            looking("a", [-1000.0, 0.0, 1500.0], [0.0, 10_000.0, 1000.0]),
            looking("b", [1000.0, 0.0, 1500.0], [0.0, 10_000.0, 1000.0]),
        ]);
        for c in 0..2 {
            let r = derive_depth_range(&rig, c).unwrap();
            assert!(r.max_mm >= 10_000.0 * FOCUS_FACTOR * 0.99, "camera {c}: {r:?}");
        }
        // Cameras around the scene keep their range: at most a little
        // beyond the farthest other camera.
        let ring: Vec<Camera> = (0..4)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64;
                looking(
                    &i.to_string(),
                    [4000.0 * a.cos(), 4000.0 * a.sin(), 2000.0],
                    [0.0, 0.0, 1000.0],
                )
            })
            .collect();
        let ring = Rig::new(ring);
        for c in 0..4 {
            let r = derive_depth_range(&ring, c).unwrap();
            assert!(r.max_mm <= 8000.0 * 1.1 + 1.0, "camera {c}: {r:?}");
        }
    }

    #[test]
    fn planes_include_both_ends() {
        let p = Planes::new(1000.0, 8000.0, 64);
        assert_eq!(p.depth_at(0.0), 1000.0);
        assert!((p.depth_at(63.0) - 8000.0).abs() < 1e-9);
        assert!((p.step_mm() - 111.111).abs() < 1e-3);
        assert!((p.index_of(p.depth_at(17.5)) - 17.5).abs() < 1e-9);
        let r = Planes::relative(3000.0, 1000.0, 64);
        assert!((r.step_mm() - 31.746).abs() < 1e-3);
    }

    #[test]
    fn person_planes_take_the_config_range_else_derive_one_and_check_it() {
        let rig = crate::test_support::shelf_rig();
        let fixed = SweepConfig { depth_range_mm: Some([1000.0, 8000.0]), ..Default::default() };
        let planes = person_planes(&rig, &fixed).unwrap();
        assert_eq!(planes, vec![Planes::new(1000.0, 8000.0, fixed.depth_planes); rig.len()]);
        let derived = SweepConfig { depth_planes: 32, ..Default::default() };
        let planes = person_planes(&rig, &derived).unwrap();
        for (c, p) in planes.iter().enumerate() {
            let r = derive_depth_range(&rig, c).unwrap();
            assert_eq!(*p, Planes::new(r.min_mm, r.max_mm, 32), "camera {c}");
        }
        for range in [[0.0, 5000.0], [5000.0, 4000.0], [3000.0, 3000.0], [f64::NAN, 5000.0]] {
            let config = SweepConfig { depth_range_mm: Some(range), ..Default::default() };
            let err = person_planes(&rig, &config).unwrap_err();
            assert!(matches!(err, EstimateError::BadRange(..)), "{range:?}: {err}");
        }
        let one = Rig::new(vec![rig.cameras[0].clone()]);
        assert!(matches!(person_planes(&one, &fixed), Err(EstimateError::TooFewCameras(1))));
    }
}
