//! The speed benchmark: how fast the inference engine runs here and now,
//! per kernel and for whole frames (what `sweeppose bench` prints).
//!
//! Network figures run random score volumes of the exact shapes (J = 17,
//! D = 64) through each kernel, softmax and depth read-out included, as the
//! ONNX Runtime anchor (`../shared/bench/ort_baseline.py`) includes its
//! softmax. Frame figures run the whole pipeline (score volumes, both
//! networks, fusion) on synthetic frames: Shelf-like (the Shelf rig, 5
//! cameras, 4 people) and Campus-like (the Campus rig, 3 cameras, 3 people),
//! one frame at a time ("stream") and many frames across the cores
//! ("batched"). Cost curves time one stream frame on a ring of cameras
//! against the number of persons and of cameras.
//!
//! The figures are serde structs; serialised with `serde_json` they make the
//! `sweeppose bench --json` document (poses and frames per second rounded to
//! whole numbers, by batch size as a string key).

mod markdown;
pub mod scale;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use serde::{Serialize, Serializer};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use sweeppose_core::config::SweepConfig;
use sweeppose_core::estimate::{DepthReader, DepthReading, EstimateError, Estimator, Workspace};
use sweeppose_core::nets::{Engine, EngineError, Kernel, Model};
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::rigs::{RandomRigConfig, random_rig};
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::ReadError;
use sweeppose_io::calibration::{CalibrationOptions, voxelpose};

/// The Shelf and Campus calibrations the test data ships (VoxelPose JSON).
pub const SHELF_CALIBRATION: &str = include_str!("../../../../tests/data/calibration_shelf.json");
pub const CAMPUS_CALIBRATION: &str = include_str!("../../../../tests/data/calibration_campus.json");
/// Batch sizes of the network figures (the ORT anchor's).
pub const BATCHES: [usize; 3] = [1, 15, 64];
/// The joints (J) a benchmarked model must have.
pub const JOINTS: usize = 17;
/// Persons of the cost curve against persons (on 5 cameras).
pub const CURVE_PERSONS: [usize; 6] = [1, 2, 4, 8, 12, 16];
/// Cameras of the cost curve against cameras (with 4 persons).
pub const CURVE_CAMERAS: [usize; 7] = [2, 3, 4, 6, 8, 12, 16];

/// Why a measurement could not run.
#[derive(Debug, thiserror::Error)]
pub enum SpeedError {
    #[error("bench needs a COCO-17 model")]
    Model,
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Estimate(#[from] EstimateError),
    #[error(transparent)]
    Calibration(#[from] ReadError),
}

/// Wraps a reader and adds up the time spent in each network.
struct Timed<'a> {
    inner: &'a Engine,
    person_ns: AtomicU64,
    joint_ns: AtomicU64,
}

impl DepthReader for Timed<'_> {
    fn person_depths(&self, v: &[f32], j: usize, d: usize, out: &mut Vec<DepthReading>) {
        let t = Instant::now();
        self.inner.person_depths(v, j, d, out);
        self.person_ns.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }
    fn relative_depths(&self, v: &[f32], j: usize, d: usize, out: &mut Vec<DepthReading>) {
        let t = Instant::now();
        self.inner.relative_depths(v, j, d, out);
        self.joint_ns.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }
}

/// Runs `f` repeatedly for about `seconds` (at least 3 times, after one
/// warm-up call); returns calls per second.
fn rate(seconds: f64, mut f: impl FnMut()) -> f64 {
    f();
    let started = Instant::now();
    let mut calls = 0u64;
    while calls < 3 || started.elapsed().as_secs_f64() < seconds {
        f();
        calls += 1;
    }
    calls as f64 / started.elapsed().as_secs_f64()
}

/// Score volumes in [0, 1] with a peak per row, as real ones have.
fn random_volumes(batch: usize, planes: usize) -> Vec<f32> {
    use rand::Rng;
    let mut rng = StdRng::seed_from_u64(batch as u64);
    let mut v = vec![0.0f32; batch * JOINTS * planes];
    for row in v.chunks_exact_mut(planes) {
        let peak = rng.random_range(0.0..planes as f32);
        for (d, x) in row.iter_mut().enumerate() {
            *x = (-((d as f32 - peak) / 4.0).powi(2)).exp() * rng.random_range(0.5..1.0);
        }
    }
    v
}

