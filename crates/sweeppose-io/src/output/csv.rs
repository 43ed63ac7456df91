//! CSV output: one row per frame × pose × joint, for spreadsheets and
//! data-frame tools.
//!
//! Wire format (comma separated, `\n` line ends, a header line first):
//!
//! ```text
//! frame,pose,track_id,joint,marker,x_mm,y_mm,z_mm,confidence,score
//! 300,0,1,nose,Nose,1012.5,-220.25,1630,0.91,0.87
//! 300,0,1,left_eye,,,,,0,0.87
//! ```
//!
//! * `frame`: the frame number; `pose`: the pose's index in its frame;
//!   `track_id`: the tracker's id, empty when tracking is off or the pose's
//!   track is not confirmed yet.
//! * `joint`: the joint's name in `skeleton` (sweeppose's names: `nose`,
//!   `left_heel`, ...); `marker`: its marker name as Pose2Sim and OpenSim's
//!   `Markers_*.xml` spell it for that joint set (`Nose`, `LHeel`, ...),
//!   empty for a joint Pose2Sim writes no marker for (eyes, ears) or a set
//!   it has no skeleton of.
//! * `x_mm,y_mm,z_mm`: world frame of the calibration, mm; **empty** for a
//!   joint that could not be placed (`confidence` 0), so that no fake 0 is
//!   read as a position.
//! * `score`: the pose score, repeated on each of its rows.
//!
//! Joint names hold no comma or quote, so no field needs quoting. A frame
//! with no pose writes no row. With [`CsvWriter::flushing`] every frame is
//! flushed (streaming).

use super::PoseWriter;
use std::io::Write;
use sweeppose_core::pose::Frame3d;
use sweeppose_core::skeleton::Skeleton;

/// The header line (without the newline).
pub const HEADER: &str = "frame,pose,track_id,joint,marker,x_mm,y_mm,z_mm,confidence,score";

/// Writes frames as CSV rows to any `Write`.
pub struct CsvWriter<W: Write> {
    out: W,
    header_written: bool,
    flush_each_frame: bool,
}

impl<W: Write> CsvWriter<W> {
    pub fn new(out: W) -> Self {
        CsvWriter { out, header_written: false, flush_each_frame: false }
    }

    /// Flush after every frame (for streaming to a pipe).
    pub fn flushing(out: W) -> Self {
        CsvWriter { out, header_written: false, flush_each_frame: true }
    }

    fn header(&mut self) -> std::io::Result<()> {
        if !self.header_written {
            writeln!(self.out, "{HEADER}")?;
            self.header_written = true;
        }
        Ok(())
    }
}

/// A number as CSV text; a non-finite value (never made by the pipeline)
/// becomes an empty field rather than text no reader parses.
fn num(v: f64) -> String {
    if v.is_finite() { v.to_string() } else { String::new() }
}

impl<W: Write> PoseWriter for CsvWriter<W> {
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()> {
        self.header()?;
        let names = skeleton.joint_names();
        let model = skeleton.pose2sim();
        let marker = |j: usize| model.as_ref().and_then(|m| m.marker_of(j)).unwrap_or("");
        // A frame's rows go out in one write: a buffered writer then only
        // flushes at row ends, so a crash leaves whole rows.
        let mut rows = String::new();
        for (p, pose) in frame.poses.iter().enumerate() {
            let track = pose.track_id.map(|t| t.to_string()).unwrap_or_default();
            let score = num(pose.score);
            for (j, k) in pose.keypoints.iter().enumerate() {
                let name = names.get(j).map_or_else(|| format!("joint{j}"), |n| n.to_string());
                let (x, y, z) = if k.confidence > 0.0 {
                    (num(k.x), num(k.y), num(k.z))
                } else {
                    Default::default()
                };
                let c = num(k.confidence.max(0.0));
                rows.push_str(&format!(
                    "{},{p},{track},{name},{},{x},{y},{z},{c},{score}\n",
                    frame.number,
                    marker(j)
                ));
            }
        }
        self.out.write_all(rows.as_bytes())?;
        if self.flush_each_frame {
            self.out.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        // An empty run still gets its header, so readers see the columns.
        self.header()?;
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};

    #[test]
    fn rows_match_the_documented_format() {
        let mut keypoints =
            vec![Keypoint3d { x: 1012.5, y: -220.25, z: 1630.0, confidence: 0.91 }; 17];
        keypoints[1] = Keypoint3d::default();
        let frames = [
            Frame3d {
                number: 300,
                poses: vec![Pose3d { keypoints, score: 0.87, track_id: Some(1) }],
            },
            Frame3d { number: 301, poses: vec![] },
        ];
        let mut buf = Vec::new();
        let mut w = CsvWriter::new(&mut buf);
        for f in &frames {
            w.write_frame(f, Skeleton::Coco17).unwrap();
        }
        w.finish().unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1 + 17);
        assert_eq!(lines[0], HEADER);
        assert_eq!(lines[1], "300,0,1,nose,Nose,1012.5,-220.25,1630,0.91,0.87");
        assert_eq!(lines[2], "300,0,1,left_eye,,,,,0,0.87");
        assert_eq!(lines[17], "300,0,1,right_ankle,RAnkle,1012.5,-220.25,1630,0.91,0.87");
        assert!(lines.iter().all(|l| l.split(',').count() == 10));
    }

    #[test]
    fn untracked_poses_have_an_empty_track_id_and_empty_runs_keep_the_header() {
        let pose = Pose3d {
            keypoints: vec![Keypoint3d { x: 1.0, y: 2.0, z: 3.0, confidence: 0.5 }; 17],
            score: 0.5,
            track_id: None,
        };
        let frame = Frame3d { number: 4, poses: vec![pose.clone(), pose] };
        let mut buf = Vec::new();
        let mut w = CsvWriter::flushing(&mut buf);
        w.write_frame(&frame, Skeleton::Coco17).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(text.lines().count(), 1 + 34, "flushed without finish");
        assert_eq!(text.lines().nth(18), Some("4,1,,nose,Nose,1,2,3,0.5,0.5"));
        let mut buf = Vec::new();
        CsvWriter::new(&mut buf).finish().unwrap();
        assert_eq!(String::from_utf8(buf).unwrap(), format!("{HEADER}\n"));
    }

    #[test]
    fn markers_are_pose2sims_names_for_the_set_written() {
        let pose = Pose3d {
            keypoints: vec![Keypoint3d { x: 1.0, y: 2.0, z: 3.0, confidence: 0.5 }; 25],
            score: 0.5,
            track_id: None,
        };
        let frame = Frame3d { number: 0, poses: vec![pose] };
        let mut buf = Vec::new();
        CsvWriter::new(&mut buf).write_frame(&frame, Skeleton::Body25B).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let markers: Vec<(&str, &str)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[3], f[4])
            })
            .collect();
        assert_eq!(markers.len(), 25);
        let of = |joint: &str| markers.iter().find(|(j, _)| *j == joint).map(|(_, m)| *m);
        assert_eq!(of("neck"), Some("Neck"));
        assert_eq!(of("head"), Some("Head"));
        assert_eq!(of("left_heel"), Some("LHeel"));
        assert_eq!(of("right_small_toe"), Some("RSmallToe"));
        assert_eq!(of("left_eye"), Some(""), "Pose2Sim writes no eye marker for BODY_25B");
        // Every marker Pose2Sim writes for BODY_25B is in a row.
        let model = Skeleton::Body25B.pose2sim().unwrap();
        for (name, _) in model.markers {
            assert!(markers.iter().any(|(_, m)| m == name), "{name}");
        }
    }
}
