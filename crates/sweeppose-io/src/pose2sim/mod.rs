//! A Pose2Sim project, read and written as Pose2Sim lays it out, so that
//! sweeppose can stand in for Pose2Sim's triangulation step and Pose2Sim's
//! next steps (filtering, marker augmentation, kinematics) run on what it
//! writes, unchanged.
//!
//! Layout (Pose2Sim 0.10; a trial may sit in a participant folder inside a
//! session, or directly in a session, or alone):
//!
//! ```text
//! Session/Config.toml                    session settings
//! Session/Calibration/Calib*.toml        the rig (a folder whose name contains "calib")
//! Session/Participant/Config.toml        optional, overrides the session's
//! Session/Participant/Trial/Config.toml  overrides both
//! Session/Participant/Trial/pose/cam01_json/*.json   2D detections (OpenPose JSON)
//! Session/Participant/Trial/pose-3d/<Trial>_P0_0-99.trc   what we write
//! ```
//!
//! * Settings: the `Config.toml` of the trial and of the two folders above
//!   it, where they have one, outer ones first and inner keys overriding
//!   outer ones table by table (Pose2Sim's `recursive_update`). Read: `project.frame_rate`, `project.frame_range`,
//!   `project.multi_person` and `pose.pose_model`.
//! * Calibration: the nearest of those three folders that holds a folder
//!   with "calib" in its name;
//!   in it the `.toml` file (the newest if several, as Pose2Sim takes).
//! * Gaps: as Pose2Sim's triangulation fills them, by the trial's
//!   `[triangulation]` settings: `interpolation` ('linear' by default;
//!   'none'), gaps of up to `interp_if_gap_smaller_than` frames (20), and
//!   longer ones by `fill_large_gaps_with` ('last_value', 'zeros' or 'nan').
//! * Output ([`output`]): `pose-3d/<trial>_P<n>_<first>-<last>.trc` per
//!   person with `multi_person`, else `pose-3d/<trial>_<first>-<last>.trc`
//!   (the person's first and last frame numbers, inclusive, as Pose2Sim 0.10
//!   names them), Y-up
//!   metres, Pose2Sim's markers of the trial's `pose_model` (less those a
//!   person never has: an all-empty column breaks Pose2Sim's scaling).
//! * The step itself ([`triangulate`]): all of the above, with the method
//!   run over the trial; the CLI and Python call it.

mod output;
mod triangulate;

pub use output::{GapReport, PersonTrack, Written, write_trcs};
pub use triangulate::{
    Progress, Settings, TriangulateError, Triangulated, trial_input, triangulate,
};

use crate::{ReadError, read_text};
use std::path::{Path, PathBuf};
use sweeppose_core::skeleton::Skeleton;
use toml::{Table, Value};

/// How many folders above the trial may hold settings: participant and
/// session.
const LEVELS_ABOVE: usize = 2;

/// The frame rate Pose2Sim assumes when `frame_rate = 'auto'` and it cannot
/// read the videos (sweeppose reads none).
pub const AUTO_FRAME_RATE_HZ: f64 = 30.0;

/// Poses a track needs, by default, to be written as a person: half the
/// trial's frames (a participant is there for most of a trial; fragments and
/// passers-by are not).
pub fn default_min_track_frames(frames: usize) -> usize {
    frames.div_ceil(2)
}

/// Pose2Sim's `pose_model` when no `Config.toml` says (its default,
/// `Body_with_feet`).
const DEFAULT_POSE_MODEL: &str = "HALPE_26";

/// How gaps in a person's markers are filled, as Pose2Sim's triangulation
/// fills them.
#[derive(Debug, Clone, PartialEq)]
pub struct GapFilling {
    /// Gaps of at most this many frames are interpolated; `None` for
    /// `interpolation = 'none'`.
    pub interpolate_up_to: Option<usize>,
    /// `interpolation` as the settings name it: sweeppose interpolates
    /// linearly whatever it says (a note says so when it is not 'linear').
    pub interpolation: String,
    /// What the gaps left are filled with.
    pub large_gaps: LargeGaps,
}

/// `fill_large_gaps_with`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LargeGaps {
    /// The last value before the gap (the first after it at the start).
    LastValue,
    Zeros,
    /// Left empty.
    Nan,
}

