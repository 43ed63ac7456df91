//! sweeppose JSON Lines output.
//!
//! Wire format: one line per frame, in frame order; world frame of the
//! calibration, millimetres:
//!
//! ```text
//! {"frame": 300, "skeleton": "coco17", "pose2sim_model": "COCO_17", "poses": [{"keypoints": [[x, y, z, c], ...], "score": s, "track_id": null}]}
//! ```
//!
//! `pose2sim_model` is the joint set's name in Pose2Sim (`pose_model` of its
//! `Config.toml`, the skeleton of its `skeletons.py` whose marker names
//! OpenSim's `Markers_*.xml` use), absent for a set Pose2Sim has none of.
//! `keypoints` has one entry per joint of `skeleton` (in its order), `c` in
//! [0, 1] with 0 for a joint that could not be placed. `track_id` is an
//! integer when tracking is on, else `null`. Every line is flushed when the
//! writer wraps a line-buffered sink (streaming uses this). A `stream` line
//! whose frame was not run whole says what it left out after `poses`:
//! `"dropped": {"fast_model": true, "poses": {"<camera>": n}, "planned_ms": m}`.

use super::PoseWriter;
use serde::Serialize;
use std::io::Write;
use sweeppose_core::pose::Frame3d;
use sweeppose_core::skeleton::Skeleton;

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
    #[serde(skip_serializing_if = "Option::is_none")]
    pose2sim_model: Option<&'static str>,
    poses: Vec<LinePose>,
    /// One note beside the poses (a stream's `dropped`), under its key.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    note: Option<serde_json::Map<String, serde_json::Value>>,
}

/// Non-finite numbers cannot be written as JSON; the pipeline never makes
/// them, and this keeps a bug from producing an unreadable file.
fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

/// One frame as its JSON line (without the newline).
pub fn frame_to_line(frame: &Frame3d, skeleton: Skeleton) -> String {
    noted_line(frame, skeleton, None)
}

/// [`frame_to_line`] with one more key after `poses` (a stream's `dropped`).
pub fn noted_line(
    frame: &Frame3d,
    skeleton: Skeleton,
    note: Option<(&str, &serde_json::Value)>,
) -> String {
    let line = Line {
        note: note.map(|(k, v)| std::iter::once((k.to_string(), v.clone())).collect()),
        frame: frame.number,
        skeleton: skeleton.name(),
        pose2sim_model: skeleton.pose2sim().map(|m| m.name),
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
        JsonlWriter { out, flush_each_line: false }
    }

    /// Flush after every line (for streaming to a pipe).
    pub fn flushing(out: W) -> Self {
        JsonlWriter { out, flush_each_line: true }
    }
}

impl<W: Write> PoseWriter for JsonlWriter<W> {
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()> {
        self.write_frame_noted(frame, skeleton, None)
    }

