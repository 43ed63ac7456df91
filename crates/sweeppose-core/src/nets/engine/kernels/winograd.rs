//! Winograd's minimal filtering F(4, 3) for the 3-tap layers: four outputs
//! of a tap-3 convolution from six products instead of twelve (Lavin and
//! Gray, "Fast Algorithms for Convolutional Neural Networks", CVPR 2016,
//! in one dimension).
//!
//! A dilated layer reads rows `t − d`, `t`, `t + d`, so the rows of one
//! residue modulo `d` form a chain that is an undilated convolution of its
//! own; a chain is cut into tiles of [`M`] outputs, `t0, t0 + d, …`, which
//! read the [`N`] rows `t0 − d … t0 + M·d`. Per layer:
//! 1. every tile's inputs go through `Bᵀ` ([`transform_inputs`]): `N`
//!    transformed rows per tile, each a row of input channels;
//! 2. each transformed row `i` is multiplied by the transformed weights
//!    `Uᵢ = G·W` (`cin × cout`, packed as an `N`-tap layer) with the
//!    kernel's own register block, one tap at a time;
//! 3. `Aᵀ` turns a tile's `N` products into its `M` outputs, then bias,
//!    ReLU and the residual as the direct path adds them.
//!
//! The products are the work: `N / M` = 1.5 per output row against 3 taps
//! (fewer near the padding, which the direct path skips), so a layer uses
//! it only where that leaves fewer row products at the model's plane count
//! ([`pays`]): not for the dilation-32 layer at 64 planes, whose chains
//! are two rows long.
//! The transforms' rounding is of the order of a changed summation order
//! (the engine's test against burn holds it to the fp32 bound).

use rayon::prelude::*;

use super::{Block, ConvJob, Kernel, Packed, Shared};
use crate::nets::engine::PASS;

/// Outputs per tile.
pub(super) const M: usize = 4;
/// Inputs, and products, per tile.
pub(super) const N: usize = M + 2;

/// `Bᵀ`, interpolation points 0, ±1, ±2 and ∞: row `i` of a tile's
/// transformed inputs is `Σⱼ Bᵀ[i][j] · input row j`. The engine runs it
/// written out, with the sums its rows share ([`transform_inputs`]); the
/// tests hold that to this matrix.
#[cfg(test)]
const BT: [[f32; N]; N] = [
    [4.0, 0.0, -5.0, 0.0, 1.0, 0.0],
    [0.0, -4.0, -4.0, 1.0, 1.0, 0.0],
    [0.0, 4.0, -4.0, -1.0, 1.0, 0.0],
    [0.0, -2.0, -1.0, 2.0, 1.0, 0.0],
    [0.0, 2.0, -1.0, -2.0, 1.0, 0.0],
    [0.0, 4.0, 0.0, -5.0, 0.0, 1.0],
];

/// `G`: the transformed weights of product `i` are `Σᵣ G[i][r] · tap r`.
const G: [[f64; 3]; N] = [
    [1.0 / 4.0, 0.0, 0.0],
    [-1.0 / 6.0, -1.0 / 6.0, -1.0 / 6.0],
    [-1.0 / 6.0, 1.0 / 6.0, -1.0 / 6.0],
    [1.0 / 24.0, 1.0 / 12.0, 1.0 / 6.0],
    [1.0 / 24.0, -1.0 / 12.0, 1.0 / 6.0],
    [0.0, 0.0, 1.0],
];

/// `Aᵀ`: output `k` of a tile is `Σᵢ Aᵀ[k][i] · product i`; written out
/// in [`finish`], as `Bᵀ` is.
#[cfg(test)]
const AT: [[f32; N]; M] = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 0.0],
    [0.0, 1.0, -1.0, 2.0, -2.0, 0.0],
    [0.0, 1.0, 1.0, 4.0, 4.0, 0.0],
    [0.0, 1.0, -1.0, 8.0, -8.0, 1.0],
];

/// The bias the products are computed with: none (the output transform
/// adds the layer's). As wide as the widest register block.
static NO_BIAS: [f32; 32] = [0.0; 32];