impl Default for GapFilling {
    /// Pose2Sim 0.10's defaults.
    fn default() -> Self {
        GapFilling {
            interpolate_up_to: Some(20),
            interpolation: "linear".into(),
            large_gaps: LargeGaps::LastValue,
        }
    }
}

/// A trial folder of a Pose2Sim project, its settings resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The trial folder.
    pub dir: PathBuf,
    /// The trial folder's name, which starts the output file names.
    pub name: String,
    /// The `Config.toml` files read, outermost first.
    pub configs: Vec<PathBuf>,
    /// The rig's calibration file.
    pub calibration: PathBuf,
    /// `pose/`: one OpenPose JSON folder per camera.
    pub pose_dir: PathBuf,
    /// `pose.pose_model`, as written there.
    pub pose_model_name: String,
    /// The joint set of `pose_model`.
    pub pose_model: Skeleton,
    /// `project.frame_rate`; `None` for `'auto'` (Pose2Sim reads it from the
    /// videos, which sweeppose does not).
    pub frame_rate: Option<f64>,
    /// `project.frame_range` as frame numbers `[start, end)`; `None` = all.
    pub frame_range: Option<(u64, u64)>,
    /// `project.multi_person`: one file per person instead of the main one.
    pub multi_person: bool,
    /// `[triangulation]`'s gap filling.
    pub gaps: GapFilling,
    /// What a user should know about the choices made (several calibration
    /// files, say).
    pub notes: Vec<String>,
}

