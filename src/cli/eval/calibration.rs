//! `sweeppose eval calibration`: the rig calibration (`sweeppose calibrate`'s
//! library) on synthetic scenes of every rig the suite knows (Shelf 5,
//! Campus 3, Panoptic HD 5, the Pose2Sim demo 4, MVOR 3 where the data is)
//! and of the Panoptic dome cut to 2, 3, 5 and 8 spread cameras, with 1 to 6
//! people moving, seen by the fitted detector model with its failures: the
//! rotation and centre errors against the truth, per rig and crowd
//! (`sweeppose_eval::calibration`). Before them, the real sets whose data is
//! there (Campus HRNet, the Pose2Sim demo's S00_P01_T02, MVOR OpenPose),
//! each against its own calibration.

use crate::cli::builtin;
use crate::cli::output::{Output, print_report};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use sweeppose_calib::CalibrateOptions;
use sweeppose_calib::adjust::AdjustOptions;
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_eval::calibration::{CalibrationCase, CalibrationRun, calibration_table, real_row};
use sweeppose_eval::detector_fit::read_model;
use sweeppose_eval::speed::scale::spread_cameras;
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};
use sweeppose_io::detections::{DetectionOptions, read_detections};

#[derive(clap::Args)]
pub struct CalibrationArgs {
    /// The shared data folder (mvor/ for its rig); what is absent is left out.
    #[arg(long, default_value = "../shared/data")]
    data: PathBuf,
    /// The Panoptic calibration whose 31 HD cameras are cut to 2, 3, 5 and 8.
    #[arg(
        long,
        default_value = "../shared/data/panoptic/160906_band1/calibration_160906_band1.json"
    )]
    panoptic: PathBuf,
    /// Frames of each scene (30 per second of motion).
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Crowd sizes, comma separated (1-6 each).
    #[arg(long, value_delimiter = ',', default_value = "1,3,6")]
    persons: Vec<usize>,
    /// Only the rigs whose name contains one of these (repeatable).
    #[arg(long)]
    only: Vec<String>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The fitted detector model the scenes are seen with.
    #[arg(long, default_value = "models/detector-noise.json", conflicts_with = "noise_px")]
    detector: PathBuf,
    /// Gaussian noise of this many px per axis instead of the fitted model,
    /// with no detector failures (to tell noise from failures apart).
    #[arg(long)]
    noise_px: Option<f64>,
    /// Leave the real sets (Campus, the Pose2Sim demo, MVOR) out.
    #[arg(long)]
    no_real: bool,
    /// Also each real set with its last camera's detections shifted by this
    /// many frames, calibrated with `--sync` (the offset found is in the row).
    #[arg(long)]
    sync_shift: Option<i64>,
    /// Leave the synthetic scenes out.
    #[arg(long)]
    no_synthetic: bool,
    /// Start every camera's focal length this many percent off (+, -, + ...
    /// in camera order), to see whether `--refine-focal` brings it back.
    #[arg(long, default_value_t = 0.0)]
    focal_error_percent: f64,
    /// Calibrate with `--refine-focal` (focal lengths refined too).
    #[arg(long)]
    refine_focal: bool,
}

fn rigs(a: &CalibrationArgs, out: Output) -> anyhow::Result<Vec<(String, Rig)>> {
    let mut rigs = super::suite::rigs(&a.data, out)?;
    if a.panoptic.exists() {
        let all_hd: Vec<String> = (0..31).map(|i| format!("00_{i:02}")).collect();
        let options =
            CalibrationOptions { panoptic_cameras: all_hd, ..CalibrationOptions::default() };
        let dome = read_calibration(&a.panoptic, &options)?.rig;
        for n in [2, 3, 5, 8] {
            let kept = spread_cameras(&dome, n).iter().map(|&c| dome.cameras[c].clone()).collect();
            rigs.push((format!("Panoptic dome {n} spread"), Rig::new(kept)));
        }
    } else {
        out.note(&format!("no {}: the dome's cuts are left out", a.panoptic.display()));
    }
    Ok(rigs)
}

