//! `sweeppose bench`: speed of the inference engine per kernel, and of whole
//! frames, measured here and now.
//!
//! Network figures run random score volumes of the exact shapes (J = 17,
//! D = 64) through each kernel, softmax and depth read-out included, as the
//! ONNX Runtime anchor (`../shared/bench/ort_baseline.py`) includes its
//! softmax. Frame figures run the whole pipeline (score volumes, both
//! networks, fusion) on synthetic frames: Shelf-like (the Shelf rig, 5
//! cameras, 4 people) and Campus-like (the Campus rig, 3 cameras, 3 people),
//! one frame at a time ("stream") and many frames across the cores
//! ("batched").

use super::Output;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use sweeppose_core::estimate::{DepthReader, DepthReading, Estimator, Workspace};
use sweeppose_core::nets::{Engine, Kernel, Model};
use sweeppose_core::pose::Frame;
use sweeppose_core::rig::Rig;
use sweeppose_core::synth::figure::Figure;
use sweeppose_core::synth::rigs::{RandomRigConfig, random_rig};
use sweeppose_core::synth::{ObserveParams, observe};
use sweeppose_io::calibration::{CalibrationOptions, voxelpose};

const SHELF: &str = include_str!("../../tests/data/calibration_shelf.json");
const CAMPUS: &str = include_str!("../../tests/data/calibration_campus.json");
/// Batch sizes of the network figures (the ORT anchor's).
const BATCHES: [usize; 3] = [1, 15, 64];
const PLANES: usize = 64;
const JOINTS: usize = 17;

#[derive(clap::Args)]
pub struct Args {
    /// One JSON object on stdout instead of tables.
    #[arg(long)]
    json: bool,
    /// Kernels to measure (default: every one this CPU has).
    #[arg(long, value_delimiter = ',')]
    kernels: Vec<String>,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 1.0)]
    seconds: f64,
    /// Also measure the cost against persons (1-16) and cameras (2-16) with
    /// the default kernel, print the table and draw it as this PNG.
    #[arg(long)]
    curves: Option<PathBuf>,
    /// A model file (default: the built-in Shelf model; speed does not
    /// depend on the weights).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Only time one frame of CAMERAS cameras in a ring and PERSONS people,
    /// and print the process's peak memory (run it alone to read that).
    #[arg(long, value_name = "CAMERAS,PERSONS", value_parser = parse_frame)]
    frame: Option<(usize, usize)>,
}

fn parse_frame(s: &str) -> Result<(usize, usize), String> {
    let (c, p) = s.split_once(',').ok_or_else(|| format!("'{s}' is not CAMERAS,PERSONS"))?;
    let c: usize = c.trim().parse().map_err(|_| format!("'{c}' is not a camera count"))?;
    let p: usize = p.trim().parse().map_err(|_| format!("'{p}' is not a person count"))?;
    if (2..=64).contains(&c) && (1..=64).contains(&p) {
        Ok((c, p))
    } else {
        Err("cameras must be 2-64 and persons 1-64".into())
    }
}

/// Peak resident memory of this process, MiB (Linux; None elsewhere).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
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
fn random_volumes(batch: usize) -> Vec<f32> {
    use rand::Rng;
    let mut rng = StdRng::seed_from_u64(batch as u64);
    let mut v = vec![0.0f32; batch * JOINTS * PLANES];
    for row in v.chunks_exact_mut(PLANES) {
        let peak = rng.random_range(0.0..PLANES as f32);
        for (d, x) in row.iter_mut().enumerate() {
            *x = (-((d as f32 - peak) / 4.0).powi(2)).exp() * rng.random_range(0.5..1.0);
        }
    }
    v
}

/// Frames with stage timings.
struct FrameFigures {
    stream_fps: f64,
    batched_fps: f64,
    /// Shares of one stream frame: score volumes, PoseNet, JointNet, fusion.
    shares: [f64; 4],
}

fn synthetic_frames(rig: &Rig, people: &[[nalgebra::Point3<f64>; 17]], n: usize) -> Vec<Frame> {
    let mut rng = StdRng::seed_from_u64(1);
    (0..n)
        .map(|i| observe(rig, people, &ObserveParams { noise_px: 1.0 }, i as u64, &mut rng).0)
        .collect()
}

