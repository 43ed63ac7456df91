//! CMU Panoptic Studio calibration JSON (`calibration_<seq>.json`).
//!
//! Wire format: `{"calibDataSource": ..., "cameras": [...]}`; each camera has
//! `name` (`"00_03"` = HD panel 0 node 3), `type`, `resolution` `[w, h]` px,
//! `panel`, `node`, `K` 3x3 px, `distCoef` `[k1, k2, p1, p2, k3]`, `R` 3x3 and
//! `t` 3x1 in **centimetres**, world to camera: `x_cam = R X + t`. The world frame
//! is the dome's, with **y pointing down**.
//!
//! Only the cameras named in [`CalibrationOptions::panoptic_cameras`] are taken,
//! in that order (a file holds ~520 cameras; the release uses five HD ones). A
//! requested name that is absent is an error. Lengths become mm (x10).
//!
//! With [`CalibrationOptions::panoptic_z_up`] (the default) the rig is put in
//! the release's z-up world, exactly as VoxelPose / PlaneSweepPose do it: a
//! Panoptic point `x` (cm) becomes `X' = 10 Mᵀ x = 10 (x, z, -y)` with
//! `M = [[1,0,0],[0,0,-1],[0,1,0]]`, and each camera gets `R' = R M` and centre
//! `C' = -R'ᵀ t · 10`, so that `R' (X' - C') = 10 (R x + t)`: the same pixels.
//! Ground truth read from `body3DScene_*.json` must go through
//! [`panoptic_to_world`] to live in that world. Without the swap the rig is in
//! the file's own (y-down) axes, in mm.

use super::{
    Calibration, CalibrationFormat, CalibrationOptions, check_rotation, field_place, image_side,
    intrinsics_from_k,
};
use crate::{ReadError, check_finite, parse_json, read_text};
use nalgebra::{Matrix3, Point3, Vector3};
use serde_json::Value;
use std::path::Path;
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;

/// The release's axis change: `X' = Mᵀ x` for a Panoptic point `x`, `R' = R M`.
pub const PANOPTIC_AXES: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]];

fn axes() -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| PANOPTIC_AXES[i][j])
}

/// A Panoptic point in cm (native axes) in the world of a rig read with
/// `options`: mm, and z up unless `panoptic_z_up` is off.
pub fn panoptic_to_world(point_cm: &Point3<f64>, options: &CalibrationOptions) -> Point3<f64> {
    let p =
        if options.panoptic_z_up { axes().transpose() * point_cm.coords } else { point_cm.coords };
    Point3::from(p * 10.0)
}

/// The numbers of a JSON array nested `depth` levels, checked against `shape`.
/// `shape` is `[rows, cols]` for a matrix, `[n]` for a flat list; a `[n, 1]`
/// shape also accepts a flat list of `n`, as hand-written files do.
fn numbers(
    path: &Path,
    place: &str,
    field: &str,
    value: Option<&Value>,
    shape: &[usize],
) -> Result<Vec<f64>, ReadError> {
    let here = field_place(place, field);
    let value = value.ok_or_else(|| ReadError::format(path, here.clone(), "missing"))?;
    let described = match shape {
        [n] => format!("a list of {n} numbers"),
        [r, c] => format!("{r}x{c}"),
        _ => unreachable!("shapes are 1- or 2-dimensional"),
    };
    let number = |v: &Value, at: String| -> Result<f64, ReadError> {
        v.as_f64().ok_or_else(|| {
            ReadError::format(
                path,
                here.clone(),
                format!("expected {described}, but {at} is {v}, not a number"),
            )
        })
    };
    let list = value.as_array().ok_or_else(|| {
        ReadError::format(path, here.clone(), format!("expected {described}, got {value}"))
    })?;
    let mut out = Vec::new();
    match *shape {
        [n] => {
            if list.len() != n {
                return Err(ReadError::format(
                    path,
                    here,
                    format!("expected {described}, got {} numbers", list.len()),
                ));
            }
            for (i, v) in list.iter().enumerate() {
                out.push(number(v, format!("element {i}"))?);
            }
        }
        [rows, 1] if list.len() == rows && list.iter().all(Value::is_number) => {
            for (i, v) in list.iter().enumerate() {
                out.push(number(v, format!("element {i}"))?);
            }
        }
        [rows, cols] => {
            if list.len() != rows {
                return Err(ReadError::format(
                    path,
                    here,
                    format!("expected {described}, got {} rows", list.len()),
                ));
            }
            for (i, row) in list.iter().enumerate() {
                let row = row.as_array().ok_or_else(|| {
                    ReadError::format(
                        path,
                        here.clone(),
                        format!("expected {described}, but row {i} is {row}, not a list"),
                    )
                })?;
                if row.len() != cols {
                    return Err(ReadError::format(
                        path,
                        here.clone(),
                        format!("expected {described}, row {i} has {} numbers", row.len()),
                    ));
                }
                for (j, v) in row.iter().enumerate() {
                    out.push(number(v, format!("row {i}, column {j}"))?);
                }
            }
        }
        _ => unreachable!("shapes are 1- or 2-dimensional"),
    }
    check_finite(path, place, field, &out)?;
    Ok(out)
}

