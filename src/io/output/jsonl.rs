//! sweeppose JSON Lines output.
//!
//! Wire format: one line per frame, in frame order; world frame of the
//! calibration, millimetres:
//!
//! ```text
//! {"frame": 300, "skeleton": "coco17", "poses": [{"keypoints": [[x, y, z, c], ...], "score": s, "track_id": null}]}
//! ```
//!
//! `keypoints` has one entry per joint of `skeleton` (COCO-17 order), `c` in
//! [0, 1] with 0 for a joint that could not be placed. `track_id` is an
//! integer when tracking is on, else `null`. Every line is flushed when the
//! writer wraps a line-buffered sink (streaming uses this).

use super::PoseWriter;
use crate::pose::Frame3d;
use crate::skeleton::Skeleton;
use serde::Serialize;
use std::io::Write;

#[derive(Serialize)]
struct LinePose {
    keypoints: Vec<[f64; 4]>,
    score: f64,
    track_id: Option<u64>,
}

#[derive(Serialize)]
struct Line<'a> {
    frame: u64,
    skeleton: &'a str,
    poses: Vec<LinePose>,
}

/// Non-finite numbers cannot be written as JSON; the pipeline never makes
/// them, and this keeps a bug from producing an unreadable file.
fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// One frame as its JSON line (without the newline).
pub fn frame_to_line(frame: &Frame3d, skeleton: Skeleton) -> String {
    let line = Line {
        frame: frame.number,
        skeleton: skeleton.name(),
        poses: frame
            .poses
            .iter()
            .map(|p| LinePose {
                keypoints: p
                    .keypoints
                    .iter()
                    .map(|k| [finite(k.x), finite(k.y), finite(k.z), finite(k.confidence)])
                    .collect(),
                score: finite(p.score),
                track_id: p.track_id,
            })
            .collect(),
    };
    serde_json::to_string(&line).expect("plain structs of numbers always serialise")
}

/// Writes frames as JSON Lines to any `Write`.
pub struct JsonlWriter<W: Write> {
    out: W,
    flush_each_line: bool,
}

impl<W: Write> JsonlWriter<W> {
    pub fn new(out: W) -> Self {
        JsonlWriter {
            out,
            flush_each_line: false,
        }
    }

    /// Flush after every line (for streaming to a pipe).
    pub fn flushing(out: W) -> Self {
        JsonlWriter {
            out,
            flush_each_line: true,
        }
    }
}

impl<W: Write> PoseWriter for JsonlWriter<W> {
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()> {
        writeln!(self.out, "{}", frame_to_line(frame, skeleton))?;
        if self.flush_each_line {
            self.out.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{Keypoint3d, Pose3d};

    #[test]
    fn line_matches_the_documented_format() {
        let frame = Frame3d {
            number: 300,
            poses: vec![Pose3d {
                keypoints: vec![Keypoint3d {
                    x: 1.0,
                    y: 2.5,
                    z: -3.0,
                    confidence: 0.5,
                }],
                score: 0.75,
                track_id: None,
            }],
        };
        let line = frame_to_line(&frame, Skeleton::Coco17);
        assert_eq!(
            line,
            r#"{"frame":300,"skeleton":"coco17","poses":[{"keypoints":[[1.0,2.5,-3.0,0.5]],"score":0.75,"track_id":null}]}"#
        );
        let mut buf = Vec::new();
        let mut w = JsonlWriter::new(&mut buf);
        w.write_frame(&frame, Skeleton::Coco17).unwrap();
        w.finish().unwrap();
        assert_eq!(String::from_utf8(buf).unwrap(), format!("{line}\n"));
    }
}
