//! Bundle adjustment of every camera and joint at once: Levenberg-Marquardt
//! on the reduced camera system (the points eliminated by the Schur
//! complement, as in Triggs et al., "Bundle Adjustment — A Modern
//! Synthesis", 2000, §6), with the Cauchy loss by iteratively reweighted
//! least squares and the detector confidence as a weight.
//!
//! Why not only the alternation of [`crate::adjust`]: resection and
//! intersection in turn move along one block of parameters at a time, and
//! where the cost's valley couples cameras and points (a rig bent a few
//! degrees, its people moved to match) they crawl; measured on synthetic
//! Shelf scenes with the fitted detector noise, 300 rounds moved a rig 5°
//! off by 0.16°. A joint step follows the valley. Why not a crate: the
//! solvers on the registry that take sparse problems (tiny-solver,
//! apex-solver) bring faer and their own manifold and loss types for what is
//! here a 6N x 6N dense system (N cameras, at most a few dozen) built from
//! 3x3 point blocks; the dense LM crate used for resection
//! (levenberg-marquardt) has no Schur elimination, and the points number in
//! the tens of thousands.
//!
//! The gauge: the first seed camera is held, and the scale floats (it is
//! fixed later from the people); the damping keeps the reduced system
//! regular along the scale.
//!
//! With `refine_focal`, each camera (the gauge's too) has a seventh
//! parameter, its focal scale `s`: the ray predicted is `s π(R (X - C))`
//! against the ray undistorted with the starting focal length. The caller
//! folds the scales found into the intrinsics and undistorts the rays again
//! (`crate::adjust`), so that the distortion is exact at the fixed point.
//! Without it the seventh parameter is pinned, and so is the gauge's pose
//! with it: a pinned parameter's row and column are zero but for a 1 on the
//! diagonal, and its step is 0.

mod system;

use nalgebra::{Point3, Vector2, Vector3};

use crate::geometry::{CamPose, rotation_from_vector};
use crate::observations::{JOINTS, Observations};
use crate::place::Placement;
use system::{Layout, P, focal_sigma, normal_equations, reduced_system};

/// How the joint adjustment runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BundleOptions {
    /// Levenberg-Marquardt iterations at most.
    pub iterations: usize,
    /// Scale of the Cauchy loss, px.
    pub cauchy_px: f64,
    /// Also refine each camera's focal length (one scale for fx and fy).
    pub refine_focal: bool,
}

/// What [`adjust_jointly`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Adjusted {
    pub iterations: usize,
    /// Per camera, the factor its focal length is to be multiplied by (1
    /// unless `refine_focal`).
    pub focal_scale: Vec<f64>,
    /// Per camera, the standard deviation of that factor (`None` unless
    /// `refine_focal`): how firmly the images hold its focal length.
    pub focal_sigma: Vec<Option<f64>>,
}

/// One observation of a point: camera, its undistorted ray, its weight.
struct Seen {
    camera: usize,
    ray: Vector2<f64>,
    weight: f64,
}

/// One joint of one person, seen by two cameras or more.
struct Point {
    person: usize,
    joint: usize,
    x: Point3<f64>,
    seen: Vec<Seen>,
}

/// The residual (px) of `x` seen through `cam`, its focal scaled by `zoom`,
/// at `ray`; `None` behind it.
fn residual(
    cam: &CamPose,
    zoom: f64,
    x: &Point3<f64>,
    ray: &Vector2<f64>,
    focal: f64,
) -> Option<Vector2<f64>> {
    let p = cam.rotation * (x - cam.center);
    (p.z > 1e-9).then(|| focal * Vector2::new(zoom * p.x / p.z - ray.x, zoom * p.y / p.z - ray.y))
}

/// The Cauchy cost of a residual of squared length `e2`; behind a camera
/// counts as a residual of 10^4 px (bounded, like every Cauchy cost).
fn rho(e2: Option<f64>, s: f64) -> f64 {
    let e2 = e2.unwrap_or(1e8);
    s * s * (1.0 + e2 / (s * s)).ln()
}

