//! Calibration writers: a [`Rig`] as the files other tools read, and this
//! crate's readers read back to the same rig (to ~1e-15 relative).
//!
//! | format | path | what is written |
//! |---|---|---|
//! | `pose2sim` | `*.toml` | Pose2Sim / Anipose TOML as Pose2Sim's `toml_write` lays it out: one `[<name>]` table per camera with `name`, `size` (floats), `matrix`, `distortions`, `rotation` (Rodrigues), `translation` (**metres**, `x_cam = R X + t`), `fisheye`; then `[metadata]` with `adjusted = false`, `error = 0.0` |
//! | `voxelpose` | `*.json` | VoxelPose / Shelf / Campus JSON: per camera `k`, `p`, `R`, `T` (the centre, **mm**), `fx fy cx cy`, and `resolution: [w, h]` (not in the benchmark files; VoxelPose's loaders ignore it, ours read it) |
//! | `opencv-yaml` | a folder, or a `*.yml` / `*.yaml` file | EasyMocap's `intri.yml` (`names`, `K_`, `dist_` `[k1, k2, p1, p2, k3]`, `H_`, `W_`) and `extri.yml` (`names`, `R_` Rodrigues, `Rot_`, `T_` in **metres**), OpenCV `FileStorage` YAML |
//!
//! [`CalibrationFormat::Auto`] picks the format by the path's extension; a
//! path that is a folder, or has no extension, is an EasyMocap folder
//! (created if missing), and so is a path named `intri.yml` or `extri.yml`
//! (the pair is written in its folder, as EasyMocap looks for it). Any other
//! `*.yml` / `*.yaml` path gets one file holding both key sets, which
//! [`read_calibration`](super::read_calibration) reads back from that path and
//! EasyMocap takes as its intri and its extri file alike.
//!
//! What a format cannot hold is an error naming the camera, never dropped: a
//! fisheye lens outside Pose2Sim TOML (its `fisheye` flag is the only one of
//! the three), a skewed `K` in VoxelPose JSON, a name that is not an OpenCV
//! `FileStorage` key in EasyMocap YAML. Every check runs before any file is
//! opened, so a refused rig leaves nothing half-written.
//!
//! Numbers are printed in Rust's shortest form that parses back to the same
//! `f64`, so nothing is rounded on the way.

use super::{CalibrationFormat, rodrigues_from_rotation};
use nalgebra::Matrix3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;

/// A writer's failure: which file, and what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A file or folder could not be created or written.
    #[error("writing {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The format cannot hold something this camera has.
    #[error("{}: camera \"{camera}\": {message}", path.display())]
    Unsupported { path: PathBuf, camera: String, message: String },
    /// The rig or the request cannot be written in any format (no cameras, a
    /// value that is not finite, an extension that names no format).
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

impl WriteError {
    /// The file (or folder) this error is about.
    pub fn path(&self) -> &Path {
        match self {
            WriteError::Io { path, .. }
            | WriteError::Unsupported { path, .. }
            | WriteError::Invalid { path, .. } => path,
        }
    }

    fn invalid(path: &Path, message: impl Into<String>) -> Self {
        WriteError::Invalid { path: path.to_path_buf(), message: message.into() }
    }

    fn unsupported(path: &Path, camera: &Camera, message: impl Into<String>) -> Self {
        WriteError::Unsupported {
            path: path.to_path_buf(),
            camera: camera.name.clone(),
            message: message.into(),
        }
    }
}

