//! Training the two depth networks on synthetic scenes: the pose pool
//! ([`pool`]), batches of score volumes with ground truth ([`data`]), one
//! optimisation step with its checkpoints ([`step`]), and the loop that ties
//! them together with validation and a log ([`run`]).

pub mod data;
pub mod pool;
pub mod run;
pub mod step;
