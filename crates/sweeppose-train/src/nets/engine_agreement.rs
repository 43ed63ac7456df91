//! The inference engine (`sweeppose_core::nets::Engine`) against the burn
//! networks it was built from: the one test that training's graph and the
//! engine agree, kernel by kernel.

use super::tests::{fixed_volumes, logits as burn_logits, scrambled_model};
use burn::prelude::*;
use sweeppose_core::estimate::DepthReader;
use sweeppose_core::nets::engine::PASS;
use sweeppose_core::nets::{Engine, Kernel};

/// The kernels this CPU runs; the others are skipped, saying so (CI must
/// pass on AVX2-only machines).
fn kernels_here() -> Vec<Kernel> {
    for k in Kernel::ALL.into_iter().filter(|k| !k.is_available()) {
        eprintln!("skipped: the {} kernel (this CPU lacks its features)", k.name());
    }
    Kernel::available()
}

/// The largest difference, relative to the largest reference value.
fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max) / scale
}

/// Every kernel this CPU has gives burn's logits, for both networks, at
/// batch sizes that leave partial row blocks and odd task counts, and
/// at a plane count that is not a multiple of any row block.
#[test]
fn every_kernel_matches_the_burn_networks() {
    let model = scrambled_model(42);
    for kernel in kernels_here() {
        let engine =
            Engine::new(&model.to_model().expect("exports"), kernel).expect("available kernel");
        // Relative to the largest logit. fp32 kernels sum in another
        // order than burn (measured ~5e-7); bf16 rounds activations and
        // weights to 8 significant bits (measured ~5e-3). PoseNet is
        // fp32 under every kernel.
        let (posenet_tol, tol) = (5e-6, if kernel.is_reduced() { 2e-2 } else { 5e-6 });
        for (batch, planes) in [(1, 64), (3, 64), (2, 37)] {
            let input = fixed_volumes(batch, 17, planes);
            let shape = [batch, 17, planes];
            let want = burn_logits(|x| model.posenet.forward(x), &input, shape);
            let mut got = Vec::new();
            engine.posenet_logits(&input, planes, &mut got);
            let d = max_abs_diff(&got, &want);
            assert!(d < posenet_tol, "{} posenet b{batch} d{planes}: {d}", kernel.name());
            let want = burn_logits(|x| model.jointnet.forward(x), &input, shape);
            engine.jointnet_logits(&input, planes, &mut got);
            let d = max_abs_diff(&got, &want);
            assert!(d < tol, "{} jointnet b{batch} d{planes}: {d}", kernel.name());
        }
    }
}

/// A batch of several passes (spread over the pool, the last one short)
/// gives each item what it gets alone.
#[test]
fn a_batch_of_many_passes_gives_each_item_its_own_logits() {
    let model = scrambled_model(3);
    let batch = 2 * PASS + 5;
    let input = fixed_volumes(batch, 17, 64);
    for kernel in kernels_here() {
        let engine =
            Engine::new(&model.to_model().expect("exports"), kernel).expect("available kernel");
        let mut all = Vec::new();
        engine.jointnet_logits(&input, 64, &mut all);
        let mut one = Vec::new();
        for (item, volume) in input.chunks_exact(17 * 64).enumerate() {
            engine.jointnet_logits(volume, 64, &mut one);
            assert_eq!(one, all[item * 17 * 64..(item + 1) * 17 * 64], "{}", kernel.name());
        }
    }
}

#[test]
fn repeated_passes_with_other_shapes_reuse_scratch_correctly() {
    // Scratch buffers are pooled: a pass at another plane count or batch
    // size must not see a previous pass's rows.
    let model = scrambled_model(7);
    let engine = Engine::new(&model.to_model().expect("exports"), Kernel::Portable)
        .expect("portable runs anywhere");
    let a = fixed_volumes(4, 17, 64);
    let b = fixed_volumes(1, 17, 40);
    let (mut first, mut other, mut again) = (Vec::new(), Vec::new(), Vec::new());
    engine.jointnet_logits(&a, 64, &mut first);
    engine.jointnet_logits(&b, 40, &mut other);
    engine.jointnet_logits(&a, 64, &mut again);
    assert_eq!(first, again);
    let mut alone = Vec::new();
    engine.jointnet_logits(&b, 40, &mut alone);
    assert_eq!(other, alone);
}

