//! Command-line interface: one file per subcommand. Only this layer prints
//! and chooses exit codes; errors reach the user as one line each.

mod cameras;
mod detections;
mod eval;
mod infer;
mod render;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Multi-view multi-person 3D human pose by plane sweep stereo.
#[derive(Parser)]
#[command(name = "sweeppose", version, about, long_about = None)]
struct Cli {
    /// No progress bars or messages on stderr (errors are still printed).
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a calibration as JSON (mm) so it can be checked.
    Cameras(cameras::Args),
    /// Read 2D detections for a rig, print a summary, optionally convert to JSON Lines.
    Detections(detections::Args),
    /// Estimate 3D poses from calibrated 2D detections.
    Infer(infer::Args),
    /// Evaluate predictions with the published protocols.
    Eval(eval::Args),
    /// Draw one frame of a poses file as a PNG: 3D view and reprojections per camera.
    Render(render::Args),
}

/// Settled once: whether messages go to stderr.
#[derive(Clone, Copy)]
pub struct Output {
    pub quiet: bool,
}

impl Output {
    /// A message for the user on stderr, unless quiet.
    pub fn note(&self, msg: &str) {
        if !self.quiet {
            eprintln!("{msg}");
        }
    }

    /// A progress bar on a terminal; hidden when quiet or stderr is a pipe,
    /// so callers never branch.
    pub fn progress(&self, len: u64, what: &str) -> indicatif::ProgressBar {
        use std::io::IsTerminal;
        if self.quiet || !std::io::stderr().is_terminal() {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::new(len);
        let template =
            format!("{{bar:40}} {{pos}}/{{len}} {what} [{{elapsed_precise}} < {{eta_precise}}]");
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style);
        }
        bar
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let out = Output { quiet: cli.quiet };
    let result = match cli.command {
        Command::Cameras(args) => cameras::run(args, out),
        Command::Detections(args) => detections::run(args, out),
        Command::Infer(args) => infer::run(args, out),
        Command::Eval(args) => eval::run(args, out),
        Command::Render(args) => render::run(args, out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// Shared calibration options of every subcommand that reads a rig.
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrationArgs {
    /// Calibration format: auto, voxelpose, panoptic, opencv-yaml, pose2sim.
    #[arg(long, default_value = "auto")]
    pub calibration_format: sweeppose::io::calibration::CalibrationFormat,
    /// Panoptic: cameras to use, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = sweeppose::io::calibration::PANOPTIC_DEFAULT_CAMERAS.map(String::from))]
    pub panoptic_cameras: Vec<String>,
    /// Panoptic: keep the file's y-down axes instead of the release's z-up swap.
    #[arg(long)]
    pub panoptic_keep_axes: bool,
    /// OpenCV YAML: the file's length unit (m, cm, mm).
    #[arg(long, default_value = "m", value_parser = parse_unit)]
    pub yaml_unit: f64,
    /// Image size WxH for every camera, for formats without one (VoxelPose JSON).
    #[arg(long, value_parser = parse_size)]
    pub image_size: Option<(u32, u32)>,
}

impl CalibrationArgs {
    pub fn options(&self) -> sweeppose::io::calibration::CalibrationOptions {
        sweeppose::io::calibration::CalibrationOptions {
            format: self.calibration_format,
            panoptic_cameras: self.panoptic_cameras.clone(),
            panoptic_z_up: !self.panoptic_keep_axes,
            yaml_mm_per_unit: self.yaml_unit,
            image_size: self.image_size,
        }
    }
}

fn parse_unit(s: &str) -> Result<f64, String> {
    match s {
        "m" => Ok(1000.0),
        "cm" => Ok(10.0),
        "mm" => Ok(1.0),
        _ => Err(format!("unknown unit '{s}' (m, cm or mm)")),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WxH"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("'{s}': bad width"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("'{s}': bad height"))?;
    if w == 0 || h == 0 {
        return Err(format!("'{s}': size must be positive"));
    }
    Ok((w, h))
}
