//! Offline temporal filtering of tracked poses: for files, where every frame
//! of a track is known before any is written, so the filter can look ahead
//! and add no lag (the tracker's One-Euro smoothing, for streams, cannot).
//!
//! Owns, per track id over a run's frames ([`smooth_tracks`]):
//! - **Zero-lag smoothing** (in `kalman`): a Rauch-Tung-Striebel smoother
//!   (a Kalman filter forward, its correction backward) per joint and axis,
//!   constant-velocity model: white acceleration of
//!   [`OfflineSmoothing::accel_mm_s2`], joint positions measured with
//!   [`OfflineSmoothing::noise_mm`] of error. Time
//!   steps follow the frame numbers at [`OfflineSmoothing::rate_hz`], so a
//!   gap in the numbering, or frames where the track or the joint is
//!   missing, widen the prediction's uncertainty rather than break the
//!   track. Only joints that were placed are moved: a missing joint stays
//!   missing (nothing is presented as data that no view saw).
//! - **Outliers are not motion**: a placed joint further from its smoothed
//!   track than [`OUTLIER_FACTOR`] times the run's median distance for that
//!   joint (a left/right swap, another person's wrist, a bad triangulation)
//!   is set aside: the noise is fitted again and the track smoothed again
//!   without it, and it takes the smoothed estimate of its frame. Without
//!   this, a few wrong joints inflate the fitted noise, so that every track
//!   is smoothed too much, and each wrong joint drags its neighbours'
//!   frames towards it (measured in docs/results.md: -5.7 PCP on synthetic
//!   Shelf with swaps and wrong-person joints, +7.6 with it).
//! - **Noise levels fitted to the run** where not given: per joint, the
//!   (acceleration, measurement error) pair under which the run's tracks
//!   are most likely (the Kalman filter's innovations, maximum likelihood
//!   over a grid), so a far, noisy rig is smoothed more than a close one.
//!   The measurement error is the rig's and the detector's, the same for
//!   everyone; the acceleration is how a person moves. So a track of at
//!   least [`OWN_ACCEL_MIN_FRAMES`] frames then gets its own acceleration,
//!   fitted on it alone with the run's error held: a person standing still
//!   beside one who dances is smoothed more, and the dancer less.
//! - **Limb lengths held constant** (optional, after smoothing; in `limbs`):
//!   per track, each limb's length is the median over the frames where both its ends
//!   are placed; each frame's limbs are then set to it, outwards along the
//!   chains hip -> knee -> ankle and shoulder -> elbow -> wrist, keeping each
//!   limb's direction. A person's bones do not change length; triangulated
//!   ones do by centimetres, which OpenSim's rigid segments must absorb.
//!
//! Works on COCO-17 poses (the networks' joints), as tracking does.

use std::collections::BTreeMap;

use crate::pose::Frame3d;

mod kalman;
mod limbs;

use kalman::{Series, fit_noise, rts, rts_states};
use limbs::hold_limb_lengths;

/// Settings of [`smooth_tracks`]; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfflineSmoothing {
    /// Frames per second of the input.
    pub rate_hz: f64,
    /// Standard deviation of a joint's acceleration, mm/s²: lower is
    /// smoother. `None`: fitted to the run's tracks, per joint
    /// (`fit_noise`).
    pub accel_mm_s2: Option<f64>,
    /// Standard deviation of a joint's measured position, mm. `None`:
    /// fitted to the run's tracks, per joint (`fit_noise`).
    pub noise_mm: Option<f64>,
    /// Hold each track's limb lengths at their median.
    pub limb_lengths: bool,
}

impl Default for OfflineSmoothing {
    fn default() -> Self {
        // Fitted rather than fixed: the best fixed pair differs between
        // rigs by more than a factor of five in their ratio (Campus, people
        // 5-10 m from 3 cameras at 25 fps, read best at 3000 mm/s² over 40
        // mm; the Pose2Sim demo, 3-4 m from 4 cameras at 60 fps, wants 20000
        // over 40 or more), and what differs is the measurement noise, which
        // the tracks themselves show.
        OfflineSmoothing { rate_hz: 30.0, accel_mm_s2: None, noise_mm: None, limb_lengths: false }
    }
}