impl Trial {
    /// Reads the trial folder `dir` and the settings around it.
    pub fn open(dir: &Path) -> Result<Trial, ReadError> {
        let dir = dir
            .canonicalize()
            .map_err(|source| ReadError::Io { path: dir.to_path_buf(), source })?;
        let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let mut notes = Vec::new();

        // The folders whose settings apply: the trial's and up to two above
        // (participant, session), whichever have a Config.toml; a participant
        // folder without one does not hide the session's.
        let levels: Vec<PathBuf> =
            dir.ancestors().take(1 + LEVELS_ABOVE).map(Path::to_path_buf).collect();
        let mut configs = Vec::new();
        let mut settings = Table::new();
        for level in levels.iter().rev() {
            let path = level.join("Config.toml");
            if !path.is_file() {
                continue;
            }
            let text = read_text(&path)?;
            let table: Table = toml::from_str(&text)
                .map_err(|e| crate::calibration::pose2sim_toml::parse_error(&path, &text, &e))?;
            merge(&mut settings, table);
            configs.push(path);
        }
        let origin = |key: &str| -> PathBuf {
            // The innermost file that sets `key`, for error messages.
            let (section, field) = key.split_once('.').unwrap_or(("", key));
            configs
                .iter()
                .rev()
                .find(|p| {
                    read_text(p)
                        .ok()
                        .and_then(|t| toml::from_str::<Table>(&t).ok())
                        .is_some_and(|t| t.get(section).and_then(|s| s.get(field)).is_some())
                })
                .cloned()
                .unwrap_or_else(|| dir.join("Config.toml"))
        };
        let get = |section: &str, field: &str| settings.get(section).and_then(|s| s.get(field));

        let pose_model_name = match get("pose", "pose_model") {
            None => DEFAULT_POSE_MODEL.to_string(),
            Some(Value::String(s)) => s.clone(),
            Some(v) => {
                return Err(ReadError::format(
                    &origin("pose.pose_model"),
                    "[pose] pose_model",
                    format!("expected a model name, found {}", v.type_str()),
                ));
            }
        };
        let pose_model = Skeleton::from_pose2sim_model(&pose_model_name)
            .map_err(|m| ReadError::format(&origin("pose.pose_model"), "[pose] pose_model", m))?;

        let frame_rate = match get("project", "frame_rate") {
            None => None,
            Some(Value::String(s)) if s.eq_ignore_ascii_case("auto") => None,
            Some(Value::Integer(n)) if *n > 0 => Some(*n as f64),
            Some(Value::Float(f)) if *f > 0.0 && f.is_finite() => Some(*f),
            Some(v) => {
                return Err(ReadError::format(
                    &origin("project.frame_rate"),
                    "[project] frame_rate",
                    format!("expected frames per second or 'auto', found {v}"),
                ));
            }
        };
        let frame_range = match get("project", "frame_range") {
            None => None,
            Some(Value::String(s))
                if ["auto", "all"].contains(&s.to_ascii_lowercase().as_str()) =>
            {
                None
            }
            Some(Value::Array(a)) if a.is_empty() => None,
            Some(Value::Array(a)) => match a.as_slice() {
                [Value::Integer(s), Value::Integer(e)] if 0 <= *s && s < e => {
                    Some((*s as u64, *e as u64))
                }
                _ => {
                    return Err(ReadError::format(
                        &origin("project.frame_range"),
                        "[project] frame_range",
                        "expected [] or [start, end] with 0 <= start < end",
                    ));
                }
            },
            Some(v) => {
                return Err(ReadError::format(
                    &origin("project.frame_range"),
                    "[project] frame_range",
                    format!("expected [] or [start, end], found {v}"),
                ));
            }
        };
        let multi_person = match get("project", "multi_person") {
            None => false,
            Some(Value::Boolean(b)) => *b,
            Some(v) => {
                return Err(ReadError::format(
                    &origin("project.multi_person"),
                    "[project] multi_person",
                    format!("expected true or false, found {v}"),
                ));
            }
        };

        let mut gaps = GapFilling::default();
        match get("triangulation", "interpolation") {
            None => {}
            Some(Value::String(s)) if s.eq_ignore_ascii_case("none") => {
                gaps.interpolate_up_to = None;
                gaps.interpolation = s.clone();
            }
            Some(Value::String(s)) => {
                if !s.eq_ignore_ascii_case("linear") {
                    notes.push(format!(
                        "[triangulation] interpolation = '{s}': gaps are interpolated linearly"
                    ));
                }
                gaps.interpolation = s.clone();
            }
            Some(v) => {
                return Err(ReadError::format(
                    &origin("triangulation.interpolation"),
                    "[triangulation] interpolation",
                    format!("expected a name ('linear', 'none', ...), found {v}"),
                ));
            }
        }
        match get("triangulation", "interp_if_gap_smaller_than") {
            None => {}
            // 'none' interpolates nothing, whatever the gap length says.
            Some(Value::Integer(_)) if gaps.interpolate_up_to.is_none() => {}
            Some(Value::Integer(n)) if *n >= 0 => gaps.interpolate_up_to = Some(*n as usize),
            Some(v) => {
                return Err(ReadError::format(
                    &origin("triangulation.interp_if_gap_smaller_than"),
                    "[triangulation] interp_if_gap_smaller_than",
                    format!("expected a number of frames, found {v}"),
                ));
            }
        }
        gaps.large_gaps = match get("triangulation", "fill_large_gaps_with") {
            None => LargeGaps::LastValue,
            Some(Value::String(s)) => match s.to_ascii_lowercase().as_str() {
                "last_value" => LargeGaps::LastValue,
                "zeros" => LargeGaps::Zeros,
                "nan" | "nans" => LargeGaps::Nan,
                _ => {
                    return Err(ReadError::format(
                        &origin("triangulation.fill_large_gaps_with"),
                        "[triangulation] fill_large_gaps_with",
                        format!("'{s}' is not 'last_value', 'zeros' or 'nan'"),
                    ));
                }
            },
            Some(v) => {
                return Err(ReadError::format(
                    &origin("triangulation.fill_large_gaps_with"),
                    "[triangulation] fill_large_gaps_with",
                    format!("expected 'last_value', 'zeros' or 'nan', found {v}"),
                ));
            }
        };

        let calibration = find_calibration(&levels, &mut notes)?;
        let pose_dir = dir.join("pose");
        if !pose_dir.is_dir() {
            return Err(ReadError::format(
                &dir,
                "pose/",
                "no pose/ folder of 2D detections (one OpenPose JSON folder per camera, as \
                 Pose2Sim's poseEstimation writes)",
            ));
        }
        Ok(Trial {
            dir,
            name,
            configs,
            calibration,
            pose_dir,
            pose_model_name,
            pose_model,
            frame_rate,
            frame_range,
            multi_person,
            gaps,
            notes,
        })
    }