/// A layer's transformed weights: canonical `[tap][cin][cout]` weights of
/// a 3-tap layer in, `[product][cin][cout]` out (`Uᵢ = Σᵣ G[i][r] Wᵣ`).
pub(super) fn transform_weights(folded: &[f32], cin: usize, cout: usize) -> Vec<f32> {
    let per_tap = cin * cout;
    assert_eq!(folded.len(), 3 * per_tap, "a 3-tap layer's weights");
    let mut u = vec![0.0f32; N * per_tap];
    for (i, g) in G.iter().enumerate() {
        for e in 0..per_tap {
            let w: f64 = (0..3).map(|r| g[r] * f64::from(folded[r * per_tap + e])).sum();
            u[i * per_tap + e] = w as f32;
        }
    }
    u
}

/// The tiles of one item at a plane count and dilation: each tile's first
/// output row, chain by chain.
#[derive(Default)]
pub(in crate::nets::engine) struct Tiles {
    starts: Vec<usize>,
    /// The (planes, dilation) `starts` was laid out for.
    layout: (usize, usize),
}

impl Tiles {
    fn lay_out(&mut self, planes: usize, dilation: usize) {
        if self.layout == (planes, dilation) {
            return;
        }
        self.starts.clear();
        for base in 0..dilation.min(planes) {
            let chain = (planes - base).div_ceil(dilation);
            self.starts.extend((0..chain.div_ceil(M)).map(|c| base + c * M * dilation));
        }
        self.layout = (planes, dilation);
    }

    /// Whether the tiles need fewer row products than the direct path's
    /// row blocks of `mr` rows, each with the taps that reach a plane.
    fn pays(&self, planes: usize, taps: &[isize], mr: usize) -> bool {
        let mut direct = 0;
        let mut p0 = 0;
        while p0 < planes {
            let rows = mr.min(planes - p0);
            let (lo, hi) = (p0 as isize, (p0 + rows) as isize - 1);
            let reach = taps.iter().filter(|&&o| hi + o >= 0 && lo + o < planes as isize).count();
            direct += reach * rows;
            p0 += rows;
        }
        // The transforms cost about a tenth of the products they replace.
        10 * N * self.starts.len() < 9 * direct
    }
}

/// Scratch of one pass: the transformed inputs, the products and the
/// tiles; reused, so the steady state allocates nothing.
#[derive(Default)]
pub(in crate::nets::engine) struct Scratch {
    inputs: Vec<f32>,
    products: Vec<f32>,
    tiles: Tiles,
}

/// Whether a 3-tap layer at row offsets `taps` needs fewer row products
/// as F(4, 3) at `planes` planes than directly in row blocks of `mr`.
pub(super) fn pays(planes: usize, taps: &[isize], mr: usize) -> bool {
    let mut tiles = Tiles::default();
    tiles.lay_out(planes, taps[2].unsigned_abs());
    tiles.pays(planes, taps, mr)
}

