//! How far another engine kernel (e.g. bf16 against fp32) moves a model's
//! joints: the per-view joints before fusion, compared one by one, and both
//! kernels' scores after fusion, on a synthetic test set.

use sweeppose_core::Pipeline;
use sweeppose_core::estimate::Workspace;

// The comparison's rows are part of a synthetic result; named here too.
pub use crate::synthetic::{KernelComparison, KernelScore};
use crate::synthetic::{SyntheticFrame, SyntheticScore};

/// A move larger than this (mm) is counted apart in
/// [`KernelComparison::over_half_mm`].
pub const NOTABLE_MOVE_MM: f64 = 0.5;

/// Why two pipelines cannot be compared.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum KernelCompareError {
    #[error(
        "comparing kernels needs two plane-sweep pipelines; the triangulation baseline has no kernel"
    )]
    NotASweep,
}

/// Runs `set` through `base` and `other` (the same method on two kernels)
/// and compares their per-view joints ([`sweeppose_core::estimate::Estimator::view_poses`])
/// and their fused poses' scores.
pub fn compare_kernels(
    base: &Pipeline,
    other: &Pipeline,
    set: &[SyntheticFrame],
) -> Result<KernelComparison, KernelCompareError> {
    let (Some(a), Some(b)) = (base.estimator(), other.estimator()) else {
        return Err(KernelCompareError::NotASweep);
    };
    let (mut ws_a, mut ws_b) = (Workspace::default(), Workspace::default());
    let mut moves = Vec::new();
    let (mut score_a, mut score_b) = (SyntheticScore::default(), SyntheticScore::default());
    for f in set {
        let (va, vb) = (a.view_poses(&f.frame, &mut ws_a), b.view_poses(&f.frame, &mut ws_b));
        for (pa, pb) in va.iter().zip(&vb) {
            for (ka, kb) in pa.pose.keypoints.iter().zip(&pb.pose.keypoints) {
                if ka.confidence > 0.0 {
                    let d = ((ka.x - kb.x).powi(2) + (ka.y - kb.y).powi(2) + (ka.z - kb.z).powi(2))
                        .sqrt();
                    moves.push(d);
                }
            }
        }
        score_a.add_frame(&f.people, &a.estimate(&f.frame, &mut ws_a).poses);
        score_b.add_frame(&f.people, &b.estimate(&f.frame, &mut ws_b).poses);
    }
    moves.sort_by(f64::total_cmp);
    let n = moves.len().max(1);
    let quantile = |q: f64| moves.get(((n - 1) as f64 * q) as usize).copied().unwrap_or(0.0);
    let over = moves.iter().filter(|d| **d > NOTABLE_MOVE_MM).count();
    Ok(KernelComparison {
        base: KernelScore {
            kernel: base.kernel().name().to_string(),
            mpjpe_mm: score_a.mpjpe_mm(),
            pcp_percent: score_a.pcp_percent(),
        },
        other: KernelScore {
            kernel: other.kernel().name().to_string(),
            mpjpe_mm: score_b.mpjpe_mm(),
            pcp_percent: score_b.pcp_percent(),
        },
        joints: moves.len(),
        mean_move_mm: moves.iter().sum::<f64>() / n as f64,
        p99_move_mm: quantile(0.99),
        p999_move_mm: quantile(0.999),
        max_move_mm: quantile(1.0),
        over_half_mm: over,
        over_half_mm_percent: 100.0 * over as f64 / n as f64,
    })
}

impl crate::report::Report for KernelComparison {
    fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| kernels | per-view joints | mean move (mm) | 99th / 99.9th percentile (mm) | max (mm) | over 0.5 mm | MPJPE (mm) | PCP (%) |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        s.push_str(&format!(
            "| {} → {} | {} | {:.4} | {:.3} / {:.3} | {:.3} | {} ({:.2} %) | {:.2} → {:.2} | {:.1} → {:.1} |\n",
            self.base.kernel,
            self.other.kernel,
            self.joints,
            self.mean_move_mm,
            self.p99_move_mm,
            self.p999_move_mm,
            self.max_move_mm,
            self.over_half_mm,
            self.over_half_mm_percent,
            self.base.mpjpe_mm,
            self.other.mpjpe_mm,
            self.base.pcp_percent,
            self.other.pcp_percent
        ));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Report;
    use crate::synthetic::{observation, test_set};
    use sweeppose_core::nets::Kernel;
    use sweeppose_core::synth::scene::SceneConfig;
    use sweeppose_core::test_support::{shelf_people, shelf_rig};

    fn set() -> Vec<SyntheticFrame> {
        let scene = SceneConfig { persons: [2, 2], ..observation(1.0, false) };
        test_set(&shelf_rig(), &shelf_people(), &scene, 3, 5).expect("set")
    }

    /// A kernel compared with itself moves nothing and scores the same.
    #[test]
    fn a_kernel_against_itself_moves_no_joint() {
        let p = Pipeline::builder(shelf_rig()).kernel(Kernel::Portable).build().expect("pipeline");
        let c = compare_kernels(&p, &p, &set()).expect("sweeps");
        assert!(c.joints > 0);
        assert_eq!((c.mean_move_mm, c.max_move_mm, c.over_half_mm), (0.0, 0.0, 0));
        assert_eq!(c.base, c.other);
        assert_eq!(c.base.kernel, "portable");
        assert!(c.base.mpjpe_mm < 60.0, "{c:?}");
        let md = c.to_markdown();
        assert!(md.lines().nth(2).expect("row").starts_with("| portable → portable | "), "{md}");
    }

    #[test]
    fn the_triangulation_baseline_has_no_kernel_to_compare() {
        let sweep = Pipeline::builder(shelf_rig()).build().expect("pipeline");
        let tri =
            Pipeline::builder(shelf_rig()).triangulation(Default::default()).build().expect("tri");
        assert_eq!(compare_kernels(&sweep, &tri, &set()), Err(KernelCompareError::NotASweep));
    }
}
