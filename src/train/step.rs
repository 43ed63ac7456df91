//! Placeholder until the training step lands: the batch layout it consumes.

/// One training batch, row-major f32.
pub struct Batch {
    pub batch: usize,
    pub joints: usize,
    pub person_planes: usize,
    pub person_volumes: Vec<f32>,
    pub person_target: Vec<f32>,
    pub person_step_mm: Vec<f32>,
    pub relative_planes: usize,
    pub relative_volumes: Vec<f32>,
    pub relative_target: Vec<f32>,
    pub relative_step_mm: f32,
    pub relative_weight: Vec<f32>,
}
