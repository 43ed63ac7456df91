//! The calibration (`sweeppose_calib`) on synthetic scenes: people moving on a
//! known rig, seen as a fitted detector sees them (noise, missed joints and
//! people, swaps, false positives), the rig solved from their detections
//! with its camera poses thrown away, and the result compared with the truth
//! (rotation error after the best common rotation, centre error after a
//! similarity alignment, the alignment's scale).
//!
//! The scale comes from human proportions by default, so its error measures
//! that model against the clips' people; the shape errors do not depend on it.

use serde::Serialize;
use std::time::Instant;
use sweeppose_calib::align::compare_rigs;
use sweeppose_calib::{CalibrateOptions, calibrate};
use sweeppose_core::pose::{Frame, Joints};
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::{SceneConfig, derive_ground_region};

use crate::demo::{scene_with, starts_in};

/// One rig and crowd to calibrate.
#[derive(Debug, Clone)]
pub struct CalibrationCase {
    /// As the table names the rig.
    pub rig_name: String,
    pub rig: Rig,
    pub persons: usize,
}

/// What one case gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationRow {
    pub rig: String,
    pub cameras: usize,
    pub persons: usize,
    pub frames: usize,
    /// Largest distance between two camera centres of the true rig, mm.
    pub rig_span_mm: f64,
    /// `None` when it failed (then `failure` says why).
    pub worst_rotation_deg: Option<f64>,
    pub worst_center_mm: Option<f64>,
    /// Alignment scale minus one, percent.
    pub scale_error_percent: Option<f64>,
    /// Largest per-camera median reprojection error, px.
    pub worst_median_px: Option<f64>,
    /// Smallest share of a camera's poses the rig explains, percent.
    pub least_explained_percent: Option<f64>,
    /// The report's check (residuals within the limit).
    pub passed: bool,
    pub seconds: f64,
    /// Of which: the pairs' RANSAC, the placement and the adjustment.
    pub pairs_seconds: Option<f64>,
    pub placement_seconds: Option<f64>,
    pub adjustment_seconds: Option<f64>,
    /// The error the calibration returned, or the check's.
    pub failure: Option<String>,
    /// Real sets: the reference's own largest per-camera median residual on
    /// the same detections (cameras held, people triangulated): how well the
    /// reference itself explains them.
    pub reference_worst_median_px: Option<f64>,
    /// With `--sync`: each camera's frame offset found (the report's).
    pub time_offsets: Option<Vec<i64>>,
    /// With focal lengths refined or started off: the largest relative
    /// error of a camera's focal length found against the truth, percent.
    pub worst_focal_error_percent: Option<f64>,
    /// With focal lengths refined: the largest standard deviation the
    /// report gives a camera's focal length, percent.
    pub worst_focal_sigma_percent: Option<f64>,
}

impl CalibrationRow {
    /// A row with nothing measured yet.
    fn new(rig_name: &str, rig: &Rig, persons: usize, frames: usize) -> Self {
        CalibrationRow {
            rig: rig_name.into(),
            cameras: rig.len(),
            persons,
            frames,
            rig_span_mm: span_mm(rig),
            worst_rotation_deg: None,
            worst_center_mm: None,
            scale_error_percent: None,
            worst_median_px: None,
            least_explained_percent: None,
            passed: false,
            seconds: 0.0,
            pairs_seconds: None,
            placement_seconds: None,
            adjustment_seconds: None,
            failure: None,
            reference_worst_median_px: None,
            time_offsets: None,
            worst_focal_error_percent: None,
            worst_focal_sigma_percent: None,
        }
    }
}

/// Every case's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationTable {
    pub cpu: String,
    pub detector: String,
    /// Real sets against their own calibration (people as the set has them).
    pub real: Vec<CalibrationRow>,
    /// Synthetic scenes against the true rig.
    pub rows: Vec<CalibrationRow>,
}

/// The true rig with its camera poses thrown away (intrinsics kept), and
/// with `focal_error` (a fraction) every camera's focal lengths scaled by
/// `1 + focal_error` and `1 - focal_error` in turn.
pub fn scrambled(rig: &Rig, focal_error: f64) -> Rig {
    let mut out = rig.clone();
    for (i, c) in out.cameras.iter_mut().enumerate() {
        c.rotation = nalgebra::Matrix3::identity();
        c.center = nalgebra::Point3::origin();
        let s = if i % 2 == 0 { 1.0 + focal_error } else { 1.0 - focal_error };
        c.fx *= s;
        c.fy *= s;
    }
    out
}

