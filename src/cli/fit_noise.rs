//! `sweeppose fit-noise`: fits a detector error model on real detections
//! against their 3D ground truth, writes it (JSON, for `train --noise
//! fitted:FILE`), prints its parameters and how it compares with the
//! held-out frames, and draws that comparison (PNG).

use super::output::Output;
use anyhow::{Context, bail};
use std::ops::RangeInclusive;
use std::path::PathBuf;
use sweeppose_core::skeleton::{Skeleton, coco};
use sweeppose_core::synth::detector::{FitView, fit};
use sweeppose_eval::detector_fit::{
    compare, comparison_markdown, comparison_rows, fit_views, parameters_markdown, read_truth,
    relative_errors, split,
};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::detections::{DetectionOptions, read_detections};

#[derive(clap::Args)]
pub struct Args {
    /// One per set: its calibration. Give --calibration, --detections and
    /// --truth once per set, in the same order.
    #[arg(long, required = true)]
    calibration: Vec<PathBuf>,
    /// One per set: its 2D detections (any format `infer` reads).
    #[arg(long, required = true)]
    detections: Vec<PathBuf>,
    /// One per set: its 3D truth, actorsGT.mat or TRC files (one person
    /// each) separated by commas.
    #[arg(long, required = true)]
    truth: Vec<String>,
    /// Per set, in order: the joint set of its detections, or auto (the
    /// default: from the input; OpenPose's 25-joint sets need it named).
    #[arg(long, value_parser = parse_skeleton)]
    skeleton: Vec<Option<Skeleton>>,
    /// Per set, in order: the frames A..B fitted on; the rest are held out
    /// (default: the first half of the set's frames with truth).
    #[arg(long, value_parser = super::args::parse::parse_range)]
    fit_frames: Vec<RangeInclusive<u64>>,
    /// TRC truths are in Pose2Sim's Y-up axes.
    #[arg(long)]
    trc_y_up: bool,
    /// The model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Draw the held-out errors against the model's (PNG).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Panels of the plot: joint groups, both sides together.
const GROUPS: [(&str, &[usize]); 7] = [
    ("nose", &[coco::NOSE]),
    ("shoulders", &[coco::LEFT_SHOULDER, coco::RIGHT_SHOULDER]),
    ("elbows", &[coco::LEFT_ELBOW, coco::RIGHT_ELBOW]),
    ("wrists", &[coco::LEFT_WRIST, coco::RIGHT_WRIST]),
    ("hips", &[coco::LEFT_HIP, coco::RIGHT_HIP]),
    ("knees", &[coco::LEFT_KNEE, coco::RIGHT_KNEE]),
    ("ankles", &[coco::LEFT_ANKLE, coco::RIGHT_ANKLE]),
];

fn parse_skeleton(s: &str) -> Result<Option<Skeleton>, String> {
    if s == "auto" { Ok(None) } else { s.parse().map(Some) }
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let sets = args.calibration.len();
    if args.detections.len() != sets || args.truth.len() != sets {
        bail!(
            "give --calibration, --detections and --truth once per set: {sets}, {} and {} given",
            args.detections.len(),
            args.truth.len()
        );
    }
    if args.skeleton.len() > sets || args.fit_frames.len() > sets {
        bail!("--skeleton and --fit-frames are per set: at most {sets} of each");
    }
    let (mut fitted, mut held_out) = (Vec::<FitView>::new(), Vec::<FitView>::new());
    for s in 0..sets {
        let cal = read_calibration(&args.calibration[s], &Default::default())?;
        let options = DetectionOptions {
            skeleton: args.skeleton.get(s).copied().flatten(),
            ..DetectionOptions::default()
        };
        let det = read_detections(&args.detections[s], &cal.rig, &options)?;
        let truth_files: Vec<PathBuf> =
            args.truth[s].split(',').filter(|p| !p.is_empty()).map(PathBuf::from).collect();
        let truth = read_truth(&truth_files, args.trc_y_up)?;
        let views = fit_views(&cal.rig, &det.frames, &truth);
        if views.is_empty() {
            bail!(
                "set {}: no frame of {} has ground truth in {}",
                s + 1,
                args.detections[s].display(),
                args.truth[s]
            );
        }
        let (a, b) = split(views, args.fit_frames.get(s));
        out.note(&format!(
            "set {}: {} ({} cameras), {} views fitted on, {} held out",
            s + 1,
            args.detections[s].display(),
            cal.rig.len(),
            a.len(),
            b.len()
        ));
        fitted.extend(a);
        held_out.extend(b);
    }
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let source = format!("fitted by: {command}");
    let Some(model) = fit(&fitted, &source) else {
        bail!("no detection matched a ground-truth person in the frames fitted on");
    };
    model.validate().context("the fitted model")?;
    let json = serde_json::to_string_pretty(&model)?;
    std::fs::write(&args.out, json + "\n")
        .with_context(|| format!("writing {}", args.out.display()))?;
    out.note(&format!("wrote {}", args.out.display()));
    println!("{}", parameters_markdown(&model));
    let (real, sampled) = compare(&model, &held_out, args.seed);
    println!(
        "Held out: {} views; persons matched {} (real) / {} (sampled), swapped {} / {}, \
         missed {} / {} of {} visible.\n",
        held_out.len(),
        real.persons,
        sampled.persons,
        real.swapped,
        sampled.swapped,
        real.missed_persons,
        sampled.missed_persons,
        real.visible_persons
    );
    println!("{}", comparison_markdown(&comparison_rows(&real, &sampled)));
    if let Some(path) = &args.plot {
        let (er, es) = (relative_errors(&real), relative_errors(&sampled));
        let gather = |e: &[Vec<f64>], joints: &[usize]| -> Vec<f64> {
            joints.iter().flat_map(|&j| e[j].iter().copied()).collect()
        };
        let mut panels: Vec<(String, Vec<f64>, Vec<f64>)> = GROUPS
            .iter()
            .map(|(name, joints)| (name.to_string(), gather(&er, joints), gather(&es, joints)))
            .filter(|(_, r, _)| !r.is_empty())
            .collect();
        let all: Vec<usize> = (0..17).collect();
        panels.push(("all joints".into(), gather(&er, &all), gather(&es, &all)));
        sweeppose_render::curves::detector_errors_png(
            &panels,
            30.0,
            "Detector errors on the held-out frames: real against sampled from the fitted model",
            path,
        )?;
        out.note(&format!("wrote {}", path.display()));
    }
    Ok(())
}
