//! The model file (`sweeppose_core::nets::model`) written from burn networks
//! and read back: round trips and every way a file can fail to fit.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use sweeppose_core::config::SweepConfig;
use sweeppose_core::nets::{Model, ModelError};
use sweeppose_core::skeleton::Skeleton;

use super::tests::{fixed_volumes, scrambled_model};
use super::{BurnModel, jointnet_probabilities, posenet_probabilities};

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
    BurnModel::new(11, Skeleton::Coco17, 8, SweepConfig::default()).save(&path).expect("save");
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
    assert!(err.to_string().contains(&bad.display().to_string()), "error names the file: {err}");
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
    let back = BurnModel::load(&path).expect("load");

    assert_eq!(back.config, model.config);
    assert_eq!(back.joint_set, Skeleton::Coco17);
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
        &BurnModel::new(9, Skeleton::Coco17, 128, SweepConfig::default()).posenet,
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
    assert!(Model::load_for(&path, Skeleton::Coco17, &config).is_ok());
    let err = Model::load_for(&path, Skeleton::Unified13, &config).expect_err("J");
    assert!(matches!(err, ModelError::Mismatch { what: "joint set", .. }), "{err}");
    let fewer = SweepConfig { relative_planes: 32, ..config };
    let err = Model::load_for(&path, Skeleton::Coco17, &fewer).expect_err("D_rel");
    assert!(matches!(err, ModelError::Mismatch { .. }), "{err}");
    assert!(err.to_string().contains("32"), "{err}");
}
