//! The release's 2D detections: `pred_*_maskrcnn_hrnet_coco.pkl`, or the same
//! dict written as JSON.
//!
//! Wire format: one dict keyed `"{camera}_{frame}"` (the camera part is the
//! rig's camera name; the key is split at its **last** underscore), each
//! value a list of detections `{"pred": (J, 3) array of [x, y, score], ...}`
//! in pixels, COCO-17 joint order (another detector set with `--skeleton`).
//! Other fields of a detection are ignored.
//!
//! ```text
//! pickle: collections.defaultdict {'0_350': [{'pred': ndarray (17, 3) float64}, ...], ...}
//! JSON:   {"0_350": [{"pred": [[x, y, s], ... 17]}, ...], ...}
//! ```
//!
//! * Which one: a file starting with the pickle PROTO byte `0x80` is a
//!   pickle, anything else is read as JSON.
//! * Arrays: numpy ndarrays of float64 or float32, either byte order, C or
//!   Fortran order, shape (J, 3), decoded by [`crate::numpy_pickle`] (which
//!   says how the element type and byte order are told, and why integer
//!   arrays are refused); a plain nested list also works.
//! * serde-pickle cannot add items to a `defaultdict` (it does not know the
//!   class), so the reader rewrites the one `defaultdict(...)` construction at
//!   the start of the stream into an empty dict before parsing.
//! * Pickle protocol 5 stores numpy arrays through `PickleBuffer`s, whose data
//!   serde-pickle drops: such a file is refused (re-save with protocol 4).
//! * A key for a camera the rig lacks is an error naming it, **unless its
//!   list is empty**: the mmpose Campus fixture has empty keys `3_*`, `4_*`
//!   for the 3-camera Campus rig, and an empty list carries no detection that
//!   could be lost. A key with an empty list for a rig camera still makes its
//!   frame exist (with no poses).

use super::{
    DetectionOptions, bare_message, frames_from_map, map_camera, source_pose_from_triples,
    unknown_camera, with_coco17_frames,
};
use crate::numpy_pickle::{self, Arrays, kind};
use crate::{ReadError, read_bytes};
use serde_pickle::{HashableValue, Value};
use std::collections::BTreeMap;
use std::path::Path;
use sweeppose_core::pose::{Detections, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

/// One dict entry: its key and, per detection, flat `(x, y, s)` values with
/// the joint count.
struct Entry {
    key: String,
    detections: Vec<(usize, Vec<f64>)>,
}

// Pickle opcodes the defaultdict rewrite needs.
const PROTO: u8 = 0x80;
const FRAME: u8 = 0x95;
const GLOBAL: u8 = b'c';
const STACK_GLOBAL: u8 = 0x93;
const SHORT_BINUNICODE: u8 = 0x8c;
const BINUNICODE: u8 = b'X';
const BINPUT: u8 = b'q';
const LONG_BINPUT: u8 = b'r';
const MEMOIZE: u8 = 0x94;
const EMPTY_TUPLE: u8 = b')';
const TUPLE1: u8 = 0x85;
const NONE: u8 = b'N';
const REDUCE: u8 = b'R';
const EMPTY_DICT: u8 = b'}';
const POP: u8 = b'0';

/// A cursor over the opening opcodes of a pickle. Every method returns
/// `None` where the bytes are not what it expects, and the rewrite is then
/// simply not done.
struct Ops<'a> {
    b: &'a [u8],
    pos: usize,
    /// The memo opcodes skipped, as byte ranges, in order.
    memo_ops: Vec<std::ops::Range<usize>>,
}

