//! The int8 format: weights rounded to i8 with one scale per output channel,
//! layer inputs to u8 with one scale per item, chosen from the item itself.
//!
//! Why per item and at run time rather than one scale per layer calibrated
//! offline: an item's activations are known exactly when its layer runs,
//! and finding their largest value is one pass over a buffer the layer
//! reads anyway (a small part of the layer's work; docs/performance.md).
//! Each item then uses all of its integer range, no calibration set has to
//! ship with a model, and an item's depths do not depend on the other items
//! of its batch. Every input the int8 kernel reads is a ReLU output or a sum
//! of them, so no zero point is needed; a negative value would be clamped
//! to 0, and the tests against fp32 would show it.
//!
//! The ranges keep the kernel's i16 sums exact: it adds two `vpmaddubsw`
//! results (four products of a u8 up to [`ACTIVATION_MAX`] and an i8 up to
//! [`WEIGHT_MAX`] in magnitude) before widening to i32, and that sum stays
//! within i16, so nothing saturates and sums over channels are exact. The
//! price is a 7-bit input range: inputs up to 255 with one widening per
//! `vpmaddubsw` moved joints less but ran 1.82x fp32 instead of 2.0-2.2x
//! (docs/performance.md, "int8 JointNet").

/// The largest u8 an activation is rounded to.
pub(super) const ACTIVATION_MAX: f32 = 127.0;
/// The largest |i8| a weight is rounded to: `4 × 127 × 64 = 32512 ≤ 32767`.
pub(super) const WEIGHT_MAX: f32 = 64.0;
const _: () = assert!(4.0 * ACTIVATION_MAX * WEIGHT_MAX <= i16::MAX as f32);

/// Packs weights `at(tap, cin, cout)` as `[channel block][tap][cin / 4][nr][4]`
/// i8, with each output channel's scale (zero for an all-zero channel).
pub(super) fn pack(
    at: impl Fn(usize, usize, usize) -> f32,
    blocks: usize,
    taps: usize,
    cin: usize,
    cout: usize,
    nr: usize,
) -> (Vec<i8>, Vec<f32>) {
    let quads = cin.div_ceil(4);
    let scales: Vec<f32> = (0..blocks * nr)
        .map(|o| {
            let mut max = 0.0f32;
            for t in 0..taps {
                for c in 0..cin {
                    max = max.max(at(t, c, o).abs());
                }
            }
            if o < cout { max / WEIGHT_MAX } else { 0.0 }
        })
        .collect();
    let mut data = vec![0i8; blocks * taps * quads * nr * 4];
    for nb in 0..blocks {
        for t in 0..taps {
            for q in 0..quads {
                for n in 0..nr {
                    let o = nb * nr + n;
                    for h in 0..4 {
                        let i = (((nb * taps + t) * quads + q) * nr + n) * 4 + h;
                        let s = scales[o];
                        if s > 0.0 {
                            let w = (at(t, 4 * q + h, o) / s).round_ties_even();
                            data[i] = w.clamp(-WEIGHT_MAX, WEIGHT_MAX) as i8;
                        }
                    }
                }
            }
        }
    }
    (data, scales)
}

/// How a layer input is laid out: items of `rows` rows (`pad` zero rows,
/// `planes` rows of values, `pad` zero rows) of `channels` values each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Shape {
    pub rows: usize,
    pub pad: usize,
    pub planes: usize,
    pub channels: usize,
}

/// A layer input in u8, with one scale per item; kept in a pass's scratch.
#[derive(Default)]
pub(in crate::nets::engine) struct Input {
    pub values: Vec<u8>,
    pub item_scales: Vec<f32>,
    /// The layout whose padding rows `values` holds zeros in: they are
    /// never written but by [`Input::quantize`], so a layer of the same
    /// layout as the last leaves them as they are.
    zeroed: Option<(Shape, usize)>,
}

impl Input {
    /// Rounds `values` to u8, item by item, each with its own scale (its
    /// largest value over [`ACTIVATION_MAX`]; 0 for an all-zero item), so
    /// that `value ≈ u8 × scale`. Padding rows are zeros.
    pub(super) fn quantize(&mut self, values: &[f32], shape: Shape) {
        let item_len = shape.rows * shape.channels;
        assert!(values.len().is_multiple_of(item_len), "a layer input of whole items");
        let first = shape.pad * shape.channels;
        let body = shape.planes * shape.channels;
        let zeroed = self.zeroed == Some((shape, values.len()));
        self.values.resize(values.len(), 0);
        self.item_scales.clear();
        for (item, q) in values.chunks_exact(item_len).zip(self.values.chunks_exact_mut(item_len)) {
            let (rows, q_rows) = (&item[first..first + body], &mut q[first..first + body]);
            let max = largest(rows);
            let (scale, inverse) =
                if max > 0.0 { (max / ACTIVATION_MAX, ACTIVATION_MAX / max) } else { (0.0, 0.0) };
            self.item_scales.push(scale);
            round_into(rows, inverse, q_rows);
            if !zeroed {
                q[..first].fill(0);
                q[first + body..].fill(0);
            }
        }
        self.zeroed = Some((shape, values.len()));
    }
}

