//! What the fuzz targets share. The readers' entry points take paths (as
//! users call them), so each input is written to a file first: one scratch
//! folder per fuzzing process, reused for every input.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("sweeppose-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir
    })
}

/// Writes `data` to `<scratch>/<name>` (sub-folders made as needed) and
/// returns the path.
pub fn file(name: &str, data: &[u8]) -> PathBuf {
    let path = scratch().join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("scratch sub-folder");
    }
    std::fs::write(&path, data).expect("scratch file");
    path
}

/// The Shelf rig (5 cameras), for readers that map detections to a rig.
pub fn rig() -> &'static sweeppose_core::rig::Rig {
    static RIG: OnceLock<sweeppose_core::rig::Rig> = OnceLock::new();
    RIG.get_or_init(|| {
        let text = include_str!("../../tests/data/calibration_shelf.json");
        let opts = sweeppose_io::calibration::CalibrationOptions::default();
        sweeppose_io::calibration::voxelpose::parse(Path::new("shelf.json"), text, &opts)
            .expect("shipped fixture")
            .rig
    })
}
