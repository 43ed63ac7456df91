//! x86-64 kernels: AVX2 + FMA and AVX-512 fp32, AVX512-BF16 and AVX2 int8.
//!
//! Each keeps an `MR × NR` block of outputs in registers for the whole sum
//! over taps and input channels: per input channel, `NR / lanes` weight
//! loads and `MR` broadcasts feed `MR · NR / lanes` FMAs. The row count is
//! a const parameter, so a partial last block gets its own unrolled copy.

use std::arch::x86_64::*;

use super::Block;

/// Calls `$f::<rows>` for a run-time `rows` in 1..=max.
macro_rules! by_rows {
    ($f:ident, $block:expr, $rows:expr, $($n:literal)*) => {
        match $rows {
            $($n => unsafe { $f::<$n>($block) },)*
            r => unreachable!("{r} rows in a block"),
        }
    };
}

/// ReLU, residual and store of an AVX2 `MR × 16` block, each output vector
/// `v` of accumulator `a` first turned into biased fp32 by `$pre`. A macro
/// for the reason `store512` is one.
macro_rules! store256 {
    ($b:expr, $acc:expr, |$a:ident, $v:ident| $pre:expr) => {{
        let b = $b;
        let zero = _mm256_setzero_ps();
        for (r, acc) in $acc.iter().enumerate() {
            for ($v, $a) in acc.iter().enumerate() {
                let mut y = $pre;
                if b.relu {
                    y = _mm256_max_ps(y, zero);
                }
                let at = r * b.dst_stride + 8 * $v;
                if !b.residual.is_null() {
                    y = _mm256_add_ps(y, _mm256_loadu_ps(b.residual.add(at)));
                }
                _mm256_storeu_ps(b.dst.add(at), y);
            }
        }
    }};
}

/// # Safety
/// AVX2 and FMA present; `block` valid for `rows ≤ 6` rows, weights packed 16 wide.
pub(super) unsafe fn avx2(block: &Block, rows: usize) {
    by_rows!(avx2_rows, block, rows, 1 2 3 4 5 6)
}

/// # Safety
/// AVX-512F present; `block` valid for `rows ≤ 8` rows, weights packed 32 wide.
pub(super) unsafe fn avx512(block: &Block, rows: usize) {
    by_rows!(avx512_rows, block, rows, 1 2 3 4 5 6 7 8)
}

/// # Safety
/// AVX-512F and AVX512-BF16 present; `block` valid for `rows ≤ 8` rows of
/// bf16 inputs, weights packed bf16 32 wide in channel pairs.
pub(super) unsafe fn avx512bf16(block: &Block, rows: usize) {
    by_rows!(bf16_rows, block, rows, 1 2 3 4 5 6 7 8)
}

/// # Safety
/// AVX2 present; `block` valid for `rows ≤ 6` rows of u8 inputs, weights
/// packed i8 16 wide in channel quads, with its scales.
pub(super) unsafe fn avx2int8(block: &Block, rows: usize) {
    by_rows!(int8_rows, block, rows, 1 2 3 4 5 6)
}

#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_rows<const MR: usize>(b: &Block) {
    unsafe {
        let mut acc = [[_mm256_setzero_ps(); 2]; MR];
        let stride = b.src_stride as isize;
        for &(off, w) in &b.taps[..b.ntaps] {
            let src = b.src.cast::<f32>().offset(off * stride);
            let w = w.cast::<f32>();
            for c in 0..b.steps {
                let w0 = _mm256_loadu_ps(w.add(c * 16));
                let w1 = _mm256_loadu_ps(w.add(c * 16 + 8));
                for (r, acc) in acc.iter_mut().enumerate() {
                    let x = _mm256_broadcast_ss(&*src.offset(r as isize * stride + c as isize));
                    acc[0] = _mm256_fmadd_ps(x, w0, acc[0]);
                    acc[1] = _mm256_fmadd_ps(x, w1, acc[1]);
                }
            }
        }
        store256!(b, acc, |a, v| _mm256_add_ps(*a, _mm256_loadu_ps(b.bias.add(8 * v))));
    }
}

/// Bias, ReLU, residual and store of an AVX-512 `MR × 32` block. A macro,
/// not a function: passing the accumulators by reference would keep them in
/// memory instead of registers (measured: 2.4x slower).
macro_rules! store512 {
    ($b:expr, $acc:expr) => {{
        let b = $b;
        let zero = _mm512_setzero_ps();
        for (r, acc) in $acc.iter().enumerate() {
            for (v, a) in acc.iter().enumerate() {
                let mut y = _mm512_add_ps(*a, _mm512_loadu_ps(b.bias.add(16 * v)));
                if b.relu {
                    y = _mm512_max_ps(y, zero);
                }
                let at = r * b.dst_stride + 16 * v;
                if !b.residual.is_null() {
                    y = _mm512_add_ps(y, _mm512_loadu_ps(b.residual.add(at)));
                }
                _mm512_storeu_ps(b.dst.add(at), y);
            }
        }
    }};
}

