//! `sweeppose.Stream`: the core's live [`Stream`] (`Pipeline.stream()`),
//! frames pushed one at a time with the tracks kept between pushes.
//!
//! A Python object cannot hold a borrow, so the stream owns a reference to
//! the Python `Pipeline` object ([`Held`]) and the core's stream borrows the
//! pipeline through it on each frame.

use std::borrow::Borrow;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use sweeppose_core::budget::FrameBudget;
use sweeppose_core::pipeline::{Pipeline, Stream};
use sweeppose_core::pose::Frame3d;

use crate::errors::{guard, pipeline_error};
use crate::frames::PyFrame3d;
use crate::pipeline::PyPipeline;

/// The Python `Pipeline` a stream runs on, as the core's stream holds it:
/// the object stays alive as long as the stream, and its core pipeline is
/// reached without the GIL (the class is frozen).
struct Held(Py<PyPipeline>);

impl Borrow<Pipeline> for Held {
    fn borrow(&self) -> &Pipeline {
        self.0.get().core()
    }
}

/// What a push changes: the core's stream (work buffers, tracks) and the
/// counters. Behind one lock so that a frame, its number and its count move
/// together.
struct State {
    stream: Stream<Held>,
    pushed: u64,
    next_number: u64,
}

/// A live stream through a `Pipeline` (made by `Pipeline.stream()`): push
/// each frame of 2D detections as it arrives, get its 3D poses back at once.
///
/// When the pipeline tracks (the default; `track=False` does not), people
/// keep their track ids from push to push (and are smoothed with
/// `smooth=True`): pushing the frames of a sequence one by one gives what
/// `Pipeline.run` gives for the whole sequence without its offline smoothing
/// (`smooth_offline=False`), which needs the frames ahead. Each push runs
/// with the GIL released.
///
/// Frames go in increasing frame number, as a tracker needs them (a gap in
/// the numbers counts as frames missed). Without `frame=`, a dict of views
/// is numbered on from the frame before (0 for the first), and a `Frame`
/// keeps its own number.
///
/// A stream may be handed between threads; pushes from two threads at once
/// are taken one after the other (each waits with the GIL released), in
/// whatever order they reach the stream.
///
/// Example::
///
///     stream = sp.Pipeline(rig, model="generic").stream()
///     for views in camera_frames():          # {camera: (N, K, 3) array}
///         out = stream.push(views, skeleton="body25b")
///         print(out.number, out.track_ids)
#[pyclass(name = "Stream", module = "sweeppose", frozen)]
pub struct PyStream {
    pipeline: Py<PyPipeline>,
    // A Mutex, not an `unsendable` class: the stream may move to another
    // thread (a capture thread), which `unsendable` turns into a panic, and
    // PyO3 needs `Sync` for a class whose methods run without the GIL.
    state: Mutex<State>,
}

impl PyStream {
    pub fn new(
        pipeline: &Bound<'_, PyPipeline>,
        budget: FrameBudget,
        fast: Option<Arc<Pipeline>>,
    ) -> Self {
        let held = Held(pipeline.clone().unbind());
        let stream = Stream::new(held).with_budget(budget, fast);
        PyStream {
            pipeline: pipeline.clone().unbind(),
            state: Mutex::new(State { stream, pushed: 0, next_number: 0 }),
        }
    }

    /// The counters, for reading. A lock poisoned by a panic in an earlier
    /// push still has them right: they change only after a frame succeeds.
    fn counters(&self) -> (u64, u64) {
        let state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        (state.pushed, state.next_number)
    }
}

/// A push after one that panicked: the tracker may have stopped half-way
/// through a frame, so its tracks are not trusted.
fn broken(_: PoisonError<MutexGuard<'_, State>>) -> PyErr {
    PyRuntimeError::new_err(
        "sweeppose: this stream stopped at an internal error in an earlier push (its tracks may \
         be half-updated); start a new one with Pipeline.stream()",
    )
}

