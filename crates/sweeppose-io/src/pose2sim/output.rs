//! A trial's TRC files as Pose2Sim's triangulation writes them: which tracks
//! become persons, the span each file covers, and the gaps filled as the
//! trial's settings say (see the parent module's doc).

use super::{GapFilling, LargeGaps, Trial};
use crate::output::trc::{TrcColumns, TrcOptions, TrcUnits, write_trc};
use std::path::{Path, PathBuf};
use sweeppose_core::pose::{Frame3d, Keypoint3d, Pose3d, mean_shared_joint_distance_mm};
use sweeppose_core::skeleton::Skeleton;

/// Pose2Sim interpolates a marker only where it has more than this many
/// frames with a value (`interpolate_zeros_nans`).
const MIN_POINTS_TO_INTERPOLATE: usize = 4;

/// Two tracks whose poses stay this close (median over their shared frames
/// of the mean joint distance) are one person estimated twice: two bodies
/// cannot overlap that much. Fusion sometimes keeps one person's per-view
/// poses apart, and the tracker then follows both.
const DUPLICATE_TRACK_MM: f64 = 150.0;

/// A person written, or a track left out, by [`write_trcs`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PersonTrack {
    pub track_id: u64,
    /// Frames in which the track has a pose (its duplicates' frames not
    /// counted).
    pub frames: usize,
    /// The file written; `None` for a track left out.
    pub file: Option<PathBuf>,
    /// Markers of the pose model that the person never has, so that their
    /// file leaves them out.
    pub missing_markers: Vec<&'static str>,
    /// What was filled in.
    pub gaps: GapReport,
    /// For a track left out as the same person as a longer one, that one.
    pub duplicate_of: Option<u64>,
}

/// Marker values filled in a person's file, by how.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GapReport {
    /// Interpolated (gaps up to the settings' length).
    pub interpolated: usize,
    /// Filled by `fill_large_gaps_with` (the last value or zeros).
    pub filled: usize,
    /// Left empty.
    pub empty: usize,
}

/// What [`write_trcs`] did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Written {
    pub persons: Vec<PersonTrack>,
    /// Tracks shorter than the minimum (or, without `multi_person`, every
    /// track but the main one), so that the caller can say so.
    pub left_out: Vec<PersonTrack>,
}

