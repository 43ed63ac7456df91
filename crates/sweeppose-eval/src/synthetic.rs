//! Synthetic test sets: scenes of held-out MoCap people placed in a rig, with
//! exact 3D truth, and the scores of a method's poses against that truth.
//!
//! The scenes follow the training rules (`synth::scene`) but come from their
//! own seed stream, so a test set never repeats a training scene even when
//! the pools overlap. Scoring matches predictions to people one to one,
//! nearest first by COCO-17 MPJPE, within 500 mm; what is left over on
//! either side is a miss or a ghost. PCP uses the 10 TUM-14 parts with the
//! Shelf head rule on both sides (truth and prediction are both COCO-17).

use crate::pcp::{ActorScore, correct_parts, to_tum14};
use rand::SeedableRng;
use rand::rngs::StdRng;
use sweeppose_core::estimate::{DepthReader, Estimator, Workspace};
use sweeppose_core::pose::{Frame, Joints, Pose3d, joint_errors_mm, mpjpe_mm};
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::{HeadRule, coco17_to_tum14};
use sweeppose_core::synth::person_depth;
use sweeppose_core::synth::scene::{
    SceneConfig, derive_ground_region, observe_scene, sample_people,
};

/// A pose farther than this (mean per-joint, mm) from a person is not theirs.
pub const MATCH_MM: f64 = 500.0;

/// One test frame: the detections the cameras give and the people in 3D.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticFrame {
    pub frame: Frame,
    pub people: Vec<Joints>,
    /// Per camera and detection: the person it shows (`None`: a false positive).
    pub who: Vec<Vec<Option<usize>>>,
}

/// Why a test set cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SyntheticError {
    #[error("the pose pool is empty: no MoCap pose to place in scenes")]
    EmptyPool,
    #[error("no floor area is seen by two cameras of this rig")]
    NoGroundRegion,
}

/// `frames` scenes on `rig`, people drawn from `pool` (seeded: the same
/// arguments give the same set).
pub fn test_set(
    rig: &Rig,
    pool: &[Joints],
    scene: &SceneConfig,
    frames: usize,
    seed: u64,
) -> Result<Vec<SyntheticFrame>, SyntheticError> {
    if pool.is_empty() {
        return Err(SyntheticError::EmptyPool);
    }
    let region = match scene.region {
        Some(r) => r,
        None => derive_ground_region(rig).ok_or(SyntheticError::NoGroundRegion)?,
    };
    // A stream of its own: training draws from seed-derived streams too.
    let mut rng = StdRng::seed_from_u64(seed ^ 0x07E5_75E7_u64.rotate_left(29));
    let mut out = Vec::with_capacity(frames);
    let mut failures = 0;
    while out.len() < frames {
        let people = sample_people(rig, pool, &region, scene, &mut rng);
        if people.is_empty() {
            failures += 1;
            if failures > 100 {
                return Err(SyntheticError::NoGroundRegion);
            }
            continue;
        }
        let observed = observe_scene(rig, &people, scene, out.len() as u64, &mut rng);
        out.push(SyntheticFrame { frame: observed.frame, people, who: observed.who });
    }
    Ok(out)
}

/// Scores accumulated over frames.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticScore {
    /// True people seen.
    pub people: usize,
    /// People with a pose within [`MATCH_MM`].
    pub found: usize,
    /// Sum over found people of their MPJPE, mm.
    pub mpjpe_sum: f64,
    /// Per COCO-17 joint, the sum of errors over found people, mm.
    pub joint_sums: [f64; 17],
    /// Poses matched to nobody.
    pub ghosts: usize,
    pub frames: usize,
    /// PCP over all people as one actor.
    pub pcp: ActorScore,
}

impl Default for SyntheticScore {
    fn default() -> Self {
        SyntheticScore {
            people: 0,
            found: 0,
            mpjpe_sum: 0.0,
            joint_sums: [0.0; 17],
            ghosts: 0,
            frames: 0,
            pcp: ActorScore::default(),
        }
    }
}