impl Ops<'_> {
    fn byte(&mut self) -> Option<u8> {
        let v = *self.b.get(self.pos)?;
        self.pos += 1;
        Some(v)
    }

    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.b.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    fn line(&mut self) -> Option<&[u8]> {
        let n = self.b.get(self.pos..)?.iter().position(|&c| c == b'\n')?;
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n + 1;
        Some(s)
    }

    fn skip_memo(&mut self) {
        loop {
            let start = self.pos;
            let len = match self.b.get(self.pos) {
                Some(&BINPUT) => 2,
                Some(&LONG_BINPUT) => 5,
                Some(&MEMOIZE) => 1,
                _ => return,
            };
            if self.take(len).is_none() {
                return;
            }
            self.memo_ops.push(start..self.pos);
        }
    }

    fn string(&mut self) -> Option<Vec<u8>> {
        let s = match self.byte()? {
            SHORT_BINUNICODE => {
                let n = self.byte()? as usize;
                self.take(n)?.to_vec()
            }
            BINUNICODE => {
                let n = u32::from_le_bytes(self.take(4)?.try_into().ok()?) as usize;
                self.take(n)?.to_vec()
            }
            _ => return None,
        };
        self.skip_memo();
        Some(s)
    }

    /// A global reference, `GLOBAL` or `STACK_GLOBAL` form: (module, name).
    fn global(&mut self) -> Option<(Vec<u8>, Vec<u8>)> {
        let names = if self.b.get(self.pos) == Some(&GLOBAL) {
            self.pos += 1;
            let module = self.line()?.to_vec();
            (module, self.line()?.to_vec())
        } else {
            let module = self.string()?;
            let name = self.string()?;
            if self.byte()? != STACK_GLOBAL {
                return None;
            }
            (module, name)
        };
        self.skip_memo();
        Some(names)
    }
}

/// Replaces a leading `collections.defaultdict(factory)` by an empty dict
/// (see the module doc); other streams come back unchanged. Each memo opcode
/// inside the replaced span is kept, applied to a throwaway `None`, because
/// `MEMOIZE` numbers entries by count and later references must still match.
fn rewrite_defaultdict(b: &[u8]) -> Option<Vec<u8>> {
    let mut ops = Ops { b, pos: 0, memo_ops: Vec::new() };
    if ops.byte()? != PROTO {
        return None;
    }
    ops.byte()?;
    if ops.b.get(ops.pos) == Some(&FRAME) {
        ops.take(9)?;
    }
    let start = ops.pos;
    let (module, name) = ops.global()?;
    if module != b"collections" || name != b"defaultdict" {
        return None;
    }
    match ops.b.get(ops.pos)? {
        &EMPTY_TUPLE => ops.pos += 1,
        _ => {
            if ops.b.get(ops.pos) == Some(&NONE) {
                ops.pos += 1;
                ops.skip_memo();
            } else {
                ops.global()?;
            }
            if ops.byte()? != TUPLE1 {
                return None;
            }
        }
    }
    ops.skip_memo();
    if ops.byte()? != REDUCE {
        return None;
    }
    let mut out = Vec::with_capacity(b.len());
    out.extend_from_slice(&b[..start]);
    for r in &ops.memo_ops {
        out.push(NONE);
        out.extend_from_slice(&b[r.clone()]);
        out.push(POP);
    }
    out.push(EMPTY_DICT);
    out.extend_from_slice(&b[ops.pos..]);
    Some(out)
}

fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::F64(f) => Some(*f),
        Value::I64(i) => Some(*i as f64),
        _ => None,
    }
}

