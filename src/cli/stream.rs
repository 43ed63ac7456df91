//! `sweeppose stream`: detection JSON Lines on stdin, one frame per line, to
//! 3D poses on stdout, one line per frame, written and flushed as soon as the
//! frame is done (for live pipelines).
//!
//! Input: the sweeppose detection JSON Lines format (`io::detections::jsonl`),
//! `{"frame": N, "views": {"<camera>": [{"keypoints": [[x, y, c], ...]}]}}`.
//! Output (`--format`): `jsonl`, the JSON Lines pose format of `infer`
//! (default), or `csv` (`io::output::csv`: a header line, then the rows of
//! each frame). A malformed line gives one `error: <stdin>: line N...` line on
//! stderr and the stream goes on; blank lines are skipped. At the end, unless
//! `--quiet`, one line on stderr gives the latency per frame (from the line
//! read to its output flushed; p50 and p99, ms) and the frames per second of
//! processing (waiting for input not counted).

use super::args::{MethodArgs, RigArgs, TrackArgs};
use super::output::{Output, note_planes};
use anyhow::Context;
use std::io::BufRead;
use std::path::Path;
use std::time::{Duration, Instant};
use sweeppose_core::Options;
use sweeppose_core::skeleton::Skeleton;
use sweeppose_io::detections::DetectionOptions;
use sweeppose_io::detections::jsonl::LineParser;
use sweeppose_io::output::PoseWriter;
use sweeppose_io::output::csv::CsvWriter;
use sweeppose_io::output::jsonl::JsonlWriter;

/// What `stream` writes on stdout (formats that can be written a frame at a time).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StreamFormat {
    Jsonl,
    Csv,
}

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    rig: RigArgs,
    #[command(flatten)]
    method: MethodArgs,
    /// Detector joint set of the input: coco17, coco18, body25, body25b, halpe26.
    #[arg(long)]
    skeleton: Option<Skeleton>,
    /// Input camera names to rig camera names: name=rig_name,...
    #[arg(long, value_delimiter = ',', value_parser = parse_pair)]
    camera_map: Vec<(String, String)>,
    /// A line with more 2D poses than this in one view is refused (a bad line).
    #[arg(long, default_value_t = sweeppose_io::detections::DEFAULT_MAX_PERSONS)]
    max_persons: usize,
    #[command(flatten)]
    tracking: TrackArgs,
    /// Output format on stdout.
    #[arg(long, value_enum, default_value = "jsonl")]
    format: StreamFormat,
}

impl Args {
    /// The method's options these flags ask for (a stream leaves the
    /// offline smoothing of a whole run out).
    pub fn options(&self) -> Options {
        self.tracking.apply(self.method.apply(Options::default()))
    }
}

fn parse_pair(s: &str) -> Result<(String, String), String> {
    let (a, b) = s.split_once('=').ok_or_else(|| format!("'{s}' is not name=rig_name"))?;
    Ok((a.trim().to_string(), b.trim().to_string()))
}

/// The value at quantile `q` of sorted values (nearest rank); 0 when empty.
fn percentile(sorted: &[Duration], q: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let cal = args.rig.read(out)?;
    let rig = &cal.rig;
    let options = args.options();
    options.check_stream().map_err(super::args::flag_error)?;
    let pipeline = super::args::pipeline(&options, rig)?;
    note_planes(&pipeline, out);
    let options = DetectionOptions {
        skeleton: args.skeleton,
        camera_map: args.camera_map.clone(),
        max_persons: args.max_persons,
        ..DetectionOptions::default()
    };
    let mut parser = LineParser::new(rig, &options);
    let mut stream = pipeline.stream();
    let stdout = std::io::stdout().lock();
    let mut writer: Box<dyn PoseWriter> = match args.format {
        StreamFormat::Jsonl => Box::new(JsonlWriter::flushing(stdout)),
        StreamFormat::Csv => Box::new(CsvWriter::flushing(stdout)),
    };
    let mut latencies: Vec<Duration> = Vec::new();
    let mut bad_lines = 0usize;
    let source = Path::new("<stdin>");
    let mut input = std::io::stdin().lock();
    let mut raw = Vec::new();
    for line_no in 1.. {
        raw.clear();
        // Bytes, not `lines()`: a line that is not UTF-8 is one bad line,
        // not the end of the stream.
        if input.read_until(b'\n', &mut raw).context("reading stdin")? == 0 {
            break;
        }
        let started = Instant::now();
        let Ok(text) = std::str::from_utf8(&raw) else {
            eprintln!("error: {}: line {line_no}: not UTF-8 text", source.display());
            bad_lines += 1;
            continue;
        };
        // The line end is no part of the JSON; left on, an error at the end
        // of the line would be placed in column 0 of the next.
        let text = text.trim_end_matches(['\n', '\r']);
        let parsed = match parser.parse_line(source, line_no, text) {
            Ok(Some(p)) => p,
            Ok(None) => continue,
            Err(e) => {
                // Errors are printed even with --quiet; one line each.
                eprintln!("error: {e}");
                bad_lines += 1;
                continue;
            }
        };
        let poses = match stream.estimate(&parsed.into_frame(rig)) {
            Ok(poses) => poses,
            Err(e) => {
                eprintln!("error: {}: line {line_no}: {e}", source.display());
                bad_lines += 1;
                continue;
            }
        };
        writer.write_frame(&poses, Skeleton::Coco17).context("writing stdout")?;
        latencies.push(started.elapsed());
    }
    writer.finish().context("writing stdout")?;
    let busy: Duration = latencies.iter().sum();
    latencies.sort_unstable();
    out.note(&format!(
        "stream: {} frames, {} bad lines; latency p50 {:.2} ms, p99 {:.2} ms; {:.1} frames/s",
        latencies.len(),
        bad_lines,
        percentile(&latencies, 0.5).as_secs_f64() * 1e3,
        percentile(&latencies, 0.99).as_secs_f64() * 1e3,
        latencies.len() as f64 / busy.as_secs_f64().max(1e-9)
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let ms = |v: u64| Duration::from_millis(v);
        let v: Vec<Duration> = (1..=100).map(ms).collect();
        assert_eq!(percentile(&v, 0.5), ms(50));
        assert_eq!(percentile(&v, 0.99), ms(99));
        assert_eq!(percentile(&v[..1], 0.99), ms(1));
        assert_eq!(percentile(&[], 0.5), Duration::ZERO);
    }
}