fn read_camera(
    path: &Path,
    name: &str,
    cam: &Value,
    options: &CalibrationOptions,
) -> Result<Camera, ReadError> {
    let place = format!("camera \"{name}\"");
    let res = numbers(path, &place, "resolution", cam.get("resolution"), &[2])?;
    let width = image_side(path, &place, "resolution", res[0])?;
    let height = image_side(path, &place, "resolution", res[1])?;
    let k = numbers(path, &place, "K", cam.get("K"), &[3, 3])?;
    let intr = intrinsics_from_k(path, &place, "K", &k)?;
    let d = numbers(path, &place, "distCoef", cam.get("distCoef"), &[5])?;
    let r = Matrix3::from_row_slice(&numbers(path, &place, "R", cam.get("R"), &[3, 3])?);
    check_rotation(path, &place, "R", &r)?;
    let t_cm = Vector3::from_column_slice(&numbers(path, &place, "t", cam.get("t"), &[3, 1])?);
    let rotation = if options.panoptic_z_up { r * axes() } else { r };
    Ok(Camera {
        name: name.to_string(),
        width,
        height,
        fx: intr.fx,
        fy: intr.fy,
        cx: intr.cx,
        cy: intr.cy,
        skew: intr.skew,
        distortion: Distortion::BrownConrady { k1: d[0], k2: d[1], p1: d[2], p2: d[3], k3: d[4] },
        rotation,
        center: Camera::center_from_opencv(&rotation, &(t_cm * 10.0)),
    })
}

