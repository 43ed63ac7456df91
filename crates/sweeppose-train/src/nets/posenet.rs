//! PoseNet: the person-level depth network (PAPER-NOTES §4, release exact).
//!
//! Input `[B, J, D]`: one person-level score volume per item, joints as
//! channels, the D depth planes as the 1D length, scores in [0, 1] with no
//! normalisation. Output logits `[B, 1, D]`; softmax over D (the last axis)
//! gives the person's depth distribution over planes.
//!
//! Layers (all convs bias-free, BN = BatchNorm1d eps 1e-5 momentum 0.1):
//! 1. `input`: Conv1d(J→H, k1) → BN → ReLU;
//! 2. `res[0]`, `res[1]`: `x = x + (Conv1d(H→H, k3, dil 1, pad 1) → BN → ReLU)(x)`;
//! 3. `output`: Conv1d(H→1, k1).
//!
//! Trainable parameters: `J·H + 2·3H² + H` conv weights plus `3·2H` BN γ/β,
//! i.e. 101,376 for J = 17, H = 128 (BN running statistics are not counted).

use burn::nn::conv::Conv1d;
use burn::prelude::*;
use burn::tensor::activation::softmax;

use super::layers::{ConvBnRelu, ExportError, NamedTensors, SourceError, TensorSource, build_conv};

/// Number of residual units.
const UNITS: usize = 2;

/// The person-level network.
#[derive(Module, Debug)]
pub struct PoseNet {
    pub input: ConvBnRelu,
    pub res: Vec<ConvBnRelu>,
    pub output: Conv1d,
    /// Input channels J.
    pub joints: usize,
    /// Hidden width H.
    pub hidden: usize,
}

impl PoseNet {
    /// Builds the layers, each tensor taken from `src` under `{prefix}.…`.
    pub(crate) fn build(
        src: &mut dyn TensorSource,
        prefix: &str,
        joints: usize,
        hidden: usize,
        device: &Device,
    ) -> Result<Self, SourceError> {
        let input =
            ConvBnRelu::build(src, &format!("{prefix}.input"), (joints, hidden), 1, 1, device)?;
        let res = (0..UNITS)
            .map(|u| {
                ConvBnRelu::build(src, &format!("{prefix}.res.{u}"), (hidden, hidden), 3, 1, device)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let output =
            build_conv(src, &format!("{prefix}.output.conv"), (hidden, 1), 1, 1, 0, device)?;
        Ok(PoseNet { input, res, output, joints, hidden })
    }

    /// Conv weights plus BN γ/β (101,376 for J = 17, H = 128).
    pub fn trainable_params(&self) -> usize {
        self.input.trainable_params()
            + self.res.iter().map(ConvBnRelu::trainable_params).sum::<usize>()
            + self.output.weight.shape().num_elements()
    }

    /// `[B, J, D]` scores → `[B, 1, D]` logits.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let mut x = self.input.forward(x);
        for unit in &self.res {
            // The ReLU sits inside the branch; nothing follows the addition.
            x = x.clone() + unit.forward(x);
        }
        self.output.forward(x)
    }

    /// `[B, J, D]` scores → `[B, 1, D]` probabilities (softmax over D).
    pub fn probabilities(&self, x: Tensor<3>) -> Tensor<3> {
        softmax(self.forward(x), 2)
    }

    pub(crate) fn export(&self, prefix: &str, out: &mut NamedTensors) -> Result<(), ExportError> {
        self.input.export(&format!("{prefix}.input"), out)?;
        for (u, unit) in self.res.iter().enumerate() {
            unit.export(&format!("{prefix}.res.{u}"), out)?;
        }
        super::layers::export_conv(&self.output, &format!("{prefix}.output.conv"), out)
    }
}
