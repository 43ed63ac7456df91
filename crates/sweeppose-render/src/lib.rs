//! Pictures of one frame's result, to see at a glance where 3D and 2D disagree.
//!
//! [`render`] draws into an RGB buffer, [`frame_png`] writes it as a PNG. The
//! picture (sizes follow [`RenderOptions::panel_width`]):
//!
//! ```text
//! +--------------------------------------------------------------------------+
//! | frame N: P people   [■ person 0] [■ track 7] ...          (colour legend) |
//! +----------------------------+-------------+-------------+-----------------+
//! |                            | cam name    | cam name    | cam name        |
//! |  3D view (square):         | +---------+ | +---------+ | +-------------+ |
//! |  oblique orthographic,     | | image   | | | image   | | |             | |
//! |  ground grid z = 0, 1 m,   | | frame   | | |         | | |             | |
//! |  world axes x y z (1 m),   | +---------+ | +---------+ | +-------------+ |
//! |  camera frustums + names,  | cam name    | cam name    |                 |
//! |  one colour per person     | +---------+ | +---------+ |                 |
//! |                            | | ...     | | | ...     | |                 |
//! +----------------------------+-------------+-------------+-----------------+
//! ```
//!
//! - The 3D view looks down from [`RenderOptions::elevation_deg`] above the ground
//!   and from azimuth [`RenderOptions::azimuth_deg`], fitted to the camera centres,
//!   the placed joints and the grid (which spans their ground footprint).
//! - Each camera panel is the camera's `width x height` image frame, scaled (4:3
//!   cells; other aspects are letterboxed). The 2D detections are thin grey; the 3D
//!   skeletons reprojected with the camera's full model (distortion included) are
//!   drawn on top in the person's colour, clipped to the image frame. Where 3D and
//!   2D agree the grey is hidden; where they disagree it shows.
//! - A person's colour comes from its `track_id` when it has one (stable over
//!   frames), else from its place in the frame ([`person_colour`]).
//! - Joints of confidence 0 (not placed) and limbs touching them are not drawn, nor
//!   are joints behind a camera in its panel.
//!
//! Text uses DejaVu Sans, shipped in `assets/fonts` (licence beside it) and drawn
//! by plotters' pure-Rust `ab_glyph` path, so no system font library is needed.
//!
//! [`rig`] draws a calibrated rig from above and from the side, with people
//! between the cameras ([`render_rig`], [`rig_png`]), to check a calibration.
//!
//! [`curves`] draws a training log's curves.
//!
//! With the `rerun` cargo feature, `rerun_export` writes a whole poses file as a
//! rerun recording.

pub mod curves;
mod draw;
pub mod layout;
#[cfg(feature = "rerun")]
pub mod rerun_export;
pub mod rig;

pub use layout::{Layout, Panel, Rect, View3d};
pub use rig::{RenderedRig, RigLayout, RigOptions, render_rig, rig_png};

use std::path::{Path, PathBuf};
use sweeppose_core::pose::{Frame, Frame3d};
use sweeppose_core::rig::Rig;

/// How the picture looks.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Width of one camera cell, px (at least 160); every other size follows.
    pub panel_width: u32,
    /// Direction the 3D view looks from, degrees about z (0 = from +x).
    pub azimuth_deg: f64,
    /// Height of the 3D viewpoint above the ground plane, degrees.
    pub elevation_deg: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { panel_width: 400, azimuth_deg: -60.0, elevation_deg: 35.0 }
    }
}

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: encoding PNG: {source}", path.display())]
    Encode {
        path: PathBuf,
        #[source]
        source: png::EncodingError,
    },
    #[error("drawing: {0}")]
    Draw(String),
    /// The rerun SDK failed (only with the `rerun` feature).
    #[error("rerun: {0}")]
    Rerun(String),
}

/// An 8-bit RGB picture, rows top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// `3 * width * height` bytes.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// The colour at `(x, y)`, or `None` outside the picture.
    pub fn pixel(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }
}

/// A rendered frame and the geometry it was drawn with.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub image: RgbImage,
    pub layout: Layout,
}

