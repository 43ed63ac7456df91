//! Calibration readers: each turns one calibration format into a [`Rig`] in mm.
//!
//! | format | file | convention in the file | world frame of the rig |
//! |---|---|---|---|
//! | `voxelpose` | `calibration_*.json` | `x_cam = R (X - T)`, T = centre, mm | as the file (z up for Shelf/Campus) |
//! | `panoptic` | `calibration_<seq>.json` | `x_cam = R X + t`, cm, y down | z up after the release's axis swap (default), or the file's own |
//! | `opencv-yaml` | EasyMocap `intri.yml` + `extri.yml` | `x_cam = R X + T`, unit from options | as the file |
//! | `pose2sim` | Pose2Sim / Anipose `.toml` | `x_cam = R X + t`, metres | as the file |
//!
//! [`CalibrationFormat::Auto`] decides by content, never by file name alone.
//!
//! The other way, [`write_calibration`] writes a rig as Pose2Sim TOML,
//! VoxelPose JSON or an EasyMocap YAML pair (not Panoptic), choosing by the
//! path's extension; see [`write`](mod@write).

pub mod opencv_yaml;
pub mod panoptic;
pub mod pose2sim_toml;
pub mod voxelpose;
pub mod write;

use super::{ReadError, check_finite};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::fmt;
use std::path::Path;
use std::str::FromStr;
use sweeppose_core::rig::Rig;

pub use write::{WriteError, write_calibration};

/// A calibration format, or `Auto` to decide by content.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibrationFormat {
    #[default]
    Auto,
    VoxelPose,
    Panoptic,
    OpencvYaml,
    Pose2SimToml,
}

impl CalibrationFormat {
    pub fn name(&self) -> &'static str {
        match self {
            CalibrationFormat::Auto => "auto",
            CalibrationFormat::VoxelPose => "voxelpose",
            CalibrationFormat::Panoptic => "panoptic",
            CalibrationFormat::OpencvYaml => "opencv-yaml",
            CalibrationFormat::Pose2SimToml => "pose2sim",
        }
    }
}

impl fmt::Display for CalibrationFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CalibrationFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "auto" => CalibrationFormat::Auto,
            "voxelpose" | "shelf" | "campus" => CalibrationFormat::VoxelPose,
            "panoptic" => CalibrationFormat::Panoptic,
            "opencv-yaml" | "opencv" | "easymocap" | "yaml" | "yml" => {
                CalibrationFormat::OpencvYaml
            }
            "pose2sim" | "anipose" | "toml" => CalibrationFormat::Pose2SimToml,
            _ => {
                return Err(format!(
                    "unknown calibration format '{s}' (known: auto, voxelpose, panoptic, \
                     opencv-yaml, pose2sim)"
                ));
            }
        })
    }
}

/// The HD cameras the release uses for Panoptic.
pub const PANOPTIC_DEFAULT_CAMERAS: [&str; 5] = ["00_03", "00_06", "00_12", "00_13", "00_23"];

/// Reader options; `Default` gives what each format's users expect.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    pub format: CalibrationFormat,
    /// Panoptic: the cameras to take, by name (default [`PANOPTIC_DEFAULT_CAMERAS`]).
    pub panoptic_cameras: Vec<String>,
    /// Panoptic: swap the y-down world to z up as the release does (default true).
    pub panoptic_z_up: bool,
    /// OpenCV YAML: millimetres per length unit of the file (default 1000: metres).
    pub yaml_mm_per_unit: f64,
    /// Image size `(width, height)` for every camera, for formats that lack it
    /// (VoxelPose JSON, EasyMocap YAML without `H_`/`W_`), or to override.
    pub image_size: Option<(u32, u32)>,
    /// More cameras than this is an error ([`DEFAULT_MAX_CAMERAS`]): the sweep's
    /// cost grows with the square of the camera count.
    pub max_cameras: usize,
}

/// The default cap on cameras per rig; raise it with `--max-cameras`.
pub const DEFAULT_MAX_CAMERAS: usize = 1000;

impl Default for CalibrationOptions {
    fn default() -> Self {
        CalibrationOptions {
            format: CalibrationFormat::Auto,
            panoptic_cameras: PANOPTIC_DEFAULT_CAMERAS.iter().map(|s| s.to_string()).collect(),
            panoptic_z_up: true,
            yaml_mm_per_unit: 1000.0,
            image_size: None,
            max_cameras: DEFAULT_MAX_CAMERAS,
        }
    }
}