    fn write_frame_noted(
        &mut self,
        frame: &Frame3d,
        skeleton: Skeleton,
        note: Option<(&str, &serde_json::Value)>,
    ) -> std::io::Result<()> {
        // One write of the whole line: a buffered writer then only ever
        // flushes at line ends, so a crash leaves whole lines (a valid prefix).
        let mut line = noted_line(frame, skeleton, note);
        line.push('\n');
        self.out.write_all(line.as_bytes())?;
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
    use sweeppose_core::pose::{Keypoint3d, Pose3d};

    #[test]
    fn line_matches_the_documented_format() {
        let frame = Frame3d {
            number: 300,
            poses: vec![Pose3d {
                keypoints: vec![Keypoint3d { x: 1.0, y: 2.5, z: -3.0, confidence: 0.5 }],
                score: 0.75,
                track_id: None,
            }],
        };
        let line = frame_to_line(&frame, Skeleton::Coco17);
        assert_eq!(
            line,
            r#"{"frame":300,"skeleton":"coco17","pose2sim_model":"COCO_17","poses":[{"keypoints":[[1.0,2.5,-3.0,0.5]],"score":0.75,"track_id":null}]}"#
        );
        let mut buf = Vec::new();
        let mut w = JsonlWriter::new(&mut buf);
        w.write_frame(&frame, Skeleton::Coco17).unwrap();
        w.finish().unwrap();
        assert_eq!(String::from_utf8(buf).unwrap(), format!("{line}\n"));
        let line = frame_to_line(&frame, Skeleton::Body25B);
        assert!(line.contains(r#""skeleton":"body25b","pose2sim_model":"BODY_25B""#), "{line}");
        let line = frame_to_line(&frame, Skeleton::Panoptic15);
        assert!(!line.contains("pose2sim_model"), "{line}");
    }
}

#[derive(serde::Deserialize)]
struct ReadLine {
    frame: u64,
    #[serde(default)]
    skeleton: Option<String>,
    poses: Vec<ReadPose>,
}

#[derive(serde::Deserialize)]
struct ReadPose {
    keypoints: Vec<[f64; 4]>,
    #[serde(default)]
    score: Option<f64>,
    #[serde(default)]
    track_id: Option<u64>,
}

/// Reads a poses file written by [`JsonlWriter`] (for evaluation and
/// rendering), in COCO-17: a file in another detector joint set (`sweeppose
/// infer` writes the input's) is converted, its other joints (neck, feet,
/// ...) dropped, so that every benchmark and picture keeps the networks'
/// joint set. Blank lines are skipped.
pub fn read_poses(path: &std::path::Path) -> Result<Vec<Frame3d>, crate::ReadError> {
    let (skeleton, mut frames) = read_poses_as_written(path)?;
    if skeleton != Skeleton::Coco17 {
        for pose in frames.iter_mut().flat_map(|f| &mut f.poses) {
            pose.keypoints = skeleton
                .to_coco17(&pose.keypoints)
                .expect("read_poses_as_written checks the joint set and the joint count");
        }
    }
    Ok(frames)
}

/// Reads a poses file written by [`JsonlWriter`] as it is: its joint set (a
/// 2D detector's: coco17, coco18, body25, body25b, halpe26; coco17 where no
/// line names one; one per file) and its frames, every pose with that set's
/// joints in its order. Blank lines are skipped.
pub fn read_poses_as_written(
    path: &std::path::Path,
) -> Result<(Skeleton, Vec<Frame3d>), crate::ReadError> {
    use crate::ReadError;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};
    let text = crate::read_text(path)?;
    let mut frames = Vec::new();
    // The file's joint set, with the line that set it.
    let mut file_skeleton: Option<(Skeleton, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let place = |col: usize| format!("line {}, column {col}", i + 1);
        let parsed: ReadLine = serde_json::from_str(line)
            .map_err(|e| ReadError::format(path, place(e.column()), e.to_string()))?;
        let skeleton = match parsed.skeleton.as_deref() {
            None => Skeleton::Coco17,
            Some(name) => {
                name.parse::<Skeleton>().ok().filter(Skeleton::is_detector_set).ok_or_else(
                    || {
                        ReadError::format(
                            path,
                            place(1),
                            format!(
                                "skeleton \"{name}\"; expected a 2D detector joint set \
                             (coco17, coco18, body25, body25b, halpe26)"
                            ),
                        )
                    },
                )?
            }
        };
        match file_skeleton {
            Some((first, at)) if first != skeleton => {
                return Err(ReadError::format(
                    path,
                    place(1),
                    format!(
                        "skeleton {skeleton}, but line {at} is {first}; one file holds one joint set"
                    ),
                ));
            }
            Some(_) => {}
            None => file_skeleton = Some((skeleton, i + 1)),
        }
        let joints = skeleton.joint_count();
        let mut poses = Vec::with_capacity(parsed.poses.len());
        for (n, p) in parsed.poses.into_iter().enumerate() {
            if p.keypoints.len() != joints {
                return Err(ReadError::format(
                    path,
                    format!("line {}, pose {n}", i + 1),
                    format!("{} keypoints; expected {joints} ({skeleton})", p.keypoints.len()),
                ));
            }
            let keypoints = p
                .keypoints
                .iter()
                .map(|k| Keypoint3d { x: k[0], y: k[1], z: k[2], confidence: k[3] })
                .collect::<Vec<_>>();
            let score = p.score.unwrap_or(0.0);
            if keypoints.iter().any(|k| {
                !(k.x.is_finite() && k.y.is_finite() && k.z.is_finite() && k.confidence.is_finite())
            }) || !score.is_finite()
            {
                return Err(ReadError::format(
                    path,
                    format!("line {}, pose {n}", i + 1),
                    "non-finite value",
                ));
            }
            poses.push(Pose3d { keypoints, score, track_id: p.track_id });
        }
        frames.push(Frame3d { number: parsed.frame, poses });
    }
    Ok((file_skeleton.map_or(Skeleton::Coco17, |(s, _)| s), frames))
}

#[cfg(test)]
mod read_tests {
    use super::*;
    use std::io::Write;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};

    #[test]
    fn written_poses_read_back() {
        let frame = Frame3d {
            number: 7,
            poses: vec![Pose3d {
                keypoints: vec![Keypoint3d { x: 1.0, y: 2.0, z: 3.0, confidence: 0.5 }; 17],
                score: 0.5,
                track_id: Some(3),
            }],
        };
        let mut f = tempfile::NamedTempFile::new().unwrap();
        writeln!(f, "{}", frame_to_line(&frame, Skeleton::Coco17)).unwrap();
        writeln!(f).unwrap();
        assert_eq!(read_poses(f.path()).unwrap(), vec![frame]);
    }

    #[test]
    fn other_joint_sets_read_as_written_or_in_coco17() {
        // BODY_25B: joint j at x = j; its neck (17) and heels are not COCO's.
        let keypoints: Vec<Keypoint3d> =
            (0..25).map(|j| Keypoint3d { x: j as f64, y: 1.0, z: 2.0, confidence: 0.5 }).collect();
        let frame =
            Frame3d { number: 4, poses: vec![Pose3d { keypoints, score: 0.7, track_id: Some(2) }] };
        let mut f = tempfile::NamedTempFile::new().unwrap();
        writeln!(f, "{}", frame_to_line(&frame, Skeleton::Body25B)).unwrap();
        let (skeleton, back) = read_poses_as_written(f.path()).unwrap();
        assert_eq!((skeleton, &back), (Skeleton::Body25B, &vec![frame.clone()]));
        let coco = read_poses(f.path()).unwrap();
        let xs: Vec<f64> = coco[0].poses[0].keypoints.iter().map(|k| k.x).collect();
        assert_eq!(xs, (0..17).map(f64::from).collect::<Vec<_>>());
        assert_eq!((coco[0].poses[0].score, coco[0].poses[0].track_id), (0.7, Some(2)));
        // One joint set per file; TUM-14 is no detector's.
        writeln!(f, "{}", frame_to_line(&Frame3d { number: 5, poses: vec![] }, Skeleton::Coco17))
            .unwrap();
        let err = read_poses(f.path()).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("one joint set"), "{err}");
        let mut g = tempfile::NamedTempFile::new().unwrap();
        writeln!(g, r#"{{"frame": 1, "skeleton": "tum14", "poses": []}}"#).unwrap();
        let err = read_poses(g.path()).unwrap_err().to_string();
        assert!(err.contains("\"tum14\"") && err.contains("detector"), "{err}");
    }

    #[test]
    fn broken_lines_name_the_line() {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        writeln!(f, r#"{{"frame": 1, "poses": []}}"#).unwrap();
        writeln!(f, r#"{{"frame": 2, "poses": [{{"keypoints": [[1,2,3,1]]}}]}}"#).unwrap();
        let err = read_poses(f.path()).unwrap_err().to_string();
        assert!(err.contains("line 2, pose 0") && err.contains("expected 17"), "{err}");
        let mut g = tempfile::NamedTempFile::new().unwrap();
        writeln!(g, r#"{{"frame": 1, "poses": [}}"#).unwrap();
        let err = read_poses(g.path()).unwrap_err().to_string();
        assert!(err.contains("line 1, column"), "{err}");
    }
}
