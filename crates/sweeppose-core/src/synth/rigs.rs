//! Random rigs, so that one model can serve any rig ("generic" model).
//!
//! A random rig has 2-8 cameras spread around a scene centred on the world
//! origin (z up, floor at 0): each at a random azimuth (roughly evenly
//! spaced, jittered), radius and height, with a random image size and field
//! of view, mild random lens distortion, and aimed at a point near the
//! scene's middle at chest height. The ground region people stand in is
//! derived from the rig as for any other rig.

use crate::camera::{Camera, Distortion};
use crate::rig::Rig;
use nalgebra::{Matrix3, Point3, Vector3};
use rand::Rng;

/// Ranges random rigs are drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomRigConfig {
    pub cameras: [usize; 2],
    pub radius_mm: [f64; 2],
    pub height_mm: [f64; 2],
    /// Horizontal field of view, degrees.
    pub fov_deg: [f64; 2],
    /// Image sizes to choose from (width, height).
    pub sizes: Vec<(u32, u32)>,
}

impl Default for RandomRigConfig {
    fn default() -> Self {
        RandomRigConfig {
            cameras: [2, 8],
            radius_mm: [2500.0, 9000.0],
            height_mm: [800.0, 3500.0],
            fov_deg: [40.0, 90.0],
            sizes: vec![
                (1920, 1080),
                (1280, 720),
                (1032, 776),
                (640, 480),
                (360, 288),
                (1088, 1920),
            ],
        }
    }
}

/// A camera rotation (camera from world) looking from `eye` at `target`,
/// image y pointing down the world's z.
fn look_at(eye: &Point3<f64>, target: &Point3<f64>) -> Matrix3<f64> {
    let z = (target - eye).normalize();
    let up = Vector3::z();
    // Image x to the right of the viewing direction, image y down.
    let x = z.cross(&up).normalize();
    let y = z.cross(&x);
    Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()])
}

/// Draws one random rig.
pub fn random_rig<R: Rng>(config: &RandomRigConfig, rng: &mut R) -> Rig {
    let n = rng
        .random_range(config.cameras[0].max(2)..=config.cameras[1].max(config.cameras[0]).max(2));
    let start = rng.random_range(0.0..std::f64::consts::TAU);
    let cameras = (0..n)
        .map(|i| {
            let spacing = std::f64::consts::TAU / n as f64;
            let azimuth = start + i as f64 * spacing + rng.random_range(-0.3..0.3) * spacing;
            let radius = rng.random_range(config.radius_mm[0]..=config.radius_mm[1]);
            let height = rng.random_range(config.height_mm[0]..=config.height_mm[1]);
            let center = Point3::new(radius * azimuth.cos(), radius * azimuth.sin(), height);
            let aim = Point3::new(
                rng.random_range(-0.15..0.15) * radius,
                rng.random_range(-0.15..0.15) * radius,
                rng.random_range(700.0..1300.0),
            );
            let (width, h) = config.sizes[rng.random_range(0..config.sizes.len())];
            let fov = rng.random_range(config.fov_deg[0]..=config.fov_deg[1]).to_radians();
            let fx = f64::from(width) / 2.0 / (fov / 2.0).tan();
            Camera {
                name: format!("cam{i}"),
                width,
                height: h,
                fx,
                fy: fx * rng.random_range(0.995..1.005),
                cx: f64::from(width) / 2.0 + rng.random_range(-0.02..0.02) * f64::from(width),
                cy: f64::from(h) / 2.0 + rng.random_range(-0.02..0.02) * f64::from(h),
                skew: 0.0,
                distortion: Distortion::BrownConrady {
                    k1: rng.random_range(-0.15..0.05),
                    k2: rng.random_range(-0.02..0.05),
                    k3: 0.0,
                    p1: rng.random_range(-0.001..0.001),
                    p2: rng.random_range(-0.001..0.001),
                },
                rotation: look_at(&center, &aim),
                center,
            }
        })
        .collect();
    Rig::new(cameras)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::derive_ground_region;
    use rand::SeedableRng;

    #[test]
    fn random_rigs_look_at_their_scene() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for _ in 0..20 {
            let rig = random_rig(&RandomRigConfig::default(), &mut rng);
            assert!((2..=8).contains(&rig.len()));
            for cam in &rig.cameras {
                let r = cam.rotation;
                assert!((r * r.transpose() - Matrix3::identity()).abs().max() < 1e-9);
                assert!((r.determinant() - 1.0).abs() < 1e-9);
                // The scene centre at chest height is in front and inside the image.
                let p = cam.project(&Point3::new(0.0, 0.0, 1000.0));
                assert!(p.in_front && cam.contains(&p.pixel), "{:?}", p);
                // Up in the world is up in the image.
                let head = cam.project(&Point3::new(0.0, 0.0, 1700.0));
                assert!(head.pixel.y < p.pixel.y);
            }
            assert!(derive_ground_region(&rig).is_some());
        }
    }
}
