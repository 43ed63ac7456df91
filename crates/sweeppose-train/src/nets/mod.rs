//! The two depth networks (PAPER-NOTES §4) as burn modules, for training.
//!
//! - [`PoseNet`]: person-level score volume `[B, J, D]` → depth logits `[B, 1, D]`;
//! - [`JointNet`]: joint-level score volume `[B, J, D_rel]` → logits `[B, J, D_rel]`;
//! - [`BurnModel`]: both, with the [`SweepConfig`] they belong to; it turns
//!   into the core's plain [`Model`] (the model file) and back, so training
//!   and the inference engine share one weight format.
//!
//! Layouts are row-major, batch first, then joints (channels), then planes
//! (length). Networks are burn 0.22 modules on the pure-Rust `Device::flex()`
//! CPU backend. The helpers below always run in evaluation mode, so BatchNorm
//! normalises with its running statistics, never the batch's.

pub mod jointnet;
mod layers;
pub mod posenet;
mod reader;

use std::path::Path;

use burn::prelude::*;
use sweeppose_core::config::SweepConfig;
use sweeppose_core::nets::model::NamedTensors;
use sweeppose_core::nets::{Model, ModelError};
use sweeppose_core::skeleton::Skeleton;

pub use jointnet::JointNet;
pub use layers::ConvBnRelu;
use layers::{ExportError, SeededInit, SourceError, TensorSource};
pub use posenet::PoseNet;

/// Both networks on burn's graph, with the settings whose score volumes they
/// read: what training changes. [`BurnModel::to_model`] gives the core's
/// [`Model`] (to save, or to run on the engine).
#[derive(Debug, Clone)]
pub struct BurnModel {
    /// The method settings the networks were trained with (D, D_rel, sigmas…).
    pub config: SweepConfig,
    pub joint_set: Skeleton,
    /// Free text saved as `training_command`.
    pub training_command: String,
    pub posenet: PoseNet,
    pub jointnet: JointNet,
}

impl BurnModel {
    /// Fresh networks on `Device::flex()` with PyTorch-default-like initial
    /// weights (see `layers::TensorRole`): the same seed always gives the same
    /// weights. For training, call burn's `Module::train()` on the networks:
    /// in burn 0.22.1 that is what puts them on the autodiff device (a bare
    /// `fork(&Device::flex().autodiff())` leaves them plain).
    ///
    /// # Panics
    /// If `hidden` is 0.
    pub fn new(seed: u64, joint_set: Skeleton, hidden: usize, config: SweepConfig) -> Self {
        assert!(hidden > 0, "hidden width must be positive");
        let mut src = SeededInit { seed };
        let (posenet, jointnet) = build_both(&mut src, joint_set.joint_count(), hidden)
            .expect("seeded initialiser supplies every tensor");
        BurnModel { config, joint_set, training_command: String::new(), posenet, jointnet }
    }

    /// The networks of a model file's weights.
    pub fn from_model(model: &Model) -> Result<Self, ModelError> {
        let mut src = FromTensors { tensors: &model.tensors };
        let (posenet, jointnet) =
            build_both(&mut src, model.joints(), model.hidden).map_err(|e| {
                let path = Path::new("<model>").to_path_buf();
                match e {
                    SourceError::Missing { name } => ModelError::MissingTensor { path, name },
                    SourceError::Shape { name, expected, found } => {
                        ModelError::TensorShape { path, name, expected, found }
                    }
                }
            })?;
        Ok(BurnModel {
            config: model.config.clone(),
            joint_set: model.joint_set,
            training_command: model.training_command.clone(),
            posenet,
            jointnet,
        })
    }

    /// The weights as the core's plain model (checked as a file would be).
    pub fn to_model(&self) -> Result<Model, ModelError> {
        let path = Path::new("<model>");
        Model::new(
            path,
            self.config.clone(),
            self.joint_set,
            self.hidden(),
            self.training_command.clone(),
            self.named_tensors(path)?,
        )
    }

