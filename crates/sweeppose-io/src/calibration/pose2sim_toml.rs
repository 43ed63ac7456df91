//! Pose2Sim / Anipose calibration TOML.
//!
//! Wire format: one table per camera, in file order; `[metadata]` and any table
//! without a `matrix` are skipped. Per camera:
//! - `name` (optional string; the table key otherwise),
//! - `size = [w, h]` px (Pose2Sim writes floats such as `1088.0`),
//! - `matrix` 3x3 K px,
//! - `distortions`: `[k1, k2, p1, p2]` (a fifth value is k3), or with
//!   `fisheye = true` the OpenCV fisheye `[k1, k2, k3, k4]`,
//! - `rotation` Rodrigues vector and `translation` in **metres**, world to
//!   camera: `x_cam = R X + t`.
//!
//! Syntax errors are placed by line and column; content errors by table and field.

use super::{
    Calibration, CalibrationFormat, CalibrationOptions, field_place, image_side, intrinsics_from_k,
    rotation_from_rodrigues,
};
use crate::{ReadError, check_finite, read_text};
use nalgebra::Vector3;
use std::path::Path;
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;
use toml::{Table, Value};

/// 1-based line and column of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// A TOML syntax error, placed by line and column.
pub(crate) fn parse_error(path: &Path, text: &str, err: &toml::de::Error) -> ReadError {
    let place = match err.span() {
        Some(span) => {
            let (line, column) = line_column(text, span.start);
            format!("line {line}, column {column}")
        }
        None => "whole file".to_string(),
    };
    ReadError::format(path, place, err.message().trim().to_string())
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "a list",
        Value::Table(_) => "a table",
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A flat list of numbers whose length is one of `lengths`.
fn list(
    path: &Path,
    place: &str,
    table: &Table,
    field: &str,
    lengths: &[usize],
) -> Result<Vec<f64>, ReadError> {
    let here = field_place(place, field);
    let wanted = lengths.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" or ");
    let value = table.get(field).ok_or_else(|| ReadError::format(path, here.clone(), "missing"))?;
    let Value::Array(items) = value else {
        return Err(ReadError::format(
            path,
            here,
            format!("expected a list of {wanted} numbers, got {}", type_name(value)),
        ));
    };
    let mut out = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        out.push(number(item).ok_or_else(|| {
            ReadError::format(
                path,
                here.clone(),
                format!("element {i} is {}, not a number", type_name(item)),
            )
        })?);
    }
    if !lengths.contains(&out.len()) {
        return Err(ReadError::format(
            path,
            here,
            format!("expected {wanted} numbers, got {}", out.len()),
        ));
    }
    check_finite(path, place, field, &out)?;
    Ok(out)
}

/// A 3x3 matrix given as three lists of three numbers, row-major.
fn matrix3(path: &Path, place: &str, table: &Table, field: &str) -> Result<Vec<f64>, ReadError> {
    let here = field_place(place, field);
    let value = table.get(field).ok_or_else(|| ReadError::format(path, here.clone(), "missing"))?;
    let rows = match value {
        Value::Array(rows) => rows,
        other => {
            return Err(ReadError::format(
                path,
                here,
                format!("expected 3x3, got {}", type_name(other)),
            ));
        }
    };
    if rows.len() != 3 {
        return Err(ReadError::format(
            path,
            here,
            format!("expected 3x3, got {} rows", rows.len()),
        ));
    }
    let mut out = Vec::with_capacity(9);
    for (i, row) in rows.iter().enumerate() {
        let Value::Array(row) = row else {
            return Err(ReadError::format(
                path,
                here,
                format!("expected 3x3, but row {i} is {}", type_name(row)),
            ));
        };
        if row.len() != 3 {
            return Err(ReadError::format(
                path,
                here,
                format!("expected 3x3, row {i} has {} numbers", row.len()),
            ));
        }
        for (j, v) in row.iter().enumerate() {
            out.push(number(v).ok_or_else(|| {
                ReadError::format(
                    path,
                    here.clone(),
                    format!("row {i}, column {j} is {}, not a number", type_name(v)),
                )
            })?);
        }
    }
    check_finite(path, place, field, &out)?;
    Ok(out)
}