/// Writes `rig` to `path` as `format` ([`CalibrationFormat::Auto`]: by the
/// path's extension, see the [module](self) docs) and returns the format
/// written. For EasyMocap YAML, `path` is the folder to hold `intri.yml` and
/// `extri.yml` (or one of those two files), or any other `*.yml` / `*.yaml`
/// file, which gets both key sets in one.
/// Existing files are replaced.
pub fn write_calibration(
    path: &Path,
    rig: &Rig,
    format: CalibrationFormat,
) -> Result<CalibrationFormat, WriteError> {
    let format = match format {
        CalibrationFormat::Auto => format_from_path(path)?,
        CalibrationFormat::Panoptic => {
            return Err(WriteError::invalid(
                path,
                "writing CMU Panoptic calibrations is not supported (write pose2sim, \
                 voxelpose or opencv-yaml)",
            ));
        }
        f => f,
    };
    check_rig(path, rig)?;
    match format {
        CalibrationFormat::Pose2SimToml => write_file(path, &pose2sim_toml(path, rig)?)?,
        CalibrationFormat::VoxelPose => write_file(path, &voxelpose_json(path, rig)?)?,
        CalibrationFormat::OpencvYaml => {
            let (header, intri, extri) = opencv_yaml(path, rig)?;
            match yaml_target(path) {
                YamlTarget::Pair(folder) => {
                    std::fs::create_dir_all(&folder)
                        .map_err(|source| WriteError::Io { path: folder.clone(), source })?;
                    write_file(&folder.join("intri.yml"), &format!("{header}{intri}"))?;
                    write_file(&folder.join("extri.yml"), &format!("{header}{extri}"))?;
                }
                // One file holding both key sets: it reads back as given,
                // and EasyMocap takes it as its intri and its extri file.
                YamlTarget::Single(file) => {
                    write_file(&file, &format!("{header}{intri}{extri}"))?;
                }
            }
        }
        CalibrationFormat::Auto | CalibrationFormat::Panoptic => {
            unreachable!("resolved above")
        }
    }
    Ok(format)
}

/// The format a path's extension names.
fn format_from_path(path: &Path) -> Result<CalibrationFormat, WriteError> {
    if path.is_dir() {
        return Ok(CalibrationFormat::OpencvYaml);
    }
    let Some(ext) = path.extension() else {
        return Ok(CalibrationFormat::OpencvYaml);
    };
    match ext.to_string_lossy().to_ascii_lowercase().as_str() {
        "toml" => Ok(CalibrationFormat::Pose2SimToml),
        "json" => Ok(CalibrationFormat::VoxelPose),
        "yml" | "yaml" => Ok(CalibrationFormat::OpencvYaml),
        other => Err(WriteError::invalid(
            path,
            format!(
                "the extension '.{other}' names no calibration format (.toml: Pose2Sim, .json: \
                 VoxelPose, .yml/.yaml or a folder: EasyMocap); give the format"
            ),
        )),
    }
}

/// The folder of an EasyMocap pair: the path itself, or a YAML file's folder.
/// Where EasyMocap YAML goes: a folder (or a path named `intri.yml` /
/// `extri.yml`, meaning its folder) gets the usual two files; any other
/// `*.yml` / `*.yaml` path gets one file with both.
enum YamlTarget {
    Pair(PathBuf),
    Single(PathBuf),
}

fn yaml_target(path: &Path) -> YamlTarget {
    let is_yaml_file = !path.is_dir()
        && path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("yml") || e.eq_ignore_ascii_case("yaml"));
    if !is_yaml_file {
        return YamlTarget::Pair(path.to_path_buf());
    }
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_ascii_lowercase());
    if !matches!(stem.as_deref(), Some("intri" | "extri")) {
        return YamlTarget::Single(path.to_path_buf());
    }
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => YamlTarget::Pair(p.to_path_buf()),
        _ => YamlTarget::Pair(PathBuf::from(".")),
    }
}

fn write_file(path: &Path, text: &str) -> Result<(), WriteError> {
    std::fs::write(path, text).map_err(|source| WriteError::Io { path: path.to_path_buf(), source })
}