/// A rig as read, with the format used and what the reader had to decide.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub rig: Rig,
    pub format: CalibrationFormat,
    /// Things a user should know (e.g. an image size that was estimated).
    pub notes: Vec<String>,
}

/// Reads a calibration file (or, for OpenCV YAML, a folder holding
/// `intri.yml` and `extri.yml`) into a rig.
pub fn read_calibration(
    path: &Path,
    options: &CalibrationOptions,
) -> Result<Calibration, ReadError> {
    let format = match options.format {
        CalibrationFormat::Auto => detect_format(path)?,
        f => f,
    };
    let mut calibration = match format {
        CalibrationFormat::VoxelPose => voxelpose::read(path, options)?,
        CalibrationFormat::Panoptic => panoptic::read(path, options)?,
        CalibrationFormat::OpencvYaml => opencv_yaml::read(path, options)?,
        CalibrationFormat::Pose2SimToml => pose2sim_toml::read(path, options)?,
        CalibrationFormat::Auto => unreachable!("detect_format never returns Auto"),
    };
    if let Some((w, h)) = options.image_size {
        for cam in &mut calibration.rig.cameras {
            cam.width = w;
            cam.height = h;
        }
    }
    if calibration.rig.len() > options.max_cameras {
        return Err(ReadError::format(
            path,
            "cameras",
            format!(
                "{} cameras; the cap is {} (--max-cameras raises it)",
                calibration.rig.len(),
                options.max_cameras
            ),
        ));
    }
    check_rig(path, &calibration.rig)?;
    snap_rotations(&mut calibration);
    Ok(calibration)
}

/// Replaces each camera's `R` by the nearest rotation.
///
/// Files print `R` to a few digits (Shelf's is orthonormal only to ~1e-6), and
/// `Camera` inverts `R` by its transpose: left as read, back-projecting and
/// re-projecting a corner pixel of Shelf misses it by 2e-4 px. Snapping moves
/// Shelf's pixels by under 2e-3 px (1.7e-3 measured over its floor area), far
/// below any detector's noise; a larger correction (still within `check_rig`'s
/// 1e-3) is reported in the notes.
fn snap_rotations(calibration: &mut Calibration) {
    for cam in &mut calibration.rig.cameras {
        let r = cam.rotation;
        let err = (r * r.transpose() - Matrix3::identity()).abs().max();
        if err <= 1e-12 {
            continue;
        }
        // The centre is the file's (or derived from t with the file's R); keep it.
        cam.rotation = nearest_rotation(&r);
        if err > 1e-5 {
            calibration.notes.push(format!(
                "camera \"{}\": rotation was orthonormal only to {err:.1e}; replaced by the \
                 nearest rotation",
                cam.name
            ));
        }
    }
}

/// The rotation nearest to `r` (in the Frobenius norm), by SVD; `r` itself
/// where the SVD fails (never for a finite matrix).
pub fn nearest_rotation(r: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = r.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return *r;
    };
    let mut snapped = u * v_t;
    if snapped.determinant() < 0.0 {
        // A reflection is nearest: flip the weakest direction. Unreachable for
        // what check_rig passes (det near 1); kept so the result is a rotation.
        let mut u = u;
        u.column_mut(2).neg_mut();
        snapped = u * v_t;
    }
    snapped
}

/// Decides the format of a calibration by its content.
pub fn detect_format(path: &Path) -> Result<CalibrationFormat, ReadError> {
    if path.is_dir() {
        if path.join("intri.yml").exists() || path.join("extri.yml").exists() {
            return Ok(CalibrationFormat::OpencvYaml);
        }
        return Err(ReadError::format(
            path,
            "folder",
            "a calibration folder must hold EasyMocap's intri.yml and extri.yml",
        ));
    }
    let text = super::read_text(path)?;
    let head = text.trim_start();
    if head.starts_with("%YAML") || text.contains("!!opencv-matrix") {
        return Ok(CalibrationFormat::OpencvYaml);
    }
    if head.starts_with('{') {
        let value: serde_json::Value = super::parse_json(path, &text)?;
        if value.get("cameras").is_some_and(|c| c.is_array()) {
            return Ok(CalibrationFormat::Panoptic);
        }
        let first_camera = value.as_object().and_then(|obj| obj.values().next());
        if first_camera.is_some_and(|cam| cam.get("R").is_some() && cam.get("fx").is_some()) {
            return Ok(CalibrationFormat::VoxelPose);
        }
        return Err(ReadError::format(
            path,
            "top level",
            "JSON that is neither a Panoptic calibration (a \"cameras\" list) nor a \
             VoxelPose one (objects with \"R\", \"T\", \"fx\", ...); give --format",
        ));
    }
    // TOML files may open with `#` comments (hand-edited or Anipose-written ones).
    let first_toml_line =
        text.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#')).unwrap_or("");
    if first_toml_line.starts_with('[') && text.contains("matrix") {
        return Ok(CalibrationFormat::Pose2SimToml);
    }
    Err(ReadError::format(
        path,
        "start of file",
        "unknown calibration format (expected VoxelPose or Panoptic JSON, OpenCV YAML, or \
         Pose2Sim TOML); give --format",
    ))
}