/// A (J, 3) array as flat row-major values and J, from a numpy ndarray
/// state tuple or a nested list.
fn decode_array(arrays: &Arrays, v: &Value) -> Result<(usize, Vec<f64>), String> {
    match v {
        Value::List(rows) | Value::Tuple(rows)
            if rows.iter().all(|r| matches!(r, Value::List(_) | Value::Tuple(_))) =>
        {
            let mut flat = Vec::with_capacity(rows.len() * 3);
            for (j, row) in rows.iter().enumerate() {
                let (Value::List(r) | Value::Tuple(r)) = row else {
                    unreachable!("checked above");
                };
                if r.len() != 3 {
                    return Err(format!(
                        "joint {j} has {} values, expected [x, y, score]",
                        r.len()
                    ));
                }
                for x in r {
                    flat.push(as_f64(x).ok_or_else(|| format!("joint {j} has a non-number"))?);
                }
            }
            Ok((rows.len(), flat))
        }
        Value::Tuple(_) => {
            let array = arrays.decode(v).map_err(|e| format!("\"pred\": {e}"))?;
            let [joints, 3] = array.shape[..] else {
                return Err(format!(
                    "the array has shape {:?}, expected (joints, 3) of [x, y, score]",
                    array.shape
                ));
            };
            Ok((joints, array.f64s()?))
        }
        Value::None => Err("\"pred\" is an object this reader does not know \
                            (expected a numpy array or a list of [x, y, score])"
            .to_string()),
        other => Err(format!(
            "\"pred\" is {}, expected a numpy array or a list of [x, y, score]",
            kind(other)
        )),
    }
}

fn read_pickle(path: &Path, bytes: &[u8]) -> Result<Vec<Entry>, ReadError> {
    if bytes.len() >= 2 && bytes[1] >= 5 {
        return Err(ReadError::format(
            path,
            "pickle header",
            format!(
                "pickle protocol {} stores numpy arrays in buffers this reader cannot see; \
                 re-save with protocol 4 or lower (pickle.dump(d, f, protocol=4))",
                bytes[1]
            ),
        ));
    }
    let rewritten = rewrite_defaultdict(bytes);
    let stream = rewritten.as_deref().unwrap_or(bytes);
    let opts = serde_pickle::DeOptions::new().replace_unresolved_globals();
    let top = serde_pickle::value_from_slice(stream, opts)
        .map_err(|e| ReadError::format(path, "pickle stream", e.to_string()))?;
    let arrays = Arrays::of(&top);
    let Value::Dict(dict) = top else {
        return Err(ReadError::format(
            path,
            "top level",
            format!("expected a dict keyed \"{{camera}}_{{frame}}\", found {}", kind(&top)),
        ));
    };
    let mut entries = Vec::with_capacity(dict.len());
    for (k, v) in dict {
        let key = match k {
            HashableValue::String(s) => s,
            HashableValue::Bytes(b) => String::from_utf8_lossy(&b).into_owned(),
            other => {
                return Err(ReadError::format(
                    path,
                    format!("key {other:?}"),
                    "keys must be strings \"{camera}_{frame}\"",
                ));
            }
        };
        let Value::List(list) = v else {
            return Err(ReadError::format(
                path,
                format!("key \"{key}\""),
                format!("expected a list of detections, found {}", kind(&v)),
            ));
        };
        let mut detections = Vec::with_capacity(list.len());
        for (i, det) in list.iter().enumerate() {
            let place = format!("key \"{key}\", detection {i}");
            let Value::Dict(d) = det else {
                return Err(ReadError::format(
                    path,
                    place,
                    format!("expected a dict with \"pred\", found {}", kind(det)),
                ));
            };
            let pred = numpy_pickle::dict_get(d, "pred")
                .ok_or_else(|| ReadError::format(path, place.clone(), "no \"pred\" field"))?;
            detections
                .push(decode_array(&arrays, pred).map_err(|m| ReadError::format(path, place, m))?);
        }
        entries.push(Entry { key, detections });
    }
    Ok(entries)
}