    /// The frame rate: `fps` if given, else the settings' `frame_rate`, else
    /// (for 'auto') [`AUTO_FRAME_RATE_HZ`]; and whether that last was assumed.
    pub fn rate_hz(&self, fps: Option<f64>) -> (f64, bool) {
        match fps.or(self.frame_rate) {
            Some(r) => (r, false),
            None => (AUTO_FRAME_RATE_HZ, true),
        }
    }

    /// `pose-3d/`, where Pose2Sim's triangulation writes.
    pub fn output_dir(&self) -> PathBuf {
        self.dir.join("pose-3d")
    }

    /// The TRC file name of a person (`Some(n)` with `multi_person`) whose
    /// rows run from frame `first` to frame `last`, inclusive.
    pub fn trc_name(&self, person: Option<usize>, first: u64, last: u64) -> String {
        match person {
            Some(n) => format!("{}_P{n}_{first}-{last}.trc", self.name),
            None => format!("{}_{first}-{last}.trc", self.name),
        }
    }
}

/// Pose2Sim's `recursive_update`: tables merge key by key, anything else is
/// replaced.
fn merge(into: &mut Table, from: Table) {
    for (key, value) in from {
        match (into.get_mut(&key), value) {
            (Some(Value::Table(old)), Value::Table(new)) => merge(old, new),
            (_, value) => {
                into.insert(key, value);
            }
        }
    }
}

