//! 2D detection readers: each turns one detector output layout into [`Detections`].
//!
//! | format | input | joint sets |
//! |---|---|---|
//! | `openpose` | a folder of per-camera folders of `*_<frame>_keypoints.json` / `*.<frame>.json` | coco17, coco18, body25, body25b, halpe26 (`--skeleton`) |
//! | `release` | the release's `pred_*_maskrcnn_hrnet_coco.pkl`, or the same dict as JSON | coco17 |
//! | `coco` | COCO keypoint-results JSON, with a pattern mapping images to (camera, frame) | any detector set |
//! | `jsonl` | sweeppose JSON Lines, one frame per line | any detector set |
//!
//! Every reader applies the missing-keypoint rule of [`Keypoint2d::from_raw`]
//! and keeps its poses in the input's joint set (`Detections::source_frames`);
//! one function, [`with_coco17_frames`], converts them to COCO-17 (see
//! `skeleton`) for `Detections::frames`, what the method reads. A camera the rig lacks
//! is an error naming it; a camera with no entry for a frame has no
//! detections there. Frames come out sorted by frame number.

pub mod coco;
pub mod jsonl;
pub mod openpose;
pub mod release;

use super::ReadError;
use std::collections::BTreeMap;
use std::fmt;
use std::ops::RangeInclusive;
use std::path::Path;
use std::str::FromStr;
use sweeppose_core::pose::{Detections, Frame, Keypoint2d, Pose2d, shift_views};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

/// A detection format, or `Auto` to decide from the path and content.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DetectionFormat {
    #[default]
    Auto,
    OpenPose,
    Release,
    Coco,
    Jsonl,
}

impl DetectionFormat {
    pub fn name(&self) -> &'static str {
        match self {
            DetectionFormat::Auto => "auto",
            DetectionFormat::OpenPose => "openpose",
            DetectionFormat::Release => "release",
            DetectionFormat::Coco => "coco",
            DetectionFormat::Jsonl => "jsonl",
        }
    }
}

impl fmt::Display for DetectionFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DetectionFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "auto" => DetectionFormat::Auto,
            "openpose" | "pose2sim" => DetectionFormat::OpenPose,
            "release" | "pickle" | "pkl" | "voxelpose" => DetectionFormat::Release,
            "coco" | "mmpose" => DetectionFormat::Coco,
            "jsonl" | "sweeppose" => DetectionFormat::Jsonl,
            _ => {
                return Err(format!(
                    "unknown detection format '{s}' (known: auto, openpose, release, coco, jsonl)"
                ));
            }
        })
    }
}

/// The default cap on 2D poses in one view of one frame; raise it with
/// `--max-persons`.
pub const DEFAULT_MAX_PERSONS: usize = 1000;

/// Reader options.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionOptions {
    pub format: DetectionFormat,
    /// The detector's joint set; inferred from the joint count only when
    /// unambiguous (never for 25 joints).
    pub skeleton: Option<Skeleton>,
    /// Input camera names (folders, keys) -> rig camera names.
    pub camera_map: Vec<(String, String)>,
    /// COCO results: a pattern with `{camera}` and `{frame}` placeholders that
    /// each image's `file_name` (or `image_id`) must match.
    pub coco_pattern: Option<String>,
    /// Keep only these frame numbers.
    pub frames: Option<RangeInclusive<u64>>,
    /// More poses than this in one view of one frame is an error
    /// ([`DEFAULT_MAX_PERSONS`]): matching costs grow with its square.
    pub max_persons: usize,
    /// Cameras not started together: (rig camera name, frames): that camera's
    /// frame `n + frames` shows the first camera's frame `n` (as `sweeppose
    /// calibrate --sync` reports it); its views are shifted to match.
    pub time_offsets: Vec<(String, i64)>,
}

impl Default for DetectionOptions {
    fn default() -> Self {
        DetectionOptions {
            format: DetectionFormat::default(),
            skeleton: None,
            camera_map: Vec::new(),
            coco_pattern: None,
            frames: None,
            max_persons: DEFAULT_MAX_PERSONS,
            time_offsets: Vec::new(),
        }
    }
}