fn frame_figures(
    engine: &Engine,
    config: &sweeppose_core::config::SweepConfig,
    rig: &Rig,
    frames: &[Frame],
    seconds: f64,
) -> anyhow::Result<FrameFigures> {
    let timed = Timed { inner: engine, person_ns: AtomicU64::new(0), joint_ns: AtomicU64::new(0) };
    let simd = engine.kernel().simd();
    let est = Estimator::new(rig, config.clone(), &timed)?.with_simd(simd);
    let mut ws = Workspace::default();
    let (mut sweep_ns, mut fuse_ns, mut count) = (0u128, 0u128, 0u64);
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
        count += 1;
    });
    // The warm-up call is in the sums too; shares are ratios, so that is fine.
    let person = timed.person_ns.load(Ordering::Relaxed) as f64;
    let joint = timed.joint_ns.load(Ordering::Relaxed) as f64;
    let volumes = (sweep_ns as f64 - person - joint).max(0.0);
    let total = volumes + person + joint + fuse_ns as f64;
    let shares = [volumes / total, person / total, joint / total, fuse_ns as f64 / total];
    let _ = count;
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

/// Figures of one kernel.
struct KernelFigures {
    kernel: Kernel,
    jointnet: Vec<f64>,
    posenet: Vec<f64>,
    jointnet_gflops: Vec<f64>,
    shelf: FrameFigures,
    campus: FrameFigures,
}

fn measure(
    model: &Model,
    kernel: Kernel,
    rigs: &Rigs,
    seconds: f64,
) -> anyhow::Result<KernelFigures> {
    let engine = Engine::new(model, kernel)?;
    let mut out = Vec::new();
    let (mut jointnet, mut posenet, mut jointnet_gflops) = (Vec::new(), Vec::new(), Vec::new());
    for b in BATCHES {
        let v = random_volumes(b);
        let poses =
            b as f64 * rate(seconds, || engine.relative_depths(&v, JOINTS, PLANES, &mut out));
        jointnet.push(poses);
        jointnet_gflops.push(poses * engine.jointnet_flops(PLANES) / 1e9);
        posenet
            .push(b as f64 * rate(seconds, || engine.person_depths(&v, JOINTS, PLANES, &mut out)));
    }
    let shelf = frame_figures(&engine, &model.config, &rigs.shelf, &rigs.shelf_frames, seconds)?;
    let campus = frame_figures(&engine, &model.config, &rigs.campus, &rigs.campus_frames, seconds)?;
    Ok(KernelFigures { kernel, jointnet, posenet, jointnet_gflops, shelf, campus })
}

struct Rigs {
    shelf: Rig,
    shelf_frames: Vec<Frame>,
    campus: Rig,
    campus_frames: Vec<Frame>,
}

