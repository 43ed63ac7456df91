//! What the command line shows: messages and progress bars on stderr (none
//! with `--quiet` or on a pipe), results on stdout.

/// Settled once: whether messages go to stderr.
#[derive(Clone, Copy)]
pub struct Output {
    pub quiet: bool,
}

impl Output {
    /// A message for the user on stderr, unless quiet.
    pub fn note(&self, msg: &str) {
        if !self.quiet {
            eprintln!("{msg}");
        }
    }

    /// A progress bar on a terminal; hidden when quiet or stderr is a pipe,
    /// so callers never branch.
    pub fn progress(&self, len: u64, what: &str) -> indicatif::ProgressBar {
        use std::io::IsTerminal;
        if self.quiet || !std::io::stderr().is_terminal() {
            return indicatif::ProgressBar::hidden();
        }
        let bar = indicatif::ProgressBar::new(len);
        let template = format!(
            "{{bar:40}} {{pos}}/{{len}} {what} [{{elapsed_precise}} < {{eta_precise}}] {{msg}}"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style);
        }
        bar
    }
}

/// Prints a result on stdout: with `json` as one JSON document, else as
/// the Markdown table it stands for.
pub fn print_report(report: &impl sweeppose_eval::Report, json: bool) -> anyhow::Result<()> {
    if json {
        let text = serde_json::to_string_pretty(report)
            .map_err(|e| anyhow::anyhow!("writing the result as JSON: {e}"))?;
        println!("{text}");
    } else {
        print!("{}", report.to_markdown());
    }
    Ok(())
}

/// Runs `pipeline` over a whole recording as a file gets it
/// ([`sweeppose_core::Pipeline::run_detections`]: in the output joint set)
/// with a progress bar; returns the poses, their joint set and the seconds
/// it took.
pub fn run_detections(
    pipeline: &sweeppose_core::Pipeline,
    detections: &sweeppose_core::Detections,
    out: Output,
) -> anyhow::Result<(Vec<sweeppose_core::pose::Frame3d>, sweeppose_core::Skeleton, f64)> {
    note_planes(pipeline, out);
    let bar = out.progress(detections.frames.len() as u64, "frames");
    let started = std::time::Instant::now();
    let (poses, skeleton) = pipeline.run_detections(detections, &|| bar.inc(1))?;
    let elapsed = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((poses, skeleton, elapsed))
}

/// Runs `pipeline` over `frames` (in parallel, in frame order) with a
/// progress bar; returns the poses and the seconds it took.
pub fn run_pipeline(
    pipeline: &sweeppose_core::Pipeline,
    frames: &[sweeppose_core::pose::Frame],
    out: Output,
) -> anyhow::Result<(Vec<sweeppose_core::pose::Frame3d>, f64)> {
    note_planes(pipeline, out);
    let bar = out.progress(frames.len() as u64, "frames");
    let started = std::time::Instant::now();
    let poses = pipeline.run_with_progress(frames, &|| bar.inc(1))?;
    let elapsed = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok((poses, elapsed))
}

/// Prints the rig's warnings and the person depth planes each target camera uses.
pub fn note_planes(pipeline: &sweeppose_core::Pipeline, out: Output) {
    for w in pipeline.rig().warnings() {
        out.note(&format!("warning: {w}"));
    }
    let (Some(config), Some(planes)) = (pipeline.config(), pipeline.person_planes()) else {
        return;
    };
    for (cam, planes) in pipeline.rig().cameras.iter().zip(planes) {
        out.note(&format!(
            "camera {}: person depth planes {:.0}..{:.0} mm ({} planes{})",
            cam.name,
            planes.first_mm,
            planes.last_mm,
            planes.count,
            if config.depth_range_mm.is_some() { "" } else { ", derived from the rig" }
        ));
    }
}
