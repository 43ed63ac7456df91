//! Training data: batches of score volumes with their ground-truth depths,
//! made on the fly from synthetic scenes (PAPER-NOTES §7).
//!
//! Each scene is drawn for a rig (a fixed one, or a fresh random rig every
//! few scenes for a generic model), seen by all its cameras with noise and
//! detector failures; one camera at random is the target view and each real
//! person detected there is one batch item. False positives are never
//! targets, only distractors in the reference views. The person-level volume
//! spans the target camera's planes; the joint-level volume is built around
//! the **ground-truth** person depth, as in the release, so stage 2 learns
//! independently of stage 1. Items whose true depth lies outside the planes
//! are skipped (nothing could predict them); joints whose relative depth lies
//! outside `±relative_range_mm`, or that were not detected, get weight 0.
//!
//! Every batch is a pure function of (seed, step), so a resumed run sees the
//! same data as an uninterrupted one.

use super::step::Batch;
use nalgebra::Point3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sweeppose_core::config::SweepConfig;
use sweeppose_core::estimate::EstimateError;
use sweeppose_core::pose::Joints;
use sweeppose_core::rig::Rig;
use sweeppose_core::skeleton::coco;
use sweeppose_core::sweep::planes::{check_depth_range, person_planes};
use sweeppose_core::sweep::{Planes, ReferenceView, SweepParams, Sweeper};
use sweeppose_core::synth::person_depth;
use sweeppose_core::synth::rigs::{RandomRigConfig, random_rig};
use sweeppose_core::synth::scene::{
    GroundRegion, SceneConfig, derive_ground_region, observe_scene, sample_people,
};

/// Where scenes are staged.
#[derive(Debug, Clone)]
pub enum RigSource {
    /// One rig (a rig-specific model).
    Fixed(Rig),
    /// Random rigs (a generic model).
    Random(RandomRigConfig),
}

/// A rig with what the data pipeline derives from it once.
#[derive(Debug, Clone)]
pub struct Stage {
    pub rig: Rig,
    pub region: GroundRegion,
    /// Person-level planes per camera.
    pub planes: Vec<Planes>,
}

/// Why a rig cannot host training scenes.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("no floor area is seen by two cameras of this rig")]
    NoGround,
    /// The person planes cannot be set up (no shared view, a bad range),
    /// as inference would refuse them.
    #[error(transparent)]
    Planes(#[from] EstimateError),
    #[error("the rig has fewer than 2 cameras")]
    TooFewCameras,
}

impl Stage {
    /// Derives the ground region and the person planes of every camera, by
    /// inference's constructor ([`person_planes`]: the config's range, else one
    /// derived per camera, checked).
    pub fn new(
        rig: Rig,
        region: Option<GroundRegion>,
        config: &SweepConfig,
    ) -> Result<Self, StageError> {
        if rig.len() < 2 {
            return Err(StageError::TooFewCameras);
        }
        let region = match region {
            Some(r) => r,
            None => derive_ground_region(&rig).ok_or(StageError::NoGround)?,
        };
        let planes = person_planes(&rig, config)?;
        Ok(Stage { rig, region, planes })
    }
}

/// Makes training and validation batches.
pub struct BatchMaker {
    pub sweep: SweepConfig,
    pub scene: SceneConfig,
    pub rigs: RigSource,
    /// Scenes staged on one random rig before drawing the next.
    pub scenes_per_random_rig: usize,
    fixed: Option<Stage>,
}