impl SyntheticScore {
    /// Adds one frame: `people` the truth, `poses` a method's fused poses.
    pub fn add_frame(&mut self, people: &[Joints], poses: &[Pose3d]) {
        self.frames += 1;
        self.people += people.len();
        let poses: Vec<&Pose3d> = poses.iter().filter(|p| p.keypoints.len() == 17).collect();
        let mut pairs: Vec<(f64, usize, usize, [f64; 17])> = Vec::new();
        for (i, t) in people.iter().enumerate() {
            for (j, p) in poses.iter().enumerate() {
                let mean = mpjpe_mm(t, p);
                if mean < MATCH_MM {
                    pairs.push((mean, i, j, joint_errors_mm(t, p)));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut person_taken = vec![false; people.len()];
        let mut pose_taken = vec![false; poses.len()];
        for (mean, i, j, e) in pairs {
            if person_taken[i] || pose_taken[j] {
                continue;
            }
            person_taken[i] = true;
            pose_taken[j] = true;
            self.found += 1;
            self.mpjpe_sum += mean;
            for (s, x) in self.joint_sums.iter_mut().zip(e) {
                *s += x;
            }
            let gt = coco17_to_tum14(&people[i].map(|p| [p.x, p.y, p.z]), HeadRule::Shelf);
            let pred = to_tum14(poses[j], HeadRule::Shelf);
            self.add_parts(Some(correct_parts(&pred, &gt)));
        }
        for _ in person_taken.iter().filter(|t| !**t) {
            self.add_parts(None);
        }
        self.ghosts += pose_taken.iter().filter(|t| !**t).count();
    }

    fn add_parts(&mut self, correct: Option<[bool; 10]>) {
        self.pcp.frames += 1;
        for (k, part) in self.pcp.parts.iter_mut().enumerate() {
            part.1 += 1;
            if correct.is_some_and(|c| c[k]) {
                part.0 += 1;
            }
        }
    }

    /// Mean per-joint error of the found people, mm (NaN if none was found).
    pub fn mpjpe_mm(&self) -> f64 {
        if self.found == 0 { f64::NAN } else { self.mpjpe_sum / self.found as f64 }
    }

    /// Share of people found within [`MATCH_MM`].
    pub fn recall(&self) -> f64 {
        if self.people == 0 { 0.0 } else { self.found as f64 / self.people as f64 }
    }

    /// Ghost poses per frame.
    pub fn ghosts_per_frame(&self) -> f64 {
        if self.frames == 0 { 0.0 } else { self.ghosts as f64 / self.frames as f64 }
    }

    /// PCP over all parts and people, percent.
    pub fn pcp_percent(&self) -> f64 {
        100.0 * self.pcp.pcp()
    }
}

/// One kernel's scores after fusion.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KernelScore {
    pub kernel: String,
    pub mpjpe_mm: f64,
    pub pcp_percent: f64,
}

/// The per-view joint moves from the base kernel to the other, and both
/// kernels' scores.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KernelComparison {
    pub base: KernelScore,
    pub other: KernelScore,
    /// Per-view joints compared (those the base kernel found).
    pub joints: usize,
    pub mean_move_mm: f64,
    pub p99_move_mm: f64,
    pub p999_move_mm: f64,
    pub max_move_mm: f64,
    /// Joints that moved more than `kernels::NOTABLE_MOVE_MM`, and their
    /// share in percent.
    pub over_half_mm: usize,
    pub over_half_mm_percent: f64,
}

/// The result of `eval synthetic`: one method's scores on one rig's test
/// set, and optionally how far another engine kernel moves its joints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SyntheticResult {
    /// The rig as [`crate::scenes::SceneOptions::rig_name`] names it.
    pub rig: String,
    pub method: String,
    pub frames: usize,
    /// True people over all frames.
    pub people: usize,
    /// Mean per-joint error of the people found, mm.
    pub mpjpe_mm: f64,
    /// People with a pose within [`MATCH_MM`], percent.
    pub found_percent: f64,
    pub pcp_percent: f64,
    pub ghosts_per_frame: f64,
    pub frames_per_second: f64,
    /// `--compare-kernel`: the other kernel against this run's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kernels: Option<KernelComparison>,
}

impl SyntheticResult {
    /// The row of `score`, measured in `seconds` of wall time.
    pub fn new(rig: String, method: String, score: &SyntheticScore, seconds: f64) -> Self {
        SyntheticResult {
            rig,
            method,
            frames: score.frames,
            people: score.people,
            mpjpe_mm: score.mpjpe_mm(),
            found_percent: 100.0 * score.recall(),
            pcp_percent: score.pcp_percent(),
            ghosts_per_frame: score.ghosts_per_frame(),
            frames_per_second: score.frames as f64 / seconds.max(1e-9),
            kernels: None,
        }
    }
}

impl crate::report::Report for SyntheticResult {
    fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| rig | method | frames | people | MPJPE (mm) | found within 500 mm | PCP (%) | ghosts per frame | frames/s |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.1} | {:.1} % | {:.1} | {:.2} | {:.1} |\n",
            self.rig,
            self.method,
            self.frames,
            self.people,
            self.mpjpe_mm,
            self.found_percent,
            self.pcp_percent,
            self.ghosts_per_frame,
            self.frames_per_second
        ));
        if let Some(k) = &self.kernels {
            s.push('\n');
            s.push_str(&k.to_markdown());
        }
        s
    }
}

/// The observation model of the test sets: `noise_px` of 2D noise, and with
/// `detector_failures` the training's missed joints and people, swaps and
/// false positives (without, none of them).
pub fn observation(noise_px: f64, detector_failures: bool) -> SceneConfig {
    let base = if detector_failures {
        SceneConfig::default()
    } else {
        SceneConfig {
            missed_joint_rate: 0.0,
            missed_person_rate: 0.0,
            swap_rate: 0.0,
            false_positives: 0.0,
            ..SceneConfig::default()
        }
    };
    SceneConfig { noise_px, ..base }
}

