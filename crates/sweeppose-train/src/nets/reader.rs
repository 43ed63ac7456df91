//! The trained networks as a [`DepthReader`]: softmax over planes, then the
//! model's soft-argmax (PAPER-NOTES §5); the joint confidence factor is the
//! peak of the joint-level distribution (§6).

use super::{BurnModel, jointnet_probabilities, posenet_probabilities};
use sweeppose_core::config::SoftArgmax;
use sweeppose_core::estimate::{DepthReader, DepthReading};
use sweeppose_core::softargmax::{peak, read_index};

/// One reading per distribution of `planes` probabilities.
fn readings(probs: &[f32], planes: usize, mode: SoftArgmax, out: &mut Vec<DepthReading>) {
    out.clear();
    out.extend(
        probs
            .chunks_exact(planes)
            .map(|p| DepthReading { index: read_index(p, mode), peak: peak(p) }),
    );
}

// The estimator builds volumes from the model's own config, so a shape
// mismatch below is a programming error, not user input.
const SHAPE: &str = "estimator volumes match the model's shape";

impl DepthReader for BurnModel {
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        let batch = volumes.len() / (joints * planes).max(1);
        let probs = posenet_probabilities(&self.posenet, volumes, batch, planes).expect(SHAPE);
        readings(&probs, planes, self.config.person_softargmax, out);
    }

    fn relative_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        let batch = volumes.len() / (joints * planes).max(1);
        let probs = jointnet_probabilities(&self.jointnet, volumes, batch, planes).expect(SHAPE);
        readings(&probs, planes, self.config.joint_softargmax, out);
    }
}
