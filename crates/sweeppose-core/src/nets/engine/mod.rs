//! The inference engine: both networks of a [`Model`] run without burn, at
//! the CPU's rate.
//!
//! It owns the inference path only; training stays on burn's graph, and the
//! engine is built from the same weights ([`Engine::new`]). What it changes,
//! all exact up to float rounding:
//! - BatchNorm (evaluation mode) is folded into each convolution's weights
//!   and a bias;
//! - activations are channels-last (`[item][row][channel]`, channels padded
//!   to a multiple of 32) with zero rows above and below each item, so a
//!   dilated tap is a shifted view of the same rows and needs no bounds test;
//! - a row block whose tap reads padding only skips it (for D = 64 and
//!   dilation 32, one tap in three);
//! - on the fp32 vector kernels, a 3-tap layer whose chains are long enough
//!   runs as Winograd F(4, 3): six products for four outputs, not twelve
//!   (`kernels::winograd`);
//! - items run in passes of up to 16, layer by layer, so that a pass's
//!   activations stay in L2; several passes spread over the rayon pool
//!   whole, and one pass spreads its layers' (item, output block) tasks;
//!   scratch buffers come from a pool, so the steady state allocates
//!   nothing.
//!
//! The arithmetic is one [`Kernel`], picked at run time by CPU features
//! ([`Kernel::best`]) or by name; every kernel is tested against the burn
//! networks (in `sweeppose-train`, which has them). `kernels` holds the portable one (the reference) and the
//! x86 ones.

mod kernels;
mod layer;

use std::sync::Mutex;

use crate::estimate::{DepthReader, DepthReading};
use crate::softargmax::{peak, read_index};

use super::Model;
pub use kernels::Kernel;
use layer::{Net, Scratch};

/// Items per pass through a network. A pass runs layer by layer, so its
/// activations should stay in L2: at 64 items JointNet ran 18 % (AVX2) and
/// 6 % (AVX-512) slower per pose than at 15 on one core of this machine.
pub const PASS: usize = 16;

/// Both networks of a model, folded and packed for one [`Kernel`].
pub struct Engine {
    /// The kernel asked for (under bf16 and int8 some layers run fp32: `layer`).
    kernel: Kernel,
    posenet: Net,
    jointnet: Net,
    joints: usize,
    person_softargmax: crate::config::SoftArgmax,
    joint_softargmax: crate::config::SoftArgmax,
    /// Scratch for one forward pass each; a pass takes one and gives it back.
    pool: Mutex<Vec<Scratch>>,
}

/// A model whose tensors could not be read for the engine.
#[derive(Debug, thiserror::Error)]
#[error("inference engine: {0}")]
pub struct EngineError(String);