#[target_feature(enable = "avx512f")]
unsafe fn avx512_rows<const MR: usize>(b: &Block) {
    unsafe {
        let mut acc = [[_mm512_setzero_ps(); 2]; MR];
        let stride = b.src_stride as isize;
        for &(off, w) in &b.taps[..b.ntaps] {
            let src = b.src.cast::<f32>().offset(off * stride);
            let w = w.cast::<f32>();
            for c in 0..b.steps {
                let w0 = _mm512_loadu_ps(w.add(c * 32));
                let w1 = _mm512_loadu_ps(w.add(c * 32 + 16));
                for (r, acc) in acc.iter_mut().enumerate() {
                    let x = _mm512_set1_ps(*src.offset(r as isize * stride + c as isize));
                    acc[0] = _mm512_fmadd_ps(x, w0, acc[0]);
                    acc[1] = _mm512_fmadd_ps(x, w1, acc[1]);
                }
            }
        }
        store512!(b, acc);
    }
}

#[target_feature(enable = "avx512f,avx512bf16")]
unsafe fn bf16_rows<const MR: usize>(b: &Block) {
    unsafe {
        let mut acc = [[_mm512_setzero_ps(); 2]; MR];
        // Strides in bf16 values; a channel pair is one 32-bit word.
        let stride = b.src_stride as isize;
        for &(off, w) in &b.taps[..b.ntaps] {
            let src = b.src.cast::<u16>().offset(off * stride);
            let w = w.cast::<u16>();
            for p in 0..b.steps {
                let w0: __m512bh = std::mem::transmute(_mm512_loadu_si512(w.add(p * 64).cast()));
                let w1: __m512bh =
                    std::mem::transmute(_mm512_loadu_si512(w.add(p * 64 + 32).cast()));
                for (r, acc) in acc.iter_mut().enumerate() {
                    let pair = src.offset(r as isize * stride + 2 * p as isize).cast::<i32>();
                    let x: __m512bh = std::mem::transmute(_mm512_set1_epi32(pair.read_unaligned()));
                    acc[0] = _mm512_dpbf16_ps(acc[0], x, w0);
                    acc[1] = _mm512_dpbf16_ps(acc[1], x, w1);
                }
            }
        }
        store512!(b, acc);
    }
}

/// Rounds to bf16 (nearest even), 16 values an instruction.
///
/// # Safety
/// AVX-512F and AVX512-BF16 present; `out` at least as long as `values`.
#[target_feature(enable = "avx512f,avx512bf16")]
pub(super) unsafe fn to_bf16(values: &[f32], out: &mut [u16]) {
    let chunks = values.len() / 16;
    unsafe {
        for i in 0..chunks {
            let v = _mm512_loadu_ps(values.as_ptr().add(16 * i));
            let h: __m256i = std::mem::transmute(_mm512_cvtneps_pbh(v));
            _mm256_storeu_si256(out.as_mut_ptr().add(16 * i).cast(), h);
        }
    }
    for i in 16 * chunks..values.len() {
        out[i] = super::bf16_from_f32(values[i]);
    }
}