/// The error for a view with more poses than `max`.
pub(crate) fn too_many_persons(path: &Path, place: String, count: usize, max: usize) -> ReadError {
    ReadError::format(
        path,
        place,
        format!("{count} poses in one view; the cap is {max} (--max-persons raises it)"),
    )
}

/// Reads detections for a rig.
pub fn read_detections(
    path: &Path,
    rig: &Rig,
    options: &DetectionOptions,
) -> Result<Detections, ReadError> {
    let format = match options.format {
        DetectionFormat::Auto => detect_format(path)?,
        f => f,
    };
    let mut detections = match format {
        DetectionFormat::OpenPose => openpose::read(path, rig, options)?,
        DetectionFormat::Release => release::read(path, rig, options)?,
        DetectionFormat::Coco => coco::read(path, rig, options)?,
        DetectionFormat::Jsonl => jsonl::read(path, rig, options)?,
        DetectionFormat::Auto => unreachable!("detect_format never returns Auto"),
    };
    if let Some(range) = &options.frames {
        detections.frames.retain(|f| range.contains(&f.number));
        detections.source_frames.retain(|f| range.contains(&f.number));
    }
    if !options.time_offsets.is_empty() {
        let mut offsets = vec![0i64; rig.len()];
        for (name, d) in &options.time_offsets {
            let Some(c) = rig.camera_index(name) else {
                return Err(ReadError::format(
                    path,
                    format!("time offset of camera \"{name}\""),
                    format!("no such camera in the rig ({})", rig.names().join(", ")),
                ));
            };
            offsets[c] = *d;
        }
        detections.frames = shift_views(&detections.frames, &offsets);
        detections.source_frames = shift_views(&detections.source_frames, &offsets);
    }
    // `frames` and `source_frames` hold the same poses per view, so checking
    // one checks both.
    for frame in &detections.frames {
        for (c, view) in frame.views.iter().enumerate() {
            if view.len() > options.max_persons {
                let camera = rig.cameras.get(c).map_or("?", |cam| cam.name.as_str());
                let place = format!("frame {}, camera \"{camera}\"", frame.number);
                return Err(too_many_persons(path, place, view.len(), options.max_persons));
            }
        }
    }
    Ok(detections)
}

/// Decides the format from the path (folder, extension) and the first bytes.
pub fn detect_format(path: &Path) -> Result<DetectionFormat, ReadError> {
    if path.is_dir() {
        return Ok(DetectionFormat::OpenPose);
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "pkl" | "pickle" => return Ok(DetectionFormat::Release),
        "jsonl" | "ndjson" => return Ok(DetectionFormat::Jsonl),
        _ => {}
    }
    let bytes = super::read_bytes(path)?;
    let head = bytes.iter().copied().find(|b| !b.is_ascii_whitespace());
    match head {
        Some(b'[') => Ok(DetectionFormat::Coco),
        Some(b'{') => {
            // One JSON object per line is JSON Lines; one big object keyed
            // "{cam}_{frame}" is the release's dict.
            let text = String::from_utf8_lossy(&bytes);
            let first_line = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            if serde_json::from_str::<serde_json::Value>(first_line)
                .is_ok_and(|v| v.get("views").is_some() || v.get("frame").is_some())
            {
                Ok(DetectionFormat::Jsonl)
            } else {
                Ok(DetectionFormat::Release)
            }
        }
        Some(0x80) => Ok(DetectionFormat::Release),
        _ => Err(ReadError::format(
            path,
            "start of file",
            "unknown detection format (expected an OpenPose folder, a release .pkl/.json \
             dict, COCO results JSON or sweeppose JSON Lines); give --format",
        )),
    }
}

