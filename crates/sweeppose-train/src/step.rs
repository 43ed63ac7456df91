//! One training step of PoseNet and JointNet, and checkpoints to resume from.
//!
//! [`Trainer`] owns both networks on burn's autodiff device (training mode:
//! BatchNorm normalises with batch statistics and updates its running ones),
//! one Adam optimiser per network, and the count of steps taken. A step
//! (PAPER-NOTES §7):
//! 1. PoseNet on the person-level volumes `[B, J, D]`, softmax over D, then
//!    the configured person soft-argmax (§5) → a fractional plane index per
//!    item; JointNet on the joint-level volumes `[B, J, D_rel]` (built around
//!    the ground-truth person depth, so the two networks do not interact),
//!    softmax over D_rel, the joint soft-argmax → an index per joint.
//! 2. Soft-argmax is made differentiable by choosing each row's window from
//!    the probabilities' values (as `softargmax::window` does at inference)
//!    and differentiating the mass-normalised expectation inside it,
//!    `Σ i·P_i / (Σ P_i + 1e-8)` — exactly what the release differentiates.
//! 3. Losses in millimetres, the release's form:
//!    `L = smooth_l1(w·e, sum) / (Σ w + 1e-8)` with `e = (pred − target)·step_mm`
//!    and Huber β = 1 mm. Person level: `w = 1` (a batch holds real persons
//!    only). Joint level: `w` = the target joint's confidence (0 = ignored).
//!    The weight multiplies the error before the Huber function, as the
//!    release's `smooth_l1(pred·w, gt·w)` does; for the {0, 1} confidences
//!    of synthetic training both readings agree.
//! 4. One backward pass of `L_person + L_joint`, then Adam on each network.
//!
//! # Adam
//!
//! Adam is implemented here over the parameter values, not with
//! `burn::optim`: burn 0.22.1 keys its optimiser record by random parameter
//! ids (new ones on every model load) and writes it as a separate burnpack
//! file, so it could neither live in the one safetensors checkpoint nor be
//! matched to the reloaded weights by name. Gradients come from burn's
//! autodiff; the update is Kingma & Ba's, with PyTorch's defaults and
//! arrangement (lr 1e-4, β = (0.9, 0.999), ε = 1e-8 added to the
//! bias-corrected `√v`, no weight decay), in f32:
//! `m ← β1·m + (1−β1)·g`, `v ← β2·v + (1−β2)·g²`,
//! `p ← p − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)`.
//! (burn's own Adam defaults to ε = 1e-5 and scales ε by `√(1−β2ᵗ)`.)
//! Parameters are visited with burn's `ModuleMapper`; BatchNorm running
//! statistics carry no gradient and are left to BatchNorm.
//!
//! # Checkpoint file
//!
//! One safetensors file: every tensor and metadata key of the model file
//! (`nets::model_file`, format version 1), except that `format` is
//! `sweeppose-checkpoint`, plus:
//!
//! | tensor | shape |
//! |---|---|
//! | `optim.{net}.{name}.exp_avg` | that of tensor `{net}.{name}` |
//! | `optim.{net}.{name}.exp_avg_sq` | that of tensor `{net}.{name}` |
//!
//! for `net` = `posenet`, `jointnet` and every trainable tensor `name`
//! (conv weights, BN `gamma`/`beta`; not the running statistics), present
//! once that network's optimiser has taken a step; and metadata
//!
//! | key | value |
//! |---|---|
//! | `checkpoint_version` | `1` |
//! | `steps_done` | steps the trainer has taken (decimal) |
//! | `optim.posenet.step`, `optim.jointnet.step` | Adam's step count `t` |
//! | `optim.lr`, `optim.beta1`, `optim.beta2`, `optim.eps` | Adam's settings |
//! | `optim.decay_steps`, `optim.final_lr_ratio` | the lr schedule (absent: constant lr) |
//!
//! Everything is stored exactly (f32 tensors, shortest round-trip decimals),
//! so resuming from a checkpoint continues bit-identically.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use burn::module::{ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;
use burn::tensor::Gradients;
use burn::tensor::activation::softmax;
use safetensors::SafeTensors;

use crate::nets::{BurnModel, ConvBnRelu, JointNet, PoseNet};
use sweeppose_core::config::{SoftArgmax, SweepConfig};
use sweeppose_core::nets::model::{Meta, read_bytes, read_tensor, write_safetensors};
use sweeppose_core::nets::{Model, ModelError};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::softargmax;

/// Huber β of both losses, mm.
pub const SMOOTH_L1_BETA_MM: f32 = 1.0;
/// Keeps an all-zero weight sum (or window mass) from dividing by zero, as
/// the release does.
const EPS: f32 = 1e-8;
/// The checkpoint's `format` metadata value.
pub const CHECKPOINT_FORMAT: &str = "sweeppose-checkpoint";
/// The only `checkpoint_version` this code reads and writes.
pub const CHECKPOINT_VERSION: u32 = 1;
/// Name prefix of the optimiser tensors in a checkpoint.
const OPTIM_PREFIX: &str = "optim.";