/// Frames a track needs for an acceleration of its own (a second at 30 fps:
/// enough motion to read); shorter tracks take the run's. Measured (docs/
/// results.md, session 11) the same from 10 to 100 frames.
pub const OWN_ACCEL_MIN_FRAMES: usize = 30;

/// Filters every track of `frames` (frame order, as the pipeline gives
/// them) in place; untracked poses are left as they are. See the module doc.
pub fn smooth_tracks(frames: &mut [Frame3d], config: &OfflineSmoothing) {
    let tracks = track_members(frames);
    // Per track, its series joint by joint, axis by axis (index 3 j + axis).
    let series: Vec<Vec<Series>> = tracks
        .values()
        .map(|members| {
            let times: Vec<f64> =
                members.iter().map(|&(f, _)| frames[f].number as f64 / config.rate_hz).collect();
            let coordinate = |j: usize, axis: usize| Series {
                times: times.clone(),
                measured: members
                    .iter()
                    .map(|&(f, p)| {
                        let k = &frames[f].poses[p].keypoints[j];
                        (k.confidence > 0.0).then_some([k.x, k.y, k.z][axis])
                    })
                    .collect(),
            };
            (0..joint_count(frames, members))
                .flat_map(|j| (0..3).map(move |axis| (j, axis)))
                .map(|(j, axis)| coordinate(j, axis))
                .collect()
        })
        .collect();
    // A first pass finds the outliers; the second sets them aside (from the
    // noise fit and from the filter) and gives them the smoothed estimate.
    let levels = noise_levels(&series, config);
    let first: Vec<Vec<Vec<Option<f64>>>> = smooth_all(&series, &levels, rts);
    let outliers = find_outliers(&series, &first);
    let inliers: Vec<Vec<Series>> = series
        .iter()
        .zip(&outliers)
        .map(|(track, out)| {
            track
                .iter()
                .enumerate()
                .map(|(i, s)| Series {
                    times: s.times.clone(),
                    measured: s
                        .measured
                        .iter()
                        .zip(&out[i / 3])
                        .map(|(m, &o)| if o { None } else { *m })
                        .collect(),
                })
                .collect()
        })
        .collect();
    let levels = noise_levels(&inliers, config);
    let smoothed = smooth_all(&inliers, &levels, rts_states);
    for ((members, track), smoothed) in tracks.values().zip(&series).zip(&smoothed) {
        for (i, (s, values)) in track.iter().zip(smoothed).enumerate() {
            let (j, axis) = (i / 3, i % 3);
            for ((&(f, p), v), m) in members.iter().zip(values).zip(&s.measured) {
                // Only a placed joint moves (an outlier too, onto its
                // track); one before the first inlier has no estimate and
                // stays as it was.
                if let (Some(v), Some(_)) = (v, m) {
                    let k = &mut frames[f].poses[p].keypoints[j];
                    *[&mut k.x, &mut k.y, &mut k.z][axis] = *v;
                }
            }
        }
        if config.limb_lengths && track.len() >= 3 * 17 {
            hold_limb_lengths(frames, members);
        }
    }
}

/// A smoother of one coordinate: times, measurements, acceleration, noise.
type Smoother = fn(&[f64], &[Option<f64>], f64, f64) -> Vec<Option<f64>>;

/// Every series of every track through `smoother` with its joint's levels.
fn smooth_all(
    series: &[Vec<Series>],
    levels: &[Vec<(f64, f64)>],
    smoother: Smoother,
) -> Vec<Vec<Vec<Option<f64>>>> {
    series
        .iter()
        .zip(levels)
        .map(|(track, levels)| {
            track
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let (accel, noise) = levels[i / 3];
                    smoother(&s.times, &s.measured, accel, noise)
                })
                .collect()
        })
        .collect()
}