fn read_json(path: &Path, bytes: &[u8]) -> Result<Vec<Entry>, ReadError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        ReadError::format(
            path,
            format!("byte {}", e.valid_up_to()),
            "neither a pickle nor UTF-8 JSON text",
        )
    })?;
    #[derive(serde::Deserialize)]
    struct Det {
        pred: Vec<Vec<f64>>,
    }
    let dict: serde_json::Map<String, serde_json::Value> = crate::parse_json(path, text)?;
    let mut entries = Vec::with_capacity(dict.len());
    for (key, v) in dict {
        let dets: Vec<serde_json::Value> = serde_json::from_value(v)
            .map_err(|e| ReadError::format(path, format!("key \"{key}\""), bare_message(&e)))?;
        let mut detections = Vec::with_capacity(dets.len());
        for (i, d) in dets.into_iter().enumerate() {
            let place = format!("key \"{key}\", detection {i}");
            let d: Det = serde_json::from_value(d)
                .map_err(|e| ReadError::format(path, place.clone(), bare_message(&e)))?;
            if let Some(j) = d.pred.iter().position(|r| r.len() != 3) {
                return Err(ReadError::format(
                    path,
                    place,
                    format!("joint {j} has {} values, expected [x, y, score]", d.pred[j].len()),
                ));
            }
            detections.push((d.pred.len(), d.pred.concat()));
        }
        entries.push(Entry { key, detections });
    }
    Ok(entries)
}

