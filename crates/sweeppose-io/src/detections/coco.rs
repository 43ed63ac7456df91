//! COCO keypoint-results JSON (mmpose, Detectron2 and the COCO evaluation
//! tools write it).
//!
//! Wire format: one list of detections, any order:
//!
//! ```text
//! [{"image_id": 12 | "12", "file_name": "cam0/000012.jpg", "category_id": 1,
//!   "keypoints": [x0, y0, v0, x1, y1, v1, ...], "score": 0.93}, ...]
//! ```
//!
//! * Results carry no camera or frame, so `--coco-pattern` (required) says
//!   how to read them from each entry's `file_name`, or from its `image_id`
//!   as a string when there is no `file_name`: a pattern such as
//!   `{camera}/{frame}.jpg` or `cam{camera}_{frame}.png` must match the
//!   **whole** name; `{camera}` is any non-empty text without `/`, `{frame}`
//!   a run of digits, everything else literal. An entry that does not match
//!   is an error naming its index.
//! * `keypoints` is flat `(x, y, v)` per joint; `v` is used as the joint's
//!   confidence (results files put the detector's joint score there), `v <= 0`
//!   is missing. The joint set is `--skeleton` or inferred from the count when
//!   unambiguous. `category_id` and `score` are not used.

use super::{
    DetectionOptions, bare_message, frames_from_map, map_camera, resolve_skeleton,
    source_pose_from_triples, unknown_camera, with_coco17_frames,
};
use crate::{ReadError, parse_json, read_text};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use sweeppose_core::pose::{Detections, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

#[derive(Deserialize)]
struct Entry {
    image_id: serde_json::Value,
    #[serde(default)]
    file_name: Option<String>,
    keypoints: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
enum Segment {
    Literal(String),
    Camera,
    Frame,
}

/// A compiled `--coco-pattern`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    segments: Vec<Segment>,
}

impl Pattern {
    /// Compiles a pattern; it must hold `{camera}` and `{frame}` once each.
    pub fn parse(pattern: &str) -> Result<Pattern, String> {
        let mut segments = Vec::new();
        let mut rest = pattern;
        let mut literal = String::new();
        while !rest.is_empty() {
            if let Some(r) = rest.strip_prefix("{camera}") {
                segments.push(Segment::Literal(std::mem::take(&mut literal)));
                segments.push(Segment::Camera);
                rest = r;
            } else if let Some(r) = rest.strip_prefix("{frame}") {
                segments.push(Segment::Literal(std::mem::take(&mut literal)));
                segments.push(Segment::Frame);
                rest = r;
            } else {
                let ch = rest.chars().next().expect("rest is not empty");
                if ch == '{' || ch == '}' {
                    return Err(format!(
                        "--coco-pattern '{pattern}': only {{camera}} and {{frame}} may be in braces"
                    ));
                }
                literal.push(ch);
                rest = &rest[ch.len_utf8()..];
            }
        }
        segments.push(Segment::Literal(literal));
        segments.retain(|s| !matches!(s, Segment::Literal(l) if l.is_empty()));
        for (what, seg) in [("{camera}", Segment::Camera), ("{frame}", Segment::Frame)] {
            let n = segments.iter().filter(|s| **s == seg).count();
            if n != 1 {
                return Err(format!(
                    "--coco-pattern '{pattern}' must hold {what} exactly once (it has {n})"
                ));
            }
        }
        Ok(Pattern { segments })
    }

    /// (camera, frame) of a name matching the whole pattern. Where several
    /// splits match, the longest frame and then the shortest camera win.
    pub fn matches(&self, name: &str) -> Option<(String, u64)> {
        let mut camera = None;
        let mut frame = None;
        if Self::walk(&self.segments, name, &mut camera, &mut frame) {
            Some((camera?.to_string(), frame?.parse().ok()?))
        } else {
            None
        }
    }

    fn walk<'n>(
        segs: &[Segment],
        name: &'n str,
        camera: &mut Option<&'n str>,
        frame: &mut Option<&'n str>,
    ) -> bool {
        let Some((first, rest)) = segs.split_first() else {
            return name.is_empty();
        };
        match first {
            Segment::Literal(l) => {
                name.strip_prefix(l.as_str()).is_some_and(|n| Self::walk(rest, n, camera, frame))
            }
            Segment::Camera => {
                let limit = name.find('/').unwrap_or(name.len());
                for (i, ch) in name[..limit].char_indices() {
                    let end = i + ch.len_utf8();
                    if Self::walk(rest, &name[end..], camera, frame) {
                        *camera = Some(&name[..end]);
                        return true;
                    }
                }
                false
            }
            Segment::Frame => {
                let digits = name.bytes().take_while(u8::is_ascii_digit).count();
                // Greedy: a frame number is the whole digit run where it can be.
                for end in (1..=digits).rev() {
                    if Self::walk(rest, &name[end..], camera, frame) {
                        *frame = Some(&name[..end]);
                        return true;
                    }
                }
                false
            }
        }
    }
}

