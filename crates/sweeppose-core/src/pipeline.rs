//! The one way to run the method: a [`Pipeline`] lifts frames of 2D
//! detections to fused (and optionally tracked and smoothed) 3D poses.
//!
//! Most callers make one from [`Options`] ([`Options::pipeline`]: the
//! defaults, checked, in one step); the builder is the door beneath it, for a
//! sweep of one's own ([`SweepConfig`]) or a model already in memory, and
//! turns nothing on that it is not asked for. It builds for one rig
//! ([`Pipeline::builder`]) from one of three depth sources:
//! - a trained [`Model`]: its file fixes J, D, D_rel, the sigmas, the score
//!   function and the soft-argmax, so nothing is passed beside it;
//! - [`PipelineBuilder::learning_free`]: depths at the argmax of the score
//!   volumes, with a [`SweepConfig`] of the caller's;
//! - [`PipelineBuilder::triangulation`]: the baseline (greedy cross-view
//!   matching and triangulation, no sweep).
//!
//! Settings that do not change the score volumes (fusion threshold, views
//! per person, refinement, depth range) can be set on top of either sweep;
//! the triangulation baseline refuses them, as it has no sweep and no fusion.
//! [`Pipeline::estimate`] runs one frame; [`Pipeline::run`] runs many in
//! parallel, in order, then the tracking stage and, if asked for, the
//! offline zero-lag smoothing of each track ([`crate::temporal`]);
//! [`Pipeline::stream`] keeps
//! the state of a live stream (work buffers, tracks).

use std::borrow::Borrow;
use std::sync::Arc;

use rayon::prelude::*;

use crate::budget::{Dropped, FrameBudget, Planner, most_confident};
use crate::config::SweepConfig;
use crate::estimate::{
    DepthReader, DepthReading, EstimateError, Estimator, LearningFree, Workspace,
};
use crate::full_skeleton::{FullSkeletonConfig, FullSkeletonError, complete_frame};
use crate::nets::{Engine, EngineError, Kernel, Model};
use crate::options::{Options, OutputSkeleton};
use crate::pose::{Detections, Frame, Frame3d, Pose2d};
use crate::rig::Rig;
use crate::skeleton::{ALL_SKELETONS, Skeleton};
use crate::sweep::Planes;
use crate::temporal::{OfflineSmoothing, smooth_tracks};
use crate::track::{Tracker, TrackerConfig, track_run};
use crate::triangulate::{TriangulationConfig, triangulate_frame};

/// The joint set the sweep works in: every pose of a [`Frame`] has its joints.
pub const JOINT_SET: Skeleton = Skeleton::Coco17;

/// Why a pipeline cannot be built, or a frame cannot go through it.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Estimate(#[from] EstimateError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(
        "the model was trained for the {} joint set ({} joints); the sweep runs on {} ({} joints)",
        model.name(), model.joint_count(), JOINT_SET.name(), JOINT_SET.joint_count()
    )]
    JointSet { model: Skeleton },
    #[error(
        "frame {frame}: camera \"{camera}\", person {person}: {joints} joints, but poses here are COCO-17 (17 joints){hint}"
    )]
    PoseLength { frame: u64, camera: String, person: usize, joints: usize, hint: String },
    #[error("frame {frame}: camera \"{camera}\" is not in the rig (cameras: {known})")]
    UnknownCamera { frame: u64, camera: String, known: String },
    #[error("frame {frame}: {source}")]
    FullSkeleton { frame: u64, source: FullSkeletonError },
    #[error("frame {frame} has 3D poses but no frame of source detections to complete them from")]
    NoSourceFrame { frame: u64 },
    #[error("{setting}: the triangulation baseline has no sweep and no fusion to apply it to")]
    NotForTriangulation { setting: &'static str },
}

/// The depth source of a sweep: the networks on the inference engine, or the
/// learning-free argmax.
pub enum Reader {
    Engine(Box<Engine>),
    LearningFree,
}

impl Reader {
    fn inner(&self) -> &dyn DepthReader {
        match self {
            Reader::Engine(e) => e.as_ref(),
            Reader::LearningFree => &LearningFree,
        }
    }
}

impl DepthReader for Reader {
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        self.inner().person_depths(volumes, joints, planes, out)
    }

    fn relative_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        self.inner().relative_depths(volumes, joints, planes, out)
    }
}

/// Where depths come from, as given to the builder.
enum Source {
    Model(Box<Model>),
    LearningFree(SweepConfig),
    Triangulation(TriangulationConfig),
}

/// Settings on top of the depth source's own (none set: the source's).
#[derive(Debug, Clone, Copy, Default)]
struct Overrides {
    depth_range_mm: Option<[f64; 2]>,
    fusion_threshold_mm: Option<f64>,
    min_views: Option<usize>,
    refine: Option<bool>,
    joint_views: Option<usize>,
    reference_views: Option<usize>,
    target_views: Option<usize>,
}

