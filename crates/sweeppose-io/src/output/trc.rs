//! OpenSim TRC marker files: one person per file, for OpenSim and Pose2Sim.
//!
//! Wire format (fields separated by one tab, shown as two spaces here; the
//! layout Pose2Sim writes and OpenSim reads; a name is followed by two empty
//! fields, so that it heads its X, Y and Z columns):
//!
//! ```text
//! PathFileType  4  (X/Y/Z)  poses.trc
//! DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
//! 30  30  100  17  mm  30  1  100
//! Frame#  Time  nose      left_eye      ...  right_ankle
//!     X1  Y1  Z1  X2  Y2  Z2  ...  X17  Y17  Z17
//! 1  0.000000  1012.500  -220.250  1630.000  ...
//! ```
//!
//! * Markers: the joint names of the skeleton (COCO-17 names, from
//!   `skeleton`), in its order ([`TrcColumns::joints`]); or, for Pose2Sim
//!   and OpenSim, Pose2Sim's markers of its `pose_model` in its order
//!   ([`TrcColumns::pose2sim`]: `RHip`, ..., `LWrist`, with `Frame#` the
//!   frame number itself, as Pose2Sim 0.10 writes it).
//! * One row per frame the writer was given, in that order: `Frame#` is the
//!   frame number + 1 (TRC frames are 1-based; Pose2Sim's TRC frame k is
//!   frame k − 1 of its input), `Time` is frame number / rate in seconds.
//!   `OrigDataStartFrame` is the first row's `Frame#`.
//! * A joint that could not be placed (confidence 0), or the whole row when
//!   the person is absent in that frame, is written as empty fields, which
//!   OpenSim reads as missing markers.
//! * Rate: [`TrcOptions::rate_hz`] (CLI `--fps`, default 30) for DataRate,
//!   CameraRate and OrigDataRate.
//! * Units: `mm` by default, or `m` ([`TrcUnits`]).
//! * Axes: by default the calibration's world axes as they are (x, y, z; z up
//!   for the usual rigs). With [`TrcOptions::y_up`], Pose2Sim's Y-up
//!   convention: (X, Y, Z)_trc = (y, z, x)_world.
//!
//! Which person: a TRC file holds one. Without tracking
//! ([`TrcOptions::per_track`] false) the file holds the highest-score pose of
//! each frame. With tracking, one file per confirmed track id next to the
//! given path, `<stem>_track<id>.trc` (`poses.trc` → `poses_track1.trc`,
//! `poses_track2.trc`, ...), each with a row for every frame; poses without
//! an id are not written. NumFrames is in the header, so frames are buffered
//! and the files written on `finish`.

use super::{PersonFiles, PoseWriter};
use std::io::Write;
use std::path::{Path, PathBuf};
use sweeppose_core::pose::{Frame3d, Pose3d};
use sweeppose_core::skeleton::Skeleton;

/// A TRC file as read: markers by name and, per row, the `Frame#` and each
/// marker's position in mm (`None` where the fields are empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Trc {
    pub rate_hz: f64,
    pub markers: Vec<String>,
    pub rows: Vec<(u64, Vec<Option<[f64; 3]>>)>,
}

impl Trc {
    /// `(column, COCO-17 joint)` for every marker named after a COCO-17 joint
    /// (Pose2Sim's names, `Nose` to `RAnkle`).
    pub fn coco17_columns(&self) -> Vec<(usize, usize)> {
        self.markers
            .iter()
            .enumerate()
            .filter_map(|(m, name)| {
                sweeppose_core::skeleton::coco17_index_of_marker(name).map(|c| (m, c))
            })
            .collect()
    }
}