/// Checks what every rig must satisfy, whatever the format.
fn check_rig(path: &Path, rig: &Rig) -> Result<(), ReadError> {
    if rig.cameras.is_empty() {
        return Err(ReadError::format(path, "whole file", "no cameras"));
    }
    for (i, cam) in rig.cameras.iter().enumerate() {
        let place = format!("camera \"{}\"", cam.name);
        if rig.cameras[..i].iter().any(|c| c.name == cam.name) {
            return Err(ReadError::format(path, place, "camera name appears twice"));
        }
        if !(cam.fx > 0.0 && cam.fy > 0.0) {
            return Err(ReadError::format(path, place, "focal lengths must be positive"));
        }
        if cam.width == 0 || cam.height == 0 {
            return Err(ReadError::format(path, place, "image size must be positive"));
        }
        let r = cam.rotation;
        let err = (r * r.transpose() - Matrix3::identity()).abs().max();
        if !err.is_finite() || err > 1e-3 || (r.determinant() - 1.0).abs() > 1e-3 {
            return Err(ReadError::format(
                path,
                place,
                format!(
                    "rotation is not a rotation matrix (|R Rᵀ - I| = {err:.2e}, det = {:.4})",
                    r.determinant()
                ),
            ));
        }
        let all =
            [cam.fx, cam.fy, cam.cx, cam.cy, cam.skew, cam.center.x, cam.center.y, cam.center.z];
        if all.iter().any(|v| !v.is_finite())
            || cam.distortion.coefficients().iter().any(|v| !v.is_finite())
        {
            return Err(ReadError::format(path, place, "a parameter is not finite"));
        }
    }
    Ok(())
}

/// A rotation matrix from a Rodrigues (axis-angle) vector.
pub fn rotation_from_rodrigues(v: &Vector3<f64>) -> Matrix3<f64> {
    *Rotation3::new(*v).matrix()
}

/// The Rodrigues (axis-angle) vector of a rotation matrix, the inverse of
/// [`rotation_from_rodrigues`], for the writers.
///
/// The angle comes from `atan2(sin, cos)` rather than `acos` of the trace,
/// which loses half the digits near 0 and π; near π, where the antisymmetric
/// part vanishes, the axis comes from the symmetric part instead. Either way
/// a written rotation reads back to ~1e-16.
pub fn rodrigues_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    // `sin θ · axis`, from the antisymmetric part.
    let v = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
    let s = v.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if c > 0.0 {
        // θ < π/2: `v` is well conditioned, and θ / sin θ tends to 1 at 0.
        return if s == 0.0 { Vector3::zeros() } else { v * (theta / s) };
    }
    // (R + Rᵀ)/2 - cos θ I = (1 - cos θ) a aᵀ: its column with the largest
    // diagonal (at least a third of 1 - cos θ >= 1) is the axis up to sign,
    // and `v` (sin θ >= 0) gives the sign.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let i = (0..3).fold(0, |best, j| if b[(j, j)] > b[(best, best)] { j } else { best });
    let column = b.column(i).into_owned();
    let mut axis = column / column.norm();
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// `place` narrowed to one field: `camera "00_03", field "K"`.
pub(crate) fn field_place(place: &str, field: &str) -> String {
    format!("{place}, field \"{field}\"")
}

/// Pinhole intrinsics as read from a 3x3 `K`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub skew: f64,
}