/// Runs a 3-tap layer as F(4, 3): its weights are transformed and packed
/// for `kernel` as `N` taps; buffers as [`Kernel::conv`] takes them.
pub(super) fn conv(
    kernel: Kernel,
    job: &ConvJob<'_>,
    src: *const f32,
    residual: Option<*const f32>,
    dst: *mut f32,
    scratch: &mut Scratch,
) {
    let layer = job.weights;
    let Packed::F32 { nr, data: u } = &layer.packed else {
        unreachable!("transformed weights are fp32");
    };
    let nr = *nr;
    let dilation = layer.taps[2].unsigned_abs();
    let Scratch { inputs, products, tiles } = scratch;
    tiles.lay_out(job.planes, dilation);
    let starts = &tiles.starts;
    let count = starts.len();
    let rows_per_item = job.planes + 2 * job.pad;
    let (cin, cs) = (layer.cin, job.src_channels);
    // SAFETY: `src` holds the batch's rows (the engine sized it).
    let src = unsafe { std::slice::from_raw_parts(src, job.batch * rows_per_item * cs) };

    // 1. Bᵀ per tile: `inputs` is `[item][product][tile][cin]`.
    let per_item = N * count * cin;
    grow(inputs, job.batch * per_item, PASS * per_item);
    let transform = |(item, out): (usize, &mut [f32])| {
        let rows = &src[item * rows_per_item * cs..(item + 1) * rows_per_item * cs];
        let shape = InputShape { pad: job.pad, planes: job.planes, stride: cs, cin, dilation };
        vector_transform_inputs(rows, &shape, starts, out);
    };
    let big = job.batch > 1 && rayon::current_num_threads() > 1;
    if big {
        inputs.par_chunks_mut(per_item).enumerate().for_each(transform);
    } else {
        inputs.chunks_mut(per_item).enumerate().for_each(transform);
    }

    // 2 and 3, per (item, channel block): the products, then Aᵀ.
    let blocks = layer.cout.div_ceil(nr);
    let per_task = N * count * nr;
    grow(products, job.batch * blocks * per_task, PASS * blocks * per_task);
    let inputs = &inputs[..];
    let residual = Shared(residual.unwrap_or(std::ptr::null()) as *mut f32);
    let dst = Shared(dst);
    let mr = kernel.mr();
    let task = |(task, prod): (usize, &mut [f32])| {
        let (item, nb) = (task / blocks, task % blocks);
        let v = &inputs[item * per_item..(item + 1) * per_item];
        for i in 0..N {
            let w = &u[(nb * N + i) * cin * nr..];
            let mut r0 = 0;
            while r0 < count {
                let rows = mr.min(count - r0);
                let mut taps = [(0isize, std::ptr::null::<u8>()); 3];
                taps[0] = (0, w.as_ptr().cast());
                let block = Block {
                    src: v[(i * count + r0) * cin..].as_ptr().cast(),
                    src_stride: cin,
                    taps,
                    ntaps: 1,
                    steps: cin,
                    scales: std::ptr::null(),
                    item_scale: 1.0,
                    bias: NO_BIAS.as_ptr(),
                    residual: std::ptr::null(),
                    dst: prod[(i * count + r0) * nr..].as_mut_ptr(),
                    dst_stride: nr,
                    relu: false,
                };
                // SAFETY: the kernel is available (checked when the engine
                // was built); `src` has `rows` rows of `cin` values from
                // `r0`, the weights a `cin × nr` panel, `dst` `rows × nr`.
                unsafe { kernel.block(&block, rows) };
                r0 += rows;
            }
        }
        let out = Outputs {
            bias: &layer.bias[nb * nr..(nb + 1) * nr],
            relu: layer.relu,
            residual: residual.get(),
            dst: dst.get(),
            first: (item * rows_per_item + job.pad) * job.dst_channels + nb * nr,
            stride: job.dst_channels,
            planes: job.planes,
            dilation,
        };
        // SAFETY: `out`'s rows are this task's (see `Outputs`).
        unsafe {
            match nr {
                16 => vector_finish::<16>(prod, starts, &out),
                32 => vector_finish::<32>(prod, starts, &out),
                _ => unreachable!("register blocks are 16 or 32 channels wide"),
            }
        };
    };
    if big || blocks > 1 {
        products.par_chunks_mut(per_task).enumerate().for_each(task);
    } else {
        products.chunks_mut(per_task).enumerate().for_each(task);
    }
}

/// Resizes `buf` to `len`, reserving a whole pass (`pass`) the first time,
/// so that passes of growing batches do not reallocate it item by item.
fn grow(buf: &mut Vec<f32>, len: usize, pass: usize) {
    if buf.capacity() < len {
        buf.reserve_exact(len.max(pass) - buf.len());
    }
    buf.resize(len, 0.0);
}