/// The calibration file: in the nearest settings folder that has a folder
/// with "calib" in its name, its newest `.toml` file.
fn find_calibration(levels: &[PathBuf], notes: &mut Vec<String>) -> Result<PathBuf, ReadError> {
    for level in levels {
        let entries = std::fs::read_dir(level)
            .map_err(|source| ReadError::Io { path: level.clone(), source })?;
        let mut calib_dirs: Vec<PathBuf> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| {
                p.is_dir()
                    && p.file_name()
                        .is_some_and(|n| n.to_string_lossy().to_lowercase().contains("calib"))
            })
            .collect();
        calib_dirs.sort();
        let Some(calib_dir) = calib_dirs.first() else { continue };
        if calib_dirs.len() > 1 {
            notes.push(format!(
                "{} calibration folders in {}; using {}",
                calib_dirs.len(),
                level.display(),
                calib_dir.display()
            ));
        }
        let mut tomls: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(calib_dir)
            .map_err(|source| ReadError::Io { path: calib_dir.clone(), source })?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml")))
            .map(|p| {
                let modified =
                    p.metadata().and_then(|m| m.modified()).unwrap_or(std::time::UNIX_EPOCH);
                (modified, p)
            })
            .collect();
        // Newest first; equal times by name, so that the choice is repeatable.
        tomls.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
        let Some((_, file)) = tomls.first() else {
            return Err(ReadError::format(
                calib_dir,
                "folder",
                "no .toml calibration file (Pose2Sim's calibration step writes Calib*.toml)",
            ));
        };
        if tomls.len() > 1 {
            notes.push(format!(
                "{} calibration files in {}; using the newest, {}",
                tomls.len(),
                calib_dir.display(),
                file.display()
            ));
        }
        return Ok(file.clone());
    }
    let top = levels.last().map_or_else(PathBuf::new, Clone::clone);
    Err(ReadError::format(
        &top,
        "folder",
        format!(
            "no calibration folder (a folder whose name contains \"calib\") in {}",
            levels.iter().map(|l| l.display().to_string()).collect::<Vec<_>>().join(", ")
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session / participant / trial tree with the given Config.toml texts
    /// (`None`: no file) and a calibration folder in the session.
    pub(super) fn project(
        session: Option<&str>,
        participant: Option<&str>,
        trial: Option<&str>,
    ) -> (tempfile::TempDir, PathBuf) {
        let root = tempfile::tempdir().unwrap();
        let s = root.path().join("S00_Session");
        let t = s.join("P01").join("T02_Walk");
        std::fs::create_dir_all(t.join("pose").join("cam01_json")).unwrap();
        std::fs::create_dir_all(s.join("S00_Calibration")).unwrap();
        std::fs::write(s.join("S00_Calibration").join("Calib_board.toml"), "").unwrap();
        for (dir, text) in [(&s, session), (&s.join("P01"), participant), (&t, trial)] {
            if let Some(text) = text {
                std::fs::write(dir.join("Config.toml"), text).unwrap();
            }
        }
        (root, t)
    }

    #[test]
    fn inner_settings_override_outer_ones_table_by_table() {
        let (_root, t) = project(
            Some("[project]\nframe_rate = 60\nframe_range = []\n[pose]\npose_model = 'BODY_25B'\n"),
            Some("# participant: nothing\n"),
            Some("[project]\nmulti_person = true\nframe_range = [10, 20]\n"),
        );
        let trial = Trial::open(&t).unwrap();
        assert_eq!(trial.name, "T02_Walk");
        assert_eq!(trial.configs.len(), 3);
        assert_eq!(trial.pose_model, Skeleton::Body25B);
        assert_eq!(trial.frame_rate, Some(60.0), "kept from the session");
        assert_eq!(trial.frame_range, Some((10, 20)), "the trial's");
        assert!(trial.multi_person);
        assert!(trial.calibration.ends_with("S00_Calibration/Calib_board.toml"));
        assert_eq!(trial.trc_name(Some(1), 10, 19), "T02_Walk_P1_10-19.trc");
        assert_eq!(trial.trc_name(None, 0, 99), "T02_Walk_0-99.trc");
        assert_eq!(trial.gaps, GapFilling::default());
        let (_root, t) = project(
            Some("[triangulation]\ninterpolation = 'cubic'\nfill_large_gaps_with = 'nan'\n"),
            None,
            Some("[triangulation]\ninterp_if_gap_smaller_than = 5\n"),
        );
        let trial = Trial::open(&t).unwrap();
        assert_eq!(trial.gaps.interpolate_up_to, Some(5));
        assert_eq!(trial.gaps.large_gaps, LargeGaps::Nan);
        assert!(trial.notes.iter().any(|n| n.contains("'cubic'")), "{:?}", trial.notes);
    }

    #[test]
    fn a_lone_trial_takes_pose2sim_defaults() {
        // Two empty folders above, so that nothing outside the test is seen.
        let root = tempfile::tempdir().unwrap();
        let t = root.path().join("a").join("b").join("walk");
        std::fs::create_dir_all(t.join("pose")).unwrap();
        let err = Trial::open(&t).unwrap_err().to_string();
        assert!(err.contains("no calibration folder"), "{err}");
        std::fs::create_dir_all(t.join("calibration")).unwrap();
        let err = Trial::open(&t).unwrap_err().to_string();
        assert!(err.contains("no .toml calibration file"), "{err}");
        std::fs::write(t.join("calibration").join("Calib.toml"), "").unwrap();
        let trial = Trial::open(&t).unwrap();
        assert_eq!(trial.pose_model, Skeleton::Halpe26);
        assert_eq!(trial.frame_rate, None);
        assert!(!trial.multi_person && trial.configs.is_empty());
    }

    #[test]
    fn bad_settings_name_the_file_and_key() {
        let (_root, t) =
            project(Some("[pose]\npose_model = 'COCO_133'\n"), None, Some("[project]\n"));
        let err = Trial::open(&t).unwrap_err().to_string();
        assert!(err.contains("S00_Session/Config.toml") && err.contains("pose_model"), "{err}");
        assert!(err.contains("COCO_133"), "{err}");
        let (_root, t) =
            project(Some("[project]\n"), None, Some("[project]\nframe_rate = 'fast'\n"));
        let err = Trial::open(&t).unwrap_err().to_string();
        assert!(err.contains("T02_Walk/Config.toml") && err.contains("frame_rate"), "{err}");
        let (_root, t) = project(Some("[project\n"), None, None);
        let err = Trial::open(&t).unwrap_err().to_string();
        assert!(err.contains("line 1"), "{err}");
        std::fs::remove_dir_all(t.join("pose")).unwrap();
        let (_root2, t2) = project(Some("[project]\n"), None, None);
        std::fs::remove_dir_all(t2.join("pose")).unwrap();
        let err = Trial::open(&t2).unwrap_err().to_string();
        assert!(err.contains("no pose/ folder"), "{err}");
    }
}