/// A random 64-bit stream id for (seed, step), so batches do not depend on
/// the steps before them.
fn stream(seed: u64, step: u64) -> u64 {
    let mut z = seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl BatchMaker {
    pub fn new(
        sweep: SweepConfig,
        scene: SceneConfig,
        rigs: RigSource,
    ) -> Result<Self, StageError> {
        // A configured range is the same for every rig: refuse a bad one here,
        // before random rigs are drawn in vain.
        if let Some([lo, hi]) = sweep.depth_range_mm {
            check_depth_range(lo, hi)?;
        }
        let fixed = match &rigs {
            RigSource::Fixed(rig) => Some(Stage::new(rig.clone(), scene.region, &sweep)?),
            RigSource::Random(_) => None,
        };
        Ok(BatchMaker { sweep, scene, rigs, scenes_per_random_rig: 8, fixed })
    }

    fn random_stage(&self, config: &RandomRigConfig, rng: &mut StdRng) -> Stage {
        // A random rig may (rarely) have no overlap; draw until one works (a
        // configured range was checked in `new`).
        loop {
            let rig = random_rig(config, rng);
            if let Ok(stage) = Stage::new(rig, None, &self.sweep) {
                return stage;
            }
        }
    }

    /// The batch of `step`: `size` target poses drawn from `pool`.
    pub fn batch(&self, pool: &[Joints], seed: u64, step: u64, size: usize) -> Batch {
        let mut rng = StdRng::seed_from_u64(stream(seed, step));
        let (j, d, d_rel) = (17, self.sweep.depth_planes, self.sweep.relative_planes);
        let mut b = Batch {
            batch: 0,
            joints: j,
            person_planes: d,
            person_volumes: Vec::with_capacity(size * j * d),
            person_target: Vec::with_capacity(size),
            person_step_mm: Vec::with_capacity(size),
            relative_planes: d_rel,
            relative_volumes: Vec::with_capacity(size * j * d_rel),
            relative_target: Vec::with_capacity(size * j),
            relative_step_mm: Planes::relative(0.0, self.sweep.relative_range_mm, d_rel).step_mm()
                as f32,
            relative_weight: Vec::with_capacity(size * j),
        };
        let person = self.params(self.sweep.pose_sigma);
        let joint = self.params(self.sweep.joint_sigma);
        let mut sweeper = Sweeper::new();
        let mut depths = Vec::new();
        let mut random: Option<Stage> = None;
        let mut scenes = 0usize;
        while b.batch < size {
            if let RigSource::Random(config) = &self.rigs
                && (random.is_none() || scenes.is_multiple_of(self.scenes_per_random_rig.max(1)))
            {
                random = Some(self.random_stage(config, &mut rng));
            }
            let stage =
                self.fixed.as_ref().or(random.as_ref()).expect("a fixed or random stage exists");
            scenes += 1;
            let people = sample_people(&stage.rig, pool, &stage.region, &self.scene, &mut rng);
            if people.is_empty() {
                continue;
            }
            let scene = observe_scene(&stage.rig, &people, &self.scene, 0, &mut rng);
            let t = rng.random_range(0..stage.rig.len());
            let target = &stage.rig.cameras[t];
            let refs: Vec<ReferenceView<'_>> = scene
                .frame
                .views
                .iter()
                .enumerate()
                .filter(|(v, _)| *v != t)
                .map(|(v, poses)| ReferenceView { camera: &stage.rig.cameras[v], poses })
                .collect();
            for (n, pose) in scene.frame.views[t].iter().enumerate() {
                if b.batch == size {
                    break;
                }
                let Some(who) = scene.who[t][n] else { continue };
                let truth = &people[who];
                let gt = person_depth(&stage.rig, t, truth);
                let planes = stage.planes[t];
                let index = planes.index_of(gt);
                if !(0.0..=(d - 1) as f64).contains(&index) {
                    continue;
                }
                stage.planes[t].fill(&mut depths);
                let start = b.person_volumes.len();
                b.person_volumes.resize(start + j * d, 0.0);
                sweeper.score_volume(
                    target,
                    pose,
                    &refs,
                    &depths,
                    &person,
                    &mut b.person_volumes[start..],
                );
                b.person_target.push(index as f32);
                b.person_step_mm.push(planes.step_mm() as f32);

                let rel = Planes::relative(gt, self.sweep.relative_range_mm, d_rel);
                rel.fill(&mut depths);
                let start = b.relative_volumes.len();
                b.relative_volumes.resize(start + j * d_rel, 0.0);
                sweeper.score_volume(
                    target,
                    pose,
                    &refs,
                    &depths,
                    &joint,
                    &mut b.relative_volumes[start..],
                );
                for (k, x) in truth.iter().enumerate() {
                    let z = target.camera_from_world(x).z;
                    let ri = rel.index_of(z);
                    let inside = (0.0..=(d_rel - 1) as f64).contains(&ri);
                    let c = pose.keypoints[k].confidence;
                    b.relative_target.push(ri.clamp(0.0, (d_rel - 1) as f64) as f32);
                    b.relative_weight.push(if inside { c as f32 } else { 0.0 });
                }
                b.batch += 1;
            }
        }
        b
    }

    fn params(&self, sigma: f64) -> SweepParams {
        SweepParams {
            sigma,
            sigma_unit: self.sweep.sigma_unit,
            score_function: self.sweep.score_function,
            matching: self.sweep.matching,
            undistortion: sweeppose_core::camera::Undistortion::Exact,
            simd: sweeppose_core::sweep::Simd::best(),
        }
    }

    /// A fixed validation set: `frames` scenes with their people, drawn
    /// from `pool` with its own seed (the same for every step of a run).
    pub fn validation_set(
        &self,
        pool: &[Joints],
        seed: u64,
        frames: usize,
    ) -> Vec<(Rig, sweeppose_core::pose::Frame, Vec<Joints>)> {
        let mut rng = StdRng::seed_from_u64(stream(seed ^ 0x005E_ED0F_7A11, u64::MAX));
        let mut out = Vec::with_capacity(frames);
        let mut stage = self.fixed.clone();
        while out.len() < frames {
            if let RigSource::Random(config) = &self.rigs {
                stage = Some(self.random_stage(config, &mut rng));
            }
            let Some(s) = stage.as_ref() else { break };
            let people = sample_people(&s.rig, pool, &s.region, &self.scene, &mut rng);
            if people.is_empty() {
                continue;
            }
            let scene = observe_scene(&s.rig, &people, &self.scene, out.len() as u64, &mut rng);
            out.push((s.rig.clone(), scene.frame, people));
        }
        out
    }
}

/// Hip centre of a pose (for matching fused poses to ground truth).
pub fn hips(j: &Joints) -> Point3<f64> {
    Point3::from((j[coco::LEFT_HIP].coords + j[coco::RIGHT_HIP].coords) / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::synth::figure::Figure;
    use sweeppose_core::test_support::shelf_rig;

    fn pool() -> Vec<Joints> {
        (0..8)
            .map(|i| {
                Figure { arm_raise: 0.2 * i as f64, ..Figure::standing(0.0, 0.0, 0.0) }.joints()
            })
            .collect()
    }

    #[test]
    fn batches_are_deterministic_and_well_formed() {
        let sweep = SweepConfig { depth_range_mm: Some([1000.0, 8000.0]), ..Default::default() };
        let maker =
            BatchMaker::new(sweep, SceneConfig::default(), RigSource::Fixed(shelf_rig())).unwrap();
        let a = maker.batch(&pool(), 1, 5, 16);
        let b = maker.batch(&pool(), 1, 5, 16);
        assert_eq!(a.person_volumes, b.person_volumes);
        assert_eq!(a.batch, 16);
        assert_eq!(a.person_volumes.len(), 16 * 17 * 64);
        assert_eq!(a.relative_weight.len(), 16 * 17);
        let c = maker.batch(&pool(), 1, 6, 16);
        assert_ne!(a.person_target, c.person_target, "another step, other scenes");
        // The person volume peaks near the target: the sweep and the labels agree.
        let mut close = 0;
        for i in 0..a.batch {
            let v = &a.person_volumes[i * 17 * 64..(i + 1) * 17 * 64];
            let hips: Vec<f32> = (0..64).map(|p| v[11 * 64 + p] + v[12 * 64 + p]).collect();
            let peak = sweeppose_core::softargmax::argmax_refined(&hips).0;
            if (peak - f64::from(a.person_target[i])).abs() <= 1.5 {
                close += 1;
            }
        }
        assert!(close * 10 >= a.batch * 8, "{close} of {} items peak at their label", a.batch);
        // Relative targets: near the middle for hips (the person depth is theirs).
        let mid = (64 - 1) as f32 / 2.0;
        for i in 0..a.batch {
            let l = a.relative_target[i * 17 + 11];
            let r = a.relative_target[i * 17 + 12];
            assert!(((l + r) / 2.0 - mid).abs() < 0.01, "{l} {r}");
        }
    }

    #[test]
    fn random_rigs_make_batches_too() {
        let maker = BatchMaker::new(
            SweepConfig::default(),
            SceneConfig::default(),
            RigSource::Random(RandomRigConfig::default()),
        )
        .unwrap();
        let b = maker.batch(&pool(), 3, 0, 8);
        assert_eq!(b.batch, 8);
        assert!(b.person_step_mm.iter().all(|&s| s > 0.0));
        let val = maker.validation_set(&pool(), 3, 3);
        assert_eq!(val.len(), 3);
    }

    #[test]
    fn a_bad_depth_range_is_refused_as_inference_refuses_it() {
        let bad = SweepConfig { depth_range_mm: Some([8000.0, 1000.0]), ..Default::default() };
        for rigs in [RigSource::Fixed(shelf_rig()), RigSource::Random(RandomRigConfig::default())] {
            let err = BatchMaker::new(bad.clone(), SceneConfig::default(), rigs)
                .err()
                .expect("a bad range is an error");
            assert!(
                matches!(err, StageError::Planes(EstimateError::BadRange(8000.0, 1000.0))),
                "{err}"
            );
            assert!(err.to_string().contains("invalid depth range"), "{err}");
        }
        // The stage's planes are inference's.
        let good = SweepConfig { depth_range_mm: Some([1000.0, 8000.0]), ..Default::default() };
        let stage = Stage::new(shelf_rig(), None, &good).unwrap();
        assert_eq!(stage.planes, person_planes(&shelf_rig(), &good).unwrap());
    }
}
