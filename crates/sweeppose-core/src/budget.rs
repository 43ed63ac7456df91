//! What a live stream may spend on one frame ([`crate::Stream`]): a bound on
//! the 2D poses of a view that go into the method, whatever a frame holds,
//! and, given a latency budget, the cheaper model and fewer poses where the
//! frame would take longer than the budget allows. What was left out is said
//! ([`Dropped`]), never silent.
//!
//! A frame's cost is predicted from its shape, not timed ahead: [`work`]
//! counts, per target pose, one network pass and, per reference view it is
//! swept against, that view's fixed cost and one match per reference pose.
//! One rate per model (ms per unit of work) turns that into milliseconds,
//! learnt from the frames the stream has run (a moving average), so the plan
//! follows the machine it runs on.

use serde::Serialize;

/// The poses of one view a stream sweeps at most, unless told otherwise:
/// far more people than any one camera of a capture sees (a crowd of 16 puts
/// about 17 detections in a view), few enough that a hostile frame of 999
/// poses in each of two views answers within a second (docs/reliability.md).
pub const STREAM_MAX_POSES_PER_VIEW: usize = 100;

/// Units of work of one target pose's two networks, in matches of one
/// reference pose over both levels' planes, and of a reference view's fixed
/// cost (projecting and scoring the target's joints), from the shares of a
/// frame's time on the 2-core Zen 3 (docs/performance.md, "A latency
/// budget"): a target pose's networks take about 0.5 ms (the generic model)
/// or a tenth of it (its fast variant), a match and the support test of a
/// reference pose about 1 µs. Relative costs only; the rate learnt per model
/// scales them.
const NETWORK_UNITS: [f64; 2] = [500.0, 50.0];
const VIEW_UNITS: f64 = 12.0;
const POSE_UNITS: f64 = 2.0;

/// Milliseconds per unit before a model has run a frame: what the 2-core
/// development machine (Zen 3) measured, so that a first frame is planned
/// as well as the ones after it.
const PRIOR_MS_PER_UNIT: f64 = 5e-4;

/// The share of the budget a plan may fill: the rest is room for the
/// machine's own noise (the same frame can take twice as long a minute
/// later) and for reading and writing the line.
const PLAN_SHARE: f64 = 0.6;

/// How fast the learnt rate follows the latest frame.
const RATE_WEIGHT: f64 = 0.2;

/// What a stream may spend on one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameBudget {
    /// Poses of one view that go into the method at most; beyond them the
    /// least confident (summed keypoint confidence) are dropped. At least 1.
    pub max_poses_per_view: usize,
    /// Milliseconds one frame may take (`None`: no time budget). Within it
    /// the fast model runs where the pipeline's own would not fit, then
    /// fewer poses per view.
    pub max_latency_ms: Option<f64>,
}

impl Default for FrameBudget {
    fn default() -> Self {
        FrameBudget { max_poses_per_view: STREAM_MAX_POSES_PER_VIEW, max_latency_ms: None }
    }
}

/// What the method left out of one frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Dropped {
    /// The fast model ran in place of the pipeline's own.
    pub fast_model: bool,
    /// Per camera (rig index), the poses left out: the least confident.
    pub poses: Vec<(usize, usize)>,
    /// The frame's predicted cost as run, ms (`None` without a time budget).
    pub planned_ms: Option<f64>,
}

impl Dropped {
    /// Nothing was left out.
    pub fn is_empty(&self) -> bool {
        !self.fast_model && self.poses.is_empty()
    }

    /// Poses left out in all.
    pub fn pose_count(&self) -> usize {
        self.poses.iter().map(|&(_, n)| n).sum()
    }
}

