//! How a frame's cost grows with cameras and people (`sweeppose bench
//! --scale`): synthetic scenes on subsets of one large rig (the CMU Panoptic
//! dome's 31 HD cameras), each cell a number of cameras and of people, seen
//! by a fitted detector model, run with the given options (the defaults) one
//! frame at a time and batched, and scored.
//!
//! The camera subsets are nested and spread ([`spread_cameras`]): each adds
//! the camera farthest from those already taken, starting from the first,
//! so 5 cameras are about as far apart as a 5-camera rig would be. Every
//! cell with the same number of people sees the same people (placed where at
//! least two of all the cameras see them), so that a column of the table
//! changes only the cameras. They stand where two of the first
//! [`REGION_CAMERAS`] spread cameras see them.

use std::time::Instant;

use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::Serialize;
use sweeppose_core::options::Options;
use sweeppose_core::pose::{Frame, Joints};
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::{
    GroundRegion, SceneConfig, cameras_seeing, derive_ground_region, observe_scene,
};

use crate::demo::{DemoError, people_from};
use crate::synthetic::SyntheticScore;

/// The camera counts of the table.
pub const SCALE_CAMERAS: [usize; 6] = [2, 3, 5, 8, 16, 31];
/// The people counts of the table.
pub const SCALE_PEOPLE: [usize; 5] = [1, 2, 4, 8, 16];

/// The people stand where this many of the spread cameras see them (two of
/// them at least): a common rig's capture area.
pub const REGION_CAMERAS: usize = 5;

/// One cell: a number of cameras and of people, and what it cost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScaleCell {
    pub cameras: usize,
    pub people: usize,
    /// People actually placed per frame (a crowded floor may fit fewer).
    pub people_placed: f64,
    /// Of them, per frame, those whose hip centre at least two of the cell's
    /// cameras see: the most a method can find.
    pub people_seen: f64,
    /// Frames per second, one frame after the other through a `Stream`.
    pub fps_stream: f64,
    /// Frames per second, the whole set through `Pipeline::run` (frames
    /// across the cores, then tracking and smoothing).
    pub fps_batched: f64,
    /// Of the people found, mm.
    pub mpjpe_mm: f64,
    /// People found within the match distance, share.
    pub recall: f64,
    pub ghosts_per_frame: f64,
    /// The process's peak resident memory after the cell, MiB (cells run
    /// smallest first, so for a cell larger than all before it this is its
    /// own peak); `None` where the system does not say.
    pub peak_rss_mib: Option<f64>,
}

/// The whole table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScaleReport {
    pub cpu: crate::cpu::Cpu,
    /// The rig the cameras were taken from.
    pub rig: String,
    /// Frames per cell.
    pub frames: usize,
    pub cells: Vec<ScaleCell>,
}

