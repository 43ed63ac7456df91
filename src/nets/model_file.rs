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

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use burn::prelude::*;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::jointnet::JointNet;
use super::layers::{ExportError, NamedTensors, SeededInit, SourceError, TensorRole, TensorSource};
use super::posenet::PoseNet;
use crate::config::SweepConfig;

/// The `format` metadata value.
pub const FORMAT_NAME: &str = "sweeppose-model";
/// The only `format_version` this code reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// The release's hidden width (its YAMLs override the code default of 1024).
pub const DEFAULT_HIDDEN: usize = 128;

/// Which joints the score volumes' channels are, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointSet {
    /// COCO-17 (Shelf, Campus).
    Coco17,
    /// The 13 joints shared by COCO-17 and Panoptic-15 (Panoptic).
    Unified13,
}

impl JointSet {
    pub fn name(self) -> &'static str {
        match self {
            JointSet::Coco17 => "coco17",
            JointSet::Unified13 => "unified13",
        }
    }

    pub fn joints(self) -> usize {
        match self {
            JointSet::Coco17 => 17,
            JointSet::Unified13 => 13,
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        [JointSet::Coco17, JointSet::Unified13].into_iter().find(|s| s.name() == name)
    }
}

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

/// Both networks, with the settings whose score volumes they read.
#[derive(Debug, Clone)]
pub struct Model {
    /// The method settings the networks were trained with (D, D_rel, sigmas…).
    pub config: SweepConfig,
    pub joint_set: JointSet,
    /// Free text saved as `training_command`.
    pub training_command: String,
    pub posenet: PoseNet,
    pub jointnet: JointNet,
}

impl Model {
    /// Fresh networks on `Device::flex()` with PyTorch-default-like initial
    /// weights (see `layers::TensorRole`): the same seed always gives the same
    /// weights. For training, call burn's `Module::train()` on the networks:
    /// in burn 0.22.1 that is what puts them on the autodiff device (a bare
    /// `fork(&Device::flex().autodiff())` leaves them plain).
    ///
    /// # Panics
    /// If `hidden` is 0.
    pub fn new(seed: u64, joint_set: JointSet, hidden: usize, config: SweepConfig) -> Self {
        assert!(hidden > 0, "hidden width must be positive");
        let device = Device::flex();
        let mut src = SeededInit { seed };
        let joints = joint_set.joints();
        // The seeded source supplies any name and shape, so building cannot fail.
        let posenet = PoseNet::build(&mut src, "posenet", joints, hidden, &device)
            .expect("seeded initialiser supplies every tensor");
        let jointnet = JointNet::build(&mut src, "jointnet", joints, hidden, &device)
            .expect("seeded initialiser supplies every tensor");
        Model { config, joint_set, training_command: String::new(), posenet, jointnet }
    }

    /// Hidden width H.
    pub fn hidden(&self) -> usize {
        self.posenet.hidden
    }

