//! Bundle adjustment of the placed cameras and the people's joints, with a
//! robust (Cauchy) loss weighted by detector confidence, by resection and
//! intersection in turn: every joint triangulated with the cameras held, then
//! every camera's 6-DoF pose refined by Levenberg-Marquardt with the joints
//! held. The first seed camera is held throughout (the gauge); the scale
//! floats and is fixed later from the people (see `world`).
//!
//! Alternating converges more slowly than a joint sparse solve but each step
//! is small, dense and parallel (people, then cameras), and its fixed point is
//! the same minimum.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{Point3, Vector2, Vector3};
use nalgebra34 as na34;
use rayon::prelude::*;

use crate::bundle::{Adjusted, BundleOptions, adjust_jointly};
use crate::geometry::{CamPose, rotation_from_vector, triangulate};
use crate::observations::{JOINTS, Observations};
use crate::place::{Person, Placement};

/// How the adjustment runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdjustOptions {
    /// Resection-intersection rounds at most.
    pub rounds: usize,
    /// Scale of the Cauchy loss, px: errors well past it weigh little.
    pub cauchy_px: f64,
    /// At most this many joint observations per camera in its resection
    /// (evenly spread over the frames), to bound the cost on long takes.
    pub max_observations: usize,
    /// Iterations of the joint adjustment ([`crate::bundle`]) after the
    /// alternation (0: none).
    pub joint_iterations: usize,
    /// Also refine each camera's focal length (one scale for fx and fy), in
    /// the joint adjustment: `--refine-focal` (at least
    /// [`crate::MIN_CAMERAS_FOR_FOCAL`] cameras).
    pub refine_focal: bool,
}

impl Default for AdjustOptions {
    fn default() -> Self {
        AdjustOptions {
            rounds: 30,
            cauchy_px: 4.0,
            max_observations: 6000,
            joint_iterations: 100,
            refine_focal: false,
        }
    }
}

/// The Cauchy loss's weight of an error (IRLS): 1 at 0, 1/2 at `scale`.
#[inline]
pub fn cauchy(e_px: f64, scale: f64) -> f64 {
    1.0 / (1.0 + (e_px / scale) * (e_px / scale))
}

/// Joint `j` of `person` with robust weights: triangulate, reweight, again.
fn intersect(
    obs: &Observations,
    cams: &[Option<CamPose>],
    person: &Person,
    j: usize,
    scale: f64,
) -> Option<Point3<f64>> {
    let views: Vec<(usize, CamPose, Vector2<f64>, f64)> = person
        .members
        .iter()
        .enumerate()
        .filter_map(|(c, m)| {
            let pose = &obs.poses[person.frame][c][(*m)?];
            (pose.weight[j] > 0.0).then_some((c, cams[c]?, pose.rays[j], pose.weight[j]))
        })
        .collect();
    let plain: Vec<_> = views.iter().map(|v| (v.1, v.2, v.3)).collect();
    let mut x = triangulate(&plain)?;
    for _ in 0..2 {
        let weighted: Vec<_> = views
            .iter()
            .map(|(c, cam, ray, w)| {
                (*cam, *ray, w * cauchy(cam.error_px(&x, ray, obs.focal_px[*c]), scale))
            })
            .collect();
        x = triangulate(&weighted)?;
    }
    Some(x)
}

/// One camera's resection: residuals `sqrt(w) f (proj - ray)` over the
/// held joints, parameters `(ω, C)` with `R = exp([ω]x) R0`.
struct Resection {
    r0: nalgebra::Matrix3<f64>,
    omega: Vector3<f64>,
    center: Point3<f64>,
    focal: f64,
    points: Vec<(Point3<f64>, Vector2<f64>, f64)>,
}

impl Resection {
    fn pose_of(&self, omega: &Vector3<f64>, center: &Point3<f64>) -> CamPose {
        CamPose { rotation: rotation_from_vector(omega) * self.r0, center: *center }
    }

    fn residuals_at(&self, omega: &Vector3<f64>, center: &Point3<f64>) -> Vec<f64> {
        let cam = self.pose_of(omega, center);
        let mut out = Vec::with_capacity(2 * self.points.len());
        for (x, ray, w) in &self.points {
            let p = cam.rotation * (x - cam.center);
            // Behind the camera: a large, smooth penalty rather than NaN.
            let z = if p.z > 1e-9 { p.z } else { 1e-9 };
            let s = w.sqrt() * self.focal;
            out.push(s * (p.x / z - ray.x));
            out.push(s * (p.y / z - ray.y));
        }
        out
    }
}

type Params = na34::Vector6<f64>;

impl LeastSquaresProblem<f64, na34::Dyn, na34::U6> for Resection {
    type ResidualStorage = na34::VecStorage<f64, na34::Dyn, na34::U1>;
    type JacobianStorage = na34::VecStorage<f64, na34::Dyn, na34::U6>;
    type ParameterStorage = na34::ArrayStorage<f64, 6, 1>;

    fn set_params(&mut self, x: &Params) {
        self.omega = Vector3::new(x[0], x[1], x[2]);
        self.center = Point3::new(x[3], x[4], x[5]);
    }

    fn params(&self) -> Params {
        Params::new(
            self.omega.x,
            self.omega.y,
            self.omega.z,
            self.center.x,
            self.center.y,
            self.center.z,
        )
    }

    fn residuals(&self) -> Option<na34::DVector<f64>> {
        let r = self.residuals_at(&self.omega, &self.center);
        r.iter().all(|v| v.is_finite()).then(|| na34::DVector::from_vec(r))
    }