fn read_camera(path: &Path, key: &str, table: &Table) -> Result<Camera, ReadError> {
    let place = format!("table [{key}]");
    let name = match table.get("name") {
        None => key.to_string(),
        Some(Value::String(s)) if !s.is_empty() => s.clone(),
        Some(other) => {
            return Err(ReadError::format(
                path,
                field_place(&place, "name"),
                format!("expected a non-empty string, got {}", type_name(other)),
            ));
        }
    };
    let fisheye = match table.get("fisheye") {
        None => false,
        Some(Value::Boolean(b)) => *b,
        Some(other) => {
            return Err(ReadError::format(
                path,
                field_place(&place, "fisheye"),
                format!("expected true or false, got {}", type_name(other)),
            ));
        }
    };
    let size = list(path, &place, table, "size", &[2])?;
    let width = image_side(path, &place, "size", size[0])?;
    let height = image_side(path, &place, "size", size[1])?;
    let k = matrix3(path, &place, table, "matrix")?;
    let intr = intrinsics_from_k(path, &place, "matrix", &k)?;
    let distortion = if fisheye {
        let d = list(path, &place, table, "distortions", &[4])?;
        Distortion::Fisheye { k1: d[0], k2: d[1], k3: d[2], k4: d[3] }
    } else {
        let d = list(path, &place, table, "distortions", &[4, 5])?;
        Distortion::BrownConrady {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d.get(4).copied().unwrap_or(0.0),
        }
    };
    let r = list(path, &place, table, "rotation", &[3])?;
    let t = list(path, &place, table, "translation", &[3])?;
    let rotation = rotation_from_rodrigues(&Vector3::new(r[0], r[1], r[2]));
    let t_mm = Vector3::new(t[0], t[1], t[2]) * 1000.0;
    Ok(Camera {
        name,
        width,
        height,
        fx: intr.fx,
        fy: intr.fy,
        cx: intr.cx,
        cy: intr.cy,
        skew: intr.skew,
        distortion,
        rotation,
        center: Camera::center_from_opencv(&rotation, &t_mm),
    })
}

