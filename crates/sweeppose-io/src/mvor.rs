//! MVOR (Srivastav et al. 2018): a real 3-camera operating room. This module owns
//! reading its calibration, its manual 3D ground truth and its 2D detection files.
//!
//! - [`read_calibration`]: `camma_mvor_2018.json`'s `cameras_info.camParams`, a
//!   [`Rig`] of cameras `"1"`, `"2"`, `"3"` whose world frame is **camera 1's
//!   frame**, in mm (the file's `extrinsics[i]` map camera i to camera 1).
//! - [`read_ground_truth`]: `annotations3D` grouped into [`MvorFrame`]s, in the
//!   dataset's own 10-joint upper-body layout ([`MvorJoint`]).
//! - [`read_detections`]: `openpose_kps.json` / `rtpose_kps.json`, one
//!   [`Frame`] of COCO-17 poses per multi-view frame, views in rig order.
//! - [`read_moments`]: when each multi-view frame was taken, as a frame
//!   number on the cameras' 30 fps clock.
//! - [`read_room_rig`]: the rig in the room's frame, z up, floor at 0 (for
//!   synthetic people on MVOR's rig).
//!
//! An image id is day (1 digit), camera (3 digits), frame (7 digits):
//! `10020000017` = day 1, camera 2, frame 17. MVOR frames are **sampled, not
//! video**: consecutive numbers are not consecutive moments. Both readers
//! number a multi-view frame with [`frame_number`], so ground truth and
//! detections meet; a run that tracks renumbers the frames by
//! [`read_moments`] first, so that the tracker sees the gaps between them.
//!
//! The data is CC BY-NC-SA: tests read it from `../shared/data/mvor` only.

use crate::{ReadError, check_finite, parse_json, read_text};
use nalgebra::{Matrix3, Matrix4, Point3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::pose::{Frame, Keypoint2d, Keypoint3d, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

/// One joint of MVOR's 10-joint upper-body layout, in file order.
///
/// COCO-17 has the shoulders, elbows, wrists and hips ([`MvorJoint::coco17_index`]);
/// it has no head or neck joint (COCO's head is nose, eyes and ears), so those two
/// map to nothing and an evaluation in COCO-17 leaves them out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MvorJoint {
    Head,
    Neck,
    LeftShoulder,
    RightShoulder,
    LeftHip,
    RightHip,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
}

impl MvorJoint {
    /// The file's names (`categories[0].keypoints`), in its order.
    pub const NAMES: [&'static str; 10] = [
        "head",
        "neck",
        "left_shoulder",
        "right_shoulder",
        "left_hip",
        "right_hip",
        "left_elbow",
        "right_elbow",
        "left_wrist",
        "right_wrist",
    ];

    /// The joint's name in the file.
    pub fn name(self) -> &'static str {
        MvorJoint::NAMES[self as usize]
    }

    /// Each joint's COCO-17 index, in file order; `None` for head and neck.
    pub const COCO17: [Option<usize>; 10] =
        [None, None, Some(5), Some(6), Some(11), Some(12), Some(7), Some(8), Some(9), Some(10)];

    /// Its COCO-17 index; `None` for head and neck, which COCO-17 lacks.
    pub fn coco17_index(self) -> Option<usize> {
        MvorJoint::COCO17[self as usize]
    }
}

/// One annotated 3D joint: camera 1's frame (= the rig's world), mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MvorKeypoint3d {
    pub position: Point3<f64>,
    /// COCO's flag: 2 visible, 1 annotated but occluded, 0 missing. The file
    /// has a few joints at exactly (0, 0, 0) flagged 1: they are read as 0.
    pub visibility: u8,
}

impl MvorKeypoint3d {
    pub fn is_present(&self) -> bool {
        self.visibility > 0
    }
}

/// One person of a multi-view frame's 3D ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct MvorPerson {
    /// The file's `person_id`: the same person's 2D `annotations` carry it.
    pub person_id: i64,
    /// Indexed by `MvorJoint as usize`.
    pub joints: [MvorKeypoint3d; 10],
}

