//! The sweep on the reference views that matter: with many cameras, each
//! target view sweeps against only `K` of the others, chosen once per rig, so
//! that a frame's score volumes grow with cameras x K rather than with the
//! square of the cameras (docs/performance.md, "Many cameras and crowds").
//! Opt-in through [`crate::SweepConfig::reference_views`].
//!
//! The `K` kept for a target camera are those whose optical axes are nearest
//! to perpendicular to its own: a reference camera's view of the target ray
//! is then widest, and depth along the ray best resolved. A camera looking
//! the same way (a small baseline's parallel axes) or facing the target
//! (rays nearly antiparallel at the people) resolves depth worst and goes
//! last. Ties go to the lower rig index.

use crate::rig::Rig;

/// Per target camera, whether each camera of the rig is one of its reference
/// views: every other camera, or with `k` the `k` best (see the module doc).
pub fn reference_views(rig: &Rig, k: Option<usize>) -> Vec<Vec<bool>> {
    let n = rig.len();
    let axis = |c: usize| rig.cameras[c].rotation.row(2).transpose();
    (0..n)
        .map(|t| {
            let mut others: Vec<usize> = (0..n).filter(|&v| v != t).collect();
            if let Some(k) = k.filter(|&k| k < others.len()) {
                let cos = |v: usize| axis(t).dot(&axis(v)).abs();
                others.sort_by(|&a, &b| cos(a).total_cmp(&cos(b)).then(a.cmp(&b)));
                others.truncate(k);
            }
            let mut keep = vec![false; n];
            for v in others {
                keep[v] = true;
            }
            keep
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::ring_camera as ring;

    #[test]
    fn the_kept_views_are_nearest_perpendicular_and_all_without_k() {
        let rig = Rig::new([0.0, 20.0, 90.0, 180.0, 260.0].map(ring).to_vec());
        let all = reference_views(&rig, None);
        for (t, keep) in all.iter().enumerate() {
            assert!(!keep[t] && keep.iter().filter(|k| **k).count() == 4);
        }
        // From camera 0: 90° and 260° are nearest perpendicular; 20° (same
        // way) and 180° (facing) go last.
        let two = reference_views(&rig, Some(2));
        assert_eq!(two[0], [false, false, true, false, true]);
        // K at or above the others is every other camera.
        assert_eq!(reference_views(&rig, Some(4)), all);
        assert_eq!(reference_views(&rig, Some(9)), all);
    }
}
