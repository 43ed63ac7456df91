//! Checkpoints: a [`Trainer`]'s whole state in one file, to resume from.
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

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use safetensors::SafeTensors;

use crate::adam::{Adam, AdamSettings, Moments, trainable_names};
use crate::nets::BurnModel;
use crate::step::Trainer;
use sweeppose_core::nets::model::{Meta, read_bytes, read_tensor, write_safetensors};
use sweeppose_core::nets::{Model, ModelError};

/// The checkpoint's `format` metadata value.
pub const CHECKPOINT_FORMAT: &str = "sweeppose-checkpoint";
/// The only `checkpoint_version` this code reads and writes.
pub const CHECKPOINT_VERSION: u32 = 1;
/// Name prefix of the optimiser tensors in a checkpoint.
const OPTIM_PREFIX: &str = "optim.";

/// The metadata keys of Adam's settings, with their values.
fn settings_entries(s: &AdamSettings) -> [(&'static str, f64); 6] {
    [
        ("optim.lr", s.lr),
        ("optim.beta1", s.beta1),
        ("optim.beta2", s.beta2),
        ("optim.eps", s.eps),
        ("optim.decay_steps", s.decay_steps as f64),
        ("optim.final_lr_ratio", s.final_lr_ratio),
    ]
}

/// A count (`u64`) under `key`.
fn count(meta: &Meta, key: &'static str) -> Result<u64, ModelError> {
    let text = meta.get(key)?;
    text.trim().parse::<u64>().map_err(|e| meta.bad(key, text, e.to_string()))
}

/// A finite real under `key`.
fn real(meta: &Meta, key: &'static str) -> Result<f64, ModelError> {
    let text = meta.get(key)?;
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(meta.bad(key, text, "not finite".into())),
        Err(e) => Err(meta.bad(key, text, e.to_string())),
    }
}

/// Adam's settings from the metadata.
fn read_settings(meta: &Meta) -> Result<AdamSettings, ModelError> {
    Ok(AdamSettings {
        lr: real(meta, "optim.lr")?,
        beta1: real(meta, "optim.beta1")?,
        beta2: real(meta, "optim.beta2")?,
        eps: real(meta, "optim.eps")?,
        // Checkpoints written before the schedule existed ran at constant lr.
        decay_steps: if meta.has("optim.decay_steps") {
            count(meta, "optim.decay_steps")?
        } else {
            0
        },
        final_lr_ratio: if meta.has("optim.final_lr_ratio") {
            real(meta, "optim.final_lr_ratio")?
        } else {
            1.0
        },
    })
}

/// The file's tensors, with the names of those read so far.
struct MomentReader<'a> {
    path: &'a Path,
    tensors: SafeTensors<'a>,
    used: BTreeSet<String>,
}

impl MomentReader<'_> {
    /// Network `net`'s optimiser at step `step`, with the moments of every
    /// trainable tensor in `names` (none before the first step).
    fn adam(
        &mut self,
        settings: AdamSettings,
        net: &str,
        step: u64,
        names: Vec<(String, Vec<usize>)>,
    ) -> Result<Adam, ModelError> {
        let mut adam = Adam::new(settings);
        adam.step = step;
        if step == 0 {
            return Ok(adam);
        }
        for (name, shape) in names {
            let exp_avg = self.moment(net, &name, "exp_avg", &shape)?;
            let exp_avg_sq = self.moment(net, &name, "exp_avg_sq", &shape)?;
            adam.moments.insert(name, Moments { shape, exp_avg, exp_avg_sq });
        }
        Ok(adam)
    }

    fn moment(
        &mut self,
        net: &str,
        name: &str,
        what: &str,
        shape: &[usize],
    ) -> Result<Vec<f32>, ModelError> {
        let full = format!("{OPTIM_PREFIX}{net}.{name}.{what}");
        let values = read_tensor(self.path, &self.tensors, &full, shape);
        self.used.insert(full);
        values
    }

    /// An optimiser tensor that no network asked for is an error.
    fn check_all_used(&self) -> Result<(), ModelError> {
        match self
            .tensors
            .names()
            .into_iter()
            .find(|n| n.starts_with(OPTIM_PREFIX) && !self.used.contains(*n))
        {
            Some(extra) => Err(ModelError::UnexpectedTensor {
                path: self.path.to_path_buf(),
                name: extra.to_string(),
            }),
            None => Ok(()),
        }
    }
}

impl Trainer {
    /// Writes weights, BatchNorm statistics, both optimisers' state and the
    /// step count to one safetensors file (module doc), replacing `path`.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), ModelError> {
        let model = self.model();
        let mut tensors = model.named_tensors(path)?;
        let mut meta = model.to_model()?.metadata(path)?;
        meta.insert("format".into(), CHECKPOINT_FORMAT.into());
        meta.insert("checkpoint_version".into(), CHECKPOINT_VERSION.to_string());
        meta.insert("steps_done".into(), self.steps_done.to_string());
        for (key, value) in settings_entries(&self.posenet_adam.settings) {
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
        let settings = read_settings(&meta)?;
        let steps_done = count(&meta, "steps_done")?;
        let posenet_step = count(&meta, "optim.posenet.step")?;
        let jointnet_step = count(&meta, "optim.jointnet.step")?;

        let mut trainer = Trainer::with_adam(model, settings);
        trainer.steps_done = steps_done;
        let tensors = SafeTensors::deserialize(&buffer).map_err(safetensors_err)?;
        let mut reader = MomentReader { path, tensors, used: BTreeSet::new() };
        trainer.posenet_adam =
            reader.adam(settings, "posenet", posenet_step, trainable_names(&trainer.posenet))?;
        trainer.jointnet_adam =
            reader.adam(settings, "jointnet", jointnet_step, trainable_names(&trainer.jointnet))?;
        reader.check_all_used()?;
        Ok(trainer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loss::Losses;
    use crate::test_fixtures::{NamedTensorsForTests, batch, tiny_model, weights};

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

    /// A trainer after one step with its checkpoint written in a fresh
    /// folder: the folder, the file, the trainer, the file's bytes and its
    /// metadata.
    fn one_step_checkpoint(
        seed: u64,
    ) -> (tempfile::TempDir, std::path::PathBuf, Trainer, Vec<u8>, HashMap<String, String>) {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("ckpt.safetensors");
        let mut trainer = Trainer::new(tiny_model(seed));
        trainer.step(&batch(2, 0));
        trainer.save_checkpoint(&path).expect("save");
        let buffer = std::fs::read(&path).expect("file");
        let (_, header) = SafeTensors::read_metadata(&buffer).expect("valid");
        let meta = header.metadata().clone().unwrap_or_default();
        (dir, path, trainer, buffer, meta)
    }

    #[test]
    fn checkpoint_holds_documented_optimiser_tensors() {
        let (dir, path, trainer, buffer, meta) = one_step_checkpoint(5);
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
        // Rewrite without one moment.
        let (dir, _, _, buffer, meta) = one_step_checkpoint(6);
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
}