fn span_mm(rig: &Rig) -> f64 {
    let mut span: f64 = 0.0;
    for a in &rig.cameras {
        for b in &rig.cameras {
            span = span.max((a.center - b.center).norm());
        }
    }
    span
}

/// Calibrates `case` from `frames` frames of people moving with `clips`,
/// seen as `observation` says (seeded), and compares with the truth.
pub fn calibration_row(
    case: &CalibrationCase,
    clips: &[Vec<Joints>],
    observation: &SceneConfig,
    frames: usize,
    seed: u64,
    options: &CalibrateOptions,
    focal_error: f64,
) -> CalibrationRow {
    let mut row = CalibrationRow::new(&case.rig_name, &case.rig, case.persons, frames);
    let Some(region) = derive_ground_region(&case.rig) else {
        row.failure = Some("no floor area seen by two cameras".into());
        return row;
    };
    let scene = match scene_with(
        &case.rig,
        clips,
        &starts_in(&region),
        observation,
        frames,
        case.persons,
        seed,
    ) {
        Ok(s) => s,
        Err(e) => {
            row.failure = Some(e.to_string());
            return row;
        }
    };
    solve_and_compare(row, &case.rig, &scene.detections, options, focal_error)
}

/// A real set: `reference` (its calibration) and its detections; the rig
/// solved with the reference's poses thrown away, compared with it.
pub fn real_row(
    name: &str,
    reference: &Rig,
    frames: &[Frame],
    options: &CalibrateOptions,
    focal_error: f64,
) -> CalibrationRow {
    let persons =
        frames.iter().map(|f| f.views.iter().map(Vec::len).max().unwrap_or(0)).max().unwrap_or(0);
    let mut row = CalibrationRow::new(name, reference, persons, frames.len());
    row.reference_worst_median_px = sweeppose_calib::check(reference, frames, options)
        .ok()
        .and_then(|r| r.cameras.iter().map(|c| c.median_px).reduce(f64::max));
    solve_and_compare(row, reference, frames, options, focal_error)
}

fn solve_and_compare(
    mut row: CalibrationRow,
    truth: &Rig,
    frames: &[Frame],
    options: &CalibrateOptions,
    focal_error: f64,
) -> CalibrationRow {
    let started = Instant::now();
    let found = calibrate(&scrambled(truth, focal_error), frames, options);
    row.seconds = started.elapsed().as_secs_f64();
    let found = match found {
        Ok(f) => f,
        Err(e) => {
            row.failure = Some(e.to_string());
            return row;
        }
    };
    if options.sync_max_frames.is_some() {
        row.time_offsets =
            Some(found.report.cameras.iter().map(|c| c.time_offset_frames).collect());
    }
    if options.adjust.refine_focal || focal_error != 0.0 {
        row.worst_focal_error_percent = found
            .rig
            .cameras
            .iter()
            .zip(&truth.cameras)
            .map(|(f, t)| 100.0 * (f.fx / t.fx - 1.0).abs())
            .reduce(f64::max);
        row.worst_focal_sigma_percent = found
            .report
            .cameras
            .iter()
            .filter_map(|c| c.focal_sigma)
            .map(|s| 100.0 * s)
            .reduce(f64::max);
    }
    row.pairs_seconds = Some(found.report.seconds.pairs);
    row.placement_seconds = Some(found.report.seconds.placement);
    row.adjustment_seconds = Some(found.report.seconds.adjustment);
    row.worst_median_px = found.report.cameras.iter().map(|c| c.median_px).reduce(f64::max);
    row.least_explained_percent =
        found.report.cameras.iter().map(|c| 100.0 * c.explained_fraction()).reduce(f64::min);
    match found.report.check() {
        Ok(()) => row.passed = true,
        Err(e) => row.failure = Some(e.to_string()),
    }
    match compare_rigs(&found.rig, truth) {
        Ok(cmp) => {
            row.worst_rotation_deg = Some(cmp.worst_rotation_deg);
            row.worst_center_mm = Some(cmp.worst_center_mm);
            row.scale_error_percent = Some((cmp.scale - 1.0) * 100.0);
        }
        Err(e) => row.failure = Some(e.to_string()),
    }
    row
}

/// How every case of a table is seen and solved.
pub struct CalibrationRun<'a> {
    pub clips: &'a [Vec<Joints>],
    pub observation: &'a SceneConfig,
    /// As the table names the observation model.
    pub detector: String,
    pub frames: usize,
    pub seed: u64,
    pub options: CalibrateOptions,
    /// Every camera's starting focal length this fraction off (see [`scrambled`]).
    pub focal_error: f64,
}