/// Splits a row-major 3x3 `K` into intrinsics. Rejects what [`sweeppose_core::camera::Camera`]
/// cannot represent (a bottom row other than `0 0 1`, or `K[1][0] != 0`) instead of
/// silently dropping it, since that would move every projected pixel.
pub(crate) fn intrinsics_from_k(
    path: &Path,
    place: &str,
    field: &str,
    k: &[f64],
) -> Result<Intrinsics, ReadError> {
    let here = field_place(place, field);
    if k.len() != 9 {
        return Err(ReadError::format(
            path,
            here,
            format!("expected 3x3 (9 numbers), got {} numbers", k.len()),
        ));
    }
    check_finite(path, place, field, k)?;
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || (k[8] - 1.0).abs() > 1e-12 {
        return Err(ReadError::format(
            path,
            here,
            format!(
                "not a camera matrix: expected [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got \
                 second row starting {} and bottom row [{}, {}, {}]",
                k[3], k[6], k[7], k[8]
            ),
        ));
    }
    if !(k[0] > 0.0 && k[4] > 0.0) {
        return Err(ReadError::format(
            path,
            here,
            format!("focal lengths must be positive, got fx = {}, fy = {}", k[0], k[4]),
        ));
    }
    Ok(Intrinsics { fx: k[0], fy: k[4], cx: k[2], cy: k[5], skew: k[1] })
}

/// Checks that `r` is a proper rotation, naming the field when it is not.
/// `check_rig` tests again later, but only knows the camera, not the field.
pub(crate) fn check_rotation(
    path: &Path,
    place: &str,
    field: &str,
    r: &Matrix3<f64>,
) -> Result<(), ReadError> {
    let err = (r * r.transpose() - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if !err.is_finite() || err > 1e-3 || (det - 1.0).abs() > 1e-3 {
        return Err(ReadError::format(
            path,
            field_place(place, field),
            format!("not a rotation matrix (|R Rᵀ - I| = {err:.2e}, det = {det:.4})"),
        ));
    }
    Ok(())
}

/// An image size guessed from the principal point, for files that have none.
pub(crate) fn size_from_principal_point(cx: f64, cy: f64) -> (u32, u32) {
    let side = |c: f64| (2.0 * c).round().clamp(1.0, f64::from(u32::MAX)) as u32;
    (side(cx), side(cy))
}

/// An image side given as a number (Pose2Sim writes `1088.0`): must be a positive
/// whole number that fits a `u32`.
pub(crate) fn image_side(
    path: &Path,
    place: &str,
    field: &str,
    value: f64,
) -> Result<u32, ReadError> {
    if !(value.is_finite() && value >= 1.0 && value <= f64::from(u32::MAX) && value.fract() == 0.0)
    {
        return Err(ReadError::format(
            path,
            field_place(place, field),
            format!("image size must be a positive whole number, got {value}"),
        ));
    }
    Ok(value as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn snapping_shelf_rotations_moves_pixels_by_under_two_thousandths() {
        let path =
            sweeppose_core::test_support::repo_root().join("tests/data/calibration_shelf.json");
        let raw = voxelpose::read(&path, &CalibrationOptions::default()).unwrap();
        let snapped = read_calibration(&path, &CalibrationOptions::default()).unwrap();
        let mut worst: f64 = 0.0;
        for (a, b) in raw.rig.cameras.iter().zip(&snapped.rig.cameras) {
            let r = b.rotation;
            assert!((r * r.transpose() - Matrix3::identity()).abs().max() < 1e-14);
            assert!((a.rotation - r).abs().max() < 2e-6);
            // Points over Shelf's floor area, from the floor to head height.
            for x in [-1500.0, 0.0, 1500.0] {
                for y in [-1500.0, 0.0, 1500.0] {
                    for z in [0.0, 1800.0] {
                        let p = Point3::new(x, y, z);
                        worst = worst.max((a.project(&p).pixel - b.project(&p).pixel).norm());
                    }
                }
            }
        }
        assert!(worst > 0.0 && worst < 2e-3, "{worst}");
        assert!(snapped.notes.is_empty());
    }

    /// The core's tests use a copy of this fixture's rig, written out as
    /// numbers so that they need no reader: it must stay what we read.
    #[test]
    fn the_cores_shelf_rig_is_what_the_reader_gives() {
        let path = sweeppose_core::test_support::fixture("calibration_shelf.json");
        let read = read_calibration(&path, &CalibrationOptions::default()).unwrap();
        assert_eq!(read.rig, sweeppose_core::test_support::shelf_rig());
    }
}