    fn jacobian(&self) -> Option<na34::OMatrix<f64, na34::Dyn, na34::U6>> {
        // Central differences: six parameters, so twelve cheap evaluations.
        let m = 2 * self.points.len();
        let mut jac = na34::OMatrix::<f64, na34::Dyn, na34::U6>::zeros(m);
        let scale_c = 1.0 + self.center.coords.norm();
        for k in 0..6 {
            let h = if k < 3 { 1e-7 } else { 1e-7 * scale_c };
            let (mut wp, mut wm) = (self.omega, self.omega);
            let (mut cp, mut cm) = (self.center, self.center);
            if k < 3 {
                wp[k] += h;
                wm[k] -= h;
            } else {
                cp[k - 3] += h;
                cm[k - 3] -= h;
            }
            let rp = self.residuals_at(&wp, &cp);
            let rm = self.residuals_at(&wm, &cm);
            for i in 0..m {
                jac[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        jac.iter().all(|v| v.is_finite()).then_some(jac)
    }
}

/// The refined pose of camera `c` from the held joints.
fn resect(
    obs: &Observations,
    cam: CamPose,
    c: usize,
    people: &[Person],
    options: &AdjustOptions,
) -> CamPose {
    let mut points = Vec::new();
    for person in people {
        let Some(m) = person.members[c] else { continue };
        let pose = &obs.poses[person.frame][c][m];
        for j in 0..JOINTS {
            if let Some(x) = person.joints[j].filter(|_| pose.weight[j] > 0.0) {
                let e = cam.error_px(&x, &pose.rays[j], obs.focal_px[c]);
                points.push((x, pose.rays[j], pose.weight[j] * cauchy(e, options.cauchy_px)));
            }
        }
    }
    if points.len() > options.max_observations {
        let n = points.len();
        points = (0..options.max_observations)
            .map(|i| points[i * n / options.max_observations])
            .collect();
    }
    resect_points(cam, obs.focal_px[c], points)
}

/// The pose from `cam` that best reprojects weighted `(joint, ray, weight)`
/// correspondences, by Levenberg-Marquardt; `cam` itself where they are
/// fewer than six or the solve fails.
pub fn resect_points(
    cam: CamPose,
    focal_px: f64,
    points: Vec<(Point3<f64>, Vector2<f64>, f64)>,
) -> CamPose {
    if points.len() < 6 {
        return cam;
    }
    let problem = Resection {
        r0: cam.rotation,
        omega: Vector3::zeros(),
        center: cam.center,
        focal: focal_px,
        points,
    };
    let (solved, report) = LevenbergMarquardt::new().with_patience(50).minimize(problem);
    if report.objective_function.is_finite() {
        solved.pose_of(&solved.omega, &solved.center)
    } else {
        cam
    }
}

/// Median reprojection error (px) over every member joint of every person.
pub fn median_error(obs: &Observations, placement: &Placement) -> f64 {
    let mut e = Vec::new();
    for p in &placement.people {
        for (c, m) in p.members.iter().enumerate() {
            let (Some(m), Some(cam)) = (m, placement.cameras[c]) else { continue };
            let pose = &obs.poses[p.frame][c][*m];
            for j in 0..JOINTS {
                if let Some(x) = p.joints[j].filter(|_| pose.weight[j] > 0.0) {
                    e.push(cam.error_px(&x, &pose.rays[j], obs.focal_px[c]));
                }
            }
        }
    }
    if e.is_empty() {
        return f64::INFINITY;
    }
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

/// Triangulates every joint with robust weights (the intersection half).
pub fn intersect_all(obs: &Observations, placement: &mut Placement, scale: f64) {
    let cams = placement.cameras.clone();
    placement.people.par_iter_mut().for_each(|person| {
        for j in 0..JOINTS {
            person.joints[j] = intersect(obs, &cams, person, j, scale);
        }
    });
}

/// Runs the adjustment in place; returns the rounds run and what the joint
/// adjustment found of the focal lengths (factors of 1 unless
/// `refine_focal`), for the caller to fold into the intrinsics.
pub fn adjust(
    obs: &Observations,
    placement: &mut Placement,
    options: &AdjustOptions,
) -> (usize, Adjusted) {
    let gauge = placement.seed.0;
    let mut last = f64::INFINITY;
    for round in 0..options.rounds {
        intersect_all(obs, placement, options.cauchy_px);
        let people = &placement.people;
        let updated: Vec<Option<CamPose>> = placement
            .cameras
            .par_iter()
            .enumerate()
            .map(|(c, cam)| {
                let cam = (*cam)?;
                Some(if c == gauge { cam } else { resect(obs, cam, c, people, options) })
            })
            .collect();
        placement.cameras = updated;
        let now = median_error(obs, placement);
        if round >= 2 && (last - now).abs() <= 1e-9 * last.max(1e-12) {
            return (round + 1, joint_step(obs, placement, options));
        }
        last = now;
    }
    intersect_all(obs, placement, options.cauchy_px);
    (options.rounds, joint_step(obs, placement, options))
}

/// The alternation's result taken further by the joint adjustment.
fn joint_step(obs: &Observations, placement: &mut Placement, options: &AdjustOptions) -> Adjusted {
    if options.joint_iterations == 0 {
        let n = placement.cameras.len();
        return Adjusted { iterations: 0, focal_scale: vec![1.0; n], focal_sigma: vec![None; n] };
    }
    let bundle = BundleOptions {
        iterations: options.joint_iterations,
        cauchy_px: options.cauchy_px,
        refine_focal: options.refine_focal,
    };
    adjust_jointly(obs, placement, &bundle)
}