/// Whether the transforms can run compiled for AVX2 and FMA (every kernel
/// that takes this path has them; the check keeps the unsafe call honest).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`transform_inputs`] compiled for AVX2 and FMA where the CPU has them.
/// A wrapper of its own: a closure would be compiled apart from its
/// caller's target features, and run 4 lanes wide.
fn vector_transform_inputs(rows: &[f32], shape: &InputShape, starts: &[usize], out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn avx2(rows: &[f32], shape: &InputShape, starts: &[usize], out: &mut [f32]) {
            transform_inputs(rows, shape, starts, out);
        }
        if has_avx2() {
            // SAFETY: the CPU has the features.
            unsafe { avx2(rows, shape, starts, out) };
            return;
        }
    }
    transform_inputs(rows, shape, starts, out);
}

/// [`finish`], in AVX2 registers where the CPU has them: written with
/// intrinsics, since the compiled loop went through the stack and stalled
/// on its own stores (measured: a tenth of the network's time).
///
/// # Safety
/// As [`finish`].
unsafe fn vector_finish<const NR: usize>(prod: &[f32], starts: &[usize], out: &Outputs<'_>) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU has the features; the rest is the caller's.
        unsafe { finish_avx2::<NR>(prod, starts, out) };
        return;
    }
    // SAFETY: the caller's contract.
    unsafe { finish::<NR>(prod, starts, out) };
}

/// [`finish`] eight channels at a time in AVX2 registers.
///
/// # Safety
/// AVX2 and FMA present; otherwise as [`finish`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn finish_avx2<const NR: usize>(prod: &[f32], starts: &[usize], out: &Outputs<'_>) {
    use std::arch::x86_64::*;
    let count = starts.len();
    assert!(NR.is_multiple_of(8) && out.bias.len() == NR && prod.len() >= N * count * NR);
    let p = prod.as_ptr();
    let zero = _mm256_setzero_ps();
    let (two, four, eight) = (_mm256_set1_ps(2.0), _mm256_set1_ps(4.0), _mm256_set1_ps(8.0));
    for (s, &t0) in starts.iter().enumerate() {
        for v in (0..NR).step_by(8) {
            // SAFETY: products `(i·count + s)·NR + v .. + 8` lie in `prod`
            // (asserted above); bias `v .. v + 8` in the block's `NR`.
            unsafe {
                let row = |i: usize| _mm256_loadu_ps(p.add((i * count + s) * NR + v));
                let (p0, p1, p2, p3, p4, p5) = (row(0), row(1), row(2), row(3), row(4), row(5));
                let (a, b) = (_mm256_add_ps(p1, p2), _mm256_sub_ps(p1, p2));
                let (c, e) = (_mm256_add_ps(p3, p4), _mm256_sub_ps(p3, p4));
                let y = [
                    _mm256_add_ps(_mm256_add_ps(p0, a), c),
                    _mm256_fmadd_ps(two, e, b),
                    _mm256_fmadd_ps(four, c, a),
                    _mm256_add_ps(_mm256_fmadd_ps(eight, e, b), p5),
                ];
                let bias = _mm256_loadu_ps(out.bias.as_ptr().add(v));
                for (k, &y) in y.iter().enumerate() {
                    let pos = t0 + k * out.dilation;
                    if pos >= out.planes {
                        break;
                    }
                    let at = out.first + pos * out.stride + v;
                    let mut y = _mm256_add_ps(y, bias);
                    if out.relu {
                        y = _mm256_max_ps(y, zero);
                    }
                    // The residual may be `dst` itself: loaded before the store.
                    if !out.residual.is_null() {
                        y = _mm256_add_ps(y, _mm256_loadu_ps(out.residual.add(at)));
                    }
                    _mm256_storeu_ps(out.dst.add(at), y);
                }
            }
        }
    }
}

/// The rows one item's input transform reads.
#[derive(Clone, Copy)]
struct InputShape {
    /// Zero rows above and below the item's planes.
    pad: usize,
    planes: usize,
    /// Values per row (the buffer's padded channels).
    stride: usize,
    /// Channels to transform.
    cin: usize,
    dilation: usize,
}

