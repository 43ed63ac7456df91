//! The real sets a detector error model is fitted on, split into the frames
//! it is fitted on and those held out, and how the fitted model compares with
//! the held-out detections (`sweeppose fit-noise`).
//!
//! A set is a calibration, the detector's 2D poses and a ground truth in 3D:
//! TUM-14 `actorsGT.mat` (Shelf, Campus) or TRC files (one per person, as
//! Pose2Sim or a marker system writes them). The truth is projected into
//! every camera; joints the truth lacks (COCO's eyes and ears in both) stay
//! unknown, never guessed.

use crate::benchmark::read_actors_gt;
use nalgebra::{Point2, Point3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::{COCO17_NAMES, TUM14_BODY_FROM_COCO17};
use sweeppose_core::synth::detector::{DetectorModel, FitView, Matched, match_views};
use sweeppose_io::ReadError;
use sweeppose_io::output::trc::read_trc;

/// 3D truth per frame: each person's COCO-17 joints (`None`: not in the truth).
pub type Truth = BTreeMap<u64, Vec<[Option<Point3<f64>>; 17]>>;

/// Reads a ground truth: `actorsGT.mat` (TUM-14, its 12 body joints) or
/// TRC files, one person each (markers by Pose2Sim's names; `y_up` for
/// Pose2Sim's Y-up axes; TRC row `Frame#` k is frame k-1).
pub fn read_truth(paths: &[PathBuf], y_up: bool) -> Result<Truth, ReadError> {
    let mut truth = Truth::new();
    for path in paths {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mat")) {
            let gt = read_actors_gt(path)?;
            for actor in &gt.actors {
                for (f, pose) in actor.iter().enumerate() {
                    let Some(pose) = pose else { continue };
                    let mut joints = [None; 17];
                    for (t, &c) in TUM14_BODY_FROM_COCO17.iter().enumerate() {
                        joints[c] = Some(Point3::from(pose[t]));
                    }
                    truth.entry(f as u64).or_default().push(joints);
                }
            }
        } else {
            let trc = read_trc(path)?;
            let map = trc.coco17_columns();
            if map.len() < 4 {
                return Err(ReadError::format(
                    path,
                    "marker names",
                    format!("only {} markers name COCO-17 joints, at least 4 needed", map.len()),
                ));
            }
            for (number, points) in &trc.rows {
                let Some(frame) = number.checked_sub(1) else { continue };
                let mut joints = [None; 17];
                for &(m, c) in &map {
                    if let Some(Some(p)) = points.get(m) {
                        joints[c] = Some(if y_up {
                            Point3::new(p[2], p[0], p[1])
                        } else {
                            Point3::from(*p)
                        });
                    }
                }
                if joints.iter().flatten().count() >= 4 {
                    truth.entry(frame).or_default().push(joints);
                }
            }
        }
    }
    Ok(truth)
}

/// The views of every frame that has both detections and truth, with their
/// frame numbers.
pub fn fit_views(rig: &Rig, frames: &[Frame], truth: &Truth) -> Vec<(u64, FitView)> {
    let mut out = Vec::new();
    for frame in frames {
        let Some(people) = truth.get(&frame.number) else { continue };
        for (c, cam) in rig.cameras.iter().enumerate() {
            let truths = people
                .iter()
                .map(|joints| {
                    joints.map(|x| {
                        let p = cam.project(&x?);
                        p.in_front.then_some(Point2::new(p.pixel.x, p.pixel.y))
                    })
                })
                .collect();
            let detections = frame
                .views
                .get(c)
                .map_or_else(Vec::new, |v| v.iter().map(|p| p.keypoints.clone()).collect());
            let view = FitView {
                truths,
                detections,
                width: f64::from(cam.width),
                height: f64::from(cam.height),
            };
            out.push((frame.number, view));
        }
    }
    out
}

/// A set's views split into those fitted on (frames in `fit`, or the first
/// half of the frames with truth) and those held out.
pub fn split(
    views: Vec<(u64, FitView)>,
    fit: Option<&RangeInclusive<u64>>,
) -> (Vec<FitView>, Vec<FitView>) {
    let mut numbers: Vec<u64> = views.iter().map(|v| v.0).collect();
    numbers.dedup();
    let half = numbers.get(numbers.len() / 2).copied().unwrap_or(0);
    let default = numbers.first().copied().unwrap_or(0)..=half.saturating_sub(1);
    let range = fit.cloned().unwrap_or(default);
    let (a, b): (Vec<_>, Vec<_>) = views.into_iter().partition(|(n, _)| range.contains(n));
    (a.into_iter().map(|v| v.1).collect(), b.into_iter().map(|v| v.1).collect())
}

/// Held-out figures, real against sampled from the model.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Comparison {
    pub joint: String,
    pub keypoints_real: usize,
    /// Error over person size, percent: median and 90th percentile.
    pub median_real: f64,
    pub median_sampled: f64,
    pub p90_real: f64,
    pub p90_sampled: f64,
    pub missed_real: f64,
    pub missed_sampled: f64,
    /// Mean confidence of the keypoints beyond 10 % of the person's size.
    pub far_confidence_real: f64,
    pub far_confidence_sampled: f64,
}

