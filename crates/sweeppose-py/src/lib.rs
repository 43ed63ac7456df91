//! Python bindings of sweeppose: the extension module `sweeppose._sweeppose`,
//! which the package `sweeppose` (python/sweeppose/) re-exports.
//!
//! The bindings convert types and call `sweeppose-core`, `sweeppose-io` and
//! `sweeppose-calib`;
//! no method code lives here. Built by maturin from the repository's
//! `pyproject.toml` (`pip install .`); docs/python.md is the user's guide.
//!
//! - [`rig`]: `Rig` (calibrations, every format the CLI reads);
//! - [`options`]: `Options` (the core's, from keyword arguments: no default
//!   is written here);
//! - [`pipeline`]: `Pipeline` (the core's, built from `Options` as
//!   `sweeppose infer` builds it from flags; the shipped models built in);
//! - [`frames`]: `Frame`, `Detections`, `Frame3d`, `read_detections`,
//!   `read_poses`, `write`;
//! - [`stream`]: `Stream` (`Pipeline.stream()`: frames pushed one at a
//!   time, tracked over the pushes);
//! - [`calibrate`]: `calibrate`, `Calibration`, `check_calibration` (the
//!   camera poses from the people in the detections, `sweeppose-calib`, as
//!   `sweeppose calibrate` finds them);
//! - [`pose2sim`]: `Pose2SimTrial` (a Pose2Sim trial folder and its TRC
//!   files);
//! - [`convert`]: numpy arrays to and from the core's poses;
//! - [`errors`]: exceptions, and the guard that turns a panic into one.

mod calibrate;
mod convert;
mod errors;
mod frames;
mod options;
mod pipeline;
mod pose2sim;
mod rig;
mod stream;

use pyo3::prelude::*;
use sweeppose_core::nets::Kernel;

/// The kernels of the inference engine this CPU can run, fastest fp32 first
/// is `Kernel::best`; names as `Pipeline(kernel=...)` takes them.
#[pyfunction]
fn kernels() -> Vec<&'static str> {
    Kernel::available().iter().map(|k| k.name()).collect()
}

/// Panics inside the guard that every call into the library runs under
/// (tests only: shows that a panic is a RuntimeError, never an abort). In
/// the private submodule `sweeppose._sweeppose._testing`, not the API.
#[pyfunction]
fn panic(py: Python<'_>, message: String) -> PyResult<()> {
    py.detach(|| {
        errors::guard(|| -> Result<(), PyErr> {
            // A panic on a worker thread, as one in the sweep (rayon) would be.
            worker_panic(&message);
            Ok(())
        })
    })
    .map_err(|f| f.into_py(|e| e))
}

fn worker_panic(message: &str) {
    std::thread::scope(|s| {
        let worker = s.spawn(|| panic!("{message}"));
        let Err(payload) = worker.join();
        std::panic::resume_unwind(payload);
    });
}

/// The extension module.
#[pymodule]
fn _sweeppose(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<errors::Error>())?;
    m.add_class::<rig::PyRig>()?;
    m.add_class::<options::PyOptions>()?;
    m.add_class::<pipeline::PyPipeline>()?;
    m.add_class::<stream::PyStream>()?;
    m.add_class::<frames::PyFrame>()?;
    m.add_class::<frames::PyDetections>()?;
    m.add_class::<frames::PyFrame3d>()?;
    m.add_class::<pose2sim::PyPose2SimTrial>()?;
    m.add_class::<calibrate::PyCalibration>()?;
    m.add_function(wrap_pyfunction!(frames::read_detections, m)?)?;
    m.add_function(wrap_pyfunction!(frames::read_poses, m)?)?;
    m.add_function(wrap_pyfunction!(frames::write, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::check_calibration, m)?)?;
    m.add_function(wrap_pyfunction!(kernels, m)?)?;
    let testing = PyModule::new(py, "_testing")?;
    testing.add_function(wrap_pyfunction!(panic, &testing)?)?;
    m.add_submodule(&testing)?;
    m.add("MODELS", sweeppose_core::nets::shipped::shipped_names())?;
    m.add("SKELETONS", convert::detector_skeleton_names())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
