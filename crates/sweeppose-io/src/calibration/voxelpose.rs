//! VoxelPose / PlaneSweepPose calibration JSON (Shelf, Campus).
//!
//! Wire format: one object per camera, keyed by its name (`"0"`, `"1"`, ...):
//! `R` 3x3 (camera from world), `T` 3x1 nested list = **camera centre in world
//! mm**, `fx fy cx cy` pixels, `k` 3x1 radial and `p` 2x1 tangential
//! distortion. `x_cam = R (X - T)`. Cameras keep the file's key order.
//!
//! The format has no image size. [`CalibrationOptions::image_size`] gives it;
//! else an optional `resolution: [w, h]` per camera (Panoptic's name for it;
//! sweeppose's writer adds it, and VoxelPose's loaders pass extra keys by);
//! otherwise the benchmark files are known by name (`calibration_shelf.json`:
//! 1032x776, `calibration_campus.json`: 360x288), and anything else gets
//! `(2 cx, 2 cy)` rounded up, with a note saying so.

use super::{Calibration, CalibrationFormat, CalibrationOptions, image_side};
use crate::{ReadError, check_finite, parse_json, read_text};
use nalgebra::{Matrix3, Point3};
use serde::Deserialize;
use std::path::Path;
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;

#[derive(Deserialize)]
struct FileCamera {
    #[serde(rename = "R")]
    r: Vec<Vec<f64>>,
    #[serde(rename = "T")]
    t: Vec<Vec<f64>>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    #[serde(default)]
    k: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    p: Option<Vec<Vec<f64>>>,
    /// `[width, height]` px; not in the benchmark files.
    #[serde(default)]
    resolution: Option<Vec<f64>>,
}

/// Image sizes of the benchmark calibrations, known by file name.
const KNOWN_SIZES: [(&str, (u32, u32)); 2] =
    [("calibration_shelf.json", (1032, 776)), ("calibration_campus.json", (360, 288))];

/// Flattens a nested list (`[[a], [b]]` or `[a, b]`) and checks its length.
fn flat(
    path: &Path,
    place: &str,
    field: &str,
    v: &[Vec<f64>],
    len: usize,
) -> Result<Vec<f64>, ReadError> {
    let out: Vec<f64> = v.iter().flatten().copied().collect();
    if out.len() != len {
        return Err(ReadError::format(
            path,
            place.to_string(),
            format!("field \"{field}\" has {} numbers, expected {len}", out.len()),
        ));
    }
    check_finite(path, place, field, &out)?;
    Ok(out)
}

pub fn read(path: &Path, options: &CalibrationOptions) -> Result<Calibration, ReadError> {
    parse(path, &read_text(path)?, options)
}