/// One training batch, everything row-major f32. B = number of target poses
/// (real persons only: no padding, so BatchNorm statistics cover real
/// persons only).
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// B.
    pub batch: usize,
    /// J.
    pub joints: usize,
    /// D.
    pub person_planes: usize,
    /// `[B, J, D]`.
    pub person_volumes: Vec<f32>,
    /// `[B]` ground-truth person depth as a fractional plane index.
    pub person_target: Vec<f32>,
    /// `[B]` plane spacing of each item's person planes (mm per index).
    pub person_step_mm: Vec<f32>,
    /// D_rel.
    pub relative_planes: usize,
    /// `[B, J, D_rel]` built around the ground-truth person depth.
    pub relative_volumes: Vec<f32>,
    /// `[B, J]` ground-truth relative depth as a fractional plane index.
    pub relative_target: Vec<f32>,
    /// mm per relative plane index (same for all).
    pub relative_step_mm: f32,
    /// `[B, J]` loss weight per joint (target joint confidence; 0 = ignore).
    pub relative_weight: Vec<f32>,
}

/// The two smooth-L1 losses of a step, mm (weighted means, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Losses {
    pub person_mm: f32,
    pub relative_mm: f32,
}

/// A batch that does not fit the trainer's networks or itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    #[error("training batch is empty (B = 0): BatchNorm needs at least one item")]
    Empty,
    #[error("training batch: {what} is {found}, but the model needs {expected}")]
    Mismatch { what: &'static str, found: usize, expected: usize },
    #[error("training batch: `{field}` has {len} values, expected {expected}")]
    Length { field: &'static str, len: usize, expected: usize },
    #[error("training batch: `{field}` holds NaN or infinite values")]
    NotFinite { field: &'static str },
}

impl Batch {
    /// Checks every length against B, J, D, D_rel and that all values are finite.
    pub fn check(&self) -> Result<(), BatchError> {
        if self.batch == 0 {
            return Err(BatchError::Empty);
        }
        let (b, j) = (self.batch, self.joints);
        let fields: [(&'static str, &[f32], usize); 7] = [
            ("person_volumes", &self.person_volumes, b * j * self.person_planes),
            ("person_target", &self.person_target, b),
            ("person_step_mm", &self.person_step_mm, b),
            ("relative_volumes", &self.relative_volumes, b * j * self.relative_planes),
            ("relative_target", &self.relative_target, b * j),
            ("relative_weight", &self.relative_weight, b * j),
            ("relative_step_mm", std::slice::from_ref(&self.relative_step_mm), 1),
        ];
        for (field, values, expected) in fields {
            if values.len() != expected {
                return Err(BatchError::Length { field, len: values.len(), expected });
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(BatchError::NotFinite { field });
            }
        }
        Ok(())
    }
}

/// Adam's settings (PyTorch's defaults, the release's lr), with an optional
/// cosine decay of the learning rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamSettings {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// Cosine decay of lr over this many steps, down to `lr * final_lr_ratio`
    /// (held there after); 0 keeps lr constant, as the release does.
    pub decay_steps: u64,
    pub final_lr_ratio: f64,
}

impl Default for AdamSettings {
    fn default() -> Self {
        AdamSettings {
            lr: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            decay_steps: 0,
            final_lr_ratio: 1.0,
        }
    }
}

impl AdamSettings {
    /// The learning rate of step `t` (1-based).
    pub fn lr_at(&self, t: u64) -> f64 {
        if self.decay_steps == 0 {
            return self.lr;
        }
        // Step 1 runs at the full lr, step decay_steps + 1 onward at the floor.
        let progress = (t.saturating_sub(1) as f64 / self.decay_steps as f64).min(1.0);
        let cosine = 0.5 * (1.0 + (std::f64::consts::PI * progress).cos());
        self.lr * (self.final_lr_ratio + (1.0 - self.final_lr_ratio) * cosine)
    }
}

/// Adam's moments of one parameter tensor.
#[derive(Debug, Clone, PartialEq)]
struct Moments {
    shape: Vec<usize>,
    exp_avg: Vec<f32>,
    exp_avg_sq: Vec<f32>,
}

/// One network's optimiser: the step count and, by model-file tensor name
/// (without the network prefix), the moments.
#[derive(Debug, Clone, PartialEq)]
struct Adam {
    settings: AdamSettings,
    step: u64,
    moments: BTreeMap<String, Moments>,
}

/// The scalars of one Adam step, in f32 as the update runs.
#[derive(Debug, Clone, Copy)]
struct StepScalars {
    beta1: f32,
    one_minus_beta1: f32,
    beta2: f32,
    one_minus_beta2: f32,
    step_size: f32,
    bias_correction2_sqrt: f32,
    eps: f32,
}

impl Adam {
    fn new(settings: AdamSettings) -> Self {
        Adam { settings, step: 0, moments: BTreeMap::new() }
    }

    /// Advances `t` and returns that step's scalars (bias corrections in f64,
    /// as PyTorch computes them in Python floats).
    fn begin_step(&mut self) -> StepScalars {
        self.step += 1;
        let s = self.settings;
        // Steps beyond i32::MAX are out of reach; the correction is 1 there.
        let t = i32::try_from(self.step).unwrap_or(i32::MAX);
        let bias_correction1 = 1.0 - s.beta1.powi(t);
        let bias_correction2 = 1.0 - s.beta2.powi(t);
        StepScalars {
            beta1: s.beta1 as f32,
            one_minus_beta1: (1.0 - s.beta1) as f32,
            beta2: s.beta2 as f32,
            one_minus_beta2: (1.0 - s.beta2) as f32,
            step_size: (s.lr_at(self.step) / bias_correction1) as f32,
            bias_correction2_sqrt: bias_correction2.sqrt() as f32,
            eps: s.eps as f32,
        }
    }

    /// Updates `values` in place from `grad`, creating zero moments on the
    /// parameter's first step.
    fn update(
        &mut self,
        k: StepScalars,
        name: &str,
        shape: &[usize],
        values: &mut [f32],
        grad: &[f32],
    ) {
        let m = self.moments.entry(name.to_string()).or_insert_with(|| Moments {
            shape: shape.to_vec(),
            exp_avg: vec![0.0; values.len()],
            exp_avg_sq: vec![0.0; values.len()],
        });
        for (((p, g), m1), m2) in
            values.iter_mut().zip(grad).zip(&mut m.exp_avg).zip(&mut m.exp_avg_sq)
        {
            *m1 = k.beta1 * *m1 + k.one_minus_beta1 * g;
            *m2 = k.beta2 * *m2 + k.one_minus_beta2 * g * g;
            let denom = m2.sqrt() / k.bias_correction2_sqrt + k.eps;
            *p -= k.step_size * *m1 / denom;
        }
    }
}

/// The model-file name (without the network prefix) of the parameter at a
/// burn module path. Paths follow the struct fields, which are the file's
/// names except for the output convolution: a bare `Conv1d` field `output`
/// whose weight the file calls `output.conv.weight`.
fn file_name(path: &[String]) -> String {
    match path {
        [output, weight] if output == "output" && weight == "weight" => "output.conv.weight".into(),
        _ => path.join("."),
    }
}

fn to_f32_vec<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
    // Our tensors are f32 on flex; `into_data_as` converts if ever not.
    tensor.into_data_as::<f32>().try_into_vec::<f32>().expect("f32 tensor data reads back as f32")
}

/// Applies one Adam step to every parameter that has a gradient in `grads`.
struct AdamMapper<'a> {
    path: Vec<String>,
    grads: &'a Gradients,
    adam: &'a mut Adam,
    scalars: StepScalars,
}