pub fn read(path: &Path, _options: &CalibrationOptions) -> Result<Calibration, ReadError> {
    let text = read_text(path)?;
    let root: Table = toml::from_str(&text).map_err(|e| parse_error(path, &text, &e))?;
    let mut cameras = Vec::new();
    for (key, value) in &root {
        let Value::Table(table) = value else { continue };
        if key == "metadata" || !table.contains_key("matrix") {
            continue;
        }
        cameras.push(read_camera(path, key, table)?);
    }
    if cameras.is_empty() {
        return Err(ReadError::format(
            path,
            "whole file",
            "no camera tables (tables with a \"matrix\")",
        ));
    }
    Ok(Calibration {
        rig: Rig::new(cameras),
        format: CalibrationFormat::Pose2SimToml,
        notes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::read_calibration;
    use nalgebra::{Point2, Point3};
    use std::io::Write;
    use sweeppose_core::camera::Undistortion;

    use sweeppose_core::test_support::shared;

    fn fixture() -> std::path::PathBuf {
        sweeppose_core::test_support::repo_root().join("tests/data/Calib_qualisys.toml")
    }

    /// Centres 1.7–2.1 m high and 2–4 m from the origin, per the data README.
    fn check_qualisys_like(cal: &Calibration, names: &[&str]) {
        assert_eq!(cal.format, CalibrationFormat::Pose2SimToml);
        assert_eq!(cal.rig.names(), names);
        for cam in &cal.rig.cameras {
            assert_eq!((cam.width, cam.height), (1088, 1920));
            let c = cam.center;
            let dist = (c.x * c.x + c.y * c.y).sqrt();
            assert!((1600.0..2200.0).contains(&c.z), "{}: {c}", cam.name);
            assert!((1900.0..4200.0).contains(&dist), "{}: {c}", cam.name);
            // The origin (on the floor of the capture area) is in view.
            let p = cam.project(&Point3::origin());
            assert!(p.in_front && cam.contains(&p.pixel), "{}: {:?}", cam.name, p);
        }
    }

    #[test]
    fn fixture_qualisys() {
        let cal = read_calibration(&fixture(), &CalibrationOptions::default()).unwrap();
        check_qualisys_like(&cal, &["cam_01", "cam_02", "cam_03", "cam_04"]);
        let c = &cal.rig.cameras[0];
        assert_eq!(
            c.distortion.coefficients(),
            vec![-0.000721609375, 0.002187234375, 0.0, 9.5e-06, 1.078125e-05]
        );
        let t = c.translation();
        let expect = Vector3::new(0.3211048899999996, 0.9563320600000009, 2.8907130499999996);
        assert!((t - expect * 1000.0).norm() < 1e-9, "{t}");
    }

    #[test]
    fn real_files() {
        let Some(q) = shared(
            "real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session/S00_Calibration/Calib_qualisys.toml",
        ) else {
            return;
        };
        let Some(s) = shared(
            "real/pose2sim_Demo_SinglePerson_Calib_scene/Pose2Sim/Demo_SinglePerson/calibration/Calib_scene.toml",
        ) else {
            return;
        };
        let q = read_calibration(&q, &CalibrationOptions::default()).unwrap();
        check_qualisys_like(&q, &["cam_01", "cam_02", "cam_03", "cam_04"]);
        let s = read_calibration(&s, &CalibrationOptions::default()).unwrap();
        let names = ["int_cam01_img", "int_cam02_img", "int_cam03_img", "int_cam04_img"];
        check_qualisys_like(&s, &names);
        // Same cameras, independent calibrations: centres within 5–14 cm.
        for (a, b) in q.rig.cameras.iter().zip(&s.rig.cameras) {
            let d = (a.center - b.center).norm();
            assert!(d < 150.0, "{} vs {}: {d} mm", a.name, b.name);
        }
    }

    fn write_tmp(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    const GOOD: &str = "# written by hand\n[left]\nsize = [ 1280, 720.0]\n\
matrix = [ [ 1000.0, 0.0, 640.0], [ 0.0, 1000.0, 360.0], [ 0.0, 0.0, 1.0]]\n\
distortions = [ -0.1, 0.02, 0.001, -0.001]\nrotation = [ 0.1, -0.2, 0.05]\n\
translation = [ 0.2, 0.1, 3.0]\nfisheye = false\n\n\
[right]\nname = \"R\"\nsize = [ 1280.0, 720.0]\n\
matrix = [ [ 900.0, 0.0, 640.0], [ 0.0, 900.0, 360.0], [ 0, 0, 1]]\n\
distortions = [ 0.01, -0.002, 0.0003, 0.00001]\nrotation = [ 0.0, 0.3, 0.0]\n\
translation = [ -0.5, 0.0, 3.5]\nfisheye = true\n\n\
[notes]\ntext = \"no matrix here\"\n\n[metadata]\nadjusted = false\nerror = 0.0\n";

    #[test]
    fn names_fisheye_and_skipped_tables() {
        let f = write_tmp(GOOD);
        let cal = read_calibration(f.path(), &CalibrationOptions::default()).unwrap();
        assert_eq!(cal.rig.names(), ["left", "R"]);
        let right = &cal.rig.cameras[1];
        assert_eq!(
            right.distortion,
            Distortion::Fisheye { k1: 0.01, k2: -0.002, k3: 0.0003, k4: 0.00001 }
        );
        let p = Point2::new(10.0, 700.0);
        let x = right.back_project(&p, 2000.0, Undistortion::Exact);
        assert!((right.project(&x).pixel - p).norm() < 1e-6);
    }

    #[test]
    fn broken_files_name_file_and_place() {
        let cases = [
            (GOOD[..120].to_string(), "line 4, column"),
            (
                GOOD.replace("size = [ 1280, 720.0]", "size = 1280"),
                "table [left], field \"size\": expected a list of 2 numbers, got an integer",
            ),
            (
                GOOD.replace("size = [ 1280, 720.0]", "size = [1280, \"720\"]"),
                "table [left], field \"size\": element 1 is a string",
            ),
            (
                GOOD.replace("size = [ 1280, 720.0]", "size = [1280.5, 720]"),
                "table [left], field \"size\": image size must be a positive whole number",
            ),
            (
                GOOD.replace("[ 0.0, 1000.0, 360.0], ", ""),
                "table [left], field \"matrix\": expected 3x3, got 2 rows",
            ),
            (
                GOOD.replace("[ 0.0, 1000.0, 360.0]", "[ 0.0, 1000.0]"),
                "table [left], field \"matrix\": expected 3x3, row 1 has 2 numbers",
            ),
            (
                GOOD.replace("[ 0.0, 0.0, 1.0]]", "[ 0.0, 1.0, 1.0]]"),
                "table [left], field \"matrix\": not a camera matrix",
            ),
            (
                GOOD.replace("distortions = [ -0.1, 0.02, 0.001, -0.001]\n", ""),
                "table [left], field \"distortions\": missing",
            ),
            (
                GOOD.replace("0.0003, 0.00001]", "0.0003, 0.00001, 0.0]"),
                "table [right], field \"distortions\": expected 4 numbers, got 5",
            ),
            (
                GOOD.replace("rotation = [ 0.1, -0.2, 0.05]", "rotation = [ 0.1, nan, 0.05]"),
                "table [left]: field \"rotation\" has a non-finite value at index 1",
            ),
            (
                GOOD.replace("translation = [ 0.2, 0.1, 3.0]", "translation = [ 0.2, 0.1, inf]"),
                "table [left]: field \"translation\" has a non-finite",
            ),
            (
                GOOD.replace("translation = [ 0.2, 0.1, 3.0]", "translation = [ 0.2, 0.1]"),
                "table [left], field \"translation\": expected 3 numbers, got 2",
            ),
            (
                GOOD.replace("fisheye = true", "fisheye = \"yes\""),
                "table [right], field \"fisheye\": expected true or false",
            ),
            (GOOD.replace("name = \"R\"", "name = 7"), "table [right], field \"name\""),
            (
                GOOD.replace("name = \"R\"", "name = \"left\""),
                "camera \"left\": camera name appears twice",
            ),
            (GOOD.replace("matrix = [", "matrix_ = ["), "whole file: no camera tables"),
            (GOOD.replace("[right]", "[left]"), "line 10, column"),
        ];
        for (text, expect) in cases {
            let f = write_tmp(&text);
            let opts = CalibrationOptions {
                format: CalibrationFormat::Pose2SimToml,
                ..Default::default()
            };
            let err = read_calibration(f.path(), &opts).unwrap_err().to_string();
            assert!(err.contains(&f.path().display().to_string()), "{err}");
            assert!(err.contains(expect), "expected '{expect}' in: {err}");
        }
    }

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_column("ab\ncd", 0), (1, 1));
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
    }
}