fn total_cost(
    obs: &Observations,
    cams: &[Option<CamPose>],
    zoom: &[f64],
    points: &[Point3<f64>],
    seen: &[Point],
    s: f64,
) -> f64 {
    points
        .iter()
        .zip(seen)
        .map(|(x, p)| {
            p.seen
                .iter()
                .map(|v| {
                    let c = v.camera;
                    let e2 = cams[c]
                        .as_ref()
                        .and_then(|cam| residual(cam, zoom[c], x, &v.ray, obs.focal_px[c]))
                        .map(|r| r.norm_squared());
                    v.weight * rho(e2, s)
                })
                .sum::<f64>()
        })
        .sum()
}

/// weighted sightings by placed cameras.
fn points_of(obs: &Observations, placement: &Placement) -> Vec<Point> {
    let mut points = Vec::new();
    for (i, person) in placement.people.iter().enumerate() {
        for j in 0..JOINTS {
            let Some(x) = person.joints[j] else { continue };
            let seen: Vec<Seen> = person
                .members
                .iter()
                .enumerate()
                .filter_map(|(c, m)| {
                    placement.cameras[c]?;
                    let pose = &obs.poses[person.frame][c][(*m)?];
                    (pose.weight[j] > 0.0).then(|| Seen {
                        camera: c,
                        ray: pose.rays[j],
                        weight: pose.weight[j],
                    })
                })
                .collect();
            if seen.len() >= 2 {
                points.push(Point { person: i, joint: j, x, seen });
            }
        }
    }
    points
}

