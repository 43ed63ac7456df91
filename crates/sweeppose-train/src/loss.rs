//! The differentiable read-out and the loss of a training step.
//!
//! Soft-argmax is made differentiable by choosing each row's window from the
//! probabilities' values (as `softargmax::window` does at inference) and
//! differentiating the mass-normalised expectation inside it,
//! `Σ i·P_i / (Σ P_i + 1e-8)` — exactly what the release differentiates.
//!
//! Losses are in millimetres, the release's form:
//! `L = smooth_l1(w·e, sum) / (Σ w + 1e-8)` with `e = (pred − target)·step_mm`
//! and Huber β = 1 mm. Person level: `w = 1` (a batch holds real persons
//! only). Joint level: `w` = the target joint's confidence (0 = ignored).
//! The weight multiplies the error before the Huber function, as the
//! release's `smooth_l1(pred·w, gt·w)` does; for the {0, 1} confidences
//! of synthetic training both readings agree.

use burn::prelude::*;

use sweeppose_core::config::SoftArgmax;
use sweeppose_core::softargmax;

/// Huber β of both losses, mm.
pub const SMOOTH_L1_BETA_MM: f32 = 1.0;
/// Keeps an all-zero weight sum (or window mass) from dividing by zero, as
/// the release does.
const EPS: f32 = 1e-8;

/// The two smooth-L1 losses of a step, mm (weighted means, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Losses {
    pub person_mm: f32,
    pub relative_mm: f32,
}

/// Differentiable soft-argmax of each row of `probs` `[rows, D]`: the window
/// `mode` picks from the values (`softargmax::window`), then
/// `Σ i·P_i / (Σ P_i + 1e-8)` over it, as a tensor `[rows]` on `probs`'
/// device. Its value is `softargmax::read_index` (in f32).
pub fn soft_argmax(probs: Tensor<2>, mode: SoftArgmax) -> Tensor<1> {
    let [rows, planes] = probs.dims();
    let device = probs.device();
    let values = to_f32_vec(probs.clone());
    let mut mask = vec![0.0f32; rows * planes];
    for (row, (p, m)) in values.chunks(planes).zip(mask.chunks_mut(planes)).enumerate() {
        let w = softargmax::window(p, mode);
        debug_assert!(w.end <= planes, "row {row}");
        m[w].fill(1.0);
    }
    let index: Vec<f32> = (0..rows * planes).map(|i| (i % planes) as f32).collect();
    // Constants: no gradient flows into the window choice, which is
    // piecewise constant anyway.
    let mask = Tensor::<2>::from_data(TensorData::new(mask, [rows, planes]), &device);
    let index = Tensor::<2>::from_data(TensorData::new(index, [rows, planes]), &device);
    let inside = probs * mask;
    let moment = (inside.clone() * index).sum_dim(1).reshape([rows]);
    let mass = inside.sum_dim(1).reshape([rows]);
    moment / mass.add_scalar(EPS)
}

/// `Σ smooth_l1(w·e) / (Σ w + 1e-8)` with Huber β = [`SMOOTH_L1_BETA_MM`],
/// a tensor `[1]`.
pub fn weighted_smooth_l1(error_mm: Tensor<1>, weight: Tensor<1>) -> Tensor<1> {
    let beta = SMOOTH_L1_BETA_MM;
    let a = (error_mm * weight.clone()).abs();
    // With c = min(a, β): ½c²/β + (a − c) is ½a²/β below β and a − ½β above,
    // the Huber function, written without a branch so it stays differentiable.
    let c = a.clone().clamp_max(beta);
    let loss = c.clone().square().mul_scalar(0.5 / beta) + (a - c);
    loss.sum() / weight.sum().add_scalar(EPS)
}

