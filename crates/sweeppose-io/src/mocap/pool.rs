//! The pool of 3D poses that synthetic scenes draw people from.
//!
//! Motions are subsampled in time (neighbouring frames of a 120 fps capture
//! are near-duplicates), poses with an unknown joint are left out (the
//! release keeps only fully visible poses), and motions whose name contains
//! a held-out pattern go to the validation pool instead.

use super::Motion;
use sweeppose_core::pose::Joints;

/// Training and validation poses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pools {
    pub train: Vec<Joints>,
    pub validation: Vec<Joints>,
    /// Names of the motions in each pool, for the record.
    pub train_motions: Vec<String>,
    pub validation_motions: Vec<String>,
}

/// Splits motions into pools, keeping about `rate_hz` poses per second of
/// motion (every pose of a motion without a frame rate).
pub fn build_pools(motions: &[Motion], held_out: &[String], rate_hz: f64) -> Pools {
    let mut pools = Pools::default();
    for m in motions {
        let stride = if m.fps > 0.0 && rate_hz > 0.0 {
            (m.fps / rate_hz).round().max(1.0) as usize
        } else {
            1
        };
        let poses = m
            .frames
            .iter()
            .zip(&m.valid)
            .step_by(stride)
            .filter(|(_, v)| v.iter().all(|&ok| ok))
            .map(|(f, _)| *f);
        if held_out.iter().any(|h| m.name.contains(h.as_str())) {
            pools.validation.extend(poses);
            pools.validation_motions.push(m.name.clone());
        } else {
            pools.train.extend(poses);
            pools.train_motions.push(m.name.clone());
        }
    }
    pools
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweeppose_core::synth::figure::Figure;

    #[test]
    fn split_and_subsample() {
        let pose = Figure::standing(0.0, 0.0, 0.0).joints();
        let motion = |name: &str, n: usize| Motion {
            name: name.into(),
            fps: 120.0,
            frames: vec![pose; n],
            valid: vec![[true; 17]; n],
            source: "test".into(),
        };
        let mut partial = motion("13_10", 12);
        partial.valid[0][3] = false;
        let pools = build_pools(&[motion("02_01", 120), partial], &["13_".into()], 10.0);
        assert_eq!(pools.train.len(), 10);
        // Stride 12 keeps only frame 0 of 12, which has a missing joint.
        assert_eq!(pools.validation.len(), 0);
        assert_eq!(pools.validation_motions, vec!["13_10".to_string()]);
    }
}
