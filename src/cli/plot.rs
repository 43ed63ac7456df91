//! `sweeppose plot`: pictures of logs and measurements.

use super::Output;
use std::path::PathBuf;
use sweeppose_render::curves::{read_training_log, training_curves_png};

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
    }
}
