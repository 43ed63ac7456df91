//! The building block both networks share, and where their weights come from.
//!
//! A [`ConvBnRelu`] is the release's `Conv1d(bias=False) → BatchNorm1d → ReLU`
//! on `[B, C, L]` tensors (channels, then length). Layers are never built
//! with burn's own initialisers: every tensor is asked for by name from a
//! [`TensorSource`], which is either a seeded initialiser ([`SeededInit`],
//! for [`BurnModel::new`](super::BurnModel::new)) or a model's tensors
//! (`FromTensors`). One code path builds the networks either way,
//! so the tensor names in the model-file doc are the names used here.

use burn::module::{Param, RunningState};
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, Initializer, PaddingConfig1d};
use burn::prelude::*;
use burn::tensor::activation::relu;
pub(crate) use sweeppose_core::nets::model::NamedTensors;

/// What a tensor is for: decides its seeded initial values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TensorRole {
    /// Conv weight `[out, in, k]`; PyTorch default init, kaiming-uniform with
    /// `a = √5`, which reduces to `U(-1/√fan_in, 1/√fan_in)`, `fan_in = in·k`.
    ConvWeight { fan_in: usize },
    /// BN scale γ, initially 1.
    Gamma,
    /// BN shift β, initially 0.
    Beta,
    /// BN running mean, initially 0.
    RunningMean,
    /// BN running variance, initially 1.
    RunningVar,
}

/// Why a tensor could not be supplied. The model file adds its path.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SourceError {
    Missing { name: String },
    Shape { name: String, expected: Vec<usize>, found: Vec<usize> },
}

/// Supplies the values of one named tensor of a given shape, row-major.
pub(crate) trait TensorSource {
    fn take(
        &mut self,
        name: &str,
        shape: &[usize],
        role: TensorRole,
    ) -> Result<Vec<f32>, SourceError>;
}

/// Deterministic PyTorch-like initial weights from a seed.
///
/// Each tensor draws from its own SplitMix64 stream keyed by the seed and the
/// tensor's name, so a tensor's initial values do not depend on how many
/// tensors were drawn before it, nor on burn's global RNG (which tests running
/// in parallel would share).
pub(crate) struct SeededInit {
    pub seed: u64,
}

impl TensorSource for SeededInit {
    fn take(
        &mut self,
        name: &str,
        shape: &[usize],
        role: TensorRole,
    ) -> Result<Vec<f32>, SourceError> {
        let n: usize = shape.iter().product();
        Ok(match role {
            TensorRole::ConvWeight { fan_in } => {
                let bound = 1.0 / (fan_in.max(1) as f64).sqrt();
                let mut rng = SplitMix64::new(self.seed ^ fnv1a(name));
                (0..n).map(|_| (bound * (2.0 * rng.next_unit() - 1.0)) as f32).collect()
            }
            TensorRole::Gamma | TensorRole::RunningVar => vec![1.0; n],
            TensorRole::Beta | TensorRole::RunningMean => vec![0.0; n],
        })
    }
}

