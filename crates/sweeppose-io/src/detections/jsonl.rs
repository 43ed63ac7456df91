//! sweeppose detection JSON Lines: the crate's own 2D detection format.
//!
//! Wire format: one frame per line, camera names as the rig names them,
//! pixels of the original (distorted) image:
//!
//! ```text
//! {"frame": 0, "skeleton": "coco17", "views": {"0": [{"keypoints": [[x, y, c], ...]}, ...], "2": [...]}}
//! ```
//!
//! * `frame`: the frame number (an integer >= 0); each frame at most once.
//! * `skeleton` (optional): the joint set of every pose on the line; without
//!   it `--skeleton` applies, and without that it is inferred from the joint
//!   count when unambiguous (never for 25 joints).
//! * `views`: camera name -> list of poses; a camera that is not listed has
//!   no detections in that frame. `keypoints` holds one `[x, y, c]` per joint;
//!   `c <= 0` (and `null` anywhere in a triple) means missing.
//! * Blank lines are skipped. Lines may come in any frame order.
//!
//! [`LineParser`] parses one line at a time (what `sweeppose stream` reads
//! from stdin); [`read`] runs it over a file. [`write`] writes COCO-17, one line per frame, only the cameras that have
//! poses, missing keypoints as `[0, 0, 0]`.

use super::{
    DetectionOptions, bare_message, frames_from_map, map_camera, resolve_skeleton, unknown_camera,
    with_coco17_frames,
};
use crate::{ReadError, read_text};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use sweeppose_core::pose::{Detections, Frame, Keypoint2d, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InLine<'a> {
    frame: u64,
    #[serde(default)]
    skeleton: Option<String>,
    /// Each camera's poses as the line's own text, in the line's order:
    /// parsed straight into poses, not through a tree of `Value`s first (a
    /// line of 2,000 poses read in a third of the time).
    #[serde(borrow)]
    views: InViews<'a>,
}

/// A line's `views` object, in its order, a camera's text unparsed.
struct InViews<'a>(Vec<(String, &'a serde_json::value::RawValue)>);

impl<'de: 'a, 'a> Deserialize<'de> for InViews<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Views;
        impl<'de> serde::de::Visitor<'de> for Views {
            type Value = InViews<'de>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object of camera names to lists of poses")
            }
            fn visit_map<M: serde::de::MapAccess<'de>>(
                self,
                mut map: M,
            ) -> Result<Self::Value, M::Error> {
                let mut views: Vec<(String, &'de serde_json::value::RawValue)> = Vec::new();
                // The names seen, so that a line of many cameras is not
                // checked pair by pair.
                let mut seen = std::collections::HashSet::new();
                while let Some((camera, poses)) =
                    map.next_entry::<String, &'de serde_json::value::RawValue>()?
                {
                    if !seen.insert(camera.clone()) {
                        return Err(serde::de::Error::custom(format!(
                            "camera \"{camera}\" appears twice in views"
                        )));
                    }
                    views.push((camera, poses));
                }
                Ok(InViews(views))
            }
        }
        d.deserialize_map(Views)
    }
}

#[derive(Deserialize)]
struct InPose {
    /// `null` stands for a value a writer could not represent (NaN); it
    /// becomes a missing keypoint.
    keypoints: Vec<Vec<Option<f64>>>,
}

#[derive(Serialize)]
struct OutPose {
    keypoints: Vec<[f64; 3]>,
}

#[derive(Serialize)]
struct OutLine {
    frame: u64,
    skeleton: &'static str,
    views: serde_json::Map<String, serde_json::Value>,
}

