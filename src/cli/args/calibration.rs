//! The calibration options of every subcommand that reads a rig.

use super::parse::parse_size;
use crate::cli::output::Output;
use std::path::PathBuf;
use sweeppose_io::calibration::{Calibration, CalibrationOptions, read_calibration};

/// `--calibration FILE` and how to read it: the rig of every subcommand that
/// reads one file of it.
#[derive(clap::Args, Debug, Clone)]
pub struct RigArgs {
    /// The rig's calibration file (any supported format, decided by content).
    #[arg(long)]
    pub calibration: PathBuf,
    #[command(flatten)]
    pub calib: CalibrationArgs,
}

impl RigArgs {
    /// The calibration, its notes said to the user.
    pub fn read(&self, out: Output) -> anyhow::Result<Calibration> {
        let cal = read_calibration(&self.calibration, &self.calib.options())?;
        for n in &cal.notes {
            out.note(&format!("note: {n}"));
        }
        Ok(cal)
    }
}

/// Shared calibration options of every subcommand that reads a rig
/// (defaults: `sweeppose_io::calibration::CalibrationOptions::default()`).
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrationArgs {
    /// Calibration format: auto, voxelpose, panoptic, opencv-yaml, pose2sim.
    #[arg(long, default_value_t = CalibrationOptions::default().format)]
    pub calibration_format: sweeppose_io::calibration::CalibrationFormat,
    /// Panoptic: cameras to use, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = CalibrationOptions::default().panoptic_cameras)]
    pub panoptic_cameras: Vec<String>,
    /// Panoptic: keep the file's y-down axes instead of the release's z-up swap.
    #[arg(long)]
    pub panoptic_keep_axes: bool,
    /// A calibration with more cameras than this is refused.
    #[arg(long, default_value_t = CalibrationOptions::default().max_cameras)]
    pub max_cameras: usize,
    /// OpenCV YAML: the file's length unit (m, cm, mm).
    #[arg(long, default_value = unit_name(CalibrationOptions::default().yaml_mm_per_unit), value_parser = parse_unit)]
    pub yaml_unit: f64,
    /// Image size WxH for every camera, for formats without one (VoxelPose JSON).
    #[arg(long, value_parser = parse_size)]
    pub image_size: Option<(u32, u32)>,
}

impl CalibrationArgs {
    pub fn options(&self) -> sweeppose_io::calibration::CalibrationOptions {
        sweeppose_io::calibration::CalibrationOptions {
            format: self.calibration_format,
            panoptic_cameras: self.panoptic_cameras.clone(),
            panoptic_z_up: !self.panoptic_keep_axes,
            yaml_mm_per_unit: self.yaml_unit,
            image_size: self.image_size,
            max_cameras: self.max_cameras,
        }
    }
}

/// The length units `--yaml-unit` takes, with their millimetres.
const UNITS: [(&str, f64); 3] = [("m", 1000.0), ("cm", 10.0), ("mm", 1.0)];

fn parse_unit(s: &str) -> Result<f64, String> {
    UNITS
        .iter()
        .find(|(name, _)| *name == s)
        .map(|&(_, mm)| mm)
        .ok_or_else(|| format!("unknown unit '{s}' (m, cm or mm)"))
}

/// The name of a unit of `mm_per_unit` millimetres (the help's default);
/// a number clap's parsing refuses when it is none of [`UNITS`].
fn unit_name(mm_per_unit: f64) -> &'static str {
    UNITS.iter().find(|&&(_, mm)| mm == mm_per_unit).map_or("(no unit)", |&(name, _)| name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_name_and_parse_back() {
        assert_eq!(unit_name(1000.0), "m");
        assert_eq!(parse_unit(unit_name(10.0)), Ok(10.0));
    }
}