pub fn read(path: &Path, options: &CalibrationOptions) -> Result<Calibration, ReadError> {
    let text = read_text(path)?;
    let root: Value = parse_json(path, &text)?;
    let cameras = root
        .get("cameras")
        .ok_or_else(|| ReadError::format(path, "top level", "missing field \"cameras\""))?
        .as_array()
        .ok_or_else(|| ReadError::format(path, "field \"cameras\"", "expected a list"))?;
    // Names first, so that a malformed camera nobody asked for cannot fail the read,
    // and a requested one that is missing is reported as such.
    let mut names = Vec::with_capacity(cameras.len());
    for (i, cam) in cameras.iter().enumerate() {
        let name = cam.get("name").and_then(Value::as_str).ok_or_else(|| {
            ReadError::format(
                path,
                format!("cameras[{i}], field \"name\""),
                "missing or not a string",
            )
        })?;
        names.push(name);
    }
    if options.panoptic_cameras.is_empty() {
        return Err(ReadError::format(path, "whole file", "no Panoptic cameras were requested"));
    }
    let mut rig = Vec::with_capacity(options.panoptic_cameras.len());
    for wanted in &options.panoptic_cameras {
        let i = names.iter().position(|n| n == wanted).ok_or_else(|| {
            ReadError::format(
                path,
                format!("camera \"{wanted}\""),
                format!(
                    "no camera of that name in the file ({} cameras, e.g. {})",
                    names.len(),
                    names
                        .iter()
                        .filter(|n| n.starts_with("00_"))
                        .take(5)
                        .copied()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        rig.push(read_camera(path, wanted, &cameras[i], options)?);
    }
    Ok(Calibration { rig: Rig::new(rig), format: CalibrationFormat::Panoptic, notes: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::{PANOPTIC_DEFAULT_CAMERAS, read_calibration};
    use nalgebra::Point2;
    use std::io::Write;
    use sweeppose_core::camera::Undistortion;

    use sweeppose_core::test_support::shared;

    fn fixture() -> std::path::PathBuf {
        sweeppose_core::test_support::repo_root()
            .join("tests/data/calibration_160906_band1_hd5.json")
    }

    /// Panoptic's own projection (its `panutils.projectPoints`), in cm, written
    /// independently of `Camera` so that it checks the coefficient order too.
    fn raw_project(cam: &Value, x: &Vector3<f64>) -> Point2<f64> {
        let m = |key: &str| -> Vec<f64> {
            let mut out = Vec::new();
            for row in cam[key].as_array().unwrap() {
                match row.as_array() {
                    Some(r) => out.extend(r.iter().map(|v| v.as_f64().unwrap())),
                    None => out.push(row.as_f64().unwrap()),
                }
            }
            out
        };
        let (k, r, t, d) = (m("K"), m("R"), m("t"), m("distCoef"));
        let r = Matrix3::from_row_slice(&r);
        let pc = r * x + Vector3::new(t[0], t[1], t[2]);
        let (a, b) = (pc.x / pc.z, pc.y / pc.z);
        let r2 = a * a + b * b;
        let radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
        let xd = a * radial + 2.0 * d[2] * a * b + d[3] * (r2 + 2.0 * a * a);
        let yd = b * radial + d[2] * (r2 + 2.0 * b * b) + 2.0 * d[3] * a * b;
        Point2::new(k[0] * xd + k[1] * yd + k[2], k[4] * yd + k[5])
    }

    fn raw_camera<'a>(root: &'a Value, name: &str) -> &'a Value {
        root["cameras"].as_array().unwrap().iter().find(|c| c["name"] == name).unwrap()
    }

    /// Projects `joints` (cm, native axes) both ways and compares, for both axis choices.
    fn assert_same_pixels(calib: &Path, joints: &[Vector3<f64>]) {
        let root: Value = serde_json::from_str(&std::fs::read_to_string(calib).unwrap()).unwrap();
        for z_up in [true, false] {
            let opts = CalibrationOptions { panoptic_z_up: z_up, ..Default::default() };
            let cal = read_calibration(calib, &opts).unwrap();
            for cam in &cal.rig.cameras {
                let raw = raw_camera(&root, &cam.name);
                for x in joints {
                    let ours = cam.project(&panoptic_to_world(&Point3::from(*x), &opts));
                    let theirs = raw_project(raw, x);
                    assert!(
                        (ours.pixel - theirs).norm() < 1e-6,
                        "camera {} z_up {z_up}: {:?} vs {:?}",
                        cam.name,
                        ours.pixel,
                        theirs
                    );
                    assert!(ours.in_front);
                }
            }
        }
    }

    #[test]
    fn ground_truth_joints_land_on_the_raw_formula_pixels() {
        let (Some(calib), Some(frame)) = (
            shared("panoptic/160906_band1/calibration_160906_band1.json"),
            shared("panoptic/160906_band1/hdPose3d_stage1_coco19/body3DScene_00000168.json"),
        ) else {
            return;
        };
        let frame: Value = serde_json::from_str(&std::fs::read_to_string(frame).unwrap()).unwrap();
        let mut joints = Vec::new();
        for body in frame["bodies"].as_array().unwrap() {
            let j: Vec<f64> =
                body["joints19"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            for q in j.chunks(4).filter(|q| q[3] >= 0.0) {
                joints.push(Vector3::new(q[0], q[1], q[2]));
            }
        }
        assert!(joints.len() > 50, "{} joints", joints.len());
        assert_same_pixels(&calib, &joints);
    }

    #[test]
    fn fixture_neck_lands_on_the_raw_formula_pixel() {
        // Body 0's neck in band1 frame 168 (cm, y down).
        assert_same_pixels(&fixture(), &[Vector3::new(124.136, -105.991, -30.2854)]);
    }

    #[test]
    fn known_centres_and_axis_swap() {
        let native = CalibrationOptions { panoptic_z_up: false, ..Default::default() };
        let keep = read(&fixture(), &native).unwrap();
        let swap = read(&fixture(), &CalibrationOptions::default()).unwrap();
        assert_eq!(keep.rig.names(), PANOPTIC_DEFAULT_CAMERAS);
        let c03 = keep.rig.cameras[0].center;
        let c13 = keep.rig.cameras[3].center;
        assert!((c03 - Point3::new(2085.0, -1511.0, 1786.0)).norm() < 1.0, "{c03}");
        assert!((c13 - Point3::new(-1834.0, -3396.0, 123.0)).norm() < 1.0, "{c13}");
        // z up: y' = z, z' = -y, so the cameras (above the floor, y < 0) get z' > 0.
        let s03 = swap.rig.cameras[0].center;
        assert!((s03 - Point3::new(2085.0, 1786.0, 1511.0)).norm() < 1.0, "{s03}");
        let cam = &swap.rig.cameras[0];
        assert_eq!((cam.width, cam.height), (1920, 1080));
        assert_eq!(cam.distortion.coefficients()[2], -0.0371786);
        // A pixel's ray back-projected in the swapped rig is the native ray, swapped.
        let p = Point2::new(300.0, 200.0);
        let a = swap.rig.cameras[3].back_project(&p, 4000.0, Undistortion::Exact);
        let b = keep.rig.cameras[3].back_project(&p, 4000.0, Undistortion::Exact);
        assert!((a - Point3::from(axes().transpose() * b.coords)).norm() < 1e-6);
    }

    #[test]
    fn all_three_sequences_load_the_five_hd_cameras() {
        for rel in [
            "panoptic/160906_band1/calibration_160906_band1.json",
            "panoptic/160906_band2/calibration_160906_band2.json",
            "panoptic/160422_ultimatum1/calibration_160422_ultimatum1.json",
        ] {
            let Some(p) = shared(rel) else { return };
            let cal = read_calibration(&p, &CalibrationOptions::default()).unwrap();
            assert_eq!(cal.format, CalibrationFormat::Panoptic);
            assert_eq!(cal.rig.names(), PANOPTIC_DEFAULT_CAMERAS);
            for cam in &cal.rig.cameras {
                assert_eq!((cam.width, cam.height), (1920, 1080), "{rel}");
                assert!(!cam.distortion.is_none());
            }
        }
    }

    #[test]
    fn other_cameras_in_the_requested_order() {
        let opts = CalibrationOptions {
            panoptic_cameras: vec!["00_13".into(), "00_03".into()],
            ..Default::default()
        };
        let cal = read(&fixture(), &opts).unwrap();
        assert_eq!(cal.rig.names(), ["00_13", "00_03"]);
    }

    fn write_tmp(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    const GOOD: &str = r#"{"calibDataSource": "x", "cameras": [
        {"name": "00_03", "type": "hd", "resolution": [1920, 1080], "panel": 0, "node": 3,
         "K": [[1400, 0, 950], [0, 1400, 540], [0, 0, 1]],
         "distCoef": [-0.2, 0.1, 0.0001, 0.0002, -0.03],
         "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [[1], [2], [300]]}]}"#;

    fn opts_for_one() -> CalibrationOptions {
        CalibrationOptions {
            format: CalibrationFormat::Panoptic,
            panoptic_cameras: vec!["00_03".into()],
            ..Default::default()
        }
    }

    #[test]
    fn good_minimal_file_reads() {
        let f = write_tmp(GOOD);
        let cal = read_calibration(f.path(), &opts_for_one()).unwrap();
        assert_eq!(cal.rig.len(), 1);
    }

    #[test]
    fn broken_files_name_file_and_place() {
        let cases = [
            (
                GOOD.replace("[0, 0, 1]], \"t\"", "[0, 0, 1], [0, 0, 1]], \"t\""),
                "camera \"00_03\", field \"R\": expected 3x3, got 4 rows",
            ),
            (
                GOOD.replace("[0, 1400, 540], ", ""),
                "camera \"00_03\", field \"K\": expected 3x3, got 2 rows",
            ),
            (
                GOOD.replace("\"t\": [[1], [2], [300]]", "\"t\": [[1], [2]]"),
                "camera \"00_03\", field \"t\"",
            ),
            (
                GOOD.replace("\"t\": [[1], [2], [300]]", "\"x\": 0"),
                "camera \"00_03\", field \"t\": missing",
            ),
            (
                GOOD.replace("[1920, 1080]", "[1920, \"1080\"]"),
                "camera \"00_03\", field \"resolution\"",
            ),
            (GOOD.replace("-0.03]", "-0.03, 0.1]"), "camera \"00_03\", field \"distCoef\""),
            (
                GOOD.replace("[1, 0, 0], [0, 1, 0]", "[1, 0, 0], [0, 2, 0]"),
                "camera \"00_03\", field \"R\": not a rotation",
            ),
            (
                GOOD.replace("[0, 0, 1]],\n         \"distCoef\"", "[0, 1, 1]],\"distCoef\""),
                "camera \"00_03\", field \"K\": not a camera matrix",
            ),
            (GOOD.replace("\"00_03\"", "\"00_04\""), "camera \"00_03\": no camera"),
            (GOOD.replace("\"cameras\"", "\"cams\""), "missing field \"cameras\""),
            (GOOD.replace("\"name\": \"00_03\"", "\"name\": 3"), "cameras[0]"),
            (GOOD[..200].to_string(), "line"),
            (GOOD.replace("[[1], [2], [300]]", "[[1], [2], [NaN]]"), "line"),
            (GOOD.replace("[[1], [2], [300]]", "[[1], [2], [1e999]]"), "line"),
        ];
        for (text, expect) in cases {
            let f = write_tmp(&text);
            let err = read_calibration(f.path(), &opts_for_one()).unwrap_err().to_string();
            assert!(err.contains(&f.path().display().to_string()), "{err}");
            assert!(err.contains(expect), "expected '{expect}' in: {err}");
        }
    }
}
