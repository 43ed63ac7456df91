//! One frame through the method: target views -> score volumes -> depths ->
//! 3D poses -> fusion. On a rig with seed cameras ([`crate::target_views`])
//! the targets run in two passes: the seeds' detections, then those their
//! people do not explain.
//!
//! Depths are read off score volumes by a [`DepthReader`]: the trained
//! networks (`nets`) or [`LearningFree`], which takes the argmax of the fused
//! score volume itself, so that the tool works without a model and tests run
//! without training. All target poses of a frame go to the reader as one
//! batch per level, the shape a network wants.

use crate::camera::Undistortion;
use crate::config::SweepConfig;
use crate::fuse::{ViewPose, fuse};
use crate::pose::{Frame, Frame3d, Keypoint3d, Pose3d};
use crate::retriangulate::ViewAgreement;
use crate::rig::Rig;
use crate::softargmax::argmax_refined;
// Defined where they arise (reading a distribution, making the planes);
// named here, with the estimator they serve.
pub use crate::softargmax::DepthReading;
pub use crate::sweep::planes::EstimateError;
use crate::sweep::planes::person_planes;
use crate::sweep::{Planes, ReferenceView, Simd, SweepParams, Sweeper};
use nalgebra::Point2;
use std::sync::Arc;

/// Turns batches of score volumes into depths.
pub trait DepthReader {
    /// `volumes` is `[B, J, D]`; writes B readings of the person depth.
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    );
    /// `volumes` is `[B, J, D_rel]`; writes B x J readings of the relative depths.
    fn relative_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    );
}

/// A borrowed reader reads as its referent does (one engine, many estimators).
impl<R: DepthReader + ?Sized> DepthReader for &R {
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        (**self).person_depths(volumes, joints, planes, out)
    }
    fn relative_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        (**self).relative_depths(volumes, joints, planes, out)
    }
}

/// The learning-free reader: person depth at the argmax of the joint-summed
/// score volume, each joint's relative depth at the argmax of its row, both
/// refined by a parabola through the peak.
#[derive(Debug, Clone, Copy, Default)]
pub struct LearningFree;

impl DepthReader for LearningFree {
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        out.clear();
        let mut summed = vec![0.0f32; planes];
        for volume in volumes.chunks_exact(joints * planes) {
            summed.fill(0.0);
            for row in volume.chunks_exact(planes) {
                for (s, v) in summed.iter_mut().zip(row) {
                    *s += v;
                }
            }
            let (index, top) = argmax_refined(&summed);
            out.push(DepthReading { index, peak: top / joints as f64 });
        }
    }

    fn relative_depths(
        &self,
        volumes: &[f32],
        _joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        out.clear();
        out.extend(volumes.chunks_exact(planes).map(|row| {
            let (index, peak) = argmax_refined(row);
            DepthReading { index, peak }
        }));
    }
}

/// How far refinement may move a joint, mm: beyond it, the triangulation
/// used a wrong detection, not a better one.
const REFINE_MAX_MOVE_MM: f64 = 200.0;

/// The method, set up for one rig: plane depths per target camera, config,
/// and the depth reader.
pub struct Estimator<R: DepthReader> {
    rig: Arc<Rig>,
    config: SweepConfig,
    reader: R,
    person_planes: Vec<Planes>,
    /// Per target camera, the cameras it sweeps against
    /// ([`crate::reference_views::reference_views`]).
    references: Vec<Vec<bool>>,
    /// Per camera, whether its detections are swept first
    /// ([`crate::target_views::seed_cameras`]).
    seeds: Vec<bool>,
    undistortion: Undistortion,
    simd: Simd,
}

/// What the joint stage does with a target alone in its person
/// ([`crate::joint_views::Choice::Alone`]).
enum Alone<'a> {
    Keep,
    /// Left for later: pushed here.
    Defer(&'a mut Vec<(usize, usize)>),
    Drop,
}

/// One target detection's person depth ([`Estimator::person_depths`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonDepth {
    /// The target view (rig index) and the detection's index in it.
    pub camera: usize,
    pub detection: usize,
    /// Camera z of the person, mm.
    pub depth_mm: f64,
}

