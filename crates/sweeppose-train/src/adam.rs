//! Adam over burn parameters, by model-file tensor name.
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

use std::collections::BTreeMap;

use burn::module::{ModuleMapper, ModuleVisitor, Param};
use burn::prelude::*;
use burn::tensor::Gradients;

use crate::loss::to_f32_vec;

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
pub(crate) struct Moments {
    pub(crate) shape: Vec<usize>,
    pub(crate) exp_avg: Vec<f32>,
    pub(crate) exp_avg_sq: Vec<f32>,
}

/// One network's optimiser: the step count and, by model-file tensor name
/// (without the network prefix), the moments.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Adam {
    pub(crate) settings: AdamSettings,
    pub(crate) step: u64,
    pub(crate) moments: BTreeMap<String, Moments>,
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
    pub(crate) fn new(settings: AdamSettings) -> Self {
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

    /// One Adam step on every parameter of `net` that has a gradient in
    /// `grads` (one step of `t`, whichever parameters take part).
    pub(crate) fn apply<M: Module>(&mut self, net: M, grads: &Gradients) -> M {
        let scalars = self.begin_step();
        net.map(&mut AdamMapper { path: Vec::new(), grads, adam: self, scalars })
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

pub(crate) fn trainable_names<M: Module>(net: &M) -> Vec<(String, Vec<usize>)> {
    let mut visitor = TrainableNames::default();
    net.visit(&mut visitor);
    visitor.found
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
    fn module_paths_map_to_model_file_names() {
        let path = |p: &[&str]| p.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(file_name(&path(&["output", "weight"])), "output.conv.weight");
        assert_eq!(file_name(&path(&["output", "bias"])), "output.bias");
        assert_eq!(
            file_name(&path(&["res", "1", "block", "6", "bn", "beta"])),
            "res.1.block.6.bn.beta"
        );
    }
}
