//! The demo's scene and scores: people from MoCap clips moving on a rig, the
//! cameras seeing them with noise and detector failures, and each method's
//! poses scored against the truth (the `sweeppose demo` table).
//!
//! The clips come in as BVH text (the binary builds two CMU subject 13 clips
//! in); everything here is seeded, so a seed gives the same scene.

/// The shipped model `sweeppose demo` and `sweeppose bench` run by default:
/// the demo's scenes are on the Shelf rig.
pub const DEMO_MODEL: &str = "shelf";

use std::path::Path;

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sweeppose_core::pose::{Frame, Frame3d, Joints};
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::scene::{SceneConfig, observe_scene};
use sweeppose_core::synth::sequence::place_motion;
use sweeppose_io::ReadError;
use sweeppose_io::mocap::bvh;

use crate::synthetic::SyntheticScore;

/// The clips are 120 fps; the demo runs at [`FPS`].
pub const CLIP_STRIDE: usize = 4;
/// Frames per second of the demo's motion.
pub const FPS: f64 = 30.0;
/// Where the people start (world mm, inside Shelf's capture area) and the
/// way they face (radians): one per person, so at most this many people.
pub const STARTS: [(f64, f64, f64); 6] = [
    (-300.0, -900.0, 0.3),
    (1400.0, -700.0, 2.0),
    (300.0, 900.0, -1.2),
    (1600.0, 1000.0, 3.0),
    (-700.0, 500.0, -2.4),
    (700.0, -100.0, 1.0),
];

/// Why a demo scene cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("clip {0} has no usable poses")]
    EmptyClip(String),
    #[error("no clips to move people with")]
    NoClips,
    #[error("{0} people: the demo places 1 to {max}", max = STARTS.len())]
    Persons(usize),
}

/// A clip's poses at the demo's rate ([`CLIP_STRIDE`]), only frames where
/// every joint is known.
pub fn clip_poses(name: &str, bvh_text: &str) -> Result<Vec<Joints>, DemoError> {
    let path = Path::new(name);
    let motion = bvh::to_motion(path, &bvh::parse(path, bvh_text)?)?;
    // The reader has already dropped the T-pose cgspeed adds as frame 1.
    let poses: Vec<Joints> = motion
        .frames
        .iter()
        .zip(&motion.valid)
        .step_by(CLIP_STRIDE)
        .filter(|(_, v)| v.iter().all(|&ok| ok))
        .map(|(f, _)| *f)
        .collect();
    if poses.len() < 2 {
        return Err(DemoError::EmptyClip(name.to_string()));
    }
    Ok(poses)
}

/// Each person's pose per frame (`[person][frame]`): person `p` plays clip
/// `p % clips.len()` from [`STARTS`]`[p]`, turned a little at random,
/// started at a random point and played forwards and backwards so it never
/// jumps.
pub fn people_over_time(
    clips: &[Vec<Joints>],
    frames: usize,
    persons: usize,
    rng: &mut StdRng,
) -> Result<Vec<Vec<Joints>>, DemoError> {
    people_from(clips, &STARTS, frames, persons, rng)
}

/// [`people_over_time`] from `starts` in place of [`STARTS`].
pub fn people_from(
    clips: &[Vec<Joints>],
    starts: &[(f64, f64, f64)],
    frames: usize,
    persons: usize,
    rng: &mut StdRng,
) -> Result<Vec<Vec<Joints>>, DemoError> {
    if clips.is_empty() {
        return Err(DemoError::NoClips);
    }
    if persons == 0 || persons > starts.len() {
        return Err(DemoError::Persons(persons));
    }
    let mut out = Vec::with_capacity(persons);
    for (p, &(x, y, yaw)) in starts.iter().enumerate().take(persons) {
        let clip = &clips[p % clips.len()];
        let placed = place_motion(clip, yaw + rng.random_range(-0.3..0.3), x, y);
        if placed.len() < 2 {
            return Err(DemoError::EmptyClip(format!("{}", p % clips.len())));
        }
        let period = 2 * (placed.len() - 1);
        let offset = rng.random_range(0..period);
        out.push(
            (0..frames)
                .map(|t| {
                    let i = (offset + t) % period;
                    placed[if i < placed.len() { i } else { period - i }]
                })
                .collect(),
        );
    }
    Ok(out)
}

/// The demo's scene: the truth and what the cameras see, per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoScene {
    /// `[frame][person]`.
    pub truth: Vec<Vec<Joints>>,
    /// Frame `t` is numbered `t`.
    pub detections: Vec<Frame>,
}

