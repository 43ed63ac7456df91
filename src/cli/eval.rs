//! `sweeppose eval`: the benchmark tables.

use super::Output;
use std::path::PathBuf;
use sweeppose::eval::benchmark::{EVALUATED_ACTORS, read_actors_gt};
use sweeppose::eval::pcp::{Dataset, evaluate};
use sweeppose::io::output::jsonl::read_poses;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Score a predictions file (JSON Lines) against Shelf/Campus ground truth.
    Pcp(PcpArgs),
}

#[derive(clap::Args)]
struct PcpArgs {
    /// shelf or campus (decides the head rule and the test frames).
    #[arg(long)]
    dataset: Dataset,
    /// actorsGT.mat.
    #[arg(long)]
    gt: PathBuf,
    /// Predictions, sweeppose JSON Lines.
    #[arg(long)]
    pred: PathBuf,
    /// Frames A..B instead of the protocol's test frames.
    #[arg(long, value_parser = super::detections::parse_range)]
    frames: Option<std::ops::RangeInclusive<u64>>,
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    match args.what {
        What::Pcp(a) => {
            let gt = read_actors_gt(&a.gt)?;
            let pred = read_poses(&a.pred)?;
            let frames: Vec<(u64, u64)> = match &a.frames {
                Some(r) => vec![(*r.start(), *r.end())],
                None => a.dataset.test_frames().to_vec(),
            };
            let report = evaluate(a.dataset, &gt, &pred, &frames, EVALUATED_ACTORS);
            if report.frames_without_predictions > 0 {
                out.note(&format!(
                    "note: {} of {} evaluated frames have no line in {} (counted as no detection)",
                    report.frames_without_predictions,
                    report.frames,
                    a.pred.display()
                ));
            }
            println!("{} PCP (%)\n", a.dataset.name());
            print!("{}", report.to_markdown());
            Ok(())
        }
    }
}