/// The values of an f32 tensor, row-major.
pub(crate) fn to_f32_vec<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
    // Our tensors are f32 on flex; `into_data_as` converts if ever not.
    tensor.into_data_as::<f32>().try_into_vec::<f32>().expect("f32 tensor data reads back as f32")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of softmax(pseudo-random logits), some peaked, some flat.
    fn probability_rows(rows: usize, planes: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(rows * planes);
        for r in 0..rows {
            let logits: Vec<f32> = (0..planes)
                .map(|i| {
                    let x = ((r * 31 + i * 17) % 23) as f32 / 23.0;
                    let peak = -((i as f32 - (r * 5 % planes) as f32) / 2.0).powi(2);
                    (r % 4) as f32 * peak + 2.0 * x
                })
                .collect();
            let max = logits.iter().fold(f32::MIN, |m, v| m.max(*v));
            let z: f32 = logits.iter().map(|v| (v - max).exp()).sum();
            out.extend(logits.iter().map(|v| (v - max).exp() / z));
        }
        out
    }

    #[test]
    fn soft_argmax_matches_read_index_in_every_mode() {
        let (rows, planes) = (12, 16);
        let p = probability_rows(rows, planes);
        let modes = [
            SoftArgmax::Plain,
            SoftArgmax::Sliding { window: 4 },
            SoftArgmax::FixedWindows { window: 4 },
            SoftArgmax::FixedWindows { window: 5 },
            SoftArgmax::Sliding { window: 16 },
        ];
        for device in [Device::flex(), Device::flex().autodiff()] {
            for mode in modes {
                let t = Tensor::<2>::from_data(TensorData::new(p.clone(), [rows, planes]), &device);
                let got = to_f32_vec(soft_argmax(t, mode));
                for (r, row) in p.chunks(planes).enumerate() {
                    let want = softargmax::read_index(row, mode);
                    assert!(
                        (f64::from(got[r]) - want).abs() < 1e-4,
                        "{mode:?} row {r}: {} vs {want}",
                        got[r]
                    );
                }
            }
        }
        // The windowed modes really differ from the plain one on these rows.
        for mode in &modes[1..4] {
            assert!(p.chunks(planes).any(|row| {
                (softargmax::read_index(row, SoftArgmax::Plain)
                    - softargmax::read_index(row, *mode))
                .abs()
                    > 0.1
            }));
        }
    }

    #[test]
    fn soft_argmax_gradient_is_that_of_the_window_expectation() {
        // d/dP_i of Σ k·P_k / Σ P_k over the window is (i − pred) / mass
        // inside it and 0 outside.
        let planes = 16;
        let p = probability_rows(4, planes)[3 * planes..].to_vec();
        let mode = SoftArgmax::FixedWindows { window: 4 };
        let device = Device::flex().autodiff();
        let t =
            Tensor::<2>::from_data(TensorData::new(p.clone(), [1, planes]), &device).require_grad();
        let pred = soft_argmax(t.clone(), mode);
        let grads = pred.clone().sum().backward();
        let grad = to_f32_vec(t.grad(&grads).expect("input requires grad"));
        let w = softargmax::window(&p, mode);
        assert!(w.start > 0 || w.end < planes, "window is a strict part");
        let pred = f64::from(to_f32_vec(pred)[0]);
        let mass: f64 = p[w.clone()].iter().map(|v| f64::from(*v)).sum();
        for (i, g) in grad.iter().enumerate() {
            let want = if w.contains(&i) { (i as f64 - pred) / (mass + 1e-8) } else { 0.0 };
            assert!((f64::from(*g) - want).abs() < 1e-4, "plane {i}: {g} vs {want}");
        }
    }

    #[test]
    fn smooth_l1_is_huber_with_a_one_mm_beta() {
        let device = Device::flex();
        let e = Tensor::<1>::from_data(TensorData::new(vec![0.5f32, -3.0, 2.0], [3]), &device);
        let w = Tensor::<1>::from_data(TensorData::new(vec![1.0f32, 1.0, 0.0], [3]), &device);
        // (½·0.25 + (3 − ½) + 0) / 2
        let got = weighted_smooth_l1(e, w).into_scalar::<f32>();
        assert!((got - (0.125 + 2.5) / 2.0).abs() < 1e-6, "{got}");
    }
}