/// What every format needs, checked here so that no writer prints a NaN or a
/// rig its reader would refuse.
fn check_rig(path: &Path, rig: &Rig) -> Result<(), WriteError> {
    if rig.is_empty() {
        return Err(WriteError::invalid(path, "the rig has no cameras"));
    }
    for (i, cam) in rig.cameras.iter().enumerate() {
        if cam.name.is_empty() {
            return Err(WriteError::invalid(path, format!("camera {i} has an empty name")));
        }
        if rig.cameras[..i].iter().any(|c| c.name == cam.name) {
            return Err(WriteError::unsupported(path, cam, "the name appears twice"));
        }
        if cam.width == 0 || cam.height == 0 {
            return Err(WriteError::unsupported(path, cam, "image size must be positive"));
        }
        if !(cam.fx > 0.0 && cam.fy > 0.0) {
            return Err(WriteError::unsupported(path, cam, "focal lengths must be positive"));
        }
        let finite = [cam.fx, cam.fy, cam.cx, cam.cy, cam.skew, cam.center.x, cam.center.y]
            .into_iter()
            .chain([cam.center.z])
            .chain(cam.distortion.coefficients())
            .chain(cam.rotation.iter().copied())
            .all(f64::is_finite);
        if !finite {
            return Err(WriteError::unsupported(path, cam, "a parameter is not finite"));
        }
        // Rodrigues vectors hold rotations only; anything else would be
        // silently replaced by some rotation. Rigs from the readers are
        // orthonormal to 1e-14.
        let r = cam.rotation;
        let err = (r * r.transpose() - Matrix3::identity()).abs().max();
        let det = r.determinant();
        if err > 1e-6 || (det - 1.0).abs() > 1e-6 {
            return Err(WriteError::unsupported(
                path,
                cam,
                format!("rotation is not a rotation matrix (|R Rᵀ - I| = {err:.2e}, det = {det})"),
            ));
        }
    }
    Ok(())
}

/// A float as TOML, JSON-compatible and YAML reads it: the shortest text
/// that parses back to the same value, always with a `.` or an exponent
/// (`1088.0`, `1e-7`), so TOML and OpenCV see floats, not integers.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// `[ a, b, c]`, the spacing of Pose2Sim's own files.
fn toml_list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| num(*v)).collect();
    format!("[ {}]", items.join(", "))
}

/// A TOML basic string: `"` and `\` escaped, control characters as `\uXXXX`.
fn toml_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn is_bare_key(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// Table names Pose2Sim skips when it lists cameras (`metadata` is also the
/// one this crate's reader skips).
const POSE2SIM_RESERVED: [&str; 4] = ["metadata", "capture_volume", "charuco", "checkerboard"];

/// The table key of each camera: its name, as Pose2Sim writes it (quoted
/// where it is not a bare TOML key), except for a name Pose2Sim would skip
/// as a table, which gets a free `cam_XX` key; `name` keeps the real name.
fn toml_keys(rig: &Rig) -> Vec<String> {
    let names = rig.names();
    let mut taken: Vec<String> = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let key = if POSE2SIM_RESERVED.contains(name) {
            let base = format!("cam_{:02}", i + 1);
            let mut key = base.clone();
            let mut n = 1;
            while names.contains(&key.as_str()) || taken.contains(&key) {
                n += 1;
                key = format!("{base}_{n}");
            }
            key
        } else {
            name.to_string()
        };
        taken.push(key);
    }
    taken.into_iter().map(|k| if is_bare_key(&k) { k } else { toml_string(&k) }).collect()
}

fn pose2sim_toml(_path: &Path, rig: &Rig) -> Result<String, WriteError> {
    let mut out = String::new();
    for (cam, key) in rig.cameras.iter().zip(toml_keys(rig)) {
        let (distortions, fisheye) = match cam.distortion {
            // Pose2Sim writes four; OpenCV (and so Pose2Sim) also takes k3 fifth.
            Distortion::BrownConrady { k1, k2, k3, p1, p2 } => {
                let mut d = vec![k1, k2, p1, p2];
                if k3 != 0.0 {
                    d.push(k3);
                }
                (d, false)
            }
            Distortion::Fisheye { k1, k2, k3, k4 } => (vec![k1, k2, k3, k4], true),
        };
        let t_m = cam.translation() / 1000.0;
        let rvec = rodrigues_from_rotation(&cam.rotation);
        // Table by table, in Pose2Sim's order of keys and spacing.
        let _ = writeln!(out, "[{key}]");
        let _ = writeln!(out, "name = {}", toml_string(&cam.name));
        let _ =
            writeln!(out, "size = {}", toml_list(&[f64::from(cam.width), f64::from(cam.height)]));
        let _ = writeln!(
            out,
            "matrix = [ {}, {}, {}]",
            toml_list(&[cam.fx, cam.skew, cam.cx]),
            toml_list(&[0.0, cam.fy, cam.cy]),
            toml_list(&[0.0, 0.0, 1.0])
        );
        let _ = writeln!(out, "distortions = {}", toml_list(&distortions));
        let _ = writeln!(out, "rotation = {}", toml_list(rvec.as_slice()));
        let _ = writeln!(out, "translation = {}", toml_list(t_m.as_slice()));
        let _ = writeln!(out, "fisheye = {fisheye}\n");
    }
    out.push_str("[metadata]\nadjusted = false\nerror = 0.0\n");
    Ok(out)
}