fn synthetic_frames(rig: &Rig, people: &[[nalgebra::Point3<f64>; 17]], n: usize) -> Vec<Frame> {
    let mut rng = StdRng::seed_from_u64(1);
    (0..n)
        .map(|i| observe(rig, people, &ObserveParams { noise_px: 1.0 }, i as u64, &mut rng).0)
        .collect()
}

/// People standing on a grid around the origin, 1 m apart.
fn grid_people(n: usize) -> Vec<[nalgebra::Point3<f64>; 17]> {
    let side = (n as f64).sqrt().ceil() as usize;
    (0..n)
        .map(|i| {
            let (x, y) = ((i % side) as f64, (i / side) as f64);
            let offset = (side as f64 - 1.0) / 2.0;
            Figure::standing((x - offset) * 1000.0, (y - offset) * 1000.0, i as f64).joints()
        })
        .collect()
}

/// A ring of `cameras` cameras 7 m out, looking at the middle.
fn ring_rig(cameras: usize) -> Rig {
    let config = RandomRigConfig {
        cameras: [cameras, cameras],
        radius_mm: [7000.0, 7000.0],
        sizes: vec![(1920, 1080)],
        fov_deg: [70.0, 70.0],
        ..Default::default()
    };
    random_rig(&config, &mut StdRng::seed_from_u64(cameras as u64))
}

/// Figures of the whole pipeline on one scene's frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameFigures {
    /// Frames per second, one frame at a time.
    #[serde(rename = "stream", serialize_with = "rounded")]
    pub stream_fps: f64,
    /// Frames per second, many frames across the cores.
    #[serde(rename = "batched", serialize_with = "rounded")]
    pub batched_fps: f64,
    /// Shares of one stream frame.
    #[serde(rename = "stream_shares")]
    pub shares: Shares,
}

/// Where the time of one stream frame goes (shares sum to 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Shares {
    pub score_volumes: f64,
    pub posenet: f64,
    pub jointnet: f64,
    pub fusion: f64,
}

impl Shares {
    /// Score volumes, PoseNet, JointNet, fusion.
    pub fn to_array(self) -> [f64; 4] {
        [self.score_volumes, self.posenet, self.jointnet, self.fusion]
    }
}

/// Figures of one kernel: the networks by batch size ([`BATCHES`]) and the
/// frames of both scenes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KernelFigures {
    #[serde(skip)]
    pub kernel: Kernel,
    /// JointNet poses per second at each batch size.
    #[serde(rename = "jointnet_poses_per_s", serialize_with = "by_batch")]
    pub jointnet: Vec<f64>,
    /// PoseNet poses per second at each batch size.
    #[serde(rename = "posenet_poses_per_s", serialize_with = "by_batch")]
    pub posenet: Vec<f64>,
    /// JointNet GFLOP/s at each batch size.
    #[serde(serialize_with = "by_batch")]
    pub jointnet_gflops: Vec<f64>,
    #[serde(rename = "fps_shelf")]
    pub shelf: FrameFigures,
    #[serde(rename = "fps_campus")]
    pub campus: FrameFigures,
}

/// Milliseconds per stream frame against persons (on 5 cameras) and
/// cameras (with 4 persons).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curves {
    #[serde(rename = "ms_per_frame_by_persons_5_cameras", serialize_with = "by_count")]
    pub persons: Vec<(usize, f64)>,
    #[serde(rename = "ms_per_frame_by_cameras_4_persons", serialize_with = "by_count")]
    pub cameras: Vec<(usize, f64)>,
}

/// A whole benchmark: the CPU, the default kernel's name, every kernel measured (by
/// name, in the order measured) and, if asked for, the cost curves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedReport {
    /// The CPU measured on: figures from two CPUs are never one ratio.
    pub cpu: crate::cpu::Cpu,
    pub kernel: &'static str,
    #[serde(serialize_with = "by_kernel")]
    pub kernels: Vec<KernelFigures>,
    #[serde(flatten)]
    pub curves: Option<Curves>,
    /// The fast preset's frames, where its model could be had.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fast: Option<FastFigures>,
}

