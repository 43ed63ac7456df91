//! `sweeppose eval suite`: candidate settings on every set the project can
//! score (`sweeppose_eval::suite`), each set's change against the first
//! candidate (`--per-frame --no-refine` by default), and the worst set.
//!
//! Real sets come from `--data` (`../shared/data`) and are left out, with a
//! note, where absent; synthetic sets need only the project's files: people
//! moving with the built-in clips on each rig, seen by the fitted detector
//! model (`models/detector-noise.json`) and by the same model with left/right
//! swaps and joints given to the wrong person added.

use crate::cli::args::{MethodArgs, TrackArgs, checkpoint_reader, flag_error};
use crate::cli::builtin;
use crate::cli::output::{Output, print_report};
use clap::Parser;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use sweeppose_core::Options;
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::SceneConfig;
use sweeppose_eval::detector_fit::read_model;
use sweeppose_eval::suite::{Candidate, SuiteSet, run as run_suite};
use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

/// The candidates tried when none is given; the first is the baseline.
pub const DEFAULT_CANDIDATES: [&str; 8] = [
    "--per-frame --no-refine",
    "--per-frame",
    "--no-smooth-offline",
    "--smooth --no-smooth-offline",
    "",
    "--limb-lengths",
    "--fusion-threshold 100",
    "--min-views 1",
];

#[derive(clap::Args)]
pub struct SuiteArgs {
    /// The shared data folder (campus/, mvor/, real/pose2sim_S00_Demo_Session,
    /// panoptic/); a real set whose files are absent is left out.
    #[arg(long, default_value = "../shared/data")]
    data: PathBuf,
    /// A candidate: the method and temporal flags of `infer`, as one string
    /// ("" for the defaults). Repeat for more; the first is the baseline
    /// every change is taken against. Default: the built-in list, whose first
    /// is "--per-frame --no-refine".
    #[arg(long = "candidate", allow_hyphen_values = true)]
    candidates: Vec<String>,
    /// Only the sets whose name contains one of these (repeatable).
    #[arg(long)]
    only: Vec<String>,
    /// Frames of each synthetic set (30 per second of motion).
    #[arg(long, default_value_t = 150)]
    frames: usize,
    /// People in each synthetic set (1-6).
    #[arg(long, default_value_t = 3)]
    persons: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The fitted detector model the synthetic sets are seen with.
    #[arg(long, default_value = "models/detector-noise.json")]
    detector: PathBuf,
    /// Left/right swaps per person and view in the stress sets.
    #[arg(long, default_value_t = 0.05)]
    swap_rate: f64,
    /// Joints given to the wrong person in the stress sets, per joint.
    #[arg(long, default_value_t = 0.05)]
    wrong_person_rate: f64,
}

/// One candidate's flags, parsed as `infer` parses them.
#[derive(Parser)]
#[command(no_binary_name = true)]
struct CandidateFlags {
    #[command(flatten)]
    method: MethodArgs,
    #[command(flatten)]
    track: TrackArgs,
}

fn candidate(flags: &str) -> anyhow::Result<Candidate> {
    let parsed = CandidateFlags::try_parse_from(flags.split_whitespace())
        .map_err(|e| anyhow::anyhow!("--candidate \"{flags}\": {}", e.render()))?;
    let options = parsed.track.apply(parsed.method.apply(Options::default()));
    options.check().map_err(flag_error)?;
    Ok(Candidate { label: flags.trim().to_string(), options })
}

/// The rigs the synthetic sets are made on: the project's calibrations, and
/// MVOR's where the data is there.
pub(super) fn rigs(data: &Path, out: Output) -> anyhow::Result<Vec<(String, Rig)>> {
    let mut rigs = vec![("Shelf".to_string(), builtin::shelf_rig()?)];
    for (name, file) in [
        ("Campus", "tests/data/calibration_campus.json"),
        ("Panoptic HD 5", "tests/data/calibration_160906_band1_hd5.json"),
        ("Pose2Sim demo", "tests/data/Calib_qualisys.toml"),
    ] {
        rigs.push((
            name.into(),
            read_calibration(Path::new(file), &CalibrationOptions::default())?.rig,
        ));
    }
    let mvor = data.join("mvor/camma_mvor_2018.json");
    if mvor.exists() {
        rigs.push(("MVOR".into(), sweeppose_io::mvor::read_room_rig(&mvor)?));
    } else {
        out.note(&format!(
            "suite: no {}: the MVOR rig's synthetic sets are left out",
            mvor.display()
        ));
    }
    Ok(rigs)
}

/// The real sets whose data is in `data`.
fn real_sets(data: &Path, out: Output) -> anyhow::Result<Vec<SuiteSet>> {
    let mut sets = Vec::new();
    let campus = data.join("campus");
    let calibration = Path::new("tests/data/calibration_campus.json");
    if campus.join("actorsGT.mat").exists() {
        for views in [&[][..], &[0, 1], &[1, 2], &[0, 2]] {
            sets.push(SuiteSet::campus(&campus, calibration, views)?);
        }
    } else {
        out.note(&format!("suite: no {}: Campus left out", campus.display()));
    }
    let mvor = data.join("mvor");
    if mvor.join("camma_mvor_2018.json").exists() {
        sets.push(SuiteSet::mvor(&mvor)?);
    } else {
        out.note(&format!("suite: no {}: MVOR left out", mvor.display()));
    }
    let demo = data.join("real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session");
    if demo.exists() {
        sets.push(SuiteSet::pose2sim_demo(&demo)?);
    } else {
        out.note(&format!("suite: no {}: the Pose2Sim demo left out", demo.display()));
    }
    Ok(sets)
}

pub fn run(a: SuiteArgs, json: bool, out: Output) -> anyhow::Result<()> {
    let flags: Vec<String> = if a.candidates.is_empty() {
        DEFAULT_CANDIDATES.iter().map(|s| s.to_string()).collect()
    } else {
        a.candidates.clone()
    };
    let candidates = flags.iter().map(|f| candidate(f)).collect::<anyhow::Result<Vec<_>>>()?;
    let wanted = |name: &str| a.only.is_empty() || a.only.iter().any(|o| name.contains(o.as_str()));

    let mut sets = real_sets(&a.data, out)?;
    let fitted = read_model(&a.detector)?;
    let stressed =
        sweeppose_core::synth::detector::DetectorModel { swap_rate: a.swap_rate, ..fitted.clone() };
    let observations = [
        ("fitted", SceneConfig { detector: Some(Arc::new(fitted)), ..SceneConfig::default() }),
        (
            "fitted + swaps + wrong person",
            SceneConfig {
                detector: Some(Arc::new(stressed)),
                wrong_person_joint_rate: a.wrong_person_rate,
                ..SceneConfig::default()
            },
        ),
    ];
    let clips = builtin::clips()?;
    for (rig_name, rig) in rigs(&a.data, out)? {
        for (seen, observation) in &observations {
            let name = format!("synthetic {rig_name}, {seen}");
            if wanted(&name) {
                sets.push(SuiteSet::synthetic(
                    name,
                    rig.clone(),
                    &clips,
                    observation,
                    a.frames,
                    a.persons,
                    a.seed,
                )?);
            }
        }
    }
    sets.retain(|s| wanted(&s.name));
    let runs = sets.len() * candidates.len();
    let bar = out.progress(runs as u64, "suite");
    let table = run_suite(&sets, &candidates, checkpoint_reader(), &mut |_, _| bar.inc(1))?;
    bar.finish_and_clear();
    print_report(&table, json)
}
