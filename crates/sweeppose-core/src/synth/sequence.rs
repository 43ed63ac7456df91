//! People moving over time: a MoCap clip placed on the floor of a rig.
//!
//! Scenes for training take single poses; a sequence keeps a clip's own
//! motion (its steps and jumps) and only turns and moves the whole clip, so
//! tracking and smoothing see real trajectories.

use crate::pose::Joints;
use nalgebra::Point3;

/// The clip `frames` turned by `yaw` (radians, about the vertical) around its
/// first frame's hip centre, which is moved to floor point `(x, y)`. Heights
/// are kept.
pub fn place_motion(frames: &[Joints], yaw: f64, x: f64, y: f64) -> Vec<Joints> {
    let Some(first) = frames.first() else { return Vec::new() };
    let c = (first[11].coords + first[12].coords) / 2.0;
    let (s, co) = yaw.sin_cos();
    frames
        .iter()
        .map(|f| {
            f.map(|p| {
                let (dx, dy) = (p.x - c.x, p.y - c.y);
                Point3::new(x + co * dx - s * dy, y + s * dx + co * dy, p.z)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::figure::Figure;

    #[test]
    fn the_clip_keeps_its_motion_turned_and_moved() {
        let a = Figure::standing(100.0, 200.0, 0.0).joints();
        let b = Figure::standing(400.0, 200.0, 0.0).joints();
        let placed = place_motion(&[a, b], std::f64::consts::FRAC_PI_2, 1000.0, -500.0);
        let hips = |j: &Joints| (j[11].coords + j[12].coords) / 2.0;
        let (h0, h1) = (hips(&placed[0]), hips(&placed[1]));
        assert!((h0.x - 1000.0).abs() < 1e-9 && (h0.y + 500.0).abs() < 1e-9);
        // A 300 mm step along +x becomes one along +y after a quarter turn.
        assert!((h1.x - 1000.0).abs() < 1e-9 && (h1.y - -200.0).abs() < 1e-9);
        assert_eq!(placed[1][0].z, b[0].z);
        assert!(place_motion(&[], 0.0, 0.0, 0.0).is_empty());
    }
}