/// A fisheye lens in a format without a fisheye model.
fn no_fisheye(path: &Path, cam: &Camera, format: &str) -> Option<WriteError> {
    matches!(cam.distortion, Distortion::Fisheye { .. }).then(|| {
        WriteError::unsupported(
            path,
            cam,
            format!(
                "has a fisheye lens, which {format} cannot describe (only Pose2Sim TOML, a \
                 .toml file, can)"
            ),
        )
    })
}

fn voxelpose_json(path: &Path, rig: &Rig) -> Result<String, WriteError> {
    use serde_json::{Map, Value, json};
    let mut root = Map::new();
    for cam in &rig.cameras {
        if let Some(e) = no_fisheye(path, cam, "VoxelPose JSON") {
            return Err(e);
        }
        if cam.skew != 0.0 {
            return Err(WriteError::unsupported(
                path,
                cam,
                format!(
                    "has skew {} (K[0][1]), which VoxelPose JSON cannot hold (Pose2Sim TOML \
                     and EasyMocap YAML can)",
                    cam.skew
                ),
            ));
        }
        let Distortion::BrownConrady { k1, k2, k3, p1, p2 } = cam.distortion else {
            unreachable!("fisheye refused above");
        };
        let r = cam.rotation;
        let c = cam.center;
        // The benchmark files' key order and nesting (column vectors as lists of one).
        let mut obj = Map::new();
        obj.insert("k".into(), json!([[k1], [k2], [k3]]));
        obj.insert("p".into(), json!([[p1], [p2]]));
        obj.insert(
            "R".into(),
            json!([
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]]
            ]),
        );
        obj.insert("T".into(), json!([[c.x], [c.y], [c.z]]));
        obj.insert("fx".into(), json!(cam.fx));
        obj.insert("fy".into(), json!(cam.fy));
        obj.insert("cx".into(), json!(cam.cx));
        obj.insert("cy".into(), json!(cam.cy));
        obj.insert("resolution".into(), json!([cam.width, cam.height]));
        root.insert(cam.name.clone(), Value::Object(obj));
    }
    let mut text = serde_json::to_string_pretty(&Value::Object(root))
        .map_err(|e| WriteError::invalid(path, format!("cannot print JSON: {e}")))?;
    text.push('\n');
    Ok(text)
}

/// An `!!opencv-matrix` block as OpenCV's `FileStorage` writes it.
fn yaml_matrix(out: &mut String, key: &str, rows: usize, cols: usize, data: &[f64]) {
    let items: Vec<String> = data.iter().map(|v| num(*v)).collect();
    let _ = writeln!(out, "{key}: !!opencv-matrix");
    let _ = writeln!(out, "   rows: {rows}");
    let _ = writeln!(out, "   cols: {cols}");
    let _ = writeln!(out, "   dt: d");
    let _ = writeln!(out, "   data: [ {} ]", items.join(", "));
}

fn yaml_names(out: &mut String, rig: &Rig) {
    out.push_str("%YAML:1.0\n---\nnames:\n");
    for name in rig.names() {
        let _ = writeln!(out, "   - \"{name}\"");
    }
}

