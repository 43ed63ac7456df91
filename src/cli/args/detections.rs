//! The detection options of every subcommand that reads detections.

use super::parse::parse_range;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_io::detections::{DetectionFormat, DetectionOptions};

/// Detection options shared by every subcommand that reads detections
/// (defaults: `DetectionOptions::default()`).
#[derive(clap::Args, Debug, Clone)]
pub struct DetectionArgs {
    /// Detection format: auto, openpose, release, coco, jsonl.
    #[arg(long, default_value_t = DetectionOptions::default().format)]
    pub format: DetectionFormat,
    /// Detector joint set: coco17, coco18, body25, body25b, halpe26.
    #[arg(long)]
    pub skeleton: Option<Skeleton>,
    /// Input camera names to rig camera names: folder=name,...
    #[arg(long, value_delimiter = ',', value_parser = parse_pair)]
    pub camera_map: Vec<(String, String)>,
    /// COCO results: pattern of file_name with {camera} and {frame}.
    #[arg(long)]
    pub coco_pattern: Option<String>,
    /// Frames A..B (inclusive).
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<std::ops::RangeInclusive<u64>>,
    /// A view with more 2D poses than this in one frame is refused.
    #[arg(long, default_value_t = DetectionOptions::default().max_persons)]
    pub max_persons: usize,
}

impl DetectionArgs {
    pub fn options(&self) -> DetectionOptions {
        DetectionOptions {
            format: self.format,
            skeleton: self.skeleton,
            camera_map: self.camera_map.clone(),
            coco_pattern: self.coco_pattern.clone(),
            frames: self.frames.clone(),
            max_persons: self.max_persons,
        }
    }
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (a, b) = s.split_once('=').ok_or_else(|| format!("'{s}' is not folder=name"))?;
    Ok((a.trim().to_string(), b.trim().to_string()))
}