pub fn read(path: &Path, rig: &Rig, options: &DetectionOptions) -> Result<Detections, ReadError> {
    let text = read_text(path)?;
    let mut by_frame: BTreeMap<u64, Vec<(usize, Vec<Pose2d>)>> = BTreeMap::new();
    let mut frame_line: BTreeMap<u64, usize> = BTreeMap::new();
    let mut parser = LineParser::new(rig, options);
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let Some(line) = parser.parse_line_source(path, line_no, raw)? else { continue };
        if let Some(first) = frame_line.insert(line.frame, line_no) {
            return Err(ReadError::format(
                path,
                format!("line {line_no}"),
                format!("frame {} was already given on line {first}", line.frame),
            ));
        }
        by_frame.insert(line.frame, line.views);
    }
    Ok(with_coco17_frames(
        frames_from_map(rig, by_frame),
        parser.source_skeleton(),
        parser.camera_map().to_vec(),
    ))
}

/// One parsed line: its frame number and, per rig camera index given on the
/// line, the poses (COCO-17 from [`LineParser::parse_line`], the input's
/// joint set from [`LineParser::parse_line_source`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedLine {
    pub frame: u64,
    pub views: Vec<(usize, Vec<Pose2d>)>,
}

impl ParsedLine {
    /// The line as a frame of the rig (a camera not on the line has no poses).
    pub fn into_frame(self, rig: &Rig) -> Frame {
        let mut frame = Frame::empty(self.frame, rig.len());
        for (cam, poses) in self.views {
            frame.views[cam].extend(poses);
        }
        frame
    }
}

/// Parses lines one at a time (a file, or a stream on stdin) and keeps what
/// must agree across lines: one joint set per input, and the camera names
/// seen. A line that fails changes nothing, so a stream can go on after it.
pub struct LineParser<'a> {
    rig: &'a Rig,
    options: &'a DetectionOptions,
    /// The joint set of the first pose, with the line that set it.
    source: Option<(Skeleton, usize)>,
    camera_map: Vec<(String, String)>,
}

impl<'a> LineParser<'a> {
    pub fn new(rig: &'a Rig, options: &'a DetectionOptions) -> Self {
        LineParser { rig, options, source: None, camera_map: Vec::new() }
    }

    /// The joint set found so far (else `--skeleton`, else COCO-17).
    pub fn source_skeleton(&self) -> Skeleton {
        self.source.map(|(s, _)| s).or(self.options.skeleton).unwrap_or(Skeleton::Coco17)
    }

    /// Input camera names -> rig camera names, as used so far.
    pub fn camera_map(&self) -> &[(String, String)] {
        &self.camera_map
    }

    /// Parses line `line_no` (1-based) of `path` (the name errors give, such
    /// as `<stdin>`), its poses in COCO-17. `Ok(None)` for a blank line.
    pub fn parse_line(
        &mut self,
        path: &Path,
        line_no: usize,
        raw: &str,
    ) -> Result<Option<ParsedLine>, ReadError> {
        let Some(mut line) = self.parse_line_source(path, line_no, raw)? else { return Ok(None) };
        // One joint set per input: every pose of the line is of this one.
        let skeleton = self.source_skeleton();
        for (_, poses) in &mut line.views {
            for pose in poses.iter_mut() {
                *pose = super::to_coco17(skeleton, pose);
            }
        }
        Ok(Some(line))
    }

    /// [`LineParser::parse_line`] with the poses in the input's joint set
    /// ([`LineParser::source_skeleton`]), as read.
    pub fn parse_line_source(
        &mut self,
        path: &Path,
        line_no: usize,
        raw: &str,
    ) -> Result<Option<ParsedLine>, ReadError> {
        if raw.trim().is_empty() {
            return Ok(None);
        }
        let line: InLine = serde_json::from_str(raw).map_err(|e| {
            ReadError::format(
                path,
                format!("line {line_no}, column {}", e.column()),
                bare_message(&e),
            )
        })?;
        let line_skeleton = line_skeleton(path, line_no, line.skeleton.as_deref(), self.options)?;
        // Committed only when the whole line parses.
        let mut pending = Pending { source: self.source, new_cameras: Vec::new() };
        let mut views = Vec::with_capacity(line.views.0.len());
        for (camera, poses) in line.views.0 {
            views.push(self.view(path, line_no, &camera, poses, line_skeleton, &mut pending)?);
        }
        self.source = pending.source;
        self.camera_map.extend(pending.new_cameras);
        Ok(Some(ParsedLine { frame: line.frame, views }))
    }