/// `intri.yml` and `extri.yml`.
/// The names header, the intrinsics' keys and the extrinsics' keys.
fn opencv_yaml(path: &Path, rig: &Rig) -> Result<(String, String, String), WriteError> {
    for cam in &rig.cameras {
        if let Some(e) = no_fisheye(path, cam, "EasyMocap YAML") {
            return Err(e);
        }
        // Keys are `K_<name>` and so on; OpenCV's FileStorage refuses keys
        // with other characters, and a ':' or quote would break the YAML.
        if !is_bare_key(&cam.name) {
            return Err(WriteError::unsupported(
                path,
                cam,
                "the name is not an OpenCV FileStorage key (letters, digits, '-' and '_' \
                 only), as EasyMocap YAML needs; rename the camera or write Pose2Sim TOML",
            ));
        }
    }
    let mut header = String::new();
    yaml_names(&mut header, rig);
    let mut intri = String::new();
    let mut extri = String::new();
    for cam in &rig.cameras {
        let Distortion::BrownConrady { k1, k2, k3, p1, p2 } = cam.distortion else {
            unreachable!("fisheye refused above");
        };
        let n = &cam.name;
        let k = [cam.fx, cam.skew, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0];
        yaml_matrix(&mut intri, &format!("K_{n}"), 3, 3, &k);
        yaml_matrix(&mut intri, &format!("dist_{n}"), 1, 5, &[k1, k2, p1, p2, k3]);
        let _ = writeln!(intri, "H_{n}: {}", cam.height);
        let _ = writeln!(intri, "W_{n}: {}", cam.width);

        let r = cam.rotation;
        let rvec = rodrigues_from_rotation(&r);
        let rows: Vec<f64> = (0..3).flat_map(|i| (0..3).map(move |j| r[(i, j)])).collect();
        // EasyMocap's unit is the metre (the reader's default).
        let t_m = cam.translation() / 1000.0;
        yaml_matrix(&mut extri, &format!("R_{n}"), 3, 1, rvec.as_slice());
        yaml_matrix(&mut extri, &format!("Rot_{n}"), 3, 3, &rows);
        yaml_matrix(&mut extri, &format!("T_{n}"), 3, 1, t_m.as_slice());
    }
    Ok((header, intri, extri))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::{CalibrationOptions, read_calibration, rotation_from_rodrigues};
    use nalgebra::{Point3, Rotation3, Vector3};
    use std::f64::consts::{FRAC_PI_2, PI};
    use sweeppose_core::test_support::shelf_rig;

    /// `a` and `b` agree to 1e-9 relative (absolute below 1).
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    fn assert_same_rig(a: &Rig, b: &Rig) {
        assert_eq!(a.names(), b.names());
        for (x, y) in a.cameras.iter().zip(&b.cameras) {
            let n = &x.name;
            assert_eq!((x.width, x.height), (y.width, y.height), "{n}: size");
            assert_eq!(x.distortion.model_name(), y.distortion.model_name(), "{n}");
            let xs = [x.fx, x.fy, x.cx, x.cy, x.skew, x.center.x, x.center.y, x.center.z];
            let ys = [y.fx, y.fy, y.cx, y.cy, y.skew, y.center.x, y.center.y, y.center.z];
            for (i, (u, v)) in xs.iter().zip(&ys).enumerate() {
                assert!(close(*u, *v), "{n}: value {i}: {u} vs {v}");
            }
            for (u, v) in x.distortion.coefficients().iter().zip(y.distortion.coefficients()) {
                assert!(close(*u, v), "{n}: distortion {u} vs {v}");
            }
            for (u, v) in x.rotation.iter().zip(y.rotation.iter()) {
                assert!(close(*u, *v), "{n}: rotation {u} vs {v}");
            }
        }
    }

    fn camera(name: &str, distortion: Distortion, angles: (f64, f64, f64), c: [f64; 3]) -> Camera {
        Camera {
            name: name.into(),
            width: 1920,
            height: 1080,
            fx: 1402.5,
            fy: 1398.25,
            cx: 955.125,
            cy: 541.0625,
            skew: 0.0,
            distortion,
            rotation: *Rotation3::from_euler_angles(angles.0, angles.1, angles.2).matrix(),
            center: Point3::new(c[0], c[1], c[2]),
        }
    }

    /// Brown-Conrady lenses (with and without k3), one turned by almost π.
    fn distorted_rig() -> Rig {
        let bc = |k1, k2, k3, p1, p2| Distortion::BrownConrady { k1, k2, k3, p1, p2 };
        Rig::new(vec![
            camera(
                "left",
                bc(-0.28, 0.17, -0.037, -2e-4, 2.5e-5),
                (0.3, -0.2, 0.9),
                [1000.0, -2000.0, 1500.0],
            ),
            camera(
                "right_01",
                bc(0.05, -0.01, 0.0, 1e-5, -3e-6),
                (PI - 1e-4, 0.001, -0.002),
                [-2500.5, 310.25, 2200.0],
            ),
            camera("top", Distortion::NONE, (-1.2, 0.4, 3.0), [0.0, 0.0, 4000.0]),
        ])
    }

    /// [`distorted_rig`] plus a fisheye camera and one with skew.
    fn fisheye_rig() -> Rig {
        let mut rig = distorted_rig();
        let fish = Distortion::Fisheye { k1: 0.01, k2: -0.002, k3: 3e-4, k4: -1e-5 };
        rig.cameras.push(camera("fish", fish, (0.0, 1.5, 0.2), [3000.0, 3000.0, 1000.0]));
        let mut skewed = camera("skewed", Distortion::NONE, (2.0, -1.0, 0.5), [-10.0, 20.0, 30.0]);
        skewed.skew = 0.75;
        rig.cameras.push(skewed);
        rig
    }

    fn read_back(path: &Path) -> Rig {
        let cal = read_calibration(path, &CalibrationOptions::default()).unwrap();
        assert!(cal.notes.is_empty(), "{:?}", cal.notes);
        cal.rig
    }

    #[test]
    fn every_format_round_trips_shelf_and_a_distorted_rig() {
        let dir = tempfile::tempdir().unwrap();
        for (i, rig) in [shelf_rig(), distorted_rig()].iter().enumerate() {
            for (file, format) in [
                (format!("calib_{i}.toml"), CalibrationFormat::Pose2SimToml),
                (format!("calib_{i}.json"), CalibrationFormat::VoxelPose),
                (format!("easymocap_{i}"), CalibrationFormat::OpencvYaml),
            ] {
                let path = dir.path().join(&file);
                let written = write_calibration(&path, rig, CalibrationFormat::Auto).unwrap();
                assert_eq!(written, format, "{file}");
                let cal = read_calibration(&path, &CalibrationOptions::default()).unwrap();
                assert_eq!(cal.format, format, "{file}");
                assert_same_rig(rig, &read_back(&path));
            }
        }
    }

    #[test]
    fn fisheye_round_trips_in_toml_and_is_refused_elsewhere() {
        let dir = tempfile::tempdir().unwrap();
        let rig = fisheye_rig();
        let toml = dir.path().join("fish.toml");
        write_calibration(&toml, &rig, CalibrationFormat::Auto).unwrap();
        assert_same_rig(&rig, &read_back(&toml));
        for path in [dir.path().join("fish.json"), dir.path().join("yaml")] {
            let err = write_calibration(&path, &rig, CalibrationFormat::Auto).unwrap_err();
            let text = err.to_string();
            assert!(matches!(err, WriteError::Unsupported { ref camera, .. } if camera == "fish"));
            assert!(text.contains("camera \"fish\"") && text.contains("fisheye"), "{text}");
            assert!(text.contains(&path.display().to_string()), "{text}");
            // Checked before anything is written.
            assert!(!path.exists(), "{}", path.display());
        }
        // Without the fisheye camera, YAML carries the skew and JSON refuses it.
        let mut no_fish = rig.clone();
        no_fish.cameras.retain(|c| c.name != "fish");
        let yaml = dir.path().join("yaml");
        write_calibration(&yaml, &no_fish, CalibrationFormat::OpencvYaml).unwrap();
        assert_same_rig(&no_fish, &read_back(&yaml));
        let err = write_calibration(&dir.path().join("s.json"), &no_fish, CalibrationFormat::Auto)
            .unwrap_err()
            .to_string();
        assert!(err.contains("camera \"skewed\"") && err.contains("skew 0.75"), "{err}");
    }

    #[test]
    fn toml_is_pose2sims_layout() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("Calib.toml");
        write_calibration(&path, &shelf_rig(), CalibrationFormat::Auto).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("[0]\nname = \"0\"\nsize = [ 1032.0, 776.0]\nmatrix = [ [ "));
        assert!(text.contains("distortions = [ 0.0, 0.0, 0.0, 0.0]\nrotation = [ "), "{text}");
        assert!(text.contains("fisheye = false\n\n[1]\n"), "{text}");
        assert!(text.ends_with("\n\n[metadata]\nadjusted = false\nerror = 0.0\n"), "{text}");
        // The types Pose2Sim's own files have: floats for sizes and the matrix.
        let root: toml::Table = toml::from_str(&text).unwrap();
        let cam = root["0"].as_table().unwrap();
        assert!(cam["size"].as_array().unwrap().iter().all(|v| v.is_float()));
        assert!(
            cam["matrix"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|r| r.as_array().unwrap())
                .all(|v| v.is_float())
        );
        assert_eq!(cam["fisheye"].as_bool(), Some(false));
        assert_eq!(root["metadata"]["adjusted"].as_bool(), Some(false));
        assert_eq!(root["metadata"]["error"].as_float(), Some(0.0));
        // Translation in metres, Rodrigues rotation.
        let c = &shelf_rig().cameras[0];
        let t: Vec<f64> =
            cam["translation"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
        assert!((Vector3::from_vec(t) * 1000.0 - c.translation()).norm() < 1e-9);
        let r: Vec<f64> =
            cam["rotation"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
        assert!((rotation_from_rodrigues(&Vector3::from_vec(r)) - c.rotation).abs().max() < 1e-15);
    }

    #[test]
    fn toml_keys_quote_odd_names_and_avoid_skipped_tables() {
        let dir = tempfile::tempdir().unwrap();
        let mut rig = distorted_rig();
        rig.cameras[0].name = "cam 1 \"left\" \\ é".into();
        rig.cameras[1].name = "metadata".into();
        rig.cameras[2].name = "cam_02".into();
        let path = dir.path().join("odd.toml");
        write_calibration(&path, &rig, CalibrationFormat::Auto).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("[\"cam 1 \\\"left\\\" \\\\ é\"]\n"), "{text}");
        assert!(text.contains("[cam_02_2]\nname = \"metadata\"\n"), "{text}");
        assert_same_rig(&rig, &read_back(&path));
    }

    #[test]
    fn json_is_the_benchmarks_layout_plus_resolution() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shelf.json");
        write_calibration(&path, &shelf_rig(), CalibrationFormat::Auto).unwrap();
        let ours: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let theirs: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(sweeppose_core::test_support::fixture(
                "calibration_shelf.json",
            ))
            .unwrap(),
        )
        .unwrap();
        for (name, cam) in theirs.as_object().unwrap() {
            let mine = ours[name].as_object().unwrap();
            let keys: Vec<&String> = mine.keys().collect();
            let mut expect: Vec<&String> = cam.as_object().unwrap().keys().collect();
            let resolution = "resolution".to_string();
            expect.push(&resolution);
            assert_eq!(keys, expect);
            // The centre as the file has it, to the digit.
            assert_eq!(mine["T"], cam["T"]);
        }
        assert_eq!(ours["0"]["resolution"], serde_json::json!([1032, 776]));
    }

    #[test]
    fn the_resolution_key_beats_a_known_name_and_loses_to_the_option() {
        let dir = tempfile::tempdir().unwrap();
        let mut rig = shelf_rig();
        rig.cameras.iter_mut().for_each(|c| (c.width, c.height) = (640, 480));
        // The benchmark's name alone would say 1032x776.
        let path = dir.path().join("calibration_shelf.json");
        write_calibration(&path, &rig, CalibrationFormat::Auto).unwrap();
        assert_eq!(read_back(&path).cameras[0].width, 640);
        let opts = CalibrationOptions { image_size: Some((100, 50)), ..Default::default() };
        assert_eq!(read_calibration(&path, &opts).unwrap().rig.cameras[0].height, 50);
        let text = std::fs::read_to_string(&path).unwrap().replacen("640,", "640.5,", 1);
        std::fs::write(&path, text).unwrap();
        let err = read_calibration(&path, &CalibrationOptions::default()).unwrap_err().to_string();
        assert!(err.contains("field \"resolution\": image size must be a positive whole"), "{err}");
    }

    #[test]
    fn yaml_pair_goes_to_a_folder_or_intri_path_and_one_file_elsewhere() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("calib");
        std::fs::create_dir(&sub).unwrap();
        let rig = distorted_rig();
        // Named as EasyMocap names it: the pair, in its folder.
        let path = sub.join("intri.yml");
        assert_eq!(
            write_calibration(&path, &rig, CalibrationFormat::Auto).unwrap(),
            CalibrationFormat::OpencvYaml
        );
        assert!(sub.join("intri.yml").is_file() && sub.join("extri.yml").is_file());
        assert_same_rig(&rig, &read_back(&sub));
        assert_same_rig(&rig, &read_back(&sub.join("intri.yml")));
        let intri = std::fs::read_to_string(sub.join("intri.yml")).unwrap();
        assert!(intri.starts_with("%YAML:1.0\n---\nnames:\n   - \"left\"\n"), "{intri}");
        assert!(intri.contains("H_left: 1080\nW_left: 1920\n"), "{intri}");
        assert!(!intri.contains("Rot_left"), "{intri}");
        let extri = std::fs::read_to_string(sub.join("extri.yml")).unwrap();
        assert!(extri.contains("R_left: !!opencv-matrix\n   rows: 3\n   cols: 1\n"), "{extri}");
        assert!(!extri.contains("K_left"), "{extri}");

        // Any other name: one file with both, read back from itself.
        let single = dir.path().join("rig.yml");
        write_calibration(&single, &rig, CalibrationFormat::Auto).unwrap();
        assert!(!dir.path().join("intri.yml").exists());
        let text = std::fs::read_to_string(&single).unwrap();
        assert!(text.contains("K_left") && text.contains("Rot_left"), "{text}");
        assert_eq!(text.matches("names:").count(), 1, "{text}");
        assert_same_rig(&rig, &read_back(&single));
    }

    #[test]
    fn explicit_formats_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let rig = shelf_rig();
        // An explicit format writes whatever the name.
        let path = dir.path().join("calib.txt");
        write_calibration(&path, &rig, CalibrationFormat::Pose2SimToml).unwrap();
        assert_same_rig(&rig, &read_back(&path));
        let err = write_calibration(&path, &rig, CalibrationFormat::Auto).unwrap_err().to_string();
        assert!(err.contains("'.txt' names no calibration format"), "{err}");
        let err = write_calibration(&path, &rig, CalibrationFormat::Panoptic).unwrap_err();
        assert!(err.to_string().contains("Panoptic"), "{err}");
        let err = write_calibration(&path, &Rig::new(vec![]), CalibrationFormat::Pose2SimToml)
            .unwrap_err();
        assert!(err.to_string().contains("no cameras"), "{err}");
        // A folder that does not exist and cannot be made: an I/O error naming it.
        let blocked = path.join("inside.toml");
        let err = write_calibration(&blocked, &rig, CalibrationFormat::Auto).unwrap_err();
        assert!(matches!(err, WriteError::Io { .. }), "{err}");
        assert!(err.to_string().contains(&blocked.display().to_string()), "{err}");
        assert_eq!(err.path(), blocked);
        // Values a reader would refuse are refused here.
        let mut bad = rig.clone();
        bad.cameras[2].cy = f64::NAN;
        let err = write_calibration(&path, &bad, CalibrationFormat::Pose2SimToml).unwrap_err();
        assert!(err.to_string().contains("camera \"2\": a parameter is not finite"), "{err}");
        let mut bad = rig.clone();
        bad.cameras[1].rotation[(0, 0)] += 1e-3;
        let err = write_calibration(&path, &bad, CalibrationFormat::Pose2SimToml).unwrap_err();
        assert!(err.to_string().contains("camera \"1\": rotation is not a rotation"), "{err}");
        let mut bad = rig.clone();
        bad.cameras[0].name = "a: b".into();
        let err = write_calibration(&dir.path().join("y"), &bad, CalibrationFormat::Auto)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("camera \"a: b\": the name is not an OpenCV FileStorage key"),
            "{err}"
        );
    }

    #[test]
    fn rodrigues_inverts_rotations_near_zero_and_pi() {
        let axes = [Vector3::new(0.3, -0.5, 0.8), Vector3::x(), Vector3::new(-1.0, 1.0, 0.0)];
        for axis in axes {
            let axis = axis.normalize();
            for angle in [0.0, 1e-12, 1e-6, 0.5, FRAC_PI_2 - 1e-4, 2.0, 3.0, PI - 1e-5, PI] {
                let v = axis * angle;
                let r = rotation_from_rodrigues(&v);
                let back = rodrigues_from_rotation(&r);
                let err = (rotation_from_rodrigues(&back) - r).abs().max();
                assert!(err < 1e-15, "axis {axis:?} angle {angle}: {err}");
                if angle < 3.0 {
                    assert!((back - v).norm() < 1e-15, "{back:?} vs {v:?}");
                }
            }
        }
    }
}