    /// Reads a model file onto `Device::flex()` ([`Model::load`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        BurnModel::from_model(&Model::load(path)?)
    }

    /// Writes the model file ([`Model::save`]), replacing `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        self.to_model()?.save(path)
    }

    /// Hidden width H.
    pub fn hidden(&self) -> usize {
        self.posenet.hidden
    }

    /// Every tensor of the model file, by name. `path` is only for errors.
    pub fn named_tensors(&self, path: &Path) -> Result<NamedTensors, ModelError> {
        let export_err = |e: ExportError| ModelError::Export {
            path: path.to_path_buf(),
            name: e.name,
            reason: e.reason,
        };
        let mut tensors = NamedTensors::new();
        self.posenet.export("posenet", &mut tensors).map_err(export_err)?;
        self.jointnet.export("jointnet", &mut tensors).map_err(export_err)?;
        Ok(tensors)
    }
}

/// Builds both networks, each tensor asked of `src` by its model-file name.
fn build_both(
    src: &mut dyn TensorSource,
    joints: usize,
    hidden: usize,
) -> Result<(PoseNet, JointNet), SourceError> {
    let device = Device::flex();
    let posenet = PoseNet::build(src, "posenet", joints, hidden, &device)?;
    let jointnet = JointNet::build(src, "jointnet", joints, hidden, &device)?;
    Ok((posenet, jointnet))
}

/// A model's tensors as a source (already checked by [`Model::new`]).
struct FromTensors<'a> {
    tensors: &'a NamedTensors,
}

impl TensorSource for FromTensors<'_> {
    fn take(
        &mut self,
        name: &str,
        shape: &[usize],
        _role: layers::TensorRole,
    ) -> Result<Vec<f32>, SourceError> {
        let (found, values) = self
            .tensors
            .get(name)
            .ok_or_else(|| SourceError::Missing { name: name.to_string() })?;
        if found != shape {
            return Err(SourceError::Shape {
                name: name.to_string(),
                expected: shape.to_vec(),
                found: found.clone(),
            });
        }
        Ok(values.clone())
    }
}

/// Score volumes whose length is not the shape the caller gave.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "score volumes: {len} values, but batch {batch} × {joints} joints × {planes} planes needs {}",
    batch * joints * planes
)]
pub struct InputShapeError {
    pub len: usize,
    pub batch: usize,
    pub joints: usize,
    pub planes: usize,
}

fn check_len(
    volumes: &[f32],
    batch: usize,
    joints: usize,
    planes: usize,
) -> Result<(), InputShapeError> {
    if volumes.len() == batch * joints * planes && planes > 0 {
        Ok(())
    } else {
        Err(InputShapeError { len: volumes.len(), batch, joints, planes })
    }
}

/// Runs `forward` on `[batch, joints, planes]` values on `device` and returns
/// the softmax over the last axis, row-major.
fn probabilities_on(
    device: &Device,
    volumes: &[f32],
    shape: [usize; 3],
    forward: impl FnOnce(Tensor<3>) -> Tensor<3>,
) -> Vec<f32> {
    if shape[0] == 0 {
        return Vec::new();
    }
    let input = Tensor::<3>::from_data(TensorData::new(volumes.to_vec(), shape), device);
    let probs = burn::tensor::activation::softmax(forward(input), 2);
    // `into_data_as::<f32>` has converted already, so reading f32 back
    // cannot fail.
    probs.into_data_as::<f32>().try_into_vec::<f32>().expect("f32 tensor data reads back as f32")
}

/// PoseNet in evaluation mode on a batch of person-level score volumes
/// `[batch, J, planes]` (J = `net.joints`); returns `[batch, planes]`
/// probabilities, each row summing to 1.
pub fn posenet_probabilities(
    net: &PoseNet,
    volumes: &[f32],
    batch: usize,
    planes: usize,
) -> Result<Vec<f32>, InputShapeError> {
    check_len(volumes, batch, net.joints, planes)?;
    let device = net.output.weight.val().device();
    let shape = [batch, net.joints, planes];
    // On an autodiff device BN would use (and update) batch statistics;
    // `valid` gives a plain-device copy with training flags off.
    Ok(if device.is_autodiff() {
        let net = net.valid();
        probabilities_on(&device.inner(), volumes, shape, |x| net.forward(x))
    } else {
        probabilities_on(&device, volumes, shape, |x| net.forward(x))
    })
}

