//! The model file: both networks' weights and the method settings they were
//! trained with, in one safetensors file.
//!
//! # Format (version 1)
//!
//! A [safetensors](https://github.com/huggingface/safetensors) file. Every
//! tensor is `F32`, row-major, little-endian. With J joints and hidden width H:
//!
//! | name | shape |
//! |---|---|
//! | `posenet.input.conv.weight` | `[H, J, 1]` |
//! | `posenet.input.bn.{gamma,beta,running_mean,running_var}` | `[H]` |
//! | `posenet.res.{u}.conv.weight`, `u` = 0, 1 | `[H, H, 3]` |
//! | `posenet.res.{u}.bn.{gamma,beta,running_mean,running_var}` | `[H]` |
//! | `posenet.output.conv.weight` | `[1, H, 1]` |
//! | `jointnet.input.conv.weight` | `[H, J, 1]` |
//! | `jointnet.input.bn.{gamma,beta,running_mean,running_var}` | `[H]` |
//! | `jointnet.res.{u}.block.{b}.conv.weight`, `u` = 0, 1, `b` = 0..7 | `[H, H, 3]` |
//! | `jointnet.res.{u}.block.{b}.bn.{gamma,beta,running_mean,running_var}` | `[H]` |
//! | `jointnet.output.conv.weight` | `[J, H, 1]` |
//!
//! Conv weights are `[out, in, kernel]` as in PyTorch's `Conv1d.weight`;
//! `gamma`/`beta` are PyTorch's BN `weight`/`bias`. Block `b` of a JointNet
//! branch has dilation `[1, 2, 4, 8, 16, 32, 1][b]`; PoseNet blocks have 1.
//! No other tensor may be present.
//!
//! String metadata (all keys required except `training_command`):
//!
//! | key | value |
//! |---|---|
//! | `format` | `sweeppose-model` |
//! | `format_version` | `1` |
//! | `joint_set` | `coco17` (J = 17) or `unified13` (J = 13) |
//! | `joints`, `hidden` | J, H (decimal) |
//! | `depth_planes`, `relative_planes` | D, D_rel (decimal; must equal the config's) |
//! | `sweep_config` | the [`SweepConfig`] as JSON |
//! | `training_command` | free text: how the weights were made |
//!
//! Anything that does not fit — another format or version, J not matching
//! the joint set or the tensors, a missing, extra, misshapen, non-F32 or
//! non-finite tensor — is a [`ModelError`] naming the file.
//!
//! Two saves of the same model hold the same tensors and metadata, but not
//! necessarily the same bytes: safetensors writes the metadata map in hash
//! order.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::config::SweepConfig;
use crate::skeleton::Skeleton;

/// Named tensors as plain data, `name → (shape, row-major values)`.
pub type NamedTensors = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

/// The `format` metadata value.
pub const FORMAT_NAME: &str = "sweeppose-model";
/// The only `format_version` this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// The release's hidden width (its YAMLs override the code default of 1024).
pub const DEFAULT_HIDDEN: usize = 128;

/// The joint sets a model's score volumes can have as channels, in order:
/// COCO-17 (Shelf, Campus) and the 13 joints COCO-17 and Panoptic-15 share
/// (Panoptic). Joint orders are [`Skeleton`]'s, like every other.
pub const MODEL_JOINT_SETS: [Skeleton; 2] = [Skeleton::Coco17, Skeleton::Unified13];

/// A model file that cannot be read or written, or does not fit this code.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a valid safetensors file: {reason}")]
    Safetensors { path: PathBuf, reason: String },
    #[error("{path}: metadata key `{key}` is missing")]
    MissingMetadata { path: PathBuf, key: &'static str },
    #[error("{path}: metadata `{key}` = {value:?}: {reason}")]
    BadMetadata { path: PathBuf, key: &'static str, value: String, reason: String },
    #[error(
        "{path}: format version {found:?} is not supported (this code reads version {FORMAT_VERSION})"
    )]
    UnsupportedVersion { path: PathBuf, found: String },
    #[error("{path}: tensor `{name}` is missing")]
    MissingTensor { path: PathBuf, name: String },
    #[error("{path}: tensor `{name}` has shape {found:?}, expected {expected:?}")]
    TensorShape { path: PathBuf, name: String, expected: Vec<usize>, found: Vec<usize> },
    #[error("{path}: tensor `{name}` is {found}, expected F32")]
    TensorDtype { path: PathBuf, name: String, found: String },
    #[error("{path}: tensor `{name}` holds NaN or infinite values")]
    NotFinite { path: PathBuf, name: String },
    #[error("{path}: unexpected tensor `{name}` (not part of this model)")]
    UnexpectedTensor { path: PathBuf, name: String },
    #[error("{path}: {what} is {in_file} in the file, but {expected} is needed here")]
    Mismatch { path: PathBuf, what: &'static str, in_file: String, expected: String },
    #[error("{path}: tensor `{name}` could not be read back: {reason}")]
    Export { path: PathBuf, name: String, reason: String },
}

