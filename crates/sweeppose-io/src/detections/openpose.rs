//! OpenPose JSON folders (OpenPose `--write_json`, Pose2Sim `pose/`).
//!
//! Wire format: PATH holds one folder per camera; each camera folder holds
//! one JSON file per frame:
//!
//! ```text
//! PATH/cam01_json/cam01.0000.json            (Pose2Sim)
//! PATH/cam01_json/Static_cam_01.00000.json   (Pose2Sim static trials)
//! PATH/0/video_000000000012_keypoints.json   (OpenPose)
//!
//! {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": [x0, y0, c0, x1, y1, c1, ...], ...}, ...]}
//! ```
//!
//! * The frame number is the last run of digits of the file name before
//!   `_keypoints.json` or `.json`.
//! * `pose_keypoints_2d` is flat `(x, y, c)` per joint, `c = 0` for a joint
//!   not found. Its joint set is `--skeleton` (coco17, coco18, body25,
//!   body25b, halpe26) or is inferred from the count when unambiguous; 25
//!   joints is BODY_25 or BODY_25B and is never guessed. Other keys are
//!   ignored.
//! * A person whose `pose_keypoints_2d` is `[]` or absent (Pose2Sim writes
//!   `{}` for a person it could not associate) is not a pose and is skipped.
//!
//! Folder -> rig camera, first rule that applies: `--camera-map
//! folder=name`; a camera named like the folder; the one camera whose digit
//! runs equal the folder's as integers (`cam01_json` -> `cam_01`, `cam1`,
//! `1`). An unmatched folder, a folder matching several cameras, or two
//! folders on one camera is an error listing the folders and the cameras.
//! Folders without `.json` files are not camera folders and are ignored.

use super::{
    DetectionOptions, frames_from_map, resolve_skeleton, source_pose_from_triples, unknown_camera,
    with_coco17_frames,
};
use crate::{ReadError, parse_json, read_text};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use sweeppose_core::pose::{Detections, Pose2d};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::Skeleton;

#[derive(Deserialize)]
struct File {
    people: Vec<Person>,
}

#[derive(Deserialize)]
struct Person {
    #[serde(default)]
    pose_keypoints_2d: Vec<f64>,
}

/// One camera folder and its files by frame number.
struct CameraFolder {
    name: String,
    files: BTreeMap<u64, PathBuf>,
}

/// The integers of the digit runs of `s`, in order (`cam_01` -> [1]).
/// A run too long for u64 is kept as its digits without leading zeros so
/// that equal runs still compare equal.
fn digit_runs(s: &str) -> Vec<String> {
    let mut runs = Vec::new();
    let mut cur = String::new();
    for ch in s.chars().chain(std::iter::once(' ')) {
        if ch.is_ascii_digit() {
            cur.push(ch);
        } else if !cur.is_empty() {
            let trimmed = cur.trim_start_matches('0');
            runs.push(if trimmed.is_empty() { "0" } else { trimmed }.to_string());
            cur.clear();
        }
    }
    runs
}

/// The frame number of a file name: the last digit run before
/// `_keypoints.json` / `.json`. `None` when there is none.
fn frame_number(file_name: &str) -> Option<u64> {
    let lower = file_name.to_ascii_lowercase();
    let stem_len =
        lower.strip_suffix("_keypoints.json").or_else(|| lower.strip_suffix(".json"))?.len();
    let stem = &file_name[..stem_len];
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end].rfind(|c: char| !c.is_ascii_digit()).map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

fn io_error(path: &Path, source: std::io::Error) -> ReadError {
    ReadError::Io { path: path.to_path_buf(), source }
}

