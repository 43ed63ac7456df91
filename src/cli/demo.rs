//! `sweeppose demo`: the whole pipeline on data built into the binary, with no
//! arguments. People from a held-out MoCap clip move on the Shelf rig, the
//! cameras see them with noise and detector failures, the shipped Shelf model
//! (and, for comparison, the learning-free mode) reconstructs them, and the
//! demo prints accuracy and speed and writes poses, detections and a picture.

use super::Output;
use anyhow::Context;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use sweeppose_core::Pipeline;
use sweeppose_core::nets::Model;
use sweeppose_core::pose::{Frame, Frame3d};
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::synth::scene::{SceneConfig, observe_scene};
use sweeppose_core::synth::sequence::place_motion;
use sweeppose_core::track::{Tracker, TrackerConfig};
use sweeppose_eval::synthetic::SyntheticScore;
use sweeppose_io::calibration::{CalibrationOptions, voxelpose};
use sweeppose_io::mocap::bvh;
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

const RIG_NAME: &str = "calibration_shelf.json";
const RIG: &str = include_str!("../../tests/data/calibration_shelf.json");
const CLIPS: [(&str, &str); 2] = [
    ("13_11.bvh", include_str!("../../assets/demo/13_11.bvh")),
    ("13_39.bvh", include_str!("../../assets/demo/13_39.bvh")),
];
pub(super) const MODEL_NAME: &str = "models/shelf.safetensors";
pub(super) const MODEL: &[u8] = include_bytes!("../../models/shelf.safetensors");

/// The clips are 120 fps; the demo runs at 30.
const CLIP_STRIDE: usize = 4;
const FPS: f64 = 30.0;
/// Where the people start (world mm, inside Shelf's capture area) and face.
const STARTS: [(f64, f64, f64); 6] = [
    (-300.0, -900.0, 0.3),
    (1400.0, -700.0, 2.0),
    (300.0, 900.0, -1.2),
    (1600.0, 1000.0, 3.0),
    (-700.0, 500.0, -2.4),
    (700.0, -100.0, 1.0),
];

#[derive(clap::Args)]
pub struct Args {
    /// Folder for poses.jsonl, detections.jsonl and the picture.
    #[arg(long, default_value = "sweeppose-demo")]
    out: PathBuf,
    /// Frames to run (30 per second of motion).
    #[arg(long, default_value_t = 90, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    frames: u64,
    /// People in the scene (1-6).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=6))]
    persons: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Another model instead of the built-in Shelf model.
    #[arg(long)]
    model: Option<PathBuf>,
}

