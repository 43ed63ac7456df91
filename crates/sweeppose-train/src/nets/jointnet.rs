//! JointNet: the joint-level relative-depth network (PAPER-NOTES §4, release
//! exact).
//!
//! Input `[B, J, D_rel]`: one joint-level score volume per item (planes are
//! depths relative to the person depth), joints as channels. Output logits
//! `[B, J, D_rel]`; softmax over D_rel per joint gives each joint's relative
//! depth distribution.
//!
//! Layers (all convs bias-free, BN = BatchNorm1d eps 1e-5 momentum 0.1):
//! 1. `input`: Conv1d(J→H, k1) → BN → ReLU;
//! 2. `res[0]`, `res[1]`: `x = x + branch(x)`, branch = 7 × (Conv1d(H→H, k3)
//!    → BN → ReLU) with (dilation, padding) = (1,1) (2,2) (4,4) (8,8) (16,16)
//!    (32,32) (1,1); the length never changes;
//! 3. `output`: Conv1d(H→J, k1).
//!
//! Trainable parameters: `2·J·H + 14·3H²` conv weights plus `15·2H` BN γ/β,
//! i.e. 696,320 for J = 17, H = 128.

use burn::nn::conv::Conv1d;
use burn::prelude::*;
use burn::tensor::activation::softmax;

use super::layers::{
    ConvBnRelu, ExportError, NamedTensors, SourceError, TensorSource, build_conv, export_conv,
};

/// Number of residual units.
const UNITS: usize = 2;
// Dilations of one branch, in order; padding equals dilation (k = 3).
use sweeppose_core::nets::model::JOINTNET_DILATIONS as DILATIONS;

/// One residual branch: seven dilated blocks in sequence.
#[derive(Module, Debug)]
pub struct Branch {
    pub block: Vec<ConvBnRelu>,
}

impl Branch {
    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        self.block.iter().fold(x, |x, b| b.forward(x))
    }
}

/// The joint-level network.
#[derive(Module, Debug)]
pub struct JointNet {
    pub input: ConvBnRelu,
    pub res: Vec<Branch>,
    pub output: Conv1d,
    /// Input and output channels J.
    pub joints: usize,
    /// Hidden width H.
    pub hidden: usize,
}

impl JointNet {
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
        let mut res = Vec::with_capacity(UNITS);
        for u in 0..UNITS {
            let block = DILATIONS
                .iter()
                .enumerate()
                .map(|(b, &dilation)| {
                    ConvBnRelu::build(
                        src,
                        &format!("{prefix}.res.{u}.block.{b}"),
                        (hidden, hidden),
                        3,
                        dilation,
                        device,
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            res.push(Branch { block });
        }
        let output =
            build_conv(src, &format!("{prefix}.output.conv"), (hidden, joints), 1, 1, 0, device)?;
        Ok(JointNet { input, res, output, joints, hidden })
    }

    /// Conv weights plus BN γ/β (696,320 for J = 17, H = 128).
    pub fn trainable_params(&self) -> usize {
        let branches: usize =
            self.res.iter().flat_map(|b| &b.block).map(ConvBnRelu::trainable_params).sum();
        self.input.trainable_params() + branches + self.output.weight.shape().num_elements()
    }

    /// `[B, J, D_rel]` scores → `[B, J, D_rel]` logits.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let mut x = self.input.forward(x);
        for branch in &self.res {
            x = x.clone() + branch.forward(x);
        }
        self.output.forward(x)
    }

    /// `[B, J, D_rel]` scores → `[B, J, D_rel]` probabilities (softmax over
    /// D_rel, per joint).
    pub fn probabilities(&self, x: Tensor<3>) -> Tensor<3> {
        softmax(self.forward(x), 2)
    }

    pub(crate) fn export(&self, prefix: &str, out: &mut NamedTensors) -> Result<(), ExportError> {
        self.input.export(&format!("{prefix}.input"), out)?;
        for (u, branch) in self.res.iter().enumerate() {
            for (b, block) in branch.block.iter().enumerate() {
                block.export(&format!("{prefix}.res.{u}.block.{b}"), out)?;
            }
        }
        export_conv(&self.output, &format!("{prefix}.output.conv"), out)
    }
}