impl Engine {
    /// Folds and packs `model`'s networks for `kernel`.
    ///
    /// # Errors
    /// If `kernel` cannot run on this CPU, or a tensor is missing or of the
    /// wrong shape (a model file that loaded has neither).
    pub fn new(model: &Model, kernel: Kernel) -> Result<Self, EngineError> {
        if !kernel.is_available() {
            return Err(EngineError(format!(
                "the {} kernel needs CPU features this machine lacks (available: {})",
                kernel.name(),
                Kernel::available().iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
            )));
        }
        let tensors = &model.tensors;
        let (joints, hidden) = (model.joints(), model.hidden);
        let (depth, relative) = (model.config.depth_planes, model.config.relative_planes);
        let posenet = Net::posenet(tensors, joints, hidden, kernel, depth).map_err(EngineError)?;
        let jointnet =
            Net::jointnet(tensors, joints, hidden, kernel, relative).map_err(EngineError)?;
        Ok(Engine {
            kernel,
            posenet,
            jointnet,
            joints,
            person_softargmax: model.config.person_softargmax,
            joint_softargmax: model.config.joint_softargmax,
            pool: Mutex::new(Vec::new()),
        })
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Input channels J of both networks.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Multiply-adds ×2 of one item through PoseNet at `planes` planes, as
    /// the model defines it (skipped padding taps still count).
    pub fn posenet_flops(&self, planes: usize) -> f64 {
        self.posenet.flops(planes)
    }

    /// As [`Engine::posenet_flops`], for JointNet.
    pub fn jointnet_flops(&self, planes: usize) -> f64 {
        self.jointnet.flops(planes)
    }

    /// PoseNet logits `[batch, planes]` of score volumes `[batch, J, planes]`.
    ///
    /// # Panics
    /// If `volumes.len()` is not a multiple of `J × planes` (a programming
    /// error: the estimator sizes its volumes from the model's config).
    pub fn posenet_logits(&self, volumes: &[f32], planes: usize, out: &mut Vec<f32>) {
        self.run(&self.posenet, volumes, planes, out);
    }

    /// JointNet logits `[batch, J, planes]` of score volumes `[batch, J, planes]`.
    ///
    /// # Panics
    /// As [`Engine::posenet_logits`].
    pub fn jointnet_logits(&self, volumes: &[f32], planes: usize, out: &mut Vec<f32>) {
        self.run(&self.jointnet, volumes, planes, out);
    }

    fn run(&self, net: &Net, volumes: &[f32], planes: usize, out: &mut Vec<f32>) {
        let item = self.joints * planes;
        assert!(
            planes > 0 && volumes.len().is_multiple_of(item),
            "score volumes: {} values are not a whole number of {} × {planes} volumes",
            volumes.len(),
            self.joints
        );
        let batch = volumes.len() / item;
        out.clear();
        if batch == 0 {
            return;
        }
        let logits = net.outputs() * planes;
        out.resize(batch * logits, 0.0);
        let pass = |(volumes, out): (&[f32], &mut [f32])| {
            // A poisoned pool only means another pass panicked; its buffers
            // are still buffers.
            let taken = self.pool.lock().unwrap_or_else(|e| e.into_inner()).pop();
            let mut scratch = taken.unwrap_or_default();
            net.forward(volumes, volumes.len() / item, planes, &mut scratch, out);
            self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(scratch);
        };
        let threads = rayon::current_num_threads();
        if batch > 1 && threads > 1 {
            // Whole passes on separate cores: no hand-over between layers.
            // As many passes as make every core's share equal and none
            // longer than PASS (24 items: 12 + 12, not 16 + 8).
            use rayon::prelude::*;
            let passes = threads * batch.div_ceil(threads * PASS);
            let per_pass = batch.div_ceil(passes);
            volumes
                .par_chunks(per_pass * item)
                .zip(out.par_chunks_mut(per_pass * logits))
                .for_each(pass);
        } else {
            volumes.chunks(PASS * item).zip(out.chunks_mut(PASS * logits)).for_each(pass);
        }
    }

    /// `net`'s depth readings of `volumes`: softmax over planes, then the
    /// model's soft-argmax and the peak.
    fn depths(
        &self,
        net: &Net,
        volumes: &[f32],
        planes: usize,
        mode: crate::config::SoftArgmax,
        out: &mut Vec<DepthReading>,
    ) {
        let mut logits = Vec::new();
        self.run(net, volumes, planes, &mut logits);
        out.clear();
        let mut probs = vec![0.0f32; planes];
        for row in logits.chunks_exact(planes) {
            softmax_into(row, &mut probs);
            out.push(DepthReading { index: read_index(&probs, mode), peak: peak(&probs) });
        }
    }
}

/// `probs = softmax(logits)`, computed with the max subtracted.
fn softmax_into(logits: &[f32], probs: &mut [f32]) {
    let max = logits.iter().fold(f32::NEG_INFINITY, |m, v| m.max(*v));
    let mut sum = 0.0;
    for (p, l) in probs.iter_mut().zip(logits) {
        *p = (l - max).exp();
        sum += *p;
    }
    for p in probs.iter_mut() {
        *p /= sum;
    }
}

impl DepthReader for Engine {
    fn person_depths(
        &self,
        volumes: &[f32],
        _joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        self.depths(&self.posenet, volumes, planes, self.person_softargmax, out);
    }

    fn relative_depths(
        &self,
        volumes: &[f32],
        _joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        self.depths(&self.jointnet, volumes, planes, self.joint_softargmax, out);
    }
}