/// Both networks' weights, with the settings whose score volumes they read:
/// the model file as plain data. The inference engine ([`super::Engine`])
/// runs it; training (`sweeppose-train`) turns it into burn networks and back.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The method settings the networks were trained with (D, D_rel, sigmas…).
    pub config: SweepConfig,
    /// The joints of the score volumes' channels: one of [`MODEL_JOINT_SETS`].
    pub joint_set: Skeleton,
    /// Hidden width H.
    pub hidden: usize,
    /// Free text saved as `training_command`.
    pub training_command: String,
    /// Every tensor of the format above, checked against [`tensor_shapes`].
    pub tensors: NamedTensors,
}

impl Model {
    /// A model of `tensors` (checked against the format: names, shapes,
    /// finite values). `path` is only for errors.
    pub fn new(
        path: &Path,
        config: SweepConfig,
        joint_set: Skeleton,
        hidden: usize,
        training_command: String,
        tensors: NamedTensors,
    ) -> Result<Self, ModelError> {
        if !MODEL_JOINT_SETS.contains(&joint_set) {
            return Err(ModelError::Mismatch {
                path: path.to_path_buf(),
                what: "joint set",
                in_file: joint_set.name().into(),
                expected: "coco17 or unified13".into(),
            });
        }
        let joints = joint_set.joint_count();
        let expected = tensor_shapes(joints, hidden);
        for (name, shape) in &expected {
            let Some((found, values)) = tensors.get(name) else {
                return Err(ModelError::MissingTensor {
                    path: path.to_path_buf(),
                    name: name.clone(),
                });
            };
            if found != shape || values.len() != shape.iter().product::<usize>() {
                return Err(ModelError::TensorShape {
                    path: path.to_path_buf(),
                    name: name.clone(),
                    expected: shape.clone(),
                    found: found.clone(),
                });
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(ModelError::NotFinite { path: path.to_path_buf(), name: name.clone() });
            }
        }
        if let Some(name) = tensors.keys().find(|n| !expected.iter().any(|(e, _)| e == *n)) {
            return Err(ModelError::UnexpectedTensor {
                path: path.to_path_buf(),
                name: name.clone(),
            });
        }
        Ok(Model { config, joint_set, hidden, training_command, tensors })
    }

    /// Input channels J of both networks.
    pub fn joints(&self) -> usize {
        self.joint_set.joint_count()
    }

