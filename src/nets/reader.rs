//! The trained networks as a [`DepthReader`]: softmax over planes, then the
//! model's soft-argmax (PAPER-NOTES §5); the joint confidence factor is the
//! peak of the joint-level distribution (§6).

use super::{Model, jointnet_probabilities, posenet_probabilities};
use crate::estimate::{DepthReader, DepthReading};
use crate::softargmax::{peak, read_index};

impl DepthReader for Model {
    fn person_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        out.clear();
        let batch = volumes.len() / (joints * planes).max(1);
        // The estimator builds volumes from the model's own config, so a shape
        // mismatch is a programming error, not user input.
        let probs = posenet_probabilities(&self.posenet, volumes, batch, planes)
            .expect("estimator volumes match the model's shape");
        let mode = self.config.person_softargmax;
        out.extend(
            probs
                .chunks_exact(planes)
                .map(|p| DepthReading { index: read_index(p, mode), peak: peak(p) }),
        );
    }

    fn relative_depths(
        &self,
        volumes: &[f32],
        joints: usize,
        planes: usize,
        out: &mut Vec<DepthReading>,
    ) {
        out.clear();
        let batch = volumes.len() / (joints * planes).max(1);
        let probs = jointnet_probabilities(&self.jointnet, volumes, batch, planes)
            .expect("estimator volumes match the model's shape");
        let mode = self.config.joint_softargmax;
        out.extend(
            probs
                .chunks_exact(planes)
                .map(|p| DepthReading { index: read_index(p, mode), peak: peak(p) }),
        );
    }
}
