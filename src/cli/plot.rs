//! `sweeppose plot`: pictures of logs and measurements.

use super::output::Output;
use std::path::PathBuf;
use sweeppose_render::curves::{
    read_speed_accuracy, read_training_log, speed_accuracy_png, training_curves_png,
};

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// A training log (the CSV `train` writes beside the model) as curves.
    Training {
        /// The CSV log.
        #[arg(long)]
        log: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Title above the curves (default: the log's file name).
        #[arg(long)]
        title: Option<String>,
    },
    /// Accuracy against speed of network variants, from a CSV of
    /// `variant,set,frames_per_s,mpjpe_mm` rows (scripts/fast_models.sh).
    SpeedAccuracy {
        /// The CSV of points.
        #[arg(long)]
        points: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
        /// Title above the plot.
        #[arg(long, default_value = "accuracy against speed")]
        title: String,
    },
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    match args.what {
        What::Training { log, out: png, title } => {
            let curves = read_training_log(&log)?;
            let title = title.unwrap_or_else(|| log.display().to_string());
            training_curves_png(&curves, &title, &png)?;
            out.note(&format!("wrote {}", png.display()));
            Ok(())
        }
        What::SpeedAccuracy { points, out: png, title } => {
            speed_accuracy_png(&read_speed_accuracy(&points)?, &title, &png)?;
            out.note(&format!("wrote {}", png.display()));
            Ok(())
        }
    }
}
