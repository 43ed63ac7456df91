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
//! read to its output flushed; p50, p99 and max, ms) and the frames per second of
//! processing (waiting for input not counted).
//!
//! A frame's work is bounded (`core::budget`): at most `--max-poses-per-view`
//! poses of a view go in, and with `--max-latency-ms` the model's fast
//! variant and then fewer poses where the frame would not fit; a line whose
//! frame was not run whole says what it left out (`"dropped"`), stderr says
//! the first such frame and, at the end, how many there were.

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
    /// A latency budget per frame, ms: where the model would take longer,
    /// the model's fast variant runs, then fewer poses per view (the least
    /// confident left out); each line says what its frame left out.
    #[arg(long, value_name = "MS")]
    max_latency_ms: Option<f64>,
    /// Poses of one view that go into the method at most (the least
    /// confident beyond are left out, and said): a bound on any frame's work.
    #[arg(long, value_name = "N", default_value_t = sweeppose_core::budget::STREAM_MAX_POSES_PER_VIEW)]
    max_poses_per_view: usize,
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
    let budget = budget(&args)?;
    // The fast variant, for a time budget to fall back on where it exists.
    let fallback = budget.max_latency_ms.and(args.options().fast_fallback());
    let fast = match fallback.map(|o| super::args::pipeline(&o, rig)) {
        Some(Ok(p)) => Some(std::sync::Arc::new(p)),
        Some(Err(e)) => {
            out.note(&format!(
                "warning: --max-latency-ms: no fast model to fall back on ({e}); frames over the budget leave poses out"
            ));
            None
        }
        None => None,
    };
    let mut stream = pipeline.stream().with_budget(budget, fast);
    let mut reduced = Reduced::default();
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
        let frame = parsed.into_frame(rig);
        let poses = match stream.estimate_after(&frame, started.elapsed()) {
            Ok(poses) => poses,
            Err(e) => {
                eprintln!("error: {}: line {line_no}: {e}", source.display());
                bad_lines += 1;
                continue;
            }
        };
        let dropped = stream.dropped();
        let note = (!dropped.is_empty()).then(|| dropped_note(dropped, rig));
        if let Some(note) = &note {
            reduced.add(dropped, poses.number, note, out);
        }
        writer
            .write_frame_noted(&poses, Skeleton::Coco17, note.as_ref().map(|n| ("dropped", n)))
            .context("writing stdout")?;
        latencies.push(started.elapsed());
    }
    writer.finish().context("writing stdout")?;
    let busy: Duration = latencies.iter().sum();
    latencies.sort_unstable();
    out.note(&format!(
        "stream: {} frames, {} bad lines; latency p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {:.1} frames/s",
        latencies.len(),
        bad_lines,
        percentile(&latencies, 0.5).as_secs_f64() * 1e3,
        percentile(&latencies, 0.99).as_secs_f64() * 1e3,
        percentile(&latencies, 1.0).as_secs_f64() * 1e3,
        latencies.len() as f64 / busy.as_secs_f64().max(1e-9)
    ));
    if reduced.frames > 0 {
        out.note(&format!(
            "stream: {} frames not run whole ({} on the fast model, {} poses left out)",
            reduced.frames, reduced.fast, reduced.poses
        ));
    }
    Ok(())
}

/// The budget the flags ask for.
fn budget(args: &Args) -> anyhow::Result<sweeppose_core::budget::FrameBudget> {
    if let Some(ms) = args.max_latency_ms {
        anyhow::ensure!(ms > 0.0 && ms.is_finite(), "--max-latency-ms must be a positive number");
    }
    anyhow::ensure!(args.max_poses_per_view >= 1, "--max-poses-per-view must be at least 1");
    Ok(sweeppose_core::budget::FrameBudget {
        max_poses_per_view: args.max_poses_per_view,
        max_latency_ms: args.max_latency_ms,
    })
}

/// A frame's `dropped` as its line says it: cameras by name.
fn dropped_note(
    dropped: &sweeppose_core::budget::Dropped,
    rig: &sweeppose_core::Rig,
) -> serde_json::Value {
    let poses: serde_json::Map<String, serde_json::Value> =
        dropped.poses.iter().map(|&(c, n)| (rig.cameras[c].name.clone(), n.into())).collect();
    let mut note = serde_json::json!({ "fast_model": dropped.fast_model, "poses": poses });
    if let Some(ms) = dropped.planned_ms {
        note["planned_ms"] = ((ms * 100.0).round() / 100.0).into();
    }
    note
}

/// Frames not run whole, for the summary; the first is said when it happens.
#[derive(Default)]
struct Reduced {
    frames: usize,
    fast: usize,
    poses: usize,
}

impl Reduced {
    fn add(
        &mut self,
        dropped: &sweeppose_core::budget::Dropped,
        frame: u64,
        note: &serde_json::Value,
        out: Output,
    ) {
        if self.frames == 0 {
            out.note(&format!(
                "warning: frame {frame}: not run whole: {note} (said on every such line; a summary at the end)"
            ));
        }
        self.frames += 1;
        self.fast += usize::from(dropped.fast_model);
        self.poses += dropped.pose_count();
    }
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