/// `Bᵀ` over one item's tiles: `rows` is the item's `[pad + planes + pad]`
/// rows of `stride` channels, `out` its `[product][tile][cin]`. Rows
/// outside the planes read as zero (a partial tile reaches past the
/// padding). `Bᵀ` written out, with the sums it shares.
#[inline(always)]
fn transform_inputs(rows: &[f32], shape: &InputShape, starts: &[usize], out: &mut [f32]) {
    let InputShape { pad, planes, stride, cin, dilation } = *shape;
    let count = starts.len();
    let zeros = [0.0f32; 64];
    for (s, &t0) in starts.iter().enumerate() {
        let mut c0 = 0;
        while c0 < cin {
            let width = (cin - c0).min(zeros.len());
            // Input j of the tile is row t0 + (j − 1)·d.
            let d: [&[f32]; N] = std::array::from_fn(|j| {
                let pos = t0 as isize + (j as isize - 1) * dilation as isize;
                if pos < 0 || pos >= planes as isize {
                    &zeros[..width]
                } else {
                    let at = (pad + pos as usize) * stride + c0;
                    &rows[at..at + width]
                }
            });
            let v: [&mut [f32]; N] = {
                let mut rest = &mut out[..];
                let mut taken: [&mut [f32]; N] = Default::default();
                let mut offset = 0;
                for (i, slot) in taken.iter_mut().enumerate() {
                    let at = (i * count + s) * cin + c0;
                    let (_, tail) = std::mem::take(&mut rest).split_at_mut(at - offset);
                    let (row, tail) = tail.split_at_mut(width);
                    *slot = row;
                    rest = tail;
                    offset = at + width;
                }
                taken
            };
            // Every row resliced to `width`, so that the loop below has
            // no bounds tests and vectorises.
            let d: [&[f32]; N] = std::array::from_fn(|j| &d[j][..width]);
            let [v0, v1, v2, v3, v4, v5] = v.map(|v| &mut v[..width]);
            for c in 0..width {
                let (d0, d1, d2, d3, d4, d5) =
                    (d[0][c], d[1][c], d[2][c], d[3][c], d[4][c], d[5][c]);
                let (s12, s34) = (d1 + d2, d3 + d4);
                let (m12, m43) = (d1 - d2, d4 - d3);
                let (m42, m31) = (d4 - d2, d3 - d1);
                v0[c] = 4.0 * d0 - 5.0 * d2 + d4;
                v1[c] = s34 - 4.0 * s12;
                v2[c] = m43 + 4.0 * m12;
                v3[c] = m42 + 2.0 * m31;
                v4[c] = m42 - 2.0 * m31;
                v5[c] = 4.0 * d1 - 5.0 * d3 + d5;
            }
            c0 += width;
        }
    }
}

/// Where one task's outputs go: the rows of one item and channel block.
struct Outputs<'a> {
    /// The block's `nr` biases.
    bias: &'a [f32],
    relu: bool,
    /// Null without a residual; else laid out as `dst` (and maybe `dst`).
    residual: *const f32,
    dst: *mut f32,
    /// The offset of plane 0's first channel of the block, and of a row.
    first: usize,
    stride: usize,
    planes: usize,
    dilation: usize,
}

