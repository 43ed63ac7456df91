//! `sweeppose eval depth-recall`: how often the first stage's person depth
//! lands within a threshold of the truth, per method, on synthetic scenes:
//! a table and the paper's person-level depth recall curve as a PNG.

use crate::cli::args::{SceneArgs, scene_set};
use crate::cli::output::{Output, print_report};
use std::path::PathBuf;
use sweeppose_core::Pipeline;
use sweeppose_eval::depth_recall::DepthRecallTable;
use sweeppose_eval::synthetic::{SyntheticFrame, person_depth_errors};

#[derive(clap::Args)]
pub struct DepthRecallArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Models to compare, a curve each.
    #[arg(long, num_args = 1..)]
    models: Vec<PathBuf>,
    /// Names for the models' rows and curves, comma separated, in order
    /// (default: the file names).
    #[arg(long, value_delimiter = ',')]
    names: Vec<String>,
    /// Add the learning-free reading (argmax of the joint-summed score volume).
    #[arg(long)]
    learning_free: bool,
    /// Draw the curves into this PNG.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Largest threshold the curves show, mm.
    #[arg(long, default_value_t = 500.0)]
    max_mm: f64,
}

pub fn run(a: DepthRecallArgs, json: bool, out: Output) -> anyhow::Result<()> {
    if a.models.is_empty() && !a.learning_free {
        anyhow::bail!("give --models FILE... and/or --learning-free");
    }
    if !a.names.is_empty() && a.names.len() != a.models.len() {
        anyhow::bail!("--names gives {} names for {} models", a.names.len(), a.models.len());
    }
    if !(a.max_mm > 0.0 && a.max_mm.is_finite()) {
        anyhow::bail!("--max-mm must be a positive number");
    }
    let scenes = scene_set(&a.scene, out)?;
    let kernel = sweeppose_core::Options::default().resolve_kernel()?;
    let mut series: Vec<(String, Vec<f64>)> = Vec::new();
    for (i, path) in a.models.iter().enumerate() {
        let name = a.names.get(i).cloned().unwrap_or_else(|| {
            path.file_name()
                .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into())
        });
        let pipeline = Pipeline::builder(scenes.rig.clone())
            .model(crate::cli::args::load_model(path)?)
            .kernel(kernel)
            .build()?;
        series.push((name, depth_errors(&pipeline, &scenes.frames)?));
    }
    if a.learning_free {
        let pipeline = Pipeline::builder(scenes.rig.clone()).kernel(kernel).build()?;
        series.push(("learning-free".into(), depth_errors(&pipeline, &scenes.frames)?));
    }
    print_report(&DepthRecallTable::new(scenes.frames.len(), &series), json)?;
    if let Some(png) = &a.png {
        let caption = format!("person depth recall, {} synthetic frames", scenes.frames.len());
        sweeppose_render::curves::depth_recall_png(&series, a.max_mm, &caption, png)?;
        out.note(&format!("wrote {}", png.display()));
    }
    Ok(())
}

/// The person depth errors of a plane-sweep pipeline's first stage on `set`.
fn depth_errors(pipeline: &Pipeline, set: &[SyntheticFrame]) -> anyhow::Result<Vec<f64>> {
    let estimator = pipeline
        .estimator()
        .ok_or_else(|| anyhow::anyhow!("person depth recall needs a plane-sweep method"))?;
    Ok(person_depth_errors(estimator, set))
}