    /// One camera's entry of line `line_no`: its rig camera index and its
    /// poses.
    fn view(
        &self,
        path: &Path,
        line_no: usize,
        camera: &str,
        poses: &serde_json::value::RawValue,
        line_skeleton: Option<Skeleton>,
        pending: &mut Pending,
    ) -> Result<(usize, Vec<Pose2d>), ReadError> {
        let (rig, options) = (self.rig, self.options);
        let place = |rest: &str| format!("line {line_no}, camera \"{camera}\"{rest}");
        let cam = map_camera(rig, options, camera)
            .ok_or_else(|| unknown_camera(path, place(""), rig, options, camera))?;
        let known = |(f, _): &(String, String)| f == camera;
        if !self.camera_map.iter().any(known) && !pending.new_cameras.iter().any(known) {
            pending.new_cameras.push((camera.to_string(), rig.cameras[cam].name.clone()));
        }
        let poses: Vec<InPose> = serde_json::from_str(poses.get())
            .map_err(|e| ReadError::format(path, place(""), bare_message(&e)))?;
        if poses.len() > options.max_persons {
            let n = poses.len();
            return Err(super::too_many_persons(path, place(""), n, options.max_persons));
        }
        let mut out = Vec::with_capacity(poses.len());
        for (p, pose) in poses.iter().enumerate() {
            let place = place(&format!(", person {p}"));
            let flat = flat_keypoints(path, &place, pose)?;
            let sk = resolve_skeleton(
                path,
                &place,
                line_skeleton.or(options.skeleton),
                pose.keypoints.len(),
            )?;
            pending.one_joint_set(path, place, sk, line_no)?;
            out.push(super::source_pose_from_triples(&flat));
        }
        Ok((cam, out))
    }
}

/// What a line adds to a [`LineParser`]'s state, committed only once the
/// whole line parses.
struct Pending {
    /// The joint set of the first pose, with the line that set it.
    source: Option<(Skeleton, usize)>,
    /// Camera names first seen on this line -> rig camera names.
    new_cameras: Vec<(String, String)>,
}

impl Pending {
    /// Checks that a pose (at `place`, on line `line_no`) of joint set `sk`
    /// agrees with the first one; the first one sets it.
    fn one_joint_set(
        &mut self,
        path: &Path,
        place: String,
        sk: Skeleton,
        line_no: usize,
    ) -> Result<(), ReadError> {
        match self.source {
            Some((first, first_line)) if first != sk => Err(ReadError::format(
                path,
                place,
                format!(
                    "this pose is {sk} but line {first_line} has {first}; \
                     one file holds one joint set"
                ),
            )),
            Some(_) => Ok(()),
            None => {
                self.source = Some((sk, line_no));
                Ok(())
            }
        }
    }
}

/// The joint set a line names in its `skeleton` field, which must be a 2D
/// detector's and agree with `--skeleton`.
fn line_skeleton(
    path: &Path,
    line_no: usize,
    name: Option<&str>,
    options: &DetectionOptions,
) -> Result<Option<Skeleton>, ReadError> {
    let Some(name) = name else { return Ok(None) };
    let sk: Skeleton =
        name.parse().map_err(|m: String| ReadError::format(path, format!("line {line_no}"), m))?;
    if !sk.is_detector_set() {
        return Err(ReadError::format(
            path,
            format!("line {line_no}"),
            format!(
                "skeleton \"{sk}\" is not a 2D detector joint set \
                 (coco17, coco18, body25, body25b, halpe26)"
            ),
        ));
    }
    if let Some(given) = options.skeleton.filter(|g| *g != sk) {
        return Err(ReadError::format(
            path,
            format!("line {line_no}"),
            format!("the line says skeleton \"{sk}\" but --skeleton {given} was given"),
        ));
    }
    Ok(Some(sk))
}