/// How far beyond the run's median residual of a joint a placed joint must
/// lie from its smoothed track to be an outlier. A Gaussian error's 3D
/// residual passes 5 medians (about 7.5 standard deviations) practically
/// never; a left/right swap or another person's joint, tens of centimetres
/// off, passes it at once. Chosen by the worst set of `sweeppose eval suite`
/// among 3, 4, 5, 6 and 8 (docs/results.md, "Outliers are not motion").
pub const OUTLIER_FACTOR: f64 = 5.0;

/// Per track, joint and member: whether the placed joint is an outlier, its
/// 3D distance from the first pass's smoothed track more than
/// [`OUTLIER_FACTOR`] times the median of that distance for the joint over
/// the run.
fn find_outliers(
    series: &[Vec<Series>],
    smoothed: &[Vec<Vec<Option<f64>>>],
) -> Vec<Vec<Vec<bool>>> {
    // Per track and joint, per member: the residual, where placed.
    let residuals: Vec<Vec<Vec<Option<f64>>>> = series
        .iter()
        .zip(smoothed)
        .map(|(track, smooth)| {
            (0..track.len() / 3)
                .map(|j| {
                    (0..track[3 * j].measured.len())
                        .map(|m| {
                            let mut d2 = 0.0;
                            for axis in 0..3 {
                                let (z, x) =
                                    (track[3 * j + axis].measured[m]?, smooth[3 * j + axis][m]?);
                                d2 += (z - x) * (z - x);
                            }
                            Some(d2.sqrt())
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let joints = residuals.iter().map(Vec::len).max().unwrap_or(0);
    let medians: Vec<Option<f64>> = (0..joints)
        .map(|j| {
            let mut all: Vec<f64> =
                residuals.iter().filter_map(|t| t.get(j)).flatten().flatten().copied().collect();
            all.sort_by(f64::total_cmp);
            all.get(all.len() / 2).copied()
        })
        .collect();
    residuals
        .iter()
        .map(|track| {
            track
                .iter()
                .zip(&medians)
                .map(|(r, m)| {
                    r.iter()
                        .map(|d| matches!((d, m), (Some(d), Some(m)) if *d > OUTLIER_FACTOR * m))
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// Per track (as `series`), per joint, the (acceleration mm/s², noise mm)
/// its series are smoothed with: what `config` gives, else fitted (see the
/// module doc): the noise per joint over every track, the acceleration too,
/// and then, for a track of at least [`OWN_ACCEL_MIN_FRAMES`] frames, its
/// own acceleration with that noise held.
fn noise_levels(series: &[Vec<Series>], config: &OfflineSmoothing) -> Vec<Vec<(f64, f64)>> {
    fn of_joint(track: &[Series], j: usize) -> Vec<&Series> {
        track.get(3 * j..3 * j + 3).into_iter().flatten().collect()
    }
    let joints = series.iter().map(|t| t.len() / 3).max().unwrap_or(0);
    let run: Vec<(f64, f64)> = (0..joints)
        .map(|j| {
            let all: Vec<&Series> = series.iter().flat_map(|t| of_joint(t, j)).collect();
            fit_noise(&all, config.accel_mm_s2, config.noise_mm)
        })
        .collect();
    series
        .iter()
        .map(|track| {
            let own = config.accel_mm_s2.is_none()
                && track.first().is_some_and(|s| s.times.len() >= OWN_ACCEL_MIN_FRAMES);
            (0..track.len() / 3)
                .map(|j| {
                    if own { fit_noise(&of_joint(track, j), None, Some(run[j].1)) } else { run[j] }
                })
                .collect()
        })
        .collect()
}

/// Per track id, its `(frame index, pose index)` members in frame order.
fn track_members(frames: &[Frame3d]) -> BTreeMap<u64, Vec<(usize, usize)>> {
    let mut tracks: BTreeMap<u64, Vec<(usize, usize)>> = BTreeMap::new();
    for (f, frame) in frames.iter().enumerate() {
        for (p, pose) in frame.poses.iter().enumerate() {
            if let Some(id) = pose.track_id {
                tracks.entry(id).or_default().push((f, p));
            }
        }
    }
    tracks
}

/// The joints every member of a track has.
fn joint_count(frames: &[Frame3d], members: &[(usize, usize)]) -> usize {
    members.iter().map(|&(f, p)| frames[f].poses[p].keypoints.len()).min().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{Keypoint3d, Pose3d};
    use crate::test_support::shelf_people;
    use nalgebra::Point3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A person walking along x at 1 m/s, seen at 30 fps with `noise` mm of
    /// error per coordinate; returns the frames and the true joints.
    fn walk(frames: u64, noise: f64, seed: u64) -> (Vec<Frame3d>, Vec<Vec<Point3<f64>>>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise).unwrap();
        let base = shelf_people()[0];
        let mut out = Vec::new();
        let mut truth = Vec::new();
        for f in 0..frames {
            let shift = 1000.0 * f as f64 / 30.0;
            let joints: Vec<Point3<f64>> =
                base.iter().map(|p| Point3::new(p.x + shift, p.y, p.z)).collect();
            let keypoints = joints
                .iter()
                .map(|p| Keypoint3d {
                    x: p.x + n.sample(&mut rng),
                    y: p.y + n.sample(&mut rng),
                    z: p.z + n.sample(&mut rng),
                    confidence: 0.9,
                })
                .collect();
            out.push(Frame3d {
                number: f,
                poses: vec![Pose3d { keypoints, score: 0.9, track_id: Some(1) }],
            });
            truth.push(joints);
        }
        (out, truth)
    }

    fn error(frames: &[Frame3d], truth: &[Vec<Point3<f64>>]) -> f64 {
        let (mut sum, mut n) = (0.0, 0);
        for (f, t) in frames.iter().zip(truth) {
            for (k, x) in f.poses[0].keypoints.iter().zip(t) {
                sum += (Point3::new(k.x, k.y, k.z) - x).norm();
                n += 1;
            }
        }
        sum / n as f64
    }

    #[test]
    fn smoothing_a_noisy_walk_brings_it_closer_to_the_truth_without_lag() {
        let (mut frames, truth) = walk(90, 20.0, 3);
        let before = error(&frames, &truth);
        smooth_tracks(&mut frames, &OfflineSmoothing::default());
        let after = error(&frames, &truth);
        assert!(after < 0.6 * before, "{before:.1} -> {after:.1} mm");
        // No lag: the mean x error over the walk is near zero (a causal
        // filter would trail by its delay times 1 m/s).
        let bias: f64 =
            frames.iter().zip(&truth).map(|(f, t)| f.poses[0].keypoints[0].x - t[0].x).sum::<f64>()
                / frames.len() as f64;
        assert!(bias.abs() < 3.0, "bias {bias:.1} mm");
    }

    /// Per track, its 51 coordinate series over `frames` frames at 30 fps:
    /// a Shelf person swaying along x by `amplitude` mm at 1 Hz, measured
    /// with 10 mm of error.
    fn swaying(amplitudes: &[f64], frames: usize, seed: u64) -> Vec<Vec<Series>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = Normal::new(0.0, 10.0).unwrap();
        let base = shelf_people()[0];
        let times: Vec<f64> = (0..frames).map(|f| f as f64 / 30.0).collect();
        amplitudes
            .iter()
            .map(|&amplitude| {
                (0..17 * 3)
                    .map(|i| {
                        let sway = |t: f64| {
                            if i % 3 == 0 {
                                amplitude * (std::f64::consts::TAU * t).sin()
                            } else {
                                0.0
                            }
                        };
                        let measured = times
                            .iter()
                            .map(|&t| Some(base[i / 3][i % 3] + sway(t) + n.sample(&mut rng)));
                        Series { times: times.clone(), measured: measured.collect() }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn a_long_track_gets_its_own_acceleration_with_the_runs_noise() {
        let config = OfflineSmoothing::default();
        let levels = noise_levels(&swaying(&[0.0, 300.0], 120, 11), &config);
        assert_eq!((levels.len(), levels[0].len()), (2, 17));
        for (j, (&still, &sway)) in levels[0].iter().zip(&levels[1]).enumerate() {
            assert!(sway.0 > still.0, "joint {j}: {still:?} against {sway:?}");
            assert_eq!(still.1, sway.1, "joint {j}: one noise, the rig's");
        }
        // Too short for its own: the run's pair, as one fit over both.
        let short = swaying(&[0.0, 300.0], OWN_ACCEL_MIN_FRAMES - 1, 12);
        let levels = noise_levels(&short, &config);
        let both: Vec<&Series> = short.iter().flat_map(|t| &t[0..3]).collect();
        assert_eq!(levels[0][0], fit_noise(&both, None, None));
        assert_eq!(levels[0][0], levels[1][0]);
        // A given acceleration is held for every track.
        let held = OfflineSmoothing { accel_mm_s2: Some(777.0), ..config };
        let levels = noise_levels(&swaying(&[0.0, 300.0], 120, 13), &held);
        assert!(levels.iter().flatten().all(|l| l.0 == 777.0));
    }

    #[test]
    fn missing_joints_stay_missing_and_gaps_are_bridged() {
        let (mut frames, truth) = walk(60, 10.0, 4);
        frames[10].poses[0].keypoints[5] = Keypoint3d::default();
        // Frames 30 to 39 are not in the run (a gap in the numbering).
        frames.drain(30..40);
        let truth: Vec<Vec<Point3<f64>>> = truth
            .into_iter()
            .enumerate()
            .filter(|(i, _)| !(30..40).contains(i))
            .map(|(_, t)| t)
            .collect();
        let before = error(&frames, &truth);
        smooth_tracks(&mut frames, &OfflineSmoothing::default());
        assert_eq!(frames[10].poses[0].keypoints[5], Keypoint3d::default());
        assert!(error(&frames, &truth) < before);
        assert!(frames.iter().flat_map(|f| &f.poses[0].keypoints).all(|k| k.x.is_finite()));
    }

    #[test]
    fn a_wrong_joint_is_an_outlier_not_motion() {
        // A clean walk, then the same walk with the left wrist (joint 9)
        // put 400 mm off in one frame in ten: a joint of the wrong person.
        let (mut clean, truth) = walk(90, 10.0, 6);
        let mut wrong = clean.clone();
        for f in (5..90).step_by(10) {
            wrong[f].poses[0].keypoints[9].y += 400.0;
        }
        smooth_tracks(&mut clean, &OfflineSmoothing::default());
        smooth_tracks(&mut wrong, &OfflineSmoothing::default());
        // Each wrong joint is put back on the track, and its neighbours are
        // not dragged towards it: the run reads as the clean one does.
        let wrist = |frames: &[Frame3d]| -> f64 {
            frames
                .iter()
                .zip(&truth)
                .map(|(f, t)| {
                    let k = &f.poses[0].keypoints[9];
                    (Point3::new(k.x, k.y, k.z) - t[9]).norm()
                })
                .fold(0.0, f64::max)
        };
        // (Measured: 9.0 mm against the clean run's 8.4; without setting
        // outliers aside, 44.3, and a mean error of 5.9 mm against 3.8.)
        assert!(wrist(&wrong) < 2.0 * wrist(&clean), "worst wrist {:.1} mm", wrist(&wrong));
        assert!((error(&wrong, &truth) - error(&clean, &truth)).abs() < 0.5);
    }

    #[test]
    fn untracked_poses_are_left_alone() {
        let (mut frames, _) = walk(10, 20.0, 5);
        for f in &mut frames {
            f.poses[0].track_id = None;
        }
        let before = frames.clone();
        smooth_tracks(&mut frames, &OfflineSmoothing { limb_lengths: true, ..Default::default() });
        assert_eq!(frames, before);
    }
}
