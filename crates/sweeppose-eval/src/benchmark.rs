//! Benchmark ground truth as users download it.
//!
//! Shelf and Campus: `actorsGT.mat` (MAT v5, MATLAB- or scipy-written), whose
//! `actor3D` is a 1xA cell of Fx1 cells, each a 14x3 double in **metres**
//! (TUM-14 joints) or empty when the actor is absent in that 0-based frame.
//! Loaded here in mm.
//!
//! A dataset folder as `eval campus` and `eval shelf` take it
//! ([`BenchmarkFolder`]): `calibration_<name>.json`, `actorsGT.mat` and the
//! release's detections `pred_<name>_maskrcnn_hrnet_coco` (`.pkl`, `.json`
//! or the test frames' `.testframes.json`).

use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use sweeppose_core::skeleton::HeadRule;
use sweeppose_io::ReadError;
use sweeppose_io::mat::{MatArray, read_mat};

type P3 = [f64; 3];

/// The evaluated frames of each benchmark (0-based, inclusive ranges).
pub const SHELF_TEST_FRAMES: [(u64, u64); 1] = [(300, 600)];
pub const CAMPUS_TEST_FRAMES: [(u64, u64); 2] = [(350, 470), (650, 750)];
/// Both protocols evaluate the first three actors.
pub const EVALUATED_ACTORS: usize = 3;

/// Which benchmark: decides the head rule and the test frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dataset {
    Shelf,
    Campus,
}

impl Dataset {
    pub fn head_rule(&self) -> HeadRule {
        match self {
            Dataset::Shelf => HeadRule::Shelf,
            Dataset::Campus => HeadRule::Campus,
        }
    }

    /// The protocol's test frames (0-based, inclusive ranges).
    pub fn test_frames(&self) -> &'static [(u64, u64)] {
        match self {
            Dataset::Shelf => &SHELF_TEST_FRAMES,
            Dataset::Campus => &CAMPUS_TEST_FRAMES,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Dataset::Shelf => "Shelf",
            Dataset::Campus => "Campus",
        }
    }
}

impl std::str::FromStr for Dataset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "shelf" => Ok(Dataset::Shelf),
            "campus" => Ok(Dataset::Campus),
            _ => Err(format!("unknown dataset '{s}' (shelf or campus)")),
        }
    }
}

/// The files of a Shelf or Campus folder.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkFolder {
    pub calibration: PathBuf,
    pub ground_truth: PathBuf,
    pub detections: PathBuf,
}

/// What a dataset folder lacks.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FolderError {
    #[error("{} holds no detections ({stem}.pkl or .json)", dir.display())]
    NoDetections { dir: PathBuf, stem: String },
    #[error("{} is missing (expected in the dataset folder)", .0.display())]
    Missing(PathBuf),
}

impl BenchmarkFolder {
    /// The files of `dataset` in `dir`; `detections` replaces the folder's.
    pub fn locate(
        dataset: Dataset,
        dir: &Path,
        detections: Option<&Path>,
    ) -> Result<Self, FolderError> {
        let name = dataset.name().to_lowercase();
        let calibration = dir.join(format!("calibration_{name}.json"));
        let ground_truth = dir.join("actorsGT.mat");
        let detections = match detections {
            Some(d) => d.to_path_buf(),
            None => {
                let stem = format!("pred_{name}_maskrcnn_hrnet_coco");
                let candidates =
                    [".pkl", ".json", ".testframes.json"].map(|e| dir.join(format!("{stem}{e}")));
                match candidates.into_iter().find(|p| p.is_file()) {
                    Some(p) => p,
                    None => return Err(FolderError::NoDetections { dir: dir.to_path_buf(), stem }),
                }
            }
        };
        for p in [&calibration, &ground_truth] {
            if !p.is_file() {
                return Err(FolderError::Missing(p.clone()));
            }
        }
        Ok(BenchmarkFolder { calibration, ground_truth, detections })
    }
}

/// The evaluated frames: `frames` if given, else the protocol's test frames
/// (0-based, inclusive ranges).
pub fn evaluated_frames(dataset: Dataset, frames: Option<&RangeInclusive<u64>>) -> Vec<(u64, u64)> {
    match frames {
        Some(r) => vec![(*r.start(), *r.end())],
        None => dataset.test_frames().to_vec(),
    }
}

/// Whether frame `number` is in one of `ranges`.
pub fn in_ranges(ranges: &[(u64, u64)], number: u64) -> bool {
    ranges.iter().any(|&(s, e)| (s..=e).contains(&number))
}

/// TUM-14 ground truth: `actors[a][f]` is actor a's pose in frame f, mm.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorsGroundTruth {
    pub actors: Vec<Vec<Option<[P3; 14]>>>,
}

impl ActorsGroundTruth {
    pub fn frame_count(&self) -> usize {
        self.actors.iter().map(Vec::len).max().unwrap_or(0)
    }
}

