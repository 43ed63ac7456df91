//! Tiny models and learnable batches shared by the trainer's tests.

use std::collections::BTreeMap;
use std::path::Path;

use crate::batch::Batch;
use crate::nets::BurnModel;
use crate::step::Trainer;
use sweeppose_core::config::{SoftArgmax, SweepConfig};
use sweeppose_core::skeleton::Skeleton;

pub(crate) const J: usize = 13;
pub(crate) const D: usize = 16;
pub(crate) const D_REL: usize = 16;
pub(crate) const HIDDEN: usize = 8;

pub(crate) fn tiny_config() -> SweepConfig {
    SweepConfig {
        depth_planes: D,
        relative_planes: D_REL,
        person_softargmax: SoftArgmax::FixedWindows { window: 4 },
        joint_softargmax: SoftArgmax::Plain,
        ..SweepConfig::default()
    }
}

pub(crate) fn tiny_model(seed: u64) -> BurnModel {
    BurnModel::new(seed, Skeleton::Unified13, HIDDEN, tiny_config())
}

/// A batch whose volumes peak at the targets: person `b` at a plane that
/// moves with `b` and `variant`, joint `j` at its own relative plane.
pub(crate) fn batch(items: usize, variant: usize) -> Batch {
    let bump = |d: usize, at: f32, width: f32| (-((d as f32 - at) / width).powi(2)).exp();
    let person_target: Vec<f32> =
        (0..items).map(|b| 2.5 + ((3 * b + 5 * variant) % 11) as f32 + 0.3 * b as f32).collect();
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
    let relative_volumes =
        relative_target.iter().flat_map(|&t| (0..D_REL).map(move |d| bump(d, t, 1.2))).collect();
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
pub(crate) type NamedTensorsForTests = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

/// Every saved tensor of the trainer's current model, by file name.
pub(crate) fn weights(trainer: &Trainer) -> NamedTensorsForTests {
    trainer.model().named_tensors(Path::new("in memory")).expect("f32 tensors export")
}