/// Distinct, saturated colours that read on white and on light grey; grey itself
/// is left out because it marks the 2D detections.
pub(crate) const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
    [0, 0, 128],
];

/// The colour of the pose at `index` in its frame: by `track_id` when present,
/// so a tracked person keeps its colour from frame to frame.
pub fn person_colour(index: usize, track_id: Option<u64>) -> [u8; 3] {
    let key = match track_id {
        Some(t) => (t % PALETTE.len() as u64) as usize,
        None => index % PALETTE.len(),
    };
    PALETTE[key]
}

/// The font, registered with plotters once per process.
fn register_font() -> Result<(), RenderError> {
    static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
    static DONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT)
            .is_ok()
    });
    if ok { Ok(()) } else { Err(RenderError::Draw("the shipped font does not load".into())) }
}

/// Draws frame `frame` of a result: the 3D view and one panel per camera of
/// `rig`, with `detections` (the same frame's 2D poses, views in rig order)
/// in grey when given.
pub fn render(
    rig: &Rig,
    frame: &Frame3d,
    detections: Option<&Frame>,
    options: &RenderOptions,
) -> Result<Rendered, RenderError> {
    register_font()?;
    let layout = Layout::new(rig, frame, options);
    let mut data = vec![0u8; 3 * layout.width as usize * layout.height as usize];
    draw::draw(&mut data, &layout, rig, frame, detections)?;
    Ok(Rendered { image: RgbImage { width: layout.width, height: layout.height, data }, layout })
}

/// [`render`], written to `path` as a PNG.
pub fn frame_png(
    path: &Path,
    rig: &Rig,
    frame: &Frame3d,
    detections: Option<&Frame>,
    options: &RenderOptions,
) -> Result<(), RenderError> {
    let rendered = render(rig, frame, detections, options)?;
    write_png(path, &rendered.image)
}