/// Per joint, the errors over person size (percent) of `m`.
pub fn relative_errors(m: &Matched) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::new(); 17];
    for e in &m.errors {
        out[e.joint].push(100.0 * e.error_px / e.size_px);
    }
    for v in &mut out {
        v.sort_by(f64::total_cmp);
    }
    out
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// The held-out views as detected (`real`), and the same truths detected by
/// `model` (seeded): what the plot and the comparison table show.
pub fn compare(model: &DetectorModel, held_out: &[FitView], seed: u64) -> (Matched, Matched) {
    let mut rng = StdRng::seed_from_u64(seed);
    let sampled: Vec<FitView> = held_out
        .iter()
        .map(|v| {
            let detections = v
                .truths
                .iter()
                .filter_map(|t| model.detect(t, |p| v.contains(p), &mut rng))
                .collect();
            FitView { detections, ..v.clone() }
        })
        .collect();
    (match_views(held_out), match_views(&sampled))
}

/// The comparison table's rows (joints with held-out truth only).
pub fn comparison_rows(real: &Matched, sampled: &Matched) -> Vec<Comparison> {
    let (er, es) = (relative_errors(real), relative_errors(sampled));
    let far_confidence = |m: &Matched, j: usize| {
        let far: Vec<f64> = m
            .errors
            .iter()
            .filter(|e| e.joint == j && e.error_px > 0.1 * e.size_px)
            .map(|e| e.confidence)
            .collect();
        if far.is_empty() { f64::NAN } else { far.iter().sum::<f64>() / far.len() as f64 }
    };
    let rate = |(a, b): (usize, usize)| if b == 0 { f64::NAN } else { 100.0 * a as f64 / b as f64 };
    (0..17)
        .filter(|&j| !er[j].is_empty())
        .map(|j| Comparison {
            joint: COCO17_NAMES[j].to_string(),
            keypoints_real: er[j].len(),
            median_real: quantile(&er[j], 0.5),
            median_sampled: quantile(&es[j], 0.5),
            p90_real: quantile(&er[j], 0.9),
            p90_sampled: quantile(&es[j], 0.9),
            missed_real: rate(real.missed[j]),
            missed_sampled: rate(sampled.missed[j]),
            far_confidence_real: far_confidence(real, j),
            far_confidence_sampled: far_confidence(sampled, j),
        })
        .collect()
}

/// The model's parameters as a Markdown table.
pub fn parameters_markdown(model: &DetectorModel) -> String {
    let mean = |h: &[f64]| {
        h.iter().enumerate().map(|(b, p)| (b as f64 + 0.5) / h.len() as f64 * p).sum::<f64>()
    };
    let mut s = format!(
        "Person size {:.0} px (box diagonal, shoulders to ankles); errors grow as size^{:.2}. \
         Per person and view: swaps {:.1} %, missed {:.1} %; false positives {:.2} per view.\n\n\
         | joint | core sigma (px) | tail share | tail mean radius (px) | missed | mean confidence at errors < 5 / 5-10 / 10-20 / > 20 % of size | fitted on |\n\
         |---|---:|---:|---:|---:|---:|---:|\n",
        model.reference_size_px,
        model.size_exponent,
        100.0 * model.swap_rate,
        100.0 * model.missed_person_rate,
        model.false_positives_per_view
    );
    for j in &model.joints {
        s.push_str(&format!(
            "| {} | {:.2} | {:.1} % | {:.1} | {:.1} % | {} | {} |\n",
            j.joint,
            j.core_px,
            100.0 * j.tail_rate,
            2.0 * j.tail_px,
            100.0 * j.missed_rate,
            j.confidence.iter().map(|h| format!("{:.2}", mean(h))).collect::<Vec<_>>().join(" / "),
            if j.fitted_on == 0 {
                "(median of the others)".to_string()
            } else {
                j.fitted_on.to_string()
            }
        ));
    }
    s
}

/// The comparison as a Markdown table.
pub fn comparison_markdown(rows: &[Comparison]) -> String {
    let mut s = String::from(
        "| joint | held-out keypoints | median error, real / sampled (% of size) | 90th percentile | missed (%) | confidence beyond 10 % |\n\
         |---|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.1} / {:.1} | {:.2} / {:.2} |\n",
            r.joint,
            r.keypoints_real,
            r.median_real,
            r.median_sampled,
            r.p90_real,
            r.p90_sampled,
            r.missed_real,
            r.missed_sampled,
            r.far_confidence_real,
            r.far_confidence_sampled
        ));
    }
    s
}

/// Reads a model file (JSON) and checks it; errors name the file.
pub fn read_model(path: &Path) -> Result<DetectorModel, ReadError> {
    let text = sweeppose_io::read_text(path)?;
    let model: DetectorModel = serde_json::from_str(&text)
        .map_err(|e| ReadError::format(path, format!("line {}", e.line()), e.to_string()))?;
    model.validate().map_err(|e| ReadError::format(path, "model", e.to_string()))?;
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(n: u64) -> (u64, FitView) {
        (n, FitView::default())
    }

    #[test]
    fn the_default_split_fits_on_the_first_half_of_the_frames() {
        let views: Vec<_> = (10..20).flat_map(|n| [view(n), view(n)]).collect();
        let (fit, held) = split(views.clone(), None);
        assert_eq!((fit.len(), held.len()), (10, 10));
        let (fit, held) = split(views, Some(&(10..=11)));
        assert_eq!((fit.len(), held.len()), (4, 16));
    }

    #[test]
    fn a_trc_with_too_few_joint_markers_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.trc");
        std::fs::write(
            &path,
            "PathFileType\t4\t(X/Y/Z)\tp.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
             60\t60\t1\t1\tm\t60\t1\t1\nFrame#\tTime\tFoo\t\t\n\t\tX1\tY1\tZ1\n1\t0\t1\t2\t3\n",
        )
        .unwrap();
        let err = read_truth(std::slice::from_ref(&path), true).unwrap_err().to_string();
        assert!(err.contains("p.trc") && err.contains("COCO-17"), "{err}");
    }
}