impl ModuleMapper for AdamMapper<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let value = param.val();
        // Running statistics (and anything frozen) have no gradient.
        let Some(grad) = value.grad(self.grads) else {
            return param;
        };
        let shape = value.dims();
        let device = value.device();
        let mut values = to_f32_vec(value);
        let grad = to_f32_vec(grad);
        let name = file_name(&self.path);
        self.adam.update(self.scalars, &name, &shape, &mut values, &grad);
        // A fresh leaf that requires a gradient; `map` keeps the parameter's
        // id and training state.
        param.map(|_| Tensor::from_data(TensorData::new(values, shape), &device).require_grad())
    }
}

/// Names and shapes of a network's trainable tensors (those requiring a
/// gradient on the autodiff device), by model-file name.
#[derive(Default)]
struct TrainableNames {
    path: Vec<String>,
    found: Vec<(String, Vec<usize>)>,
}

impl ModuleVisitor for TrainableNames {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        if value.is_require_grad() {
            self.found.push((file_name(&self.path), value.dims().to_vec()));
        }
    }
}

fn trainable_names<M: Module>(net: &M) -> Vec<(String, Vec<usize>)> {
    let mut visitor = TrainableNames::default();
    net.visit(&mut visitor);
    visitor.found
}

/// Folds this thread's pending BatchNorm running-stat update into the
/// stored value. burn keeps updates per thread until someone syncs; doing it
/// at the end of every step, on the thread that made the update, means a
/// later step or export from another thread sees the same statistics.
fn settle(bn: &ConvBnRelu) {
    let _ = bn.bn.running_mean.value_sync();
    let _ = bn.bn.running_var.value_sync();
}

fn settle_posenet(net: &PoseNet) {
    settle(&net.input);
    net.res.iter().for_each(settle);
}

