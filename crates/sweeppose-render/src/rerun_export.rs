//! A whole poses file as a rerun recording (`.rrd`), behind the `rerun` feature.
//!
//! Entities, in metres (rerun's viewer and grid assume metres), z up:
//! - `world/cameras/<name>`: static `Transform3D` (camera to world) and `Pinhole`
//!   (the calibration's `fx fy cx cy` and image size; rerun draws no distortion);
//! - `world/cameras/<name>/detections`: that camera's 2D detections per frame,
//!   grey limbs and joints in pixels;
//! - `world/poses`: the 3D skeletons per frame, limbs and joints in the colours of
//!   the PNG ([`super::person_colour`]), labelled by track or place.
//!
//! Time is the sequence timeline `frame`, the frame numbers of the files. Frames
//! without poses or detections log empty batches, so nothing stale stays on screen.

use super::{RenderError, person_colour};
use std::path::Path;
use sweeppose_core::pose::{Frame, Frame3d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::COCO17_LIMBS;

const DETECTION_GREY: [u8; 3] = [150, 150, 150];

fn rr_err(e: impl std::fmt::Display) -> RenderError {
    RenderError::Rerun(e.to_string())
}

/// An entity path part from a camera name: rerun splits paths at `/`, and
/// some characters need escaping, so anything else becomes `_`.
fn part(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect()
}

/// Writes the rig, every frame of `poses` and every frame of `detections` (views in
/// rig order; may be empty) to `path`.
pub fn write_recording(
    path: &Path,
    rig: &Rig,
    poses: &[Frame3d],
    detections: &[Frame],
) -> Result<(), RenderError> {
    let rec = rerun::RecordingStreamBuilder::new("sweeppose").save(path).map_err(rr_err)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP()).map_err(rr_err)?;
    let names: Vec<String> =
        rig.cameras.iter().map(|c| format!("world/cameras/{}", part(&c.name))).collect();
    for (cam, entity) in rig.cameras.iter().zip(&names) {
        // World from camera: x_w = R^T x_c + C. rerun takes columns; the columns of
        // R^T are the rows of R.
        let r = &cam.rotation;
        let cols = [0, 1, 2].map(|i| [r[(i, 0)] as f32, r[(i, 1)] as f32, r[(i, 2)] as f32]);
        let c = cam.center.coords / 1000.0;
        let transform =
            rerun::Transform3D::from_translation_mat3x3([c.x as f32, c.y as f32, c.z as f32], cols);
        rec.log_static(entity.as_str(), &transform).map_err(rr_err)?;
        let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
            [cam.fx as f32, cam.fy as f32],
            [cam.width as f32, cam.height as f32],
        )
        .with_principal_point([cam.cx as f32, cam.cy as f32])
        .with_image_plane_distance(0.5);
        rec.log_static(entity.as_str(), &pinhole).map_err(rr_err)?;
    }
    for frame in poses {
        rec.set_time_sequence("frame", frame.number as i64);
        let mut strips: Vec<Vec<[f32; 3]>> = Vec::new();
        let mut strip_colours = Vec::new();
        let mut points = Vec::new();
        let mut point_colours = Vec::new();
        for (i, pose) in frame.poses.iter().enumerate() {
            let colour = rerun::Color::from_rgb(
                person_colour(i, pose.track_id)[0],
                person_colour(i, pose.track_id)[1],
                person_colour(i, pose.track_id)[2],
            );
            let at = |j: usize| {
                let k = &pose.keypoints[j];
                (k.confidence > 0.0)
                    .then(|| [(k.x / 1000.0) as f32, (k.y / 1000.0) as f32, (k.z / 1000.0) as f32])
            };
            for &(a, b) in COCO17_LIMBS.iter() {
                if let (Some(pa), Some(pb)) = (at(a), at(b)) {
                    strips.push(vec![pa, pb]);
                    strip_colours.push(colour);
                }
            }
            for j in 0..pose.keypoints.len() {
                if let Some(p) = at(j) {
                    points.push(p);
                    point_colours.push(colour);
                }
            }
        }
        rec.log(
            "world/poses/limbs",
            &rerun::LineStrips3D::new(strips).with_colors(strip_colours).with_radii([0.015f32]),
        )
        .map_err(rr_err)?;
        rec.log(
            "world/poses/joints",
            &rerun::Points3D::new(points).with_colors(point_colours).with_radii([0.025f32]),
        )
        .map_err(rr_err)?;
    }
    for frame in detections {
        rec.set_time_sequence("frame", frame.number as i64);
        for (c, entity) in names.iter().enumerate() {
            let views = frame.views.get(c).map(Vec::as_slice).unwrap_or(&[]);
            let mut strips: Vec<Vec<[f32; 2]>> = Vec::new();
            let mut points = Vec::new();
            for pose in views {
                let at = |j: usize| {
                    let k = &pose.keypoints[j];
                    k.is_present().then(|| [k.x as f32, k.y as f32])
                };
                for &(a, b) in COCO17_LIMBS.iter() {
                    if let (Some(pa), Some(pb)) = (at(a), at(b)) {
                        strips.push(vec![pa, pb]);
                    }
                }
                points.extend((0..pose.keypoints.len()).filter_map(at));
            }
            let grey =
                rerun::Color::from_rgb(DETECTION_GREY[0], DETECTION_GREY[1], DETECTION_GREY[2]);
            rec.log(
                format!("{entity}/detections/limbs"),
                &rerun::LineStrips2D::new(strips).with_colors([grey]),
            )
            .map_err(rr_err)?;
            rec.log(
                format!("{entity}/detections/joints"),
                &rerun::Points2D::new(points).with_colors([grey]).with_radii([2.0f32]),
            )
            .map_err(rr_err)?;
        }
    }
    rec.flush_blocking().map_err(rr_err)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};
    use sweeppose_core::test_support::rig_of as rig;

    #[test]
    fn a_recording_is_written() {
        let r = rig(&["a", "cam 2"]);
        let pose = Pose3d {
            keypoints: vec![Keypoint3d { x: 1.0, y: 2.0, z: 3.0, confidence: 0.5 }; 17],
            score: 0.5,
            track_id: Some(1),
        };
        let poses = vec![Frame3d { number: 3, poses: vec![pose] }];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.rrd");
        write_recording(&path, &r, &poses, &[Frame::empty(3, 2)]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.len() > 100, "{} bytes", bytes.len());
        assert_eq!(part("cam 2/x"), "cam_2_x");
    }
}
