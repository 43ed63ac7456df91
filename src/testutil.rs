//! Test helpers shared by the unit tests of every module.

use std::path::{Path, PathBuf};

/// A file under `../shared/data`, or `None` (with a note) where it is absent:
/// a user's clone has no shared data, and its tests skip instead of failing.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found (../shared/data is absent)", p.display());
        None
    }
}

/// A file of the crate's own fixtures under `tests/data`.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}
