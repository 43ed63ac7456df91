//! A parametric standing person (COCO-17, world mm, z up) for tests and demos
//! that must work without MoCap files.
//!
//! Proportions follow a typical adult (shoulder height ≈ 0.82 H, hip height ≈
//! 0.53 H); arm and leg angles are parameters, so scenes can hold varied poses.

use nalgebra::{Point3, Vector3};

/// Pose parameters of one figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure {
    /// Ground point under the hips, world mm.
    pub x_mm: f64,
    pub y_mm: f64,
    /// Facing direction, radians about z (0 = facing +y).
    pub yaw: f64,
    pub height_mm: f64,
    /// Arm abduction from the body, radians (0 = hanging).
    pub arm_raise: f64,
    /// Elbow bend, radians.
    pub elbow_bend: f64,
    /// Forward swing of the left leg (the right swings back), radians.
    pub stride: f64,
}

impl Figure {
    /// A person standing at `(x, y)` facing `yaw`.
    pub fn standing(x_mm: f64, y_mm: f64, yaw: f64) -> Self {
        Figure { x_mm, y_mm, yaw, height_mm: 1750.0, arm_raise: 0.3, elbow_bend: 0.4, stride: 0.15 }
    }

    /// The 17 COCO joints.
    pub fn joints(&self) -> [Point3<f64>; 17] {
        let h = self.height_mm;
        // Body frame: x to the person's right, y forward, z up (right-handed).
        let sh_w = 0.13 * h;
        let hip_w = 0.06 * h;
        let upper_arm = 0.17 * h;
        let forearm = 0.15 * h;
        let thigh = 0.25 * h;
        let shin = 0.25 * h;
        let mut local = [Vector3::zeros(); 17];
        local[0] = Vector3::new(0.0, 0.07 * h, 0.93 * h); // nose
        local[1] = Vector3::new(-0.035 * h, 0.05 * h, 0.945 * h);
        local[2] = Vector3::new(0.035 * h, 0.05 * h, 0.945 * h);
        local[3] = Vector3::new(-0.07 * h, 0.0, 0.93 * h);
        local[4] = Vector3::new(0.07 * h, 0.0, 0.93 * h);
        for (side, (sh, el, wr)) in [(-1.0, (5, 7, 9)), (1.0, (6, 8, 10))] {
            let shoulder = Vector3::new(side * sh_w, 0.0, 0.82 * h);
            let dir = Vector3::new(side * self.arm_raise.sin(), 0.0, -self.arm_raise.cos());
            let elbow = shoulder + dir * upper_arm;
            let bend = self.arm_raise + self.elbow_bend * 0.3;
            let fore = Vector3::new(side * bend.sin() * 0.7, self.elbow_bend.sin(), -bend.cos())
                .normalize();
            local[sh] = shoulder;
            local[el] = elbow;
            local[wr] = elbow + fore * forearm;
        }
        for (side, swing, (hp, kn, an)) in
            [(-1.0, self.stride, (11, 13, 15)), (1.0, -self.stride, (12, 14, 16))]
        {
            let hip = Vector3::new(side * hip_w, 0.0, 0.53 * h);
            let dir = Vector3::new(0.0, swing.sin(), -swing.cos());
            let knee = hip + dir * thigh;
            let shin_dir = Vector3::new(0.0, (swing * 0.5).sin(), -(swing * 0.5).cos());
            local[hp] = hip;
            local[kn] = knee;
            local[an] = knee + shin_dir * shin;
        }
        let (s, c) = self.yaw.sin_cos();
        let mut out = [Point3::origin(); 17];
        for (o, l) in out.iter_mut().zip(local.iter()) {
            // Facing +y at yaw 0; rotate about z.
            *o = Point3::new(self.x_mm + c * l.x - s * l.y, self.y_mm + s * l.x + c * l.y, l.z);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_is_upright_and_left_is_left() {
        let j = Figure::standing(0.0, 0.0, 0.0).joints();
        assert!(j[0].z > j[5].z && j[5].z > j[11].z && j[11].z > j[15].z);
        // Facing +y with z up, the person's left is -x.
        assert!(j[5].x < 0.0 && j[6].x > 0.0 && j[1].x < 0.0);
        assert!(j[15].z > -1.0 && j[15].z < 100.0, "ankle near the floor: {}", j[15].z);
    }
}