pub fn read(path: &Path, rig: &Rig, options: &DetectionOptions) -> Result<Detections, ReadError> {
    let bytes = read_bytes(path)?;
    let entries = if bytes.first() == Some(&PROTO) {
        read_pickle(path, &bytes)?
    } else {
        read_json(path, &bytes)?
    };
    let skeleton = options.skeleton.unwrap_or(Skeleton::Coco17);
    if !skeleton.is_detector_set() {
        return Err(ReadError::format(
            path,
            "whole file",
            format!("--skeleton {skeleton} is not a 2D detector joint set"),
        ));
    }
    let mut by_frame: BTreeMap<u64, Vec<(usize, Vec<Pose2d>)>> = BTreeMap::new();
    let mut camera_map: Vec<(String, String)> = Vec::new();
    for entry in entries {
        let place = format!("key \"{}\"", entry.key);
        let (camera, frame) = entry
            .key
            .rsplit_once('_')
            .and_then(|(c, f)| Some((c, f.parse::<u64>().ok()?)))
            .filter(|(c, _)| !c.is_empty())
            .ok_or_else(|| {
                ReadError::format(
                    path,
                    place.clone(),
                    "the key is not \"{camera}_{frame}\" with a frame number",
                )
            })?;
        let Some(cam) = map_camera(rig, options, camera) else {
            if entry.detections.is_empty() {
                continue;
            }
            return Err(unknown_camera(path, place, rig, options, camera));
        };
        if !camera_map.iter().any(|(f, _)| f == camera) {
            camera_map.push((camera.to_string(), rig.cameras[cam].name.clone()));
        }
        if options.frames.as_ref().is_some_and(|r| !r.contains(&frame)) {
            continue;
        }
        let mut poses = Vec::with_capacity(entry.detections.len());
        for (i, (joints, flat)) in entry.detections.iter().enumerate() {
            if *joints != skeleton.joint_count() {
                return Err(ReadError::format(
                    path,
                    format!("{place}, detection {i}"),
                    format!(
                        "\"pred\" has {joints} joints; the release's detections are {skeleton} \
                         ({} joints){}",
                        skeleton.joint_count(),
                        if options.skeleton.is_none() {
                            " (give --skeleton for another joint set)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            poses.push(source_pose_from_triples(flat));
        }
        by_frame.entry(frame).or_default().push((cam, poses));
    }
    camera_map.sort_by_key(|(_, to)| rig.camera_index(to));
    Ok(with_coco17_frames(frames_from_map(rig, by_frame), skeleton, camera_map))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::test_support::{assert_err, fixture, rig, shared, write_tmp};
    use sweeppose_core::pose::Keypoint2d;

    fn shelf_rig() -> Rig {
        rig(&["0", "1", "2", "3", "4"])
    }

    fn opts() -> DetectionOptions {
        DetectionOptions::default()
    }

    #[test]
    fn shelf_fixture_pickle() {
        let det = read(&fixture("shelf_pred.pkl"), &shelf_rig(), &opts()).unwrap();
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(det.source_skeleton, Skeleton::Coco17);
        for f in &det.frames {
            for v in &f.views {
                assert!((3..=5).contains(&v.len()), "{} poses", v.len());
                assert!(v.iter().all(|p| p.keypoints.len() == 17));
            }
        }
        // The first detection of "0_0" (checked with numpy): nose at
        // (656.0142822265625, 99.19988250732422), score 0.40978091955184937.
        let nose = det.frames[0].views[0][0].keypoints[0];
        assert_eq!(nose.x, 656.0142822265625);
        assert_eq!(nose.y, 99.19988250732422);
        assert_eq!(nose.confidence, 0.40978091955184937);
        assert_eq!(det.camera_map.len(), 5);
    }

    #[test]
    fn shared_shelf_pickle_equals_fixture() {
        let Some(p) = shared("mmpose-testdata/shelf/pred_shelf_maskrcnn_hrnet_coco.pkl") else {
            return;
        };
        let a = read(&p, &shelf_rig(), &opts()).unwrap();
        let b = read(&fixture("shelf_pred.pkl"), &shelf_rig(), &opts()).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn campus_empty_pickle_with_cameras_the_rig_lacks() {
        let Some(p) = shared("mmpose-testdata/campus/pred_campus_maskrcnn_hrnet_coco.pkl") else {
            return;
        };
        let det = read(&p, &rig(&["0", "1", "2"]), &opts()).unwrap();
        assert_eq!(det.frames.len(), 3);
        assert!(det.frames.iter().all(|f| f.pose_count() == 0));
        assert_eq!(det.camera_map.len(), 3);
    }

    #[test]
    fn campus_test_frames_json() {
        let Some(p) = shared("campus/pred_campus_maskrcnn_hrnet_coco.testframes.json") else {
            return;
        };
        let det = read(&p, &rig(&["0", "1", "2"]), &opts()).unwrap();
        // README §5a: 222 test frames, 1777 detections.
        assert_eq!(det.frames.len(), 222);
        assert_eq!(det.frames[0].number, 350);
        assert_eq!(det.frames.iter().map(|f| f.pose_count()).sum::<usize>(), 1777);
        let k = det.frames[0].views[0][0].keypoints[0];
        assert_eq!(
            (k.x, k.y, k.confidence),
            (202.67535400390625, 96.8448715209961, 0.9734370708465576)
        );
    }

    /// The synthetic pickles of `tests/data/release/` were written by numpy
    /// with poses x = j + s, y = 2 j + s, score 0.5.
    fn check_synthetic(det: &Detections) {
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [10, 11]);
        let p0 = &det.frames[0].views[0][0];
        let p1 = &det.frames[0].views[1][0];
        for j in 0..17 {
            let jf = j as f64;
            assert_eq!(p0.keypoints[j], Keypoint2d::from_raw(jf + 1.0, 2.0 * jf + 1.0, 0.5));
            assert_eq!(p1.keypoints[j], Keypoint2d::from_raw(jf + 2.0, 2.0 * jf + 2.0, 0.5));
        }
        assert!(det.frames[1].views.iter().all(Vec::is_empty));
    }

    #[test]
    fn protocol_4_defaultdict_list_float32_fortran() {
        let det = read(&fixture("release/p4_f32_fortran.pkl"), &rig(&["0", "1"]), &opts()).unwrap();
        check_synthetic(&det);
    }

    #[test]
    fn protocol_2_defaultdict() {
        let det = read(&fixture("release/p2.pkl"), &rig(&["0", "1"]), &opts()).unwrap();
        check_synthetic(&det);
    }

    #[test]
    fn big_endian_float64() {
        // One (17, 3) '>f8' array: x = j, y = 2 j, score 0.5.
        let det = read(&fixture("release/bigendian.pkl"), &rig(&["0"]), &opts()).unwrap();
        assert_eq!(det.frames.len(), 1);
        assert_eq!(det.frames[0].number, 1);
        let p = &det.frames[0].views[0][0];
        for j in 0..17 {
            let jf = j as f64;
            assert_eq!(p.keypoints[j], Keypoint2d::from_raw(jf, 2.0 * jf, 0.5), "joint {j}");
        }
    }

    #[test]
    fn plain_dict_of_lists() {
        let det = read(&fixture("release/plain_lists.pkl"), &rig(&["0"]), &opts()).unwrap();
        assert_eq!(det.frames[0].number, 3);
        assert_eq!(det.frames[0].views[0][0].keypoints[16].x, 17.0);
    }

    #[test]
    fn refused_pickles_say_why() {
        let cases: [(&str, &[&str]); 3] = [
            ("release/p5.pkl", &["pickle header", "protocol 5", "protocol=4"]),
            ("release/shape17x2.pkl", &["key \"0_1\", detection 0", "shape [17, 2]"]),
            ("release/int64.pkl", &["key \"0_1\", detection 0", "integer array"]),
        ];
        for (file, parts) in cases {
            let p = fixture(file);
            let err = read(&p, &rig(&["0"]), &opts()).unwrap_err();
            assert_err(&err, &p, parts);
        }
    }

    #[test]
    fn truncated_pickle_is_an_error() {
        let bytes = std::fs::read(fixture("shelf_pred.pkl")).unwrap();
        let (_d, p) = write_tmp("cut.pkl", &bytes[..bytes.len() / 2]);
        let err = read(&p, &shelf_rig(), &opts()).unwrap_err();
        assert_err(&err, &p, &["pickle stream"]);
    }

    #[test]
    fn unknown_camera_with_detections_is_an_error() {
        let p = fixture("shelf_pred.pkl");
        let err = read(&p, &rig(&["0", "1", "2"]), &opts()).unwrap_err();
        assert_err(&err, &p, &["key \"3_0\"", "camera \"3\"", "0, 1, 2"]);
    }

    #[test]
    fn broken_json_names_file_and_place() {
        let kp = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 17]).unwrap();
        let good = format!("{{\"0_5\": [{{\"pred\": {kp}}}]}}");
        let cases: Vec<(String, Vec<&str>)> = vec![
            (good[..40].to_string(), vec!["line 1, column", "EOF"]),
            (good.replace("0_5", "0-5"), vec!["key \"0-5\"", "{camera}_{frame}"]),
            (good.replace("0_5", "cam_x"), vec!["key \"cam_x\""]),
            (
                good.replace("\"pred\"", "\"p\""),
                vec!["key \"0_5\", detection 0", "missing field `pred`"],
            ),
            (
                good.replace("[1.0,2.0,0.5]]", "[1.0,2.0]]"),
                vec!["key \"0_5\", detection 0", "joint 16 has 2 values"],
            ),
            (
                good.replace(&kp, &serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 18]).unwrap()),
                vec!["key \"0_5\", detection 0", "18 joints", "coco17"],
            ),
            (good.replace("0_5", "7_5"), vec!["key \"7_5\"", "camera \"7\""]),
            (
                good.replace(": [{", ": {\"a\": [{").replace("}]}", "}]}}"),
                vec!["key \"0_5\"", "invalid type"],
            ),
            ("[1, 2]".to_string(), vec!["line 1, column"]),
        ];
        for (text, parts) in cases {
            let (_d, p) = write_tmp("pred.json", text.as_bytes());
            let err = read(&p, &rig(&["0"]), &opts()).unwrap_err();
            assert_err(&err, &p, &parts);
        }
    }

    #[test]
    fn key_splits_on_last_underscore() {
        let kp = serde_json::to_string(&vec![[1.0, 2.0, 0.5]; 17]).unwrap();
        let text = format!("{{\"cam_01_42\": [{{\"pred\": {kp}}}]}}");
        let (_d, p) = write_tmp("pred.json", text.as_bytes());
        let det = read(&p, &rig(&["cam_00", "cam_01"]), &opts()).unwrap();
        assert_eq!(det.frames[0].number, 42);
        assert_eq!(det.frames[0].views[1].len(), 1);
    }
}