/// A pose's `[x, y, c]` triples, flat; `null` becomes NaN (missing).
fn flat_keypoints(path: &Path, place: &str, pose: &InPose) -> Result<Vec<f64>, ReadError> {
    let mut flat = Vec::with_capacity(pose.keypoints.len() * 3);
    for (k, kp) in pose.keypoints.iter().enumerate() {
        if kp.len() != 3 {
            return Err(ReadError::format(
                path,
                format!("{place}, keypoint {k}"),
                format!("expected [x, y, c], got {} numbers", kp.len()),
            ));
        }
        flat.extend(kp.iter().map(|v| v.unwrap_or(f64::NAN)));
    }
    Ok(flat)
}

/// JSON has no NaN or infinity; such a value can only be a bug upstream, and
/// writing it as missing keeps the file readable.
fn keypoint(k: &Keypoint2d) -> [f64; 3] {
    let k = Keypoint2d::from_raw(k.x, k.y, k.confidence);
    [k.x, k.y, k.confidence]
}

/// Writes frames as sweeppose detection JSON Lines.
pub fn write<W: std::io::Write>(out: &mut W, rig: &Rig, frames: &[Frame]) -> std::io::Result<()> {
    for frame in frames {
        let mut views = serde_json::Map::new();
        for (c, poses) in frame.views.iter().enumerate() {
            if poses.is_empty() {
                continue;
            }
            let camera = rig.cameras.get(c).ok_or_else(|| {
                std::io::Error::other(format!(
                    "frame {} has a view {c} but the rig has {} cameras",
                    frame.number,
                    rig.len()
                ))
            })?;
            let poses: Vec<OutPose> = poses
                .iter()
                .map(|p| OutPose { keypoints: p.keypoints.iter().map(keypoint).collect() })
                .collect();
            views.insert(camera.name.clone(), serde_json::to_value(poses)?);
        }
        let line = OutLine { frame: frame.number, skeleton: Skeleton::Coco17.name(), views };
        serde_json::to_writer(&mut *out, &line)?;
        out.write_all(b"\n")?;
    }
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::test_support::{assert_err, rig, write_tmp};

    fn pose(seed: f64) -> Pose2d {
        Pose2d {
            keypoints: (0..17)
                .map(|j| {
                    if j == 3 {
                        Keypoint2d::MISSING
                    } else {
                        Keypoint2d::from_raw(seed + j as f64, 2.0 * seed + 0.25, 0.5)
                    }
                })
                .collect(),
        }
    }

    fn opts() -> DetectionOptions {
        DetectionOptions::default()
    }

    #[test]
    fn write_then_read_gives_the_same_frames() {
        let r = rig(&["0", "1", "2"]);
        let mut f7 = Frame::empty(7, 3);
        f7.views[0] = vec![pose(1.0), pose(2.0)];
        f7.views[2] = vec![pose(3.5)];
        let f9 = Frame::empty(9, 3);
        let mut f12 = Frame::empty(12, 3);
        f12.views[1] = vec![pose(100.125)];
        let frames = vec![f7, f9, f12];
        let mut buf = Vec::new();
        write(&mut buf, &r, &frames).unwrap();
        let text = String::from_utf8(buf.clone()).unwrap();
        assert_eq!(text.lines().count(), 3);
        // Only cameras with poses are written.
        assert!(!text.lines().nth(1).unwrap().contains("\"0\""));
        let (_d, p) = write_tmp("d.jsonl", &buf);
        let back = read(&p, &r, &opts()).unwrap();
        assert_eq!(back.frames, frames);
        assert_eq!(back.source_skeleton, Skeleton::Coco17);
    }

    #[test]
    fn lines_in_any_order_with_blanks_and_other_joint_sets() {
        let body25b: Vec<[f64; 3]> = (0..25).map(|j| [j as f64, 10.0, 0.9]).collect();
        let kp = serde_json::to_string(&body25b).unwrap();
        let text = format!(
            "\n{{\"frame\": 5, \"skeleton\": \"body25b\", \"views\": {{\"b\": [{{\"keypoints\": {kp}}}]}}}}\n\n\
             {{\"frame\": 2, \"views\": {{}}}}\n"
        );
        let (_d, p) = write_tmp("d.jsonl", text.as_bytes());
        let r = rig(&["a", "b"]);
        let det = read(&p, &r, &opts()).unwrap();
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [2, 5]);
        assert_eq!(det.source_skeleton, Skeleton::Body25B);
        let p5 = &det.frames[1].views[1][0];
        assert_eq!(p5.keypoints.len(), 17);
        assert_eq!(p5.keypoints[16].x, 16.0);
    }

    #[test]
    fn body25b_lines_keep_their_joints_in_source_frames_and_parse_line_converts() {
        let body25b: Vec<[f64; 3]> = (0..25).map(|j| [j as f64, 10.0, 0.9]).collect();
        let kp = serde_json::to_string(&body25b).unwrap();
        let text = format!(
            "{{\"frame\": 5, \"skeleton\": \"body25b\", \"views\": {{\"b\": [{{\"keypoints\": {kp}}}]}}}}"
        );
        let (_d, p) = write_tmp("d.jsonl", text.as_bytes());
        let r = rig(&["a", "b"]);
        let det = read(&p, &r, &opts()).unwrap();
        let source = &det.source_frames[0].views[1][0];
        assert_eq!(source.keypoints.len(), 25);
        // BODY_25B's right heel (24) is kept, in place.
        assert_eq!((source.keypoints[24].x, source.keypoints[24].y), (24.0, 10.0));
        assert_eq!(det.frames[0].views[1][0].keypoints.len(), 17);
        // A stream's parser gives COCO-17, as `read`'s `frames`.
        let o = opts();
        let mut parser = LineParser::new(&r, &o);
        let line = parser.parse_line(&p, 1, &text).unwrap().unwrap();
        assert_eq!(line.into_frame(&r), det.frames[0]);
    }

    #[test]
    fn null_and_nonpositive_confidence_are_missing() {
        let mut kps: Vec<serde_json::Value> =
            (0..17).map(|j| serde_json::json!([j as f64, 1.0, 0.8])).collect();
        kps[0] = serde_json::json!([null, 1.0, 0.8]);
        kps[1] = serde_json::json!([1.0, 1.0, -0.5]);
        let line = serde_json::json!({"frame": 1, "views": {"a": [{"keypoints": kps}]}});
        let (_d, p) = write_tmp("d.jsonl", line.to_string().as_bytes());
        let det = read(&p, &rig(&["a"]), &opts()).unwrap();
        let k = &det.frames[0].views[0][0].keypoints;
        assert_eq!(k[0], Keypoint2d::MISSING);
        assert_eq!(k[1], Keypoint2d::MISSING);
        assert!(k[2].is_present());
    }

    #[test]
    fn broken_lines_name_file_line_and_place() {
        let kp17 = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 17]).unwrap();
        let kp25 = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 25]).unwrap();
        let good = format!("{{\"frame\": 0, \"views\": {{\"a\": [{{\"keypoints\": {kp17}}}]}}}}");
        let cases: Vec<(String, Vec<&str>)> = vec![
            (format!("{good}\n{{\"frame\": 1, \"views\": "), vec!["line 2, column", "EOF"]),
            (
                format!("{good}\n\n{}", good.replace("\"frame\": 0", "\"frame\": \"x\"")),
                vec!["line 3", "invalid type"],
            ),
            (good.replace("\"frame\": 0, ", ""), vec!["line 1", "missing field `frame`"]),
            (
                good.replace("\"a\"", "\"zz\""),
                vec!["line 1, camera \"zz\"", "not in the rig", "a, b"],
            ),
            (
                good.replace(&kp17, &kp25),
                vec!["line 1, camera \"a\", person 0", "--skeleton body25"],
            ),
            (
                good.replace("[1.0,2.0,0.5]]", "[1.0,2.0]]"),
                vec!["person 0, keypoint 16", "got 2 numbers"],
            ),
            (good.replace("[1.0,2.0,0.5]]", "[1.0,2.0,NaN]]"), vec!["line 1, column"]),
            (format!("{good}\n{good}"), vec!["line 2", "already given on line 1"]),
            (
                good.replace("\"views\"", "\"skeleton\": \"tum14\", \"views\""),
                vec!["line 1", "not a 2D detector joint set"],
            ),
            (
                good.replace("\"keypoints\"", "\"kp\""),
                vec!["line 1, camera \"a\"", "missing field `keypoints`"],
            ),
            // A camera given twice: neither is silently dropped.
            (
                good.replace("]}}", "], \"a\": []}}"),
                vec!["line 1, column", "camera \"a\" appears twice in views"],
            ),
        ];
        for (text, parts) in cases {
            let (_d, p) = write_tmp("broken.jsonl", text.as_bytes());
            let err = read(&p, &rig(&["a", "b"]), &opts()).unwrap_err();
            assert_err(&err, &p, &parts);
        }
    }

    #[test]
    fn line_skeleton_conflicting_with_option_is_an_error() {
        let kp = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 25]).unwrap();
        let text = format!(
            "{{\"frame\": 0, \"skeleton\": \"body25\", \"views\": {{\"a\": [{{\"keypoints\": {kp}}}]}}}}"
        );
        let (_d, p) = write_tmp("d.jsonl", text.as_bytes());
        let o = DetectionOptions { skeleton: Some(Skeleton::Body25B), ..opts() };
        let err = read(&p, &rig(&["a"]), &o).unwrap_err();
        assert_err(&err, &p, &["line 1", "--skeleton body25b"]);
    }

    #[test]
    fn a_failed_line_changes_nothing_and_the_parser_goes_on() {
        let r = rig(&["a", "b"]);
        let o = opts();
        let mut parser = LineParser::new(&r, &o);
        let kp = |n: usize| serde_json::to_string(&vec![[1.0, 2.0, 0.5]; n]).unwrap();
        let src = Path::new("<stdin>");
        let good =
            format!("{{\"frame\": 3, \"views\": {{\"b\": [{{\"keypoints\": {}}}]}}}}", kp(17));
        // The first pose is 18 joints (OpenPose COCO), the second line is broken:
        // neither may set the joint set.
        let bad = format!(
            "{{\"frame\": 1, \"views\": {{\"a\": [{{\"keypoints\": {}}}], \"zz\": []}}}}",
            kp(18)
        );
        let err = parser.parse_line(src, 1, &bad).unwrap_err().to_string();
        assert!(err.contains("<stdin>") && err.contains("line 1, camera \"zz\""), "{err}");
        assert!(parser.camera_map().is_empty());
        assert_eq!(parser.parse_line(src, 2, "  ").unwrap(), None);
        let line = parser.parse_line(src, 3, &good).unwrap().unwrap();
        assert_eq!(parser.source_skeleton(), Skeleton::Coco17);
        let frame = line.into_frame(&r);
        assert_eq!((frame.number, frame.views[0].len(), frame.views[1].len()), (3, 0, 1));
        assert_eq!(parser.camera_map(), [("b".to_string(), "b".to_string())]);
    }

    #[test]
    fn camera_map_renames_input_cameras() {
        let kp = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 17]).unwrap();
        let text = format!("{{\"frame\": 0, \"views\": {{\"left\": [{{\"keypoints\": {kp}}}]}}}}");
        let (_d, p) = write_tmp("d.jsonl", text.as_bytes());
        let o = DetectionOptions { camera_map: vec![("left".into(), "b".into())], ..opts() };
        let det = read(&p, &rig(&["a", "b"]), &o).unwrap();
        assert_eq!(det.frames[0].views[1].len(), 1);
        assert_eq!(det.camera_map, vec![("left".to_string(), "b".to_string())]);
    }
}
