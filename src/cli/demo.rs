//! `sweeppose demo`: the whole pipeline on data built into the binary, with no
//! arguments. People from a held-out MoCap clip move on the Shelf rig, the
//! cameras see them with noise and detector failures, the shipped Shelf model
//! (and, for comparison, the learning-free mode) reconstructs them, and the
//! demo prints accuracy and speed and writes poses, detections and a picture.

use super::args::load_model;
use super::builtin;
use super::output::{Output, print_report};
use anyhow::Context;
use std::path::{Path, PathBuf};
use sweeppose_core::Pipeline;
use sweeppose_core::pose::Frame3d;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_core::track::{TrackerConfig, track_run};
use sweeppose_eval::demo::{DemoReport, DemoRow, DemoScene, FPS};
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

use sweeppose_eval::demo::DEMO_MODEL as MODEL;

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
    /// Print the accuracy and speed table as one JSON document instead.
    #[arg(long)]
    json: bool,
}

/// Runs `pipeline` over the scene's detections with a progress bar, and
/// scores it; returns the poses too.
fn run_method(
    name: String,
    pipeline: &Pipeline,
    scene: &DemoScene,
    out: Output,
) -> anyhow::Result<(DemoRow, Vec<Frame3d>)> {
    let bar = out.progress(scene.detections.len() as u64, "frames");
    let started = std::time::Instant::now();
    let frames = pipeline.run_with_progress(&scene.detections, &|| bar.inc(1))?;
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((DemoRow::new(name, scene, &frames, seconds), frames))
}

fn create(path: &Path) -> anyhow::Result<std::io::BufWriter<std::fs::File>> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    Ok(std::io::BufWriter::new(f))
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let rig = builtin::shelf_rig()?;
    let (model, model_name) = match &args.model {
        Some(p) => (load_model(p)?, p.display().to_string()),
        None => (load_model(MODEL.as_ref())?, format!("models/{MODEL}.safetensors (built in)")),
    };
    let frames = args.frames as usize;
    let clips = builtin::clips()?;
    let scene =
        sweeppose_eval::demo::scene(&rig, &clips, frames, args.persons as usize, args.seed)?;
    out.note(&format!(
        "demo: {} people from CMU subject 13 (held out of training) on the Shelf rig ({} cameras), {frames} frames at {FPS} fps, 1 px noise with detector failures",
        args.persons,
        rig.len()
    ));
    let kernel = sweeppose_core::Options::default().resolve_kernel()?;
    let networks = Pipeline::builder(rig.clone()).model(model).kernel(kernel).build()?;
    let learning_free = Pipeline::builder(rig.clone()).kernel(kernel).build()?;
    let (row, mut poses) = run_method(model_name, &networks, &scene, out)?;
    let (free_row, _) = run_method("learning-free".into(), &learning_free, &scene, out)?;
    let report = DemoReport {
        frames,
        persons: args.persons as usize,
        cameras: rig.len(),
        rows: vec![row, free_row],
    };
    print_report(&report, args.json)?;

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    track_run(&mut poses, TrackerConfig::default());
    let poses_path = args.out.join("poses.jsonl");
    let mut w = JsonlWriter::new(create(&poses_path)?);
    for f in &poses {
        w.write_frame(f, Skeleton::Coco17)?;
    }
    w.finish().with_context(|| format!("writing {}", poses_path.display()))?;
    let det_path = args.out.join("detections.jsonl");
    let mut d = create(&det_path)?;
    sweeppose_io::detections::jsonl::write(&mut d, &rig, &scene.detections)
        .and_then(|()| std::io::Write::flush(&mut d))
        .with_context(|| format!("writing {}", det_path.display()))?;
    let shown = frames / 2;
    let png = args.out.join(format!("frame_{shown:04}.png"));
    sweeppose_render::frame_png(
        &png,
        &rig,
        &poses[shown],
        Some(&scene.detections[shown]),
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
