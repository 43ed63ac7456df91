//! Poses against a reference TRC file (one person's markers, e.g.
//! Pose2Sim's own triangulation of its demo).
//!
//! The markers that name COCO-17 joints (OpenPose/Pose2Sim or COCO names)
//! are compared. Per reference row with at least [`MIN_JOINTS`] such
//! markers, every pose of the same frame is scored by its mean distance
//! over the joints both have (a pose with fewer than [`MIN_JOINTS`] in
//! common is not scored) and the nearest pose counts; a row whose frame has
//! no scored pose counts as without a pose.

use std::collections::HashMap;

use sweeppose_core::pose::Frame3d;
use sweeppose_io::output::trc::Trc;

/// Joints a reference row and a pose need in common to be compared.
pub const MIN_JOINTS: usize = 8;

/// How the TRC's rows and axes line up with the poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrcOptions {
    /// The TRC is in Pose2Sim's Y-up axes: (X, Y, Z) = world (y, z, x).
    pub y_up: bool,
    /// The pose frame of TRC row `Frame#` is `Frame#` + this.
    pub frame_offset: i64,
}

impl Default for TrcOptions {
    /// Z up, and Pose2Sim's numbering: TRC frame 1 is pose frame 0.
    fn default() -> Self {
        TrcOptions { y_up: false, frame_offset: -1 }
    }
}

/// The result of `eval trc`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrcComparison {
    /// The reference's name (its file name).
    pub reference: String,
    /// The markers compared, in the file's order.
    pub markers: Vec<String>,
    /// Reference rows with a pose to compare.
    pub frames_compared: usize,
    /// Reference rows (with enough markers) whose frame has no pose to compare.
    pub frames_without_pose: usize,
    /// Of the nearest pose's mean joint distance per compared row, mm.
    pub median_mm: f64,
    pub mean_mm: f64,
    pub p90_mm: f64,
    /// Poses per frame of the predictions.
    pub poses_per_frame: f64,
}

/// Why a comparison cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrcError {
    #[error("only {found} markers name COCO-17 joints (need {MIN_JOINTS})")]
    TooFewMarkers { found: usize },
    #[error("no reference row has a pose to compare")]
    NothingCompared,
}

/// Compares `predictions` with `reference` (named `name` in the result).
pub fn compare_trc(
    name: &str,
    reference: &Trc,
    predictions: &[Frame3d],
    options: &TrcOptions,
) -> Result<TrcComparison, TrcError> {
    let map = reference.coco17_columns();
    if map.len() < MIN_JOINTS {
        return Err(TrcError::TooFewMarkers { found: map.len() });
    }
    let by_number: HashMap<u64, &Frame3d> = predictions.iter().map(|f| (f.number, f)).collect();
    let (mut errors, mut unmatched) = (Vec::new(), 0usize);
    for (frame_no, points) in &reference.rows {
        let Some(number) = u64::try_from(*frame_no as i64 + options.frame_offset).ok() else {
            continue;
        };
        let truth: Vec<(usize, [f64; 3])> = map
            .iter()
            .filter_map(|&(m, c)| {
                points
                    .get(m)
                    .copied()
                    .flatten()
                    .map(|p| (c, if options.y_up { [p[2], p[0], p[1]] } else { p }))
            })
            .collect();
        if truth.len() < MIN_JOINTS {
            continue;
        }
        let best = by_number
            .get(&number)
            .into_iter()
            .flat_map(|f| &f.poses)
            .filter_map(|p| {
                let e: Vec<f64> = truth
                    .iter()
                    .filter_map(|(c, r)| {
                        let k = p.keypoints.get(*c).filter(|k| k.confidence > 0.0)?;
                        Some(
                            ((k.x - r[0]).powi(2) + (k.y - r[1]).powi(2) + (k.z - r[2]).powi(2))
                                .sqrt(),
                        )
                    })
                    .collect();
                (e.len() >= MIN_JOINTS).then(|| e.iter().sum::<f64>() / e.len() as f64)
            })
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.min(e))));
        match best {
            Some(e) => errors.push(e),
            None => unmatched += 1,
        }
    }
    if errors.is_empty() {
        return Err(TrcError::NothingCompared);
    }
    errors.sort_by(f64::total_cmp);
    let q = |f: f64| errors[((errors.len() - 1) as f64 * f).round() as usize];
    let poses: usize = predictions.iter().map(|f| f.poses.len()).sum();
    Ok(TrcComparison {
        reference: name.to_string(),
        markers: map.iter().map(|&(m, _)| reference.markers[m].clone()).collect(),
        frames_compared: errors.len(),
        frames_without_pose: unmatched,
        median_mm: q(0.5),
        mean_mm: errors.iter().sum::<f64>() / errors.len() as f64,
        p90_mm: q(0.9),
        poses_per_frame: poses as f64 / predictions.len().max(1) as f64,
    })
}