/// Adjusts every placed camera but the gauge and every point (and, with
/// `refine_focal`, every camera's focal scale). People's joints not in the
/// adjustment are left as they are.
pub fn adjust_jointly(
    obs: &Observations,
    placement: &mut Placement,
    options: &BundleOptions,
) -> Adjusted {
    let gauge = placement.seed.0;
    let s = options.cauchy_px;
    let n = placement.cameras.len();
    let mut zoom = vec![1.0; n];
    let mut points = points_of(obs, placement);
    let free: Vec<usize> = (0..n)
        .filter(|&c| placement.cameras[c].is_some() && (c != gauge || options.refine_focal))
        .collect();
    let mut slot = vec![None; n];
    for (k, &c) in free.iter().enumerate() {
        slot[c] = Some(k);
    }
    let layout = Layout { free, slot, gauge, refine_focal: options.refine_focal };
    if layout.free.is_empty() || points.is_empty() {
        return Adjusted { iterations: 0, focal_scale: zoom, focal_sigma: vec![None; n] };
    }
    let mut cams = placement.cameras.clone();
    let xs: Vec<Point3<f64>> = points.iter().map(|p| p.x).collect();
    let mut cost = total_cost(obs, &cams, &zoom, &xs, &points, s);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..options.iterations {
        iterations += 1;
        let normal = normal_equations(obs, &cams, &zoom, &points, &layout, s);
        // Damped steps until one lowers the cost.
        let mut accepted = false;
        let mut converged = false;
        for _ in 0..10 {
            let (sys, rhs, v_inv) = reduced_system(&normal, &layout, lambda);
            let Some(chol) = sys.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let dc = chol.solve(&rhs);
            // Back-substitute the points and try the step.
            let mut trial_cams = cams.clone();
            let mut trial_zoom = zoom.clone();
            for (slot_k, &c) in layout.free.iter().enumerate() {
                let Some(cam) = cams[c] else { continue };
                let d = dc.fixed_rows::<P>(P * slot_k);
                let w = Vector3::new(d[0], d[1], d[2]);
                trial_cams[c] = Some(CamPose {
                    rotation: rotation_from_vector(&w) * cam.rotation,
                    center: cam.center + Vector3::new(d[3], d[4], d[5]),
                });
                trial_zoom[c] = zoom[c] + d[6];
            }
            let trial_points: Vec<Point3<f64>> = points
                .iter()
                .zip(&normal.blocks)
                .zip(&v_inv)
                .map(|((p, b), inv)| {
                    let mut g = b.g;
                    for (c, w) in &b.w {
                        g += w.transpose() * dc.fixed_rows::<P>(P * c);
                    }
                    p.x - inv * g
                })
                .collect();
            let trial_cost = total_cost(obs, &trial_cams, &trial_zoom, &trial_points, &points, s);
            let zoom_ok = trial_zoom.iter().all(|&z| z > 0.0);
            if zoom_ok && trial_cost.is_finite() && trial_cost < cost {
                let gain = cost - trial_cost;
                cams = trial_cams;
                zoom = trial_zoom;
                for (p, x) in points.iter_mut().zip(trial_points) {
                    p.x = x;
                }
                cost = trial_cost;
                lambda = (lambda / 3.0).max(1e-9);
                accepted = true;
                converged = gain <= 1e-10 * cost.max(1e-300);
                break;
            }
            lambda *= 4.0;
        }
        if !accepted || converged {
            break;
        }
    }
    let sigma = if layout.refine_focal {
        focal_sigma(&normal_equations(obs, &cams, &zoom, &points, &layout, s), &layout, n)
    } else {
        vec![None; n]
    };
    placement.cameras = cams;
    for p in &points {
        placement.people[p.person].joints[p.joint] = Some(p.x);
    }
    Adjusted { iterations, focal_scale: zoom, focal_sigma: sigma }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adjust::median_error;
    use crate::align::rotation_angle;
    use crate::place::Person;
    use nalgebra::Rotation3;
    use sweeppose_core::pose::Frame;
    use sweeppose_core::test_support::{exact_views, shelf_people, shelf_rig};

    #[test]
    fn a_bent_rig_and_moved_joints_come_back_exactly() {
        let rig = shelf_rig();
        let people = shelf_people();
        // The same people, shifted a little each frame so the frames differ.
        let scenes: Vec<Vec<_>> = (0..6)
            .map(|k| {
                people
                    .iter()
                    .map(|p| {
                        let shift = Vector3::new(40.0 * k as f64, -25.0 * k as f64, 0.0);
                        p.map(|x| x + shift)
                    })
                    .collect()
            })
            .collect();
        let frames: Vec<Frame> = scenes
            .iter()
            .enumerate()
            .map(|(k, s)| Frame { number: k as u64, views: exact_views(&rig, s, 0.9) })
            .collect();
        let obs = Observations::new(&rig, &frames, 0.3).expect("observations");
        let truth: Vec<CamPose> = rig
            .cameras
            .iter()
            .map(|c| CamPose { rotation: c.rotation, center: c.center })
            .collect();
        // Every camera but the gauge turned 0.5° and moved 20 mm; joints 15 mm off.
        let cameras = truth
            .iter()
            .enumerate()
            .map(|(c, t)| {
                if c == 0 {
                    return Some(*t);
                }
                let turn = Rotation3::from_euler_angles(0.005, -0.006, 0.004 * c as f64);
                Some(CamPose {
                    rotation: turn.matrix() * t.rotation,
                    center: t.center + Vector3::new(20.0, -10.0, 12.0),
                })
            })
            .collect();
        let mut placement = Placement { cameras, people: Vec::new(), seed: (0, 1) };
        for (f, scene) in scenes.iter().enumerate() {
            for (i, joints) in scene.iter().enumerate() {
                let members = (0..rig.len())
                    .map(|c| obs.poses[f][c].iter().position(|p| p.index == i))
                    .collect();
                let joints =
                    std::array::from_fn(|j| Some(joints[j] + Vector3::new(15.0, 0.0, -9.0)));
                placement.people.push(Person { frame: f, members, joints });
            }
        }
        let before = median_error(&obs, &placement);
        let options = BundleOptions { iterations: 200, cauchy_px: 4.0, refine_focal: false };
        let iterations = adjust_jointly(&obs, &mut placement, &options).iterations;
        let after = median_error(&obs, &placement);
        assert!(before > 1.0, "the start is off: {before} px");
        assert!(after < 1e-6, "{after} px after {iterations} iterations");
        for (c, (found, t)) in placement.cameras.iter().zip(&truth).enumerate() {
            let found = found.expect("placed");
            let angle = rotation_angle(&(found.rotation * t.rotation.transpose()));
            assert!(angle < 1e-8, "camera {c}: {angle} rad off");
        }
    }
}