/// Reads `actorsGT.mat`.
pub fn read_actors_gt(path: &Path) -> Result<ActorsGroundTruth, ReadError> {
    let vars = read_mat(path)?;
    let Some((_, actor3d)) = vars.iter().find(|(n, _)| n == "actor3D") else {
        return Err(ReadError::format(path, "variables", "no variable \"actor3D\""));
    };
    let MatArray::Cell { cells: persons, .. } = actor3d else {
        return Err(ReadError::format(path, "variable \"actor3D\"", "not a cell array"));
    };
    let mut actors = Vec::with_capacity(persons.len());
    for (a, person) in persons.iter().enumerate() {
        let MatArray::Cell { cells: frames, .. } = person else {
            return Err(ReadError::format(
                path,
                format!("actor3D{{{}}}", a + 1),
                "not a cell array",
            ));
        };
        let mut poses = Vec::with_capacity(frames.len());
        for (f, frame) in frames.iter().enumerate() {
            let place = || format!("actor3D{{{}}}{{{}}} (frame {f})", a + 1, f + 1);
            match frame {
                MatArray::Numeric { data, .. } if data.is_empty() => poses.push(None),
                MatArray::Numeric { dims, data } if dims.as_slice() == [14, 3] => {
                    if data.iter().any(|v| !v.is_finite()) {
                        return Err(ReadError::format(path, place(), "non-finite coordinate"));
                    }
                    let mut pose = [[0.0; 3]; 14];
                    for (j, p) in pose.iter_mut().enumerate() {
                        // Column-major 14x3, metres -> mm.
                        *p = [data[j] * 1000.0, data[14 + j] * 1000.0, data[28 + j] * 1000.0];
                    }
                    poses.push(Some(pose));
                }
                other => {
                    return Err(ReadError::format(
                        path,
                        place(),
                        format!(
                            "expected a 14x3 pose or an empty array, found dimensions {:?}",
                            other.dims()
                        ),
                    ));
                }
            }
        }
        actors.push(poses);
    }
    Ok(ActorsGroundTruth { actors })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_is_located_by_the_release_names() {
        let dir = tempfile::tempdir().expect("tmp");
        let d = dir.path();
        let err = BenchmarkFolder::locate(Dataset::Campus, d, None);
        let stem = "pred_campus_maskrcnn_hrnet_coco".to_string();
        assert_eq!(err, Err(FolderError::NoDetections { dir: d.to_path_buf(), stem }));
        std::fs::write(d.join("pred_campus_maskrcnn_hrnet_coco.testframes.json"), "[]").unwrap();
        let err = BenchmarkFolder::locate(Dataset::Campus, d, None);
        assert_eq!(err, Err(FolderError::Missing(d.join("calibration_campus.json"))));
        std::fs::write(d.join("calibration_campus.json"), "{}").unwrap();
        std::fs::write(d.join("actorsGT.mat"), "").unwrap();
        let f = BenchmarkFolder::locate(Dataset::Campus, d, None).expect("complete");
        assert_eq!(f.detections, d.join("pred_campus_maskrcnn_hrnet_coco.testframes.json"));
        // A .json beats the test-frame file; --detections beats both.
        std::fs::write(d.join("pred_campus_maskrcnn_hrnet_coco.json"), "[]").unwrap();
        let f = BenchmarkFolder::locate(Dataset::Campus, d, None).expect("complete");
        assert_eq!(f.detections, d.join("pred_campus_maskrcnn_hrnet_coco.json"));
        let own = Path::new("/elsewhere/det.json");
        let f = BenchmarkFolder::locate(Dataset::Campus, d, Some(own)).expect("complete");
        assert_eq!((f.detections.as_path(), f.ground_truth), (own, d.join("actorsGT.mat")));
        assert!(BenchmarkFolder::locate(Dataset::Shelf, d, None).is_err());
    }

    #[test]
    fn evaluated_frames_are_the_protocols_unless_given() {
        assert_eq!(evaluated_frames(Dataset::Campus, None), [(350, 470), (650, 750)]);
        assert_eq!(evaluated_frames(Dataset::Shelf, Some(&(3..=9))), [(3, 9)]);
        let r = evaluated_frames(Dataset::Campus, None);
        assert!(in_ranges(&r, 350) && in_ranges(&r, 750) && !in_ranges(&r, 500));
    }

    #[test]
    fn campus_counts_match_the_data_readme() {
        let p =
            sweeppose_core::test_support::repo_root().join("../shared/data/campus/actorsGT.mat");
        if !p.exists() {
            eprintln!("skipping: {} not found", p.display());
            return;
        }
        let gt = read_actors_gt(&p).unwrap();
        assert_eq!(gt.actors.len(), 3);
        assert_eq!(gt.frame_count(), 2000);
        // README: 376 poses in the test frames (49 / 189 / 138).
        let counts: Vec<usize> = gt
            .actors
            .iter()
            .map(|a| {
                CAMPUS_TEST_FRAMES
                    .iter()
                    .flat_map(|&(s, e)| s..=e)
                    .filter(|&f| a[f as usize].is_some())
                    .count()
            })
            .collect();
        assert_eq!(counts, vec![49, 189, 138]);
    }
}