impl MvorPerson {
    /// COCO-17 joints (world mm, confidence 1); joints MVOR lacks (face, legs)
    /// or did not annotate have confidence 0, the crate's missing rule.
    pub fn to_coco17(&self) -> Vec<Keypoint3d> {
        let mut out = vec![Keypoint3d::default(); 17];
        for (k, coco) in self.joints.iter().zip(MvorJoint::COCO17) {
            if let (Some(i), true) = (coco, k.is_present()) {
                let p = k.position;
                out[i] = Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 };
            }
        }
        out
    }
}

/// One multi-view frame's 3D ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct MvorFrame {
    pub day: u8,
    /// The frame number within the day (the images' file names).
    pub frame: u32,
    pub people: Vec<MvorPerson>,
}

impl MvorFrame {
    /// [`frame_number`] of this frame: the `number` of its detections' [`Frame`].
    pub fn number(&self) -> u64 {
        frame_number(self.day, self.frame)
    }
}

/// A unique, increasing number for a multi-view frame over all four days:
/// `day * 10_000_000 + frame` (frames have 7 digits, so days never overlap).
pub fn frame_number(day: u8, frame: u32) -> u64 {
    u64::from(day) * 10_000_000 + u64::from(frame)
}

/// An image id's (day, camera, frame), or `None` unless it has the 11 digits
/// day (1..=9), camera (3), frame (7).
pub fn decode_image_id(id: u64) -> Option<(u8, u16, u32)> {
    let day = id / 10_000_000_000;
    if !(1..=9).contains(&day) {
        return None;
    }
    let camera = (id / 10_000_000) % 1000;
    let frame = id % 10_000_000;
    Some((day as u8, camera as u16, frame as u32))
}

#[derive(Deserialize)]
struct CalibrationFile {
    cameras_info: CamerasInfo,
}

#[derive(Deserialize)]
struct CamerasInfo {
    #[serde(rename = "camParams")]
    cam_params: CamParams,
}

#[derive(Deserialize)]
struct CamParams {
    intrinsics: Vec<Intrinsics>,
    extrinsics: Vec<Vec<f64>>,
    #[serde(rename = "firstCamToRoomRef", default)]
    first_cam_to_room: Vec<f64>,
}

#[derive(Deserialize)]
struct Intrinsics {
    focallength: [f64; 2],
    principalpoint: [f64; 2],
    distortion: [f64; 5],
    imagesize: [u32; 2],
    #[serde(default)]
    skew_value: f64,
}

/// Reads the rig from `camma_mvor_2018.json`: cameras `"1"`, `"2"`, `"3"`, world =
/// camera 1's frame, mm. `distortion` is (k1, k2, k3, p1, p2), as the dataset's
/// README found: OpenCV's order (k1, k2, p1, p2, k3) reprojects badly.
pub fn read_calibration(path: &Path) -> Result<Rig, ReadError> {
    let file: CalibrationFile = parse_json(path, &read_text(path)?)?;
    let params = file.cameras_info.cam_params;
    if params.intrinsics.len() != params.extrinsics.len() || params.intrinsics.is_empty() {
        let (i, e) = (params.intrinsics.len(), params.extrinsics.len());
        let msg = format!("{i} intrinsics and {e} extrinsics: expected one of each per camera");
        return Err(ReadError::format(path, "cameras_info.camParams", msg));
    }
    let mut cameras = Vec::with_capacity(params.intrinsics.len());
    for (i, (intr, ext)) in params.intrinsics.iter().zip(&params.extrinsics).enumerate() {
        let name = (i + 1).to_string();
        let place = format!("cameras_info.camParams, camera \"{name}\"");
        let [fx, fy] = intr.focallength;
        let [cx, cy] = intr.principalpoint;
        let [width, height] = intr.imagesize;
        let [k1, k2, k3, p1, p2] = intr.distortion;
        check_finite(path, &place, "focallength, principalpoint", &[fx, fy, cx, cy])?;
        check_finite(path, &place, "distortion", &intr.distortion)?;
        check_finite(path, &place, "extrinsics", ext)?;
        if ext.len() != 16 {
            let msg = format!("\"extrinsics\" has {} numbers, expected 16 (4x4)", ext.len());
            return Err(ReadError::format(path, place, msg));
        }
        // Row-major 4x4 taking camera i's frame to camera 1's: X_w = R_e x + t_e,
        // so the camera's world-to-camera rotation is R_e^T and its centre is t_e.
        let e = Matrix4::from_row_slice(ext);
        let r_e: Matrix3<f64> = e.fixed_view::<3, 3>(0, 0).into_owned();
        let t_e: Vector3<f64> = e.fixed_view::<3, 1>(0, 3).into_owned();
        let off_orthonormal = (r_e.transpose() * r_e - Matrix3::identity()).abs().max();
        if off_orthonormal > 1e-3 || r_e.determinant() < 0.0 || ext[12..] != [0.0, 0.0, 0.0, 1.0] {
            let msg = "\"extrinsics\" is not a rigid transform (rotation, translation, 0 0 0 1)";
            return Err(ReadError::format(path, place, msg));
        }
        cameras.push(Camera {
            name,
            width,
            height,
            fx,
            fy,
            cx,
            cy,
            skew: intr.skew_value,
            // The file's (k1, k2, k3, p1, p2) onto the core's named fields.
            distortion: Distortion::BrownConrady { k1, k2, k3, p1, p2 },
            rotation: r_e.transpose(),
            center: Point3::from(t_e),
        });
    }
    Ok(Rig::new(cameras))
}

