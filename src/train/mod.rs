//! Training the two networks on synthetic scenes.

pub mod data;
pub mod pool;
pub mod step;
