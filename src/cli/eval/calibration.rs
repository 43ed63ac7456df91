//! `sweeppose eval calibration`: the rig calibration (`sweeppose calibrate`'s
//! library) on synthetic scenes of every rig the suite knows (Shelf 5,
//! Campus 3, Panoptic HD 5, the Pose2Sim demo 4, MVOR 3 where the data is)
//! and of the Panoptic dome cut to 2, 3, 5 and 8 spread cameras, with 1 to 6
//! people moving, seen by the fitted detector model with its failures: the
//! rotation and centre errors against the truth, per rig and crowd
//! (`sweeppose_eval::calibration`).

use crate::cli::builtin;
use crate::cli::output::{Output, print_report};
use std::path::PathBuf;
use std::sync::Arc;
use sweeppose_calib::CalibrateOptions;
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_eval::calibration::{CalibrationCase, CalibrationRun, calibration_table};
use sweeppose_eval::detector_fit::read_model;
use sweeppose_eval::speed::scale::spread_cameras;
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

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

pub fn run(a: CalibrationArgs, json: bool, out: Output) -> anyhow::Result<()> {
    anyhow::ensure!(a.frames > 0, "--frames must be at least 1");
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
    let cases: Vec<CalibrationCase> = rigs(&a, out)?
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
    let bar = out.progress(cases.len() as u64, "calibration");
    let run = CalibrationRun {
        clips: &clips,
        observation: &observation,
        detector: seen_by,
        frames: a.frames,
        seed: a.seed,
        options: CalibrateOptions::default(),
    };
    let table = calibration_table(&cases, &run, &mut |_| bar.inc(1));
    bar.finish_and_clear();
    print_report(&table, json)
}
