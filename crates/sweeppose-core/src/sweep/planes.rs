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
//! camera (people stand inside the rig, not behind its cameras).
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
    // A margin beyond the farthest camera for people standing near it.
    let far = farthest * 1.1;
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
