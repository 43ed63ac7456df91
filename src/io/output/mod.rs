//! Writers of 3D poses. One file per format, all behind [`PoseWriter`].

pub mod jsonl;

use crate::pose::Frame3d;
use crate::skeleton::Skeleton;

/// A sink for 3D pose frames, written in frame order.
pub trait PoseWriter {
    /// Writes one frame.
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()>;
    /// Finishes the output (flushes; formats with a header/footer write it).
    fn finish(&mut self) -> std::io::Result<()>;
}