/// How far the first stage's person depth lands from the truth (camera z
/// of the hips' midpoint, as training defines it), in mm, for every
/// detection of a real person in `set`; false positives have no truth and
/// are left out.
pub fn person_depth_errors<R: DepthReader + Sync>(
    estimator: &Estimator<R>,
    set: &[SyntheticFrame],
) -> Vec<f64> {
    use rayon::prelude::*;
    let rig = estimator.rig();
    let per_frame: Vec<Vec<f64>> = set
        .par_iter()
        .map_init(Workspace::default, |ws, f| {
            estimator
                .person_depths(&f.frame, ws)
                .into_iter()
                .filter_map(|d| {
                    let who = f.who.get(d.camera)?.get(d.detection).copied().flatten()?;
                    let truth = person_depth(rig, d.camera, &f.people[who]);
                    Some((d.depth_mm - truth).abs())
                })
                .collect()
        })
        .collect();
    per_frame.concat()
}

/// The fraction of `errors` at or below `threshold` (0 when there are none).
pub fn recall_at(errors: &[f64], threshold: f64) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    errors.iter().filter(|&&e| e <= threshold).count() as f64 / errors.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::pose::Keypoint3d;
    use sweeppose_core::test_support::{shelf_people, shelf_rig};

    fn as_pose(j: &Joints, shift: f64) -> Pose3d {
        Pose3d {
            keypoints: j
                .iter()
                .map(|p| Keypoint3d { x: p.x + shift, y: p.y, z: p.z, confidence: 1.0 })
                .collect(),
            score: 1.0,
            track_id: None,
        }
    }

    #[test]
    fn one_to_one_matching_counts_misses_and_ghosts() {
        let people = shelf_people();
        // Person 0 exact, person 1 off by 30 mm, person 2 missed; a ghost far off
        // and a duplicate of person 0 (only one of the two may count).
        let poses = vec![
            as_pose(&people[0], 0.0),
            as_pose(&people[0], 5.0),
            as_pose(&people[1], 30.0),
            as_pose(&people[2], 5000.0),
        ];
        let mut s = SyntheticScore::default();
        s.add_frame(&people[..3], &poses);
        assert_eq!((s.people, s.found, s.ghosts), (3, 2, 2));
        assert!((s.mpjpe_mm() - 15.0).abs() < 1e-9);
        assert!((s.recall() - 2.0 / 3.0).abs() < 1e-12);
        // Two people with every part right, one with none.
        assert!((s.pcp_percent() - 200.0 / 3.0).abs() < 1e-9);
        assert!((s.joint_sums[5] - 30.0).abs() < 1e-9);
    }

    #[test]
    fn test_sets_are_seeded_and_hold_people() {
        let rig = shelf_rig();
        let pool = shelf_people();
        let scene = SceneConfig { persons: [2, 3], ..SceneConfig::default() };
        let a = test_set(&rig, &pool, &scene, 4, 7).expect("set");
        let b = test_set(&rig, &pool, &scene, 4, 7).expect("set");
        assert_eq!(a, b);
        assert_eq!(a.len(), 4);
        assert!(a.iter().all(|f| !f.people.is_empty() && f.frame.views.len() == rig.len()));
        assert_eq!(test_set(&rig, &[], &scene, 4, 7), Err(SyntheticError::EmptyPool));
    }

    #[test]
    fn recall_counts_errors_at_or_below_the_threshold() {
        let errors = [10.0, 50.0, 50.0, 120.0];
        assert_eq!(recall_at(&errors, 49.9), 0.25);
        assert_eq!(recall_at(&errors, 50.0), 0.75);
        assert_eq!(recall_at(&errors, 1000.0), 1.0);
        assert_eq!(recall_at(&[], 50.0), 0.0);
    }

    /// Learning-free person depths of clean scenes mostly land within about
    /// a plane of the truth (Shelf planes are ~120 mm apart; a flat pose is
    /// a coarse reading, which is why PoseNet exists), and false positives
    /// are left out.
    #[test]
    fn person_depth_errors_cover_real_people_only() {
        use sweeppose_core::config::SweepConfig;
        use sweeppose_core::estimate::LearningFree;
        let rig = shelf_rig();
        let pool = shelf_people();
        let clean = SceneConfig {
            persons: [2, 3],
            missed_joint_rate: 0.0,
            missed_person_rate: 0.0,
            swap_rate: 0.0,
            false_positives: 0.0,
            ..SceneConfig::default()
        };
        let set = test_set(&rig, &pool, &clean, 6, 3).expect("set");
        let est = Estimator::new(&rig, SweepConfig::default(), LearningFree).expect("overlap");
        let errors = person_depth_errors(&est, &set);
        let detections: usize = set.iter().flat_map(|f| &f.who).flatten().count();
        assert_eq!(errors.len(), detections);
        assert!(recall_at(&errors, 150.0) > 0.5, "{errors:?}");

        let mut with_ghosts = set.clone();
        let ghost = with_ghosts[0].frame.views[0][0].clone();
        with_ghosts[0].frame.views[0].push(ghost);
        with_ghosts[0].who[0].push(None);
        assert_eq!(person_depth_errors(&est, &with_ghosts).len(), detections);
    }
}
