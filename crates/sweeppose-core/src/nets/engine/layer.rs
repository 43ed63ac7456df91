//! The networks as a list of folded layers over a few channels-last buffers.

use super::kernels::{ConvJob, Kernel, Lowered, Weights};
use crate::nets::model::NamedTensors;

/// BatchNorm1d's epsilon in both networks (PyTorch's default).
const BN_EPS: f64 = 1e-5;
/// Channels are padded to a multiple of this in every buffer: the widest
/// output block of any kernel.
pub(super) const CHANNEL_BLOCK: usize = 32;

/// The activation buffers one pass uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Buf {
    /// The score volumes, transposed.
    In,
    /// The residual stream.
    X,
    A,
    B,
    /// The logits.
    Out,
}

const BUFS: usize = 5;

impl Buf {
    fn index(self) -> usize {
        self as usize
    }
}

/// One convolution with BatchNorm folded in: `dst = relu?(conv(src) + bias)
/// (+ residual)`.
pub(super) struct Layer {
    pub weights: Weights,
    pub src: Buf,
    pub dst: Buf,
    pub residual: Option<Buf>,
}

/// One network: its layers, the channels of each buffer and the zero rows
/// kept above and below each item (the widest tap reach).
pub(super) struct Net {
    layers: Vec<Layer>,
    channels: [usize; BUFS],
    pad: usize,
    inputs: usize,
    outputs: usize,
}

/// Buffers of one pass, reused. Rows outside an item's planes are zero and
/// are never written, so they stay zero for as long as the plane count does.
#[derive(Default)]
pub(super) struct Scratch {
    bufs: [Vec<f32>; BUFS],
    /// The (planes, padding rows) the zero rows were laid out for.
    layout: (usize, usize),
    /// A layer's input in reduced precision, for the bf16 and int8 kernels.
    pub lowered: Lowered,
}

fn round_up(n: usize, to: usize) -> usize {
    n.div_ceil(to) * to
}

/// What a layer is made of in the model file.
struct Spec<'a> {
    prefix: &'a str,
    kernel_size: usize,
    dilation: usize,
    batch_norm: bool,
    src: Buf,
    dst: Buf,
    residual: Option<Buf>,
}

impl Net {
    /// PoseNet (`nets::posenet`): input, 2 residual units, output.
    pub fn posenet(
        tensors: &NamedTensors,
        joints: usize,
        hidden: usize,
        kernel: Kernel,
        planes: usize,
    ) -> Result<Self, String> {
        // PoseNet's depth is read in a window chosen by argmax, so a bf16
        // or int8 rounding can tip a person onto the next window; it is a
        // tenth of JointNet's work, so all of it stays fp32.
        let kernel = kernel.fp32();
        let specs = [
            Spec::block("posenet.input", 1, 1, Buf::In, Buf::X, None),
            Spec::block("posenet.res.0", 3, 1, Buf::X, Buf::A, Some(Buf::X)),
            Spec::block("posenet.res.1", 3, 1, Buf::A, Buf::X, Some(Buf::A)),
            Spec::output("posenet.output", Buf::X),
        ];
        Net::build(tensors, &specs, joints, hidden, 1, kernel, planes)
    }

    /// JointNet (`nets::jointnet`): input, 2 branches of 7 dilated blocks
    /// added to the residual stream, output.
    pub fn jointnet(
        tensors: &NamedTensors,
        joints: usize,
        hidden: usize,
        kernel: Kernel,
        planes: usize,
    ) -> Result<Self, String> {
        let dilations = crate::nets::model::JOINTNET_DILATIONS;
        let mut prefixes = Vec::new();
        for u in 0..2 {
            for b in 0..dilations.len() {
                prefixes.push(format!("jointnet.res.{u}.block.{b}"));
            }
        }
        let mut specs = vec![Spec::block("jointnet.input", 1, 1, Buf::In, Buf::X, None)];
        for u in 0..2 {
            for (b, &dilation) in dilations.iter().enumerate() {
                let prefix = &prefixes[u * dilations.len() + b];
                let last = b + 1 == dilations.len();
                // Alternate A and B; the last block adds onto X in place
                // (each output reads only its own residual value).
                let src = match b {
                    0 => Buf::X,
                    b if b % 2 == 1 => Buf::A,
                    _ => Buf::B,
                };
                let (dst, residual) = match (last, b % 2) {
                    (true, _) => (Buf::X, Some(Buf::X)),
                    (false, 0) => (Buf::A, None),
                    (false, _) => (Buf::B, None),
                };
                specs.push(Spec::block(prefix, 3, dilation, src, dst, residual));
            }
        }
        specs.push(Spec::output("jointnet.output", Buf::X));
        Net::build(tensors, &specs, joints, hidden, joints, kernel, planes)
    }

