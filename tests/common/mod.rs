//! Helpers the end-to-end test files share.

use std::path::{Path, PathBuf};

/// A fixture of the repository's `tests/data/`.
#[allow(dead_code)] // not every test file that shares this module reads a fixture
pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// `../shared/data/<rel>`, or `None` (with a note) when this clone has none.
#[allow(dead_code)] // as `data`
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (shared data is not part of a clone)", p.display());
        None
    }
}