/// The largest of `values` and 0.
fn largest(values: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present.
        return unsafe { super::x86::largest(values) };
    }
    values.iter().fold(0.0f32, |m, v| m.max(*v))
}

/// `out = clamp(round_ties_even(value × inverse), 0, ACTIVATION_MAX)`.
fn round_into(values: &[f32], inverse: f32, out: &mut [u8]) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present; `out` is as long as `values`.
        done = unsafe { super::x86::round_to_u8(values, inverse, ACTIVATION_MAX as u8, out) };
    }
    for (o, v) in out[done..].iter_mut().zip(&values[done..]) {
        *o = (v * inverse).round_ties_even().clamp(0.0, ACTIVATION_MAX) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_item_uses_its_whole_range_and_padding_stays_zero() {
        let shape = Shape { rows: 4, pad: 1, planes: 2, channels: 32 };
        // Two items: the second is all zeros.
        let mut values = vec![0.0f32; 2 * 4 * 32];
        for (i, v) in values[32..96].iter_mut().enumerate() {
            *v = i as f32 * 0.5;
        }
        let mut input = Input { values: vec![7u8; 3], ..Input::default() };
        input.quantize(&values, shape);
        let (out, scales) = (&input.values, &input.item_scales);
        assert_eq!(*scales, vec![31.5 / ACTIVATION_MAX, 0.0]);
        assert_eq!(out.len(), values.len());
        assert_eq!(out[32 + 63], ACTIVATION_MAX as u8);
        assert!(out[..32].iter().chain(&out[96..]).all(|q| *q == 0));
        for (q, v) in out[32..96].iter().zip(&values[32..96]) {
            assert!((*q as f32 * scales[0] - v).abs() <= scales[0] / 2.0 + 1e-6);
        }
        // Padding left dirty by another layout is zeroed; in the same
        // layout it is left alone, and stays zero.
        input.values.iter_mut().for_each(|q| *q = 9);
        input.quantize(&values[..128], Shape { rows: 2, pad: 0, planes: 2, channels: 32 });
        input.quantize(&values, shape);
        assert!(input.values[..32].iter().chain(&input.values[96..]).all(|q| *q == 0));
        input.quantize(&values, shape);
        assert!(input.values[..32].iter().all(|q| *q == 0));
    }

    #[test]
    fn the_vector_rounding_matches_the_scalar_one() {
        // Values past the range clamp; ties go to even (0.5 → 0, 1.5 → 2).
        let values: Vec<f32> =
            (0..203).map(|i| [0.5, 1.5, 300.0, -2.0][i % 4] + (i / 4) as f32).collect();
        let mut out = vec![0u8; values.len()];
        round_into(&values, 1.0, &mut out);
        for (o, v) in out.iter().zip(&values) {
            let want = v.round_ties_even().clamp(0.0, ACTIVATION_MAX) as u8;
            assert_eq!(*o, want, "{v}");
        }
        assert_eq!(&out[..4], &[0, 2, ACTIVATION_MAX as u8, 0]);
    }

    #[test]
    fn the_largest_value_is_found_in_every_position() {
        for len in [0, 1, 7, 31, 32, 33, 100] {
            for at in 0..len {
                let mut values: Vec<f32> = (0..len).map(|i| (i % 5) as f32 * 0.25).collect();
                values[at] = 9.5;
                assert_eq!(largest(&values), 9.5, "{len} {at}");
            }
            assert_eq!(largest(&vec![-1.0; len]), 0.0);
        }
    }

    #[test]
    fn weights_round_per_output_channel() {
        // Channel 0 reaches 2.0, channel 1 only 0.01: each gets its own scale.
        let at = |_t: usize, c: usize, o: usize| match (c, o) {
            (5.., _) => 0.0,
            (c, 0) => c as f32 * 0.5,
            _ => 0.01,
        };
        let (data, scales) = pack(at, 1, 1, 5, 2, 16);
        assert_eq!(scales[0], 2.0 / WEIGHT_MAX);
        assert_eq!(scales[1], 0.01 / WEIGHT_MAX);
        assert!(scales[2..].iter().all(|s| *s == 0.0));
        // Quad 1, channel 0 holds input channels 4..8 (only 4 exists).
        assert_eq!(data[16 * 4], 64);
        assert_eq!(&data[16 * 4 + 1..16 * 4 + 4], &[0, 0, 0]);
        assert_eq!(&data[4..8], &[64, 64, 64, 64]);
    }
}