fn rigs() -> anyhow::Result<Rigs> {
    let opts = CalibrationOptions::default();
    let shelf = voxelpose::parse(Path::new("calibration_shelf.json"), SHELF, &opts)?.rig;
    let campus = voxelpose::parse(Path::new("calibration_campus.json"), CAMPUS, &opts)?.rig;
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
    Ok(Rigs {
        shelf_frames: synthetic_frames(&shelf, &shelf_people, 16),
        shelf,
        campus_frames: synthetic_frames(&campus, &campus_people, 16),
        campus,
    })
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

/// Milliseconds per stream frame against persons and cameras.
struct Curves {
    persons: Vec<(usize, f64)>,
    cameras: Vec<(usize, f64)>,
}

/// Milliseconds per frame, one frame at a time, on a ring of `cameras`
/// cameras with `persons` people.
fn frame_ms(
    engine: &Engine,
    model: &Model,
    cameras: usize,
    persons: usize,
    seconds: f64,
) -> anyhow::Result<f64> {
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

fn curves(engine: &Engine, model: &Model, seconds: f64) -> anyhow::Result<Curves> {
    let ms = |cameras, persons| frame_ms(engine, model, cameras, persons, seconds);
    let persons = [1, 2, 4, 8, 12, 16]
        .into_iter()
        .map(|p| Ok((p, ms(5, p)?)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let cameras = [2, 3, 4, 6, 8, 12, 16]
        .into_iter()
        .map(|c| Ok((c, ms(c, 4)?)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(Curves { persons, cameras })
}

fn kernels(args: &Args) -> anyhow::Result<Vec<Kernel>> {
    if args.kernels.is_empty() {
        return Ok(Kernel::available());
    }
    args.kernels
        .iter()
        .map(|name| {
            let k = Kernel::from_name(name).ok_or_else(|| {
                anyhow::anyhow!(
                    "unknown kernel '{name}' (kernels: {})",
                    Kernel::ALL.map(|k| k.name()).join(", ")
                )
            })?;
            anyhow::ensure!(k.is_available(), "this CPU cannot run the {name} kernel");
            Ok(k)
        })
        .collect()
}

fn by_batch(values: &[f64]) -> serde_json::Value {
    BATCHES.iter().zip(values).map(|(b, v)| (b.to_string(), serde_json::json!(v.round()))).collect()
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    anyhow::ensure!(args.seconds > 0.0 && args.seconds.is_finite(), "--seconds must be positive");
    let model = match &args.model {
        Some(p) => Model::load(p)?,
        None => Model::from_bytes(Path::new(super::demo::MODEL_NAME), super::demo::MODEL)?,
    };
    anyhow::ensure!(
        model.joints() == JOINTS && model.config.depth_planes == PLANES,
        "bench needs a COCO-17 model with {PLANES} depth planes"
    );
    let default = super::kernel_from_env()?;
    if let Some((cameras, persons)) = args.frame {
        let before = peak_rss_mib();
        let ms = frame_ms(&Engine::new(&model, default)?, &model, cameras, persons, args.seconds)?;
        let peak = peak_rss_mib();
        let mib = |m: Option<f64>| m.map_or("unknown".into(), |m| format!("{m:.1} MiB"));
        println!(
            "{cameras} cameras, {persons} persons, {} kernel: {ms:.2} ms per frame; peak resident memory {} (before the frame: {})",
            default.name(),
            mib(peak),
            mib(before)
        );
        return Ok(());
    }
    let rigs = rigs()?;
    let mut figures = Vec::new();
    for kernel in kernels(&args)? {
        out.note(&format!("bench: measuring the {} kernel", kernel.name()));
        figures.push(measure(&model, kernel, &rigs, args.seconds)?);
    }
    let curves = match &args.curves {
        Some(path) => {
            out.note(&format!("bench: cost curves with the {} kernel", default.name()));
            let c = curves(&Engine::new(&model, default)?, &model, args.seconds)?;
            sweeppose_render::curves::cost_curves_png(
                &c.persons,
                &c.cameras,
                default.name(),
                path,
            )?;
            out.note(&format!("wrote {}", path.display()));
            Some(c)
        }
        None => None,
    };
    if args.json {
        let mut kernels = serde_json::Map::new();
        for f in &figures {
            let fps = |x: &FrameFigures| {
                let [volumes, posenet, jointnet, fusion] = x.shares;
                serde_json::json!({
                    "stream": x.stream_fps.round(),
                    "batched": x.batched_fps.round(),
                    "stream_shares": {
                        "score_volumes": volumes, "posenet": posenet,
                        "jointnet": jointnet, "fusion": fusion,
                    },
                })
            };
            kernels.insert(
                f.kernel.name().into(),
                serde_json::json!({
                    "jointnet_poses_per_s": by_batch(&f.jointnet),
                    "posenet_poses_per_s": by_batch(&f.posenet),
                    "jointnet_gflops": by_batch(&f.jointnet_gflops),
                    "fps_shelf": fps(&f.shelf),
                    "fps_campus": fps(&f.campus),
                }),
            );
        }
        let mut doc = serde_json::json!({"kernel": default.name(), "kernels": kernels});
        if let Some(c) = &curves {
            doc["ms_per_frame_by_persons_5_cameras"] =
                c.persons.iter().map(|(p, ms)| (p.to_string(), serde_json::json!(ms))).collect();
            doc["ms_per_frame_by_cameras_4_persons"] =
                c.cameras.iter().map(|(n, ms)| (n.to_string(), serde_json::json!(ms))).collect();
        }
        println!("{doc}");
        return Ok(());
    }
    println!("default kernel: {}", default.name());
    println!();
    println!(
        "| kernel | JointNet poses/s (batch 1 / 15 / 64) | GFLOP/s at 64 | PoseNet poses/s (1 / 15 / 64) |"
    );
    println!("|---|---:|---:|---:|");
    for f in &figures {
        let triple = |v: &[f64]| format!("{:.0} / {:.0} / {:.0}", v[0], v[1], v[2]);
        println!(
            "| {} | {} | {:.0} | {} |",
            f.kernel.name(),
            triple(&f.jointnet),
            f.jointnet_gflops[2],
            triple(&f.posenet)
        );
    }
    println!();
    println!(
        "| kernel | frames | stream fps | batched fps | score volumes | PoseNet | JointNet | fusion |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for f in &figures {
        for (name, x) in
            [("Shelf-like (5 cameras, 4 people)", &f.shelf), ("Campus-like (3, 3)", &f.campus)]
        {
            let s = x.shares.map(|s| format!("{:.0} %", 100.0 * s));
            println!(
                "| {} | {name} | {:.0} | {:.0} | {} | {} | {} | {} |",
                f.kernel.name(),
                x.stream_fps,
                x.batched_fps,
                s[0],
                s[1],
                s[2],
                s[3]
            );
        }
    }
    if let Some(c) = &curves {
        println!();
        println!("| persons (5 cameras) | ms per frame |");
        println!("|---:|---:|");
        for (p, ms) in &c.persons {
            println!("| {p} | {ms:.2} |");
        }
        println!();
        println!("| cameras (4 persons) | ms per frame |");
        println!("|---:|---:|");
        for (n, ms) in &c.cameras {
            println!("| {n} | {ms:.2} |");
        }
    }
    Ok(())
}
