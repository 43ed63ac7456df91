//! The two depth networks (PAPER-NOTES §4) as inference needs them: their
//! model file ([`model`]), the engine that runs them ([`engine`]) and the
//! models that ship built in ([`shipped`]).
//!
//! - PoseNet: person-level score volume `[B, J, D]` → depth logits `[B, 1, D]`;
//! - JointNet: joint-level score volume `[B, J, D_rel]` → logits `[B, J, D_rel]`;
//! - [`Model`]: both networks' weights with the
//!   [`SweepConfig`](crate::config::SweepConfig) they belong to, saved and
//!   loaded as one safetensors file.
//!
//! Layouts are row-major, batch first, then joints (channels), then planes
//! (length). Score volumes are in [0, 1] and unitless; the engine turns
//! logits into depths with the model's soft-argmax (PAPER-NOTES §5).
//! The networks' training graph is in `sweeppose-train` (burn); it reads and
//! writes the same [`Model`].

pub mod engine;
pub mod model;
pub mod shipped;

pub use engine::{Engine, EngineError, Kernel};
pub use model::{DEFAULT_HIDDEN, MODEL_JOINT_SETS, Model, ModelError, NamedTensors};
pub use shipped::{SHIPPED_MODELS, shipped_model};