/// The joint set of a pose with `joints` joints: the user's if given (and the
/// count must fit it), else inferred when unambiguous.
pub fn resolve_skeleton(
    path: &Path,
    place: &str,
    given: Option<Skeleton>,
    joints: usize,
) -> Result<Skeleton, ReadError> {
    match given {
        Some(sk) if sk.joint_count() == joints => Ok(sk),
        Some(sk) => Err(ReadError::format(
            path,
            place.to_string(),
            format!("a pose has {joints} joints but --skeleton {sk} has {}", sk.joint_count()),
        )),
        None => Skeleton::infer_from_joint_count(joints)
            .map_err(|m| ReadError::format(path, place.to_string(), m)),
    }
}

/// Builds a COCO-17 pose from flat `(x, y, c)` triples of joint set `skeleton`.
/// The caller has checked `values.len() == 3 * skeleton.joint_count()`.
pub fn pose_from_triples(skeleton: Skeleton, values: &[f64]) -> Pose2d {
    to_coco17(skeleton, &source_pose_from_triples(values))
}

/// A pose in the input's own joint order from flat `(x, y, c)` triples (the
/// missing rule applied, nothing reordered).
pub fn source_pose_from_triples(values: &[f64]) -> Pose2d {
    Pose2d {
        keypoints: values.chunks_exact(3).map(|t| Keypoint2d::from_raw(t[0], t[1], t[2])).collect(),
    }
}

/// One pose of detector joint set `skeleton` in COCO-17 order.
fn to_coco17(skeleton: Skeleton, pose: &Pose2d) -> Pose2d {
    let keypoints = skeleton
        .to_coco17(&pose.keypoints)
        .expect("readers check the joint set and every pose's joint count before converting");
    Pose2d { keypoints }
}

/// The one conversion to COCO-17 of every reader: `source_frames` (poses of
/// detector joint set `source_skeleton`, as read) become
/// `Detections::frames`, pose for pose, and are kept beside them.
pub fn with_coco17_frames(
    source_frames: Vec<Frame>,
    source_skeleton: Skeleton,
    camera_map: Vec<(String, String)>,
) -> Detections {
    let frames = if source_skeleton == Skeleton::Coco17 {
        source_frames.clone()
    } else {
        source_frames
            .iter()
            .map(|f| {
                f.to_coco17(source_skeleton).expect(
                    "readers check the joint set and every pose's joint count before converting",
                )
            })
            .collect()
    };
    Detections { frames, source_skeleton, source_frames, camera_map }
}

/// The rig camera for an input camera name: through the user's map, then by
/// exact name. `None` when neither matches.
pub fn map_camera(rig: &Rig, options: &DetectionOptions, input_name: &str) -> Option<usize> {
    if let Some((_, to)) = options.camera_map.iter().find(|(from, _)| from == input_name) {
        return rig.camera_index(to);
    }
    rig.camera_index(input_name)
}

/// Collects per-(frame, camera) poses into sorted frames for the rig.
pub fn frames_from_map(
    rig: &Rig,
    by_frame: BTreeMap<u64, Vec<(usize, Vec<Pose2d>)>>,
) -> Vec<Frame> {
    by_frame
        .into_iter()
        .map(|(number, views)| {
            let mut frame = Frame::empty(number, rig.len());
            for (cam, poses) in views {
                frame.views[cam].extend(poses);
            }
            frame
        })
        .collect()
}