/// Why the table cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ScaleError {
    #[error("the rig has {have} cameras; the table needs {want}")]
    TooFewCameras { have: usize, want: usize },
    #[error("no floor region is seen by two cameras")]
    NoFloor,
    #[error("no MoCap clip to move people with")]
    EmptyPool,
    #[error(transparent)]
    People(#[from] DemoError),
    #[error(transparent)]
    Options(#[from] sweeppose_core::OptionsError),
    #[error(transparent)]
    Pipeline(#[from] sweeppose_core::PipelineError),
    #[error("{0}")]
    Write(String),
}

/// The first `n` cameras of `rig` in farthest-point order from camera 0.
pub fn spread_cameras(rig: &Rig, n: usize) -> Vec<usize> {
    let mut taken = vec![0usize];
    while taken.len() < n.min(rig.len()) {
        let next = (0..rig.len())
            .filter(|c| !taken.contains(c))
            .max_by(|&a, &b| {
                let d = |c: usize| {
                    taken
                        .iter()
                        .map(|&t| (rig.cameras[c].center - rig.cameras[t].center).norm())
                        .fold(f64::INFINITY, f64::min)
                };
                d(a).total_cmp(&d(b))
            })
            .expect("a camera is left");
        taken.push(next);
    }
    taken
}

/// How close two people may come, mm (floor distance between hip centres).
pub const SPACING_MM: f64 = 900.0;

/// Up to `n` people moving with `clips` over `frames` frames: each a clip
/// (in turn) from a random start and heading in `region`, kept only if at
/// least two cameras of `seeing` see its hip centre in every frame and it
/// stays [`SPACING_MM`] from everyone kept before it in every frame; fewer
/// where 200 tries place no more. `[person][frame]`.
fn moving_people(
    clips: &[Vec<Joints>],
    seeing: &Rig,
    region: &GroundRegion,
    n: usize,
    frames: usize,
    rng: &mut StdRng,
) -> Result<Vec<Vec<Joints>>, DemoError> {
    use rand::Rng;
    let hip = |j: &Joints| nalgebra::Point3::from((j[11].coords + j[12].coords) / 2.0);
    let mut people: Vec<Vec<Joints>> = Vec::with_capacity(n);
    'person: while people.len() < n {
        let clip = std::slice::from_ref(&clips[people.len() % clips.len()]);
        for _ in 0..200 {
            let start = (
                rng.random_range(region.x[0]..=region.x[1]),
                rng.random_range(region.y[0]..=region.y[1]),
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            );
            let track = people_from(clip, &[start], frames, 1, rng)?.remove(0);
            let fits = track.iter().enumerate().all(|(t, j)| {
                let h = hip(j);
                cameras_seeing(seeing, &h, 0.0) >= 2
                    && people.iter().all(|o| (hip(&o[t]) - h).xy().norm() >= SPACING_MM)
            });
            if fits {
                people.push(track);
                continue 'person;
            }
        }
        break;
    }
    Ok(people)
}

/// Peak resident memory of this process, MiB (Linux; `None` elsewhere).
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// One cell's scene: the cameras taken, what they saw, and the truth.
pub struct CellScene {
    pub cameras: usize,
    pub people: usize,
    /// The cell's cameras of the big rig, in spread order.
    pub rig: Rig,
    pub detections: Vec<Frame>,
    /// `[frame][person]`.
    pub truth: Vec<Vec<Joints>>,
}

/// Makes the scene of every cell of `cameras` x `people` on `rig`, people
/// by people: `frames` frames (at the clips' rate) of people moving with
/// `clips`, seen as `observation` says; `each` takes them one by one. A cell
/// is the same scene whatever other cells are asked for.
#[allow(clippy::too_many_arguments)]
pub fn cell_scenes(
    rig: &Rig,
    clips: &[Vec<Joints>],
    observation: &SceneConfig,
    frames: usize,
    cameras: &[usize],
    people: &[usize],
    seed: u64,
    each: &mut dyn FnMut(CellScene) -> Result<(), ScaleError>,
) -> Result<(), ScaleError> {
    let want = cameras.iter().copied().max().unwrap_or(0);
    if rig.len() < want {
        return Err(ScaleError::TooFewCameras { have: rig.len(), want });
    }
    if clips.is_empty() {
        return Err(ScaleError::EmptyPool);
    }
    // Farthest-point order is greedy, so its first n cameras are the same
    // whatever the largest cell.
    let order = spread_cameras(rig, want.max(REGION_CAMERAS));
    // Where a 5-camera rig of the same cameras sees people: the whole dome's
    // region (anywhere two of 31 cameras see) reaches far beyond the area a
    // smaller subset covers, which would measure the floor, not the cost.
    let five =
        Rig::new(order.iter().take(REGION_CAMERAS).map(|&i| rig.cameras[i].clone()).collect());
    let region = derive_ground_region(&five).ok_or(ScaleError::NoFloor)?;
    for &p in people {
        // The same people for every camera count, moving with the clips
        // where the region's cameras see them (fewer where the floor is full).
        let mut rng = StdRng::seed_from_u64(seed ^ p as u64);
        let tracks = moving_people(clips, &five, &region, p, frames, &mut rng)?;
        let truth: Vec<Vec<Joints>> =
            (0..frames).map(|t| tracks.iter().map(|person| person[t]).collect()).collect();
        for &c in cameras {
            let sub = Rig::new(order[..c].iter().map(|&i| rig.cameras[i].clone()).collect());
            let mut rng = StdRng::seed_from_u64(seed ^ ((c as u64) << 8) ^ p as u64);
            let detections: Vec<Frame> = truth
                .iter()
                .enumerate()
                .map(|(t, people)| {
                    observe_scene(&sub, people, observation, t as u64, &mut rng).frame
                })
                .collect();
            each(CellScene { cameras: c, people: p, rig: sub, detections, truth: truth.clone() })?;
        }
    }
    Ok(())
}

/// Runs every cell of `cameras` x `people` (each ascending) on `rig`
/// ([`cell_scenes`]) through `options` (tracked and smoothed where they say:
/// the frames are a recording); `done` is called after each cell.
#[allow(clippy::too_many_arguments)]
pub fn scale(
    rig: &Rig,
    rig_name: &str,
    clips: &[Vec<Joints>],
    observation: &SceneConfig,
    options: &Options,
    frames: usize,
    cameras: &[usize],
    people: &[usize],
    seed: u64,
    done: &mut dyn FnMut(&ScaleCell),
) -> Result<ScaleReport, ScaleError> {
    let mut cells = Vec::new();
    cell_scenes(rig, clips, observation, frames, cameras, people, seed, &mut |scene| {
        let CellScene { cameras: c, people: p, rig: sub, detections, truth } = scene;
        let pipeline = options.pipeline(sub.clone())?;
        let started = Instant::now();
        let mut stream = pipeline.stream();
        for f in &detections {
            std::hint::black_box(stream.estimate(f)?);
        }
        let fps_stream = frames as f64 / started.elapsed().as_secs_f64();
        let started = Instant::now();
        let poses = pipeline.run(&detections)?;
        let fps_batched = frames as f64 / started.elapsed().as_secs_f64();
        let mut score = SyntheticScore::default();
        for (f, people) in poses.iter().zip(&truth) {
            score.add_frame(people, &f.poses);
        }
        let placed = truth.iter().map(Vec::len).sum::<usize>() as f64 / frames.max(1) as f64;
        let seen = truth
            .iter()
            .flatten()
            .filter(|j| {
                let hip = nalgebra::Point3::from((j[11].coords + j[12].coords) / 2.0);
                cameras_seeing(&sub, &hip, 0.0) >= 2
            })
            .count() as f64
            / frames.max(1) as f64;
        let cell = ScaleCell {
            cameras: c,
            people: p,
            people_placed: placed,
            people_seen: seen,
            fps_stream,
            fps_batched,
            mpjpe_mm: score.mpjpe_mm(),
            recall: score.recall(),
            ghosts_per_frame: score.ghosts_per_frame(),
            peak_rss_mib: peak_rss_mib(),
        };
        done(&cell);
        cells.push(cell);
        Ok(())
    })?;
    Ok(ScaleReport { cpu: crate::cpu::Cpu::this_machine(), rig: rig_name.into(), frames, cells })
}

impl crate::report::Report for ScaleReport {
    fn to_markdown(&self) -> String {
        let cameras: Vec<usize> = unique(self.cells.iter().map(|c| c.cameras));
        let people: Vec<usize> = unique(self.cells.iter().map(|c| c.people));
        let cell = |c: usize, p: usize| self.cells.iter().find(|x| x.cameras == c && x.people == p);
        let mut s = format!(
            "{} frames per cell, cameras of {} (CPU: {}).\n",
            self.frames,
            self.rig,
            self.cpu.describe()
        );
        let tables: [(&str, CellFigure); 4] = [
            ("Frames per second, one at a time (batched)", &|x| {
                format!("{:.1} ({:.1})", x.fps_stream, x.fps_batched)
            }),
            ("MPJPE of the people found, mm (recall %)", &|x| {
                format!("{:.1} ({:.0})", x.mpjpe_mm, 100.0 * x.recall)
            }),
            ("Ghosts per frame (people placed per frame, of them seen by two cameras)", &|x| {
                format!("{:.2} ({:.1}, {:.1})", x.ghosts_per_frame, x.people_placed, x.people_seen)
            }),
            ("Peak resident memory after the cell, MiB", &|x| {
                x.peak_rss_mib.map_or_else(|| "-".into(), |m| format!("{m:.0}"))
            }),
        ];
        for (title, figure) in tables {
            s.push_str(&format!("\n{title}:\n\n| cameras |"));
            for p in &people {
                s.push_str(&format!(" {p} people |"));
            }
            s.push_str("\n|---:|");
            s.push_str(&"---:|".repeat(people.len()));
            s.push('\n');
            for &c in &cameras {
                s.push_str(&format!("| {c} |"));
                for &p in &people {
                    s.push_str(&format!(" {} |", cell(c, p).map_or_else(|| "-".into(), figure)));
                }
                s.push('\n');
            }
        }
        s
    }
}

/// One figure of a cell as a table shows it.
type CellFigure<'a> = &'a dyn Fn(&ScaleCell) -> String;

/// The distinct values of `it`, ascending.
fn unique(it: impl Iterator<Item = usize>) -> Vec<usize> {
    let mut v: Vec<usize> = it.collect();
    v.sort_unstable();
    v.dedup();
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::test_support::shelf_rig;

    #[test]
    fn spread_cameras_are_nested_and_far_apart() {
        let rig = shelf_rig();
        let three = spread_cameras(&rig, 3);
        let five = spread_cameras(&rig, 5);
        assert_eq!(&five[..3], &three[..]);
        assert_eq!(five[0], 0);
        let mut all = five.clone();
        all.sort_unstable();
        assert_eq!(all, [0, 1, 2, 3, 4]);
        // The second is the one farthest from the first.
        let d = |c: usize| (rig.cameras[c].center - rig.cameras[0].center).norm();
        assert!((1..5).all(|c| d(c) <= d(three[1])));
    }

    #[test]
    fn a_small_table_runs_and_scores() {
        use sweeppose_core::synth::figure::Figure;
        let rig = shelf_rig();
        // One clip: a person walking 20 mm a frame.
        let clip: Vec<Joints> =
            (0..30).map(|t| Figure::standing(20.0 * t as f64, 0.0, 0.0).joints()).collect();
        let pool = vec![clip];
        let options = Options::default();
        let mut seen = 0;
        let report = scale(
            &rig,
            "shelf",
            &pool,
            &SceneConfig::default(),
            &options,
            3,
            &[2, 5],
            &[1, 2],
            7,
            &mut |_| seen += 1,
        )
        .unwrap();
        assert_eq!((report.cells.len(), seen), (4, 4));
        let order: Vec<(usize, usize)> =
            report.cells.iter().map(|c| (c.cameras, c.people)).collect();
        assert_eq!(order, [(2, 1), (5, 1), (2, 2), (5, 2)]);
        for c in &report.cells {
            assert!(c.fps_stream > 0.0 && c.fps_batched > 0.0, "{c:?}");
            assert!(c.people_seen <= c.people_placed && c.people_placed <= c.people as f64);
            if c.cameras == 5 {
                assert!(c.recall > 0.5 && c.mpjpe_mm < 100.0, "{c:?}");
            }
        }
        let md = crate::report::Report::to_markdown(&report);
        assert!(md.contains("| 5 |") && md.contains(" 2 people |"), "{md}");
        assert!(matches!(
            scale(
                &rig,
                "shelf",
                &pool,
                &SceneConfig::default(),
                &options,
                1,
                &[6],
                &[1],
                0,
                &mut |_| ()
            ),
            Err(ScaleError::TooFewCameras { have: 5, want: 6 })
        ));
    }
}
