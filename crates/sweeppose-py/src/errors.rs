//! Rust errors as Python exceptions, and the guard that keeps a panic from
//! reaching the interpreter as anything but an exception.
//!
//! - a file that cannot be opened, read or written: `OSError` (its subclass
//!   by the I/O error's kind: `FileNotFoundError`, `PermissionError`, ...),
//!   with the Rust message (the file's path first);
//! - anything wrong with a value, a file's content or an argument:
//!   `sweeppose.Error`, a `ValueError`, with the Rust message (file and place);
//! - a calibration that cannot be made or is not trusted (`CalibError`):
//!   `sweeppose.Error`, naming the camera or the input;
//! - a panic (a bug): `RuntimeError`, never an abort.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::PyErr;
use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyIsADirectoryError, PyNotADirectoryError, PyOSError,
    PyPermissionError, PyRuntimeError,
};
use sweeppose_calib::CalibError;
use sweeppose_core::nets::ModelError;
use sweeppose_core::pipeline::PipelineError;
use sweeppose_io::ReadError;
use sweeppose_io::calibration::WriteError;

pyo3::create_exception!(
    sweeppose,
    Error,
    pyo3::exceptions::PyValueError,
    "What sweeppose raises for a bad value, argument or file content: a `ValueError`\n\
     whose message is the Rust library's, naming the file and the place in it\n\
     (line and column, camera, frame, person). Files that cannot be opened raise\n\
     `OSError` instead."
);

/// Options that cannot become a pipeline: a model file that cannot be read
/// is an `OSError` (`FileNotFoundError` for a bare word that is neither a
/// file nor a shipped name), the rest `sweeppose.Error`.
pub fn options_error(e: sweeppose_core::OptionsError) -> PyErr {
    use sweeppose_core::OptionsError as E;
    match e {
        E::Model(m) => model_error(m),
        E::Pipeline(p) => pipeline_error(p),
        E::NoModel { .. } => PyFileNotFoundError::new_err(e.to_string()),
        e => value_error(e.to_string()),
    }
}

/// `sweeppose.Error` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}

/// The `OSError` subclass for `kind`, with `message` (and the errno when the
/// OS gave one).
pub fn os_error(source: &std::io::Error, message: String) -> PyErr {
    use std::io::ErrorKind as K;
    if let Some(code) = source.raw_os_error() {
        // OSError(errno, strerror) picks the subclass (FileNotFoundError, ...)
        // itself and sets `errno` and `strerror`.
        return PyOSError::new_err((code, message));
    }
    match source.kind() {
        K::NotFound => PyFileNotFoundError::new_err(message),
        K::PermissionDenied => PyPermissionError::new_err(message),
        K::AlreadyExists => PyFileExistsError::new_err(message),
        K::IsADirectory => PyIsADirectoryError::new_err(message),
        K::NotADirectory => PyNotADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// A plain I/O error (writers), with the error's own message.
pub fn io_error(e: std::io::Error) -> PyErr {
    let message = e.to_string();
    os_error(&e, message)
}

/// A reader's error: `OSError` when the file could not be read, else
/// `sweeppose.Error`.
pub fn read_error(e: ReadError) -> PyErr {
    match &e {
        ReadError::Io { source, .. } => os_error(source, e.to_string()),
        ReadError::Format { .. } => value_error(e.to_string()),
    }
}

/// A calibration writer's error: `OSError` when a file could not be
/// written, else `sweeppose.Error` (what the format cannot hold, naming the
/// camera).
pub fn write_error(e: WriteError) -> PyErr {
    match &e {
        WriteError::Io { source, .. } => os_error(source, e.to_string()),
        _ => value_error(e.to_string()),
    }
}

/// A model file's error: `OSError` when it could not be read, else
/// `sweeppose.Error`.
pub fn model_error(e: ModelError) -> PyErr {
    match &e {
        ModelError::Io { source, .. } => os_error(source, e.to_string()),
        _ => value_error(e.to_string()),
    }
}

/// A pipeline's error (build or frame): `sweeppose.Error`.
pub fn pipeline_error(e: PipelineError) -> PyErr {
    value_error(e.to_string())
}

/// A calibration's error (input that cannot give a rig, a camera that cannot
/// be placed, degenerate geometry, residuals too large): `sweeppose.Error`
/// with the library's message, which names the camera.
pub fn calib_error(e: CalibError) -> PyErr {
    value_error(e.to_string())
}

/// The text of a panic's payload.
fn panic_text(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

/// Why a guarded call failed: its own error, or a panic.
pub enum Failure<E> {
    Error(E),
    Panic(String),
}

impl<E> Failure<E> {
    /// As a Python exception: `convert` for the call's own errors,
    /// `RuntimeError` for a panic.
    pub fn into_py(self, convert: impl FnOnce(E) -> PyErr) -> PyErr {
        match self {
            Failure::Error(e) => convert(e),
            Failure::Panic(text) => PyRuntimeError::new_err(format!(
                "sweeppose: internal error (a bug; please report it with its input): {text}"
            )),
        }
    }
}

/// Runs `f`, turning a panic (in `f` or in a rayon worker it waits on) into
/// [`Failure::Panic`]. Safe to call with the interpreter detached: it holds
/// nothing of Python's.
pub fn guard<T, E>(f: impl FnOnce() -> Result<T, E>) -> Result<T, Failure<E>> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(Failure::Error(e)),
        Err(payload) => Err(Failure::Panic(panic_text(payload.as_ref()))),
    }
}