/// A serde error's message without serde_json's own " at line L column C"
/// suffix, for readers that place the error themselves.
pub(crate) fn bare_message(err: &impl fmt::Display) -> String {
    let text = err.to_string();
    match text.rfind(" at line ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// The error for an input camera the rig does not have.
pub(crate) fn unknown_camera(
    path: &Path,
    place: impl Into<super::Place>,
    rig: &Rig,
    options: &DetectionOptions,
    input_name: &str,
) -> ReadError {
    let mapped = options
        .camera_map
        .iter()
        .find(|(from, _)| from == input_name)
        .map(|(_, to)| format!(" (--camera-map sends it to \"{to}\")"))
        .unwrap_or_default();
    ReadError::format(
        path,
        place,
        format!(
            "camera \"{input_name}\"{mapped} is not in the rig (cameras: {}); \
             use --camera-map {input_name}=NAME",
            rig.names().join(", ")
        ),
    )
}

/// Shared by the readers' tests: rigs built in code (so that reader tests do
/// not depend on a calibration reader), temporary files, error checks.
#[cfg(test)]
pub(crate) mod test_support {
    use std::path::{Path, PathBuf};

    pub use sweeppose_core::test_support::rig_of as rig;

    /// A file under `../shared/data`, or `None` (with a note) where it is absent.
    pub use sweeppose_core::test_support::shared;

    pub use sweeppose_core::test_support::fixture;

    /// Writes `bytes` to a fresh file named `name` in a fresh folder.
    pub fn write_tmp(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        (dir, p)
    }

    /// Asserts that an error's text names the file and contains every `parts`.
    pub fn assert_err(err: &crate::ReadError, file: &Path, parts: &[&str]) {
        let text = err.to_string();
        assert!(
            text.contains(&file.display().to_string()),
            "expected the path {} in: {text}",
            file.display()
        );
        for p in parts {
            assert!(text.contains(p), "expected '{p}' in: {text}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::{fixture, rig};
    use super::*;

    fn body25b() -> DetectionOptions {
        DetectionOptions { skeleton: Some(Skeleton::Body25B), ..Default::default() }
    }

    /// `source_frames` mirror `frames` pose for pose, and converting a
    /// source pose gives the COCO-17 pose.
    fn assert_mirrored(det: &Detections) {
        assert_eq!(det.frames.len(), det.source_frames.len());
        let n = det.source_skeleton.joint_count();
        for (f, s) in det.frames.iter().zip(&det.source_frames) {
            assert_eq!(f.number, s.number);
            assert_eq!(f.views.len(), s.views.len());
            for (fv, sv) in f.views.iter().zip(&s.views) {
                assert_eq!(fv.len(), sv.len(), "frame {}", f.number);
                for (fp, sp) in fv.iter().zip(sv) {
                    assert_eq!(sp.keypoints.len(), n);
                    assert_eq!(
                        det.source_skeleton.to_coco17(&sp.keypoints).as_ref(),
                        Some(&fp.keypoints)
                    );
                }
            }
        }
    }

    #[test]
    fn body25b_source_frames_keep_every_joint_and_the_feet() {
        let p = fixture("openpose_pose2sim");
        let det = read_detections(&p, &rig(&["cam_01", "cam_02", "cam_03", "cam_04"]), &body25b())
            .unwrap();
        assert_eq!(det.source_skeleton, Skeleton::Body25B);
        assert_mirrored(&det);
        // BODY_25B's heels (21, 24) and neck (17) are in the source poses.
        let feet = det.source_frames.iter().flat_map(|f| f.views.iter().flatten()).filter(|p| {
            p.keypoints[21].is_present()
                && p.keypoints[24].is_present()
                && p.keypoints[17].is_present()
        });
        assert!(feet.count() > 0, "some pose sees the neck and both heels");
    }

    #[test]
    fn frame_range_applies_to_both_and_coco17_input_is_its_own_source() {
        let p = fixture("openpose_pose2sim");
        let cams = rig(&["cam_01", "cam_02", "cam_03", "cam_04"]);
        let det =
            read_detections(&p, &cams, &DetectionOptions { frames: Some(1..=1), ..body25b() })
                .unwrap();
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [1]);
        assert_mirrored(&det);
        // COCO-17 input: the two are equal.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.jsonl");
        let mut file = std::fs::File::create(&path).unwrap();
        jsonl::write(&mut file, &cams, &det.frames).unwrap();
        drop(file);
        let back = read_detections(&path, &cams, &DetectionOptions::default()).unwrap();
        assert_eq!(back.source_skeleton, Skeleton::Coco17);
        assert_eq!(back.source_frames, back.frames);
        assert_eq!(back.frames, det.frames);
    }
}