/// Builds a [`Pipeline`]; see the module doc.
pub struct PipelineBuilder {
    rig: Arc<Rig>,
    source: Source,
    overrides: Overrides,
    kernel: Option<Kernel>,
    tracking: Option<TrackerConfig>,
    offline: Option<OfflineSmoothing>,
    output_skeleton: OutputSkeleton,
    options: Option<Options>,
}

impl PipelineBuilder {
    /// Depths from a trained model's networks.
    pub fn model(mut self, model: Model) -> Self {
        self.source = Source::Model(Box::new(model));
        self
    }

    /// Depths at the argmax of the score volumes made with `config`.
    pub fn learning_free(mut self, config: SweepConfig) -> Self {
        self.source = Source::LearningFree(config);
        self
    }

    /// The triangulation baseline instead of the plane sweep.
    pub fn triangulation(mut self, config: TriangulationConfig) -> Self {
        self.source = Source::Triangulation(config);
        self
    }

    /// Person depth range `[lo, hi]` in mm (default: derived per camera).
    pub fn depth_range_mm(mut self, range: [f64; 2]) -> Self {
        self.overrides.depth_range_mm = Some(range);
        self
    }

    /// Fusion's single-linkage cut, mean per-joint mm.
    pub fn fusion_threshold_mm(mut self, mm: f64) -> Self {
        self.overrides.fusion_threshold_mm = Some(mm);
        self
    }

    /// Keep people seen by at least this many target cameras (1 keeps all).
    pub fn min_views(mut self, views: usize) -> Self {
        self.overrides.min_views = Some(views.max(1));
        self
    }

    /// Re-triangulate each fused joint from the detections that support it.
    pub fn refine(mut self, on: bool) -> Self {
        self.overrides.refine = Some(on);
        self
    }

    /// Run the joint stage on at most `k` target views per person
    /// ([`SweepConfig::joint_views`]): less work per frame.
    pub fn joint_views(mut self, k: usize) -> Self {
        self.overrides.joint_views = Some(k);
        self
    }

    /// Sweep each target view against at most `k` reference views
    /// ([`SweepConfig::reference_views`]): less work on a rig of many cameras.
    pub fn reference_views(mut self, k: usize) -> Self {
        self.overrides.reference_views = Some(k);
        self
    }

    /// Sweep first the detections of `k` seed cameras, then only those of
    /// the others their poses do not explain ([`SweepConfig::target_views`]).
    pub fn target_views(mut self, k: usize) -> Self {
        self.overrides.target_views = Some(k);
        self
    }

    /// The engine's kernel, and the sweep's vector width with it (default:
    /// [`Kernel::best`]).
    pub fn kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = Some(kernel);
        self
    }

    /// Track people over frames (and smooth them, if the config says so).
    pub fn tracking(mut self, config: TrackerConfig) -> Self {
        self.tracking = Some(config);
        self
    }

    /// After tracking, filter each track over the whole run, zero-lag
    /// ([`crate::temporal`]); [`Pipeline::run`] only, as a stream cannot
    /// look ahead. Without tracking there are no tracks and nothing changes.
    pub fn offline_smoothing(mut self, config: OfflineSmoothing) -> Self {
        self.offline = Some(config);
        self
    }

    /// The joint set [`Pipeline::run_source`] gives (default: the input's).
    pub fn output_skeleton(mut self, skeleton: OutputSkeleton) -> Self {
        self.output_skeleton = skeleton;
        self
    }

    /// The options this pipeline is built from, kept to be shown
    /// ([`Pipeline::options`]); [`Options::pipeline`] sets them.
    pub(crate) fn options(mut self, options: Options) -> Self {
        self.options = Some(options);
        self
    }

    /// The pipeline, or why it cannot run on this rig.
    ///
    /// # Errors
    /// A model of another joint set, a kernel this CPU lacks, fewer than two
    /// cameras, a camera that shares no view with another and no depth range
    /// given, a bad depth range, or a sweep setting given to the
    /// triangulation baseline.
    pub fn build(self) -> Result<Pipeline, PipelineError> {
        let kernel = self.kernel.unwrap_or_else(Kernel::best);
        let o = self.overrides;
        let apply = |mut config: SweepConfig| {
            if let Some(range) = o.depth_range_mm {
                config.depth_range_mm = Some(range);
            }
            if let Some(t) = o.fusion_threshold_mm {
                config.fusion.threshold_mm = t;
            }
            if let Some(m) = o.min_views {
                config.fusion.min_views = m;
            }
            if let Some(r) = o.refine {
                config.fusion.refine = r;
            }
            if let Some(k) = o.joint_views {
                config.joint_views = Some(k);
            }
            if let Some(k) = o.reference_views {
                config.reference_views = Some(k);
            }
            if let Some(k) = o.target_views {
                config.target_views = Some(k);
            }
            config
        };
        let method = match self.source {
            Source::Triangulation(config) => {
                let set: [(&'static str, bool); 7] = [
                    ("depth_range_mm", o.depth_range_mm.is_some()),
                    ("fusion_threshold_mm", o.fusion_threshold_mm.is_some()),
                    ("min_views", o.min_views.is_some()),
                    ("refine", o.refine.is_some()),
                    ("joint_views", o.joint_views.is_some()),
                    ("reference_views", o.reference_views.is_some()),
                    ("target_views", o.target_views.is_some()),
                ];
                if let Some((setting, _)) = set.iter().find(|(_, on)| *on) {
                    return Err(PipelineError::NotForTriangulation { setting });
                }
                Method::Triangulation(config)
            }
            Source::LearningFree(config) => {
                let estimator =
                    Estimator::shared(self.rig.clone(), apply(config), Reader::LearningFree)?;
                Method::Sweep(Box::new(estimator.with_simd(kernel.simd())))
            }
            Source::Model(model) => {
                if model.joint_set != JOINT_SET {
                    return Err(PipelineError::JointSet { model: model.joint_set });
                }
                let engine = Engine::new(&model, kernel)?;
                let config = apply(model.config.clone());
                let estimator =
                    Estimator::shared(self.rig.clone(), config, Reader::Engine(Box::new(engine)))?;
                Method::Sweep(Box::new(estimator.with_simd(kernel.simd())))
            }
        };
        Ok(Pipeline {
            rig: self.rig,
            method,
            kernel,
            tracking: self.tracking,
            offline: self.offline,
            output_skeleton: self.output_skeleton,
            options: self.options,
        })
    }
}

