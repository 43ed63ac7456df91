//! The relative pose of each pair of cameras from the people both see, with no
//! identities: RANSAC over person pairs.
//!
//! A hypothesis takes two frames, and in each one pose of camera `a` and one of
//! camera `b` guessed to be the same person; their shared joints give an
//! essential matrix by the eight-point algorithm. It is scored (MSAC, truncated
//! Sampson distance) over many frames, each pose of `a` with its best partner
//! in `b`, so that a frame of several people needs no association beforehand:
//! a wrong guess scores badly everywhere else. Frames with fewer people are
//! drawn more often, since their guesses are right more often. The best
//! hypothesis is then refitted on all its inlier joints, and the person
//! matches it implies are what `place` builds the rig from.

use nalgebra::Vector2;
use rand::distr::Distribution;
use rand::distr::weighted::WeightedIndex;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::essential::{RelativePose, eight_point, pose_by_cheirality, sampson};
use crate::observations::{Observations, PoseRays};

/// Two poses are compared only on at least this many shared joints.
pub const MIN_SHARED_JOINTS: usize = 5;

/// How pairs are solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairOptions {
    /// RANSAC hypotheses per camera pair.
    pub hypotheses: usize,
    /// At most this many frames score each hypothesis (evenly spread).
    pub scored_frames: usize,
    /// Inlier threshold in px (already scaled to the pair's images).
    pub inlier_px: f64,
    pub seed: u64,
}

/// One person seen by both cameras of a pair in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonMatch {
    pub frame: usize,
    pub pose_a: usize,
    pub pose_b: usize,
    /// Median Sampson distance of the shared joints, px.
    pub median_px: f64,
}

/// The solved geometry of cameras `a < b`.
#[derive(Debug, Clone, PartialEq)]
pub struct PairModel {
    pub a: usize,
    pub b: usize,
    pub pose: RelativePose,
    pub matches: Vec<PersonMatch>,
    /// Joints within the inlier threshold over all matches.
    pub inlier_joints: usize,
    /// Median Sampson distance of the inlier joints, px.
    pub median_px: f64,
}

/// Per-joint distances (px) of two poses under `e`, or `None` with too few shared joints.
fn joint_distances(
    e: &nalgebra::Matrix3<f64>,
    pa: &PoseRays,
    pb: &PoseRays,
    focal: f64,
) -> Option<Vec<(usize, f64, f64)>> {
    let d: Vec<(usize, f64, f64)> =
        pa.shared(pb).map(|(j, w)| (j, sampson(e, &pa.rays[j], &pb.rays[j]) * focal, w)).collect();
    (d.len() >= MIN_SHARED_JOINTS).then_some(d)
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

struct PairData<'a> {
    obs: &'a Observations,
    a: usize,
    b: usize,
    /// Frames where both cameras have poses.
    frames: Vec<usize>,
    focal: f64,
    options: PairOptions,
}

impl PairData<'_> {
    fn views(&self, f: usize) -> (&[PoseRays], &[PoseRays]) {
        (&self.obs.poses[f][self.a], &self.obs.poses[f][self.b])
    }

    /// MSAC cost of `e`: per pose of `a`, its best partner's mean truncated
    /// squared distance (a pose without a partner costs the truncation).
    fn score(&self, e: &nalgebra::Matrix3<f64>, frames: &[usize]) -> f64 {
        let t2 = self.options.inlier_px * self.options.inlier_px;
        let mut cost = 0.0;
        for &f in frames {
            let (va, vb) = self.views(f);
            for pa in va {
                let best = vb
                    .iter()
                    .filter_map(|pb| {
                        let d = joint_distances(e, pa, pb, self.focal)?;
                        Some(d.iter().map(|x| (x.1 * x.1).min(t2)).sum::<f64>() / d.len() as f64)
                    })
                    .fold(t2, f64::min);
                cost += best;
            }
        }
        cost
    }

    /// One hypothesis' correspondences, or `None` when too few joints are shared.
    fn sample(
        &self,
        rng: &mut StdRng,
        pick: &WeightedIndex<f64>,
    ) -> Option<Vec<(Vector2<f64>, Vector2<f64>, f64)>> {
        let mut out = Vec::new();
        let first = self.frames[pick.sample(rng)];
        let mut second = self.frames[pick.sample(rng)];
        for _ in 0..4 {
            if second != first || self.frames.len() == 1 {
                break;
            }
            second = self.frames[pick.sample(rng)];
        }
        for f in [first, second] {
            let (va, vb) = self.views(f);
            let pa = &va[rng.random_range(0..va.len())];
            let pb = &vb[rng.random_range(0..vb.len())];
            out.extend(pa.shared(pb).map(|(j, _)| (pa.rays[j], pb.rays[j], 1.0)));
        }
        (out.len() >= 8).then_some(out)
    }

    /// Per frame, poses of `a` and `b` paired greedily by median distance,
    /// each within the threshold; and the inlier correspondences they give.
    #[allow(clippy::type_complexity)]
    fn matches(
        &self,
        e: &nalgebra::Matrix3<f64>,
    ) -> (Vec<PersonMatch>, Vec<(Vector2<f64>, Vector2<f64>, f64)>, Vec<f64>) {
        let thr = self.options.inlier_px;
        let mut matches = Vec::new();
        let mut inliers = Vec::new();
        let mut distances = Vec::new();
        for &f in &self.frames {
            let (va, vb) = self.views(f);
            let mut candidates = Vec::new();
            for (ia, pa) in va.iter().enumerate() {
                for (ib, pb) in vb.iter().enumerate() {
                    if let Some(mut d) = joint_distances(e, pa, pb, self.focal) {
                        let mut ds: Vec<f64> = d.iter().map(|x| x.1).collect();
                        let m = median(&mut ds);
                        if m < thr {
                            d.retain(|x| x.1 < thr);
                            candidates.push((m, ia, ib, d));
                        }
                    }
                }
            }
            candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut used_a = vec![false; va.len()];
            let mut used_b = vec![false; vb.len()];
            for (m, ia, ib, d) in candidates {
                if used_a[ia] || used_b[ib] {
                    continue;
                }
                used_a[ia] = true;
                used_b[ib] = true;
                matches.push(PersonMatch { frame: f, pose_a: ia, pose_b: ib, median_px: m });
                for (j, dist, w) in d {
                    inliers.push((va[ia].rays[j], vb[ib].rays[j], w));
                    distances.push(dist);
                }
            }
        }
        (matches, inliers, distances)
    }
}

