//! Readers and writers of the formats people already have.
//!
//! Readers know formats, not the method: each one turns a file into the crate's
//! plain types (`Rig`, `Detections`) and nothing else. Every failure is a
//! [`ReadError`] that names the file and the place in it (line and column, key,
//! camera, frame), so that the CLI can print it and exit non-zero.

pub mod calibration;
pub mod detections;
pub mod mat;
pub mod mocap;
pub mod mvor;
mod numpy_pickle;
pub mod output;
pub mod pose2sim;

use std::fmt;
use std::path::{Path, PathBuf};

/// A reader's failure: which file, where in it, and what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its content is wrong.
    #[error("{}: {place}: {message}", path.display())]
    Format {
        path: PathBuf,
        /// Where: "line 3, column 7", "camera \"0\", field \"fx\"", "frame 12".
        place: Place,
        message: String,
    },
}

/// Where in a file a problem is. Displayed as plain text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Place(pub String);

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl<S: Into<String>> From<S> for Place {
    fn from(s: S) -> Self {
        Place(s.into())
    }
}

impl ReadError {
    /// A content error at `place` in `path`.
    pub fn format(path: &Path, place: impl Into<Place>, message: impl Into<String>) -> Self {
        ReadError::Format { path: path.to_path_buf(), place: place.into(), message: message.into() }
    }

    /// A serde_json error, placed by its line and column.
    pub fn json(path: &Path, err: &serde_json::Error) -> Self {
        let place = if err.line() == 0 {
            "whole file".to_string()
        } else {
            format!("line {}, column {}", err.line(), err.column())
        };
        ReadError::format(path, place, err.to_string())
    }

    /// The file this error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReadError::Io { path, .. } | ReadError::Format { path, .. } => path,
        }
    }
}

/// Reads a whole file as UTF-8 text.
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        ReadError::format(path, format!("byte {}", e.utf8_error().valid_up_to()), "not UTF-8 text")
    })
}

/// Reads a whole file.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, ReadError> {
    std::fs::read(path).map_err(|source| ReadError::Io { path: path.to_path_buf(), source })
}

/// Parses JSON text into `T`, placing errors by line and column.
pub fn parse_json<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, ReadError> {
    serde_json::from_str(text).map_err(|e| ReadError::json(path, &e))
}

/// Checks that every value is finite; `what` names the field for the error.
pub fn check_finite(path: &Path, place: &str, what: &str, values: &[f64]) -> Result<(), ReadError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(ReadError::format(
            path,
            place.to_string(),
            format!("field \"{what}\" has a non-finite value at index {i}"),
        )),
    }
}
