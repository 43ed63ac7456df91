//! sweeppose-train: training the two depth networks on synthetic scenes.
//!
//! The networks as burn modules ([`nets`]); batches of score volumes with
//! ground truth ([`data`], checked in [`batch`]); one optimisation step
//! ([`step`]: the loss in [`loss`], Adam in [`adam`], exact-resume
//! [`checkpoint`]s); the loop with validation and a log ([`run`]); and a
//! whole run from plain options ([`session`]). The pose pools come from
//! `sweeppose_io::mocap::pool`. The only crate of the workspace that
//! depends on burn; what it makes is the core's model file
//! (`sweeppose_core::nets::Model`).

pub mod adam;
pub mod batch;
pub mod checkpoint;
pub mod data;
pub mod loss;
pub mod nets;
pub mod run;
pub mod session;
pub mod step;
#[cfg(test)]
mod test_fixtures;
