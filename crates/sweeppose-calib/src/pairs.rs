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

use rand::distr::Distribution;
use rand::distr::weighted::WeightedIndex;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::essential::{
    Correspondence, RelativePose, eight_point, pose_by_cheirality, refine_pose, sampson,
    triangulate_depths,
};
use crate::observations::{JOINTS, Observations, PoseRays};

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
    /// A relative pose to try first (from a starting calibration, for
    /// `--refine`): it competes with the drawn hypotheses on the same score,
    /// so a wrong start costs nothing and a right one wins at once.
    pub hint: Option<RelativePose>,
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

/// A person's joints lie within this fraction of their median depth (median
/// absolute deviation): bodies are shallow next to their distance. A wrong
/// geometry that puts the epipole amid the people fits their joints' rays
/// well but triangulates them at wildly varying depths, which this rejects.
pub const MAX_DEPTH_SPREAD: f64 = 0.25;

/// Per-joint `(joint, distance px, weight)` of two poses under `pose` (with `e`
/// its essential matrix): the Sampson distance, or infinity for a joint that
/// triangulates behind a camera or a person implausibly deep. `None` with
/// too few shared joints.
fn joint_distances(
    pose: &RelativePose,
    e: &nalgebra::Matrix3<f64>,
    pa: &PoseRays,
    pb: &PoseRays,
    focal: f64,
) -> Option<Vec<(usize, f64, f64)>> {
    let mut d = Vec::with_capacity(JOINTS);
    let mut depths = Vec::with_capacity(JOINTS);
    for (j, w) in pa.shared(pb) {
        let (xa, xb) = (&pa.rays[j], &pb.rays[j]);
        match triangulate_depths(pose, xa, xb) {
            Some((za, zb)) if za > 0.0 && zb > 0.0 => {
                depths.push(za);
                d.push((j, sampson(e, xa, xb) * focal, w));
            }
            _ => d.push((j, f64::INFINITY, w)),
        }
    }
    if d.len() < MIN_SHARED_JOINTS {
        return None;
    }
    let plausible = depths.len() >= 3 && {
        let m = median(&mut depths);
        let mut dev: Vec<f64> = depths.iter().map(|z| (z - m).abs()).collect();
        median(&mut dev) <= MAX_DEPTH_SPREAD * m
    };
    if !plausible {
        d.iter_mut().for_each(|x| x.1 = f64::INFINITY);
    }
    Some(d)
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
    fn score(&self, pose: &RelativePose, frames: &[usize]) -> f64 {
        let e = pose.essential();
        let t2 = self.options.inlier_px * self.options.inlier_px;
        let mut cost = 0.0;
        for &f in frames {
            let (va, vb) = self.views(f);
            for pa in va {
                let best = vb
                    .iter()
                    .filter_map(|pb| {
                        let d = joint_distances(pose, &e, pa, pb, self.focal)?;
                        Some(d.iter().map(|x| (x.1 * x.1).min(t2)).sum::<f64>() / d.len() as f64)
                    })
                    .fold(t2, f64::min);
                cost += best;
            }
        }
        cost
    }

    /// One hypothesis' correspondences, or `None` when too few joints are shared.
    fn sample(&self, rng: &mut StdRng, pick: &WeightedIndex<f64>) -> Option<Vec<Correspondence>> {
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
        pose: &RelativePose,
        thr: f64,
    ) -> (Vec<PersonMatch>, Vec<Correspondence>, Vec<f64>) {
        let e = pose.essential();
        let mut matches = Vec::new();
        let mut inliers = Vec::new();
        let mut distances = Vec::new();
        for &f in &self.frames {
            let (va, vb) = self.views(f);
            let mut candidates = Vec::new();
            for (ia, pa) in va.iter().enumerate() {
                for (ib, pb) in vb.iter().enumerate() {
                    if let Some(mut d) = joint_distances(pose, &e, pa, pb, self.focal) {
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

/// The MSAC cost of a given relative pose of cameras `a < b` over every frame
/// both see (what RANSAC minimises; for diagnostics and tests).
pub fn cost_of(
    obs: &Observations,
    a: usize,
    b: usize,
    options: PairOptions,
    pose: &RelativePose,
) -> f64 {
    let data = pair_data(obs, a, b, options);
    data.score(pose, &data.frames)
}

fn pair_data(obs: &Observations, a: usize, b: usize, options: PairOptions) -> PairData<'_> {
    let frames: Vec<usize> = (0..obs.poses.len())
        .filter(|&f| !obs.poses[f][a].is_empty() && !obs.poses[f][b].is_empty())
        .collect();
    PairData { obs, a, b, focal: (obs.focal_px[a] * obs.focal_px[b]).sqrt(), frames, options }
}

/// Solves cameras `a < b`; `None` when they share too little to say.
pub fn solve_pair(
    obs: &Observations,
    a: usize,
    b: usize,
    options: PairOptions,
) -> Option<PairModel> {
    let data = pair_data(obs, a, b, options);
    if data.frames.is_empty() {
        return None;
    }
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
    let mut best: Option<(f64, RelativePose)> = None;
    // Refits a pose on the joints it explains within `thr`: linear, then the
    // Sampson distance minimised; `None` when they are too few.
    // Two starts, the pose itself and a linear fit on its inliers (which can
    // leave a shallow valley the pose sits in); the better scoring wins.
    let refit = |pose: &RelativePose, thr: f64| -> Option<RelativePose> {
        let (_, inliers, _) = data.matches(pose, thr);
        if inliers.len() < 8 {
            return None;
        }
        let near = refine_pose(pose, &inliers);
        let linear = eight_point(&inliers)
            .and_then(|e| pose_by_cheirality(&e, &inliers))
            .map(|(p, _)| refine_pose(&p, &inliers));
        match linear {
            Some(l) if data.score(&l, &scored) < data.score(&near, &scored) => Some(l),
            _ => Some(near),
        }
    };
    let hint = options.hint.into_iter();
    let drawn = (0..options.hypotheses).filter_map(|_| {
        let sample = data.sample(&mut rng, &pick)?;
        let e = eight_point(&sample)?;
        pose_by_cheirality(&e, &sample).map(|(pose, _)| pose)
    });
    for pose in hint.chain(drawn) {
        let cost = data.score(&pose, &scored);
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, pose));
            // Local optimisation (Chum et al. 2003): a hypothesis from a few
            // noisy joints is only near the truth; refitting it on the
            // joints it explains (with a looser threshold) lands on it.
            let mut local = pose;
            for round in 0..4 {
                let loose = if round < 2 { 2.0 } else { 1.0 };
                let Some(next) = refit(&local, loose * options.inlier_px) else { break };
                local = next;
                let c = data.score(&local, &scored);
                if best.as_ref().is_none_or(|b| c < b.0) {
                    best = Some((c, local));
                }
            }
        }
    }
    // The final refit over every frame, kept only where it scores better.
    let (_, mut pose) = best?;
    let mut cost = data.score(&pose, &data.frames);
    for _ in 0..3 {
        let Some(next) = refit(&pose, options.inlier_px) else { break };
        let c = data.score(&next, &data.frames);
        if c >= cost {
            break;
        }
        (pose, cost) = (next, c);
    }
    data.model_at(pose)
}

/// Cameras `a < b` at a given relative pose (no search): the people it
/// matches and its inliers, to check a calibration as it is.
pub fn pair_at(
    obs: &Observations,
    a: usize,
    b: usize,
    options: PairOptions,
    pose: RelativePose,
) -> Option<PairModel> {
    pair_data(obs, a, b, options).model_at(pose)
}

impl PairData<'_> {
    /// The pair at `pose`: its person matches and inliers (`None`: no joint
    /// within the threshold).
    fn model_at(&self, pose: RelativePose) -> Option<PairModel> {
        let (matches, inliers, mut distances) = self.matches(&pose, self.options.inlier_px);
        if distances.is_empty() {
            return None;
        }
        Some(PairModel {
            a: self.a,
            b: self.b,
            pose,
            matches,
            inlier_joints: inliers.len(),
            median_px: median(&mut distances),
        })
    }
}

/// Every pair of cameras, in parallel; pairs with nothing in common are absent.
pub fn solve_pairs(
    obs: &Observations,
    options: &dyn Fn(usize, usize) -> PairOptions,
) -> Vec<PairModel> {
    let n = obs.cameras();
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|a| (a + 1..n).map(move |b| (a, b))).collect();
    let opts: Vec<PairOptions> = pairs.iter().map(|&(a, b)| options(a, b)).collect();
    pairs
        .par_iter()
        .zip(opts.par_iter())
        .filter_map(|(&(a, b), &o)| solve_pair(obs, a, b, o))
        .collect()
}