/// The real sets whose data is in `--data`: (name, reference rig, detections).
fn real_sets(a: &CalibrationArgs, out: Output) -> anyhow::Result<Vec<(String, Rig, Vec<Frame>)>> {
    let mut sets = Vec::new();
    let campus = a.data.join("campus/pred_campus_maskrcnn_hrnet_coco.testframes.json");
    if campus.exists() {
        let rig = read_calibration(
            Path::new("tests/data/calibration_campus.json"),
            &CalibrationOptions::default(),
        )?
        .rig;
        let frames = read_detections(&campus, &rig, &DetectionOptions::default())?.frames;
        sets.push(("Campus, HRNet".to_string(), rig, frames));
    } else {
        out.note(&format!("no {}: real Campus left out", campus.display()));
    }
    let demo = a.data.join("real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session");
    let trial = demo.join("S00_P01_MultiParticipants/S00_P01_T02_Participants1-2/pose");
    if trial.exists() {
        let calibration = demo.join("S00_Calibration/Calib_qualisys.toml");
        let rig = read_calibration(&calibration, &CalibrationOptions::default())?.rig;
        let options =
            DetectionOptions { skeleton: Some(Skeleton::Body25B), ..DetectionOptions::default() };
        let frames = read_detections(&trial, &rig, &options)?.frames;
        sets.push(("Pose2Sim demo S00_P01_T02, BODY_25B".to_string(), rig, frames));
    } else {
        out.note(&format!("no {}: the Pose2Sim demo left out", trial.display()));
    }
    let mvor = a.data.join("mvor");
    if mvor.join("camma_mvor_2018.json").exists() {
        let rig = sweeppose_io::mvor::read_calibration(&mvor.join("camma_mvor_2018.json"))?;
        let frames = sweeppose_io::mvor::read_detections(&mvor.join("openpose_kps.json"), &rig)?
            .into_iter()
            .map(|(_, frame)| frame)
            .collect();
        sets.push(("MVOR, OpenPose".to_string(), rig, frames));
    } else {
        out.note(&format!("no {}: MVOR left out", mvor.display()));
    }
    Ok(sets)
}

pub fn run(a: CalibrationArgs, json: bool, out: Output) -> anyhow::Result<()> {
    anyhow::ensure!(a.frames > 0, "--frames must be at least 1");
    anyhow::ensure!(
        a.focal_error_percent.is_finite() && a.focal_error_percent.abs() < 50.0,
        "--focal-error-percent {}: give a percentage within ±50",
        a.focal_error_percent
    );
    if let Some(p) = a.persons.iter().find(|&&p| !(1..=6).contains(&p)) {
        anyhow::bail!("--persons {p}: give 1 to 6 people per scene");
    }
    let wanted = |name: &str| a.only.is_empty() || a.only.iter().any(|o| name.contains(o.as_str()));
    let (observation, seen_by) = match a.noise_px {
        Some(px) => {
            anyhow::ensure!(px.is_finite() && px >= 0.0, "--noise-px {px}: give pixels >= 0");
            (sweeppose_eval::synthetic::observation(px, false), format!("{px} px Gaussian noise"))
        }
        None => {
            let model = read_model(&a.detector)?;
            let config = SceneConfig { detector: Some(Arc::new(model)), ..SceneConfig::default() };
            (config, a.detector.display().to_string())
        }
    };
    let clips = builtin::clips()?;
    let synthetic = if a.no_synthetic { Vec::new() } else { rigs(&a, out)? };
    let cases: Vec<CalibrationCase> = synthetic
        .into_iter()
        .filter(|(name, _)| wanted(name))
        .flat_map(|(rig_name, rig)| {
            a.persons.iter().map(move |&persons| CalibrationCase {
                rig_name: rig_name.clone(),
                rig: rig.clone(),
                persons,
            })
        })
        .collect();
    let run = CalibrationRun {
        clips: &clips,
        observation: &observation,
        detector: seen_by,
        frames: a.frames,
        seed: a.seed,
        options: CalibrateOptions {
            adjust: AdjustOptions {
                refine_focal: a.refine_focal,
                ..CalibrateOptions::default().adjust
            },
            ..CalibrateOptions::default()
        },
        focal_error: a.focal_error_percent / 100.0,
    };
    let real = if a.no_real { Vec::new() } else { real_sets(&a, out)? };
    let real: Vec<_> = real.into_iter().filter(|(name, _, _)| wanted(name)).collect();
    let bar = out.progress((cases.len() + real.len()) as u64, "calibration");
    let mut real_rows: Vec<_> = real
        .iter()
        .map(|(name, rig, frames)| {
            let row = real_row(name, rig, frames, &run.options, run.focal_error);
            bar.inc(1);
            row
        })
        .collect();
    if let Some(shift) = a.sync_shift {
        let options = CalibrateOptions { sync_max_frames: Some(10), ..run.options.clone() };
        for (name, rig, frames) in &real {
            // The last camera's frame n shows the others' frame n - shift.
            let mut offsets = vec![0; rig.len()];
            offsets[rig.len() - 1] = -shift;
            let late = sweeppose_core::pose::shift_views(frames, &offsets);
            let label = format!("{name}, last camera {shift:+} frames, --sync");
            real_rows.push(real_row(&label, rig, &late, &options, run.focal_error));
        }
    }
    let mut table = calibration_table(&cases, &run, &mut |_| bar.inc(1));
    table.real = real_rows;
    bar.finish_and_clear();
    print_report(&table, json)
}