/// Writes the tracked `frames` (poses of joint set `poses`) as the trial's
/// Pose2Sim TRC files in `out_dir`: with `multi_person`, each track with at
/// least `min_frames` poses that is not a duplicate of a longer one (see
/// [`DUPLICATE_TRACK_MM`]; its duplicates fill the frames it misses) as `P0`,
/// `P1`, ... in the order they first appear (then of track id); else the
/// track with the most poses. Each file runs
/// from the person's first frame to their last, Y-up metres, Pose2Sim's
/// markers of the trial's `pose_model` less those the person never has (an
/// all-empty column breaks Pose2Sim's scaling), gaps filled by the trial's
/// [`GapFilling`].
pub fn write_trcs(
    trial: &Trial,
    frames: &[Frame3d],
    poses: Skeleton,
    rate_hz: f64,
    min_frames: usize,
    out_dir: &Path,
) -> std::io::Result<Written> {
    let columns = TrcColumns::pose2sim(trial.pose_model, poses).ok_or_else(|| {
        std::io::Error::other(format!("{} has no Pose2Sim marker set", trial.pose_model))
    })?;
    if frames.is_empty() {
        return Err(std::io::Error::other("no frames to write"));
    }
    let tracks = tracks_in_order(frames);
    let duplicates = duplicate_tracks(frames, &tracks);
    let keep: Vec<u64> = if trial.multi_person {
        tracks
            .iter()
            .filter(|(t, n)| *n >= min_frames && !duplicates.iter().any(|(d, _)| d == t))
            .map(|(t, _)| *t)
            .collect()
    } else {
        // The main person: the longest track, the first of equals.
        tracks
            .iter()
            .enumerate()
            .max_by(|(i, a), (j, b)| a.1.cmp(&b.1).then(j.cmp(i)))
            .map(|(_, (t, _))| vec![*t])
            .unwrap_or_default()
    };
    if keep.is_empty() {
        return Err(std::io::Error::other(format!(
            "no person was tracked over {min_frames} frames or more, so there is nothing to \
             write to {}",
            out_dir.display()
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| {
        std::io::Error::new(e.kind(), format!("creating {}: {e}", out_dir.display()))
    })?;
    let options = TrcOptions {
        rate_hz,
        units: TrcUnits::M,
        y_up: true,
        per_track: true,
        pose2sim_markers: true,
    };
    let mut written = Written::default();
    for (id, count) in &tracks {
        let Some(n) = keep.iter().position(|k| k == id) else {
            written.left_out.push(PersonTrack {
                track_id: *id,
                frames: *count,
                file: None,
                missing_markers: Vec::new(),
                gaps: GapReport::default(),
                duplicate_of: duplicates.iter().find(|(d, _)| d == id).map(|(_, of)| *of),
            });
            continue;
        };
        // Frames where the track is missing but a duplicate of it (the same
        // person, estimated twice) has a pose take that pose.
        let ids: Vec<u64> = std::iter::once(*id)
            .chain(duplicates.iter().filter(|(_, of)| of == id).map(|(d, _)| *d))
            .collect();
        let person = person_markers(frames, &ids, &columns);
        let (markers, mut points): (Vec<&'static str>, Vec<Column>) =
            person.columns.into_iter().unzip();
        let gaps = fill_gaps(&mut points, &trial.gaps);
        let name = trial.trc_name(trial.multi_person.then_some(n), person.first, person.last);
        let path = out_dir.join(&name);
        let rows: Vec<(u64, Pose3d)> = (0..person.numbers.len())
            .map(|r| {
                let keypoints = points
                    .iter()
                    .map(|col| match col[r] {
                        Some([x, y, z]) => Keypoint3d { x, y, z, confidence: 1.0 },
                        None => Keypoint3d::default(),
                    })
                    .collect();
                (person.numbers[r], Pose3d { keypoints, score: 1.0, track_id: Some(*id) })
            })
            .collect();
        let row_refs: Vec<(u64, Option<&Pose3d>)> =
            rows.iter().map(|(n, p)| (*n, Some(p))).collect();
        let file_columns = TrcColumns {
            markers: markers.iter().enumerate().map(|(j, m)| (*m, Some(j))).collect(),
            frame_number_is_index: columns.frame_number_is_index,
        };
        let file = std::fs::File::create(&path).map_err(|e| {
            std::io::Error::new(e.kind(), format!("creating {}: {e}", path.display()))
        })?;
        write_trc(&mut std::io::BufWriter::new(file), &name, &file_columns, &row_refs, &options)
            .map_err(|e| {
                std::io::Error::new(e.kind(), format!("writing {}: {e}", path.display()))
            })?;
        written.persons.push(PersonTrack {
            track_id: *id,
            frames: *count,
            file: Some(path),
            missing_markers: person.missing,
            gaps,
            duplicate_of: None,
        });
    }
    Ok(written)
}

/// Tracks in the order of their first frame (then of id), with their pose
/// counts.
fn tracks_in_order(frames: &[Frame3d]) -> Vec<(u64, usize)> {
    let mut tracks: Vec<(u64, usize)> = Vec::new();
    for frame in frames {
        let mut ids: Vec<u64> = frame.poses.iter().filter_map(|p| p.track_id).collect();
        ids.sort_unstable();
        for id in ids {
            match tracks.iter_mut().find(|(t, _)| *t == id) {
                Some((_, n)) => *n += 1,
                None => tracks.push((id, 1)),
            }
        }
    }
    tracks
}

/// (track, the longer track it duplicates) for every track whose poses stay
/// within [`DUPLICATE_TRACK_MM`] of a longer one's over at least half of its
/// own frames. Longer tracks are judged first, so a chain keeps its longest.
fn duplicate_tracks(frames: &[Frame3d], tracks: &[(u64, usize)]) -> Vec<(u64, u64)> {
    let mut by_length: Vec<(u64, usize)> = tracks.to_vec();
    by_length.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut originals: Vec<u64> = Vec::new();
    let mut duplicates = Vec::new();
    for (id, count) in by_length {
        let of = originals.iter().copied().find(|&other| {
            let mut distances: Vec<f64> = frames
                .iter()
                .filter_map(|f| {
                    let a = f.poses.iter().find(|p| p.track_id == Some(id))?;
                    let b = f.poses.iter().find(|p| p.track_id == Some(other))?;
                    mean_shared_joint_distance_mm(&a.keypoints, &b.keypoints)
                })
                .collect();
            if distances.len() * 2 < count {
                return false;
            }
            distances.sort_by(f64::total_cmp);
            distances[distances.len() / 2] <= DUPLICATE_TRACK_MM
        });
        match of {
            Some(other) => duplicates.push((id, other)),
            None => originals.push(id),
        }
    }
    duplicates
}

/// One marker's position per row (mm, world axes), `None` where missing.
type Column = Vec<Option<[f64; 3]>>;

/// One person's markers over the frames from their first to their last.
struct PersonMarkers {
    first: u64,
    last: u64,
    /// The frame number of each row.
    numbers: Vec<u64>,
    /// (marker, its position per row, mm, world axes), markers the person has.
    columns: Vec<(&'static str, Column)>,
    /// Markers the person never has.
    missing: Vec<&'static str>,
}

/// The person of tracks `ids` (a track, then its duplicates): in each frame
/// the pose of the first of them that has one.
fn person_markers(frames: &[Frame3d], ids: &[u64], columns: &TrcColumns) -> PersonMarkers {
    fn of<'f>(f: &'f Frame3d, ids: &[u64]) -> Option<&'f Pose3d> {
        ids.iter().find_map(|id| f.poses.iter().find(|p| p.track_id == Some(*id)))
    }
    let start = frames.iter().position(|f| of(f, ids).is_some()).unwrap_or(0);
    let end = frames.iter().rposition(|f| of(f, ids).is_some()).unwrap_or(0);
    let span = &frames[start..=end];
    let mut kept = Vec::new();
    let mut missing = Vec::new();
    for (marker, joint) in &columns.markers {
        let values: Vec<Option<[f64; 3]>> = span
            .iter()
            .map(|f| {
                let k = joint.and_then(|j| of(f, ids)?.keypoints.get(j))?;
                let ok =
                    k.confidence > 0.0 && k.x.is_finite() && k.y.is_finite() && k.z.is_finite();
                ok.then_some([k.x, k.y, k.z])
            })
            .collect();
        if values.iter().any(Option::is_some) {
            kept.push((*marker, values));
        } else {
            missing.push(*marker);
        }
    }
    PersonMarkers {
        first: span[0].number,
        last: span[span.len() - 1].number,
        numbers: span.iter().map(|f| f.number).collect(),
        columns: kept,
        missing,
    }
}

/// Fills the gaps of each marker's rows as Pose2Sim's triangulation does:
/// gaps of at most `interpolate_up_to` rows between two values linearly
/// (markers with more than [`MIN_POINTS_TO_INTERPOLATE`] values only), then
/// what is left by `large_gaps`.
fn fill_gaps(columns: &mut [Column], policy: &GapFilling) -> GapReport {
    let mut report = GapReport::default();
    for col in columns.iter_mut() {
        let known: Vec<usize> = (0..col.len()).filter(|&r| col[r].is_some()).collect();
        if let Some(max_gap) = policy.interpolate_up_to
            && known.len() > MIN_POINTS_TO_INTERPOLATE
        {
            for pair in known.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let gap = b - a - 1;
                if gap == 0 || gap > max_gap {
                    continue;
                }
                let (pa, pb) = (col[a].unwrap_or_default(), col[b].unwrap_or_default());
                for (r, v) in col.iter_mut().enumerate().take(b).skip(a + 1) {
                    let t = (r - a) as f64 / (b - a) as f64;
                    *v = Some(std::array::from_fn(|i| pa[i] + t * (pb[i] - pa[i])));
                    report.interpolated += 1;
                }
            }
        }
        match policy.large_gaps {
            LargeGaps::Nan => report.empty += col.iter().filter(|v| v.is_none()).count(),
            LargeGaps::Zeros => {
                for v in col.iter_mut().filter(|v| v.is_none()) {
                    *v = Some([0.0; 3]);
                    report.filled += 1;
                }
            }
            LargeGaps::LastValue => {
                // Forward, then backward for the rows before the first value.
                let mut last = None;
                for v in col.iter_mut() {
                    match v {
                        Some(p) => last = Some(*p),
                        None if last.is_some() => {
                            *v = last;
                            report.filled += 1;
                        }
                        None => {}
                    }
                }
                let mut next = None;
                for v in col.iter_mut().rev() {
                    match v {
                        Some(p) => next = Some(*p),
                        None => {
                            *v = next;
                            report.filled += 1;
                        }
                    }
                }
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::super::tests::project;
    use super::*;

    fn pose(x: f64, track: Option<u64>) -> Pose3d {
        let keypoints =
            (0..17).map(|_| Keypoint3d { x, y: 0.0, z: 1000.0, confidence: 0.9 }).collect();
        Pose3d { keypoints, score: 0.9, track_id: track }
    }

    #[test]
    fn gaps_are_interpolated_up_to_the_length_then_filled_by_the_policy() {
        let p = |x: f64| Some([x, 0.0, 0.0]);
        let col = vec![None, p(0.0), None, p(2.0), p(3.0), None, None, None, p(7.0), p(8.0), None];
        let policy = GapFilling { interpolate_up_to: Some(2), ..GapFilling::default() };
        let mut cols = vec![col.clone()];
        let report = fill_gaps(&mut cols, &policy);
        let xs: Vec<f64> = cols[0].iter().map(|v| v.unwrap()[0]).collect();
        // The one-row gap is interpolated; the three-row one and the ends take
        // the last value (the first one at the start).
        assert_eq!(xs, [0.0, 0.0, 1.0, 2.0, 3.0, 3.0, 3.0, 3.0, 7.0, 8.0, 8.0]);
        assert_eq!(report, GapReport { interpolated: 1, filled: 5, empty: 0 });

        let nan = GapFilling { interpolate_up_to: Some(3), large_gaps: LargeGaps::Nan, ..policy };
        let mut cols = vec![col.clone()];
        let report = fill_gaps(&mut cols, &nan);
        assert_eq!(cols[0][6], p(5.0));
        assert_eq!((cols[0][0], cols[0][10]), (None, None));
        assert_eq!(report, GapReport { interpolated: 4, filled: 0, empty: 2 });

        // Too few values to interpolate: Pose2Sim leaves the marker alone.
        let few = vec![p(1.0), None, p(3.0)];
        let mut cols = vec![few];
        let none = GapFilling { large_gaps: LargeGaps::Nan, ..GapFilling::default() };
        assert_eq!(fill_gaps(&mut cols, &none).interpolated, 0);
    }

    #[test]
    fn a_track_that_shadows_a_longer_one_is_its_duplicate() {
        let frames: Vec<Frame3d> = (0..6)
            .map(|n| Frame3d {
                number: n,
                poses: vec![
                    pose(0.0, Some(1)),
                    pose(2000.0, Some(2)),
                    // Track 3 is track 1 again, 80 mm off, from frame 2 on.
                    pose(80.0, (n >= 2).then_some(3)),
                ],
            })
            .collect();
        let tracks = tracks_in_order(&frames);
        assert_eq!(tracks, [(1, 6), (2, 6), (3, 4)]);
        assert_eq!(duplicate_tracks(&frames, &tracks), [(3, 1)]);

        // Written: track 1 takes track 3's pose where it has none.
        let (_root, t) = project(Some("[project]\nmulti_person = true\n"), None, None);
        let trial = Trial::open(&t).unwrap();
        let mut frames = frames;
        frames[4].poses.remove(0);
        let written = write_trcs(&trial, &frames, Skeleton::Coco17, 30.0, 2, &t).unwrap();
        assert_eq!(written.persons.len(), 2);
        assert_eq!(written.left_out[0].duplicate_of, Some(1));
        let trc = crate::output::trc::read_trc(written.persons[0].file.as_ref().unwrap()).unwrap();
        // Halpe-26 markers, the hip (a Halpe-only joint) left out: RHip is
        // marker 0, world x in the file's Z.
        assert_eq!(trc.rows[4].1[0].map(|p| p[2]), Some(80.0));
        assert_eq!(trc.rows[3].1[0].map(|p| p[2]), Some(0.0));
    }

    #[test]
    fn one_file_per_lasting_track_in_order_of_appearance() {
        let (_root, t) = project(
            Some("[pose]\npose_model = 'BODY_25B'\n[project]\nmulti_person = true\n"),
            None,
            None,
        );
        let trial = Trial::open(&t).unwrap();
        let frames: Vec<Frame3d> = (5..10)
            .map(|n| Frame3d {
                number: n,
                poses: match n {
                    5 => vec![pose(1.0, Some(7)), pose(2000.0, None)],
                    6 => vec![pose(1.0, Some(7)), pose(2000.0, Some(3)), pose(9.0, Some(9))],
                    _ => vec![pose(2000.0, Some(3)), pose(1.0, Some(7))],
                },
            })
            .collect();
        let out = trial.output_dir();
        let written = write_trcs(&trial, &frames, Skeleton::Coco17, 60.0, 2, &out).unwrap();
        let names: Vec<String> = written
            .persons
            .iter()
            .map(|p| p.file.as_ref().unwrap().file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        // Track 3 starts at frame 6: its file runs from there.
        assert_eq!(names, ["T02_Walk_P0_5-9.trc", "T02_Walk_P1_6-9.trc"]);
        assert_eq!((written.persons[0].track_id, written.persons[0].frames), (7, 5));
        assert_eq!(written.left_out.len(), 1);
        assert_eq!((written.left_out[0].track_id, written.left_out[0].frames), (9, 1));
        // COCO-17 poses have no neck, head, heels or toes: 13 of 21 markers.
        assert_eq!(written.persons[1].missing_markers.len(), 8);
        assert!(written.persons[1].missing_markers.contains(&"RHeel"));
        let trc = crate::output::trc::read_trc(written.persons[1].file.as_ref().unwrap()).unwrap();
        assert_eq!(trc.markers.len(), 13);
        assert_eq!(trc.markers[..3], ["RHip", "RKnee", "RAnkle"]);
        assert_eq!(trc.rows.len(), 4);
        assert_eq!(trc.rows[0].0, 6);
        // Y up: the hip's world x is the file's Z (read back in mm).
        assert_eq!(trc.rows[0].1[0].map(|p| p[2]), Some(2000.0));

        // Without multi_person: the main (longest) track only.
        let single = Trial { multi_person: false, ..trial };
        let written = write_trcs(&single, &frames, Skeleton::Coco17, 60.0, 2, &out).unwrap();
        assert_eq!(written.persons.len(), 1);
        assert_eq!(written.persons[0].track_id, 7);
        assert!(written.persons[0].file.as_ref().unwrap().ends_with("T02_Walk_5-9.trc"));
        assert_eq!(written.left_out.len(), 2);
    }
}