    /// `planes`: the count the network will run at (the model's), which
    /// decides each layer's form (`Kernel::pack_layer`).
    fn build(
        tensors: &NamedTensors,
        specs: &[Spec<'_>],
        inputs: usize,
        hidden: usize,
        outputs: usize,
        kernel: Kernel,
        planes: usize,
    ) -> Result<Self, String> {
        let mut channels = [round_up(hidden, CHANNEL_BLOCK); BUFS];
        channels[Buf::In.index()] = round_up(inputs, CHANNEL_BLOCK);
        channels[Buf::Out.index()] = round_up(outputs, CHANNEL_BLOCK);
        let mut layers = Vec::with_capacity(specs.len());
        let mut pad = 0;
        for (i, spec) in specs.iter().enumerate() {
            // Under bf16 and int8, the first and last layers stay fp32: they
            // read the score volumes and write the logits, and are a small
            // part of the work.
            let ends = i == 0 || i + 1 == specs.len();
            let kernel = if ends { kernel.fp32() } else { kernel };
            let layer = spec.fold(tensors, channels, kernel, planes)?;
            pad = pad.max(layer.weights.taps.iter().map(|t| t.unsigned_abs()).max().unwrap_or(0));
            layers.push(layer);
        }
        Ok(Net { layers, channels, pad, inputs, outputs })
    }

    /// Multiply-adds ×2 per item at `planes` planes.
    pub fn flops(&self, planes: usize) -> f64 {
        self.layers
            .iter()
            .map(|l| &l.weights)
            .map(|w| 2.0 * (w.taps.len() * w.cin * w.cout * planes) as f64)
            .sum()
    }

    /// Logits per item: the channels of its output.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Logits `[batch, outputs, planes]` of volumes `[batch, inputs, planes]`.
    pub fn forward(
        &self,
        volumes: &[f32],
        batch: usize,
        planes: usize,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        assert_eq!(out.len(), batch * self.outputs * planes, "logits buffer has the wrong size");
        let rows = planes + 2 * self.pad;
        if scratch.layout != (planes, self.pad) {
            // Another layout (plane count, or the other network): the zero
            // rows move, so start from zeros.
            for b in &mut scratch.bufs {
                b.clear();
            }
            scratch.layout = (planes, self.pad);
        }
        for (b, &c) in scratch.bufs.iter_mut().zip(&self.channels) {
            if b.len() < batch * rows * c {
                b.resize(batch * rows * c, 0.0);
            }
        }
        let cin = self.channels[Buf::In.index()];
        let input = &mut scratch.bufs[Buf::In.index()];
        for (item, volume) in volumes.chunks_exact(self.inputs * planes).enumerate() {
            for (j, row) in volume.chunks_exact(planes).enumerate() {
                for (d, v) in row.iter().enumerate() {
                    input[(item * rows + self.pad + d) * cin + j] = *v;
                }
            }
        }
        for layer in &self.layers {
            let job = ConvJob {
                weights: &layer.weights,
                batch,
                planes,
                pad: self.pad,
                src_channels: self.channels[layer.src.index()],
                dst_channels: self.channels[layer.dst.index()],
            };
            // The kernel writes `dst` while reading `src` and `residual`;
            // `src` is never `dst` (the specs above), `residual` may be, and
            // each output then reads only the residual value it replaces.
            let bufs = &mut scratch.bufs;
            let src = bufs[layer.src.index()].as_ptr();
            let residual = layer.residual.map(|r| bufs[r.index()].as_ptr());
            let dst = bufs[layer.dst.index()].as_mut_ptr();
            debug_assert!(layer.src != layer.dst);
            layer.weights.kernel.conv(&job, src, residual, dst, &mut scratch.lowered);
        }
        let cout = self.channels[Buf::Out.index()];
        let logits = &scratch.bufs[Buf::Out.index()];
        for item in 0..batch {
            for j in 0..self.outputs {
                for d in 0..planes {
                    out[(item * self.outputs + j) * planes + d] =
                        logits[(item * rows + self.pad + d) * cout + j];
                }
            }
        }
    }
}

impl<'a> Spec<'a> {
    fn block(
        prefix: &'a str,
        kernel_size: usize,
        dilation: usize,
        src: Buf,
        dst: Buf,
        residual: Option<Buf>,
    ) -> Self {
        Spec { prefix, kernel_size, dilation, batch_norm: true, src, dst, residual }
    }