/// JointNet in evaluation mode on a batch of joint-level score volumes
/// `[batch, J, planes]`; returns `[batch, J, planes]` probabilities, each
/// joint's row summing to 1.
pub fn jointnet_probabilities(
    net: &JointNet,
    volumes: &[f32],
    batch: usize,
    planes: usize,
) -> Result<Vec<f32>, InputShapeError> {
    check_len(volumes, batch, net.joints, planes)?;
    let device = net.output.weight.val().device();
    let shape = [batch, net.joints, planes];
    Ok(if device.is_autodiff() {
        let net = net.valid();
        probabilities_on(&device.inner(), volumes, shape, |x| net.forward(x))
    } else {
        probabilities_on(&device, volumes, shape, |x| net.forward(x))
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::layers::{SeededInit, SourceError, TensorRole, TensorSource};
    use super::*;
    use sweeppose_core::config::SweepConfig;
    use sweeppose_core::nets::DEFAULT_HIDDEN;

    /// Seeded conv weights, and BN tensors away from their 1/0 defaults, so
    /// that outputs depend on every saved tensor (running stats included).
    pub(crate) struct Scrambled {
        pub seed: u64,
    }

    impl TensorSource for Scrambled {
        fn take(
            &mut self,
            name: &str,
            shape: &[usize],
            role: TensorRole,
        ) -> Result<Vec<f32>, SourceError> {
            let mut inner = SeededInit { seed: self.seed };
            // A conv-weight draw with fan_in 1 is U(-1, 1): reuse it as noise.
            let noise = inner.take(name, shape, TensorRole::ConvWeight { fan_in: 1 })?;
            Ok(match role {
                TensorRole::ConvWeight { .. } => inner.take(name, shape, role)?,
                TensorRole::Gamma => noise.iter().map(|u| 1.0 + 0.2 * u).collect(),
                TensorRole::Beta => noise.iter().map(|u| 0.1 * u).collect(),
                TensorRole::RunningMean => noise.iter().map(|u| 0.3 * u).collect(),
                TensorRole::RunningVar => noise.iter().map(|u| 1.0 + 0.5 * u).collect(),
            })
        }
    }

    pub(crate) fn scrambled_model(seed: u64) -> BurnModel {
        let mut model =
            BurnModel::new(seed, Skeleton::Coco17, DEFAULT_HIDDEN, SweepConfig::default());
        let device = Device::flex();
        let mut src = Scrambled { seed };
        model.posenet = PoseNet::build(&mut src, "posenet", 17, DEFAULT_HIDDEN, &device)
            .expect("scrambled source supplies every tensor");
        model.jointnet = JointNet::build(&mut src, "jointnet", 17, DEFAULT_HIDDEN, &device)
            .expect("scrambled source supplies every tensor");
        model
    }

    /// A fixed input in [0, 1]: smooth along planes, different per joint.
    pub(crate) fn fixed_volumes(batch: usize, joints: usize, planes: usize) -> Vec<f32> {
        (0..batch * joints * planes)
            .map(|i| {
                let (d, j, b) = (i % planes, (i / planes) % joints, i / (planes * joints));
                let peak = 10.0 + 3.0 * j as f32 + 7.0 * b as f32;
                (-((d as f32 - peak) / 6.0).powi(2)).exp()
            })
            .collect()
    }

    fn assert_rows_sum_to_one(probs: &[f32], planes: usize) {
        for (r, row) in probs.chunks(planes).enumerate() {
            let sum: f32 = row.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5, "row {r} sums to {sum}");
            assert!(row.iter().all(|p| *p >= 0.0));
        }
    }

    fn assert_pinned(values: &[f32], pinned: &[(usize, f32)]) {
        for &(i, want) in pinned {
            assert!((values[i] - want).abs() < 1e-4, "value[{i}] = {}, pinned {want}", values[i]);
        }
        let first = pinned[0].1;
        assert!(pinned.iter().any(|&(_, v)| (v - first).abs() > 1e-3));
    }

    #[test]
    fn parameter_counts_match_the_release() {
        // PAPER-NOTES §4 counts conv weights plus BN γ and β.
        let config = SweepConfig::default();
        let coco = BurnModel::new(0, Skeleton::Coco17, 128, config.clone());
        assert_eq!(coco.posenet.trainable_params(), 101_376);
        assert_eq!(coco.jointnet.trainable_params(), 696_320);
        assert_eq!(coco.posenet.trainable_params() + coco.jointnet.trainable_params(), 797_696);
        let panoptic = BurnModel::new(0, Skeleton::Unified13, 128, config);
        assert_eq!(panoptic.posenet.trainable_params(), 100_864);
        assert_eq!(panoptic.jointnet.trainable_params(), 695_296);
        // burn 0.22.1's `num_params` adds the running mean and variance of
        // each BN (3 BNs in PoseNet, 15 in JointNet, H values each).
        assert_eq!(coco.posenet.num_params(), 101_376 + 3 * 2 * 128);
        assert_eq!(coco.jointnet.num_params(), 696_320 + 15 * 2 * 128);
    }

    #[test]
    fn same_seed_same_weights_other_seed_other_weights() {
        let config = SweepConfig::default();
        let input = fixed_volumes(2, 17, 64);
        let run = |seed| {
            let m = BurnModel::new(seed, Skeleton::Coco17, 32, config.clone());
            posenet_probabilities(&m.posenet, &input, 2, 64).expect("shape is right")
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn seeded_conv_weights_follow_pytorch_default_bounds() {
        let m = BurnModel::new(3, Skeleton::Coco17, 128, SweepConfig::default());
        let w = m.jointnet.res[0].block[0]
            .conv
            .weight
            .val()
            .into_data()
            .try_into_vec::<f32>()
            .expect("f32 weights");
        let bound = 1.0 / ((128 * 3) as f32).sqrt();
        assert!(w.iter().all(|v| v.abs() <= bound));
        // A uniform draw spans most of its range and centres near zero.
        let max = w.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let mean = w.iter().sum::<f32>() / w.len() as f32;
        assert!(max > 0.99 * bound && mean.abs() < 0.01 * bound);
    }

    /// burn's logits of `forward` on `input` (`shape`), as plain values.
    pub(crate) fn logits(
        forward: impl FnOnce(Tensor<3>) -> Tensor<3>,
        input: &[f32],
        shape: [usize; 3],
    ) -> Vec<f32> {
        let x = Tensor::<3>::from_data(TensorData::new(input.to_vec(), shape), &Device::flex());
        forward(x).into_data().try_into_vec::<f32>().expect("f32 logits")
    }

    /// The helpers' probabilities are the softmax of `forward`'s logits.
    fn assert_softmax_of(probs: &[f32], logits: &[f32], planes: usize) {
        for (p, l) in probs.chunks(planes).zip(logits.chunks(planes)) {
            let max = l.iter().fold(f32::MIN, |m, v| m.max(*v));
            let z: f32 = l.iter().map(|v| (v - max).exp()).sum();
            for (pi, li) in p.iter().zip(l) {
                assert!((pi - (li - max).exp() / z).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn posenet_output_is_pinned() {
        // Pinned logits were produced once by this code (`scrambled_model(42)`,
        // input `fixed_volumes(2, 17, 64)`); they guard against silent changes
        // of layer order, padding, dilation, BN evaluation or initialisation.
        let model = scrambled_model(42);
        let input = fixed_volumes(2, 17, 64);
        let probs = posenet_probabilities(&model.posenet, &input, 2, 64).expect("shape is right");
        assert_eq!(probs.len(), 2 * 64);
        assert_rows_sum_to_one(&probs, 64);
        let logits = logits(|x| model.posenet.forward(x), &input, [2, 17, 64]);
        assert_softmax_of(&probs, &logits, 64);
        assert_pinned(&logits, &POSENET_PINNED);
        // Item 1 is item 0 shifted by 7 planes and the network is fully
        // convolutional with a receptive radius of 2 planes, so away from the
        // zero-padded ends its logits are item 0's, shifted.
        for d in 9..62 {
            assert!((logits[64 + d] - logits[d - 7]).abs() < 1e-5, "plane {d}");
        }
    }

    #[test]
    fn jointnet_output_is_pinned() {
        // Produced once by this code, as for PoseNet (`scrambled_model(42)`,
        // `fixed_volumes(2, 17, 64)`).
        let model = scrambled_model(42);
        let input = fixed_volumes(2, 17, 64);
        let probs = jointnet_probabilities(&model.jointnet, &input, 2, 64).expect("shape is right");
        assert_eq!(probs.len(), 2 * 17 * 64);
        assert_rows_sum_to_one(&probs, 64);
        let logits = logits(|x| model.jointnet.forward(x), &input, [2, 17, 64]);
        assert_softmax_of(&probs, &logits, 64);
        assert_pinned(&logits, &JOINTNET_PINNED);
    }

    /// (flat index into the logits, value).
    const POSENET_PINNED: [(usize, f32); 6] = [
        (0, -0.014_746_333),
        (10, -0.059_555_8),
        (33, 0.169_054_78),
        (63, -0.032_047_97),
        (66, 0.017_287_457),
        (127, -0.133_134_84),
    ];
    const JOINTNET_PINNED: [(usize, f32); 6] = [
        (0, 0.097_846_11),
        (75, 0.048_543_155),
        (360, 0.355_067_82),
        (1087, -0.065_601_15),
        (1100, 0.124_553_31),
        (2175, -0.115_068_61),
    ];

    #[test]
    fn batch_items_are_independent_in_eval_mode() {
        // Eval-mode BN uses running statistics, so an item's output must not
        // depend on what else is in the batch.
        let model = scrambled_model(5);
        let two = fixed_volumes(2, 17, 64);
        let both = jointnet_probabilities(&model.jointnet, &two, 2, 64).expect("shape");
        let first = jointnet_probabilities(&model.jointnet, &two[..17 * 64], 1, 64).expect("shape");
        for (a, b) in both[..17 * 64].iter().zip(&first) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn helpers_use_running_stats_on_an_autodiff_device_too() {
        // A network forked for training must still be evaluated with its
        // running statistics, and evaluating it must not update them.
        let model = scrambled_model(6);
        let input = fixed_volumes(4, 17, 64);
        let plain = posenet_probabilities(&model.posenet, &input, 4, 64).expect("shape");
        // burn 0.22.1: `fork` to an autodiff device alone leaves a module
        // plain; `train()` is what moves it onto autodiff.
        let training = model.posenet.clone().train();
        assert!(training.output.weight.val().device().is_autodiff());
        let first = posenet_probabilities(&training, &input, 4, 64).expect("shape");
        let again = posenet_probabilities(&training, &input, 4, 64).expect("shape");
        for ((a, b), c) in plain.iter().zip(&first).zip(&again) {
            assert!((a - b).abs() < 1e-6 && (b - c).abs() < 1e-6);
        }
    }

    #[test]
    fn wrong_input_length_is_an_error() {
        let model = BurnModel::new(1, Skeleton::Coco17, 16, SweepConfig::default());
        let err = posenet_probabilities(&model.posenet, &[0.0; 100], 1, 64).unwrap_err();
        assert_eq!(err.len, 100);
        assert!(err.to_string().contains("1088"), "{err}");
        assert!(jointnet_probabilities(&model.jointnet, &[], 1, 64).is_err());
        assert_eq!(jointnet_probabilities(&model.jointnet, &[], 0, 64), Ok(Vec::new()));
    }
}

#[cfg(test)]
mod engine_agreement;
#[cfg(test)]
mod model_file;