/// Each person's 3D pose per frame: a clip, started at a random point,
/// played forwards and backwards so it never jumps.
fn people_over_time(
    frames: usize,
    persons: usize,
    rng: &mut StdRng,
) -> anyhow::Result<Vec<Vec<[nalgebra::Point3<f64>; 17]>>> {
    let mut clips = Vec::new();
    for (name, text) in CLIPS {
        let path = Path::new(name);
        let motion = bvh::to_motion(path, &bvh::parse(path, text)?)?;
        // The reader has already dropped the T-pose cgspeed adds as frame 1.
        let poses: Vec<_> = motion
            .frames
            .iter()
            .zip(&motion.valid)
            .step_by(CLIP_STRIDE)
            .filter(|(_, v)| v.iter().all(|&ok| ok))
            .map(|(f, _)| *f)
            .collect();
        anyhow::ensure!(poses.len() >= 2, "built-in clip {name} has no usable poses");
        clips.push(poses);
    }
    let mut out = Vec::with_capacity(persons);
    for (p, &(x, y, yaw)) in STARTS.iter().enumerate().take(persons) {
        let clip = &clips[p % clips.len()];
        let placed = place_motion(clip, yaw + rng.random_range(-0.3..0.3), x, y);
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

struct MethodRun {
    name: String,
    frames: Vec<Frame3d>,
    seconds: f64,
    score: SyntheticScore,
}

fn run_method(
    name: String,
    pipeline: &Pipeline,
    detections: &[Frame],
    truth: &[Vec<[nalgebra::Point3<f64>; 17]>],
    out: Output,
) -> anyhow::Result<MethodRun> {
    let bar = out.progress(detections.len() as u64, "frames");
    let started = std::time::Instant::now();
    let frames = pipeline.run_with_progress(detections, &|| bar.inc(1))?;
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let mut score = SyntheticScore::default();
    for (f, people) in frames.iter().zip(truth) {
        score.add_frame(people, &f.poses);
    }
    Ok(MethodRun { name, frames, seconds, score })
}

fn create(path: &Path) -> anyhow::Result<std::io::BufWriter<std::fs::File>> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    Ok(std::io::BufWriter::new(f))
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let rig = voxelpose::parse(Path::new(RIG_NAME), RIG, &CalibrationOptions::default())?.rig;
    let (model, model_name) = match &args.model {
        Some(p) => (Model::load(p)?, p.display().to_string()),
        None => {
            (Model::from_bytes(Path::new(MODEL_NAME), MODEL)?, format!("{MODEL_NAME} (built in)"))
        }
    };
    let frames = args.frames as usize;
    let mut rng = StdRng::seed_from_u64(args.seed);
    let tracks = people_over_time(frames, args.persons as usize, &mut rng)?;
    let truth: Vec<Vec<_>> = (0..frames).map(|t| tracks.iter().map(|p| p[t]).collect()).collect();
    // 1 px noise and the training's detector failures: missed joints and
    // people, left/right swaps, false positives.
    let scene = SceneConfig::default();
    let detections: Vec<Frame> = truth
        .iter()
        .enumerate()
        .map(|(t, people)| observe_scene(&rig, people, &scene, t as u64, &mut rng).frame)
        .collect();
    out.note(&format!(
        "demo: {} people from CMU subject 13 (held out of training) on the Shelf rig ({} cameras), {frames} frames at {FPS} fps, 1 px noise with detector failures",
        args.persons,
        rig.len()
    ));
    let kernel = super::kernel_from_env()?;
    let networks = Pipeline::builder(rig.clone()).model(model).kernel(kernel).build()?;
    let learning_free = Pipeline::builder(rig.clone()).kernel(kernel).build()?;
    let mut runs = vec![
        run_method(model_name, &networks, &detections, &truth, out)?,
        run_method("learning-free".into(), &learning_free, &detections, &truth, out)?,
    ];

    println!("| method | MPJPE (mm) | PCP (%) | people found | ghosts per frame | frames/s |");
    println!("|---|---:|---:|---:|---:|---:|");
    for r in &runs {
        println!(
            "| {} | {:.1} | {:.1} | {:.1} % | {:.2} | {:.0} |",
            r.name,
            r.score.mpjpe_mm(),
            r.score.pcp_percent(),
            100.0 * r.score.recall(),
            r.score.ghosts_per_frame(),
            frames as f64 / r.seconds.max(1e-9)
        );
    }

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut poses = runs.swap_remove(0).frames;
    let mut tracker = Tracker::new(TrackerConfig::default());
    for f in &mut poses {
        tracker.update(f);
    }
    let poses_path = args.out.join("poses.jsonl");
    let mut w = JsonlWriter::new(create(&poses_path)?);
    for f in &poses {
        w.write_frame(f, Skeleton::Coco17)?;
    }
    w.finish().with_context(|| format!("writing {}", poses_path.display()))?;
    let det_path = args.out.join("detections.jsonl");
    let mut d = create(&det_path)?;
    sweeppose_io::detections::jsonl::write(&mut d, &rig, &detections)
        .and_then(|()| std::io::Write::flush(&mut d))
        .with_context(|| format!("writing {}", det_path.display()))?;
    let shown = frames / 2;
    let png = args.out.join(format!("frame_{shown:04}.png"));
    sweeppose_render::frame_png(
        &png,
        &rig,
        &poses[shown],
        Some(&detections[shown]),
        &sweeppose_render::RenderOptions::default(),
    )?;
    out.note(&format!(
        "wrote {} (tracked), {} and {} in {}",
        poses_path.display(),
        det_path.display(),
        png.display(),
        args.out.display()
    ));
    Ok(())
}