/// Per-frame work buffers, reused across frames (one per thread).
#[derive(Default)]
pub struct Workspace {
    /// A sweeper and plane depths per chunk of targets swept in parallel.
    sweepers: Vec<(Sweeper, Vec<f64>)>,
    volumes: Vec<f32>,
    readings: Vec<DepthReading>,
    targets: Vec<(usize, usize)>,
}

impl<R: DepthReader> Estimator<R> {
    /// Sets up the planes: the config's range, else one derived per camera.
    /// The estimator keeps its own copy of the rig (a few cameras).
    pub fn new(rig: &Rig, config: SweepConfig, reader: R) -> Result<Self, EstimateError> {
        Estimator::shared(Arc::new(rig.clone()), config, reader)
    }

    /// [`Estimator::new`] on a rig shared with its caller.
    pub fn shared(rig: Arc<Rig>, config: SweepConfig, reader: R) -> Result<Self, EstimateError> {
        let person_planes = person_planes(&rig, &config)?;
        let references = crate::reference_views::reference_views(&rig, config.reference_views);
        let seeds = crate::target_views::seed_cameras(&rig, config.target_views);
        Ok(Estimator {
            rig,
            config,
            reader,
            person_planes,
            references,
            seeds,
            undistortion: Undistortion::Exact,
            simd: Simd::best(),
        })
    }

    /// Uses the release's one-step undistortion (parity runs).
    pub fn with_undistortion(mut self, undistortion: Undistortion) -> Self {
        self.undistortion = undistortion;
        self
    }

    /// Runs the plane sweep's loops at this vector width (the widest this
    /// CPU has by default; a level it lacks runs portable).
    pub fn with_simd(mut self, simd: Simd) -> Self {
        self.simd = simd;
        self
    }

    /// The person-level planes of each target camera (to print what was used).
    pub fn person_planes(&self) -> &[Planes] {
        &self.person_planes
    }

    pub fn config(&self) -> &SweepConfig {
        &self.config
    }

    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// Per target camera, the cameras it is swept against.
    pub(crate) fn references(&self) -> &[Vec<bool>] {
        &self.references
    }

    /// The depth reader (networks or learning-free).
    pub fn reader(&self) -> &R {
        &self.reader
    }

    fn params(&self, sigma: f64) -> SweepParams {
        SweepParams {
            sigma,
            sigma_unit: self.config.sigma_unit,
            score_function: self.config.score_function,
            matching: self.config.matching,
            undistortion: self.undistortion,
            simd: self.simd,
        }
    }

    /// The person depth (target camera z, mm) of every 2D detection of
    /// every target view: the networks' first stage alone, for measuring it.
    pub fn person_depths(&self, frame: &Frame, ws: &mut Workspace) -> Vec<PersonDepth> {
        self.collect_targets(frame, ws);
        let depths = self.person_stage(frame, ws);
        ws.targets
            .iter()
            .zip(depths)
            .map(|(&(camera, detection), depth_mm)| PersonDepth { camera, detection, depth_mm })
            .collect()
    }