/// FNV-1a, 64 bit: a stable hash of tensor names (std's hasher is not
/// guaranteed stable across releases).
fn fnv1a(text: &str) -> u64 {
    text.bytes()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// SplitMix64 (Steele, Lea, Flood 2014): small, fast, good enough for
/// initial weights, and fully specified so seeds stay reproducible.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 bits.
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A 1D convolution without bias whose weight `[out, in, k]` comes from `src`
/// under `{prefix}.weight`. Padding is symmetric, as in PyTorch's `padding=p`.
pub(crate) fn build_conv(
    src: &mut dyn TensorSource,
    prefix: &str,
    channels: (usize, usize),
    kernel: usize,
    dilation: usize,
    padding: usize,
    device: &Device,
) -> Result<Conv1d, SourceError> {
    let (c_in, c_out) = channels;
    let shape = [c_out, c_in, kernel];
    let values = src.take(
        &format!("{prefix}.weight"),
        &shape,
        TensorRole::ConvWeight { fan_in: c_in * kernel },
    )?;
    // Zeros keeps burn from drawing from its global RNG; the weight is
    // replaced right away (burn's params are lazy, so nothing is computed).
    let mut conv = Conv1dConfig::new(c_in, c_out, kernel)
        .with_dilation(dilation)
        .with_padding(PaddingConfig1d::Explicit(padding, padding))
        .with_bias(false)
        .with_initializer(Initializer::Zeros)
        .init(device);
    conv.weight = Param::from_tensor(Tensor::from_data(TensorData::new(values, shape), device));
    Ok(conv)
}

/// BatchNorm1d with PyTorch's defaults (eps 1e-5, momentum 0.1, affine, running
/// statistics), tensors `{prefix}.gamma|beta|running_mean|running_var`.
pub(crate) fn build_bn(
    src: &mut dyn TensorSource,
    prefix: &str,
    features: usize,
    device: &Device,
) -> Result<BatchNorm, SourceError> {
    let shape = [features];
    let mut take = |what: &str, role| -> Result<Tensor<1>, SourceError> {
        let values = src.take(&format!("{prefix}.{what}"), &shape, role)?;
        Ok(Tensor::from_data(TensorData::new(values, shape), device))
    };
    let gamma = take("gamma", TensorRole::Gamma)?;
    let beta = take("beta", TensorRole::Beta)?;
    let mean = take("running_mean", TensorRole::RunningMean)?;
    let var = take("running_var", TensorRole::RunningVar)?;
    let mut bn = BatchNormConfig::new(features).with_epsilon(1e-5).with_momentum(0.1).init(device);
    bn.gamma = Param::from_tensor(gamma);
    bn.beta = Param::from_tensor(beta);
    bn.running_mean = RunningState::new(mean);
    bn.running_var = RunningState::new(var);
    Ok(bn)
}

/// `Conv1d(bias=False) → BatchNorm1d → ReLU`, the release's "Block" (and its
/// input layer with `k = 1`).
#[derive(Module, Debug)]
pub struct ConvBnRelu {
    pub conv: Conv1d,
    pub bn: BatchNorm,
}

impl ConvBnRelu {
    pub(crate) fn build(
        src: &mut dyn TensorSource,
        prefix: &str,
        channels: (usize, usize),
        kernel: usize,
        dilation: usize,
        device: &Device,
    ) -> Result<Self, SourceError> {
        // `padding = dilation·(k−1)/2` keeps the length, as the release's
        // (dilation, padding) pairs do for k = 3 and the k = 1 input layer.
        let padding = dilation * (kernel - 1) / 2;
        Ok(ConvBnRelu {
            conv: build_conv(
                src,
                &format!("{prefix}.conv"),
                channels,
                kernel,
                dilation,
                padding,
                device,
            )?,
            bn: build_bn(src, &format!("{prefix}.bn"), channels.1, device)?,
        })
    }

    /// Conv weights plus BN γ and β: what PAPER-NOTES §4 counts. burn's
    /// `num_params` also counts the BN running mean and variance.
    pub fn trainable_params(&self) -> usize {
        self.conv.weight.shape().num_elements() + 2 * self.bn.gamma.shape().num_elements()
    }

    /// `[B, C_in, L] → [B, C_out, L]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        relu(self.bn.forward(self.conv.forward(x)))
    }

    pub(crate) fn export(&self, prefix: &str, out: &mut NamedTensors) -> Result<(), ExportError> {
        export_conv(&self.conv, &format!("{prefix}.conv"), out)?;
        let bn = &self.bn;
        let prefix = format!("{prefix}.bn");
        export_tensor(&bn.gamma.val(), &format!("{prefix}.gamma"), out)?;
        export_tensor(&bn.beta.val(), &format!("{prefix}.beta"), out)?;
        export_tensor(&bn.running_mean.value_sync(), &format!("{prefix}.running_mean"), out)?;
        export_tensor(&bn.running_var.value_sync(), &format!("{prefix}.running_var"), out)
    }
}

/// A tensor whose values could not be read back as f32.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ExportError {
    pub name: String,
    pub reason: String,
}

pub(crate) fn export_conv(
    conv: &Conv1d,
    prefix: &str,
    out: &mut NamedTensors,
) -> Result<(), ExportError> {
    export_tensor(&conv.weight.val(), &format!("{prefix}.weight"), out)
}

fn export_tensor<const D: usize>(
    tensor: &Tensor<D>,
    name: &str,
    out: &mut NamedTensors,
) -> Result<(), ExportError> {
    // `to_data_as` converts if a backend keeps floats at another precision.
    let data = tensor.to_data_as::<f32>();
    let shape = data.shape().to_vec();
    let values = data
        .try_into_vec::<f32>()
        .map_err(|e| ExportError { name: name.to_string(), reason: format!("{e:?}") })?;
    out.insert(name.to_string(), (shape, values));
    Ok(())
}
