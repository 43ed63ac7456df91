//! The arithmetic of one folded convolution layer, per instruction set.
//!
//! Every kernel computes the same thing: for a block of `MR` consecutive
//! output rows (planes) of one item and `NR` output channels, the sum over
//! taps and input channels of input row × packed weight, then bias, ReLU and
//! the residual. The driver here cuts a layer into (item, channel block)
//! tasks for rayon and each task into row blocks; a kernel only does a block.
//!
//! Weights are packed per kernel: `[channel block][tap][cin][NR]` in fp32,
//! `[channel block][tap][cin / 2][NR][2]` in bf16 (the layout `vdpbf16ps`
//! takes pairs of input channels in), or `[channel block][tap][cin / 4][NR][4]`
//! in int8 (the layout `vpmaddubsw` then `vpmaddwd` sum four channels in;
//! `int8` owns that format).

mod int8;
mod portable;
mod winograd;
#[cfg(target_arch = "x86_64")]
mod x86;

use rayon::prelude::*;

/// An instruction set the engine can run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// Plain Rust, autovectorised for the build target: any CPU, and the
    /// reference the others are tested against.
    Portable,
    /// AVX2 + FMA, fp32: 8 lanes, 6 × 16 register blocks.
    Avx2,
    /// AVX-512F, fp32: 16 lanes, 8 × 32 register blocks.
    Avx512,
    /// AVX512-BF16 (`vdpbf16ps`): weights and activations rounded to bf16,
    /// products accumulated in fp32; 8 × 32 register blocks. The engine
    /// runs JointNet's hidden layers on it, and PoseNet and JointNet's
    /// first and last layers on `Avx512` (see `Net::posenet`, `Net::build`).
    Avx512Bf16,
    /// AVX2 integer (`vpmaddubsw`, `vpmaddwd`): activations rounded to u8
    /// with one scale per item, weights to i8 with one scale per output
    /// channel, products summed exactly in i32; 5 × 16 register blocks.
    /// Like bf16, it runs JointNet's hidden layers only, the rest on `Avx2`.
    Avx2Int8,
}

/// A layer's folded weights, packed for one kernel: what a kernel reads of
/// it (the buffers it runs between are the network's, `layer::Layer`).
pub(in crate::nets::engine) struct Weights {
    /// The kernel its weights are packed for.
    pub kernel: Kernel,
    pub cin: usize,
    pub cout: usize,
    /// Row offset of each tap: `dilation × (t − (k−1)/2)`.
    pub taps: Vec<isize>,
    pub packed: Packed,
    /// `[cout padded]`, zero beyond `cout`.
    pub bias: Vec<f32>,
    pub relu: bool,
    /// Whether `packed` holds a 3-tap layer's weights transformed for
    /// F(4, 3) (`winograd`, as its `N` products) instead of its taps.
    pub winograd: bool,
}

/// A layer to run on a batch; buffers are `[item][pad + planes + pad][channels]`.
pub(in crate::nets::engine) struct ConvJob<'a> {
    pub weights: &'a Weights,
    pub batch: usize,
    pub planes: usize,
    pub pad: usize,
    pub src_channels: usize,
    pub dst_channels: usize,
}

/// Packed weights, in the layout of the kernel they were packed for.
pub(in crate::nets::engine) enum Packed {
    F32 {
        nr: usize,
        data: Vec<f32>,
    },
    Bf16 {
        data: Vec<u16>,
    },
    /// `scales[o]` turns output channel `o`'s integer weights back into
    /// fp32 ones.
    Int8 {
        data: Vec<i8>,
        scales: Vec<f32>,
    },
}

/// A layer input in the reduced precision a kernel reads, rebuilt for each
/// layer from its fp32 buffer; kept in a pass's scratch so that the steady
/// state allocates nothing.
#[derive(Default)]
pub(in crate::nets::engine) struct Lowered {
    pub bf16: Vec<u16>,
    pub int8: int8::Input,
    /// Not a lower precision: a 3-tap layer's input transformed for F(4, 3).
    pub winograd: winograd::Scratch,
}

