//! `sweeppose eval depth-recall`: how often the first stage's person depth
//! lands within a threshold of the truth, per method, on synthetic scenes:
//! a table and the paper's person-level depth recall curve as a PNG.

use super::Output;
use super::eval::{SceneArgs, scene_set};
use std::path::PathBuf;
use sweeppose_core::config::SweepConfig;
use sweeppose_core::estimate::LearningFree;
use sweeppose_core::nets::Model;
use sweeppose_eval::synthetic::{person_depth_errors, recall_at};

/// Thresholds of the table, mm.
const THRESHOLDS_MM: [f64; 5] = [25.0, 50.0, 100.0, 200.0, 500.0];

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

pub fn run(a: DepthRecallArgs, out: Output) -> anyhow::Result<()> {
    if a.models.is_empty() && !a.learning_free {
        anyhow::bail!("give --models FILE... and/or --learning-free");
    }
    if !a.names.is_empty() && a.names.len() != a.models.len() {
        anyhow::bail!("--names gives {} names for {} models", a.names.len(), a.models.len());
    }
    if !(a.max_mm > 0.0 && a.max_mm.is_finite()) {
        anyhow::bail!("--max-mm must be a positive number");
    }
    let (rig, set) = scene_set(&a.scene, out)?;
    let mut series: Vec<(String, Vec<f64>)> = Vec::new();
    for (i, path) in a.models.iter().enumerate() {
        let model = Model::load(path)?;
        let name = a.names.get(i).cloned().unwrap_or_else(|| {
            path.file_name()
                .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into())
        });
        let estimator = super::estimator(&rig, model.config.clone(), super::engine_for(&model)?)?;
        series.push((name, person_depth_errors(&estimator, &set)));
    }
    if a.learning_free {
        let estimator = super::estimator(&rig, SweepConfig::default(), LearningFree)?;
        series.push(("learning-free".into(), person_depth_errors(&estimator, &set)));
    }
    let header: Vec<String> = THRESHOLDS_MM.iter().map(|t| format!("≤ {t:.0} mm")).collect();
    println!("| method | detections | {} | median error (mm) |", header.join(" | "));
    println!("|---|---:|{}---:|", "---:|".repeat(THRESHOLDS_MM.len()));
    for (name, errors) in &series {
        let cells: Vec<String> = THRESHOLDS_MM
            .iter()
            .map(|&t| format!("{:.1} %", 100.0 * recall_at(errors, t)))
            .collect();
        println!("| {name} | {} | {} | {:.1} |", errors.len(), cells.join(" | "), median(errors));
    }
    if let Some(png) = &a.png {
        let caption = format!("person depth recall, {} synthetic frames", set.len());
        sweeppose_render::curves::depth_recall_png(&series, a.max_mm, &caption, png)?;
        out.note(&format!("wrote {}", png.display()));
    }
    Ok(())
}

fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