    /// Writes the model file (format above), replacing `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        write_safetensors(path, self.named_tensors(path)?, self.metadata(path)?)
    }

    /// Every tensor of the format above, by name. `path` is only for errors.
    pub(crate) fn named_tensors(&self, path: &Path) -> Result<NamedTensors, ModelError> {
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

    /// The metadata of the format above. `path` is only for errors.
    pub(crate) fn metadata(&self, path: &Path) -> Result<HashMap<String, String>, ModelError> {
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
            ("joints".into(), self.joint_set.joints().to_string()),
            ("hidden".into(), self.hidden().to_string()),
            ("depth_planes".into(), self.config.depth_planes.to_string()),
            ("relative_planes".into(), self.config.relative_planes.to_string()),
            ("sweep_config".into(), config_json),
            ("training_command".into(), self.training_command.clone()),
        ]))
    }

    /// Reads a model file onto `Device::flex()`, checking it against the
    /// format above.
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
    pub(crate) fn from_buffer(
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
        let joint_set = JointSet::from_name(set_name)
            .ok_or_else(|| meta.bad("joint_set", set_name, "unknown joint set".into()))?;
        let joints = meta.count("joints")?;
        if joints != joint_set.joints() {
            return Err(meta.bad(
                "joints",
                &joints.to_string(),
                format!("joint set {} has {} joints", joint_set.name(), joint_set.joints()),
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
        let mut src = FileSource { tensors: &tensors, used: BTreeSet::new() };
        let device = Device::flex();
        let source_err = |e: SourceError| source_error(path, e);
        let posenet =
            PoseNet::build(&mut src, "posenet", joints, hidden, &device).map_err(source_err)?;
        let jointnet =
            JointNet::build(&mut src, "jointnet", joints, hidden, &device).map_err(source_err)?;
        if let Some(unexpected) =
            tensors.names().into_iter().find(|n| !src.used.contains(*n) && !extra(n))
        {
            return Err(ModelError::UnexpectedTensor {
                path: path.to_path_buf(),
                name: unexpected.to_string(),
            });
        }
        Ok(Model { config, joint_set, training_command, posenet, jointnet })
    }

    /// [`Model::load`], then checks that the file fits score volumes made with
    /// `joint_set` and `config`'s plane counts D and D_rel.
    pub fn load_for(
        path: impl AsRef<Path>,
        joint_set: JointSet,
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
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, ModelError> {
    std::fs::read(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })
}

/// Writes `tensors` (all F32) and `metadata` as one safetensors file,
/// replacing `path`.
pub(crate) fn write_safetensors(
    path: &Path,
    tensors: NamedTensors,
    metadata: HashMap<String, String>,
) -> Result<(), ModelError> {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .into_iter()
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
            TensorView::new(Dtype::F32, shape.clone(), raw).map(|v| (name.as_str(), v))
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
pub(crate) fn read_tensor(
    path: &Path,
    tensors: &SafeTensors<'_>,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, ModelError> {
    let mut src = FileSource { tensors, used: BTreeSet::new() };
    // The role only matters to seeded sources.
    src.take(name, shape, TensorRole::Gamma).map_err(|e| source_error(path, e))
}

/// The metadata map with the file path, for error messages.
pub(crate) struct Meta<'a> {
    path: &'a Path,
    map: &'a HashMap<String, String>,
}

impl<'a> Meta<'a> {
    pub(crate) fn new(path: &'a Path, map: &'a HashMap<String, String>) -> Self {
        Meta { path, map }
    }

    pub(crate) fn get(&self, key: &'static str) -> Result<&str, ModelError> {
        self.map
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| ModelError::MissingMetadata { path: self.path.to_path_buf(), key })
    }

    pub(crate) fn has(&self, key: &str) -> bool {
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

    pub(crate) fn bad(&self, key: &'static str, value: &str, reason: String) -> ModelError {
        ModelError::BadMetadata {
            path: self.path.to_path_buf(),
            key,
            value: value.to_string(),
            reason,
        }
    }
}

/// Tensors from a parsed file; remembers which were taken so leftovers can be
/// reported.
struct FileSource<'a, 'data> {
    tensors: &'a SafeTensors<'data>,
    used: BTreeSet<String>,
}

impl TensorSource for FileSource<'_, '_> {
    fn take(
        &mut self,
        name: &str,
        shape: &[usize],
        _role: TensorRole,
    ) -> Result<Vec<f32>, SourceError> {
        let view = self
            .tensors
            .tensor(name)
            .map_err(|_| SourceError::Missing { name: name.to_string() })?;
        if view.dtype() != Dtype::F32 {
            return Err(SourceError::Dtype {
                name: name.to_string(),
                found: format!("{:?}", view.dtype()),
            });
        }
        if view.shape() != shape {
            return Err(SourceError::Shape {
                name: name.to_string(),
                expected: shape.to_vec(),
                found: view.shape().to_vec(),
            });
        }
        // safetensors has checked that the byte length matches shape × 4.
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(SourceError::NotFinite { name: name.to_string() });
        }
        self.used.insert(name.to_string());
        Ok(values)
    }
}

fn source_error(path: &Path, e: SourceError) -> ModelError {
    let path = path.to_path_buf();
    match e {
        SourceError::Missing { name } => ModelError::MissingTensor { path, name },
        SourceError::Shape { name, expected, found } => {
            ModelError::TensorShape { path, name, expected, found }
        }
        SourceError::Dtype { name, found } => ModelError::TensorDtype { path, name, found },
        SourceError::NotFinite { name } => ModelError::NotFinite { path, name },
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::nets::tests::{fixed_volumes, scrambled_model};
    use crate::nets::{jointnet_probabilities, posenet_probabilities};

    /// Raw tensors of a file: name → (dtype, shape, bytes).
    type Raw = BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)>;

    /// Reads `src`, lets `edit` change its metadata and tensors, writes `dst`.
    fn rewrite(src: &Path, dst: &Path, edit: impl FnOnce(&mut HashMap<String, String>, &mut Raw)) {
        let buffer = std::fs::read(src).expect("test file");
        let (_, header) = SafeTensors::read_metadata(&buffer).expect("valid file");
        let mut meta = header.metadata().clone().unwrap_or_default();
        let tensors = SafeTensors::deserialize(&buffer).expect("valid file");
        let mut raw: Raw = tensors
            .iter()
            .map(|(n, v)| (n.to_string(), (v.dtype(), v.shape().to_vec(), v.data().to_vec())))
            .collect();
        edit(&mut meta, &mut raw);
        let views: Vec<(String, TensorView<'_>)> = raw
            .iter()
            .map(|(n, (d, s, b))| {
                (n.clone(), TensorView::new(*d, s.clone(), b).expect("consistent view"))
            })
            .collect();
        let out = safetensors::serialize(views, Some(meta)).expect("serialisable");
        std::fs::write(dst, out).expect("temp dir is writable");
    }

    fn small_model_file(dir: &Path) -> PathBuf {
        let path = dir.join("small.safetensors");
        Model::new(11, JointSet::Coco17, 8, SweepConfig::default()).save(&path).expect("save");
        path
    }

    fn load_edited(
        edit: impl FnOnce(&mut HashMap<String, String>, &mut Raw),
    ) -> (PathBuf, ModelError, tempfile::TempDir) {
        let dir = tempfile::tempdir().expect("temp dir");
        let good = small_model_file(dir.path());
        let bad = dir.path().join("edited.safetensors");
        rewrite(&good, &bad, edit);
        let err = Model::load(&bad).expect_err("edited file must not load");
        assert!(
            err.to_string().contains(&bad.display().to_string()),
            "error names the file: {err}"
        );
        (bad, err, dir)
    }

    #[test]
    fn save_load_round_trip_gives_identical_outputs() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("model.safetensors");
        let mut model = scrambled_model(9);
        model.config.depth_range_mm = Some([500.0, 9000.0]);
        model.training_command = "sweeppose train --seed 9".into();
        model.save(&path).expect("save");
        // Saving over an existing file goes through a temporary that is gone after.
        model.save(&path).expect("save again");
        let names: Vec<_> =
            std::fs::read_dir(dir.path()).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("model.safetensors")]);
        let back = Model::load(&path).expect("load");

        assert_eq!(back.config, model.config);
        assert_eq!(back.joint_set, JointSet::Coco17);
        assert_eq!(back.hidden(), 128);
        assert_eq!(back.training_command, model.training_command);
        let input = fixed_volumes(3, 17, 64);
        // Scrambled BN statistics make this fail if running stats were lost.
        assert_eq!(
            posenet_probabilities(&back.posenet, &input, 3, 64),
            posenet_probabilities(&model.posenet, &input, 3, 64)
        );
        assert_eq!(
            jointnet_probabilities(&back.jointnet, &input, 3, 64),
            jointnet_probabilities(&model.jointnet, &input, 3, 64)
        );
        let default_stats = posenet_probabilities(
            &Model::new(9, JointSet::Coco17, 128, SweepConfig::default()).posenet,
            &input,
            3,
            64,
        );
        assert_ne!(posenet_probabilities(&back.posenet, &input, 3, 64), default_stats);
    }

    #[test]
    fn file_holds_documented_names_and_metadata() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = small_model_file(dir.path());
        let buffer = std::fs::read(&path).expect("file");
        let (_, header) = SafeTensors::read_metadata(&buffer).expect("valid");
        let meta = header.metadata().clone().unwrap_or_default();
        assert_eq!(meta["format"], "sweeppose-model");
        assert_eq!(meta["format_version"], "1");
        assert_eq!(meta["joint_set"], "coco17");
        assert_eq!(meta["joints"], "17");
        assert_eq!(meta["hidden"], "8");
        assert_eq!(meta["depth_planes"], "64");
        assert_eq!(meta["relative_planes"], "64");
        let config: SweepConfig = serde_json::from_str(&meta["sweep_config"]).expect("JSON");
        assert_eq!(config, SweepConfig::default());
        let tensors = SafeTensors::deserialize(&buffer).expect("valid");
        // PoseNet 3 blocks, JointNet 15 blocks: 5 tensors each, plus 2 outputs.
        assert_eq!(tensors.len(), 18 * 5 + 2);
        let shape = |n: &str| tensors.tensor(n).expect(n).shape().to_vec();
        assert_eq!(shape("posenet.input.conv.weight"), [8, 17, 1]);
        assert_eq!(shape("posenet.res.1.bn.running_var"), [8]);
        assert_eq!(shape("posenet.output.conv.weight"), [1, 8, 1]);
        assert_eq!(shape("jointnet.res.1.block.6.conv.weight"), [8, 8, 3]);
        assert_eq!(shape("jointnet.output.conv.weight"), [17, 8, 1]);
    }

    #[test]
    fn unreadable_files_are_errors() {
        let dir = tempfile::tempdir().expect("temp dir");
        let missing = dir.path().join("nope.safetensors");
        assert!(matches!(Model::load(&missing), Err(ModelError::Io { .. })));
        let garbage = dir.path().join("garbage.safetensors");
        std::fs::write(&garbage, b"this is not a model").expect("write");
        let err = Model::load(&garbage).expect_err("garbage");
        assert!(matches!(err, ModelError::Safetensors { .. }), "{err}");
        assert!(err.to_string().contains("garbage.safetensors"));
        let truncated = dir.path().join("truncated.safetensors");
        let good = std::fs::read(small_model_file(dir.path())).expect("file");
        std::fs::write(&truncated, &good[..good.len() - 10]).expect("write");
        let err = Model::load(&truncated).expect_err("truncated");
        assert!(matches!(err, ModelError::Safetensors { .. }), "{err}");
    }

    #[test]
    fn metadata_that_does_not_fit_is_an_error() {
        let (_, err, _d) = load_edited(|m, _| {
            m.remove("format");
        });
        assert!(matches!(err, ModelError::MissingMetadata { key: "format", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("format".into(), "onnx".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "format", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("format_version".into(), "2".into());
        });
        assert!(
            matches!(err, ModelError::UnsupportedVersion { ref found, .. } if found == "2"),
            "{err}"
        );
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("joint_set".into(), "body25".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "joint_set", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("joints".into(), "13".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "joints", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("hidden".into(), "eight".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "hidden", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("depth_planes".into(), "32".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "depth_planes", .. }), "{err}");
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("sweep_config".into(), "{\"depth_planes\": 64".into());
        });
        assert!(matches!(err, ModelError::BadMetadata { key: "sweep_config", .. }), "{err}");
    }

    #[test]
    fn tensors_that_do_not_fit_are_errors() {
        // Metadata H disagrees with the tensors: the first tensor reports it.
        let (_, err, _d) = load_edited(|m, _| {
            m.insert("hidden".into(), "16".into());
        });
        match &err {
            ModelError::TensorShape { name, expected, found, .. } => {
                assert_eq!(name, "posenet.input.conv.weight");
                assert_eq!(
                    (expected.as_slice(), found.as_slice()),
                    (&[16, 17, 1][..], &[8, 17, 1][..])
                );
            }
            other => panic!("expected TensorShape, got {other}"),
        }
        let gone = "jointnet.res.1.block.6.bn.running_var";
        let (_, err, _d) = load_edited(|_, t| {
            t.remove(gone);
        });
        assert!(matches!(err, ModelError::MissingTensor { ref name, .. } if name == gone), "{err}");
        let (_, err, _d) = load_edited(|_, t| {
            t.insert("posenet.output.conv.bias".into(), (Dtype::F32, vec![1], vec![0; 4]));
        });
        assert!(
            matches!(err, ModelError::UnexpectedTensor { ref name, .. } if name == "posenet.output.conv.bias"),
            "{err}"
        );
        let (_, err, _d) = load_edited(|_, t| {
            t.insert("posenet.input.bn.gamma".into(), (Dtype::F16, vec![8], vec![0; 16]));
        });
        assert!(matches!(err, ModelError::TensorDtype { .. }), "{err}");
        let (_, err, _d) = load_edited(|_, t| {
            if let Some((_, _, bytes)) = t.get_mut("jointnet.input.bn.beta") {
                bytes[..4].copy_from_slice(&f32::NAN.to_le_bytes());
            }
        });
        assert!(matches!(err, ModelError::NotFinite { .. }), "{err}");
    }

    #[test]
    fn load_for_checks_joints_and_planes() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = small_model_file(dir.path());
        let config = SweepConfig::default();
        assert!(Model::load_for(&path, JointSet::Coco17, &config).is_ok());
        let err = Model::load_for(&path, JointSet::Unified13, &config).expect_err("J");
        assert!(matches!(err, ModelError::Mismatch { what: "joint set", .. }), "{err}");
        let fewer = SweepConfig { relative_planes: 32, ..config };
        let err = Model::load_for(&path, JointSet::Coco17, &fewer).expect_err("D_rel");
        assert!(matches!(err, ModelError::Mismatch { .. }), "{err}");
        assert!(err.to_string().contains("32"), "{err}");
    }
}