enum Method {
    Sweep(Box<Estimator<Reader>>),
    Triangulation(TriangulationConfig),
}

/// The method set up for one rig; see the module doc.
pub struct Pipeline {
    rig: Arc<Rig>,
    method: Method,
    kernel: Kernel,
    tracking: Option<TrackerConfig>,
    offline: Option<OfflineSmoothing>,
    output_skeleton: OutputSkeleton,
    options: Option<Options>,
}

impl Pipeline {
    /// The pipeline `options` ask for on `rig` ([`Options::pipeline`]).
    ///
    /// # Errors
    /// As [`Options::pipeline`].
    pub fn new(
        rig: impl Into<Arc<Rig>>,
        options: &Options,
    ) -> Result<Pipeline, crate::options::OptionsError> {
        options.pipeline(rig)
    }

    /// A builder for `rig`, learning-free with the default [`SweepConfig`]
    /// until a depth source is chosen.
    pub fn builder(rig: impl Into<Arc<Rig>>) -> PipelineBuilder {
        PipelineBuilder {
            rig: rig.into(),
            source: Source::LearningFree(SweepConfig::default()),
            overrides: Overrides::default(),
            kernel: None,
            tracking: None,
            offline: None,
            output_skeleton: OutputSkeleton::default(),
            options: None,
        }
    }

    /// The options the pipeline was made from (`None` where it was built
    /// with [`Pipeline::builder`] alone).
    pub fn options(&self) -> Option<&Options> {
        self.options.as_ref()
    }

    /// The joint set [`Pipeline::run_source`] gives.
    pub fn output_skeleton(&self) -> OutputSkeleton {
        self.output_skeleton
    }

    pub fn rig(&self) -> &Arc<Rig> {
        &self.rig
    }

    /// The engine kernel (and sweep width) in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The sweep's settings (`None` for the triangulation baseline).
    pub fn config(&self) -> Option<&SweepConfig> {
        self.estimator().map(Estimator::config)
    }

    /// The person-level planes of each target camera (`None` for the
    /// triangulation baseline), to show what was used.
    pub fn person_planes(&self) -> Option<&[Planes]> {
        self.estimator().map(Estimator::person_planes)
    }

    /// The plane-sweep estimator under the pipeline, for measuring its
    /// stages (`None` for the triangulation baseline).
    pub fn estimator(&self) -> Option<&Estimator<Reader>> {
        match &self.method {
            Method::Sweep(e) => Some(e),
            Method::Triangulation(_) => None,
        }
    }

    /// The tracking stage's settings, when it is on.
    pub fn tracking(&self) -> Option<&TrackerConfig> {
        self.tracking.as_ref()
    }

    /// The offline smoothing's settings, when it is on ([`Pipeline::run`]
    /// only: a [`Stream`] cannot look ahead and leaves it out).
    pub fn offline_smoothing(&self) -> Option<&OfflineSmoothing> {
        self.offline.as_ref()
    }