/// An adult's hip height standing, mm: where [`read_room_rig`] puts the
/// floor under the annotated people's median hip height.
pub const STANDING_HIP_HEIGHT_MM: f64 = 950.0;

/// The rig in MVOR's room frame, z up, with the floor at z = 0: the file's
/// `firstCamToRoomRef` (camera 1 to the room, row-major 4x4) and then a
/// vertical shift. The room frame's origin is not on the floor (the annotated
/// hips' median height is near 0) and the file gives no floor, so the floor
/// is put [`STANDING_HIP_HEIGHT_MM`] below the annotated people's median hip
/// height: right within a few centimetres for standing people, which is what
/// placing synthetic people on it needs. [`read_calibration`]'s rig (camera
/// 1 the world) is the one the ground truth is in.
pub fn read_room_rig(path: &Path) -> Result<Rig, ReadError> {
    let rig = read_calibration(path)?;
    let file: CalibrationFile = parse_json(path, &read_text(path)?)?;
    let m = &file.cameras_info.cam_params.first_cam_to_room;
    let place = "cameras_info.camParams.firstCamToRoomRef";
    if m.len() != 16 {
        let msg = format!("{} numbers, expected 16 (4x4, row-major)", m.len());
        return Err(ReadError::format(path, place, msg));
    }
    check_finite(path, place, "firstCamToRoomRef", m)?;
    let e = Matrix4::from_row_slice(m);
    let rotation: Matrix3<f64> = e.fixed_view::<3, 3>(0, 0).into_owned();
    let translation: Vector3<f64> = e.fixed_view::<3, 1>(0, 3).into_owned();
    if (rotation.transpose() * rotation - Matrix3::identity()).abs().max() > 1e-3
        || rotation.determinant() < 0.0
    {
        return Err(ReadError::format(path, place, "not a rigid transform"));
    }
    let mut hips: Vec<f64> = read_ground_truth(path)?
        .iter()
        .flat_map(|f| &f.people)
        .filter_map(|p| {
            let [l, r] = [MvorJoint::LeftHip, MvorJoint::RightHip].map(|j| &p.joints[j as usize]);
            (l.is_present() && r.is_present()).then(|| {
                let mid = (l.position.coords + r.position.coords) / 2.0;
                (rotation * mid + translation).z
            })
        })
        .collect();
    if hips.is_empty() {
        return Err(ReadError::format(
            path,
            "annotations3D",
            "no person with both hips to find the floor by",
        ));
    }
    hips.sort_by(f64::total_cmp);
    let floor = hips[hips.len() / 2] - STANDING_HIP_HEIGHT_MM;
    Ok(rig.moved(&rotation, &(translation - Vector3::new(0.0, 0.0, floor))))
}

#[derive(Deserialize)]
struct GroundTruthFile {
    #[serde(rename = "annotations3D")]
    annotations_3d: Vec<Annotation3d>,
}

#[derive(Deserialize)]
struct Annotation3d {
    image_ids: String,
    person_id: i64,
    #[serde(rename = "keypoints3D")]
    keypoints_3d: Vec<f64>,
}