pub fn read(path: &Path, rig: &Rig, options: &DetectionOptions) -> Result<Detections, ReadError> {
    let pattern_text = options.coco_pattern.as_deref().ok_or_else(|| {
        ReadError::format(
            path,
            "whole file",
            "COCO results name images, not cameras and frames: give --coco-pattern, \
             e.g. '{camera}/{frame}.jpg' or 'cam{camera}_{frame}.png'",
        )
    })?;
    let pattern =
        Pattern::parse(pattern_text).map_err(|m| ReadError::format(path, "--coco-pattern", m))?;
    let text = read_text(path)?;
    let entries: Vec<serde_json::Value> = parse_json(path, &text)?;
    let mut by_frame: BTreeMap<u64, Vec<(usize, Vec<Pose2d>)>> = BTreeMap::new();
    let mut camera_map: Vec<(String, String)> = Vec::new();
    let mut source: Option<(Skeleton, usize)> = None;
    for (i, value) in entries.into_iter().enumerate() {
        let place = format!("entry {i}");
        let entry: Entry = serde_json::from_value(value)
            .map_err(|e| ReadError::format(path, place.clone(), bare_message(&e)))?;
        let name = match (&entry.file_name, &entry.image_id) {
            (Some(f), _) => f.clone(),
            (None, serde_json::Value::String(s)) => s.clone(),
            (None, serde_json::Value::Number(n)) => n.to_string(),
            (None, other) => {
                return Err(ReadError::format(
                    path,
                    place,
                    format!("image_id is {other}, expected an integer or a string"),
                ));
            }
        };
        let (camera, frame) = pattern.matches(&name).ok_or_else(|| {
            ReadError::format(
                path,
                place.clone(),
                format!("image name \"{name}\" does not match --coco-pattern '{pattern_text}'"),
            )
        })?;
        let cam = map_camera(rig, options, &camera).ok_or_else(|| {
            unknown_camera(path, format!("{place} (\"{name}\")"), rig, options, &camera)
        })?;
        if !camera_map.iter().any(|(f, _)| *f == camera) {
            camera_map.push((camera.clone(), rig.cameras[cam].name.clone()));
        }
        if !entry.keypoints.len().is_multiple_of(3) {
            return Err(ReadError::format(
                path,
                place,
                format!(
                    "keypoints has {} values, not a multiple of 3 (x, y, v per joint)",
                    entry.keypoints.len()
                ),
            ));
        }
        let sk = resolve_skeleton(path, &place, options.skeleton, entry.keypoints.len() / 3)?;
        match source {
            Some((first, at)) if first != sk => {
                return Err(ReadError::format(
                    path,
                    place,
                    format!(
                        "this pose is {sk} but entry {at} is {first}; one file holds one joint set"
                    ),
                ));
            }
            Some(_) => {}
            None => source = Some((sk, i)),
        }
        let pose = source_pose_from_triples(&entry.keypoints);
        let views = by_frame.entry(frame).or_default();
        match views.iter_mut().find(|(c, _)| *c == cam) {
            Some((_, poses)) => poses.push(pose),
            None => views.push((cam, vec![pose])),
        }
    }
    camera_map.sort_by_key(|(_, to)| rig.camera_index(to));
    Ok(with_coco17_frames(
        frames_from_map(rig, by_frame),
        source.map(|(s, _)| s).or(options.skeleton).unwrap_or(Skeleton::Coco17),
        camera_map,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::test_support::{assert_err, rig, write_tmp};
    use sweeppose_core::skeleton::coco;

    fn with_pattern(p: &str) -> DetectionOptions {
        DetectionOptions { coco_pattern: Some(p.to_string()), ..Default::default() }
    }

    fn kps(n: usize, x: f64) -> Vec<f64> {
        (0..n).flat_map(|j| [x + j as f64, 1.0, 0.9]).collect()
    }

    #[test]
    fn pattern_matching() {
        let p = Pattern::parse("{camera}/{frame}.jpg").unwrap();
        assert_eq!(p.matches("cam0/000012.jpg"), Some(("cam0".into(), 12)));
        assert_eq!(p.matches("a/b/1.jpg"), None);
        assert_eq!(p.matches("cam0/12.png"), None);
        assert_eq!(p.matches("/12.jpg"), None);
        let p = Pattern::parse("cam{camera}_{frame}.png").unwrap();
        assert_eq!(p.matches("cam2_7.png"), Some(("2".into(), 7)));
        assert_eq!(p.matches("cam_a_b_7.png"), Some(("_a_b".into(), 7)));
        let p = Pattern::parse("{frame}{camera}").unwrap();
        assert_eq!(p.matches("0012x"), Some(("x".into(), 12)));
        assert_eq!(p.matches("0012"), Some(("2".into(), 1)));
        assert!(Pattern::parse("{frame}.jpg").is_err());
        assert!(Pattern::parse("{camera}{camera}{frame}").is_err());
        assert!(Pattern::parse("{cam}/{frame}").is_err());
    }

    #[test]
    fn results_by_file_name_and_image_id() {
        let r = rig(&["0", "1"]);
        let text = serde_json::json!([
            {"image_id": 5, "file_name": "cam1_0007.jpg", "category_id": 1, "keypoints": kps(17, 10.0), "score": 0.9},
            {"image_id": 6, "file_name": "cam0_0003.jpg", "category_id": 1, "keypoints": kps(17, 20.0), "score": 0.8},
            {"image_id": 6, "file_name": "cam1_0007.jpg", "keypoints": kps(17, 30.0), "score": 0.7},
        ])
        .to_string();
        let (_d, p) = write_tmp("res.json", text.as_bytes());
        let det = read(&p, &r, &with_pattern("cam{camera}_{frame}.jpg")).unwrap();
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [3, 7]);
        assert_eq!(det.frames[1].views[1].len(), 2);
        assert_eq!(det.frames[1].views[1][1].keypoints[0].x, 30.0);
        let text = serde_json::json!([
            {"image_id": "1_0042", "keypoints": kps(18, 0.0), "score": 0.9},
            {"image_id": 42, "keypoints": kps(18, 0.0), "score": 0.9},
        ])
        .to_string();
        let (_d, p) = write_tmp("res.json", text.as_bytes());
        let err = read(&p, &r, &with_pattern("{camera}_{frame}")).unwrap_err();
        assert_err(&err, &p, &["entry 1", "\"42\" does not match"]);
        let text =
            serde_json::json!([{"image_id": "1_0042", "keypoints": kps(18, 0.0)}]).to_string();
        let (_d, p) = write_tmp("res.json", text.as_bytes());
        let det = read(&p, &r, &with_pattern("{camera}_{frame}")).unwrap();
        assert_eq!(det.source_skeleton, Skeleton::OpenPoseCoco18);
        // COCO-18 puts the left shoulder at index 5 too, and the neck at 1.
        assert_eq!(det.frames[0].views[1][0].keypoints[coco::LEFT_SHOULDER].x, 5.0);
        assert_eq!(det.frames[0].views[1][0].keypoints[coco::RIGHT_SHOULDER].x, 2.0);
    }

    #[test]
    fn missing_pattern_is_a_clear_error() {
        let (_d, p) = write_tmp("res.json", b"[]");
        let err = read(&p, &rig(&["0"]), &DetectionOptions::default()).unwrap_err();
        assert_err(&err, &p, &["--coco-pattern", "{camera}"]);
        let err = read(&p, &rig(&["0"]), &with_pattern("{frame}.jpg")).unwrap_err();
        assert_err(&err, &p, &["--coco-pattern", "{camera} exactly once"]);
    }

    #[test]
    fn broken_results_name_file_and_place() {
        let good = serde_json::json!([
            {"image_id": 1, "file_name": "0/1.jpg", "keypoints": kps(17, 1.0), "score": 1.0},
            {"image_id": 2, "file_name": "0/2.jpg", "keypoints": kps(17, 1.0), "score": 1.0},
        ])
        .to_string();
        let cases: Vec<(String, Vec<&str>)> = vec![
            (good[..50].to_string(), vec!["line 1, column", "EOF"]),
            (good.replace("\"0/2.jpg\"", "\"9/2.jpg\""), vec!["entry 1", "camera \"9\"", "not in the rig"]),
            (good.replace("\"0/2.jpg\"", "\"0/x.jpg\""), vec!["entry 1", "does not match"]),
            (good.replace("\"0/2.jpg\"", "2"), vec!["entry 1", "invalid type"]),
            (good.replacen("\"keypoints\"", "\"kp\"", 1), vec!["entry 0", "missing field `keypoints`"]),
            (
                serde_json::json!([{"image_id": 1, "file_name": "0/1.jpg", "keypoints": vec![1.0; 50]}])
                    .to_string(),
                vec!["entry 0", "50 values, not a multiple of 3"],
            ),
            (
                serde_json::json!([{"image_id": 1, "file_name": "0/1.jpg", "keypoints": kps(25, 1.0)}]).to_string(),
                vec!["entry 0", "--skeleton body25b"],
            ),
            (
                serde_json::json!([
                    {"image_id": 1, "file_name": "0/1.jpg", "keypoints": kps(17, 1.0)},
                    {"image_id": 1, "file_name": "0/1.jpg", "keypoints": kps(26, 1.0)}
                ]).to_string(),
                vec!["entry 1", "halpe26", "entry 0 is coco17"],
            ),
            ("{\"a\": 1}".to_string(), vec!["line 1, column"]),
        ];
        for (text, parts) in cases {
            let (_d, p) = write_tmp("res.json", text.as_bytes());
            let err = read(&p, &rig(&["0"]), &with_pattern("{camera}/{frame}.jpg")).unwrap_err();
            assert_err(&err, &p, &parts);
        }
    }
}
