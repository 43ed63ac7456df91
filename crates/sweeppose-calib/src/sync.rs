//! Time offsets between cameras that were not started together: each
//! camera's integer frame offset against the first, from the same people's
//! motion seen through a rig.
//!
//! With the rig held, a camera's detections shifted by the right number of
//! frames land on the people the other cameras triangulate, and shifted by a
//! wrong one they land beside moving people; so the offset is the shift under
//! which the rig explains that camera's poses best ([`crate::check`]: the
//! share explained and their residual, as a truncated cost).
//! People who stand still explain every shift alike; the motion decides.

use sweeppose_core::pose::{Frame, shift_views};
use sweeppose_core::rig::Rig;

use crate::observations::Observations;
use crate::pairs::{PairOptions, solve_pair};
use crate::{CalibError, CalibrateOptions, check};

/// Hypotheses per shift of the rig-free search ([`pair_offsets`]).
const PAIR_HYPOTHESES: usize = 300;

/// Each camera's offset against the first with no rig: for every shift of
/// camera `c`, the pair (first, `c`) solved by RANSAC on its own, scored by
/// its inlier joints per frame both see. The geometry is fitted anew at each
/// shift, so no rig made from unsynchronised frames biases it; what a pair
/// cannot see (motion along its epipolar lines) [`offsets`] sees afterwards
/// with every camera. A camera that shares too little with the first keeps 0.
pub fn pair_offsets(
    start: &Rig,
    frames: &[Frame],
    max: usize,
    options: &CalibrateOptions,
) -> Result<Vec<i64>, CalibError> {
    let n = start.len();
    let mut found = vec![0i64; n];
    let max = max as i64;
    for (c, slot) in found.iter_mut().enumerate().skip(1) {
        let sub = Rig::new(vec![start.cameras[0].clone(), start.cameras[c].clone()]);
        let mut best: Option<(f64, i64)> = None;
        let mut shifts: Vec<i64> = (-max..=max).collect();
        shifts.sort_by_key(|d| d.abs());
        for d in shifts {
            let cut: Vec<Frame> = frames
                .iter()
                .map(|f| Frame {
                    number: f.number,
                    views: vec![
                        f.views.first().cloned().unwrap_or_default(),
                        f.views.get(c).cloned().unwrap_or_default(),
                    ],
                })
                .collect();
            let moved = shift_views(&cut, &[0, d]);
            let obs = Observations::new(&sub, &moved, options.min_confidence)?;
            let both = obs.poses.iter().filter(|v| !v[0].is_empty() && !v[1].is_empty()).count();
            let thr = 0.5 * (obs.diagonal_px[0] + obs.diagonal_px[1]) * options.inlier_fraction;
            let pair = solve_pair(
                &obs,
                0,
                1,
                PairOptions {
                    hypotheses: PAIR_HYPOTHESES.min(options.hypotheses),
                    scored_frames: options.scored_frames,
                    inlier_px: thr,
                    seed: options.seed,
                    hint: None,
                },
            );
            let Some(pair) = pair.filter(|_| both > 0) else { continue };
            let score = pair.inlier_joints as f64 / both as f64;
            if best.is_none_or(|(b, _)| score > b) {
                best = Some((score, d));
            }
        }
        *slot = best.map_or(0, |b| b.1);
    }
    Ok(found)
}

/// A camera's mean truncated residual per pose (MSAC's cost): a pose the rig
/// explains costs the camera's median error, one it does not costs the limit.
/// Counting explained poses alone cannot tell a shift of one frame from the
/// right one where people move less than the threshold in a frame; the
/// median can.
fn truncated_cost(camera: &crate::report::CameraReport, limit_px: f64) -> f64 {
    if camera.poses == 0 {
        return limit_px;
    }
    let explained = camera.poses_explained as f64;
    let median =
        if camera.median_px.is_finite() { camera.median_px.min(limit_px) } else { limit_px };
    (explained * median + (camera.poses as f64 - explained) * limit_px) / camera.poses as f64
}

/// Each camera's offset in `-max..=max` frames against the first, with `rig`
/// held: per camera in turn (the others as they are), the shift of least
/// truncated cost. Ties go to the smallest shift.
pub fn offsets(
    rig: &Rig,
    frames: &[Frame],
    max: usize,
    options: &CalibrateOptions,
) -> Result<Vec<i64>, CalibError> {
    let n = rig.len();
    let mut found = vec![0i64; n];
    // Against the cameras already in step only (a camera not yet shifted
    // would blur the people it helps triangulate), then against all.
    for sweep in 0..2 {
        for c in 1..n {
            let kept = if sweep == 0 { c + 1 } else { n };
            let sub = Rig::new(rig.cameras[..kept].to_vec());
            let cut: Vec<Frame> = frames
                .iter()
                .map(|f| Frame {
                    number: f.number,
                    views: f.views[..kept.min(f.views.len())].to_vec(),
                })
                .collect();
            let mut best: Option<(f64, i64)> = None;
            let max = max as i64;
            let mut shifts: Vec<i64> = (-max..=max).collect();
            shifts.sort_by_key(|d| d.abs());
            for d in shifts {
                let mut trial = found[..kept].to_vec();
                trial[c] = d;
                let report = check(&sub, &shift_views(&cut, &trial), options)?;
                let cost = truncated_cost(&report.cameras[c], report.limit_px);
                if best.is_none_or(|(b, _)| cost < b) {
                    best = Some((cost, d));
                }
            }
            found[c] = best.map_or(0, |b| b.1);
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use sweeppose_core::synth::figure::Figure;
    use sweeppose_core::test_support::{exact_views, shelf_rig};

    fn walking(frames: usize) -> Vec<Vec<[Point3<f64>; 17]>> {
        (0..frames)
            .map(|k| {
                (0..3)
                    .map(|i| {
                        let t = k as f64 * 0.15 + i as f64 * 2.1;
                        Figure::standing(900.0 * t.sin() - 300.0 * i as f64, 700.0 * t.cos(), t)
                            .joints()
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_camera_started_late_is_found_by_its_offset() {
        let rig = shelf_rig();
        let scene = walking(80);
        let truth: Vec<i64> = vec![0, 0, 4, 0, -3];
        // Camera c's frame n shows moment n - offset[c].
        let frames: Vec<Frame> = (0..scene.len() as i64)
            .map(|n| {
                let views = (0..rig.len())
                    .map(|c| {
                        let moment = n - truth[c];
                        if moment < 0 || moment >= scene.len() as i64 {
                            return Vec::new();
                        }
                        exact_views(&rig, &scene[moment as usize], 0.9).swap_remove(c)
                    })
                    .collect();
                Frame { number: n as u64, views }
            })
            .collect();
        let found = offsets(&rig, &frames, 6, &CalibrateOptions::default()).expect("offsets");
        assert_eq!(found, truth);
    }
}