/// `frames` frames of `persons` people moving with `clips` on `rig`, seen
/// with 1 px noise and the training's detector failures (missed joints and
/// people, left/right swaps, false positives); seeded by `seed`.
pub fn scene(
    rig: &Rig,
    clips: &[Vec<Joints>],
    frames: usize,
    persons: usize,
    seed: u64,
) -> Result<DemoScene, DemoError> {
    scene_with(rig, clips, &STARTS, &SceneConfig::default(), frames, persons, seed)
}

/// [`scene`] with people starting at `starts` (as [`STARTS`]: floor mm and
/// heading) and seen as `observation` says, for a rig other than Shelf or a
/// detector other than the training's.
pub fn scene_with(
    rig: &Rig,
    clips: &[Vec<Joints>],
    starts: &[(f64, f64, f64)],
    observation: &SceneConfig,
    frames: usize,
    persons: usize,
    seed: u64,
) -> Result<DemoScene, DemoError> {
    let mut rng = StdRng::seed_from_u64(seed);
    let tracks = people_from(clips, starts, frames, persons, &mut rng)?;
    let truth: Vec<Vec<Joints>> =
        (0..frames).map(|t| tracks.iter().map(|p| p[t]).collect()).collect();
    let detections = truth
        .iter()
        .enumerate()
        .map(|(t, people)| observe_scene(rig, people, observation, t as u64, &mut rng).frame)
        .collect();
    Ok(DemoScene { truth, detections })
}

/// The release's Shelf capture area, which [`STARTS`] lie in: x, y ranges, mm.
const SHELF_AREA: [[f64; 2]; 2] = [[-1000.0, 2000.0], [-1600.0, 1600.0]];

/// [`STARTS`] moved from Shelf's capture area into the middle 60 % of
/// `region` (each axis scaled to fit), headings kept: the same layout of
/// people on any rig's floor, with room to walk.
pub fn starts_in(region: &sweeppose_core::synth::scene::GroundRegion) -> Vec<(f64, f64, f64)> {
    let map = |v: f64, from: [f64; 2], to: [f64; 2]| {
        let u = (v - from[0]) / (from[1] - from[0]);
        let (lo, hi) = (to[0] + 0.2 * (to[1] - to[0]), to[1] - 0.2 * (to[1] - to[0]));
        lo + u * (hi - lo)
    };
    STARTS
        .iter()
        .map(|&(x, y, yaw)| (map(x, SHELF_AREA[0], region.x), map(y, SHELF_AREA[1], region.y), yaw))
        .collect()
}

/// One method's row of the demo table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DemoRow {
    pub method: String,
    /// Of the people found, mm.
    pub mpjpe_mm: f64,
    pub pcp_percent: f64,
    /// People with a pose within [`crate::synthetic::MATCH_MM`], percent.
    pub found_percent: f64,
    pub ghosts_per_frame: f64,
    pub frames_per_second: f64,
}

impl DemoRow {
    /// Scores `poses` (one frame each) against the scene's truth; they took
    /// `seconds`.
    pub fn new(method: String, scene: &DemoScene, poses: &[Frame3d], seconds: f64) -> Self {
        let mut score = SyntheticScore::default();
        for (f, people) in poses.iter().zip(&scene.truth) {
            score.add_frame(people, &f.poses);
        }
        DemoRow {
            method,
            mpjpe_mm: score.mpjpe_mm(),
            pcp_percent: score.pcp_percent(),
            found_percent: 100.0 * score.recall(),
            ghosts_per_frame: score.ghosts_per_frame(),
            frames_per_second: scene.truth.len() as f64 / seconds.max(1e-9),
        }
    }
}

/// The result of `sweeppose demo`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DemoReport {
    pub frames: usize,
    pub persons: usize,
    pub cameras: usize,
    pub rows: Vec<DemoRow>,
}