    fn output(prefix: &'a str, src: Buf) -> Self {
        Spec {
            prefix,
            kernel_size: 1,
            dilation: 1,
            batch_norm: false,
            src,
            dst: Buf::Out,
            residual: None,
        }
    }

    /// Reads the conv (and BN) tensors and folds BN into weights and bias.
    fn fold(
        &self,
        tensors: &NamedTensors,
        channels: [usize; BUFS],
        kernel: Kernel,
        planes: usize,
    ) -> Result<Layer, String> {
        let get = |name: String| -> Result<&(Vec<usize>, Vec<f32>), String> {
            tensors.get(&name).ok_or_else(|| format!("tensor {name} is missing"))
        };
        let (shape, weight) = get(format!("{}.conv.weight", self.prefix))?;
        let k = self.kernel_size;
        let &[cout, cin, kk] = shape.as_slice() else {
            return Err(format!("{}.conv.weight has shape {shape:?}", self.prefix));
        };
        if kk != k
            || cin > channels[self.src.index()]
            || cout > channels[self.dst.index()]
            || weight.len() != cout * cin * k
        {
            return Err(format!("{}.conv.weight has shape {shape:?}", self.prefix));
        }
        let (scale, shift) = if self.batch_norm {
            let part = |what: &str| -> Result<&Vec<f32>, String> {
                let (_, v) = get(format!("{}.bn.{what}", self.prefix))?;
                if v.len() == cout {
                    Ok(v)
                } else {
                    Err(format!("{}.bn.{what} has {} values, not {cout}", self.prefix, v.len()))
                }
            };
            let (gamma, beta) = (part("gamma")?, part("beta")?);
            let (mean, var) = (part("running_mean")?, part("running_var")?);
            let scale: Vec<f64> =
                (0..cout).map(|o| gamma[o] as f64 / (var[o] as f64 + BN_EPS).sqrt()).collect();
            let shift = (0..cout).map(|o| beta[o] as f64 - mean[o] as f64 * scale[o]).collect();
            (scale, shift)
        } else {
            (vec![1.0; cout], vec![0.0; cout])
        };
        // Canonical layout for packing: [tap][cin][cout].
        let mut folded = vec![0.0f32; k * cin * cout];
        for o in 0..cout {
            for i in 0..cin {
                for t in 0..k {
                    folded[(t * cin + i) * cout + o] =
                        (weight[(o * cin + i) * k + t] as f64 * scale[o]) as f32;
                }
            }
        }
        let cout_pad = channels[self.dst.index()];
        let mut bias = vec![0.0f32; cout_pad];
        for (b, s) in bias.iter_mut().zip(&shift) {
            *b = *s as f32;
        }
        let half = (k as isize - 1) / 2;
        let taps: Vec<isize> =
            (0..k as isize).map(|t| (t - half) * self.dilation as isize).collect();
        let (packed, winograd) = kernel.pack_layer(&folded, &taps, cin, cout, cout_pad, planes);
        Ok(Layer {
            weights: Weights {
                kernel,
                cin,
                cout,
                taps,
                packed,
                bias,
                relu: self.batch_norm,
                winograd,
            },
            src: self.src,
            dst: self.dst,
            residual: self.residual,
        })
    }
}