/// A frame's units of work with `counts[v]` poses in view `v`, each target
/// view swept against the views `references[t]` marks (every other view
/// where it marks none), on model `model` (0: the pipeline's, 1: the fast).
pub(crate) fn work(counts: &[usize], references: Option<&[Vec<bool>]>, model: usize) -> f64 {
    let mut units = 0.0;
    for (t, &n_t) in counts.iter().enumerate() {
        if n_t == 0 {
            continue;
        }
        let swept: f64 = counts
            .iter()
            .enumerate()
            .filter(|&(v, &n)| {
                v != t && n > 0 && references.is_none_or(|r| r.get(t).is_none_or(|m| m[v]))
            })
            .map(|(_, &n)| VIEW_UNITS + POSE_UNITS * n as f64)
            .sum();
        units += n_t as f64 * (NETWORK_UNITS[model] + swept);
    }
    units
}

/// The stream's planner: the budget, and the rate learnt per model.
#[derive(Debug, Clone)]
pub(crate) struct Planner {
    pub(crate) budget: FrameBudget,
    rates: [Option<f64>; 2],
}

/// How one frame is to be run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plan {
    /// 0: the pipeline's model, 1: the fast one.
    pub(crate) model: usize,
    /// Poses kept per view at most.
    pub(crate) cap: usize,
    pub(crate) planned_ms: Option<f64>,
}

impl Planner {
    pub(crate) fn new(budget: FrameBudget) -> Self {
        Planner { budget, rates: [None; 2] }
    }

    fn rate(&self, model: usize) -> f64 {
        self.rates[model].or(self.rates[1 - model]).unwrap_or(PRIOR_MS_PER_UNIT)
    }

    /// The plan for a frame of `counts` poses per view: the pipeline's model
    /// with every pose up to the cap where it fits the budget, else the fast
    /// model (where `fast` says there is one), else the most poses per view
    /// that fit (one at least).
    /// `spent_ms` of the budget went before the frame reached the stream
    /// (reading and parsing its line).
    pub(crate) fn plan(
        &self,
        counts: &[usize],
        references: Option<&[Vec<bool>]>,
        fast: bool,
        spent_ms: f64,
    ) -> Plan {
        let cap = self.budget.max_poses_per_view.max(1);
        let Some(budget) = self.budget.max_latency_ms else {
            return Plan { model: 0, cap, planned_ms: None };
        };
        let allowed = (budget - spent_ms.max(0.0)) * PLAN_SHARE;
        let ms = |model: usize, cap: usize| {
            let kept: Vec<usize> = counts.iter().map(|&n| n.min(cap)).collect();
            work(&kept, references, model) * self.rate(model)
        };
        let models: &[usize] = if fast { &[0, 1] } else { &[0] };
        for &model in models {
            let planned = ms(model, cap);
            if planned <= allowed {
                return Plan { model, cap, planned_ms: Some(planned) };
            }
        }
        // Fewer poses per view on the cheapest model: the most that fit.
        let model = *models.last().unwrap_or(&0);
        let most = counts.iter().copied().max().unwrap_or(0).min(cap);
        let (mut lo, mut hi) = (1usize, most.max(1));
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if ms(model, mid) <= allowed { lo = mid } else { hi = mid - 1 }
        }
        Plan { model, cap: lo, planned_ms: Some(ms(model, lo)) }
    }

    /// Learns from a frame that ran on `model` with `counts` poses per view
    /// in `elapsed_ms`.
    pub(crate) fn learn(
        &mut self,
        counts: &[usize],
        references: Option<&[Vec<bool>]>,
        model: usize,
        elapsed_ms: f64,
    ) {
        let units = work(counts, references, model);
        // A frame of one pose or none says nothing about the rate.
        if units < NETWORK_UNITS[model] * 2.0 || !elapsed_ms.is_finite() {
            return;
        }
        let latest = elapsed_ms / units;
        self.rates[model] = Some(match self.rates[model] {
            Some(r) => r + RATE_WEIGHT * (latest - r),
            None => latest,
        });
    }
}