/// Every case, one after the other (each calibration is parallel inside).
pub fn calibration_table(
    cases: &[CalibrationCase],
    run: &CalibrationRun<'_>,
    progress: &mut dyn FnMut(&CalibrationRow),
) -> CalibrationTable {
    let rows = cases
        .iter()
        .map(|case| {
            let row = calibration_row(
                case,
                run.clips,
                run.observation,
                run.frames,
                run.seed,
                &run.options,
                run.focal_error,
            );
            progress(&row);
            row
        })
        .collect();
    CalibrationTable {
        cpu: crate::cpu::Cpu::this_machine().describe(),
        detector: run.detector.clone(),
        real: Vec::new(),
        rows,
    }
}

impl CalibrationTable {
    /// The worst rotation error over the rows that solved, degrees.
    pub fn worst_rotation_deg(&self) -> Option<f64> {
        self.rows.iter().filter_map(|r| r.worst_rotation_deg).reduce(f64::max)
    }
}

fn cell(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

fn markdown_rows(rows: &[CalibrationRow], real: bool) -> String {
    let mut s = String::from(if real {
        "| set | cameras | people (most in a view) | frames | worst rotation ° | worst centre mm | \
         rig span m | scale error % | worst median px | least explained % | reference's worst \
         median px | check | seconds (pairs, placement, adjustment) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|\n"
    } else {
        "| rig | cameras | people | frames | worst rotation ° | worst centre mm | rig span m | \
         scale error % | worst median px | least explained % | check | seconds (pairs, placement, adjustment) |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|\n"
    });
    for r in rows {
        let mut offsets = r.time_offsets.as_ref().map_or_else(String::new, |o| {
            let o: Vec<String> = o.iter().map(|d| format!("{d:+}")).collect();
            format!(", frame offsets found {}", o.join(" "))
        });
        if let Some(e) = r.worst_focal_error_percent {
            offsets.push_str(&format!(", focal lengths within {e:.2} %"));
        }
        if let Some(e) = r.worst_focal_sigma_percent {
            offsets.push_str(&format!(" (σ up to {e:.2} %)"));
        }
        let check = match (&r.failure, r.passed) {
            (None, true) => format!("passed{offsets}"),
            (Some(f), _) => format!("failed: {f}"),
            (None, false) => "failed".to_string(),
        };
        let reference = if real {
            format!(" {} |", cell(r.reference_worst_median_px, 2))
        } else {
            String::new()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.1} | {} | {} | {} |{reference} {} | {:.1} ({}, {}, {}) |\n",
            r.rig,
            r.cameras,
            r.persons,
            r.frames,
            cell(r.worst_rotation_deg, 3),
            cell(r.worst_center_mm, 1),
            r.rig_span_mm / 1000.0,
            cell(r.scale_error_percent, 1),
            cell(r.worst_median_px, 2),
            cell(r.least_explained_percent, 0),
            check.replace('|', "/"),
            r.seconds,
            cell(r.pairs_seconds, 1),
            cell(r.placement_seconds, 1),
            cell(r.adjustment_seconds, 1)
        ));
    }
    s
}

impl crate::Report for CalibrationTable {
    fn to_markdown(&self) -> String {
        let mut s = String::new();
        if !self.real.is_empty() {
            s.push_str("Real sets, against each set's own calibration:\n\n");
            s.push_str(&markdown_rows(&self.real, true));
            s.push('\n');
        }
        if !self.rows.is_empty() {
            s.push_str(&format!("Synthetic scenes, seen by {}:\n\n", self.detector));
            s.push_str(&markdown_rows(&self.rows, false));
            s.push('\n');
        }
        s.push_str(&format!("CPU: {}.\n", self.cpu));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::test_support::shelf_rig;

    #[test]
    fn a_rig_too_small_to_see_a_floor_is_a_failure_row_not_a_panic() {
        let mut rig = shelf_rig();
        rig.cameras.truncate(1);
        let case = CalibrationCase { rig_name: "one".into(), rig, persons: 1 };
        let row =
            calibration_row(&case, &[], &SceneConfig::default(), 10, 0, &Default::default(), 0.0);
        assert!(row.failure.is_some());
        assert!(!row.passed);
        assert!(row.worst_rotation_deg.is_none());
    }
}