/// One row block of one task, as a kernel sees it. Pointers are at the
/// block's first row (tap offset 0) and, for weights, bias and outputs, at
/// the block's first output channel. Inputs and weights are bytes here:
/// each kernel knows its element type (f32, bf16 as u16, or u8 and i8).
pub(in crate::nets::engine) struct Block {
    pub src: *const u8,
    pub src_stride: usize,
    /// (row offset, weights of that tap); only taps that reach a plane.
    pub taps: [(isize, *const u8); 3],
    pub ntaps: usize,
    /// Input channels (fp32), channel pairs (bf16) or quads (int8) to sum over.
    pub steps: usize,
    /// int8 only (else null and unused): the output channels' weight
    /// scales, which with the item's activation scale `item_scale` turn
    /// integer sums into fp32.
    pub scales: *const f32,
    pub item_scale: f32,
    pub bias: *const f32,
    /// Null when the layer has no residual.
    pub residual: *const f32,
    pub dst: *mut f32,
    pub dst_stride: usize,
    pub relu: bool,
}

/// Raw pointers shared by the tasks of one layer. Tasks write disjoint
/// (item, channel block) regions, and read `src` and `residual`, which no
/// task writes except where a task's own output replaces its own residual.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}
impl<T> Shared<T> {
    fn get(self) -> *mut T {
        self.0
    }
}

/// Below this many flops a layer runs on the calling thread: handing it to
/// the pool costs more than it saves.
const PARALLEL_FLOPS: f64 = 2e6;

/// Round to nearest even, as `vcvtneps2bf16` does (inputs are finite).
pub(crate) fn bf16_from_f32(x: f32) -> u16 {
    let bits = x.to_bits();
    let round = ((bits >> 16) & 1) + 0x7fff;
    (bits.wrapping_add(round) >> 16) as u16
}

impl Kernel {
    pub const ALL: [Kernel; 5] =
        [Kernel::Portable, Kernel::Avx2, Kernel::Avx512, Kernel::Avx512Bf16, Kernel::Avx2Int8];

    /// The plane sweep's vector width on the CPU this kernel assumes, so
    /// that forcing a kernel forces the whole pipeline to that CPU.
    pub fn simd(self) -> crate::sweep::Simd {
        use crate::sweep::Simd;
        match self {
            Kernel::Portable => Simd::Portable,
            Kernel::Avx2 | Kernel::Avx2Int8 => Simd::Avx2,
            Kernel::Avx512 | Kernel::Avx512Bf16 => Simd::Avx512,
        }
    }