/// `Aᵀ` over one task's products (`[product][tile][nr]`), then bias, ReLU
/// and the residual, stored. `Aᵀ` written out, with the sums it shares.
///
/// # Safety
/// `out.dst` and `out.residual` must hold every row `first + pos·stride`
/// for `pos < planes`, `nr` values each, which no other task writes.
#[inline(always)]
unsafe fn finish<const NR: usize>(prod: &[f32], starts: &[usize], out: &Outputs<'_>) {
    let count = starts.len();
    let bias: &[f32; NR] = out.bias.try_into().expect("one bias per channel of the block");
    for (s, &t0) in starts.iter().enumerate() {
        let p: [&[f32; NR]; N] = std::array::from_fn(|i| {
            prod[(i * count + s) * NR..][..NR].try_into().expect("NR products")
        });
        let mut y = [[0.0f32; NR]; M];
        for n in 0..NR {
            let (a, b) = (p[1][n] + p[2][n], p[1][n] - p[2][n]);
            let (c, e) = (p[3][n] + p[4][n], p[3][n] - p[4][n]);
            y[0][n] = p[0][n] + a + c;
            y[1][n] = b + 2.0 * e;
            y[2][n] = a + 4.0 * c;
            y[3][n] = b + 8.0 * e + p[5][n];
        }
        for (k, y) in y.iter_mut().enumerate() {
            let pos = t0 + k * out.dilation;
            if pos >= out.planes {
                break;
            }
            let at = out.first + pos * out.stride;
            for (y, b) in y.iter_mut().zip(bias) {
                *y += b;
                if out.relu {
                    *y = y.max(0.0);
                }
            }
            // SAFETY: the caller's contract; the residual may be `dst`
            // itself, so it is copied out through its pointer before the
            // store (whole rows of a constant width: vector moves).
            unsafe {
                if !out.residual.is_null() {
                    let mut r = [0.0f32; NR];
                    std::ptr::copy_nonoverlapping(out.residual.add(at), r.as_mut_ptr(), NR);
                    for (y, r) in y.iter_mut().zip(&r) {
                        *y += r;
                    }
                }
                std::ptr::copy_nonoverlapping(y.as_ptr(), out.dst.add(at), NR);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F(4, 3) with these matrices is the 3-tap correlation, in f64 (the
    /// matrices are exact; only fp32 rounding is left to the engine).
    #[test]
    fn the_transforms_give_the_three_tap_correlation() {
        let x = [0.3, -1.2, 2.5, 0.7, -0.4, 1.9];
        let g = [0.8, -0.35, 1.1];
        for (k, at) in AT.iter().enumerate() {
            let want: f64 = (0..3).map(|r| g[r] * x[k + r]).sum();
            let mut got = 0.0;
            for i in 0..N {
                let u: f64 = (0..3).map(|r| G[i][r] * g[r]).sum();
                let v: f64 = (0..N).map(|j| f64::from(BT[i][j]) * x[j]).sum();
                got += f64::from(at[i]) * u * v;
            }
            assert!((got - want).abs() < 1e-12, "output {k}: {got} against {want}");
        }
    }

    /// A value of a fixed pseudo-random sequence in [-1, 1).
    fn value(i: usize) -> f32 {
        ((i as f32 * 0.618_034).fract() * 2.0 - 1.0) * if i.is_multiple_of(3) { 3.0 } else { 1.0 }
    }

    /// The written-out `Bᵀ` is the matrix's, rows outside the planes zero,
    /// for channel counts past one chunk of the zero row.
    #[test]
    fn the_input_transform_is_the_matrix() {
        let (pad, planes, dilation) = (3, 11, 2);
        for cin in [5, 70] {
            let stride = cin + 3;
            let rows: Vec<f32> = (0..(planes + 2 * pad) * stride).map(value).collect();
            let mut tiles = Tiles::default();
            tiles.lay_out(planes, dilation);
            let count = tiles.starts.len();
            let mut out = vec![f32::NAN; N * count * cin];
            let shape = InputShape { pad, planes, stride, cin, dilation };
            transform_inputs(&rows, &shape, &tiles.starts, &mut out);
            for (s, &t0) in tiles.starts.iter().enumerate() {
                for (i, bt) in BT.iter().enumerate() {
                    for c in 0..cin {
                        let mut want = 0.0;
                        for (j, &b) in bt.iter().enumerate() {
                            let pos = t0 as isize + (j as isize - 1) * dilation as isize;
                            if (0..planes as isize).contains(&pos) {
                                want += b * rows[(pad + pos as usize) * stride + c];
                            }
                        }
                        let got = out[(i * count + s) * cin + c];
                        assert!((got - want).abs() < 1e-5, "tile {s} row {i} channel {c}");
                    }
                }
            }
        }
    }

    /// The written-out `Aᵀ` is the matrix's, then bias, ReLU and a residual
    /// that is the output buffer itself; rows past the planes untouched.
    #[test]
    fn the_output_transform_is_the_matrix() {
        const NR: usize = 16;
        let (planes, dilation, stride) = (7, 1, 20);
        let mut tiles = Tiles::default();
        tiles.lay_out(planes, dilation);
        let count = tiles.starts.len();
        let prod: Vec<f32> = (0..N * count * NR).map(value).collect();
        let bias: Vec<f32> = (0..NR).map(|n| value(n + 1000)).collect();
        for relu in [false, true] {
            let mut dst: Vec<f32> = (0..(planes + 1) * stride).map(|i| value(i + 2000)).collect();
            let before = dst.clone();
            let out = Outputs {
                bias: &bias,
                relu,
                residual: dst.as_ptr(),
                dst: dst.as_mut_ptr(),
                first: 2,
                stride,
                planes,
                dilation,
            };
            // SAFETY: `dst` holds `planes` rows of `stride` from `first`.
            unsafe { finish::<NR>(&prod, &tiles.starts, &out) };
            for (s, &t0) in tiles.starts.iter().enumerate() {
                for (k, at) in AT.iter().enumerate() {
                    let pos = t0 + k * dilation;
                    for n in 0..NR {
                        let i = 2 + pos * stride + n;
                        if pos >= planes {
                            assert_eq!(dst[i], before[i], "row {pos} is past the planes");
                            continue;
                        }
                        let sum: f32 = (0..N).map(|p| at[p] * prod[(p * count + s) * NR + n]).sum();
                        let mut want = sum + bias[n];
                        if relu {
                            want = want.max(0.0);
                        }
                        want += before[i];
                        assert!((dst[i] - want).abs() < 1e-5, "row {pos} channel {n}");
                    }
                }
            }
        }
    }

    /// The AVX2 output transform writes what the plain one does.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_output_transform_is_the_plain_one() {
        if !has_avx2() {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        const NR: usize = 32;
        let (planes, dilation, stride) = (13, 2, 40);
        let mut tiles = Tiles::default();
        tiles.lay_out(planes, dilation);
        let prod: Vec<f32> = (0..N * tiles.starts.len() * NR).map(value).collect();
        let bias: Vec<f32> = (0..NR).map(|n| value(n + 1000)).collect();
        for relu in [false, true] {
            let start: Vec<f32> = (0..(planes + 1) * stride).map(|i| value(i + 3000)).collect();
            let (mut plain, mut vector) = (start.clone(), start);
            for (dst, avx2) in [(&mut plain, false), (&mut vector, true)] {
                let out = Outputs {
                    bias: &bias,
                    relu,
                    residual: dst.as_ptr(),
                    dst: dst.as_mut_ptr(),
                    first: 3,
                    stride,
                    planes,
                    dilation,
                };
                // SAFETY: AVX2 is present; `dst` holds the rows.
                unsafe {
                    if avx2 {
                        finish_avx2::<NR>(&prod, &tiles.starts, &out);
                    } else {
                        finish::<NR>(&prod, &tiles.starts, &out);
                    }
                }
            }
            for (i, (a, b)) in plain.iter().zip(&vector).enumerate() {
                assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "value {i}: {a} against {b}");
            }
        }
    }

    /// Tiles cover every plane once, chain by chain, partial chains too.
    #[test]
    fn tiles_cover_every_plane_once() {
        for (planes, dilation) in [(64, 1), (64, 8), (64, 16), (37, 4), (5, 2), (3, 8)] {
            let mut tiles = Tiles::default();
            tiles.lay_out(planes, dilation);
            let mut seen = vec![0; planes];
            for &t0 in &tiles.starts {
                for k in 0..M {
                    if t0 + k * dilation < planes {
                        seen[t0 + k * dilation] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "{planes} planes, dilation {dilation}");
        }
    }

    /// Where the chains are two rows long (dilation 32 at 64 planes) the
    /// direct path, which skips the padding taps, does less.
    #[test]
    fn short_chains_run_directly() {
        let mut tiles = Tiles::default();
        tiles.lay_out(64, 32);
        assert!(!tiles.pays(64, &[-32, 0, 32], 6));
        tiles.lay_out(64, 4);
        assert!(tiles.pays(64, &[-4, 0, 4], 6));
    }
}
