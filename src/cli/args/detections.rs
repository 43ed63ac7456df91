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
    /// Cameras not started together: CAMERA=FRAMES,... (that camera's frame
    /// n + FRAMES shows the first camera's frame n, as `calibrate --sync`
    /// reports it); its detections are shifted to match.
    #[arg(long, value_delimiter = ',', value_parser = parse_offset)]
    pub time_offset: Vec<(String, i64)>,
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
            time_offsets: self.time_offset.clone(),
        }
    }
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (a, b) = s.split_once('=').ok_or_else(|| format!("'{s}' is not folder=name"))?;
    Ok((a.trim().to_string(), b.trim().to_string()))
}

fn parse_offset(s: &str) -> Result<(String, i64), String> {
    let (camera, frames) =
        s.split_once('=').ok_or_else(|| format!("'{s}' is not CAMERA=FRAMES"))?;
    let frames: i64 = frames
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': '{frames}' is not a whole number of frames"))?;
    Ok((camera.trim().to_string(), frames))
}
