//! One training batch: the score volumes of B target poses with their
//! ground truth, as [`crate::step::Trainer`] consumes it, and the check that
//! it is consistent.

/// One training batch, everything row-major f32. B = number of target poses
/// (real persons only: no padding, so BatchNorm statistics cover real
/// persons only).
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// B.
    pub batch: usize,
    /// J.
    pub joints: usize,
    /// D.
    pub person_planes: usize,
    /// `[B, J, D]`.
    pub person_volumes: Vec<f32>,
    /// `[B]` ground-truth person depth as a fractional plane index.
    pub person_target: Vec<f32>,
    /// `[B]` plane spacing of each item's person planes (mm per index).
    pub person_step_mm: Vec<f32>,
    /// D_rel.
    pub relative_planes: usize,
    /// `[B, J, D_rel]` built around the ground-truth person depth.
    pub relative_volumes: Vec<f32>,
    /// `[B, J]` ground-truth relative depth as a fractional plane index.
    pub relative_target: Vec<f32>,
    /// mm per relative plane index (same for all).
    pub relative_step_mm: f32,
    /// `[B, J]` loss weight per joint (target joint confidence; 0 = ignore).
    pub relative_weight: Vec<f32>,
}

/// A batch that does not fit the trainer's networks or itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    #[error("training batch is empty (B = 0): BatchNorm needs at least one item")]
    Empty,
    #[error("training batch: {what} is {found}, but the model needs {expected}")]
    Mismatch { what: &'static str, found: usize, expected: usize },
    #[error("training batch: `{field}` has {len} values, expected {expected}")]
    Length { field: &'static str, len: usize, expected: usize },
    #[error("training batch: `{field}` holds NaN or infinite values")]
    NotFinite { field: &'static str },
}

impl Batch {
    /// Checks every length against B, J, D, D_rel and that all values are finite.
    pub fn check(&self) -> Result<(), BatchError> {
        if self.batch == 0 {
            return Err(BatchError::Empty);
        }
        let (b, j) = (self.batch, self.joints);
        let fields: [(&'static str, &[f32], usize); 7] = [
            ("person_volumes", &self.person_volumes, b * j * self.person_planes),
            ("person_target", &self.person_target, b),
            ("person_step_mm", &self.person_step_mm, b),
            ("relative_volumes", &self.relative_volumes, b * j * self.relative_planes),
            ("relative_target", &self.relative_target, b * j),
            ("relative_weight", &self.relative_weight, b * j),
            ("relative_step_mm", std::slice::from_ref(&self.relative_step_mm), 1),
        ];
        for (field, values, expected) in fields {
            if values.len() != expected {
                return Err(BatchError::Length { field, len: values.len(), expected });
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(BatchError::NotFinite { field });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_fixtures::batch;

    #[test]
    fn check_names_every_field_of_the_wrong_length_or_not_finite() {
        assert_eq!(batch(3, 0).check(), Ok(()));
        type Field = fn(&mut Batch) -> &mut Vec<f32>;
        let cut: [(&str, Field); 6] = [
            ("person_volumes", |b| &mut b.person_volumes),
            ("person_target", |b| &mut b.person_target),
            ("person_step_mm", |b| &mut b.person_step_mm),
            ("relative_volumes", |b| &mut b.relative_volumes),
            ("relative_target", |b| &mut b.relative_target),
            ("relative_weight", |b| &mut b.relative_weight),
        ];
        for (name, field) in cut {
            let mut b = batch(3, 0);
            let expected = field(&mut b).len();
            field(&mut b).pop();
            assert_eq!(
                b.check(),
                Err(BatchError::Length { field: name, len: expected - 1, expected })
            );
            let mut b = batch(3, 0);
            field(&mut b)[0] = f32::INFINITY;
            assert_eq!(b.check(), Err(BatchError::NotFinite { field: name }));
        }
        let b = Batch { relative_step_mm: f32::NAN, ..batch(3, 0) };
        assert_eq!(b.check(), Err(BatchError::NotFinite { field: "relative_step_mm" }));
        assert_eq!(Batch { batch: 0, ..batch(3, 0) }.check(), Err(BatchError::Empty));
    }
}
