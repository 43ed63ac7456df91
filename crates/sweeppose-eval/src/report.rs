//! Results as data: every evaluation ends in a struct that serialises
//! (serde) to one JSON document and prints as the Markdown table the docs
//! hold (docs/results.md, docs/models.md), from the same numbers.
//!
//! Numbers are kept as measured (not rounded); the tables round them. A
//! field's name says its unit (`_mm`, `_percent`, `frames_per_second`). A
//! value that does not exist (the MPJPE of a run that found nobody) is
//! `NaN`, which JSON writes as `null`.

/// A result that prints as Markdown and serialises as JSON.
pub trait Report: serde::Serialize {
    /// The result as the Markdown the CLI prints, ending in a newline.
    fn to_markdown(&self) -> String;
}