#[test]
fn the_engine_reads_the_same_depths_as_the_model() {
    let model = scrambled_model(9);
    let engine = Engine::new(&model.to_model().expect("exports"), Kernel::best())
        .expect("best is available");
    let input = fixed_volumes(5, 17, 64);
    let (mut want, mut got) = (Vec::new(), Vec::new());
    model.relative_depths(&input, 17, 64, &mut want);
    engine.relative_depths(&input, 17, 64, &mut got);
    assert_eq!(want.len(), got.len());
    let tol = if Kernel::best().is_bf16() { 0.5 } else { 1e-3 };
    for (w, g) in want.iter().zip(&got) {
        assert!((w.index - g.index).abs() < tol, "{w:?} vs {g:?}");
    }
    model.person_depths(&input, 17, 64, &mut want);
    engine.person_depths(&input, 17, 64, &mut got);
    for (w, g) in want.iter().zip(&got) {
        assert!((w.index - g.index).abs() < tol, "{w:?} vs {g:?}");
    }
}

/// The shipped Shelf model on a synthetic Shelf frame: every per-view
/// joint the engine places is within 0.01 mm of burn's with the fp32
/// kernels. bf16 meets the speed issue's mean bound (0.1 mm) but not its
/// 0.5 mm max (this frame: 0.68 mm; docs/performance.md), so its max
/// here is a guard against regressions at 1 mm, not that bound. int8
/// meets the mean bound over the Shelf test set (0.072 mm;
/// docs/performance.md) but not on this one frame (measured 0.130 mm
/// on average, 6.5 mm at most), so its bounds here are regression guards
/// at 0.2 and 10 mm.
#[test]
fn every_kernel_places_joints_where_the_training_graph_does() {
    use rand::SeedableRng;
    use sweeppose_core::estimate::{Estimator, Workspace};
    use sweeppose_core::test_support::{shelf_people, shelf_rig};
    let path = sweeppose_core::test_support::repo_root().join("models/shelf.safetensors");
    let model = super::BurnModel::load(&path).expect("the shipped Shelf model loads");
    let plain = model.to_model().expect("exports");
    let rig = shelf_rig();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let params = sweeppose_core::synth::ObserveParams { noise_px: 1.0 };
    let (frame, _) = sweeppose_core::synth::observe(&rig, &shelf_people(), &params, 0, &mut rng);
    let config = model.config.clone();
    let burn = Estimator::new(&rig, config.clone(), &model).expect("rig has overlap");
    let want = burn.view_poses(&frame, &mut Workspace::default());
    assert!(want.len() >= 10);
    for kernel in kernels_here() {
        let engine = Engine::new(&plain, kernel).expect("available");
        let est = Estimator::new(&rig, config.clone(), engine).expect("rig has overlap");
        let got = est.view_poses(&frame, &mut Workspace::default());
        assert_eq!(got.len(), want.len());
        let (max_mm, mean_mm) = match kernel {
            k if k.is_bf16() => (1.0, 0.1),
            k if k.is_int8() => (10.0, 0.2),
            _ => (0.01, 0.01),
        };
        let mut moves = Vec::new();
        for (g, w) in got.iter().zip(&want) {
            for (a, b) in g.pose.keypoints.iter().zip(&w.pose.keypoints) {
                moves
                    .push(((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (a.z - b.z).powi(2)).sqrt());
            }
        }
        let mean = moves.iter().sum::<f64>() / moves.len() as f64;
        let max = moves.iter().fold(0.0f64, |m, d| m.max(*d));
        eprintln!("{}: joints moved {mean:.4} mm on average, {max:.3} mm at most", kernel.name());
        assert!(max < max_mm, "{}: a joint moved {max} mm", kernel.name());
        assert!(mean < mean_mm, "{}: joints moved {mean} mm on average", kernel.name());
    }
}

#[test]
fn an_empty_batch_gives_no_logits() {
    let engine = Engine::new(&scrambled_model(1).to_model().expect("exports"), Kernel::Portable)
        .expect("portable");
    let mut out = vec![1.0];
    engine.posenet_logits(&[], 64, &mut out);
    assert!(out.is_empty());
}

#[test]
fn flops_match_the_architecture() {
    let engine = Engine::new(&scrambled_model(1).to_model().expect("exports"), Kernel::Portable)
        .expect("portable");
    // JointNet: (2·J·H + 14·3·H²) MACs per plane; 88.6 MFLOP at D = 64.
    let want = 2.0 * 64.0 * (2.0 * 17.0 * 128.0 + 14.0 * 3.0 * 128.0 * 128.0);
    assert_eq!(engine.jointnet_flops(64), want);
    assert!((want / 1e6 - 88.6).abs() < 0.1);
    let want = 2.0 * 64.0 * (17.0 * 128.0 + 2.0 * 3.0 * 128.0 * 128.0 + 128.0);
    assert_eq!(engine.posenet_flops(64), want);
}

#[test]
fn kernel_names_round_trip() {
    for k in Kernel::ALL {
        assert_eq!(Kernel::from_name(k.name()), Some(k));
    }
    assert_eq!(Kernel::from_name("nope"), None);
    assert!(Kernel::available().contains(&Kernel::Portable));
    assert!(Kernel::best().is_available());
}

/// Conv (no bias), then BN and ReLU if `bn`, in f64; `x` is `[channel][plane]`.
#[allow(clippy::needless_range_loop)] // index form mirrors the formula
fn reference_layer(
    t: &sweeppose_core::nets::NamedTensors,
    prefix: &str,
    x: &[Vec<f64>],
    dil: usize,
    bn: bool,
) -> Vec<Vec<f64>> {
    let (shape, w) = &t[&format!("{prefix}.conv.weight")];
    let (co, ci, k) = (shape[0], shape[1], shape[2]);
    let d = x[0].len();
    let half = (k as isize - 1) / 2;
    let mut y = vec![vec![0.0; d]; co];
    for o in 0..co {
        for p in 0..d {
            let mut s = 0.0;
            for i in 0..ci {
                for tt in 0..k {
                    let q = p as isize + (tt as isize - half) * dil as isize;
                    if q >= 0 && (q as usize) < d {
                        s += w[(o * ci + i) * k + tt] as f64 * x[i][q as usize];
                    }
                }
            }
            y[o][p] = s;
        }
    }
    if bn {
        let g = |n: &str| t[&format!("{prefix}.bn.{n}")].1.clone();
        let (ga, be, me, va) = (g("gamma"), g("beta"), g("running_mean"), g("running_var"));
        for o in 0..co {
            for p in 0..d {
                let v = (y[o][p] - me[o] as f64) / (va[o] as f64 + 1e-5).sqrt() * ga[o] as f64
                    + be[o] as f64;
                y[o][p] = v.max(0.0);
            }
        }
    }
    y
}

/// Burn and the engine against JointNet written out from its tensors in
/// f64, without folding: both within float rounding of it.
#[test]
fn burn_and_the_engine_match_an_f64_reference() {
    let model = scrambled_model(42);
    let t = model.named_tensors(std::path::Path::new("x")).unwrap();
    let input = fixed_volumes(1, 17, 64);
    let x0: Vec<Vec<f64>> =
        input.chunks(64).map(|r| r.iter().map(|v| *v as f64).collect()).collect();
    let mut x = reference_layer(&t, "jointnet.input", &x0, 1, true);
    let dil = [1, 2, 4, 8, 16, 32, 1];
    for u in 0..2 {
        let mut y = x.clone();
        for (b, d) in dil.iter().enumerate() {
            y = reference_layer(&t, &format!("jointnet.res.{u}.block.{b}"), &y, *d, true);
        }
        for (xc, yc) in x.iter_mut().zip(&y) {
            for (a, b) in xc.iter_mut().zip(yc) {
                *a += b;
            }
        }
    }
    let out = reference_layer(&t, "jointnet.output", &x, 1, false);
    let want: Vec<f32> = out.iter().flatten().map(|v| *v as f32).collect();
    let xb = Tensor::<3>::from_data(TensorData::new(input.clone(), [1, 17, 64]), &Device::flex());
    let burn: Vec<f32> = model.jointnet.forward(xb).into_data().try_into_vec::<f32>().unwrap();
    let engine = Engine::new(&model.to_model().expect("exports"), Kernel::Portable).unwrap();
    let mut got = Vec::new();
    engine.jointnet_logits(&input, 64, &mut got);
    // Measured: 1.6e-7 (burn) and 1.3e-7 (engine) on logits up to 0.4.
    assert!(max_abs_diff(&burn, &want) < 2e-6);
    assert!(max_abs_diff(&got, &want) < 2e-6);
}
