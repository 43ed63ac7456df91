//! The benchmark's result as the Markdown tables `sweeppose bench` prints.

use std::fmt::Write;

use super::{FrameFigures, SpeedReport};
use crate::report::Report;

/// One line into `out` (writing to a `String` cannot fail).
macro_rules! row {
    ($out:expr, $($arg:tt)*) => {
        let _ = writeln!($out, $($arg)*);
    };
}

impl Report for SpeedReport {
    fn to_markdown(&self) -> String {
        let report = self;
        let mut out = String::new();

        row!(out, "CPU: {}", report.cpu.describe());
        row!(out, "default kernel: {}", report.kernel);
        table_head(
            &mut out,
            &[
                "kernel",
                "JointNet poses/s (batch 1 / 15 / 64)",
                "GFLOP/s at 64",
                "PoseNet poses/s (1 / 15 / 64)",
            ],
            1,
        );
        for f in &report.kernels {
            let triple = |v: &[f64]| format!("{:.0} / {:.0} / {:.0}", v[0], v[1], v[2]);
            row!(
                out,
                "| {} | {} | {:.0} | {} |",
                f.kernel.name(),
                triple(&f.jointnet),
                f.jointnet_gflops[2],
                triple(&f.posenet)
            );
        }
        let frames = ["kernel", "frames", "stream fps", "batched fps"];
        let stages = ["score volumes", "PoseNet", "JointNet", "fusion"];
        table_head(&mut out, &[&frames[..], &stages[..]].concat(), 2);
        for f in &report.kernels {
            scene_rows(&mut out, f.kernel.name(), [&f.shelf, &f.campus]);
        }
        if let Some(f) = &report.fast {
            let label = format!("{}, --fast ({})", report.kernel, f.model);
            scene_rows(&mut out, &label, [&f.shelf, &f.campus]);
        }
        if let Some(c) = &report.curves {
            for (what, points) in
                [("persons (5 cameras)", &c.persons), ("cameras (4 persons)", &c.cameras)]
            {
                table_head(&mut out, &[what, "ms per frame"], 0);
                for (n, ms) in points {
                    row!(out, "| {n} | {ms:.2} |");
                }
            }
        }
        out
    }
}

/// The rows of the two scenes' frames measured as `label`: frames per second
/// and where the time goes.
fn scene_rows(out: &mut String, label: &str, scenes: [&FrameFigures; 2]) {
    let names = ["Shelf-like (5 cameras, 4 people)", "Campus-like (3, 3)"];
    for (name, x) in names.iter().zip(scenes) {
        let s = x.shares.to_array().map(|s| format!("{:.0} %", 100.0 * s));
        row!(
            out,
            "| {label} | {name} | {:.0} | {:.0} | {} | {} | {} | {} |",
            x.stream_fps,
            x.batched_fps,
            s[0],
            s[1],
            s[2],
            s[3]
        );
    }
}

/// A blank line, then a table's header: `left` columns aligned left, the
/// rest (figures) right.
fn table_head(out: &mut String, columns: &[&str], left: usize) {
    let align: Vec<&str> =
        (0..columns.len()).map(|i| if i < left { "---" } else { "---:" }).collect();
    row!(out, "\n| {} |\n|{}|", columns.join(" | "), align.join("|"));
}