/// Reads a TRC file (the layout above, as OpenSim and Pose2Sim write it; `m`,
/// `cm` or `mm` units), converting to mm and keeping the file's axes.
pub fn read_trc(path: &Path) -> Result<Trc, crate::ReadError> {
    use crate::ReadError;
    let text = crate::read_text(path)?;
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < 5 || !lines[0].starts_with("PathFileType") {
        return Err(ReadError::format(path, "line 1", "not a TRC file (no PathFileType header)"));
    }
    let keys: Vec<&str> = lines[1].split('\t').map(str::trim).collect();
    let values: Vec<&str> = lines[2].split('\t').map(str::trim).collect();
    let field = |key: &str| -> Result<&str, ReadError> {
        keys.iter()
            .position(|k| *k == key)
            .and_then(|i| values.get(i).copied())
            .ok_or_else(|| ReadError::format(path, "line 3", format!("no {key} value")))
    };
    let rate_hz: f64 = field("DataRate")?
        .parse()
        .map_err(|_| ReadError::format(path, "line 3", "DataRate is not a number"))?;
    let mm_per_unit = match field("Units")? {
        "m" => 1000.0,
        "cm" => 10.0,
        "mm" => 1.0,
        u => return Err(ReadError::format(path, "line 3", format!("unknown Units '{u}'"))),
    };
    let markers: Vec<String> = lines[3]
        .split('\t')
        .skip(2)
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(5) {
        if line.trim().is_empty() {
            continue;
        }
        let place = format!("line {}", i + 1);
        let fields: Vec<&str> = line.split('\t').map(str::trim).collect();
        let frame: u64 = fields[0]
            .parse()
            .map_err(|_| ReadError::format(path, place.clone(), "Frame# is not a whole number"))?;
        let mut points = Vec::with_capacity(markers.len());
        for (m, marker) in markers.iter().enumerate() {
            let at = |k: usize| fields.get(2 + 3 * m + k).copied().unwrap_or("");
            let xyz = [at(0), at(1), at(2)];
            if xyz.iter().all(|v| v.is_empty()) {
                points.push(None);
                continue;
            }
            let mut p = [0.0; 3];
            for (o, v) in p.iter_mut().zip(xyz) {
                let x: f64 = v.parse().map_err(|_| {
                    ReadError::format(
                        path,
                        place.clone(),
                        format!("marker {marker}: '{v}' is not a number"),
                    )
                })?;
                if !x.is_finite() {
                    return Err(ReadError::format(
                        path,
                        place.clone(),
                        format!("marker {marker}: not finite"),
                    ));
                }
                *o = x * mm_per_unit;
            }
            points.push(Some(p));
        }
        rows.push((frame, points));
    }
    Ok(Trc { rate_hz, markers, rows })
}

/// Length unit of a TRC file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrcUnits {
    Mm,
    M,
}

impl std::fmt::Display for TrcUnits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl TrcUnits {
    fn name(&self) -> &'static str {
        match self {
            TrcUnits::Mm => "mm",
            TrcUnits::M => "m",
        }
    }

    fn per_mm(&self) -> f64 {
        match self {
            TrcUnits::Mm => 1.0,
            TrcUnits::M => 1e-3,
        }
    }
}

impl std::str::FromStr for TrcUnits {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mm" => Ok(TrcUnits::Mm),
            "m" => Ok(TrcUnits::M),
            _ => Err(format!("unknown TRC unit '{s}' (mm or m)")),
        }
    }
}

/// How TRC files are written; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrcOptions {
    /// Frames per second (DataRate).
    pub rate_hz: f64,
    pub units: TrcUnits,
    /// Pose2Sim's Y-up axes instead of the world's.
    pub y_up: bool,
    /// One file per track id instead of the best pose per frame.
    pub per_track: bool,
    /// Pose2Sim's marker names and order for the poses' joint set
    /// ([`TrcColumns::pose2sim`]) instead of sweeppose's joint names, so that
    /// Pose2Sim's filtering and OpenSim's marker sets find them.
    pub pose2sim_markers: bool,
}

impl Default for TrcOptions {
    /// What OpenSim and Pose2Sim read as it is: metres, Y up.
    fn default() -> Self {
        TrcOptions {
            rate_hz: 30.0,
            units: TrcUnits::M,
            y_up: true,
            per_track: false,
            pose2sim_markers: false,
        }
    }
}

