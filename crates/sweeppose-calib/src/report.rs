//! What a calibration tells its user: per camera the reprojection error in
//! pixels of the image (median and 90th percentile), the joints and frames it
//! rests on, where the scale and the world frame came from, and warnings.
//! A rig whose residuals pass the limit, or that explains too few of a
//! camera's poses, is never reported as success ([`Report::check`]).

use nalgebra::Point2;
use serde::Serialize;
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;

use crate::CalibError;
use crate::observations::Observations;
use crate::place::Person;

/// One camera's figures.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CameraReport {
    pub name: String,
    /// Median reprojection error of its joints, px.
    pub median_px: f64,
    /// 90th percentile, px.
    pub p90_px: f64,
    /// Joints within the inlier threshold / all joints its people give it.
    pub inlier_joints: usize,
    pub joints: usize,
    /// Frames in which it sees at least one of the people.
    pub frames: usize,
    /// Frame offset against the first camera: its frame `n + offset` shows
    /// the first camera's frame `n` (0 unless `--sync` solved it).
    pub time_offset_frames: i64,
    /// Its focal length as solved over the starting one (1 unless
    /// `--refine-focal`).
    pub focal_scale: f64,
    /// With `--refine-focal`: the standard deviation of that factor at the
    /// solution (how firmly the images hold the focal length).
    pub focal_sigma: Option<f64>,
    /// Its poses (with enough confident joints to be used) and those that
    /// belong to a person the rig triangulates with other cameras: a camera
    /// the rig misplaces explains few of its poses, whatever its residuals
    /// on those (which are within the threshold by construction).
    pub poses: usize,
    pub poses_explained: usize,
}

impl CameraReport {
    /// Share of its poses the rig explains (1 where it has none).
    pub fn explained_fraction(&self) -> f64 {
        if self.poses == 0 { 1.0 } else { self.poses_explained as f64 / self.poses as f64 }
    }
}

/// One camera pair's relative pose as RANSAC found it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PairReport {
    pub cameras: [String; 2],
    pub inlier_joints: usize,
    pub person_matches: usize,
    pub median_px: f64,
}

/// Wall-clock seconds of the stages of a calibration.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct StageSeconds {
    /// Every camera pair's relative pose (RANSAC).
    pub pairs: f64,
    /// Incremental placement.
    pub placement: f64,
    /// Bundle adjustment and re-association rounds.
    pub adjustment: f64,
}

/// The whole calibration's report (written as JSON by `--report`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Report {
    pub cameras: Vec<CameraReport>,
    pub pairs: Vec<PairReport>,
    /// The first camera placed (the gauge) and its partner.
    pub seed: [String; 2],
    /// Person-frames triangulated (people summed over frames).
    pub people: usize,
    pub frames: usize,
    pub scale_from: String,
    pub world_frame: String,
    pub adjustment_rounds: usize,
    /// Where the time went (wall clock, seconds).
    pub seconds: StageSeconds,
    /// The median reprojection error above which a camera fails, px.
    pub limit_px: f64,
    /// The share of its poses below which a camera fails.
    pub min_explained: f64,
    pub warnings: Vec<String>,
}

impl Report {
    /// `Err` naming the worst camera when its median error passes the limit.
    pub fn check(&self) -> Result<(), CalibError> {
        let worst = self.cameras.iter().max_by(|a, b| a.median_px.total_cmp(&b.median_px));
        match worst {
            Some(c) if c.median_px.is_nan() || c.median_px > self.limit_px => {
                Err(CalibError::Residuals {
                    camera: c.name.clone(),
                    median_px: c.median_px,
                    limit_px: self.limit_px,
                })
            }
            _ => {
                let least = self
                    .cameras
                    .iter()
                    .min_by(|a, b| a.explained_fraction().total_cmp(&b.explained_fraction()));
                match least {
                    Some(c) if c.explained_fraction() < self.min_explained => {
                        Err(CalibError::Unexplained {
                            camera: c.name.clone(),
                            explained: c.poses_explained,
                            poses: c.poses,
                            min_percent: 100.0 * self.min_explained,
                        })
                    }
                    _ => Ok(()),
                }
            }
        }
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Per camera figures of the final rig and people (world frame), measured in
/// the detections' own pixels (distortion included).
pub fn camera_reports(
    rig: &Rig,
    frames: &[Frame],
    obs: &Observations,
    people: &[Person],
    min_confidence: f64,
    inlier_px: &[f64],
) -> Vec<CameraReport> {
    rig.cameras
        .iter()
        .enumerate()
        .map(|(c, camera)| {
            let mut errors = Vec::new();
            let mut seen_frames = std::collections::HashSet::new();
            for person in people {
                let Some(m) = person.members[c] else { continue };
                let index = obs.poses[person.frame][c][m].index;
                let pose = &frames[person.frame].views[c][index];
                seen_frames.insert(person.frame);
                for (j, k) in pose.keypoints.iter().enumerate() {
                    let Some(x) = person.joints[j] else { continue };
                    if !(k.is_present() && k.confidence >= min_confidence) {
                        continue;
                    }
                    let q = camera.project(&x);
                    if q.in_front {
                        errors.push((q.pixel - Point2::new(k.x, k.y)).norm());
                    }
                }
            }
            errors.sort_by(f64::total_cmp);
            CameraReport {
                name: camera.name.clone(),
                median_px: percentile(&errors, 0.5),
                p90_px: percentile(&errors, 0.9),
                inlier_joints: errors.iter().filter(|&&e| e < inlier_px[c]).count(),
                joints: errors.len(),
                frames: seen_frames.len(),
                time_offset_frames: 0,
                focal_scale: 1.0,
                focal_sigma: None,
                poses: obs.poses.iter().map(|f| f[c].len()).sum(),
                poses_explained: people.iter().filter(|p| p.members[c].is_some()).count(),
            }
        })
        .collect()
}