/// The frames to score with: at most `n`, evenly spread.
fn spread(frames: &[usize], n: usize) -> Vec<usize> {
    if frames.len() <= n {
        return frames.to_vec();
    }
    (0..n).map(|i| frames[i * frames.len() / n]).collect()
}

/// Solves cameras `a < b`; `None` when they share too little to say.
pub fn solve_pair(obs: &Observations, a: usize, b: usize, options: PairOptions) -> Option<PairModel> {
    let frames: Vec<usize> = (0..obs.poses.len())
        .filter(|&f| !obs.poses[f][a].is_empty() && !obs.poses[f][b].is_empty())
        .collect();
    if frames.is_empty() {
        return None;
    }
    let data = PairData {
        obs,
        a,
        b,
        focal: (obs.focal_px[a] * obs.focal_px[b]).sqrt(),
        frames,
        options,
    };
    let weights: Vec<f64> = data
        .frames
        .iter()
        .map(|&f| {
            let (va, vb) = data.views(f);
            1.0 / (va.len() * vb.len()) as f64
        })
        .collect();
    let pick = WeightedIndex::new(&weights).ok()?;
    let scored = spread(&data.frames, options.scored_frames);
    let seed = options.seed ^ ((a as u64) << 32 | b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut best: Option<(f64, nalgebra::Matrix3<f64>)> = None;
    for _ in 0..options.hypotheses {
        let Some(sample) = data.sample(&mut rng, &pick) else { continue };
        let Some(e) = eight_point(&sample) else { continue };
        let cost = data.score(&e, &scored);
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, e));
        }
    }
    let (_, mut e) = best?;
    // Refit on every inlier joint; the matches sharpen as the model does.
    let mut result = None;
    for _ in 0..4 {
        let (matches, inliers, mut distances) = data.matches(&e);
        let Some(refit) = eight_point(&inliers) else { break };
        e = refit;
        if distances.is_empty() {
            break;
        }
        result = Some((matches, inliers, median(&mut distances)));
    }
    let (_, inliers, _) = result.as_ref()?;
    let (pose, _) = pose_by_cheirality(&e, inliers)?;
    let (matches, inliers, mut distances) = data.matches(&e);
    if distances.is_empty() {
        return None;
    }
    Some(PairModel {
        a,
        b,
        pose,
        matches,
        inlier_joints: inliers.len(),
        median_px: median(&mut distances),
    })
}

/// Every pair of cameras, in parallel; pairs with nothing in common are absent.
pub fn solve_pairs(obs: &Observations, options: &dyn Fn(usize, usize) -> PairOptions) -> Vec<PairModel> {
    let n = obs.cameras();
    let pairs: Vec<(usize, usize)> =
        (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b))).collect();
    let opts: Vec<PairOptions> = pairs.iter().map(|&(a, b)| options(a, b)).collect();
    pairs
        .par_iter()
        .zip(opts.par_iter())
        .filter_map(|(&(a, b), &o)| solve_pair(obs, a, b, o))
        .collect()
}