    /// Writes the model file (format above), replacing `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        write_safetensors(path, &self.tensors, self.metadata(path)?)
    }

    /// The metadata of the format above. `path` is only for errors.
    pub fn metadata(&self, path: &Path) -> Result<HashMap<String, String>, ModelError> {
        let config_json =
            serde_json::to_string(&self.config).map_err(|e| ModelError::BadMetadata {
                path: path.to_path_buf(),
                key: "sweep_config",
                value: String::new(),
                reason: e.to_string(),
            })?;
        Ok(HashMap::from([
            ("format".into(), FORMAT_NAME.into()),
            ("format_version".into(), FORMAT_VERSION.to_string()),
            ("joint_set".into(), self.joint_set.name().into()),
            ("joints".into(), self.joint_set.joint_count().to_string()),
            ("hidden".into(), self.hidden.to_string()),
            ("depth_planes".into(), self.config.depth_planes.to_string()),
            ("relative_planes".into(), self.config.relative_planes.to_string()),
            ("sweep_config".into(), config_json),
            ("training_command".into(), self.training_command.clone()),
        ]))
    }

    /// Reads a model file, checking it against the format above.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let buffer = read_bytes(path)?;
        Model::from_buffer(path, &buffer, FORMAT_NAME, &|_| false)
    }

    /// [`Model::load`] of a file's bytes already in memory (a model built into
    /// the binary); `name` stands for the file in errors.
    pub fn from_bytes(name: &Path, bytes: &[u8]) -> Result<Self, ModelError> {
        Model::from_buffer(name, bytes, FORMAT_NAME, &|_| false)
    }

    /// Parses a file of the format above, held in `buffer`, whose `format`
    /// metadata is `format` and which may hold further tensors whose names
    /// `extra` accepts (a training checkpoint's optimiser state). `path` is
    /// only for errors.
    pub fn from_buffer(
        path: &Path,
        buffer: &[u8],
        format: &str,
        extra: &dyn Fn(&str) -> bool,
    ) -> Result<Self, ModelError> {
        let expected_format = format;
        let safetensors_err = |e: safetensors::SafeTensorError| ModelError::Safetensors {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let (_, header) = SafeTensors::read_metadata(buffer).map_err(safetensors_err)?;
        let empty = HashMap::new();
        let meta = Meta { path, map: header.metadata().as_ref().unwrap_or(&empty) };

        let format = meta.get("format")?;
        if format != expected_format {
            return Err(meta.bad("format", format, format!("expected {expected_format:?}")));
        }
        let version = meta.get("format_version")?;
        if version.trim().parse::<u32>().ok() != Some(FORMAT_VERSION) {
            return Err(ModelError::UnsupportedVersion {
                path: path.to_path_buf(),
                found: version.to_string(),
            });
        }
        let set_name = meta.get("joint_set")?;
        let joint_set = MODEL_JOINT_SETS
            .into_iter()
            .find(|s| s.name() == set_name)
            .ok_or_else(|| meta.bad("joint_set", set_name, "unknown joint set".into()))?;
        let joints = meta.count("joints")?;
        if joints != joint_set.joint_count() {
            return Err(meta.bad(
                "joints",
                &joints.to_string(),
                format!("joint set {} has {} joints", joint_set.name(), joint_set.joint_count()),
            ));
        }
        let hidden = meta.count("hidden")?;
        let depth_planes = meta.count("depth_planes")?;
        let relative_planes = meta.count("relative_planes")?;
        let config_json = meta.get("sweep_config")?;
        let config: SweepConfig = serde_json::from_str(config_json)
            .map_err(|e| meta.bad("sweep_config", config_json, e.to_string()))?;
        if config.depth_planes != depth_planes {
            return Err(meta.bad(
                "depth_planes",
                &depth_planes.to_string(),
                format!("sweep_config says {}", config.depth_planes),
            ));
        }
        if config.relative_planes != relative_planes {
            return Err(meta.bad(
                "relative_planes",
                &relative_planes.to_string(),
                format!("sweep_config says {}", config.relative_planes),
            ));
        }
        let training_command = meta.map.get("training_command").cloned().unwrap_or_default();

        let tensors = SafeTensors::deserialize(buffer).map_err(safetensors_err)?;
        let mut named = NamedTensors::new();
        for (name, shape) in tensor_shapes(joints, hidden) {
            let values = read_tensor(path, &tensors, &name, &shape)?;
            named.insert(name, (shape, values));
        }
        if let Some(unexpected) =
            tensors.names().into_iter().find(|n| !named.contains_key(*n) && !extra(n))
        {
            return Err(ModelError::UnexpectedTensor {
                path: path.to_path_buf(),
                name: unexpected.to_string(),
            });
        }
        Model::new(path, config, joint_set, hidden, training_command, named)
    }

    /// [`Model::load`], then checks that the file fits score volumes made with
    /// `joint_set` and `config`'s plane counts D and D_rel.
    pub fn load_for(
        path: impl AsRef<Path>,
        joint_set: Skeleton,
        config: &SweepConfig,
    ) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let model = Model::load(path)?;
        let mismatch = |what, in_file: String, expected: String| ModelError::Mismatch {
            path: path.to_path_buf(),
            what,
            in_file,
            expected,
        };
        if model.joint_set != joint_set {
            return Err(mismatch(
                "joint set",
                model.joint_set.name().into(),
                joint_set.name().into(),
            ));
        }
        if model.config.depth_planes != config.depth_planes {
            return Err(mismatch(
                "depth planes D",
                model.config.depth_planes.to_string(),
                config.depth_planes.to_string(),
            ));
        }
        if model.config.relative_planes != config.relative_planes {
            return Err(mismatch(
                "relative planes D_rel",
                model.config.relative_planes.to_string(),
                config.relative_planes.to_string(),
            ));
        }
        Ok(model)
    }
}

/// Reads a whole file, the error naming it.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, ModelError> {
    std::fs::read(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })
}