    /// The frame's views that have a camera: views beyond the rig's cameras
    /// belong to none and are ignored.
    fn rig_views<'f>(&self, frame: &'f Frame) -> &'f [Vec<crate::pose::Pose2d>] {
        &frame.views[..frame.views.len().min(self.rig.len())]
    }

    /// Sets `ws.targets` to the (view, detection) pairs to sweep.
    fn collect_targets(&self, frame: &Frame, ws: &mut Workspace) {
        let joints = 17;
        ws.targets.clear();
        for (t, poses) in self.rig_views(frame).iter().enumerate() {
            for (n, pose) in poses.iter().enumerate() {
                if pose.keypoints.len() == joints && pose.present_count() > 0 {
                    ws.targets.push((t, n));
                }
            }
        }
    }

    /// Person depths of `ws.targets`, in their order.
    fn person_stage(&self, frame: &Frame, ws: &mut Workspace) -> Vec<f64> {
        let (joints, d) = (17, self.config.depth_planes);
        let person = self.params(self.config.pose_sigma);
        let person_planes = &self.person_planes;
        self.fill_volumes(frame, ws, d, &person, |t, _, depths| person_planes[t].fill(depths));
        self.reader.person_depths(&ws.volumes, joints, d, &mut ws.readings);
        ws.targets
            .iter()
            .zip(&ws.readings)
            .map(|(&(t, _), r)| self.person_planes[t].depth_at(r.index))
            .collect()
    }

    /// The 3D pose of every 2D detection of every target view; with seed
    /// cameras ([`crate::target_views`]), those of the seeds first, then
    /// those of the other cameras that none of the seeds' people explains,
    /// with the seeds' targets alone in their person (tried again beside
    /// the others: a person the other seeds missed), and targets still alone
    /// then are left out.
    pub fn view_poses(&self, frame: &Frame, ws: &mut Workspace) -> Vec<ViewPose> {
        self.collect_targets(frame, ws);
        if self.seeds.iter().all(|&s| s) {
            return self.poses_of_targets(frame, ws, Alone::Keep);
        }
        let every = std::mem::take(&mut ws.targets);
        ws.targets.extend(every.iter().filter(|&&(t, _)| self.seeds[t]));
        let mut alone = Vec::new();
        let mut poses = self.poses_of_targets(frame, ws, Alone::Defer(&mut alone));
        let explained = crate::target_views::explained(
            &self.rig,
            frame,
            &poses,
            &self.config.fusion,
            REFINE_MAX_MOVE_MM,
        );
        ws.targets.clear();
        ws.targets.extend(every.iter().filter(|&&(t, n)| !self.seeds[t] && !explained[t][n]));
        ws.targets.extend(alone.iter().filter(|&&(t, n)| !explained[t][n]));
        if !ws.targets.is_empty() {
            poses.extend(self.poses_of_targets(frame, ws, Alone::Drop));
        }
        ws.targets = every;
        poses
    }

    /// The 3D pose of each of `ws.targets` (those the joint stage keeps:
    /// [`SweepConfig::joint_views`] and `alone`).
    fn poses_of_targets(
        &self,
        frame: &Frame,
        ws: &mut Workspace,
        mut alone: Alone<'_>,
    ) -> Vec<ViewPose> {
        use crate::joint_views::Choice;
        let (joints, d_rel) = (17, self.config.relative_planes);
        // Stage 1: person depth.
        let mut person_depths = self.person_stage(frame, ws);
        if self.config.joint_views.is_some() || !matches!(alone, Alone::Keep) {
            let choices = crate::joint_views::best_views(
                &self.rig,
                self.undistortion,
                frame,
                (&ws.targets, &person_depths, &ws.readings),
                self.config.joint_views.unwrap_or(usize::MAX),
            );
            let keep: Vec<bool> = choices
                .iter()
                .zip(&ws.targets)
                .map(|(choice, &target)| match (choice, &mut alone) {
                    (Choice::Kept, _) | (Choice::Alone, Alone::Keep) => true,
                    (Choice::Alone, Alone::Defer(later)) => {
                        later.push(target);
                        false
                    }
                    (Choice::Left, _) | (Choice::Alone, Alone::Drop) => false,
                })
                .collect();
            let mut kept = keep.iter().copied();
            ws.targets.retain(|_| kept.next() == Some(true));
            let mut kept = keep.iter().copied();
            person_depths.retain(|_| kept.next() == Some(true));
        }

        // Stage 2: joint depths relative to it.
        let joint = self.params(self.config.joint_sigma);
        let relative = self.config.relative_range_mm;
        self.fill_volumes(frame, ws, d_rel, &joint, |_, b, depths| {
            Planes::relative(person_depths[b], relative, d_rel).fill(depths)
        });
        self.reader.relative_depths(&ws.volumes, joints, d_rel, &mut ws.readings);

        ws.targets
            .iter()
            .enumerate()
            .map(|(b, &(t, n))| {
                let cam = &self.rig.cameras[t];
                let rel = Planes::relative(person_depths[b], self.config.relative_range_mm, d_rel);
                let keypoints = frame.views[t][n]
                    .keypoints
                    .iter()
                    .zip(&ws.readings[b * joints..(b + 1) * joints])
                    .map(|(k, r)| {
                        if !k.is_present() {
                            return Keypoint3d::default();
                        }
                        let x = cam.back_project(
                            &Point2::new(k.x, k.y),
                            rel.depth_at(r.index),
                            self.undistortion,
                        );
                        Keypoint3d { x: x.x, y: x.y, z: x.z, confidence: k.confidence * r.peak }
                    })
                    .collect::<Vec<_>>();
                let score = keypoints.iter().map(|k| k.confidence).sum::<f64>() / joints as f64;
                let support = self.support(frame, t, &keypoints);
                ViewPose { camera: t, pose: Pose3d { keypoints, score, track_id: None }, support }
            })
            .collect()
    }

    /// Writes the score volume of every target of `ws.targets` into
    /// `ws.volumes` (`[target, J, planes]`), at the plane depths
    /// `depths(camera, target index, out)` gives. Targets are split in
    /// contiguous chunks over the rayon pool, one sweeper each, so one frame
    /// uses every core.
    fn fill_volumes(
        &self,
        frame: &Frame,
        ws: &mut Workspace,
        planes: usize,
        params: &SweepParams,
        depths: impl Fn(usize, usize, &mut Vec<f64>) + Sync,
    ) {
        use rayon::prelude::*;
        let joints = 17;
        let volume = joints * planes;
        let (targets, rig, views) = (&ws.targets, &*self.rig, self.rig_views(frame));
        let kept = &self.references;
        ws.volumes.clear();
        ws.volumes.resize(targets.len() * volume, 0.0);
        let chunks = rayon::current_num_threads().clamp(1, targets.len().max(1));
        let per_chunk = targets.len().div_ceil(chunks).max(1);
        if ws.sweepers.len() < chunks {
            ws.sweepers.resize_with(chunks, Default::default);
        }
        type Chunk<'c> = (usize, (&'c mut [f32], &'c mut (Sweeper, Vec<f64>)));
        let sweep = |(c, (out, (sweeper, plane_depths))): Chunk<'_>| {
            // One buffer per chunk, refilled per target.
            let mut references: Vec<ReferenceView<'_>> = Vec::with_capacity(views.len());
            for (i, out) in out.chunks_exact_mut(volume).enumerate() {
                let b = c * per_chunk + i;
                let (t, n) = targets[b];
                depths(t, b, plane_depths);
                references.clear();
                references.extend(
                    views
                        .iter()
                        .enumerate()
                        .filter(|(v, _)| kept[t][*v])
                        .map(|(v, poses)| ReferenceView { camera: &rig.cameras[v], poses }),
                );
                sweeper.score_volume(
                    &rig.cameras[t],
                    &frame.views[t][n],
                    &references,
                    plane_depths,
                    params,
                    out,
                );
            }
        };
        let work = ws.volumes.par_chunks_mut(per_chunk * volume).zip(ws.sweepers.par_iter_mut());
        if chunks > 1 {
            work.enumerate().for_each(sweep);
        } else {
            ws.volumes
                .chunks_mut(per_chunk * volume)
                .zip(ws.sweepers.iter_mut())
                .enumerate()
                .for_each(sweep);
        }
    }

    /// The cameras whose detections agree with a 3D pose estimated in target
    /// view `t`: `t` itself and every other camera with a detection within
    /// `support_px` (median over joints placed in both) of its reprojection.
    fn support(&self, frame: &Frame, t: usize, keypoints: &[Keypoint3d]) -> Vec<usize> {
        let mut support = vec![t];
        let mut errors: Vec<f64> = Vec::with_capacity(keypoints.len());
        for (v, poses) in self.rig_views(frame).iter().enumerate() {
            if v == t || poses.is_empty() {
                continue;
            }
            let cam = &self.rig.cameras[v];
            let agrees = poses.iter().any(|pose| {
                crate::fuse::reprojection_median_px(cam, keypoints, pose, &mut errors)
                    .is_some_and(|e| e <= self.config.fusion.support_px)
            });
            if agrees {
                support.push(v);
            }
        }
        support
    }

    /// The fused 3D poses of one frame.
    pub fn estimate(&self, frame: &Frame, ws: &mut Workspace) -> Frame3d {
        let views = self.view_poses(frame, ws);
        let mut poses = fuse(&self.rig, &views, &self.config.fusion);
        if self.config.fusion.refine {
            for p in &mut poses {
                *p = crate::retriangulate::refine(
                    &self.rig,
                    frame,
                    p,
                    self.config.fusion.support_px,
                    REFINE_MAX_MOVE_MM,
                    &ViewAgreement::default(),
                );
            }
        }
        Frame3d { number: frame.number, poses }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::mpjpe_mm;
    use crate::skeleton::coco;
    use crate::synth::{ObserveParams, observe, person_depth};
    use crate::test_support::{shelf_people, shelf_rig};
    use rand::SeedableRng;

    #[test]
    fn person_volume_peaks_within_one_plane_of_the_true_depth() {
        let rig = shelf_rig();
        let people = shelf_people();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let (frame, who) = observe(&rig, &people, &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
        let config = SweepConfig { depth_range_mm: Some([1000.0, 8000.0]), ..Default::default() };
        let est = Estimator::new(&rig, config, LearningFree).unwrap();
        let mut sweeper = Sweeper::new();
        let mut depths = Vec::new();
        let mut checked = 0;
        for (t, poses) in frame.views.iter().enumerate() {
            let planes = est.person_planes()[t];
            planes.fill(&mut depths);
            let refs: Vec<_> = frame
                .views
                .iter()
                .enumerate()
                .filter(|(v, _)| *v != t)
                .map(|(v, p)| ReferenceView { camera: &rig.cameras[v], poses: p })
                .collect();
            for (n, pose) in poses.iter().enumerate() {
                let mut volume = vec![0.0; 17 * 64];
                sweeper.score_volume(
                    &rig.cameras[t],
                    pose,
                    &refs,
                    &depths,
                    &est.params(10.0),
                    &mut volume,
                );
                // The person depth is the hips' depth (PAPER-NOTES §7), so the
                // hip rows of the volume must peak there.
                let hips: Vec<f32> = (0..64)
                    .map(|i| volume[coco::LEFT_HIP * 64 + i] + volume[coco::RIGHT_HIP * 64 + i])
                    .collect();
                let peak_plane = argmax_refined(&hips).0.round();
                let truth = planes.index_of(person_depth(&rig, t, &people[who[t][n]]));
                assert!(
                    (peak_plane - truth).abs() <= 1.0,
                    "view {t} pose {n}: peak {peak_plane}, truth {truth}"
                );
                checked += 1;
            }
        }
        assert!(checked >= 10, "only {checked} poses seen");
    }

    #[test]
    fn learning_free_reconstructs_a_synthetic_shelf_scene() {
        let rig = shelf_rig();
        let people = shelf_people();
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let (frame, _) = observe(&rig, &people, &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
        let millimetres = SweepConfig {
            sigma_unit: crate::config::SigmaUnit::Millimetres,
            pose_sigma: 40.0,
            joint_sigma: 30.0,
            ..Default::default()
        };
        for (range, base) in [
            (Some([1000.0, 8000.0]), SweepConfig::default()),
            (None, SweepConfig::default()),
            (None, millimetres),
        ] {
            let config = SweepConfig { depth_range_mm: range, ..base };
            let est = Estimator::new(&rig, config, LearningFree).unwrap();
            let out = est.estimate(&frame, &mut Workspace::default());
            assert_eq!(out.poses.len(), people.len(), "range {range:?}");
            for person in &people {
                let best =
                    out.poses.iter().map(|p| mpjpe_mm(person, p)).fold(f64::INFINITY, f64::min);
                assert!(best < 50.0, "range {range:?}: MPJPE {best:.1} mm");
            }
        }
    }
}