/// The marker columns of a TRC file and how its rows are numbered.
#[derive(Debug, Clone, PartialEq)]
pub struct TrcColumns {
    /// (marker name, the pose's joint for it): `None` is a marker the poses
    /// do not have, written as empty fields.
    pub markers: Vec<(&'static str, Option<usize>)>,
    /// `Frame#` is the frame number itself, as Pose2Sim 0.10 writes it,
    /// instead of frame number + 1.
    pub frame_number_is_index: bool,
}

impl TrcColumns {
    /// Every joint of `skeleton`, under sweeppose's joint names.
    pub fn joints(skeleton: Skeleton) -> Self {
        TrcColumns {
            markers: skeleton
                .joint_names()
                .iter()
                .enumerate()
                .map(|(j, n)| (*n, Some(j)))
                .collect(),
            frame_number_is_index: false,
        }
    }

    /// The markers of Pose2Sim's skeleton for `model` (its names, its order,
    /// its frame numbering), taken from poses of joint set `poses` by joint
    /// name: COCO-17 poses fill the COCO joints of a BODY_25B marker set and
    /// leave its neck, head, heels and toes empty.
    pub fn pose2sim(model: Skeleton, poses: Skeleton) -> Option<Self> {
        let markers = model.pose2sim()?.markers;
        let names = model.joint_names();
        let ours = poses.joint_names();
        Some(TrcColumns {
            markers: markers
                .iter()
                .map(|(marker, j)| (*marker, ours.iter().position(|n| *n == names[*j])))
                .collect(),
            frame_number_is_index: true,
        })
    }
}

/// Writes one TRC file: `rows` are (frame number, the person's pose in that
/// frame if any); `file_name` goes into the first line.
pub fn write_trc<W: Write>(
    out: &mut W,
    file_name: &str,
    columns: &TrcColumns,
    rows: &[(u64, Option<&Pose3d>)],
    options: &TrcOptions,
) -> std::io::Result<()> {
    let rate = options.rate_hz;
    let row_number = |n: u64| if columns.frame_number_is_index { n } else { n + 1 };
    let first = rows.first().map_or(row_number(0), |(n, _)| row_number(*n));
    let names: Vec<&str> = columns.markers.iter().map(|(n, _)| *n).collect();
    writeln!(out, "PathFileType\t4\t(X/Y/Z)\t{file_name}")?;
    writeln!(
        out,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    )?;
    writeln!(
        out,
        "{rate}\t{rate}\t{n}\t{m}\t{u}\t{rate}\t{first}\t{n}",
        n = rows.len(),
        m = names.len(),
        u = options.units.name()
    )?;
    writeln!(out, "Frame#\tTime\t{}\t\t", names.join("\t\t\t"))?;
    let axes: Vec<String> = (1..=names.len()).map(|i| format!("X{i}\tY{i}\tZ{i}")).collect();
    writeln!(out, "\t\t{}", axes.join("\t"))?;
    let scale = options.units.per_mm();
    let decimals = match options.units {
        TrcUnits::Mm => 3,
        TrcUnits::M => 6,
    };
    let mut line = String::new();
    for (number, pose) in rows {
        use std::fmt::Write as _;
        line.clear();
        // Writing to a String cannot fail.
        let _ = write!(line, "{}\t{:.6}", row_number(*number), *number as f64 / rate);
        for (_, joint) in &columns.markers {
            match joint.and_then(|j| pose.and_then(|p| p.keypoints.get(j))).filter(|k| {
                k.confidence > 0.0 && k.x.is_finite() && k.y.is_finite() && k.z.is_finite()
            }) {
                Some(k) => {
                    let (x, y, z) = if options.y_up { (k.y, k.z, k.x) } else { (k.x, k.y, k.z) };
                    let _ = write!(
                        line,
                        "\t{:.d$}\t{:.d$}\t{:.d$}",
                        x * scale,
                        y * scale,
                        z * scale,
                        d = decimals
                    );
                }
                None => line.push_str("\t\t\t"),
            }
        }
        writeln!(out, "{line}")?;
    }
    out.flush()
}

/// The file of track `id` for the output path `path`: `<stem>_track<id>.trc`.
pub fn track_path(path: &Path, id: u64) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{stem}_track{id}.trc"))
}