/// Writes an RGB picture as an 8-bit PNG.
pub fn write_png(path: &Path, image: &RgbImage) -> Result<(), RenderError> {
    let io = |source| RenderError::Io { path: path.to_path_buf(), source };
    let encode = |source| RenderError::Encode { path: path.to_path_buf(), source };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(encode)?;
    writer.write_image_data(&image.data).map_err(encode)?;
    writer.finish().map_err(encode)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use rand::SeedableRng;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};
    use sweeppose_core::synth::figure::Figure;
    use sweeppose_core::synth::{ObserveParams, observe};
    use sweeppose_io::calibration::{CalibrationOptions, read_calibration};

    fn shelf() -> Rig {
        let path =
            sweeppose_core::test_support::repo_root().join("tests/data/calibration_shelf.json");
        read_calibration(&path, &CalibrationOptions::default()).unwrap().rig
    }

    fn pose3d(joints: &[Point3<f64>; 17], track_id: Option<u64>) -> Pose3d {
        Pose3d {
            keypoints: joints
                .iter()
                .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 0.9 })
                .collect(),
            score: 0.9,
            track_id,
        }
    }

    /// Two people far apart on the Shelf rig, their detections, the render.
    fn scene() -> (Rig, Frame3d, Frame, Rendered) {
        let rig = shelf();
        let people = vec![
            Figure::standing(-500.0, -800.0, 0.3).joints(),
            Figure { arm_raise: 1.2, ..Figure::standing(1500.0, 700.0, 2.0) }.joints(),
        ];
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (det, _) = observe(&rig, &people, &ObserveParams { noise_px: 0.0 }, 7, &mut rng);
        let frame = Frame3d {
            number: 7,
            poses: vec![pose3d(&people[0], None), pose3d(&people[1], Some(4))],
        };
        let rendered = render(&rig, &frame, Some(&det), &RenderOptions::default()).unwrap();
        (rig, frame, det, rendered)
    }

    fn at(r: &Rendered, p: (f64, f64)) -> [u8; 3] {
        r.image.pixel(p.0.round() as i64, p.1.round() as i64).unwrap()
    }

    #[test]
    fn reprojected_joints_have_their_persons_colour_in_every_panel() {
        let (rig, frame, _, r) = scene();
        let mut checked = 0;
        for (c, cam) in rig.cameras.iter().enumerate() {
            for (i, pose) in frame.poses.iter().enumerate() {
                let colour = person_colour(i, pose.track_id);
                // The hips: torso joints, least likely to be covered by the other person.
                for j in [11, 12] {
                    let k = &pose.keypoints[j];
                    let proj = cam.project(&Point3::new(k.x, k.y, k.z));
                    if !(proj.in_front && cam.contains(&proj.pixel)) {
                        continue;
                    }
                    let p = r.layout.panel_pixel(c, &proj.pixel);
                    assert_eq!(
                        at(&r, p),
                        colour,
                        "camera {}, pose {i}, joint {j} at {p:?}",
                        cam.name
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 10, "only {checked} joints were in view");
    }

    #[test]
    fn joints_have_their_persons_colour_in_the_3d_view_and_track_colours_are_stable() {
        let (_, frame, _, r) = scene();
        for (i, pose) in frame.poses.iter().enumerate() {
            let k = &pose.keypoints[0];
            let p = r.layout.view.pixel(&Point3::new(k.x, k.y, k.z));
            assert_eq!(at(&r, p), person_colour(i, pose.track_id), "pose {i}");
        }
        // A tracked person's colour does not depend on where it is listed.
        assert_eq!(person_colour(0, Some(4)), person_colour(9, Some(4)));
        assert_ne!(person_colour(0, None), person_colour(1, None));
    }

    #[test]
    fn detections_are_grey_where_no_reprojection_covers_them() {
        let (rig, _, det, _) = scene();
        // Without 3D poses, the detections alone show, in grey.
        let empty = Frame3d { number: 7, poses: vec![] };
        let r = render(&rig, &empty, Some(&det), &RenderOptions::default()).unwrap();
        let mut grey = 0;
        for (c, poses) in det.views.iter().enumerate() {
            for pose in poses {
                let k = &pose.keypoints[11];
                if k.is_present() {
                    let p = r.layout.panel_pixel(c, &nalgebra::Point2::new(k.x, k.y));
                    assert_eq!(at(&r, p), [125, 125, 125]);
                    grey += 1;
                }
            }
        }
        assert!(grey >= 5, "only {grey} detections");
    }

    #[test]
    fn joints_of_confidence_zero_are_not_drawn() {
        let rig = shelf();
        let mut pose = pose3d(&Figure::standing(0.0, 0.0, 0.0).joints(), None);
        // An unplaced joint is stored at the origin; a figure at the origin would
        // cover it, so move the figure and check the origin stays unpainted.
        for k in pose.keypoints.iter_mut() {
            k.x += 1500.0;
        }
        pose.keypoints[0] = Keypoint3d { x: 0.0, y: 0.0, z: 0.0, confidence: 0.0 };
        let frame = Frame3d { number: 0, poses: vec![pose] };
        let r = render(&rig, &frame, None, &RenderOptions::default()).unwrap();
        let colour = person_colour(0, None);
        for (c, cam) in rig.cameras.iter().enumerate() {
            let proj = cam.project(&Point3::origin());
            if proj.in_front && cam.contains(&proj.pixel) {
                assert_ne!(at(&r, r.layout.panel_pixel(c, &proj.pixel)), colour, "camera {c}");
            }
        }
        let k = &frame.poses[0].keypoints[5];
        let shoulder = r.layout.view.pixel(&Point3::new(k.x, k.y, k.z));
        assert_eq!(at(&r, shoulder), colour, "placed joints are drawn");
    }

    #[test]
    fn png_is_written_and_errors_name_the_file() {
        let (rig, frame, det, r) = scene();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        frame_png(&path, &rig, &frame, Some(&det), &RenderOptions::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let info = decoder.read_info().unwrap();
        assert_eq!((info.info().width, info.info().height), (r.image.width, r.image.height));
        let bad = dir.path().join("no/such/dir/f.png");
        let e = frame_png(&bad, &rig, &frame, None, &RenderOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no/such/dir/f.png"), "{e}");
    }
}