    /// A frame from views keyed by camera name (cameras not named have no
    /// detections).
    ///
    /// # Errors
    /// A name that is not a camera of the rig.
    pub fn frame<'n>(
        &self,
        number: u64,
        views: impl IntoIterator<Item = (&'n str, Vec<Pose2d>)>,
    ) -> Result<Frame, PipelineError> {
        let mut frame = Frame { number, views: vec![Vec::new(); self.rig.len()] };
        for (name, poses) in views {
            let Some(c) = self.rig.camera_index(name) else {
                return Err(PipelineError::UnknownCamera {
                    frame: number,
                    camera: name.to_string(),
                    known: self
                        .rig
                        .cameras
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            frame.views[c] = poses;
        }
        Ok(frame)
    }

    /// Checks that every pose of `frame` is COCO-17.
    fn check(&self, frame: &Frame) -> Result<(), PipelineError> {
        let joints = JOINT_SET.joint_count();
        for (c, poses) in frame.views.iter().enumerate().take(self.rig.len()) {
            if let Some((person, pose)) =
                poses.iter().enumerate().find(|(_, p)| p.keypoints.len() != joints)
            {
                let n = pose.keypoints.len();
                let matches: Vec<&str> = ALL_SKELETONS
                    .iter()
                    .filter(|s| s.joint_count() == n && s.coco17_source_indices().is_some())
                    .map(|s| s.name())
                    .collect();
                let hint = if matches.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {n} joints fit {}: convert with Skeleton::to_coco17",
                        matches.join(", ")
                    )
                };
                return Err(PipelineError::PoseLength {
                    frame: frame.number,
                    camera: self.rig.cameras[c].name.clone(),
                    person,
                    joints: n,
                    hint,
                });
            }
        }
        Ok(())
    }

    /// One frame's 3D poses, without the tracking stage (it needs the frames
    /// before: see [`Pipeline::stream`] and [`Pipeline::run`]).
    ///
    /// # Errors
    /// A pose that is not COCO-17, named by camera and person.
    pub fn estimate(&self, frame: &Frame) -> Result<Frame3d, PipelineError> {
        self.check(frame)?;
        Ok(self.estimate_checked(frame, &mut Workspace::default()))
    }

    fn estimate_checked(&self, frame: &Frame, ws: &mut Workspace) -> Frame3d {
        match &self.method {
            Method::Sweep(e) => e.estimate(frame, ws),
            Method::Triangulation(config) => triangulate_frame(&self.rig, frame, config),
        }
    }

    /// Every frame's 3D poses, in frame order: frames in parallel over the
    /// rayon pool, then the tracking stage over them in order.
    ///
    /// # Errors
    /// As [`Pipeline::estimate`], for the first frame that fails; nothing is
    /// estimated then.
    pub fn run(&self, frames: &[Frame]) -> Result<Vec<Frame3d>, PipelineError> {
        self.run_with_progress(frames, &|| {})
    }

    /// [`Pipeline::run`], calling `done` after each frame is estimated (a
    /// progress bar's tick; from any thread).
    pub fn run_with_progress(
        &self,
        frames: &[Frame],
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<Frame3d>, PipelineError> {
        for f in frames {
            self.check(f)?;
        }
        let mut out: Vec<Frame3d> = frames
            .par_iter()
            .map_init(Workspace::default, |ws, frame| {
                let f = self.estimate_checked(frame, ws);
                done();
                f
            })
            .collect();
        // Tracking is sequential by nature; it is cheap next to the sweep.
        if let Some(config) = self.tracking {
            track_run(&mut out, config);
            if let Some(offline) = &self.offline {
                smooth_tracks(&mut out, offline);
            }
        }
        Ok(out)
    }

    /// `results` (what [`Pipeline::run`] gave, COCO-17) in joint set
    /// `skeleton`, the input's: each frame's poses completed by
    /// [`complete_frame`] from the source frame of the same number in
    /// `source` (`Detections::source_frames`, poses in `skeleton` order).
    /// Frames in parallel over the rayon pool, in the order of `results`.
    /// Joints beyond COCO-17 are triangulated per frame: tracking's
    /// smoothing does not reach them.
    ///
    /// # Errors
    /// A result frame with no source frame; what [`complete_frame`] refuses
    /// (a joint set that is not a detector's, source poses of another length),
    /// named by frame.
    pub fn full_skeleton(
        &self,
        skeleton: Skeleton,
        source: &[Frame],
        results: Vec<Frame3d>,
        config: &FullSkeletonConfig,
    ) -> Result<Vec<Frame3d>, PipelineError> {
        let by_number: std::collections::HashMap<u64, &Frame> =
            source.iter().map(|f| (f.number, f)).collect();
        results
            .into_par_iter()
            .map(|f| {
                let frame = f.number;
                let views =
                    &by_number.get(&frame).ok_or(PipelineError::NoSourceFrame { frame })?.views;
                let poses = complete_frame(&self.rig, skeleton, views, &f.poses, config)
                    .map_err(|source| PipelineError::FullSkeleton { frame, source })?;
                Ok(Frame3d { number: frame, poses })
            })
            .collect()
    }

    /// A whole recording as a file gets it: [`Pipeline::run_with_progress`]
    /// over `frames` (COCO-17), then, where [`Pipeline::output_skeleton`] is
    /// the input's and `source_skeleton` is another, each frame completed
    /// from `source_frames` ([`Pipeline::full_skeleton`]). Returns the poses
    /// and the joint set they are in.
    ///
    /// # Errors
    /// As [`Pipeline::run`] and [`Pipeline::full_skeleton`].
    pub fn run_source(
        &self,
        frames: &[Frame],
        source_skeleton: Skeleton,
        source_frames: &[Frame],
        done: &(dyn Fn() + Sync),
    ) -> Result<(Vec<Frame3d>, Skeleton), PipelineError> {
        let out = self.run_with_progress(frames, done)?;
        match self.output_skeleton {
            OutputSkeleton::Input if source_skeleton != Skeleton::Coco17 => {
                let config = FullSkeletonConfig::default();
                let out = self.full_skeleton(source_skeleton, source_frames, out, &config)?;
                Ok((out, source_skeleton))
            }
            OutputSkeleton::Input | OutputSkeleton::Coco17 => Ok((out, Skeleton::Coco17)),
        }
    }

    /// [`Pipeline::run_source`] of detections as a reader gives them.
    ///
    /// # Errors
    /// As [`Pipeline::run_source`].
    pub fn run_detections(
        &self,
        detections: &Detections,
        done: &(dyn Fn() + Sync),
    ) -> Result<(Vec<Frame3d>, Skeleton), PipelineError> {
        let d = detections;
        self.run_source(&d.frames, d.source_skeleton, &d.source_frames, done)
    }

    /// A live stream through this pipeline: frames one at a time, in order,
    /// tracked if the pipeline tracks. The stream borrows the pipeline; for
    /// one that owns it (or shares it through an `Arc`), see [`Stream::new`].
    pub fn stream(&self) -> Stream<&Pipeline> {
        Stream::new(self)
    }
}

/// The state of a live stream ([`Pipeline::stream`]): work buffers reused
/// from frame to frame, the tracks, and what a frame may spend
/// ([`crate::budget`]: at most [`crate::budget::STREAM_MAX_POSES_PER_VIEW`] poses of a view
/// unless [`Stream::with_budget`] says otherwise; what a frame left out is
/// [`Stream::dropped`]).
///
/// `P` is how the stream holds its pipeline: `&Pipeline` (what
/// [`Pipeline::stream`] gives), or an owning form (`Pipeline`,
/// `Arc<Pipeline>`, any [`Borrow<Pipeline>`]) for a stream that must outlive
/// the scope the pipeline was made in, as a Python object or a thread does.
pub struct Stream<P> {
    pipeline: P,
    workspace: Workspace,
    tracker: Option<Tracker>,
    planner: Planner,
    /// The same method with the model's fast variant, for a time budget.
    fast: Option<Arc<Pipeline>>,
    dropped: Dropped,
}

impl<P: Borrow<Pipeline>> Stream<P> {
    /// A stream through `pipeline`, with no frames seen yet.
    pub fn new(pipeline: P) -> Self {
        let tracker = pipeline.borrow().tracking.map(Tracker::new);
        Stream {
            pipeline,
            workspace: Workspace::default(),
            tracker,
            planner: Planner::new(FrameBudget::default()),
            fast: None,
            dropped: Dropped::default(),
        }
    }

    /// What each frame may spend; `fast` is the same method on the model's
    /// fast variant (the same rig), which a time budget runs where the
    /// pipeline's own model would not fit.
    pub fn with_budget(mut self, budget: FrameBudget, fast: Option<Arc<Pipeline>>) -> Self {
        self.planner = Planner::new(budget);
        self.fast = fast;
        self
    }

    /// The pipeline the frames go through.
    pub fn pipeline(&self) -> &Pipeline {
        self.pipeline.borrow()
    }

    /// What the last frame left out (empty where it ran whole).
    pub fn dropped(&self) -> &Dropped {
        &self.dropped
    }

    /// The next frame's 3D poses (frames in increasing frame number).
    ///
    /// # Errors
    /// As [`Pipeline::estimate`]; the stream goes on after an error.
    pub fn estimate(&mut self, frame: &Frame) -> Result<Frame3d, PipelineError> {
        self.estimate_after(frame, std::time::Duration::ZERO)
    }

    /// [`Stream::estimate`] for a frame that took `spent` to arrive (its
    /// line read and parsed): a latency budget counts that time as gone.
    ///
    /// # Errors
    /// As [`Pipeline::estimate`]; the stream goes on after an error.
    pub fn estimate_after(
        &mut self,
        frame: &Frame,
        spent: std::time::Duration,
    ) -> Result<Frame3d, PipelineError> {
        let pipeline = self.pipeline.borrow();
        pipeline.check(frame)?;
        let views = frame.views.len().min(pipeline.rig.len());
        let counts: Vec<usize> = frame.views[..views].iter().map(Vec::len).collect();
        let references = match &pipeline.method {
            Method::Sweep(e) => Some(e.references()),
            Method::Triangulation(_) => None,
        };
        let plan =
            self.planner.plan(&counts, references, self.fast.is_some(), spent.as_secs_f64() * 1e3);
        let mut dropped = Dropped {
            fast_model: plan.model == 1,
            planned_ms: plan.planned_ms,
            ..Default::default()
        };
        let capped;
        let frame = if counts.iter().any(|&n| n > plan.cap) {
            // Only the poses kept are copied (views beyond the rig are
            // ignored by the method and go as they are).
            let mut kept = Vec::with_capacity(frame.views.len());
            for (v, poses) in frame.views.iter().enumerate() {
                if v >= views || poses.len() <= plan.cap {
                    kept.push(poses.clone());
                    continue;
                }
                let confidences: Vec<f64> = poses
                    .iter()
                    .map(|p| p.keypoints.iter().map(|k| k.confidence.max(0.0)).sum())
                    .collect();
                let keep = most_confident(&confidences, plan.cap);
                dropped.poses.push((v, poses.len() - keep.len()));
                kept.push(keep.into_iter().map(|i| poses[i].clone()).collect());
            }
            capped = Frame { number: frame.number, views: kept };
            &capped
        } else {
            frame
        };
        let run = match (&self.fast, plan.model) {
            (Some(fast), 1) => fast.as_ref(),
            _ => pipeline,
        };
        let started = std::time::Instant::now();
        let mut out = run.estimate_checked(frame, &mut self.workspace);
        let used: Vec<usize> = counts.iter().map(|&n| n.min(plan.cap)).collect();
        self.planner.learn(&used, references, plan.model, started.elapsed().as_secs_f64() * 1e3);
        if let Some(t) = self.tracker.as_mut() {
            t.update(&mut out);
        }
        self.dropped = dropped;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{ObserveParams, observe};
    use crate::test_support::{shelf_people, shelf_rig};
    use rand::SeedableRng;

    fn frames(n: u64) -> Vec<Frame> {
        let rig = shelf_rig();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        (0..n)
            .map(|i| {
                observe(&rig, &shelf_people(), &ObserveParams { noise_px: 1.0 }, i, &mut rng).0
            })
            .collect()
    }

    fn shipped(name: &str) -> Model {
        Model::load(crate::test_support::repo_root().join("models").join(name))
            .expect("shipped model")
    }

    #[test]
    fn a_model_pipeline_finds_the_people_and_runs_as_it_estimates() {
        let pipe =
            Pipeline::builder(shelf_rig()).model(shipped("shelf.safetensors")).build().unwrap();
        let frames = frames(3);
        let all = pipe.run(&frames).unwrap();
        assert_eq!(all.len(), 3);
        for (f, got) in frames.iter().zip(&all) {
            assert_eq!(got.poses.len(), 3, "three people in frame {}", f.number);
            assert_eq!(&pipe.estimate(f).unwrap(), got, "run is estimate, frame by frame");
        }
    }

    #[test]
    fn seed_cameras_sweep_first_and_the_others_only_what_they_miss() {
        let (rig, people) = (shelf_rig(), shelf_people());
        let seeds = crate::target_views::seed_cameras(&rig, Some(2));
        let pipe = Pipeline::builder(rig.clone())
            .model(shipped("shelf.safetensors"))
            .target_views(2)
            .build()
            .unwrap();
        let estimator = pipe.estimator().unwrap();
        let found = |got: &Frame3d, who: &[usize]| {
            for &p in who {
                let best = got
                    .poses
                    .iter()
                    .map(|q| crate::pose::mpjpe_mm(&people[p], q))
                    .fold(f64::INFINITY, f64::min);
                assert!(best < 100.0, "person {p}: {best:.1} mm");
            }
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let (frame, who) = observe(&rig, &people, &ObserveParams { noise_px: 1.0 }, 0, &mut rng);
        // Everyone is seen by both seeds: their 2 x 3 poses explain every
        // other camera's detections, which are never swept.
        let views = estimator.view_poses(&frame, &mut Workspace::default());
        assert_eq!(views.len(), 6, "{:?}", views.iter().map(|v| v.camera).collect::<Vec<_>>());
        assert!(views.iter().all(|v| seeds[v.camera]));
        let got = pipe.estimate(&frame).unwrap();
        assert_eq!(got.poses.len(), 3);
        found(&got, &[0, 1, 2]);
        // Person 0 hidden from the seeds: the other cameras' detections of
        // them are unexplained, swept, and they are found.
        let mut hidden = frame.clone();
        for (c, views) in hidden.views.iter_mut().enumerate() {
            if seeds[c] {
                let mut n = 0;
                views.retain(|_| {
                    n += 1;
                    who[c][n - 1] != 0
                });
            }
        }
        let views = estimator.view_poses(&hidden, &mut Workspace::default());
        let others = views.iter().filter(|v| !seeds[v.camera]).count();
        assert_eq!(others, 3, "the three other cameras' views of person 0");
        let got = pipe.estimate(&hidden).unwrap();
        assert_eq!(got.poses.len(), 3);
        found(&got, &[0, 1, 2]);
    }

    #[test]
    fn joint_views_run_the_joint_stage_on_k_views_per_person_and_find_everyone() {
        let people = shelf_people();
        let frames = frames(2);
        for k in [1, 2, 3] {
            let pipe = Pipeline::builder(shelf_rig())
                .model(shipped("shelf.safetensors"))
                .joint_views(k)
                .build()
                .unwrap();
            let estimator = pipe.estimator().unwrap();
            for f in &frames {
                // 5 cameras see 3 people: 15 target poses, k per person left.
                let views = estimator.view_poses(f, &mut Workspace::default());
                assert_eq!(views.len(), 3 * k, "k = {k}");
                let got = pipe.estimate(f).unwrap();
                assert_eq!(got.poses.len(), 3, "k = {k}: three people");
                for truth in &people {
                    let best = got
                        .poses
                        .iter()
                        .map(|p| crate::pose::mpjpe_mm(truth, p))
                        .fold(f64::INFINITY, f64::min);
                    assert!(best < 100.0, "k = {k}: {best:.1} mm");
                }
            }
        }
    }

    #[test]
    fn a_model_fixes_the_sweep_and_overrides_only_what_it_does_not_read() {
        let model = shipped("shelf.safetensors");
        let want = model.config.clone();
        let pipe = Pipeline::builder(shelf_rig())
            .model(model)
            .fusion_threshold_mm(50.0)
            .refine(true)
            .build()
            .unwrap();
        let got = pipe.config().unwrap();
        assert_eq!(got.depth_planes, want.depth_planes);
        assert_eq!(got.pose_sigma, want.pose_sigma);
        assert_eq!(got.fusion.threshold_mm, 50.0);
        assert!(got.fusion.refine);
    }

    #[test]
    fn a_model_of_another_joint_set_is_refused() {
        let mut model = shipped("shelf.safetensors");
        model.joint_set = Skeleton::Unified13;
        let err = Pipeline::builder(shelf_rig()).model(model).build().err().expect("refused");
        assert!(matches!(err, PipelineError::JointSet { .. }), "{err}");
        assert!(err.to_string().contains("unified13"), "{err}");
    }

    #[test]
    fn a_pose_of_the_wrong_length_names_its_camera_and_person() {
        let pipe = Pipeline::builder(shelf_rig()).build().unwrap();
        let mut frame = frames(1).remove(0);
        frame.views[2][1].keypoints.truncate(15);
        let err = pipe.estimate(&frame).expect_err("refused");
        let text = err.to_string();
        assert!(text.contains("camera \"2\"") && text.contains("person 1"), "{text}");
        assert!(pipe.run(&[frame]).is_err());
    }

    #[test]
    fn views_by_name_make_the_same_frame_and_unknown_names_are_errors() {
        let pipe = Pipeline::builder(shelf_rig()).build().unwrap();
        let frame = frames(1).remove(0);
        let names = ["0", "1", "2", "3", "4"];
        let named =
            pipe.frame(frame.number, names.iter().copied().zip(frame.views.clone())).unwrap();
        assert_eq!(named, frame);
        let err = pipe.frame(0, [("nope", Vec::new())]).expect_err("unknown");
        assert!(err.to_string().contains("\"nope\""), "{err}");
    }

    #[test]
    fn the_stream_tracks_as_run_does_but_cannot_label_frames_gone_by() {
        let config = TrackerConfig::default();
        assert_eq!(config.birth_frames, 2);
        let pipe = Pipeline::builder(shelf_rig())
            .model(shipped("shelf.safetensors"))
            .tracking(config)
            .build()
            .unwrap();
        let frames = frames(4);
        let all = pipe.run(&frames).unwrap();
        // A run labels every frame, the one before each track's birth too.
        assert!(all.iter().all(|f| f.poses.iter().all(|p| p.track_id.is_some())));
        let mut stream = pipe.stream();
        for (i, (f, want)) in frames.iter().zip(&all).enumerate() {
            let mut got = stream.estimate(f).unwrap();
            if i == 0 {
                assert!(got.poses.iter().all(|p| p.track_id.is_none()), "tentative");
                for (g, w) in got.poses.iter_mut().zip(&want.poses) {
                    g.track_id = w.track_id;
                }
            }
            assert_eq!(&got, want);
        }
    }

    #[test]
    fn an_owning_stream_is_the_borrowing_one_and_can_leave_for_another_thread() {
        let pipe = Arc::new(
            Pipeline::builder(shelf_rig())
                .model(shipped("shelf.safetensors"))
                .tracking(TrackerConfig { birth_frames: 1, ..TrackerConfig::default() })
                .build()
                .unwrap(),
        );
        let seq = frames(4);
        let mut borrowed = pipe.stream();
        let want: Vec<Frame3d> = seq.iter().map(|f| borrowed.estimate(f).unwrap()).collect();
        assert!(want[3].poses.iter().all(|p| p.track_id.is_some()));
        // Moved to a thread (so `'static` and `Send`), as a Python object's state is.
        let mut owned = Stream::new(Arc::clone(&pipe));
        let got = std::thread::spawn(move || {
            let mut bad = seq[0].clone();
            bad.views[1][0].keypoints.truncate(3);
            let mut got = vec![owned.estimate(&seq[0]).unwrap()];
            // A refused frame leaves the tracks as they were.
            assert!(matches!(owned.estimate(&bad), Err(PipelineError::PoseLength { .. })));
            got.extend(seq[1..].iter().map(|f| owned.estimate(f).unwrap()));
            got
        })
        .join()
        .unwrap();
        assert_eq!(got, want);
        // A stream that owns its pipeline outright.
        let mut alone = Stream::new(
            Pipeline::builder(shelf_rig())
                .triangulation(TriangulationConfig::default())
                .build()
                .unwrap(),
        );
        assert!(alone.pipeline().config().is_none());
        assert_eq!(alone.estimate(&frames(1)[0]).unwrap().poses.len(), 3);
    }

    #[test]
    fn full_skeleton_completes_every_frame_by_number_and_needs_its_source() {
        use crate::full_skeleton::tests::{people, source_frame};
        let rig = shelf_rig();
        let pipe = Pipeline::builder(rig.clone())
            .triangulation(TriangulationConfig::default())
            .tracking(TrackerConfig { birth_frames: 1, ..TrackerConfig::default() })
            .build()
            .unwrap();
        let people = people();
        let source: Vec<Frame> = (10..13).map(|n| source_frame(&rig, &people, n)).collect();
        let coco: Vec<Frame> =
            source.iter().map(|f| f.to_coco17(Skeleton::Body25B).unwrap()).collect();
        let results = pipe.run(&coco).unwrap();
        // The source in another order: frames match by number.
        let reversed: Vec<Frame> = source.iter().rev().cloned().collect();
        let config = FullSkeletonConfig::default();
        let full =
            pipe.full_skeleton(Skeleton::Body25B, &reversed, results.clone(), &config).unwrap();
        assert_eq!(full.iter().map(|f| f.number).collect::<Vec<_>>(), [10, 11, 12]);
        for (f, r) in full.iter().zip(&results) {
            assert_eq!(f.poses.len(), 3);
            for (pose, fused) in f.poses.iter().zip(&r.poses) {
                assert_eq!(pose.keypoints.len(), 25);
                assert_eq!(pose.keypoints[..17], fused.keypoints[..]);
                assert_eq!(pose.track_id, fused.track_id);
                // The baseline's poses of exact detections are exact, so
                // each extra joint is some person's, to well under 1 mm.
                for j in 17..25 {
                    let k = &pose.keypoints[j];
                    let x = nalgebra::Point3::new(k.x, k.y, k.z);
                    let nearest =
                        people.iter().map(|p| (p[j] - x).norm()).fold(f64::INFINITY, f64::min);
                    assert!(k.confidence > 0.0 && nearest < 1.0, "joint {j}: {nearest} mm");
                }
            }
        }
        assert!(full[2].poses.iter().all(|p| p.track_id.is_some()));
        let err = pipe.full_skeleton(Skeleton::Body25B, &source[..2], results, &config);
        assert!(matches!(err, Err(PipelineError::NoSourceFrame { frame: 12 })), "{err:?}");
    }

    #[test]
    fn the_triangulation_baseline_runs_through_the_same_door() {
        let pipe = Pipeline::builder(shelf_rig())
            .triangulation(TriangulationConfig::default())
            .build()
            .unwrap();
        assert!(pipe.config().is_none());
        let out = pipe.estimate(&frames(1)[0]).unwrap();
        assert_eq!(out.poses.len(), 3);
    }
}
