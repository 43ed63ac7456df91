//! `sweeppose eval panoptic`: a method on a CMU Panoptic sequence as
//! downloaded (`calibration_<seq>.json`, `hdPose3d_stage1_coco19/`), with the
//! ground truth projected into the chosen HD cameras plus noise standing in
//! for detections (there are no shipped Panoptic detections); prints AP at
//! 25/50/100/150 mm, MPJPE and recall as the release computes them.

use super::{CalibrationArgs, MethodArgs, Output};
use anyhow::{Context, bail};
use rand::SeedableRng;
use std::path::PathBuf;
use sweeppose_core::pose::Keypoint2d;
use sweeppose_core::synth::scene::{SceneConfig, observe_scene};
use sweeppose_eval::panoptic::{AP_THRESHOLDS_MM, evaluate, ground_truth_body};
use sweeppose_io::calibration::read_calibration;
use sweeppose_io::mocap::panoptic::read_sequence;

#[derive(clap::Args)]
pub struct PanopticArgs {
    /// The sequence folder: calibration_<seq>.json and hdPose3d_stage1_coco19/.
    #[arg(long)]
    data: PathBuf,
    /// Frames A..B (frame numbers of the body3DScene files).
    #[arg(long, value_parser = super::detections::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
    /// 2D noise of the projected ground truth, pixels per axis.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Add the training's detector failures to the noise.
    #[arg(long)]
    detector_failures: bool,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    calib: CalibrationArgs,
    #[command(flatten)]
    method: MethodArgs,
}

pub fn run(a: PanopticArgs, out: Output) -> anyhow::Result<()> {
    if !(a.noise >= 0.0 && a.noise.is_finite()) {
        bail!("--noise must be a non-negative number of pixels");
    }
    let calibration = std::fs::read_dir(&a.data)
        .with_context(|| format!("reading {}", a.data.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("calibration_") && n.ends_with(".json"))
        })
        .ok_or_else(|| anyhow::anyhow!("{} holds no calibration_<seq>.json", a.data.display()))?;
    let rig = read_calibration(&calibration, &a.calib.options())?.rig;
    let mut gt = read_sequence(&a.data.join("hdPose3d_stage1_coco19"))?;
    if let Some(r) = &a.frames {
        gt.retain(|f| r.contains(&f.frame));
    }
    if gt.is_empty() {
        bail!("no ground-truth frames in {} (for the frames asked)", a.data.display());
    }
    let scene = if a.detector_failures {
        SceneConfig { noise_px: a.noise, ..SceneConfig::default() }
    } else {
        SceneConfig {
            noise_px: a.noise,
            missed_joint_rate: 0.0,
            missed_person_rate: 0.0,
            swap_rate: 0.0,
            false_positives: 0.0,
            ..SceneConfig::default()
        }
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(a.seed);
    let frames: Vec<_> = gt
        .iter()
        .map(|f| {
            let people: Vec<_> = f.bodies.iter().map(|b| b.joints).collect();
            let mut s = observe_scene(&rig, &people, &scene, f.frame, &mut rng);
            // A joint the ground truth does not have is not detected either.
            for (view, who) in s.frame.views.iter_mut().zip(&s.who) {
                for (pose, w) in view.iter_mut().zip(who) {
                    let Some(&p) = w.as_ref() else { continue };
                    for (k, valid) in pose.keypoints.iter_mut().zip(&f.bodies[p].valid) {
                        if !valid {
                            *k = Keypoint2d::MISSING;
                        }
                    }
                }
            }
            s.frame
        })
        .collect();
    let (estimates, seconds) = super::run_method(&a.method, &rig, &frames, out)?;
    let scored: Vec<_> = estimates
        .into_iter()
        .zip(&gt)
        .map(|(e, f)| (e.poses, f.bodies.iter().map(ground_truth_body).collect()))
        .collect();
    let report = evaluate(&scored);
    let seq = a.data.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let header: Vec<String> = AP_THRESHOLDS_MM.iter().map(|t| format!("AP{t:.0}")).collect();
    println!(
        "| sequence | cameras | method | frames | bodies | {} | MPJPE (mm) | recall@500 | frames/s |",
        header.join(" | ")
    );
    println!("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    println!(
        "| {seq} | {} | {} | {} | {} | {} | {:.1} | {:.1} % | {:.1} |",
        rig.names().join(","),
        super::method_name(&a.method),
        gt.len(),
        report.bodies,
        report.ap.iter().map(|v| format!("{:.1}", 100.0 * v)).collect::<Vec<_>>().join(" | "),
        report.mpjpe_mm,
        100.0 * report.recall_500,
        gt.len() as f64 / seconds.max(1e-9)
    );
    Ok(())
}