/// The `--fast` preset (issue 19) on the frames of both scenes with the
/// default kernel: its model's name and, if asked for, its cost curves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FastFigures {
    pub model: String,
    #[serde(rename = "fps_shelf")]
    pub shelf: FrameFigures,
    #[serde(rename = "fps_campus")]
    pub campus: FrameFigures,
    #[serde(flatten)]
    pub curves: Option<Curves>,
}

fn rounded<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(v.round())
}

fn by_batch<S: Serializer>(values: &[f64], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(BATCHES.iter().zip(values).map(|(b, v)| (b.to_string(), v.round())))
}

fn by_count<S: Serializer>(values: &[(usize, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(values.iter().map(|(n, ms)| (n.to_string(), ms)))
}

fn by_kernel<S: Serializer>(figures: &[KernelFigures], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(figures.iter().map(|f| (f.kernel.name(), f)))
}

/// The benchmark's model check: COCO-17 (the built-in scenes' joints).
pub fn check_model(model: &Model) -> Result<(), SpeedError> {
    if model.joints() == JOINTS { Ok(()) } else { Err(SpeedError::Model) }
}

fn frame_figures(
    engine: &Engine,
    config: &SweepConfig,
    scene: &Scene,
    seconds: f64,
) -> Result<FrameFigures, SpeedError> {
    let (rig, frames) = (&scene.rig, &scene.frames);
    let timed = Timed { inner: engine, person_ns: AtomicU64::new(0), joint_ns: AtomicU64::new(0) };
    let simd = engine.kernel().simd();
    let est = Estimator::new(rig, config.clone(), &timed)?.with_simd(simd);
    let mut ws = Workspace::default();
    let (mut sweep_ns, mut fuse_ns) = (0u128, 0u128);
    let mut i = 0;
    let stream_fps = rate(seconds, || {
        let frame = &frames[i % frames.len()];
        i += 1;
        let t = Instant::now();
        let views = est.view_poses(frame, &mut ws);
        let t_views = t.elapsed().as_nanos();
        let t = Instant::now();
        std::hint::black_box(sweeppose_core::fuse::fuse(rig, &views, &config.fusion));
        fuse_ns += t.elapsed().as_nanos();
        sweep_ns += t_views;
    });
    // The warm-up call is in the sums too; shares are ratios, so that is fine.
    let person = timed.person_ns.load(Ordering::Relaxed) as f64;
    let joint = timed.joint_ns.load(Ordering::Relaxed) as f64;
    let volumes = (sweep_ns as f64 - person - joint).max(0.0);
    let total = volumes + person + joint + fuse_ns as f64;
    let shares = Shares {
        score_volumes: volumes / total,
        posenet: person / total,
        jointnet: joint / total,
        fusion: fuse_ns as f64 / total,
    };
    let est = Estimator::new(rig, config.clone(), engine)?.with_simd(simd);
    let batched_fps = frames.len() as f64
        * rate(seconds, || {
            let out: Vec<_> = frames
                .par_iter()
                .map_init(Workspace::default, |ws, f| est.estimate(f, ws))
                .collect();
            std::hint::black_box(out);
        });
    Ok(FrameFigures { stream_fps, batched_fps, shares })
}

/// Measures one kernel for about `seconds` per figure.
pub fn measure(
    model: &Model,
    kernel: Kernel,
    scenes: &Scenes,
    seconds: f64,
) -> Result<KernelFigures, SpeedError> {
    let engine = Engine::new(model, kernel)?;
    let mut out = Vec::new();
    let (mut jointnet, mut posenet, mut jointnet_gflops) = (Vec::new(), Vec::new(), Vec::new());
    // Volumes of the model's own shapes: J x D for PoseNet, J x D_rel for
    // JointNet (the release's, and so ORT's, are both 64).
    let (d, d_rel) = (model.config.depth_planes, model.config.relative_planes);
    for b in BATCHES {
        let v = random_volumes(b, d_rel);
        let poses =
            b as f64 * rate(seconds, || engine.relative_depths(&v, JOINTS, d_rel, &mut out));
        jointnet.push(poses);
        jointnet_gflops.push(poses * engine.jointnet_flops(d_rel) / 1e9);
        let v = random_volumes(b, d);
        posenet.push(b as f64 * rate(seconds, || engine.person_depths(&v, JOINTS, d, &mut out)));
    }
    let (shelf, campus) = scene_figures(&engine, model, scenes, seconds)?;
    Ok(KernelFigures { kernel, jointnet, posenet, jointnet_gflops, shelf, campus })
}

/// The frames of both scenes (Shelf-like, Campus-like) with `engine`.
pub fn scene_figures(
    engine: &Engine,
    model: &Model,
    scenes: &Scenes,
    seconds: f64,
) -> Result<(FrameFigures, FrameFigures), SpeedError> {
    Ok((
        frame_figures(engine, &model.config, &scenes.shelf, seconds)?,
        frame_figures(engine, &model.config, &scenes.campus, seconds)?,
    ))
}

/// A rig and synthetic frames of people in front of it.
#[derive(Debug, Clone)]
pub struct Scene {
    pub rig: Rig,
    pub frames: Vec<Frame>,
}

/// The frame figures' two scenes.
#[derive(Debug, Clone)]
pub struct Scenes {
    /// The Shelf rig (5 cameras), 4 people.
    pub shelf: Scene,
    /// The Campus rig (3 cameras), 3 people.
    pub campus: Scene,
}

impl Scenes {
    /// The built-in Shelf-like and Campus-like scenes, 16 frames each.
    pub fn builtin() -> Result<Scenes, SpeedError> {
        let opts = CalibrationOptions::default();
        let shelf =
            voxelpose::parse(Path::new("calibration_shelf.json"), SHELF_CALIBRATION, &opts)?.rig;
        let campus =
            voxelpose::parse(Path::new("calibration_campus.json"), CAMPUS_CALIBRATION, &opts)?.rig;
        let shelf_people = [
            Figure::standing(-500.0, -800.0, 0.4).joints(),
            Figure { arm_raise: 1.2, ..Figure::standing(800.0, 700.0, 2.5) }.joints(),
            Figure::standing(1600.0, -1000.0, -1.3).joints(),
            Figure { stride: 0.3, ..Figure::standing(200.0, 300.0, 1.0) }.joints(),
        ];
        let campus_people = [
            Figure::standing(1000.0, 2000.0, 0.4).joints(),
            Figure::standing(3500.0, 4500.0, 2.0).joints(),
            Figure { arm_raise: 1.0, ..Figure::standing(5500.0, 1500.0, -1.0) }.joints(),
        ];
        Ok(Scenes {
            shelf: Scene { frames: synthetic_frames(&shelf, &shelf_people, 16), rig: shelf },
            campus: Scene { frames: synthetic_frames(&campus, &campus_people, 16), rig: campus },
        })
    }
}

/// Milliseconds per frame, one frame at a time, on a ring of `cameras`
/// cameras with `persons` people.
pub fn frame_ms(
    engine: &Engine,
    model: &Model,
    cameras: usize,
    persons: usize,
    seconds: f64,
) -> Result<f64, SpeedError> {
    let rig = ring_rig(cameras);
    let frames = synthetic_frames(&rig, &grid_people(persons), 4);
    let est = Estimator::new(&rig, model.config.clone(), engine)?.with_simd(engine.kernel().simd());
    let mut ws = Workspace::default();
    let mut i = 0;
    let fps = rate(seconds, || {
        std::hint::black_box(est.estimate(&frames[i % frames.len()], &mut ws));
        i += 1;
    });
    Ok(1000.0 / fps)
}

/// The cost curves ([`CURVE_PERSONS`], [`CURVE_CAMERAS`]) with `engine`.
pub fn curves(engine: &Engine, model: &Model, seconds: f64) -> Result<Curves, SpeedError> {
    let ms = |cameras, persons| frame_ms(engine, model, cameras, persons, seconds);
    let persons = CURVE_PERSONS
        .into_iter()
        .map(|p| Ok((p, ms(5, p)?)))
        .collect::<Result<Vec<_>, SpeedError>>()?;
    let cameras = CURVE_CAMERAS
        .into_iter()
        .map(|c| Ok((c, ms(c, 4)?)))
        .collect::<Result<Vec<_>, SpeedError>>()?;
    Ok(Curves { persons, cameras })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(stream: f64, batched: f64) -> FrameFigures {
        FrameFigures {
            stream_fps: stream,
            batched_fps: batched,
            shares: Shares { score_volumes: 0.5, posenet: 0.25, jointnet: 0.125, fusion: 0.125 },
        }
    }

    #[test]
    fn the_report_serialises_to_the_bench_json_document() {
        let report = SpeedReport {
            cpu: crate::cpu::Cpu::parse(
                "model name : X\ncpu family : 6\nmodel : 143\nflags : avx2 amx_bf16",
            ),
            kernel: Kernel::Portable.name(),
            kernels: vec![KernelFigures {
                kernel: Kernel::Portable,
                jointnet: vec![10.4, 150.6, 640.0],
                posenet: vec![20.0, 300.0, 1280.5],
                jointnet_gflops: vec![0.4, 1.6, 2.0],
                shelf: frames(99.6, 400.2),
                campus: frames(120.0, 480.0),
            }],
            curves: Some(Curves { persons: vec![(1, 2.5), (2, 3.25)], cameras: vec![(2, 1.5)] }),
            fast: None,
        };
        let shares = r#""stream_shares":{"score_volumes":0.5,"posenet":0.25,"jointnet":0.125,"fusion":0.125}"#;
        let want = format!(
            r#"{{"cpu":{{"model":"X","family":6,"model_number":143,"flags":["avx2","amx_bf16"]}},"kernel":"{k}","kernels":{{"{k}":{{"jointnet_poses_per_s":{{"1":10.0,"15":151.0,"64":640.0}},"posenet_poses_per_s":{{"1":20.0,"15":300.0,"64":1281.0}},"jointnet_gflops":{{"1":0.0,"15":2.0,"64":2.0}},"fps_shelf":{{"stream":100.0,"batched":400.0,{shares}}},"fps_campus":{{"stream":120.0,"batched":480.0,{shares}}}}}}},"ms_per_frame_by_persons_5_cameras":{{"1":2.5,"2":3.25}},"ms_per_frame_by_cameras_4_persons":{{"2":1.5}}}}"#,
            k = Kernel::Portable.name()
        );
        assert_eq!(serde_json::to_string(&report).expect("serialises"), want);
        // Without curves the document has no curve keys.
        let bare = SpeedReport { curves: None, ..report };
        let doc = serde_json::to_value(&bare).expect("serialises");
        assert_eq!(doc.as_object().map(|o| o.len()), Some(3));
        // The fast preset's object: its model and both scenes' frames.
        let fast = FastFigures {
            model: "shelf-fast".into(),
            shelf: frames(500.4, 900.0),
            campus: frames(800.0, 1200.0),
            curves: None,
        };
        let doc =
            serde_json::to_value(SpeedReport { fast: Some(fast), ..bare }).expect("serialises");
        assert_eq!(doc["fast"]["model"], "shelf-fast");
        assert_eq!(doc["fast"]["fps_shelf"]["stream"], 500.0);
        assert_eq!(doc["fast"]["fps_campus"]["batched"], 1200.0);
    }

    #[test]
    fn the_builtin_scenes_have_their_cameras_and_people() {
        let scenes = Scenes::builtin().expect("built-in calibrations parse");
        assert_eq!(scenes.shelf.rig.len(), 5);
        assert_eq!(scenes.campus.rig.len(), 3);
        assert_eq!(scenes.shelf.frames.len(), 16);
        for scene in [&scenes.shelf, &scenes.campus] {
            let frame = &scene.frames[0];
            assert_eq!(frame.views.len(), scene.rig.len());
            assert!(frame.views.iter().map(Vec::len).sum::<usize>() >= 3);
        }
    }

    #[test]
    fn rate_counts_calls_per_second() {
        let mut calls = 0;
        let r = rate(0.0, || calls += 1);
        // One warm-up call and at least three timed ones.
        assert_eq!(calls, 4);
        assert!(r > 0.0 && r.is_finite());
    }

    #[test]
    fn grid_people_stand_a_metre_apart_around_the_origin() {
        let people = grid_people(4);
        assert_eq!(people.len(), 4);
        // The middle of the hips does not turn with the heading.
        let hips = |p: &[nalgebra::Point3<f64>; 17]| nalgebra::center(&p[11], &p[12]);
        let d = (hips(&people[0]) - hips(&people[1])).xy().norm();
        assert!((d - 1000.0).abs() < 50.0, "{d}");
        let mean_x: f64 = people.iter().map(|p| hips(p).x).sum::<f64>() / 4.0;
        assert!(mean_x.abs() < 100.0, "{mean_x}");
    }
}