/// Writes `tensors` (all F32) and `metadata` as one safetensors file,
/// replacing `path`.
pub fn write_safetensors(
    path: &Path,
    tensors: &NamedTensors,
    metadata: HashMap<String, String>,
) -> Result<(), ModelError> {
    let bytes: Vec<(&String, &Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(name, (shape, values))| {
            let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name, shape, raw)
        })
        .collect();
    let safetensors_err = |e: safetensors::SafeTensorError| ModelError::Safetensors {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let views = bytes
        .iter()
        .map(|(name, shape, raw)| {
            TensorView::new(Dtype::F32, (*shape).clone(), raw).map(|v| (name.as_str(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(safetensors_err)?;
    let buffer = safetensors::serialize(views, Some(metadata)).map_err(safetensors_err)?;
    write_atomically(path, &buffer)
        .map_err(|source| ModelError::Io { path: path.to_path_buf(), source })
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over
/// `path`: a run killed mid-write leaves the old file whole, never half of a
/// new one.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp-{}", std::process::id()));
    let tmp = std::path::PathBuf::from(tmp);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// One F32 tensor of `shape` from a parsed file, checked as the model's own
/// tensors are (dtype, shape, finite values).
pub fn read_tensor(
    path: &Path,
    tensors: &SafeTensors<'_>,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, ModelError> {
    let path_buf = || path.to_path_buf();
    let view = tensors
        .tensor(name)
        .map_err(|_| ModelError::MissingTensor { path: path_buf(), name: name.to_string() })?;
    if view.dtype() != Dtype::F32 {
        return Err(ModelError::TensorDtype {
            path: path_buf(),
            name: name.to_string(),
            found: format!("{:?}", view.dtype()),
        });
    }
    if view.shape() != shape {
        return Err(ModelError::TensorShape {
            path: path_buf(),
            name: name.to_string(),
            expected: shape.to_vec(),
            found: view.shape().to_vec(),
        });
    }
    // safetensors has checked that the byte length matches shape × 4.
    let values: Vec<f32> =
        view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    if values.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NotFinite { path: path_buf(), name: name.to_string() });
    }
    Ok(values)
}

/// Every tensor of the format above for J joints and hidden width H, with
/// its shape, in the order the table gives (PoseNet, then JointNet, each from
/// input to output): the one list the file checks follow, and the names the
/// engine's and burn's builders ask for.
pub fn tensor_shapes(joints: usize, hidden: usize) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    let block = |out: &mut Vec<(String, Vec<usize>)>, prefix: &str, c_in: usize, k: usize| {
        out.push((format!("{prefix}.conv.weight"), vec![hidden, c_in, k]));
        for what in ["gamma", "beta", "running_mean", "running_var"] {
            out.push((format!("{prefix}.bn.{what}"), vec![hidden]));
        }
    };
    block(&mut out, "posenet.input", joints, 1);
    for u in 0..2 {
        block(&mut out, &format!("posenet.res.{u}"), hidden, 3);
    }
    out.push(("posenet.output.conv.weight".into(), vec![1, hidden, 1]));
    block(&mut out, "jointnet.input", joints, 1);
    for u in 0..2 {
        for b in 0..JOINTNET_DILATIONS.len() {
            block(&mut out, &format!("jointnet.res.{u}.block.{b}"), hidden, 3);
        }
    }
    out.push(("jointnet.output.conv.weight".into(), vec![joints, hidden, 1]));
    out
}

/// Dilations of one JointNet branch, block by block (the release's).
pub const JOINTNET_DILATIONS: [usize; 7] = [1, 2, 4, 8, 16, 32, 1];

/// The metadata map with the file path, for error messages.
pub struct Meta<'a> {
    path: &'a Path,
    map: &'a HashMap<String, String>,
}

impl<'a> Meta<'a> {
    pub fn new(path: &'a Path, map: &'a HashMap<String, String>) -> Self {
        Meta { path, map }
    }

    pub fn get(&self, key: &'static str) -> Result<&str, ModelError> {
        self.map
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| ModelError::MissingMetadata { path: self.path.to_path_buf(), key })
    }

    pub fn has(&self, key: &str) -> bool {
        self.map.contains_key(key)
    }

    /// A positive decimal count.
    fn count(&self, key: &'static str) -> Result<usize, ModelError> {
        let text = self.get(key)?;
        match text.trim().parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(self.bad(key, text, "expected a positive integer".into())),
        }
    }

    pub fn bad(&self, key: &'static str, value: &str, reason: String) -> ModelError {
        ModelError::BadMetadata {
            path: self.path.to_path_buf(),
            key,
            value: value.to_string(),
            reason,
        }
    }
}