impl crate::report::Report for TrcComparison {
    fn to_markdown(&self) -> String {
        format!(
            "| reference | frames compared | frames without a pose | median (mm) | mean (mm) | p90 (mm) | poses per frame |\n|---|---:|---:|---:|---:|---:|---:|\n| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.2} |\n",
            self.reference,
            self.frames_compared,
            self.frames_without_pose,
            self.median_mm,
            self.mean_mm,
            self.p90_mm,
            self.poses_per_frame
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Report;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};
    use sweeppose_core::skeleton::Skeleton;

    /// The COCO-17 names as markers, one row per frame 1..=rows with every
    /// joint at (j, 0, 0) m... in mm, shifted by the row number along y.
    fn reference(rows: u64) -> Trc {
        let markers: Vec<String> =
            Skeleton::Coco17.joint_names().iter().map(|n| n.to_string()).collect();
        let rows = (1..=rows)
            .map(|r| (r, (0..17).map(|j| Some([100.0 * j as f64, r as f64, 0.0])).collect()))
            .collect();
        Trc { rate_hz: 30.0, markers, rows }
    }

    fn pose(frame: u64, dx: f64) -> Pose3d {
        Pose3d {
            keypoints: (0..17)
                .map(|j| Keypoint3d {
                    x: 100.0 * j as f64 + dx,
                    y: frame as f64 + 1.0,
                    z: 0.0,
                    confidence: 1.0,
                })
                .collect(),
            score: 1.0,
            track_id: None,
        }
    }

    #[test]
    fn the_nearest_pose_of_each_frame_counts() {
        let trc = reference(4);
        // TRC rows 1..=4 are pose frames 0..=3; frame 3 has no pose.
        let pred: Vec<Frame3d> = (0..3)
            .map(|n| Frame3d { number: n, poses: vec![pose(n, 500.0), pose(n, 10.0 * n as f64)] })
            .collect();
        let c = compare_trc("ref.trc", &trc, &pred, &TrcOptions::default()).expect("compared");
        assert_eq!(c.markers.len(), 17);
        assert_eq!((c.frames_compared, c.frames_without_pose), (3, 1));
        assert_eq!((c.median_mm, c.mean_mm, c.p90_mm), (10.0, 10.0, 20.0));
        assert_eq!(c.poses_per_frame, 2.0);
        let md = c.to_markdown();
        assert_eq!(md.lines().last(), Some("| ref.trc | 3 | 1 | 10.0 | 10.0 | 20.0 | 2.00 |"));
    }

    #[test]
    fn y_up_axes_and_frame_offsets_line_up() {
        let mut trc = reference(2);
        for (_, points) in &mut trc.rows {
            for p in points.iter_mut().flatten() {
                *p = [p[1], p[2], p[0]]; // world (x, y, z) -> TRC (y, z, x)
            }
        }
        let pred = vec![Frame3d { number: 5, poses: vec![pose(0, 0.0)] }];
        let options = TrcOptions { y_up: true, frame_offset: 4 };
        let c = compare_trc("r", &trc, &pred, &options).expect("compared");
        assert_eq!((c.frames_compared, c.frames_without_pose, c.median_mm), (1, 1, 0.0));
        assert_eq!(
            compare_trc("r", &trc, &pred, &TrcOptions { y_up: false, ..options })
                .map(|c| c.median_mm > 100.0),
            Ok(true)
        );
    }

    #[test]
    fn too_few_markers_or_no_match_are_errors() {
        let mut trc = reference(2);
        trc.markers.iter_mut().skip(5).for_each(|m| *m = "Unknown".into());
        assert_eq!(
            compare_trc("r", &trc, &[], &TrcOptions::default()),
            Err(TrcError::TooFewMarkers { found: 5 })
        );
        assert_eq!(
            compare_trc("r", &reference(2), &[], &TrcOptions::default()),
            Err(TrcError::NothingCompared)
        );
    }
}