fn is_json(p: &Path) -> bool {
    p.is_file()
        && p.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

/// The camera folders under `path`, sorted by name.
fn camera_folders(path: &Path) -> Result<Vec<CameraFolder>, ReadError> {
    if !path.is_dir() {
        return Err(ReadError::format(
            path,
            "whole path",
            "OpenPose detections are a folder holding one folder of JSON files per camera",
        ));
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| io_error(path, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let mut folders = Vec::new();
    for dir in dirs {
        let Some(name) = dir.file_name().and_then(|n| n.to_str()).map(str::to_string) else {
            continue;
        };
        let mut files: BTreeMap<u64, PathBuf> = BTreeMap::new();
        let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| io_error(&dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| is_json(p))
            .collect();
        entries.sort();
        for file in entries {
            let file_name = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let frame = frame_number(file_name).ok_or_else(|| {
                ReadError::format(
                    &file,
                    "file name",
                    "no frame number in the file name (expected digits before \
                     `_keypoints.json` or `.json`)",
                )
            })?;
            if let Some(other) = files.insert(frame, file.clone()) {
                return Err(ReadError::format(
                    &file,
                    "file name",
                    format!("frame {frame} is also given by {}", other.display()),
                ));
            }
        }
        if !files.is_empty() {
            folders.push(CameraFolder { name, files });
        }
    }
    if folders.is_empty() {
        return Err(ReadError::format(
            path,
            "whole path",
            "no camera folders: expected one folder of OpenPose .json files per camera",
        ));
    }
    Ok(folders)
}

/// Assigns every folder a rig camera (see the module doc).
fn map_folders(
    path: &Path,
    rig: &Rig,
    options: &DetectionOptions,
    folders: &[CameraFolder],
) -> Result<Vec<usize>, ReadError> {
    let listing = || {
        format!(
            "folders: {}; rig cameras: {}",
            folders.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "),
            rig.names().join(", ")
        )
    };
    let mut out = Vec::with_capacity(folders.len());
    for folder in folders {
        let place = format!("camera folder \"{}\"", folder.name);
        let by_option = options.camera_map.iter().find(|(f, _)| *f == folder.name);
        let cam = if let Some((_, to)) = by_option {
            rig.camera_index(to)
                .ok_or_else(|| unknown_camera(path, place.clone(), rig, options, &folder.name))?
        } else if let Some(i) = rig.camera_index(&folder.name) {
            i
        } else {
            let runs = digit_runs(&folder.name);
            let hits: Vec<usize> = if runs.is_empty() {
                Vec::new()
            } else {
                (0..rig.len()).filter(|&i| digit_runs(&rig.cameras[i].name) == runs).collect()
            };
            match hits.as_slice() {
                [one] => *one,
                [] => {
                    return Err(ReadError::format(
                        path,
                        place,
                        format!(
                            "no rig camera has this name or its number ({}); \
                             give --camera-map FOLDER=CAMERA,...",
                            listing()
                        ),
                    ));
                }
                many => {
                    let names: Vec<&str> =
                        many.iter().map(|&i| rig.cameras[i].name.as_str()).collect();
                    return Err(ReadError::format(
                        path,
                        place,
                        format!(
                            "the folder's number matches several rig cameras ({}); {}; \
                             give --camera-map FOLDER=CAMERA,...",
                            names.join(", "),
                            listing()
                        ),
                    ));
                }
            }
        };
        if let Some(j) = out.iter().position(|&c| c == cam) {
            return Err(ReadError::format(
                path,
                place,
                format!(
                    "folders \"{}\" and \"{}\" both map to rig camera \"{}\" ({}); \
                     give --camera-map FOLDER=CAMERA,...",
                    folders[j].name,
                    folder.name,
                    rig.cameras[cam].name,
                    listing()
                ),
            ));
        }
        out.push(cam);
    }
    Ok(out)
}

/// The poses of one frame file, in the file's joint set. `source` is the
/// joint set seen so far (with the file that set it), kept consistent.
fn read_file(
    file: &Path,
    options: &DetectionOptions,
    source: &mut Option<(Skeleton, PathBuf)>,
) -> Result<Vec<Pose2d>, ReadError> {
    let text = read_text(file)?;
    let parsed: File = parse_json(file, &text)?;
    let mut poses = Vec::with_capacity(parsed.people.len());
    for (i, person) in parsed.people.iter().enumerate() {
        let values = &person.pose_keypoints_2d;
        if values.is_empty() {
            continue;
        }
        let place = format!("person {i}");
        if !values.len().is_multiple_of(3) {
            return Err(ReadError::format(
                file,
                place,
                format!(
                    "pose_keypoints_2d has {} values, not a multiple of 3 (x, y, c per joint)",
                    values.len()
                ),
            ));
        }
        let sk = resolve_skeleton(file, &place, options.skeleton, values.len() / 3)?;
        match source {
            Some((first, first_file)) if *first != sk => {
                return Err(ReadError::format(
                    file,
                    place,
                    format!(
                        "this pose is {sk} but {} has {first}; one folder holds one joint set",
                        first_file.display()
                    ),
                ));
            }
            Some(_) => {}
            None => *source = Some((sk, file.to_path_buf())),
        }
        poses.push(source_pose_from_triples(values));
    }
    Ok(poses)
}

pub fn read(path: &Path, rig: &Rig, options: &DetectionOptions) -> Result<Detections, ReadError> {
    let folders = camera_folders(path)?;
    let cams = map_folders(path, rig, options, &folders)?;
    let mut by_frame: BTreeMap<u64, Vec<(usize, Vec<Pose2d>)>> = BTreeMap::new();
    let mut source = None;
    for (folder, &cam) in folders.iter().zip(&cams) {
        for (&frame, file) in &folder.files {
            // Frames outside the requested range are not even parsed: a long
            // recording read for a short clip should not pay for the rest.
            if options.frames.as_ref().is_some_and(|r| !r.contains(&frame)) {
                continue;
            }
            let poses = read_file(file, options, &mut source)?;
            by_frame.entry(frame).or_default().push((cam, poses));
        }
    }
    Ok(with_coco17_frames(
        frames_from_map(rig, by_frame),
        source.map(|(s, _)| s).or(options.skeleton).unwrap_or(Skeleton::Coco17),
        folders
            .iter()
            .zip(&cams)
            .map(|(f, &c)| (f.name.clone(), rig.cameras[c].name.clone()))
            .collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::test_support::{assert_err, fixture, rig, shared};
    use sweeppose_core::pose::Keypoint2d;
    use sweeppose_core::skeleton::coco;

    const DEMO: &str = "real/pose2sim_S00_Demo_Session/Pose2Sim/S00_Demo_Session/\
                        S00_P01_MultiParticipants/S00_P01_T02_Participants1-2/pose";

    fn body25b() -> DetectionOptions {
        DetectionOptions { skeleton: Some(Skeleton::Body25B), ..Default::default() }
    }

    fn pose2sim_rig() -> Rig {
        rig(&["cam_01", "cam_02", "cam_03", "cam_04"])
    }

    /// The raw `pose_keypoints_2d` of one person of one file.
    fn raw_person(file: &Path, person: usize) -> Vec<f64> {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
        v["people"][person]["pose_keypoints_2d"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    }

    #[test]
    fn frame_numbers_from_file_names() {
        assert_eq!(frame_number("cam01.0000.json"), Some(0));
        assert_eq!(frame_number("Static_cam_01.00011.json"), Some(11));
        assert_eq!(frame_number("video_000000000012_keypoints.json"), Some(12));
        assert_eq!(frame_number("cam01_3_keypoints.JSON"), Some(3));
        assert_eq!(frame_number("cam.json"), None);
        assert_eq!(frame_number("cam01.txt"), None);
    }

    #[test]
    fn digit_runs_compare_as_integers() {
        assert_eq!(digit_runs("cam01_json"), digit_runs("cam_01"));
        assert_eq!(digit_runs("cam01_json"), digit_runs("1"));
        assert_ne!(digit_runs("cam01_json"), digit_runs("cam_10"));
        assert_eq!(digit_runs("00_03"), vec!["0", "3"]);
        assert!(digit_runs("left").is_empty());
    }

    #[test]
    fn pose2sim_demo_all_frames() {
        let Some(p) = shared(DEMO) else { return };
        let det = read(&p, &pose2sim_rig(), &body25b()).unwrap();
        assert_eq!(det.frames.len(), 100);
        assert_eq!(det.frames[0].number, 0);
        assert_eq!(det.frames[99].number, 99);
        assert_eq!(det.source_skeleton, Skeleton::Body25B);
        assert_eq!(det.camera_map[0], ("cam01_json".to_string(), "cam_01".to_string()));
        assert_eq!(det.camera_map.len(), 4);
        // README: people per frame 3 / 3 / 2 / 2, frame 0 of cam01 has 2,
        // and frame 1 of cam01 has 3 entries of which one is empty.
        assert_eq!(det.frames[50].views.iter().map(Vec::len).collect::<Vec<_>>(), [3, 3, 2, 2]);
        assert_eq!(det.frames[0].views[0].len(), 2);
        assert_eq!(det.frames[1].views[0].len(), 2);
        assert_eq!(det.frames[37].views[0].len(), 4);
    }

    #[test]
    fn body25b_left_shoulder_is_index_5_and_empty_person_is_skipped() {
        let Some(p) = shared(DEMO) else { return };
        let det = read(&p, &pose2sim_rig(), &body25b()).unwrap();
        let file = p.join("cam01_json/cam01.0001.json");
        // Person 0 of this file is the emptied one; pose 0 is file person 1.
        assert!(raw_person(&file, 0).is_empty());
        let raw = raw_person(&file, 1);
        let pose = &det.frames[1].views[0][0];
        let ls = pose.keypoints[coco::LEFT_SHOULDER];
        assert_eq!((ls.x, ls.y, ls.confidence), (raw[15], raw[16], raw[17]));
        assert!(ls.is_present());
        // BODY_25B index 6 (right shoulder) is 0,0,0 in the file: missing.
        assert_eq!(pose.keypoints[coco::RIGHT_SHOULDER], Keypoint2d::MISSING);
    }

    #[test]
    fn fixture_folders_read_with_inferred_mapping() {
        let p = fixture("openpose_pose2sim");
        let det = read(&p, &pose2sim_rig(), &body25b()).unwrap();
        assert_eq!(det.frames.iter().map(|f| f.number).collect::<Vec<_>>(), [0, 1, 2]);
        let names: Vec<(&str, &str)> =
            det.camera_map.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        assert_eq!(
            names,
            [
                ("cam01_json", "cam_01"),
                ("cam02_json", "cam_02"),
                ("cam03_json", "cam_03"),
                ("cam04_json", "cam_04")
            ]
        );
        assert!(det.frames[1].views[0].iter().all(|p| p.keypoints.len() == 17));
    }

    #[test]
    fn twenty_five_joints_need_skeleton() {
        let p = fixture("openpose_pose2sim");
        let err = read(&p, &pose2sim_rig(), &DetectionOptions::default()).unwrap_err();
        assert_err(
            &err,
            &p.join("cam01_json/cam01.0000.json"),
            &["person 0", "--skeleton body25b"],
        );
    }

    #[test]
    fn numeric_mapping_to_rig_named_by_digits_and_camera_map() {
        let p = fixture("openpose_pose2sim");
        // Shelf-style rig "0".."4": cam01_json -> "1" ... cam04_json -> "4".
        let det = read(&p, &rig(&["0", "1", "2", "3", "4"]), &body25b()).unwrap();
        assert_eq!(det.camera_map[3].1, "4");
        assert!(det.frames[0].views[0].is_empty());
        let o = DetectionOptions {
            camera_map: vec![
                ("cam01_json".into(), "0".into()),
                ("cam02_json".into(), "1".into()),
                ("cam03_json".into(), "2".into()),
                ("cam04_json".into(), "3".into()),
            ],
            ..body25b()
        };
        let det = read(&p, &rig(&["0", "1", "2", "3", "4"]), &o).unwrap();
        assert_eq!(det.camera_map[0].1, "0");
        assert!(!det.frames[0].views[0].is_empty());
        assert!(det.frames[0].views[4].is_empty());
    }

    fn make_session(files: &[(&str, &str)]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for (rel, text) in files {
            let p = dir.path().join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        dir
    }

    fn person(values: &[f64]) -> String {
        format!(
            "{{\"people\": [{{\"person_id\": [-1], \"pose_keypoints_2d\": {}}}]}}",
            serde_json::to_string(values).unwrap()
        )
    }

    #[test]
    fn unmatched_and_ambiguous_folders_list_folders_and_cameras() {
        let good = person(&[1.0; 51]);
        let s = make_session(&[("left/a_0.json", &good), ("cam1/a_0.json", &good)]);
        let err = read(s.path(), &rig(&["cam_1", "cam_2"]), &Default::default()).unwrap_err();
        assert_err(
            &err,
            s.path(),
            &["camera folder \"left\"", "folders: cam1, left", "cam_1, cam_2"],
        );
        let s = make_session(&[("cam1/a_0.json", &good)]);
        let err = read(s.path(), &rig(&["c1", "cam_01"]), &Default::default()).unwrap_err();
        assert_err(&err, s.path(), &["camera folder \"cam1\"", "several", "c1, cam_01"]);
        let s = make_session(&[("cam1/a_0.json", &good), ("cam01/a_0.json", &good)]);
        let err = read(s.path(), &rig(&["cam_1"]), &Default::default()).unwrap_err();
        assert_err(&err, s.path(), &["both map to rig camera \"cam_1\""]);
        let o = DetectionOptions {
            camera_map: vec![("cam1".into(), "nope".into())],
            ..Default::default()
        };
        let s = make_session(&[("cam1/a_0.json", &good)]);
        let err = read(s.path(), &rig(&["cam_1"]), &o).unwrap_err();
        assert_err(&err, s.path(), &["camera \"cam1\"", "\"nope\"", "not in the rig"]);
    }

    #[test]
    fn folders_without_json_are_ignored_and_empty_people_skipped() {
        let good = person(&[1.0; 51]);
        let s = make_session(&[
            ("cam1/a_0.json", &good),
            ("cam1/a_1.json", "{\"people\": [{}, {\"pose_keypoints_2d\": []}]}"),
            ("videos/readme.txt", "not a camera"),
        ]);
        let det = read(s.path(), &rig(&["1"]), &Default::default()).unwrap();
        assert_eq!(det.source_skeleton, Skeleton::Coco17);
        assert_eq!(det.frames.len(), 2);
        assert_eq!(det.frames[0].views[0].len(), 1);
        assert!(det.frames[1].views[0].is_empty());
    }

    #[test]
    fn broken_files_name_file_and_place() {
        let cases: Vec<(String, Vec<&str>)> = vec![
            (person(&[1.0; 51])[..30].to_string(), vec!["line 1, column", "EOF"]),
            (person(&[1.0; 50]), vec!["person 0", "50 values, not a multiple of 3"]),
            (person(&[1.0; 60]), vec!["person 0", "20 joints"]),
            (
                "{\"people\": [{\"pose_keypoints_2d\": \"x\"}]}".to_string(),
                vec!["line 1, column", "invalid type"],
            ),
            ("{\"version\": 1.3}".to_string(), vec!["missing field `people`"]),
            (
                "{\"people\": [{\"pose_keypoints_2d\": [1, 2, NaN]}]}".to_string(),
                vec!["line 1, column"],
            ),
        ];
        for (text, parts) in cases {
            let s = make_session(&[("cam1/a_7.json", &text)]);
            let err = read(s.path(), &rig(&["1"]), &Default::default()).unwrap_err();
            assert_err(&err, &s.path().join("cam1/a_7.json"), &parts);
        }
        // A joint count that does not fit --skeleton.
        let s = make_session(&[("cam1/a_7.json", &person(&[1.0; 54]))]);
        let err = read(s.path(), &rig(&["1"]), &body25b()).unwrap_err();
        assert_err(&err, &s.path().join("cam1/a_7.json"), &["person 0", "18 joints", "body25b"]);
        // No frame number.
        let s = make_session(&[("cam1/last.json", &person(&[1.0; 51]))]);
        let err = read(s.path(), &rig(&["1"]), &Default::default()).unwrap_err();
        assert_err(&err, &s.path().join("cam1/last.json"), &["no frame number"]);
        // Not a folder.
        let s = make_session(&[("x.json", "[]")]);
        let err = read(&s.path().join("x.json"), &rig(&["1"]), &Default::default()).unwrap_err();
        assert_err(&err, &s.path().join("x.json"), &["folder"]);
    }

    #[test]
    fn nonpositive_confidence_is_missing() {
        let mut v = vec![1.0; 51];
        v[2] = -1.0;
        v[5] = 0.0;
        let s = make_session(&[("cam1/a_0.json", &person(&v))]);
        let det = read(s.path(), &rig(&["1"]), &Default::default()).unwrap();
        let k = &det.frames[0].views[0][0].keypoints;
        assert_eq!(k[0], Keypoint2d::MISSING);
        assert_eq!(k[1], Keypoint2d::MISSING);
        assert!(k[2].is_present());
    }
}