impl crate::report::Report for DemoReport {
    fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| method | MPJPE (mm) | PCP (%) | people found | ghosts per frame | frames/s |\n|---|---:|---:|---:|---:|---:|\n",
        );
        for r in &self.rows {
            s.push_str(&format!(
                "| {} | {:.1} | {:.1} | {:.1} % | {:.2} | {:.0} |\n",
                r.method,
                r.mpjpe_mm,
                r.pcp_percent,
                r.found_percent,
                r.ghosts_per_frame,
                r.frames_per_second
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Report;
    use sweeppose_core::pose::{Keypoint3d, Pose3d};
    use sweeppose_core::test_support::{shelf_people, shelf_rig};

    /// Two short "clips": the test people walking 10 mm a frame along x.
    fn clips() -> Vec<Vec<Joints>> {
        shelf_people()
            .into_iter()
            .take(2)
            .map(|p| {
                (0..20)
                    .map(|t| p.map(|q| q + nalgebra::Vector3::new(10.0 * t as f64, 0.0, 0.0)))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn people_move_smoothly_from_their_starts() {
        let mut rng = StdRng::seed_from_u64(1);
        let tracks = people_over_time(&clips(), 50, 3, &mut rng).expect("tracks");
        assert_eq!(tracks.len(), 3);
        for (p, track) in tracks.iter().enumerate() {
            assert_eq!(track.len(), 50);
            let hips = |j: &Joints| (j[11].coords + j[12].coords) / 2.0;
            // Within one clip length of the start, and never a jump (the
            // clip plays back and forth: 10 mm a frame at most).
            let start = nalgebra::Vector2::new(STARTS[p].0, STARTS[p].1);
            assert!(track.iter().all(|j| (hips(j).xy() - start).norm() < 250.0));
            assert!(track.windows(2).all(|w| (hips(&w[1]) - hips(&w[0])).norm() < 10.0 + 1e-9));
        }
        let mut rng = StdRng::seed_from_u64(1);
        assert_eq!(people_over_time(&clips(), 50, 3, &mut rng).expect("tracks"), tracks);
        assert!(matches!(people_over_time(&clips(), 5, 7, &mut rng), Err(DemoError::Persons(7))));
        assert!(matches!(people_over_time(&[], 5, 1, &mut rng), Err(DemoError::NoClips)));
    }

    #[test]
    fn a_scene_is_seeded_and_the_truth_scores_perfectly() {
        let rig = shelf_rig();
        let s = scene(&rig, &clips(), 4, 2, 9).expect("scene");
        assert_eq!(s, scene(&rig, &clips(), 4, 2, 9).expect("scene"));
        assert_eq!((s.truth.len(), s.detections.len()), (4, 4));
        assert!(s.truth.iter().all(|people| people.len() == 2));
        assert!(s.detections.iter().enumerate().all(|(t, f)| f.number == t as u64));
        let exact: Vec<Frame3d> = s
            .truth
            .iter()
            .enumerate()
            .map(|(t, people)| Frame3d {
                number: t as u64,
                poses: people
                    .iter()
                    .map(|j| Pose3d {
                        keypoints: j
                            .iter()
                            .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 1.0 })
                            .collect(),
                        score: 1.0,
                        track_id: None,
                    })
                    .collect(),
            })
            .collect();
        let row = DemoRow::new("truth".into(), &s, &exact, 0.5);
        assert_eq!((row.mpjpe_mm, row.pcp_percent, row.found_percent), (0.0, 100.0, 100.0));
        assert_eq!((row.ghosts_per_frame, row.frames_per_second), (0.0, 8.0));
        let none = DemoRow::new("nothing".into(), &s, &[], 1.0);
        assert!(none.mpjpe_mm.is_nan());
        let report = DemoReport { frames: 4, persons: 2, cameras: 5, rows: vec![row, none] };
        let md = report.to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[2], "| truth | 0.0 | 100.0 | 100.0 % | 0.00 | 8 |");
        assert_eq!(lines[3], "| nothing | NaN | 0.0 | 0.0 % | 0.00 | 4 |");
        let json = serde_json::to_value(&report).expect("json");
        assert_eq!(json["rows"][1]["mpjpe_mm"], serde_json::Value::Null);
    }

    #[test]
    fn the_shipped_clip_reads_at_the_demo_rate() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo/13_11.bvh");
        let text = std::fs::read_to_string(&path).expect("the demo clip");
        let poses = clip_poses("13_11.bvh", &text).expect("poses");
        let motion =
            bvh::to_motion(&path, &bvh::parse(&path, &text).expect("bvh")).expect("motion");
        assert_eq!(poses.len(), motion.frames.len().div_ceil(CLIP_STRIDE));
        assert_eq!(poses[1], motion.frames[CLIP_STRIDE]);
        let cut = text.find("MOTION").expect("motion section");
        assert!(clip_poses("13_11.bvh", &text[..cut]).is_err());
    }
}
