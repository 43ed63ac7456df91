//! One training step of PoseNet and JointNet.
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
//! 2. The differentiable soft-argmax and the smooth-L1 losses in mm of
//!    [`crate::loss`].
//! 3. One backward pass of `L_person + L_joint`, then Adam ([`crate::adam`])
//!    on each network.
//!
//! The batch type is [`crate::batch`]'s, the checkpoint format
//! [`crate::checkpoint`]'s; both are re-exported here.

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::adam::Adam;
use crate::nets::{BurnModel, ConvBnRelu, JointNet, PoseNet};
use sweeppose_core::config::SweepConfig;
use sweeppose_core::skeleton::Skeleton;

pub use crate::adam::AdamSettings;
pub use crate::batch::{Batch, BatchError};
pub use crate::checkpoint::{CHECKPOINT_FORMAT, CHECKPOINT_VERSION};
pub use crate::loss::{Losses, SMOOTH_L1_BETA_MM, soft_argmax, weighted_smooth_l1};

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

/// Trains a [`BurnModel`]'s two networks; see the module doc.
pub struct Trainer {
    config: SweepConfig,
    joint_set: Skeleton,
    training_command: String,
    pub(crate) posenet: PoseNet,
    pub(crate) jointnet: JointNet,
    pub(crate) posenet_adam: Adam,
    pub(crate) jointnet_adam: Adam,
    pub(crate) steps_done: u64,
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

        self.posenet = self.posenet_adam.apply(self.posenet.clone(), &grads);
        self.jointnet = self.jointnet_adam.apply(self.jointnet.clone(), &grads);
        self.steps_done += 1;
        Ok(losses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::{jointnet_probabilities, posenet_probabilities};
    use crate::test_fixtures::{D, D_REL, J, batch, tiny_model, weights};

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