/// [`read`] of text already in memory; `path` names it in errors (and its
/// file name picks a known image size, as for a file).
pub fn parse(
    path: &Path,
    text: &str,
    options: &CalibrationOptions,
) -> Result<Calibration, ReadError> {
    // serde_json's `preserve_order` keeps the file's camera order.
    let entries: serde_json::Map<String, serde_json::Value> = parse_json(path, text)?;
    let mut notes = Vec::new();
    let file_name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let known_size = KNOWN_SIZES.iter().find(|(n, _)| *n == file_name).map(|(_, s)| *s);
    let mut cameras = Vec::with_capacity(entries.len());
    for (name, value) in &entries {
        let place = format!("camera \"{name}\"");
        let fc: FileCamera = serde_json::from_value(value.clone())
            .map_err(|e| ReadError::format(path, place.clone(), e.to_string()))?;
        let r = flat(path, &place, "R", &fc.r, 9)?;
        let t = flat(path, &place, "T", &fc.t, 3)?;
        let k = match &fc.k {
            Some(k) => flat(path, &place, "k", k, 3)?,
            None => vec![0.0; 3],
        };
        let p = match &fc.p {
            Some(p) => flat(path, &place, "p", p, 2)?,
            None => vec![0.0; 2],
        };
        check_finite(path, &place, "fx, fy, cx, cy", &[fc.fx, fc.fy, fc.cx, fc.cy])?;
        let resolution = match &fc.resolution {
            Some(r) if r.len() == 2 => Some((
                image_side(path, &place, "resolution", r[0])?,
                image_side(path, &place, "resolution", r[1])?,
            )),
            Some(r) => {
                return Err(ReadError::format(
                    path,
                    place,
                    format!("field \"resolution\" has {} numbers, expected 2", r.len()),
                ));
            }
            None => None,
        };
        // The caller's size wins over the file's, which wins over a known name.
        let (width, height) = match options.image_size.or(resolution).or(known_size) {
            Some(s) => s,
            None => {
                let s =
                    ((2.0 * fc.cx).ceil().max(1.0) as u32, (2.0 * fc.cy).ceil().max(1.0) as u32);
                notes.push(format!(
                    "camera \"{name}\": the file has no image size; assumed {}x{} from the \
                     principal point (give --image-size WxH to set it)",
                    s.0, s.1
                ));
                s
            }
        };
        cameras.push(Camera {
            name: name.clone(),
            width,
            height,
            fx: fc.fx,
            fy: fc.fy,
            cx: fc.cx,
            cy: fc.cy,
            skew: 0.0,
            distortion: Distortion::BrownConrady {
                k1: k[0],
                k2: k[1],
                k3: k[2],
                p1: p[0],
                p2: p[1],
            },
            rotation: Matrix3::from_row_slice(&r),
            center: Point3::new(t[0], t[1], t[2]),
        });
    }
    Ok(Calibration { rig: Rig::new(cameras), format: CalibrationFormat::VoxelPose, notes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::read_calibration;
    use std::io::Write;

    use sweeppose_core::test_support::shared;

    #[test]
    fn shelf_camera_0_centre() {
        let Some(p) = shared("calibration/voxelpose/calibration_shelf.json") else {
            return;
        };
        let cal = read_calibration(&p, &CalibrationOptions::default()).unwrap();
        assert_eq!(cal.format, CalibrationFormat::VoxelPose);
        assert_eq!(cal.rig.len(), 5);
        let c0 = &cal.rig.cameras[0];
        assert_eq!(c0.name, "0");
        assert!((c0.center - Point3::new(-1586.45, -2109.47, 1104.21)).norm() < 0.01);
        assert_eq!((c0.width, c0.height), (1032, 776));
        assert!(cal.notes.is_empty());
    }

    fn write_tmp(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    const GOOD: &str = r#"{"a": {"R": [[1,0,0],[0,1,0],[0,0,1]], "T": [[0],[0],[-3000]],
        "fx": 1000, "fy": 1000, "cx": 500, "cy": 400, "k": [[0],[0],[0]], "p": [[0],[0]]}}"#;

    #[test]
    fn unknown_size_is_estimated_with_a_note() {
        let f = write_tmp(GOOD);
        let cal = read(f.path(), &CalibrationOptions::default()).unwrap();
        assert_eq!((cal.rig.cameras[0].width, cal.rig.cameras[0].height), (1000, 800));
        assert_eq!(cal.notes.len(), 1);
    }

    #[test]
    fn broken_files_name_file_and_place() {
        let cases = [
            (GOOD.replace("\"fx\": 1000,", ""), "camera \"a\""),
            (GOOD.replace("[[0],[0],[-3000]]", "[[0],[0]]"), "\"T\""),
            (GOOD.replace("\"fy\": 1000", "\"fy\": \"x\""), "camera \"a\""),
            (GOOD[..60].to_string(), "line"),
            (GOOD.replace("[0,0,1]]", "[0,0,NaN]]"), "line"),
            (GOOD.replace("[0,1,0]", "[0,2,0]"), "rotation"),
        ];
        for (text, expect) in cases {
            let f = write_tmp(&text);
            let opts =
                CalibrationOptions { format: CalibrationFormat::VoxelPose, ..Default::default() };
            let err = read_calibration(f.path(), &opts).unwrap_err().to_string();
            assert!(err.contains(&f.path().display().to_string()), "{err}");
            assert!(err.contains(expect), "expected '{expect}' in: {err}");
        }
    }
}
