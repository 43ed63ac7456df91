//! Helpers the end-to-end test files share.

use std::path::{Path, PathBuf};

/// `../shared/data/<rel>`, or `None` (with a note) when this clone has none.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (shared data is not part of a clone)", p.display());
        None
    }
}