    /// The name `SWEEPPOSE_KERNEL` and `bench` use.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Portable => "portable",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
            Kernel::Avx512Bf16 => "avx512bf16",
            Kernel::Avx2Int8 => "avx2int8",
        }
    }

    pub fn from_name(name: &str) -> Option<Kernel> {
        Kernel::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether this CPU has the features the kernel needs.
    pub fn is_available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self {
                Kernel::Portable => true,
                Kernel::Avx2 | Kernel::Avx2Int8 => {
                    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
                }
                Kernel::Avx512 => is_x86_feature_detected!("avx512f"),
                Kernel::Avx512Bf16 => {
                    is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bf16")
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Kernel::Portable
        }
    }

    pub fn available() -> Vec<Kernel> {
        Kernel::ALL.into_iter().filter(|k| k.is_available()).collect()
    }

    /// The fastest fp32 kernel this CPU has. bf16 and int8 are never the
    /// default: they change depths (by well under a millimetre;
    /// docs/performance.md), so they are asked for by name.
    pub fn best() -> Kernel {
        [Kernel::Avx512, Kernel::Avx2]
            .into_iter()
            .find(|k| k.is_available())
            .unwrap_or(Kernel::Portable)
    }

    pub fn is_bf16(self) -> bool {
        self == Kernel::Avx512Bf16
    }

    pub fn is_int8(self) -> bool {
        self == Kernel::Avx2Int8
    }

    /// The fp32 kernel of the same instruction set: what a reduced-precision
    /// kernel runs the layers it leaves in fp32 on.
    pub fn fp32(self) -> Kernel {
        match self {
            Kernel::Avx512Bf16 => Kernel::Avx512,
            Kernel::Avx2Int8 => Kernel::Avx2,
            k => k,
        }
    }

    /// Whether it rounds weights and activations below fp32.
    pub fn is_reduced(self) -> bool {
        self.fp32() != self
    }

    /// Output channels per register block.
    fn nr(self) -> usize {
        match self {
            Kernel::Avx2 | Kernel::Avx2Int8 => 16,
            _ => 32,
        }
    }

    /// Packs canonical weights `[tap][cin][cout]` for this kernel, output
    /// channels padded with zeros to `cout_pad`.
    pub(in crate::nets::engine) fn pack(
        self,
        folded: &[f32],
        taps: usize,
        cin: usize,
        cout: usize,
        cout_pad: usize,
    ) -> Packed {
        let nr = self.nr();
        let blocks = cout_pad.div_ceil(nr);
        let at = |t: usize, c: usize, o: usize| {
            if c < cin && o < cout { folded[(t * cin + c) * cout + o] } else { 0.0 }
        };
        if self.is_int8() {
            let (data, scales) = int8::pack(at, blocks, taps, cin, cout, nr);
            Packed::Int8 { data, scales }
        } else if self.is_bf16() {
            let pairs = cin.div_ceil(2);
            let mut data = vec![0u16; blocks * taps * pairs * nr * 2];
            for nb in 0..blocks {
                for t in 0..taps {
                    for p in 0..pairs {
                        for n in 0..nr {
                            for h in 0..2 {
                                let i = (((nb * taps + t) * pairs + p) * nr + n) * 2 + h;
                                data[i] = bf16_from_f32(at(t, 2 * p + h, nb * nr + n));
                            }
                        }
                    }
                }
            }
            Packed::Bf16 { data }
        } else {
            let mut data = vec![0.0f32; blocks * taps * cin * nr];
            for nb in 0..blocks {
                for t in 0..taps {
                    for c in 0..cin {
                        for n in 0..nr {
                            data[((nb * taps + t) * cin + c) * nr + n] = at(t, c, nb * nr + n);
                        }
                    }
                }
            }
            Packed::F32 { nr, data }
        }
    }

    /// Packs a layer's canonical weights `[tap][cin][cout]` (taps at
    /// row offsets `taps`) in the form it will run in at `planes` planes,
    /// and says whether that is F(4, 3) (`winograd`). The fp32 vector
    /// kernels run a 3-tap layer so where it needs fewer row products than
    /// the direct path ([`winograd::pays`]; a layer keeps one form, so that
    /// its weights are held once, and other plane counts run it the same
    /// way, correct if not always fastest). The portable kernel stays the
    /// direct reference, and bf16 and int8 keep their own packing.
    pub(in crate::nets::engine) fn pack_layer(
        self,
        folded: &[f32],
        taps: &[isize],
        cin: usize,
        cout: usize,
        cout_pad: usize,
        planes: usize,
    ) -> (Packed, bool) {
        let fp32_vector = matches!(self, Kernel::Avx2 | Kernel::Avx512);
        if taps.len() == 3 && fp32_vector && winograd::pays(planes, taps, self.mr()) {
            let u = winograd::transform_weights(folded, cin, cout);
            (self.pack(&u, winograd::N, cin, cout, cout_pad), true)
        } else {
            (self.pack(folded, taps.len(), cin, cout, cout_pad), false)
        }
    }

    /// Runs one layer over the batch: `dst = relu?(conv(src) + bias) (+ residual)`.
    ///
    /// `src`, `residual` and `dst` point at buffers laid out as the job says;
    /// `lowered` is scratch for `src` in the kernel's reduced precision.
    pub(in crate::nets::engine) fn conv(
        self,
        job: &ConvJob<'_>,
        src: *const f32,
        residual: Option<*const f32>,
        dst: *mut f32,
        lowered: &mut Lowered,
    ) {
        let layer = job.weights;
        if layer.winograd {
            winograd::conv(self, job, src, residual, dst, &mut lowered.winograd);
            return;
        }
        let rows_per_item = job.planes + 2 * job.pad;
        let len = job.batch * rows_per_item * job.src_channels;
        // SAFETY: `src` holds `len` values (the engine sized it).
        let values = unsafe { std::slice::from_raw_parts(src, len) };
        let steps;
        let src_ptr: Shared<u8>;
        let weights: Shared<u8>;
        let mut scales = std::ptr::null();
        // Values per (input step, output channel) of a weight panel, and
        // bytes per input value.
        let (nr, per_step, elem) = match &layer.packed {
            Packed::F32 { nr, data } => {
                steps = layer.cin;
                src_ptr = Shared(src as *mut u8);
                weights = Shared(data.as_ptr() as *mut u8);
                (*nr, 1, 4)
            }
            Packed::Bf16 { data } => {
                steps = layer.cin.div_ceil(2);
                lowered.bf16.resize(len, 0);
                self.to_bf16(values, &mut lowered.bf16);
                src_ptr = Shared(lowered.bf16.as_mut_ptr() as *mut u8);
                weights = Shared(data.as_ptr() as *mut u8);
                (self.nr(), 2, 2)
            }
            Packed::Int8 { data, scales: s } => {
                steps = layer.cin.div_ceil(4);
                let shape = int8::Shape {
                    rows: rows_per_item,
                    pad: job.pad,
                    planes: job.planes,
                    channels: job.src_channels,
                };
                lowered.int8.quantize(values, shape);
                src_ptr = Shared(lowered.int8.values.as_mut_ptr());
                weights = Shared(data.as_ptr() as *mut u8);
                scales = s.as_ptr();
                (self.nr(), 4, 1)
            }
        };
        let item_scales: &[f32] = if scales.is_null() { &[] } else { &lowered.int8.item_scales };
        let scales = Shared(scales as *mut f32);
        let blocks = layer.cout.div_ceil(nr);
        // Elements of one (channel block, tap) weight panel.
        let panel = steps * nr * per_step;
        let residual = Shared(residual.unwrap_or(std::ptr::null()) as *mut f32);
        let dst = Shared(dst);
        let task = |task: usize| {
            let (item, nb) = (task / blocks, task % blocks);
            let first_row = item * rows_per_item + job.pad;
            let mr = self.mr();
            let mut p0 = 0;
            while p0 < job.planes {
                let rows = mr.min(job.planes - p0);
                let mut taps = [(0isize, std::ptr::null::<u8>()); 3];
                let mut ntaps = 0;
                for (t, &off) in layer.taps.iter().enumerate() {
                    // A tap whose rows are all padding adds zeros: skip it.
                    let lo = p0 as isize + off;
                    let hi = lo + rows as isize - 1;
                    if hi < 0 || lo >= job.planes as isize {
                        continue;
                    }
                    // A weight is as many bytes as an input value.
                    let w = (nb * layer.taps.len() + t) * panel * elem;
                    // SAFETY: inside the packed weights.
                    taps[ntaps] = (off, unsafe { weights.get().add(w) as *const u8 });
                    ntaps += 1;
                }
                let row = first_row + p0;
                let out_at = row * job.dst_channels + nb * nr;
                // SAFETY: every pointer stays inside its buffer: rows
                // `row + off` lie within the item's padding (pad ≥ |off|),
                // and channels `nb·nr .. nb·nr + nr` within the padded width.
                let block = unsafe {
                    Block {
                        src: src_ptr.get().add(row * job.src_channels * elem) as *const u8,
                        src_stride: job.src_channels,
                        taps,
                        ntaps,
                        steps,
                        scales: if scales.get().is_null() {
                            std::ptr::null()
                        } else {
                            scales.get().add(nb * nr)
                        },
                        item_scale: item_scales.get(item).copied().unwrap_or(1.0),
                        bias: layer.bias.as_ptr().add(nb * nr),
                        residual: if residual.get().is_null() {
                            std::ptr::null()
                        } else {
                            residual.get().add(out_at)
                        },
                        dst: dst.get().add(out_at),
                        dst_stride: job.dst_channels,
                        relu: layer.relu,
                    }
                };
                // SAFETY: the kernel is available (checked when the engine
                // was built) and the block's pointers are valid, as above.
                unsafe { self.block(&block, rows) };
                p0 += rows;
            }
        };
        let tasks = job.batch * blocks;
        let flops =
            2.0 * (job.batch * job.planes * layer.taps.len() * layer.cin * layer.cout) as f64;
        if tasks > 1 && flops > PARALLEL_FLOPS {
            (0..tasks).into_par_iter().for_each(task);
        } else {
            (0..tasks).for_each(task);
        }
    }

    /// Rows per register block.
    fn mr(self) -> usize {
        match self {
            Kernel::Portable => portable::MR,
            Kernel::Avx2 => 6,
            Kernel::Avx2Int8 => 5,
            Kernel::Avx512 | Kernel::Avx512Bf16 => 8,
        }
    }

    /// Runs one block of `rows ≤ mr()` rows.
    ///
    /// # Safety
    /// The kernel must be available, and `block`'s pointers valid for
    /// `rows` rows at every listed tap.
    unsafe fn block(self, block: &Block, rows: usize) {
        match self {
            Kernel::Portable => unsafe { portable::block(block, rows) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { x86::avx2(block, rows) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe { x86::avx512(block, rows) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512Bf16 => unsafe { x86::avx512bf16(block, rows) },
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Int8 => unsafe { x86::avx2int8(block, rows) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => unreachable!("only the portable kernel is available off x86-64"),
        }
    }

    /// Rounds `values` to bf16 into `out` (same length).
    fn to_bf16(self, values: &[f32], out: &mut [u16]) {
        #[cfg(target_arch = "x86_64")]
        if self.is_bf16() {
            // SAFETY: the bf16 kernel is only built where the CPU has it.
            unsafe { x86::to_bf16(values, out) };
            return;
        }
        for (o, v) in out.iter_mut().zip(values) {
            *o = bf16_from_f32(*v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(bf16_from_f32(1.0), 0x3f80);
        // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties go to even (1).
        assert_eq!(bf16_from_f32(1.0 + 1.0 / 256.0), 0x3f80);
        // 1 + 3·2^-8 is halfway between 1 + 2^-7 and 1 + 2^-6: even is 1 + 2^-6.
        assert_eq!(bf16_from_f32(1.0 + 3.0 / 256.0), 0x3f82);
        assert_eq!(bf16_from_f32(-2.0), 0xc000);
        assert_eq!(bf16_from_f32(0.0), 0);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_bf16_conversion_matches_the_scalar_one() {
        if !Kernel::Avx512Bf16.is_available() {
            eprintln!("skipped: this CPU has no AVX512-BF16");
            return;
        }
        let values: Vec<f32> = (0..1000).map(|i| (i as f32 * 0.731).sin() * 3.7 + 1e-3).collect();
        let mut vector = vec![0u16; values.len()];
        Kernel::Avx512Bf16.to_bf16(&values, &mut vector);
        let scalar: Vec<u16> = values.iter().map(|v| bf16_from_f32(*v)).collect();
        assert_eq!(vector, scalar);
    }

    /// The AVX2 int8 block against the same integer sums written out: equal
    /// up to the epilogue's fp32 rounding, for every row count, with inputs
    /// and weights at the ends of their ranges (where `vpmaddubsw` would
    /// saturate if the ranges were wider).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_int8_block_sums_exactly() {
        if !Kernel::Avx2Int8.is_available() {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let (quads, channels, pad, nr) = (9, 40, 2, 16);
        let (a_max, w_max) = (int8::ACTIVATION_MAX as u8, int8::WEIGHT_MAX as i32);
        let taps = [-2isize, 0, 2];
        let rows = 6 + 2 * pad;
        // Mixed values, then every product at its most negative.
        for extreme in [false, true] {
            let src: Vec<u8> = (0..rows * channels)
                .map(|i| {
                    if extreme || i % 7 == 0 {
                        a_max
                    } else {
                        (i * 37 % (a_max as usize + 1)) as u8
                    }
                })
                .collect();
            let weights: Vec<i8> = (0..taps.len() * quads * nr * 4)
                .map(|i| {
                    if extreme || i % 5 == 0 {
                        -w_max
                    } else {
                        (i as i32 * 29) % (2 * w_max + 1) - w_max
                    }
                })
                .map(|w| w as i8)
                .collect();
            let scales: Vec<f32> = (0..nr).map(|n| 0.01 + n as f32 * 1e-3).collect();
            let bias: Vec<f32> = (0..nr).map(|n| n as f32 - 8.0).collect();
            let residual: Vec<f32> = (0..6 * nr).map(|i| i as f32 * 0.1).collect();
            let item_scale = 0.02;
            for relu in [false, true] {
                for mr in 1..=6 {
                    let mut dst = vec![0.0f32; 6 * nr];
                    let panel = quads * nr * 4;
                    let mut block_taps = [(0isize, std::ptr::null::<u8>()); 3];
                    for (t, &off) in taps.iter().enumerate() {
                        block_taps[t] = (off, weights[t * panel..].as_ptr().cast());
                    }
                    let block = Block {
                        src: src[pad * channels..].as_ptr(),
                        src_stride: channels,
                        taps: block_taps,
                        ntaps: 3,
                        steps: quads,
                        scales: scales.as_ptr(),
                        item_scale,
                        bias: bias.as_ptr(),
                        residual: residual.as_ptr(),
                        dst: dst.as_mut_ptr(),
                        dst_stride: nr,
                        relu,
                    };
                    // SAFETY: AVX2 is present; every pointer covers the rows
                    // and taps the block reads.
                    unsafe { Kernel::Avx2Int8.block(&block, mr) };
                    for r in 0..mr {
                        for n in 0..nr {
                            let mut sum = 0i32;
                            for (t, &off) in taps.iter().enumerate() {
                                let row = (pad as isize + r as isize + off) as usize;
                                for c in 0..4 * quads {
                                    let w = weights[t * panel + ((c / 4) * nr + n) * 4 + c % 4];
                                    sum += src[row * channels + c] as i32 * w as i32;
                                }
                            }
                            let mut want = sum as f32 * scales[n] * item_scale + bias[n];
                            if relu {
                                want = want.max(0.0);
                            }
                            want += residual[r * nr + n];
                            let got = dst[r * nr + n];
                            assert!(
                                (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                                "{got} {want}"
                            );
                        }
                    }
                }
            }
        }
    }
}