/// The (day, frame) of a multi-view id `"<cam 1 image>_<cam 2 image>_<cam 3 image>"`.
fn decode_multiview_id(path: &Path, place: &str, ids: &str) -> Result<(u8, u32), ReadError> {
    let bad = |why: &str| ReadError::format(path, place, format!("image_ids \"{ids}\": {why}"));
    let mut decoded = Vec::new();
    for part in ids.split('_') {
        let id: u64 = part.parse().map_err(|_| bad("not numbers joined by '_'"))?;
        decoded.push(decode_image_id(id).ok_or_else(|| bad("not a day-camera-frame id"))?);
    }
    let cameras: Vec<u16> = decoded.iter().map(|d| d.1).collect();
    if cameras != [1, 2, 3] {
        return Err(bad("expected the images of cameras 1, 2, 3 in order"));
    }
    let (day, _, frame) = decoded[0];
    if decoded.iter().any(|d| (d.0, d.2) != (day, frame)) {
        return Err(bad("its images are of different days or frames"));
    }
    Ok((day, frame))
}

/// True when `b` is `a` entered again: the same `person_id` and at least half
/// the joints bit-identical (a different person never shares exact floats).
fn is_reentry(a: &MvorPerson, b: &MvorPerson) -> bool {
    let same = a.joints.iter().zip(&b.joints).filter(|(x, y)| x.position == y.position).count();
    a.person_id == b.person_id && 2 * same >= a.joints.len()
}

/// Reads `annotations3D` of `camma_mvor_2018.json`: one [`MvorFrame`] per
/// multi-view frame that has 3D ground truth, sorted by [`frame_number`].
///
/// Multi-view frames without any 3D annotation (103 of 732) are left out rather
/// than returned empty: unannotated is not the same as nobody there.
///
/// A person entered twice in a frame would count as a missed person in any
/// evaluation, so a second entry with the same `person_id` that shares at least
/// half its joints exactly with the first is dropped and the first kept. The
/// file has 3 (one identical, two with 1 and 5 joints moved by 15-165 mm), so
/// 1,058 of its 1,061 entries remain. Day 4 frame 38 has two entries with
/// `person_id` 0 that differ everywhere: two people, both kept.
pub fn read_ground_truth(path: &Path) -> Result<Vec<MvorFrame>, ReadError> {
    let file: GroundTruthFile = parse_json(path, &read_text(path)?)?;
    let mut frames: BTreeMap<(u8, u32), Vec<MvorPerson>> = BTreeMap::new();
    for (i, ann) in file.annotations_3d.iter().enumerate() {
        let place = format!("annotations3D[{i}]");
        let key = decode_multiview_id(path, &place, &ann.image_ids)?;
        // 12 points of (x, y, z, visibility); only the first 10 are joints.
        let k = &ann.keypoints_3d;
        if k.len() < 40 || k.len() % 4 != 0 {
            let msg = format!("\"keypoints3D\" has {} numbers, expected 4 per point", k.len());
            return Err(ReadError::format(path, place, msg));
        }
        check_finite(path, &place, "keypoints3D", &k[..40])?;
        let joints = std::array::from_fn(|j| {
            let q = &k[4 * j..4 * j + 4];
            let position = Point3::new(q[0], q[1], q[2]);
            // (0, 0, 0) is the optical centre of camera 1: a placeholder, not a joint.
            let unset = position == Point3::origin();
            let visibility = if unset { 0 } else { q[3].clamp(0.0, 2.0).round() as u8 };
            MvorKeypoint3d { position, visibility }
        });
        let person = MvorPerson { person_id: ann.person_id, joints };
        let people = frames.entry(key).or_default();
        if !people.iter().any(|q| is_reentry(q, &person)) {
            people.push(person);
        }
    }
    Ok(frames.into_iter().map(|((day, frame), people)| MvorFrame { day, frame, people }).collect())
}

/// The rate of MVOR's cameras: consecutive captures are 1/30 s apart.
pub const RATE_HZ: f64 = 30.0;

#[derive(Deserialize)]
struct MomentsFile {
    multiview_images: Vec<MultiviewImage>,
}