fn settle_jointnet(net: &JointNet) {
    settle(&net.input);
    net.res.iter().flat_map(|b| &b.block).for_each(settle);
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

/// Trains a [`BurnModel`]'s two networks; see the module doc.
pub struct Trainer {
    config: SweepConfig,
    joint_set: Skeleton,
    training_command: String,
    posenet: PoseNet,
    jointnet: JointNet,
    posenet_adam: Adam,
    jointnet_adam: Adam,
    steps_done: u64,
}

impl Trainer {
    /// Starts training `model` (fresh or loaded) with fresh optimisers.
    pub fn new(model: BurnModel) -> Self {
        Trainer::with_adam(model, AdamSettings::default())
    }

    /// [`Trainer::new`] with other Adam settings (tests use a larger lr to
    /// see learning within a few steps).
    pub fn with_adam(model: BurnModel, settings: AdamSettings) -> Self {
        // burn 0.22.1: `train()` is what moves a module onto the autodiff
        // device and enables BatchNorm's training path.
        Trainer {
            config: model.config,
            joint_set: model.joint_set,
            training_command: model.training_command,
            posenet: model.posenet.train(),
            jointnet: model.jointnet.train(),
            posenet_adam: Adam::new(settings),
            jointnet_adam: Adam::new(settings),
            steps_done: 0,
        }
    }

    /// Steps taken since the model was fresh (across checkpoints).
    pub fn steps_done(&self) -> u64 {
        self.steps_done
    }

    /// The method settings the networks are trained for.
    pub fn config(&self) -> &SweepConfig {
        &self.config
    }

    /// Sets the model's `training_command` text (saved with it).
    pub fn set_training_command(&mut self, command: impl Into<String>) {
        self.training_command = command.into();
    }

    /// The current weights as a plain (non-autodiff) [`BurnModel`] in evaluation
    /// form, BatchNorm running statistics included: ready for inference and
    /// [`BurnModel::save`]. Independent of the trainer (later steps do not
    /// change it).
    pub fn model(&self) -> BurnModel {
        BurnModel {
            config: self.config.clone(),
            joint_set: self.joint_set,
            training_command: self.training_command.clone(),
            posenet: self.posenet.valid(),
            jointnet: self.jointnet.valid(),
        }
    }

    /// Checks that `batch` fits the networks and the model's plane counts.
    fn check(&self, batch: &Batch) -> Result<(), BatchError> {
        batch.check()?;
        let needs = [
            ("J", batch.joints, self.joint_set.joint_count()),
            ("D", batch.person_planes, self.config.depth_planes),
            ("D_rel", batch.relative_planes, self.config.relative_planes),
        ];
        for (what, found, expected) in needs {
            if found != expected {
                return Err(BatchError::Mismatch { what, found, expected });
            }
        }
        Ok(())
    }

    /// One step (module doc); returns the losses before the update.
    ///
    /// # Panics
    /// If the batch does not fit ([`Trainer::try_step`] returns the reason).
    pub fn step(&mut self, batch: &Batch) -> Losses {
        match self.try_step(batch) {
            Ok(losses) => losses,
            Err(e) => panic!("{e}"),
        }
    }

    /// [`Trainer::step`], or why the batch does not fit.
    pub fn try_step(&mut self, batch: &Batch) -> Result<Losses, BatchError> {
        self.check(batch)?;
        let (b, j) = (batch.batch, batch.joints);
        let (d, d_rel) = (batch.person_planes, batch.relative_planes);
        let device = self.posenet.output.weight.val().device();
        let tensor1 = |values: &[f32]| {
            Tensor::<1>::from_data(TensorData::new(values.to_vec(), [values.len()]), &device)
        };
        let tensor3 = |values: &[f32], planes| {
            Tensor::<3>::from_data(TensorData::new(values.to_vec(), [b, j, planes]), &device)
        };

        let person_probs =
            softmax(self.posenet.forward(tensor3(&batch.person_volumes, d)), 2).reshape([b, d]);
        let person_index = soft_argmax(person_probs, self.config.person_softargmax);
        let person_error =
            (person_index - tensor1(&batch.person_target)) * tensor1(&batch.person_step_mm);
        let person_loss = weighted_smooth_l1(person_error, tensor1(&vec![1.0; b]));

        let relative_probs =
            softmax(self.jointnet.forward(tensor3(&batch.relative_volumes, d_rel)), 2)
                .reshape([b * j, d_rel]);
        let relative_index = soft_argmax(relative_probs, self.config.joint_softargmax);
        let relative_error =
            (relative_index - tensor1(&batch.relative_target)).mul_scalar(batch.relative_step_mm);
        let relative_loss = weighted_smooth_l1(relative_error, tensor1(&batch.relative_weight));

        let losses = Losses {
            person_mm: person_loss.clone().into_scalar::<f32>(),
            relative_mm: relative_loss.clone().into_scalar::<f32>(),
        };
        let grads = (person_loss + relative_loss).backward();
        settle_posenet(&self.posenet);
        settle_jointnet(&self.jointnet);

        let scalars = self.posenet_adam.begin_step();
        let mut mapper =
            AdamMapper { path: Vec::new(), grads: &grads, adam: &mut self.posenet_adam, scalars };
        self.posenet = self.posenet.clone().map(&mut mapper);
        let scalars = self.jointnet_adam.begin_step();
        let mut mapper =
            AdamMapper { path: Vec::new(), grads: &grads, adam: &mut self.jointnet_adam, scalars };
        self.jointnet = self.jointnet.clone().map(&mut mapper);
        self.steps_done += 1;
        Ok(losses)
    }

    /// Writes weights, BatchNorm statistics, both optimisers' state and the
    /// step count to one safetensors file (module doc), replacing `path`.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), ModelError> {
        let model = self.model();
        let mut tensors = model.named_tensors(path)?;
        let mut meta = model.to_model()?.metadata(path)?;
        meta.insert("format".into(), CHECKPOINT_FORMAT.into());
        meta.insert("checkpoint_version".into(), CHECKPOINT_VERSION.to_string());
        meta.insert("steps_done".into(), self.steps_done.to_string());
        let s = self.posenet_adam.settings;
        for (key, value) in [
            ("optim.lr", s.lr),
            ("optim.beta1", s.beta1),
            ("optim.beta2", s.beta2),
            ("optim.eps", s.eps),
            ("optim.decay_steps", s.decay_steps as f64),
            ("optim.final_lr_ratio", s.final_lr_ratio),
        ] {
            // f64's Display is the shortest text that parses back exactly.
            meta.insert(key.into(), value.to_string());
        }
        for (net, adam) in [("posenet", &self.posenet_adam), ("jointnet", &self.jointnet_adam)] {
            meta.insert(format!("optim.{net}.step"), adam.step.to_string());
            for (name, m) in &adam.moments {
                tensors.insert(
                    format!("{OPTIM_PREFIX}{net}.{name}.exp_avg"),
                    (m.shape.clone(), m.exp_avg.clone()),
                );
                tensors.insert(
                    format!("{OPTIM_PREFIX}{net}.{name}.exp_avg_sq"),
                    (m.shape.clone(), m.exp_avg_sq.clone()),
                );
            }
        }
        write_safetensors(path, &tensors, meta)
    }

    /// Resumes from a [`Trainer::save_checkpoint`] file: the next step is the
    /// one the saving trainer would have taken, bit for bit.
    pub fn load_checkpoint(path: &Path) -> Result<Self, ModelError> {
        let buffer = read_bytes(path)?;
        let model = BurnModel::from_model(&Model::from_buffer(
            path,
            &buffer,
            CHECKPOINT_FORMAT,
            &|name| name.starts_with(OPTIM_PREFIX),
        )?)?;
        let safetensors_err = |e: safetensors::SafeTensorError| ModelError::Safetensors {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let (_, header) = SafeTensors::read_metadata(&buffer).map_err(safetensors_err)?;
        let empty = HashMap::new();
        let meta = Meta::new(path, header.metadata().as_ref().unwrap_or(&empty));
        let version = meta.get("checkpoint_version")?;
        if version.trim().parse::<u32>().ok() != Some(CHECKPOINT_VERSION) {
            return Err(meta.bad(
                "checkpoint_version",
                version,
                format!("this code reads version {CHECKPOINT_VERSION}"),
            ));
        }
        let count = |key: &'static str| -> Result<u64, ModelError> {
            let text = meta.get(key)?;
            text.trim().parse::<u64>().map_err(|e| meta.bad(key, text, e.to_string()))
        };
        let real = |key: &'static str| -> Result<f64, ModelError> {
            let text = meta.get(key)?;
            match text.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(meta.bad(key, text, "not finite".into())),
                Err(e) => Err(meta.bad(key, text, e.to_string())),
            }
        };
        let settings = AdamSettings {
            lr: real("optim.lr")?,
            beta1: real("optim.beta1")?,
            beta2: real("optim.beta2")?,
            eps: real("optim.eps")?,
            // Checkpoints written before the schedule existed ran at constant lr.
            decay_steps: if meta.has("optim.decay_steps") {
                count("optim.decay_steps")?
            } else {
                0
            },
            final_lr_ratio: if meta.has("optim.final_lr_ratio") {
                real("optim.final_lr_ratio")?
            } else {
                1.0
            },
        };
        let steps_done = count("steps_done")?;
        let posenet_step = count("optim.posenet.step")?;
        let jointnet_step = count("optim.jointnet.step")?;

        let mut trainer = Trainer::with_adam(model, settings);
        trainer.steps_done = steps_done;
        let tensors = SafeTensors::deserialize(&buffer).map_err(safetensors_err)?;
        let mut used = BTreeSet::new();
        let mut read_adam =
            |net: &str, step: u64, names: Vec<(String, Vec<usize>)>| -> Result<Adam, ModelError> {
                let mut adam = Adam::new(settings);
                adam.step = step;
                // Before its first step an optimiser has no moments.
                if step == 0 {
                    return Ok(adam);
                }
                for (name, shape) in names {
                    let mut moment = |what: &str| {
                        let full = format!("{OPTIM_PREFIX}{net}.{name}.{what}");
                        let values = read_tensor(path, &tensors, &full, &shape);
                        used.insert(full);
                        values
                    };
                    let exp_avg = moment("exp_avg")?;
                    let exp_avg_sq = moment("exp_avg_sq")?;
                    adam.moments.insert(name, Moments { shape, exp_avg, exp_avg_sq });
                }
                Ok(adam)
            };
        trainer.posenet_adam =
            read_adam("posenet", posenet_step, trainable_names(&trainer.posenet))?;
        trainer.jointnet_adam =
            read_adam("jointnet", jointnet_step, trainable_names(&trainer.jointnet))?;
        if let Some(extra) =
            tensors.names().into_iter().find(|n| n.starts_with(OPTIM_PREFIX) && !used.contains(*n))
        {
            return Err(ModelError::UnexpectedTensor {
                path: path.to_path_buf(),
                name: extra.to_string(),
            });
        }
        Ok(trainer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_schedule_runs_from_lr_to_the_floor() {
        let s =
            AdamSettings { lr: 1e-3, decay_steps: 100, final_lr_ratio: 0.1, ..Default::default() };
        assert_eq!(s.lr_at(1), 1e-3);
        assert!((s.lr_at(51) - 0.55e-3).abs() < 1e-12);
        assert!((s.lr_at(101) - 1e-4).abs() < 1e-12);
        assert!((s.lr_at(5000) - 1e-4).abs() < 1e-12);
        let constant = AdamSettings::default();
        assert_eq!(constant.lr_at(1), constant.lr_at(10_000));
    }
    use crate::nets::{jointnet_probabilities, posenet_probabilities};

    const J: usize = 13;
    const D: usize = 16;
    const D_REL: usize = 16;
    const HIDDEN: usize = 8;

    fn tiny_config() -> SweepConfig {
        SweepConfig {
            depth_planes: D,
            relative_planes: D_REL,
            person_softargmax: SoftArgmax::FixedWindows { window: 4 },
            joint_softargmax: SoftArgmax::Plain,
            ..SweepConfig::default()
        }
    }

    fn tiny_model(seed: u64) -> BurnModel {
        BurnModel::new(seed, Skeleton::Unified13, HIDDEN, tiny_config())
    }

    /// A batch whose volumes peak at the targets: person `b` at a plane that
    /// moves with `b` and `variant`, joint `j` at its own relative plane.
    fn batch(items: usize, variant: usize) -> Batch {
        let bump = |d: usize, at: f32, width: f32| (-((d as f32 - at) / width).powi(2)).exp();
        let person_target: Vec<f32> = (0..items)
            .map(|b| 2.5 + ((3 * b + 5 * variant) % 11) as f32 + 0.3 * b as f32)
            .collect();
        let relative_target: Vec<f32> = (0..items * J)
            .map(|i| 3.0 + ((i * 7 + variant * 3) % 10) as f32 + 0.25 * (i % 3) as f32)
            .collect();
        let mut person_volumes = Vec::with_capacity(items * J * D);
        for &t in &person_target {
            for j in 0..J {
                // Joints see the person slightly differently.
                let at = t + 0.2 * (j % 3) as f32 - 0.2;
                person_volumes.extend((0..D).map(|d| bump(d, at, 1.5)));
            }
        }
        let relative_volumes = relative_target
            .iter()
            .flat_map(|&t| (0..D_REL).map(move |d| bump(d, t, 1.2)))
            .collect();
        Batch {
            batch: items,
            joints: J,
            person_planes: D,
            person_volumes,
            person_target,
            person_step_mm: (0..items).map(|b| 100.0 + 10.0 * b as f32).collect(),
            relative_planes: D_REL,
            relative_volumes,
            relative_target,
            relative_step_mm: 2000.0 / (D_REL - 1) as f32,
            relative_weight: (0..items * J).map(|i| if i % 5 == 4 { 0.0 } else { 1.0 }).collect(),
        }
    }

    /// Tensors by name: shape, values.
    type NamedTensorsForTests = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

    /// Every saved tensor of the trainer's current model, by file name.
    fn weights(trainer: &Trainer) -> NamedTensorsForTests {
        trainer.model().named_tensors(Path::new("in memory")).expect("f32 tensors export")
    }

    fn total(l: Losses) -> f32 {
        l.person_mm + l.relative_mm
    }

    #[test]
    fn loss_falls_on_a_learnable_batch() {
        // lr 1e-2 instead of the release's 1e-4, so 30 steps of a tiny
        // network show learning.
        let settings = AdamSettings { lr: 1e-2, ..AdamSettings::default() };
        let mut trainer = Trainer::with_adam(tiny_model(1), settings);
        let b = batch(6, 0);
        let first = trainer.step(&b);
        let mut last = first;
        for _ in 1..30 {
            last = trainer.step(&b);
        }
        assert_eq!(trainer.steps_done(), 30);
        assert!(first.person_mm > 50.0 && first.relative_mm > 50.0, "{first:?}");
        assert!(total(last) < 0.5 * total(first), "first {first:?}, last {last:?}");
        assert!(last.person_mm < first.person_mm && last.relative_mm < first.relative_mm);
    }

    #[test]
    fn same_seed_and_batches_give_identical_weights() {
        let run = || {
            let mut t = Trainer::new(tiny_model(3));
            let losses: Vec<Losses> = (0..3).map(|i| t.step(&batch(4, i))).collect();
            (weights(&t), losses)
        };
        let (w1, l1) = run();
        let (w2, l2) = run();
        assert_eq!(l1, l2);
        assert_eq!(w1, w2);
        // And training changed every trainable tensor.
        let fresh = weights(&Trainer::new(tiny_model(3)));
        for (name, (_, v)) in &w1 {
            if !name.contains("running") {
                assert_ne!(&fresh[name].1, v, "{name} did not move");
            }
        }
    }

    #[test]
    fn resuming_from_a_checkpoint_is_bit_identical() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("ckpt.safetensors");
        let (n, k) = (5, 2);

        let mut straight = Trainer::new(tiny_model(4));
        let straight_losses: Vec<Losses> = (0..n).map(|i| straight.step(&batch(3, i))).collect();

        let mut first = Trainer::new(tiny_model(4));
        for i in 0..k {
            first.step(&batch(3, i));
        }
        first.save_checkpoint(&path).expect("save checkpoint");
        let mut resumed = Trainer::load_checkpoint(&path).expect("load checkpoint");
        assert_eq!(resumed.steps_done(), k as u64);
        assert_eq!(resumed.posenet_adam, first.posenet_adam);
        assert_eq!(resumed.jointnet_adam, first.jointnet_adam);
        assert_eq!(weights(&resumed), weights(&first));
        let resumed_losses: Vec<Losses> = (k..n).map(|i| resumed.step(&batch(3, i))).collect();

        assert_eq!(resumed.steps_done(), n as u64);
        assert_eq!(&straight_losses[k..], &resumed_losses[..]);
        assert_eq!(weights(&resumed), weights(&straight));
        assert_eq!(resumed.posenet_adam, straight.posenet_adam);
        assert_eq!(resumed.jointnet_adam, straight.jointnet_adam);
    }

    #[test]
    fn checkpoint_holds_documented_optimiser_tensors() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("ckpt.safetensors");
        let mut trainer = Trainer::new(tiny_model(5));
        trainer.step(&batch(2, 0));
        trainer.save_checkpoint(&path).expect("save");
        let buffer = std::fs::read(&path).expect("file");
        let (_, header) = SafeTensors::read_metadata(&buffer).expect("valid");
        let meta = header.metadata().clone().unwrap_or_default();
        assert_eq!(meta["format"], CHECKPOINT_FORMAT);
        assert_eq!(meta["steps_done"], "1");
        assert_eq!(meta["optim.posenet.step"], "1");
        assert_eq!(meta["optim.lr"], "0.0001");
        let tensors = SafeTensors::deserialize(&buffer).expect("valid");
        let model_names: BTreeSet<String> = weights(&trainer).into_keys().collect();
        let mut optim = 0;
        for name in tensors.names() {
            let Some(rest) = name.strip_prefix(OPTIM_PREFIX) else {
                assert!(model_names.contains(name), "{name}");
                continue;
            };
            optim += 1;
            // `optim.{net}.{name}.{exp_avg|exp_avg_sq}` shadows a model tensor.
            let (param, _) = rest.rsplit_once('.').expect("suffix");
            assert!(model_names.contains(param), "{name}");
            assert!(!param.contains("running"), "{name}");
            let shape = tensors.tensor(param).expect("param").shape().to_vec();
            assert_eq!(tensors.tensor(name).expect("moment").shape(), shape);
        }
        // Conv weights and BN γ, β: 3 blocks·3 + 1 and 15 blocks·3 + 1, two moments each.
        assert_eq!(optim, 2 * (10 + 46));
        // A checkpoint is not a model file, nor the other way round.
        assert!(matches!(
            BurnModel::load(&path),
            Err(ModelError::BadMetadata { key: "format", .. })
        ));
        let model_path = dir.path().join("model.safetensors");
        trainer.model().save(&model_path).expect("save model");
        let err = Trainer::load_checkpoint(&model_path).err().expect("not a checkpoint");
        assert!(err.to_string().contains("model.safetensors"), "{err}");
    }

    #[test]
    fn checkpoint_missing_a_moment_is_an_error() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("ckpt.safetensors");
        let mut trainer = Trainer::new(tiny_model(6));
        trainer.step(&batch(2, 0));
        trainer.save_checkpoint(&path).expect("save");
        // Rewrite without one moment.
        let buffer = std::fs::read(&path).expect("file");
        let (_, header) = SafeTensors::read_metadata(&buffer).expect("valid");
        let meta = header.metadata().clone().unwrap_or_default();
        let tensors = SafeTensors::deserialize(&buffer).expect("valid");
        let gone = "optim.jointnet.res.1.block.6.bn.beta.exp_avg_sq";
        let mut kept = NamedTensorsForTests::new();
        for (name, view) in tensors.iter() {
            if name != gone {
                let values = view
                    .data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                kept.insert(name.to_string(), (view.shape().to_vec(), values));
            }
        }
        assert_eq!(kept.len() + 1, tensors.len());
        let edited = dir.path().join("edited.safetensors");
        write_safetensors(&edited, &kept, meta).expect("write");
        let err = Trainer::load_checkpoint(&edited).err().expect("moment is missing");
        assert!(matches!(err, ModelError::MissingTensor { ref name, .. } if name == gone), "{err}");
        assert!(err.to_string().contains("edited.safetensors"), "{err}");
    }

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

    #[test]
    fn zero_weight_joints_do_not_change_the_loss() {
        let base = batch(4, 1);
        let mut other = base.clone();
        // Move the targets of every ignored joint far away.
        for (t, w) in other.relative_target.iter_mut().zip(&base.relative_weight) {
            if *w == 0.0 {
                *t = 0.0;
            }
        }
        assert_ne!(other.relative_target, base.relative_target);
        let a = Trainer::new(tiny_model(7)).step(&base);
        let b = Trainer::new(tiny_model(7)).step(&other);
        assert_eq!(a, b);
        // Ignoring every joint gives a zero joint loss (normalised by Σw + ε).
        let mut none = base.clone();
        none.relative_weight.fill(0.0);
        let c = Trainer::new(tiny_model(7)).step(&none);
        assert_eq!(c.relative_mm, 0.0);
        assert_eq!(c.person_mm, a.person_mm);
        // Halving which joints count changes it: the weights are used.
        let mut half = base.clone();
        half.relative_weight.iter_mut().step_by(2).for_each(|w| *w = 0.0);
        let h = Trainer::new(tiny_model(7)).step(&half);
        assert_ne!(h.relative_mm, a.relative_mm);
    }

    #[test]
    fn eval_model_matches_its_saved_and_loaded_copy() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("model.safetensors");
        let mut trainer = Trainer::new(tiny_model(8));
        trainer.set_training_command("test");
        for i in 0..3 {
            trainer.step(&batch(4, i));
        }
        let model = trainer.model();
        assert!(!model.posenet.output.weight.val().device().is_autodiff());
        model.save(&path).expect("save");
        let back = BurnModel::load(&path).expect("load");
        assert_eq!(back.training_command, "test");
        let b = batch(3, 5);
        let pose = |m: &BurnModel| {
            posenet_probabilities(&m.posenet, &b.person_volumes, 3, D).expect("shape")
        };
        let joint = |m: &BurnModel| {
            jointnet_probabilities(&m.jointnet, &b.relative_volumes, 3, D_REL).expect("shape")
        };
        assert_eq!(pose(&model), pose(&back));
        assert_eq!(joint(&model), joint(&back));
        // Running statistics moved away from their initial 0 / 1.
        let w = weights(&trainer);
        assert!(w["posenet.input.bn.running_mean"].1.iter().any(|v| *v != 0.0));
        assert!(w["jointnet.res.0.block.3.bn.running_var"].1.iter().any(|v| *v != 1.0));
        // The eval model is a snapshot: more training leaves it alone.
        trainer.step(&batch(4, 9));
        assert_eq!(pose(&model), pose(&back));
    }

    #[test]
    fn adam_update_matches_a_hand_computation() {
        let settings = AdamSettings { lr: 0.1, ..AdamSettings::default() };
        let mut adam = Adam::new(settings);
        let mut p = vec![1.0f32, -2.0];
        let grads = [[0.5f32, -1.0], [0.25, 2.0]];
        for g in &grads {
            let k = adam.begin_step();
            adam.update(k, "w", &[2], &mut p, g);
        }
        // By hand, f64: t = 1: m = 0.1 g, v = 0.001 g², m̂ = g, v̂ = g²,
        // p −= 0.1·g/(|g| + 1e-8) = 0.1·sign(g).
        // t = 2: m = 0.09 g1 + 0.1 g2, v = 0.000999 g1² + 0.001 g2²,
        // p −= 0.1/(1 − 0.81) · m / (√v / √(1 − 0.998001) + 1e-8).
        for i in 0..2 {
            let (g1, g2) = (f64::from(grads[0][i]), f64::from(grads[1][i]));
            let mut want = [1.0f64, -2.0][i] - 0.1 * g1.signum();
            let m = 0.09 * g1 + 0.1 * g2;
            let v = 0.999 * 0.001 * g1 * g1 + 0.001 * g2 * g2;
            want -= 0.1 / (1.0 - 0.81) * m / (v.sqrt() / (1.0f64 - 0.998_001).sqrt() + 1e-8);
            assert!((f64::from(p[i]) - want).abs() < 1e-6, "{i}: {} vs {want}", p[i]);
        }
        assert_eq!(adam.step, 2);
    }

    #[test]
    fn batches_that_do_not_fit_are_errors() {
        let mut trainer = Trainer::new(tiny_model(9));
        let mut b = batch(2, 0);
        b.person_target.pop();
        assert!(matches!(
            trainer.try_step(&b),
            Err(BatchError::Length { field: "person_target", .. })
        ));
        let mut b = batch(2, 0);
        b.relative_weight[3] = f32::NAN;
        assert!(matches!(trainer.try_step(&b), Err(BatchError::NotFinite { .. })));
        let empty = Batch { batch: 0, ..batch(1, 0) };
        assert_eq!(trainer.try_step(&empty), Err(BatchError::Empty));
        let mut b = batch(2, 0);
        b.person_planes = 8;
        b.person_volumes.truncate(2 * J * 8);
        assert!(matches!(trainer.try_step(&b), Err(BatchError::Mismatch { what: "D", .. })));
        // None of that was a step.
        assert_eq!(trainer.steps_done(), 0);
    }
}