/// The indices of the `cap` most confident of `confidences` (summed
/// keypoint confidences of a view's poses), in their order; the earlier
/// first where two are equal.
pub(crate) fn most_confident(confidences: &[f64], cap: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..confidences.len()).collect();
    order.sort_by(|&a, &b| confidences[b].total_cmp(&confidences[a]).then(a.cmp(&b)));
    order.truncate(cap);
    order.sort_unstable();
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_counts_networks_views_and_matches() {
        // Two views of 3 and 2 poses: each of view 0's three is swept against
        // view 1 (its fixed cost and 2 matches), and each of view 1's two
        // against view 0 (3 matches).
        let w = work(&[3, 2], None, 0);
        let want = 3.0 * (NETWORK_UNITS[0] + VIEW_UNITS + 2.0 * POSE_UNITS)
            + 2.0 * (NETWORK_UNITS[0] + VIEW_UNITS + 3.0 * POSE_UNITS);
        assert_eq!(w, want);
        // A view its target is not swept against costs it nothing.
        let refs = vec![vec![false, false], vec![true, false]];
        let w = work(&[3, 2], Some(&refs), 0);
        assert_eq!(
            w,
            3.0 * NETWORK_UNITS[0] + 2.0 * (NETWORK_UNITS[0] + VIEW_UNITS + 3.0 * POSE_UNITS)
        );
    }

    #[test]
    fn without_a_time_budget_the_plan_is_the_cap_alone() {
        let p = Planner::new(FrameBudget::default());
        let plan = p.plan(&[999, 999], None, true, 0.0);
        assert_eq!(plan, Plan { model: 0, cap: STREAM_MAX_POSES_PER_VIEW, planned_ms: None });
    }

    #[test]
    fn a_budget_takes_the_fast_model_then_fewer_poses() {
        let mut p =
            Planner::new(FrameBudget { max_poses_per_view: 100, max_latency_ms: Some(50.0) });
        // Learnt: 0.4 µs per unit on both models.
        let rate = 4e-4;
        p.learn(&[8; 16], None, 0, work(&[8; 16], None, 0) * rate);
        p.learn(&[8; 16], None, 1, work(&[8; 16], None, 1) * rate);
        let small = p.plan(&[2, 2, 2], None, true, 0.0);
        assert_eq!((small.model, small.cap), (0, 100));
        let fits_fast = |counts: &[usize]| {
            work(counts, None, 0) * rate > 30.0 && work(counts, None, 1) * rate <= 30.0
        };
        assert!(fits_fast(&[8; 16]), "16 x 8 should need the fast model at 50 ms");
        assert_eq!(p.plan(&[8; 16], None, true, 0.0).model, 1);
        // Without a fast model, fewer poses: the most that fit.
        let plan = p.plan(&[8; 16], None, false, 0.0);
        assert_eq!(plan.model, 0);
        assert!(plan.cap < 8 && plan.planned_ms.unwrap() <= 30.0, "{plan:?}");
        let one_more: Vec<usize> = [8; 16].iter().map(|&n: &usize| n.min(plan.cap + 1)).collect();
        assert!(work(&one_more, None, 0) * rate > 30.0, "the cap is the largest that fits");
        // A hostile frame on the fast model: capped, one pose at least.
        let plan = p.plan(&[999; 31], None, true, 0.0);
        assert!(plan.cap >= 1 && plan.cap < 100, "{plan:?}");
        // Time spent before the frame came (parsing its line) is budget gone.
        assert_eq!(p.plan(&[2, 2, 2], None, true, 60.0).cap, 1);
    }

    #[test]
    fn the_most_confident_are_kept_in_their_order() {
        assert_eq!(most_confident(&[0.5, 3.0, 1.0, 3.0, 0.1], 3), vec![1, 2, 3]);
        assert_eq!(most_confident(&[1.0, 1.0, 1.0], 2), vec![0, 1]);
        assert_eq!(most_confident(&[1.0], 5), vec![0]);
    }
}