#[derive(Deserialize)]
struct MultiviewImage {
    id: String,
    images: Vec<CapturedImage>,
}

#[derive(Deserialize)]
struct CapturedImage {
    date_captured: String,
}

/// Seconds since midnight of a `"YYYY-MM-DD HH:MM:SS.ffffff"` time stamp, and
/// its date.
fn seconds_of_day(stamp: &str) -> Option<(&str, f64)> {
    let (date, time) = stamp.split_once(' ')?;
    let mut parts = time.split(':');
    let (h, m, s) = (parts.next()?, parts.next()?, parts.next()?);
    if parts.next().is_some() {
        return None;
    }
    let (h, m, s): (f64, f64, f64) = (h.parse().ok()?, m.parse().ok()?, s.parse().ok()?);
    (h < 24.0 && m < 60.0 && s < 61.0).then_some((date, h * 3600.0 + m * 60.0 + s))
}

/// Reads when each multi-view frame was taken (`multiview_images`, camera
/// 1's `date_captured`) and gives each [`frame_number`] its *moment*: `day *
/// 10_000_000 + round(seconds since midnight × `[`RATE_HZ`]`)`, a frame number
/// on the cameras' own clock.
///
/// MVOR's file numbers are consecutive (0, 1, 2, ...) but its frames were
/// sampled a median of 75 s apart (a few are 1-3 captures apart): numbered
/// by moment, the temporal stage sees those gaps and carries no track or
/// filter across them, while the frames that are consecutive captures keep
/// their neighbours. A day whose frames carry different dates, or two frames
/// at the same moment, is an error.
pub fn read_moments(path: &Path) -> Result<BTreeMap<u64, u64>, ReadError> {
    let file: MomentsFile = parse_json(path, &read_text(path)?)?;
    let mut moments = BTreeMap::new();
    let mut dates: BTreeMap<u8, String> = BTreeMap::new();
    let mut taken: BTreeMap<u64, u64> = BTreeMap::new();
    for (i, view) in file.multiview_images.iter().enumerate() {
        let place = format!("multiview_images[{i}]");
        let (day, frame) = decode_multiview_id(path, &place, &view.id)?;
        let stamp = view.images.first().map(|im| im.date_captured.as_str()).unwrap_or_default();
        let (date, seconds) = seconds_of_day(stamp).ok_or_else(|| {
            let msg = format!("date_captured \"{stamp}\": not \"YYYY-MM-DD HH:MM:SS.ffffff\"");
            ReadError::format(path, &place, msg)
        })?;
        if dates.entry(day).or_insert_with(|| date.to_string()) != date {
            let msg = format!("day {day} has frames of {} and of {date}", dates[&day]);
            return Err(ReadError::format(path, place, msg));
        }
        let number = frame_number(day, frame);
        let moment = frame_number(day, 0) + (seconds * RATE_HZ).round() as u64;
        if let Some(other) = taken.insert(moment, number).filter(|&o| o != number) {
            let msg = format!("taken at the same moment as frame number {other}");
            return Err(ReadError::format(path, place, msg));
        }
        moments.insert(number, moment);
    }
    Ok(moments)
}

#[derive(Deserialize)]
struct DetectedPerson {
    image_id: u64,
    coco_keypoints: Vec<f64>,
}

