//! `sweeppose cameras FILE`: prints the rig as JSON (mm) so a user can check it.

use super::args::CalibrationArgs;
use super::output::Output;
use anyhow::Context;
use std::path::PathBuf;
use sweeppose_io::calibration::read_calibration;

#[derive(clap::Args)]
pub struct Args {
    /// The calibration file (or EasyMocap folder with intri.yml and extri.yml).
    file: PathBuf,
    /// Same as --calibration-format.
    #[arg(long)]
    format: Option<sweeppose_io::calibration::CalibrationFormat>,
    #[command(flatten)]
    calibration: CalibrationArgs,
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let mut options = args.calibration.options();
    if let Some(f) = args.format {
        options.format = f;
    }
    let cal = read_calibration(&args.file, &options)?;
    for n in &cal.notes {
        out.note(&format!("note: {n}"));
    }
    out.note(&format!("read {} cameras ({} format)", cal.rig.len(), cal.format));
    let json = serde_json::to_string_pretty(&cal.rig.summary()).context("writing JSON")?;
    println!("{json}");
    Ok(())
}