/// Buffers frames and writes the TRC file(s) on `finish`.
pub struct TrcWriter {
    files: PersonFiles,
    options: TrcOptions,
}

impl TrcWriter {
    pub fn new(path: impl Into<PathBuf>, options: TrcOptions) -> Self {
        TrcWriter { files: PersonFiles::new(path.into()), options }
    }

    /// The files written by `finish`.
    pub fn written(&self) -> &[PathBuf] {
        self.files.written()
    }
}

impl PoseWriter for TrcWriter {
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()> {
        self.files.push(frame, skeleton);
        Ok(())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        let options = &self.options;
        self.files.finish(options.per_track, track_path, |out, path, skeleton, rows, _| {
            // Pose2Sim knows the detector sets only; other joint sets keep ours.
            let pose2sim = match options.pose2sim_markers {
                true => TrcColumns::pose2sim(skeleton, skeleton),
                false => None,
            };
            let columns = pose2sim.unwrap_or_else(|| TrcColumns::joints(skeleton));
            let name =
                path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            write_trc(out, &name, &columns, rows, options)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Millimetres in the world's axes: the layout tests read the numbers as
    /// they are (the default is metres, Y up: `defaults_are_what_opensim_reads`).
    fn world_mm() -> TrcOptions {
        TrcOptions { units: TrcUnits::Mm, y_up: false, ..TrcOptions::default() }
    }

    #[test]
    fn defaults_are_what_opensim_reads() {
        let d = TrcOptions::default();
        assert_eq!((d.units, d.y_up), (TrcUnits::M, true));
    }
    use sweeppose_core::pose::Keypoint3d;

    fn pose(x: f64, score: f64, track_id: Option<u64>) -> Pose3d {
        let mut keypoints: Vec<Keypoint3d> = (0..17)
            .map(|j| Keypoint3d { x: x + j as f64, y: 2000.0, z: 1500.5, confidence: 0.8 })
            .collect();
        keypoints[3] = Keypoint3d::default();
        Pose3d { keypoints, score, track_id }
    }

    fn coco() -> TrcColumns {
        TrcColumns::joints(Skeleton::Coco17)
    }

    #[test]
    fn pose2sim_columns_take_joints_by_name_and_number_rows_by_frame() {
        let a = pose(100.0, 0.5, None);
        let columns = TrcColumns::pose2sim(Skeleton::Body25B, Skeleton::Coco17).unwrap();
        let mut buf = Vec::new();
        let options = TrcOptions { units: TrcUnits::M, y_up: true, ..Default::default() };
        write_trc(&mut buf, "t_P0_4-4.trc", &columns, &[(4, Some(&a))], &options).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let l = lines(&text);
        assert_eq!(l[2], ["30", "30", "1", "21", "m", "30", "4", "1"]);
        assert_eq!(&l[3][..5], ["Frame#", "Time", "RHip", "", ""]);
        assert_eq!(l[3][2 + 3 * 3], "RBigToe");
        assert_eq!(l[3][2 + 3 * 20], "LWrist");
        assert_eq!(l[5].len(), 2 + 3 * 21);
        assert_eq!(&l[5][..2], ["4", "0.133333"], "Frame# is the frame number");
        // RHip is COCO joint 12: world x = 112 mm, written as Z in metres.
        assert_eq!(l[5][4], "0.112000");
        assert_eq!(&l[5][2 + 9..2 + 12], ["", "", ""], "a COCO-17 pose has no big toe");
        assert!(TrcColumns::pose2sim(Skeleton::Tum14, Skeleton::Coco17).is_none());
    }

    fn lines(text: &str) -> Vec<Vec<&str>> {
        text.lines().map(|l| l.split('\t').collect()).collect()
    }

    #[test]
    fn header_and_rows_match_the_documented_layout() {
        let (a, b) = (pose(100.0, 0.5, None), pose(-50.0, 0.9, None));
        let rows = [(0, Some(&a)), (1, None), (2, Some(&b))];
        let mut buf = Vec::new();
        write_trc(&mut buf, "p.trc", &coco(), &rows, &world_mm()).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let l = lines(&text);
        assert_eq!(l[0], ["PathFileType", "4", "(X/Y/Z)", "p.trc"]);
        assert_eq!(l[1].len(), 8);
        assert_eq!(l[2], ["30", "30", "3", "17", "mm", "30", "1", "3"]);
        assert_eq!(&l[3][..5], ["Frame#", "Time", "nose", "", ""]);
        assert_eq!(l[3].len(), 2 + 3 * 17);
        assert_eq!(l[3][2 + 3 * 16], "right_ankle");
        assert_eq!(&l[4][..5], ["", "", "X1", "Y1", "Z1"]);
        assert_eq!(l[4].len(), 2 + 3 * 17);
        // Every data row has all 2 + 3 × 17 fields, empty where missing.
        assert!(l[5..].iter().all(|r| r.len() == 2 + 3 * 17));
        assert_eq!(&l[5][..5], ["1", "0.000000", "100.000", "2000.000", "1500.500"]);
        assert_eq!(&l[5][2 + 9..2 + 12], ["", "", ""], "joint 3 missing");
        assert!(l[6][2..].iter().all(|f| f.is_empty()), "absent person");
        assert_eq!(&l[7][..3], ["3", "0.066667", "-50.000"]);
    }

    #[test]
    fn what_is_written_reads_back_with_gaps_and_units() {
        let (a, b) = (pose(100.0, 0.5, None), pose(-50.0, 0.9, None));
        let rows = [(0, Some(&a)), (1, None), (2, Some(&b))];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.trc");
        let options = TrcOptions { units: TrcUnits::M, ..world_mm() };
        let mut f = std::fs::File::create(&path).unwrap();
        write_trc(&mut f, "p.trc", &coco(), &rows, &options).unwrap();
        drop(f);
        let trc = read_trc(&path).unwrap();
        assert_eq!(trc.rate_hz, 30.0);
        assert_eq!(trc.markers.len(), 17);
        assert_eq!(trc.markers[16], "right_ankle");
        assert_eq!(trc.rows.len(), 3);
        assert_eq!(trc.rows[0].0, 1);
        let p = trc.rows[0].1[0].unwrap();
        assert!((p[0] - 100.0).abs() < 1e-3 && (p[2] - 1500.5).abs() < 1e-3, "{p:?}");
        assert_eq!(trc.rows[0].1[3], None);
        assert!(trc.rows[1].1.iter().all(Option::is_none));
    }

    #[test]
    fn broken_trc_files_name_the_place() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.trc");
        std::fs::write(&path, "hello\n").unwrap();
        assert!(read_trc(&path).unwrap_err().to_string().contains("PathFileType"));
        let text = "PathFileType\t4\t(X/Y/Z)\tb.trc\nDataRate\tUnits\n30\tmm\nFrame#\tTime\tnose\t\t\n\t\tX1\tY1\tZ1\n1\t0\t1\tx\t3\n";
        std::fs::write(&path, text).unwrap();
        let e = read_trc(&path).unwrap_err().to_string();
        assert!(e.contains("line 6") && e.contains("'x' is not a number"), "{e}");
    }

    #[test]
    fn metres_and_y_up_follow_pose2sim() {
        let a = pose(100.0, 0.5, None);
        let options =
            TrcOptions { units: TrcUnits::M, y_up: true, rate_hz: 60.0, ..Default::default() };
        let mut buf = Vec::new();
        write_trc(&mut buf, "p.trc", &coco(), &[(9, Some(&a))], &options).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let l = lines(&text);
        assert_eq!(l[2], ["60", "60", "1", "17", "m", "60", "10", "1"]);
        // (X, Y, Z)_trc = (y, z, x)_world.
        assert_eq!(&l[5][..5], ["10", "0.150000", "2.000000", "1.500500", "0.100000"]);
    }

    #[test]
    fn the_writer_names_markers_as_pose2sim_when_asked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.trc");
        let options = TrcOptions { pose2sim_markers: true, ..world_mm() };
        let mut w = TrcWriter::new(&path, options);
        w.write_frame(&Frame3d { number: 0, poses: vec![pose(0.0, 0.5, None)] }, Skeleton::Coco17)
            .unwrap();
        w.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let l = lines(&text);
        // COCO_17 in Pose2Sim: 13 markers, hips first, no eyes or ears.
        assert_eq!(l[2][3], "13");
        assert_eq!(&l[3][2..6], ["RHip", "", "", "RKnee"]);
        assert_eq!(l[5][0], "0", "Pose2Sim's frame numbering");
        // Pose2Sim has no skeleton for TUM-14: sweeppose's names stay.
        let mut w = TrcWriter::new(&path, options);
        let tum = Pose3d {
            keypoints: pose(0.0, 0.5, None).keypoints[..14].to_vec(),
            ..pose(0.0, 0.5, None)
        };
        w.write_frame(&Frame3d { number: 0, poses: vec![tum] }, Skeleton::Tum14).unwrap();
        w.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(lines(&text)[3][2], Skeleton::Tum14.joint_names()[0]);
    }

    #[test]
    fn best_pose_per_frame_without_tracking_and_one_file_per_track_with_it() {
        let dir = tempfile::tempdir().unwrap();
        let frames = [
            Frame3d { number: 0, poses: vec![pose(0.0, 0.4, Some(2)), pose(500.0, 0.9, None)] },
            Frame3d { number: 1, poses: vec![pose(10.0, 0.4, Some(2)), pose(600.0, 0.9, Some(5))] },
        ];
        let path = dir.path().join("poses.trc");
        let mut w = TrcWriter::new(&path, world_mm());
        for f in &frames {
            w.write_frame(f, Skeleton::Coco17).unwrap();
        }
        w.finish().unwrap();
        assert_eq!(w.written(), std::slice::from_ref(&path));
        let text = std::fs::read_to_string(&path).unwrap();
        let l = lines(&text);
        assert_eq!((l[5][2], l[6][2]), ("500.000", "600.000"), "highest score per frame");

        let mut w = TrcWriter::new(&path, TrcOptions { per_track: true, ..world_mm() });
        for f in &frames {
            w.write_frame(f, Skeleton::Coco17).unwrap();
        }
        w.finish().unwrap();
        let t2 = dir.path().join("poses_track2.trc");
        let t5 = dir.path().join("poses_track5.trc");
        assert_eq!(w.written(), [t2.clone(), t5.clone()]);
        let l2 = std::fs::read_to_string(&t2).unwrap();
        let l5 = std::fs::read_to_string(&t5).unwrap();
        let (l2, l5) = (lines(&l2), lines(&l5));
        assert_eq!(l2[0][3], "poses_track2.trc");
        assert_eq!((l2[5][2], l2[6][2]), ("0.000", "10.000"));
        assert_eq!((l5[5][2], l5[6][2]), ("", "600.000"), "a row for every frame");

        // Tracking on but nobody confirmed: an error, not a silent empty run.
        let mut w = TrcWriter::new(&path, TrcOptions { per_track: true, ..world_mm() });
        w.write_frame(&Frame3d { number: 0, poses: vec![pose(0.0, 0.5, None)] }, Skeleton::Coco17)
            .unwrap();
        assert!(w.finish().unwrap_err().to_string().contains("no track was confirmed"));
    }
}