#[pymethods]
impl PyStream {
    /// Estimates the next frame and tracks it with the frames pushed before
    /// (when the pipeline tracks).
    ///
    /// Args:
    ///     views: camera name -> keypoints, a float32 or float64 numpy array
    ///         (N, K, 3) of (x, y, confidence), as `Pipeline.estimate` takes
    ///         them; cameras left out see nobody. Or a `Frame` of
    ///         `read_detections` for this rig.
    ///     skeleton: the detector's joint set ("coco17", "coco18", "body25",
    ///         "body25b", "halpe26"); default: the one K implies (never 25).
    ///     frame: the frame number (default: a `Frame`'s own, else one more
    ///         than the frame before, 0 for the first).
    ///
    /// Returns:
    ///     Frame3d: `.poses` (P, 17, 4) float64 (x, y, z world mm,
    ///     confidence; COCO-17), `.scores`, `.track_ids`.
    ///
    /// Raises:
    ///     sweeppose.Error: as `Pipeline.estimate` (a wrong shape or dtype, a
    ///         NaN or infinite value, an unknown camera or skeleton). A
    ///         refused frame is not counted and leaves the tracks as they
    ///         were: the stream goes on.
    ///     RuntimeError: an internal error (a bug); the stream refuses
    ///         further pushes after one.
    #[pyo3(signature = (views, *, skeleton = None, frame = None))]
    fn push(
        &self,
        py: Python<'_>,
        views: &Bound<'_, PyAny>,
        skeleton: Option<&str>,
        frame: Option<u64>,
    ) -> PyResult<PyFrame3d> {
        let pipeline = self.pipeline.get();
        // A latency budget counts the conversion from the arrays as spent.
        let started = std::time::Instant::now();
        // The number here is for the errors of the conversion; the one the
        // frame gets is taken under the lock.
        let (mut input, numbered) =
            pipeline.one_frame(views, skeleton, frame.unwrap_or(self.counters().1))?;
        let number = frame.or(numbered.then_some(input.number));
        let out = py
            .detach(|| {
                // Locked inside the guard: a panic unwinds through the lock and
                // poisons it, which is what marks the stream broken.
                guard(|| -> PyResult<Frame3d> {
                    let mut state = self.state.lock().map_err(broken)?;
                    input.number = number.unwrap_or(state.next_number);
                    let out = state
                        .stream
                        .estimate_after(&input, started.elapsed())
                        .map_err(pipeline_error)?;
                    state.pushed += 1;
                    state.next_number = input.number.saturating_add(1);
                    Ok(out)
                })
            })
            .map_err(|f| f.into_py(|e| e))?;
        Ok(pipeline.result(out))
    }

    /// The number of frames pushed so far (refused frames not counted).
    #[getter]
    fn frames_pushed(&self) -> u64 {
        self.counters().0
    }

    /// The number a frame pushed next without `frame=` gets (a dict; a
    /// `Frame` keeps its own).
    #[getter]
    fn next_frame(&self) -> u64 {
        self.counters().1
    }

    /// What the last frame pushed left out of the method: a dict
    /// `{"fast_model": bool, "poses": {camera: n}, "planned_ms": float or
    /// None}` (`poses` empty and `fast_model` False where it ran whole), as
    /// `sweeppose stream`'s `"dropped"`.
    #[getter]
    fn dropped<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let dropped = state.stream.dropped();
        let rig = state.stream.pipeline().rig();
        let poses = pyo3::types::PyDict::new(py);
        for &(c, n) in &dropped.poses {
            poses.set_item(&rig.cameras[c].name, n)?;
        }
        let out = pyo3::types::PyDict::new(py);
        out.set_item("fast_model", dropped.fast_model)?;
        out.set_item("poses", poses)?;
        out.set_item("planned_ms", dropped.planned_ms)?;
        Ok(out)
    }

    /// The `Pipeline` the frames go through.
    #[getter]
    fn pipeline(&self, py: Python<'_>) -> Py<PyPipeline> {
        self.pipeline.clone_ref(py)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let (pushed, next) = self.counters();
        let pipeline = self.pipeline.bind(py).repr()?;
        Ok(format!("Stream({pipeline}, frames_pushed={pushed}, next_frame={next})"))
    }
}
