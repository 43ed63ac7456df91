//! Training the two depth networks: one optimisation step and its checkpoints ([`step`]).

pub mod step;