#[target_feature(enable = "avx2,fma")]
unsafe fn int8_rows<const MR: usize>(b: &Block) {
    unsafe {
        let mut acc = [[_mm256_setzero_si256(); 2]; MR];
        let ones = _mm256_set1_epi16(1);
        // Strides in bytes; a channel quad is one 32-bit word.
        let stride = b.src_stride as isize;
        for &(off, w) in &b.taps[..b.ntaps] {
            let src = b.src.offset(off * stride);
            let mut q = 0;
            // Two quads at a time: their u8 × i8 pair sums are added in i16
            // (exact within `int8`'s ranges) and widened to i32 once, one
            // `vpmaddwd` per eight input channels instead of per four.
            while q + 2 <= b.steps {
                let w0 = _mm256_loadu_si256(w.add(q * 64).cast());
                let w1 = _mm256_loadu_si256(w.add(q * 64 + 32).cast());
                let w2 = _mm256_loadu_si256(w.add(q * 64 + 64).cast());
                let w3 = _mm256_loadu_si256(w.add(q * 64 + 96).cast());
                for (r, acc) in acc.iter_mut().enumerate() {
                    let quad = src.offset(r as isize * stride + 4 * q as isize).cast::<i32>();
                    let x = _mm256_set1_epi32(quad.read_unaligned());
                    let y = _mm256_set1_epi32(quad.add(1).read_unaligned());
                    let p0 =
                        _mm256_add_epi16(_mm256_maddubs_epi16(x, w0), _mm256_maddubs_epi16(y, w2));
                    let p1 =
                        _mm256_add_epi16(_mm256_maddubs_epi16(x, w1), _mm256_maddubs_epi16(y, w3));
                    acc[0] = _mm256_add_epi32(acc[0], _mm256_madd_epi16(p0, ones));
                    acc[1] = _mm256_add_epi32(acc[1], _mm256_madd_epi16(p1, ones));
                }
                q += 2;
            }
            for q in q..b.steps {
                let w0 = _mm256_loadu_si256(w.add(q * 64).cast());
                let w1 = _mm256_loadu_si256(w.add(q * 64 + 32).cast());
                for (r, acc) in acc.iter_mut().enumerate() {
                    let quad = src.offset(r as isize * stride + 4 * q as isize).cast::<i32>();
                    let x = _mm256_set1_epi32(quad.read_unaligned());
                    // An odd last quad: u8 × i8 pair sums, then pairs of
                    // those in i32; each lane sums its channel's quad.
                    let p0 = _mm256_madd_epi16(_mm256_maddubs_epi16(x, w0), ones);
                    let p1 = _mm256_madd_epi16(_mm256_maddubs_epi16(x, w1), ones);
                    acc[0] = _mm256_add_epi32(acc[0], p0);
                    acc[1] = _mm256_add_epi32(acc[1], p1);
                }
            }
        }
        let item = _mm256_set1_ps(b.item_scale);
        store256!(b, acc, |a, v| {
            let scale = _mm256_mul_ps(_mm256_loadu_ps(b.scales.add(8 * v)), item);
            let bias = _mm256_loadu_ps(b.bias.add(8 * v));
            _mm256_fmadd_ps(_mm256_cvtepi32_ps(*a), scale, bias)
        });
    }
}

/// `out = clamp(round_ties_even(value × inverse), 0, max)`, 32 values a
/// step; returns how many it wrote (the rest is the caller's).
///
/// # Safety
/// AVX2 present; `out` at least as long as `values`.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn round_to_u8(values: &[f32], inverse: f32, max: u8, out: &mut [u8]) -> usize {
    let chunks = values.len() / 32;
    unsafe {
        let inverse = _mm256_set1_ps(inverse);
        // packs interleave 128-bit lanes; this puts the four 8-value groups
        // back in order.
        let order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
        let max = _mm256_set1_epi8(max as i8);
        for i in 0..chunks {
            let at = values.as_ptr().add(32 * i);
            // Rounds to nearest even (the default MXCSR mode).
            let q = |k: usize| {
                _mm256_cvtps_epi32(_mm256_mul_ps(_mm256_loadu_ps(at.add(8 * k)), inverse))
            };
            let words = _mm256_packs_epi32(q(0), q(1));
            let words_hi = _mm256_packs_epi32(q(2), q(3));
            let bytes = _mm256_packus_epi16(words, words_hi);
            let bytes = _mm256_min_epu8(_mm256_permutevar8x32_epi32(bytes, order), max);
            _mm256_storeu_si256(out.as_mut_ptr().add(32 * i).cast(), bytes);
        }
    }
    32 * chunks
}

/// The largest of `values` and 0, 32 values a step.
///
/// # Safety
/// AVX2 present.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn largest(values: &[f32]) -> f32 {
    let chunks = values.len() / 32;
    let mut max = 0.0f32;
    unsafe {
        // Four independent maxima, so that each step waits on none.
        let mut m = [_mm256_setzero_ps(); 4];
        for i in 0..chunks {
            let at = values.as_ptr().add(32 * i);
            for (k, m) in m.iter_mut().enumerate() {
                *m = _mm256_max_ps(*m, _mm256_loadu_ps(at.add(8 * k)));
            }
        }
        let m = _mm256_max_ps(_mm256_max_ps(m[0], m[1]), _mm256_max_ps(m[2], m[3]));
        let mut lanes = [0.0f32; 8];
        _mm256_storeu_ps(lanes.as_mut_ptr(), m);
        for v in lanes.iter().chain(&values[32 * chunks..]) {
            max = max.max(*v);
        }
    }
    max
}
