//! Benchmark ground truth as users download it.
//!
//! Shelf and Campus: `actorsGT.mat` (MAT v5, MATLAB- or scipy-written), whose
//! `actor3D` is a 1xA cell of Fx1 cells, each a 14x3 double in **metres**
//! (TUM-14 joints) or empty when the actor is absent in that 0-based frame.
//! Loaded here in mm.

use std::path::Path;
use sweeppose_io::ReadError;
use sweeppose_io::mat::{MatArray, read_mat};

type P3 = [f64; 3];

/// The evaluated frames of each benchmark (0-based, inclusive ranges).
pub const SHELF_TEST_FRAMES: [(u64, u64); 1] = [(300, 600)];
pub const CAMPUS_TEST_FRAMES: [(u64, u64); 2] = [(350, 470), (650, 750)];
/// Both protocols evaluate the first three actors.
pub const EVALUATED_ACTORS: usize = 3;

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