/// Reads `openpose_kps.json` or `rtpose_kps.json`: per multi-view frame with
/// any detection, `(day, frame)` with `frame.number` = [`frame_number`] and
/// `frame.views` in `rig` order, each pose in COCO-17, sorted by number.
///
/// The dataset's README calls `coco_keypoints` COCO-18 (OpenPose's, with a
/// neck), but the released files hold 17 triples in COCO-17 order; the joint
/// set is taken from the count (17: COCO-17, 18: OpenPose COCO-18) and
/// converted by [`Skeleton::to_coco17`]. The 10-joint `keypoints` field is
/// ignored (RTPose's is empty). A camera the rig lacks is an error.
pub fn read_detections(path: &Path, rig: &Rig) -> Result<Vec<(u8, Frame)>, ReadError> {
    let people: Vec<serde_json::Value> = parse_json(path, &read_text(path)?)?;
    let mut frames: BTreeMap<u64, (u8, Frame)> = BTreeMap::new();
    for (i, value) in people.into_iter().enumerate() {
        let person: DetectedPerson = serde_json::from_value(value)
            .map_err(|e| ReadError::format(path, format!("person [{i}]"), e.to_string()))?;
        let id = person.image_id;
        let place = format!("person [{i}] (image {id})");
        let (day, camera, frame) = decode_image_id(id)
            .ok_or_else(|| ReadError::format(path, &place, "not a day-camera-frame image id"))?;
        let view = rig.camera_index(&camera.to_string()).ok_or_else(|| {
            let msg = format!("camera \"{camera}\" is not in the rig ({})", rig.names().join(", "));
            ReadError::format(path, &place, msg)
        })?;
        let raw = &person.coco_keypoints;
        let skeleton = match raw.len() {
            51 => Skeleton::Coco17,
            54 => Skeleton::OpenPoseCoco18,
            n => {
                let msg = format!(
                    "\"coco_keypoints\" has {n} numbers, expected 17 or 18 joints of (x, y, c)"
                );
                return Err(ReadError::format(path, place, msg));
            }
        };
        let keypoints: Vec<Keypoint2d> =
            raw.chunks_exact(3).map(|t| Keypoint2d::from_raw(t[0], t[1], t[2])).collect();
        let coco17 = skeleton.to_coco17(&keypoints).ok_or_else(|| {
            ReadError::format(path, &place, "joint set has no COCO-17 conversion")
        })?;
        let number = frame_number(day, frame);
        let entry = frames.entry(number).or_insert_with(|| (day, Frame::empty(number, rig.len())));
        entry.1.views[view].push(Pose2d { keypoints: coco17 });
    }
    Ok(frames.into_values().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::io::Write;
    use sweeppose_core::skeleton::COCO17_NAMES;
    use sweeppose_core::test_support::shared;

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }

    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len() as f64
    }

    /// Pixel distances of `pose`'s joints from `truth` projected by `cam`.
    fn pixel_errors(cam: &Camera, truth: &[Keypoint3d], pose: &Pose2d) -> Vec<f64> {
        let both =
            truth.iter().zip(&pose.keypoints).filter(|(t, k)| t.confidence > 0.0 && k.is_present());
        both.map(|(t, k)| {
            let q = cam.project(&Point3::new(t.x, t.y, t.z)).pixel;
            (q.x - k.x).hypot(q.y - k.y)
        })
        .collect()
    }

    fn temp_file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn coco17_indices_match_the_names() {
        for (name, coco) in MvorJoint::NAMES.iter().zip(MvorJoint::COCO17) {
            assert_eq!(coco, COCO17_NAMES.iter().position(|n| n == name), "{name}");
        }
        assert_eq!(MvorJoint::RightWrist.name(), "right_wrist");
        assert_eq!(decode_image_id(10020000017), Some((1, 2, 17)));
        assert_eq!(decode_image_id(20017), None);
    }

    #[test]
    fn moments_follow_the_capture_times() {
        let Some(p) = shared("mvor/camma_mvor_2018.json") else { return };
        let moments = read_moments(&p).unwrap();
        assert_eq!(moments.len(), 732);
        // Day 1's first two frames: 06:47:08.947 and 06:48:23.954, 75 s apart.
        let (a, b) = (moments[&frame_number(1, 0)], moments[&frame_number(1, 1)]);
        assert_eq!(a, frame_number(1, 0) + (24_428.947101 * RATE_HZ).round() as u64);
        assert_eq!(b - a, 2251);
        // Increasing within a day, and every ground-truth frame has one.
        let numbers: Vec<u64> = moments.values().copied().collect();
        assert!(numbers.windows(2).all(|w| w[0] < w[1]));
        for f in read_ground_truth(&p).unwrap() {
            assert!(moments.contains_key(&f.number()), "{}", f.number());
        }
    }

    #[test]
    fn the_room_rig_stands_on_the_floor() {
        let Some(p) = shared("mvor/camma_mvor_2018.json") else { return };
        let (rig, room) = (read_calibration(&p).unwrap(), read_room_rig(&p).unwrap());
        // Ceiling cameras, 2-3 m up, and the same views of the same people.
        for c in &room.cameras {
            assert!((2000.0..3200.0).contains(&c.center.z), "camera {} at {}", c.name, c.center.z);
        }
        let centres = |r: &Rig| -> Vec<f64> {
            let c = &r.cameras;
            vec![(c[0].center - c[1].center).norm(), (c[1].center - c[2].center).norm()]
        };
        for (a, b) in centres(&rig).iter().zip(centres(&room)) {
            assert!((a - b).abs() < 1e-6);
        }
        // Cameras look down: each optical axis points below the horizon.
        for c in &room.cameras {
            assert!(c.rotation.row(2)[2] < -0.3, "camera {} looks up", c.name);
        }
    }

    #[test]
    fn a_bad_time_stamp_names_its_frame() {
        let image = |stamp: &str| format!("{{\"date_captured\": \"{stamp}\"}}");
        let text = format!(
            r#"{{"multiview_images": [{{"id": "10010000000_10020000000_10030000000", "images": [{}]}},
            {{"id": "10010000001_10020000001_10030000001", "images": [{}]}}]}}"#,
            image("2015-04-01 06:47:08.9"),
            image("2015-04-01 06h48")
        );
        let f = temp_file(&text);
        let e = read_moments(f.path()).unwrap_err().to_string();
        assert!(e.contains("multiview_images[1]") && e.contains("06h48"), "{e}");
    }

    #[test]
    fn calibration_and_ground_truth_counts() {
        let Some(p) = shared("mvor/camma_mvor_2018.json") else { return };
        let rig = read_calibration(&p).unwrap();
        assert_eq!(rig.names(), ["1", "2", "3"]);
        assert!(rig.cameras.iter().all(|c| (c.width, c.height) == (640, 480)));
        // Camera 1 is the world frame.
        assert!((rig.cameras[0].center - Point3::origin()).norm() < 1e-9);
        assert_eq!(rig.cameras[0].rotation, Matrix3::identity());

        let frames = read_ground_truth(&p).unwrap();
        assert_eq!(frames.len(), 629);
        let people: usize = frames.iter().map(|f| f.people.len()).sum();
        let raw: serde_json::Value = serde_json::from_str(&read_text(&p).unwrap()).unwrap();
        assert_eq!(raw["annotations3D"].as_array().map(Vec::len), Some(1061));
        // 1,061 entries, of which 3 are the same person entered twice.
        assert_eq!(people, 1058);
        let singles = frames.iter().filter(|f| f.people.len() == 1).count();
        // The README's 316, plus the 3 frames whose second entry was a re-entry.
        assert_eq!(singles, 319);
        assert!(frames.windows(2).all(|w| w[0].number() < w[1].number()));
    }

    /// The dataset README's check: ground truth projected with the rig lands
    /// near the manual 2D annotations of the same `person_id`.
    #[test]
    fn ground_truth_reprojects_onto_manual_2d() {
        let Some(p) = shared("mvor/camma_mvor_2018.json") else { return };
        let rig = read_calibration(&p).unwrap();
        let frames = read_ground_truth(&p).unwrap();
        let raw: serde_json::Value = serde_json::from_str(&read_text(&p).unwrap()).unwrap();
        // (image id, person id) -> 10 x (x, y, v); an ambiguous key is dropped.
        let mut manual: HashMap<(u64, i64), Option<Vec<f64>>> = HashMap::new();
        for a in raw["annotations"].as_array().unwrap() {
            if a["only_bbox"].as_i64() != Some(0) {
                continue;
            }
            let key = (a["image_id"].as_u64().unwrap(), a["person_id"].as_i64().unwrap());
            let k: Vec<f64> =
                a["keypoints"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            manual.entry(key).and_modify(|e| *e = None).or_insert(Some(k));
        }
        let reprojection = |rig: &Rig| {
            let mut errors = Vec::new();
            for f in &frames {
                for person in &f.people {
                    for (c, cam) in rig.cameras.iter().enumerate() {
                        let image = u64::from(f.day) * 10_000_000_000
                            + (c as u64 + 1) * 10_000_000
                            + u64::from(f.frame);
                        let Some(Some(k)) = manual.get(&(image, person.person_id)) else {
                            continue;
                        };
                        for (j, joint) in person.joints.iter().enumerate() {
                            if joint.is_present() && k[3 * j + 2] > 0.0 {
                                let q = cam.project(&joint.position).pixel;
                                errors.push((q.x - k[3 * j]).hypot(q.y - k[3 * j + 1]));
                            }
                        }
                    }
                }
            }
            (errors.len(), median(errors))
        };
        let (n, med) = reprojection(&rig);
        // The same file read in OpenCV's order (k1, k2, p1, p2, k3) must be worse.
        let mut opencv = rig.clone();
        for cam in &mut opencv.cameras {
            if let Distortion::BrownConrady { k1, k2, k3, p1, p2 } = cam.distortion {
                cam.distortion = Distortion::BrownConrady { k1, k2, p1: k3, p2: p1, k3: p2 };
            }
        }
        let (_, med_opencv) = reprojection(&opencv);
        eprintln!(
            "MVOR reprojection: median {med:.2} px over {n} joints (OpenCV order: {med_opencv:.2})"
        );
        assert!(n > 10_000, "{n} joints compared");
        assert!(med < 15.0, "median reprojection {med:.2} px");
        assert!(med_opencv > med + 5.0, "OpenCV order {med_opencv:.2} px vs {med:.2} px");
    }

    /// Detections parse, in COCO-17, and lie near the projected ground truth.
    #[test]
    fn detections_parse_and_meet_ground_truth() {
        let Some(p) = shared("mvor/camma_mvor_2018.json") else { return };
        let rig = read_calibration(&p).unwrap();
        let truth = read_ground_truth(&p).unwrap();
        for (file, people) in [("openpose_kps.json", 4091), ("rtpose_kps.json", 3314)] {
            let Some(d) = shared(&format!("mvor/{file}")) else { return };
            let frames = read_detections(&d, &rig).unwrap();
            let count: usize = frames.iter().map(|(_, f)| f.pose_count()).sum();
            assert_eq!(count, people, "{file}");
            assert!(frames.windows(2).all(|w| w[0].1.number < w[1].1.number));
            for (day, f) in &frames {
                assert_eq!(f.number / 10_000_000, u64::from(*day));
                assert_eq!(f.views.len(), 3);
                assert!(f.views.iter().flatten().all(|pose| pose.keypoints.len() == 17));
            }
            // Per ground-truth person and view, the nearest detection's joints.
            let by_number: HashMap<u64, &Frame> =
                frames.iter().map(|(_, f)| (f.number, f)).collect();
            let mut errors = Vec::new();
            for t in &truth {
                let Some(f) = by_number.get(&t.number()) else { continue };
                for (person, (cam, view)) in t
                    .people
                    .iter()
                    .flat_map(|p| std::iter::repeat(p).zip(rig.cameras.iter().zip(&f.views)))
                {
                    let gt = person.to_coco17();
                    let best = view
                        .iter()
                        .map(|pose| pixel_errors(cam, &gt, pose))
                        .filter(|d| d.len() >= 3)
                        .min_by(|a, b| mean(a).total_cmp(&mean(b)));
                    errors.extend(best.unwrap_or_default());
                }
            }
            let med = median(errors);
            eprintln!("MVOR {file}: nearest detection median {med:.2} px");
            assert!(med < 30.0, "{file}: median {med:.2} px");
        }
    }

    #[test]
    fn malformed_file_names_the_file() {
        let f = temp_file(r#"{"cameras_info": {"camParams": {"intrinsics": ["#);
        let err = read_calibration(f.path()).unwrap_err();
        assert_eq!(err.path(), f.path());
        assert!(err.to_string().contains(&f.path().display().to_string()));

        let g = temp_file(r#"[{"image_id": 10020000017, "coco_keypoints": [1, 2]}]"#);
        let err = read_detections(g.path(), &Rig::new(Vec::new())).unwrap_err();
        assert_eq!(err.path(), g.path());
        assert!(err.to_string().contains("person [0]"), "{err}");

        let h = temp_file(
            r#"{"annotations3D": [{"image_ids": "1_2", "person_id": 0, "keypoints3D": []}]}"#,
        );
        let err = read_ground_truth(h.path()).unwrap_err();
        assert!(err.to_string().contains("annotations3D[0]"), "{err}");
    }
}
