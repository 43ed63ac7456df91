//! The models that ship with sweeppose, built into the library so that a
//! binary or a wheel finds them wherever it is installed: `generic` (any rig;
//! the default), `shelf` and `campus` (trained for those rigs), and the fast
//! variants of some of them. docs/models.md says how each was trained.

use super::model::{Model, ModelError};
use std::path::{Path, PathBuf};

/// The shipped models: (name, safetensors bytes). A `-fast` model is its
/// namesake trained with narrower networks and fewer planes for `--fast`
/// (issue 19; docs/models.md says which).
pub const SHIPPED_MODELS: [(&str, &[u8]); 6] = [
    ("generic", include_bytes!("../../../../models/generic.safetensors")),
    ("shelf", include_bytes!("../../../../models/shelf.safetensors")),
    ("campus", include_bytes!("../../../../models/campus.safetensors")),
    ("shelf-fast", include_bytes!("../../../../models/shelf-fast.safetensors")),
    ("campus-fast", include_bytes!("../../../../models/campus-fast.safetensors")),
    ("generic-fast", include_bytes!("../../../../models/generic-fast.safetensors")),
];

/// The shipped model called `name`, read as the file
/// `models/<name>.safetensors` of the repository would be; `None` for a name
/// that is not shipped.
pub fn shipped_model(name: &str) -> Option<Result<Model, ModelError>> {
    let (name, bytes) = SHIPPED_MODELS.iter().find(|(n, _)| *n == name)?;
    let file = format!("models/{name}.safetensors");
    Some(Model::from_bytes(Path::new(&file), bytes))
}

/// The shipped fast variant of the shipped model `name` (`<name>-fast`:
/// narrower networks, 32 joint planes; docs/performance.md), if there is one.
pub fn fast_variant(name: &str) -> Option<&'static str> {
    let fast = format!("{name}-fast");
    SHIPPED_MODELS.iter().map(|(n, _)| *n).find(|n| *n == fast)
}

/// Where `--fast` finds a model's fast variant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FastVariant {
    /// A file beside the model's.
    File(PathBuf),
    /// A shipped model.
    Shipped(&'static str),
}

/// The fast variant of `model`, a model file or a shipped model's name: the
/// `<stem>-fast.safetensors` beside the file where there is one, else the
/// shipped `<stem>-fast` where the stem names a shipped model (so the
/// repository's `models/shelf.safetensors` finds `shelf-fast` too).
pub fn fast_variant_of(model: &Path) -> Option<FastVariant> {
    let stem = model.file_stem()?.to_str()?;
    let beside = model.with_file_name(format!("{stem}-fast.safetensors"));
    if model.is_file() && beside.is_file() {
        return Some(FastVariant::File(beside));
    }
    fast_variant(stem).map(FastVariant::Shipped)
}

/// The shipped models' names, for help texts and errors.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED_MODELS.iter().map(|(n, _)| *n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_model_reads_and_unknown_names_are_none() {
        for name in shipped_names() {
            let model = shipped_model(name).unwrap().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(model.joint_set, crate::skeleton::Skeleton::Coco17, "{name}");
        }
        assert!(shipped_model("nope").is_none());
        assert_eq!(fast_variant("shelf"), Some("shelf-fast"));
        assert_eq!(fast_variant("nope"), None);
        let shipped = |name: &str| fast_variant_of(Path::new(name));
        assert_eq!(shipped("campus"), Some(FastVariant::Shipped("campus-fast")));
        assert_eq!(shipped("no/such/shelf.safetensors"), Some(FastVariant::Shipped("shelf-fast")));
        assert_eq!(shipped("mine.safetensors"), None);
        let dir = tempfile::tempdir().unwrap();
        let (own, beside) =
            (dir.path().join("own.safetensors"), dir.path().join("own-fast.safetensors"));
        std::fs::write(&own, b"x").unwrap();
        assert_eq!(fast_variant_of(&own), None);
        std::fs::write(&beside, b"x").unwrap();
        assert_eq!(fast_variant_of(&own), Some(FastVariant::File(beside)));
    }
}
