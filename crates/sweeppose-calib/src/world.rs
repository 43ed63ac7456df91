//! Making a reconstruction metric and z-up: the similarity from the frame a
//! calibration from people ends in (arbitrary scale, orientation and origin)
//! to a world in millimetres with z up from the floor, the origin on the floor
//! under the people and x toward the first camera.
//!
//! The scale comes from adult body proportions (bone lengths as fractions of
//! stature, Winter) or from one known camera distance; the floor from the
//! people's ankles, since people stand on it.

use crate::align::Similarity;
use crate::{CalibError, Joints3};
use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use sweeppose_core::rig::Rig;

/// Where the metric scale comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScaleSource {
    /// adult proportions, with this body height in mm (default 1700)
    Proportions { height_mm: f64 },
    /// two cameras' centres this far apart (mm)
    CameraDistance { a: usize, b: usize, distance_mm: f64 },
}

impl Default for ScaleSource {
    fn default() -> Self {
        ScaleSource::Proportions { height_mm: DEFAULT_PERSON_HEIGHT_MM }
    }
}

/// The similarity found, and how it was found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WorldFix {
    /// Current frame -> metric z-up world, mm.
    pub similarity: Similarity,
    /// Human-readable: "bone lengths of 412 poses, height 1.70 m".
    pub scale_from: String,
    /// Ankle points that support the floor plane.
    pub floor_points: usize,
    /// What is uncertain about the result (it is still returned).
    pub warnings: Vec<String>,
}

pub const DEFAULT_PERSON_HEIGHT_MM: f64 = 1700.0;

/// The bones the scale is read from, as COCO-17 joint pairs (both sides), and
/// their length as a fraction of stature (Winter, Biomechanics and Motor
/// Control of Human Movement, segment lengths).
///
/// Only the long limb segments are used. Shoulder width (0.259 H) is left
/// out: it varies with build and sex more than limb lengths do, and where a
/// detector puts the shoulder keypoint across the body depends on the view
/// (the silhouette's edge from the front, nearer the joint from the side).
/// Hip width (0.191 H) is left out too: Winter measures it across the hips'
/// outline, while COCO's hip keypoints mark the hip joints inside the pelvis,
/// with a wide spread between annotators and detectors, so its ratio would be
/// both biased and noisy.
const BONES: [Bone; 4] = [
    Bone { name: "upper arm", sides: [(5, 7), (6, 8)], fraction: 0.186 },
    Bone { name: "forearm", sides: [(7, 9), (8, 10)], fraction: 0.146 },
    Bone { name: "thigh", sides: [(11, 13), (12, 14)], fraction: 0.245 },
    Bone { name: "shank", sides: [(13, 15), (14, 16)], fraction: 0.246 },
];

/// One limb segment: its COCO-17 joint pairs (left, right) and its length
/// as a fraction of stature.
struct Bone {
    name: &'static str,
    sides: [(usize, usize); 2],
    fraction: f64,
}

/// Fewer bone measurements than this give no trustworthy scale.
pub const MIN_BONE_MEASUREMENTS: usize = 20;

/// Fewer ankle points than this give no floor.
pub const MIN_ANKLES: usize = 10;

/// Height of the ankle joint above the floor as a fraction of stature (Winter).
const ANKLE_HEIGHT_FRACTION: f64 = 0.039;

/// An ankle within this distance of a candidate floor plane supports it, mm:
/// the triangulation noise of ankles, well below the lift of a walking step.
const FLOOR_INLIER_MM: f64 = 40.0;

/// RANSAC draws for the floor; the draws are seeded so a rig always gets the
/// same world.
const FLOOR_DRAWS: usize = 400;
const FLOOR_SEED: u64 = 0x5eed_f100;

/// People stand roughly upright, so a floor candidate tilted more than this
/// from their mean up direction is a plane through lifted feet, not the floor.
const MAX_FLOOR_TILT_DEG: f64 = 45.0;

/// Below this spread (standard deviation along the narrower floor axis, mm)
/// the ankles fix the floor's tilt poorly.
const MIN_ANKLE_SPREAD_MM: f64 = 300.0;

/// Below this spread the ankles are as good as a line (or a point): the
/// floor's normal is then taken from the people's up direction instead.
const LINE_SPREAD_MM: f64 = 30.0;

/// Fewer floor inliers than this fraction of all ankles earn a warning.
const MIN_INLIER_FRACTION: f64 = 0.5;

/// A camera closer than this to straight above the origin (angle from the
/// floor's normal) gives no x direction.
const OVERHEAD_DEG: f64 = 5.0;

/// Bone ratios that disagree by more than this factor earn a warning.
const BONE_DISAGREEMENT: f64 = 1.25;

/// poses: every person-frame triangulated in the current frame (arbitrary scale/orientation), rig: the cameras in that same frame.
///
/// Returns the similarity to a metric world (mm) whose floor is z = 0, z up,
/// the origin under the people's ankles (their geometric median) and x toward
/// camera 0. Fails with [`CalibError::Degenerate`] when the people give too
/// few bones or ankles, with [`CalibError::Input`] for a scale source that
/// does not fit the rig.
pub fn to_world(rig: &Rig, poses: &[Joints3], scale: ScaleSource) -> Result<WorldFix, CalibError> {
    if rig.cameras.is_empty() {
        return Err(CalibError::Input("the rig has no cameras".into()));
    }
    let mut warnings = Vec::new();
    let (factor, scale_from, height_mm) = match scale {
        ScaleSource::Proportions { height_mm } => {
            let (factor, from) = scale_from_proportions(poses, height_mm, &mut warnings)?;
            (factor, from, height_mm)
        }
        ScaleSource::CameraDistance { a, b, distance_mm } => {
            let (factor, from) = scale_from_cameras(rig, a, b, distance_mm)?;
            // Without a stature, the ankle height is that of a typical adult.
            (factor, from, DEFAULT_PERSON_HEIGHT_MM)
        }
    };

    // Work in the scaled frame from here on: thresholds are then millimetres.
    let scaled = |p: &Point3<f64>| Point3::from(p.coords * factor);
    let ankles: Vec<Point3<f64>> = poses
        .iter()
        .flat_map(|pose| [pose[15], pose[16]])
        .flatten()
        .filter(finite)
        .map(|p| scaled(&p))
        .collect();
    if ankles.len() < MIN_ANKLES {
        return Err(CalibError::Degenerate(format!(
            "{} ankle points: at least {MIN_ANKLES} are needed to find the floor",
            ankles.len()
        )));
    }
    let up = people_up(poses).ok_or_else(|| {
        CalibError::Degenerate(
            "no pose shows both ankles and the upper body: the floor's upper side is unknown"
                .into(),
        )
    })?;

    let floor = fit_floor(&ankles, &up, &mut warnings);
    let normal = floor.normal;
    // The ankle joints are above the floor by the ankle's height.
    let floor_offset = ANKLE_HEIGHT_FRACTION * height_mm;
    let floor_level = floor.level - floor_offset;

    let on_floor = |p: &Point3<f64>| p - normal * (normal.dot(&p.coords) - floor_level);
    let projected: Vec<Point3<f64>> = ankles.iter().map(on_floor).collect();
    let origin = on_floor(&geometric_median(&projected));

    let x_axis = floor_x_axis(rig, factor, &origin, &normal, &floor.major_axis, &mut warnings);
    let y_axis = normal.cross(&x_axis);
    let rotation =
        Matrix3::from_rows(&[x_axis.transpose(), y_axis.transpose(), normal.transpose()]);
    // world = R (factor * p - origin)
    let similarity =
        Similarity { scale: factor, rotation, translation: -(rotation * origin.coords) };
    Ok(WorldFix { similarity, scale_from, floor_points: floor.inliers, warnings })
}

/// A finite, strictly positive number (NaN is neither).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

fn finite(p: &Point3<f64>) -> bool {
    p.coords.iter().all(|v| v.is_finite())
}

/// Metric scale from bone lengths: per bone, the median length over all poses
/// and both sides; the scale is the median over bones of expected / measured.
/// Medians twice so that a mis-triangulated limb, or a detector that puts one
/// joint off, moves the result little.
fn scale_from_proportions(
    poses: &[Joints3],
    height_mm: f64,
    warnings: &mut Vec<String>,
) -> Result<(f64, String), CalibError> {
    if !positive(height_mm) {
        return Err(CalibError::Input(format!("body height {height_mm} mm is not a length")));
    }
    let mut ratios = Vec::new();
    let mut measurements = 0;
    let mut measured_poses = 0;
    let mut per_bone: Vec<Vec<f64>> = vec![Vec::new(); BONES.len()];
    for pose in poses {
        let mut any = false;
        for (lengths, bone) in per_bone.iter_mut().zip(BONES.iter()) {
            for &(i, j) in &bone.sides {
                if let (Some(a), Some(b)) = (pose[i], pose[j]) {
                    let len = (a - b).norm();
                    if len.is_finite() && len > 0.0 {
                        lengths.push(len);
                        any = true;
                    }
                }
            }
        }
        measured_poses += usize::from(any);
    }
    for (lengths, bone) in per_bone.iter_mut().zip(BONES.iter()) {
        measurements += lengths.len();
        if let Some(m) = median(lengths) {
            ratios.push((bone.name, bone.fraction * height_mm / m));
        }
    }
    if measurements < MIN_BONE_MEASUREMENTS {
        return Err(CalibError::Degenerate(format!(
            "{measurements} bone measurements: at least {MIN_BONE_MEASUREMENTS} are needed \
             for a scale from body proportions"
        )));
    }
    let mut values: Vec<f64> = ratios.iter().map(|(_, r)| *r).collect();
    let factor = median(&mut values)
        .ok_or_else(|| CalibError::Degenerate("no bone could be measured for a scale".into()))?;
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(0.0, f64::max);
    if hi > BONE_DISAGREEMENT * lo {
        let list: Vec<String> =
            ratios.iter().map(|(n, r)| format!("{n} {:.3}", r / factor)).collect();
        warnings.push(format!(
            "the bones disagree on the scale (relative to the chosen one: {}): \
             the poses may be mis-triangulated",
            list.join(", ")
        ));
    }
    if ratios.len() < 2 {
        warnings.push(format!("the scale rests on one bone only ({})", ratios[0].0));
    }
    let from =
        format!("bone lengths of {measured_poses} poses, height {:.2} m", height_mm / 1000.0);
    Ok((factor, from))
}

/// Metric scale from one known distance between two camera centres.
fn scale_from_cameras(
    rig: &Rig,
    a: usize,
    b: usize,
    distance_mm: f64,
) -> Result<(f64, String), CalibError> {
    let n = rig.cameras.len();
    if a >= n || b >= n || a == b {
        return Err(CalibError::Input(format!(
            "camera distance between cameras {a} and {b}: the rig has cameras 0..{n} and the two must differ"
        )));
    }
    if !positive(distance_mm) {
        return Err(CalibError::Input(format!("camera distance {distance_mm} mm is not a length")));
    }
    let (ca, cb) = (&rig.cameras[a], &rig.cameras[b]);
    let current = (ca.center - cb.center).norm();
    if !positive(current) {
        return Err(CalibError::Degenerate(format!(
            "cameras '{}' and '{}' are at one spot: their distance gives no scale",
            ca.name, cb.name
        )));
    }
    Ok((
        distance_mm / current,
        format!("distance of cameras '{}' and '{}', {distance_mm:.1} mm", ca.name, cb.name),
    ))
}

/// The mean direction from the people's ankles to their hips (unit), which
/// tells the floor's upper side, bounds its tilt, and stands in for its
/// normal when the ankles lie on a line. The mid-hip is used because it sits
/// straight above the mid-ankle of an upright person (a stride or a step to
/// the side is symmetric about it, over time); the head and the arms lean
/// forward of the feet, and one ankle alone is off to the side, so a pose
/// votes only with both ankles. Without both hips, the shoulders, then any upper-body
/// joint. Each pose votes with a unit vector so that near and far people
/// count alike (a direction is scale free, so the unscaled frame serves).
fn people_up(poses: &[Joints3]) -> Option<Vector3<f64>> {
    let mean_of = |pose: &Joints3, idx: &[usize]| {
        let pts: Vec<Point3<f64>> = idx.iter().filter_map(|&i| pose[i]).filter(finite).collect();
        (pts.len() == idx.len())
            .then(|| pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64)
    };
    let mean_any = |pose: &Joints3, idx: &[usize]| {
        let pts: Vec<Point3<f64>> = idx.iter().filter_map(|&i| pose[i]).filter(finite).collect();
        (!pts.is_empty())
            .then(|| pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64)
    };
    let upper: Vec<usize> = (0..=12).collect();
    let mut sum = Vector3::zeros();
    for pose in poses {
        let top = mean_of(pose, &[11, 12])
            .or_else(|| mean_of(pose, &[5, 6]))
            .or_else(|| mean_any(pose, &upper));
        if let (Some(top), Some(feet)) = (top, mean_of(pose, &[15, 16])) {
            let d = top - feet;
            let n = d.norm();
            if n > 0.0 && n.is_finite() {
                sum += d / n;
            }
        }
    }
    let n = sum.norm();
    (n > 0.0 && n.is_finite()).then(|| sum / n)
}

/// The plane the ankle joints move on: `normal · p = level`, normal toward
/// the heads.
struct Floor {
    normal: Vector3<f64>,
    level: f64,
    inliers: usize,
    /// The direction the ankles spread most along (in the plane): a fallback
    /// x axis when no camera gives one.
    major_axis: Vector3<f64>,
}

/// RANSAC over ankle triples, then a least-squares refit on the inliers.
///
/// A candidate's score is its inliers less the ankles clearly below it: feet
/// are lifted off the floor, never pushed through it, so of two planes with
/// equal support the lower one is the floor.
fn fit_floor(ankles: &[Point3<f64>], up: &Vector3<f64>, warnings: &mut Vec<String>) -> Floor {
    let n = ankles.len();
    let max_tilt_cos = MAX_FLOOR_TILT_DEG.to_radians().cos();
    let score = |normal: &Vector3<f64>, level: f64| {
        let mut inliers = 0i64;
        let mut below = 0i64;
        for p in ankles {
            let d = normal.dot(&p.coords) - level;
            if d.abs() <= FLOOR_INLIER_MM {
                inliers += 1;
            } else if d < -2.0 * FLOOR_INLIER_MM {
                below += 1;
            }
        }
        inliers - below
    };

    // Start from the plane through all ankles with the people's up direction,
    // so a degenerate sample set still leaves a sensible candidate.
    let centroid = mean(ankles);
    let mut best_normal = *up;
    let mut best_level = up.dot(&lowest_layer(ankles, up, centroid).coords);
    let mut best_score = score(&best_normal, best_level);

    let mut rng = StdRng::seed_from_u64(FLOOR_SEED);
    for _ in 0..FLOOR_DRAWS {
        let (i, j, k) = (rng.random_range(0..n), rng.random_range(0..n), rng.random_range(0..n));
        if i == j || j == k || i == k {
            continue;
        }
        let cross = (ankles[j] - ankles[i]).cross(&(ankles[k] - ankles[i]));
        let len = cross.norm();
        // Tiny triangles give a normal from noise.
        if !(len.is_finite() && len > FLOOR_INLIER_MM * FLOOR_INLIER_MM) {
            continue;
        }
        let mut normal = cross / len;
        if normal.dot(up) < 0.0 {
            normal = -normal;
        }
        if normal.dot(up) < max_tilt_cos {
            continue;
        }
        let level = normal.dot(&ankles[i].coords);
        let s = score(&normal, level);
        if s > best_score {
            (best_normal, best_level, best_score) = (normal, level, s);
        }
    }

    // Refit on the inliers, twice: the refit plane may gain or lose a few.
    let mut normal = best_normal;
    let mut level = best_level;
    let mut inliers: Vec<Point3<f64>> = Vec::new();
    let mut spread = (0.0, 0.0);
    let mut major_axis = any_perpendicular(&normal);
    for _ in 0..2 {
        inliers = ankles
            .iter()
            .filter(|p| (normal.dot(&p.coords) - level).abs() <= FLOOR_INLIER_MM)
            .copied()
            .collect();
        if inliers.len() < 3 {
            break;
        }
        let c = mean(&inliers);
        let eig = SymmetricEigen::new(covariance(&inliers, &c));
        let mut order = [0, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let sd = |k: usize| eig.eigenvalues[order[k]].max(0.0).sqrt();
        spread = (sd(0), sd(1));
        major_axis = eig.eigenvectors.column(order[0]).into_owned();
        if spread.1 < LINE_SPREAD_MM {
            // Ankles on a line leave the plane free to turn about it: keep the
            // people's up direction for the normal, through the inliers.
            normal = *up;
        } else {
            let mut fitted = eig.eigenvectors.column(order[2]).into_owned();
            if fitted.dot(up) < 0.0 {
                fitted = -fitted;
            }
            normal = fitted.normalize();
        }
        level = normal.dot(&c.coords);
    }
    major_axis = (major_axis - normal * normal.dot(&major_axis))
        .try_normalize(1e-12)
        .unwrap_or_else(|| any_perpendicular(&normal));

    if spread.1 < LINE_SPREAD_MM {
        warnings.push(format!(
            "the ankles lie along a line ({:.0} mm long): the floor's tilt comes from the \
             people's upright posture",
            4.0 * spread.0
        ));
    } else if spread.1 < MIN_ANKLE_SPREAD_MM {
        warnings.push(format!(
            "the ankles span only about {:.0} x {:.0} mm: the floor's tilt is uncertain \
             (people who move around the scene fix it better)",
            4.0 * spread.0,
            4.0 * spread.1
        ));
    }
    let fraction = inliers.len() as f64 / n as f64;
    if fraction < MIN_INLIER_FRACTION {
        warnings.push(format!(
            "only {} of {n} ankle points lie on the floor plane: the floor is uncertain",
            inliers.len()
        ));
    }
    Floor { normal, level, inliers: inliers.len(), major_axis }
}

/// A point at the height of the lowest dense layer of ankles along `up`: the
/// starting candidate for the floor (a low quantile, not the minimum, so a
/// stray ankle below the floor does not set it).
fn lowest_layer(ankles: &[Point3<f64>], up: &Vector3<f64>, centroid: Point3<f64>) -> Point3<f64> {
    let mut heights: Vec<f64> = ankles.iter().map(|p| up.dot(&(p - centroid))).collect();
    heights.sort_by(f64::total_cmp);
    let q = heights[heights.len() / 10];
    centroid + up * q
}

/// The x axis: toward camera 0 (else camera 1, else any camera, else the
/// ankles' main direction) along the floor.
fn floor_x_axis(
    rig: &Rig,
    factor: f64,
    origin: &Point3<f64>,
    normal: &Vector3<f64>,
    fallback: &Vector3<f64>,
    warnings: &mut Vec<String>,
) -> Vector3<f64> {
    let min_sin = OVERHEAD_DEG.to_radians().sin();
    for (i, cam) in rig.cameras.iter().enumerate() {
        let v = cam.center.coords * factor - origin.coords;
        let along = v - normal * normal.dot(&v);
        let (len, total) = (along.norm(), v.norm());
        if total.is_finite() && len > min_sin * total && len > 0.0 {
            if i > 0 {
                warnings.push(format!(
                    "camera '{}' is almost straight above the people: x points toward camera '{}' instead",
                    rig.cameras[0].name, cam.name
                ));
            }
            return along / len;
        }
    }
    warnings.push(
        "every camera is straight above the people: x follows the ankles' main direction".into(),
    );
    *fallback
}

fn any_perpendicular(n: &Vector3<f64>) -> Vector3<f64> {
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    (helper - n * n.dot(&helper)).normalize()
}

fn mean(points: &[Point3<f64>]) -> Point3<f64> {
    let n = points.len().max(1) as f64;
    Point3::from(points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n)
}

fn covariance(points: &[Point3<f64>], c: &Point3<f64>) -> Matrix3<f64> {
    let n = points.len().max(1) as f64;
    points.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p - c;
        a + d * d.transpose()
    }) / n
}

/// Median of finite values (the mean of the middle two for an even count).
fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let m = values.len() / 2;
    Some(if values.len() % 2 == 1 { values[m] } else { 0.5 * (values[m - 1] + values[m]) })
}

/// The geometric median (Weiszfeld): the point of least summed distance. It
/// does not depend on the frame's axes, unlike a per-coordinate median, and a
/// few stray ankles do not pull it as they pull the centroid.
fn geometric_median(points: &[Point3<f64>]) -> Point3<f64> {
    let mut m = mean(points);
    for _ in 0..100 {
        let (mut num, mut den) = (Vector3::zeros(), 0.0);
        for p in points {
            // Clamp the distance so a point that coincides with the estimate
            // does not divide by zero; the estimate then stays near it.
            let w = 1.0 / (p - m).norm().max(1e-6);
            num += p.coords * w;
            den += w;
        }
        let next = Point3::from(num / den);
        let step = (next - m).norm();
        m = next;
        if step < 1e-6 {
            break;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{compare_rigs, transform_rig};
    use nalgebra::{Rotation3, Unit};
    use sweeppose_core::synth::figure::Figure;
    use sweeppose_core::test_support::shelf_rig;

    fn as_joints3(j: [Point3<f64>; 17]) -> Joints3 {
        j.map(Some)
    }

    /// A 3 x 3 grid of standing people around (0, 0), facing various ways,
    /// repeated with other yaws: 27 people, 54 ankles, all at one height.
    fn crowd() -> Vec<[Point3<f64>; 17]> {
        let mut out = Vec::new();
        for (k, yaw0) in [0.0, 2.1, -1.7].into_iter().enumerate() {
            for ix in -1..=1 {
                for iy in -1..=1 {
                    let yaw = yaw0 + 0.4 * (ix + 2 * iy) as f64 + k as f64;
                    out.push(Figure::standing(1000.0 * ix as f64, 900.0 * iy as f64, yaw).joints());
                }
            }
        }
        out
    }

    fn random_similarity(rng: &mut StdRng) -> Similarity {
        let axis = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        Similarity {
            scale: 10f64.powf(rng.random_range(-3.0..1.0)),
            rotation: Rotation3::from_axis_angle(
                &Unit::new_normalize(axis),
                rng.random_range(-3.1..3.1),
            )
            .into_inner(),
            translation: Vector3::new(
                rng.random_range(-9000.0..9000.0),
                rng.random_range(-9000.0..9000.0),
                rng.random_range(-9000.0..9000.0),
            ),
        }
    }

    fn moved(people: &[[Point3<f64>; 17]], s: &Similarity) -> Vec<Joints3> {
        people.iter().map(|p| as_joints3(p.map(|q| s.apply(&q)))).collect()
    }

    fn bone_length(j: &[Point3<f64>; 17], (a, b): (usize, usize)) -> f64 {
        (j[a] - j[b]).norm()
    }

    /// The figure's own bones against Winter's: the per-bone ratio
    /// `Winter fraction * H / figure length`, for the figure's stature 1750.
    fn figure_ratios(height_mm: f64) -> Vec<f64> {
        let j = Figure::standing(0.0, 0.0, 0.0).joints();
        BONES
            .iter()
            .map(|bone| {
                let (l, r) = (bone_length(&j, bone.sides[0]), bone_length(&j, bone.sides[1]));
                assert!((l - r).abs() < 1e-9, "the figure is symmetric");
                bone.fraction * height_mm / l
            })
            .collect()
    }

    fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.cross(b).norm().atan2(a.dot(b)).to_degrees()
    }

    /// The height of the figure's ankle joints above its floor (z = 0).
    fn figure_ankle_z() -> f64 {
        let j = Figure::standing(0.0, 0.0, 0.0).joints();
        assert!((j[15].z - j[16].z).abs() < 1e-9);
        j[15].z
    }

    #[test]
    fn camera_distance_brings_back_the_world_exactly() {
        let rig = shelf_rig();
        let people = crowd();
        let distance = (rig.cameras[0].center - rig.cameras[3].center).norm();
        let mut rng = StdRng::seed_from_u64(11);
        for _ in 0..6 {
            let s = random_similarity(&mut rng);
            let fix = to_world(
                &transform_rig(&rig, &s),
                &moved(&people, &s),
                ScaleSource::CameraDistance { a: 0, b: 3, distance_mm: distance },
            )
            .expect("a world");
            assert!(fix.warnings.is_empty(), "{:?}", fix.warnings);
            assert_eq!(fix.floor_points, 2 * people.len());
            // Original -> moved -> fixed must be a turn about z and a shift.
            let total = s.then(&fix.similarity);
            assert!((total.scale - 1.0).abs() < 1e-6, "scale {}", total.scale);
            let z = total.rotation * Vector3::z();
            assert!(
                angle_deg(&z, &Vector3::z()) < 0.1 / 1000.0,
                "z tilted by {}°",
                angle_deg(&z, &Vector3::z())
            );
            // The floor is where the figure's is, up to the ankle height that
            // Winter's proportions assume instead of the figure's.
            let lift = ANKLE_HEIGHT_FRACTION * DEFAULT_PERSON_HEIGHT_MM - figure_ankle_z();
            assert!((total.translation.z - lift).abs() < 1e-6, "{} vs {lift}", total.translation.z);
            // The fixed rig is the original one, moved about z.
            let world = transform_rig(&rig, &total);
            let cmp = compare_rigs(&world, &rig).expect("comparable");
            assert!(cmp.worst_rotation_deg < 1e-6 && cmp.worst_center_mm < 1e-6, "{cmp:?}");
            assert!((cmp.scale - 1.0).abs() < 1e-9);
            // x toward camera 0.
            let c0 = world.cameras[0].center;
            assert!(c0.y.abs() < 1e-6 && c0.x > 0.0, "{c0}");
            // The origin is under the people: the crowd is centred on (0, 0).
            let origin = total.inverse().apply(&Point3::origin());
            assert!(origin.coords.xy().norm() < 150.0, "origin {origin}");
            assert!((origin.z + lift).abs() < 1e-6);
            // Joints land on the originals moved the same way.
            for (p, q) in people.iter().zip(moved(&people, &s)) {
                for (a, b) in p.iter().zip(q.iter().flatten()) {
                    assert!((total.apply(a) - fix.similarity.apply(b)).norm() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn proportions_give_the_scale_within_the_figures_mismatch() {
        let rig = shelf_rig();
        let people = crowd();
        // The figure is 1750 mm tall and its bones are not exactly Winter's:
        // the recovered scale is off by the median of the per-bone ratios.
        let mut ratios = figure_ratios(DEFAULT_PERSON_HEIGHT_MM);
        let expected = median(&mut ratios).expect("ratios");
        let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ratios.iter().copied().fold(0.0, f64::max);
        // upper arm 0.170 H vs 0.186 H, forearm 0.150 vs 0.146, thigh and
        // shank 0.250 vs 0.245 / 0.246, and 1700 / 1750: about 0.953.
        assert!((expected - 0.9537).abs() < 1e-3, "{expected}");
        let mut rng = StdRng::seed_from_u64(12);
        for _ in 0..4 {
            let s = random_similarity(&mut rng);
            let fix =
                to_world(&transform_rig(&rig, &s), &moved(&people, &s), ScaleSource::default())
                    .expect("a world");
            let total = s.then(&fix.similarity);
            assert!(total.scale > lo && total.scale < hi);
            assert!((total.scale - expected).abs() < 1e-9, "{} vs {expected}", total.scale);
            let z = total.rotation * Vector3::z();
            assert!(angle_deg(&z, &Vector3::z()) < 0.1, "z tilted");
            // Heights above the floor come out at the recovered scale, after
            // the Winter ankle height in place of the figure's.
            let lift =
                ANKLE_HEIGHT_FRACTION * DEFAULT_PERSON_HEIGHT_MM - expected * figure_ankle_z();
            let nose = total.apply(&people[0][0]);
            assert!((nose.z - (expected * people[0][0].z + lift)).abs() < 1e-6);
            assert!(fix.scale_from.contains("27 poses"), "{}", fix.scale_from);
            assert!(fix.scale_from.contains("1.70 m"), "{}", fix.scale_from);
            assert_eq!(fix.floor_points, 54);
        }
        // With the figure's own stature, only the bone mismatch remains.
        let fix = to_world(
            &rig,
            &moved(&people, &Similarity::identity()),
            ScaleSource::Proportions { height_mm: 1750.0 },
        )
        .expect("a world");
        let mut own = figure_ratios(1750.0);
        let own = median(&mut own).expect("ratios");
        assert!((fix.similarity.scale - own).abs() < 1e-9 && (own - 0.98).abs() < 0.01);
    }

    #[test]
    fn lifted_feet_and_stray_ankles_do_not_move_the_floor() {
        let rig = shelf_rig();
        let mut people = crowd();
        // Walking: a third of the people have one foot 150-300 mm up, and one
        // badly triangulated ankle lies far below the floor.
        for (k, p) in people.iter_mut().enumerate().filter(|(k, _)| k % 3 == 0) {
            p[15].z += 150.0 + 10.0 * k as f64;
            p[13].z += 80.0;
        }
        people[4][16].z -= 600.0;
        let s = random_similarity(&mut StdRng::seed_from_u64(13));
        let distance = (rig.cameras[1].center - rig.cameras[2].center).norm();
        let fix = to_world(
            &transform_rig(&rig, &s),
            &moved(&people, &s),
            ScaleSource::CameraDistance { a: 1, b: 2, distance_mm: distance },
        )
        .expect("a world");
        let total = s.then(&fix.similarity);
        let z = total.rotation * Vector3::z();
        assert!(angle_deg(&z, &Vector3::z()) < 0.1 / 1000.0);
        let lift = ANKLE_HEIGHT_FRACTION * DEFAULT_PERSON_HEIGHT_MM - figure_ankle_z();
        assert!((total.translation.z - lift).abs() < 1e-6);
        assert_eq!(fix.floor_points, 2 * people.len() - 9 - 1);
    }

    #[test]
    fn noisy_ankles_still_give_a_level_floor() {
        let rig = shelf_rig();
        let mut rng = StdRng::seed_from_u64(14);
        let mut people = crowd();
        for p in people.iter_mut() {
            for q in p.iter_mut() {
                for c in q.coords.iter_mut() {
                    *c += rng.random_range(-10.0..10.0);
                }
            }
        }
        let s = random_similarity(&mut rng);
        let fix = to_world(&transform_rig(&rig, &s), &moved(&people, &s), ScaleSource::default())
            .expect("a world");
        let total = s.then(&fix.similarity);
        let z = total.rotation * Vector3::z();
        assert!(angle_deg(&z, &Vector3::z()) < 1.0, "{}", angle_deg(&z, &Vector3::z()));
        assert!((total.scale / 0.9537 - 1.0).abs() < 0.03, "{}", total.scale);
    }

    #[test]
    fn a_person_who_never_moves_gives_a_warning_not_a_tilt() {
        let rig = shelf_rig();
        let people: Vec<_> =
            (0..30).map(|_| Figure::standing(300.0, -200.0, 0.8).joints()).collect();
        let s = random_similarity(&mut StdRng::seed_from_u64(15));
        let fix = to_world(&transform_rig(&rig, &s), &moved(&people, &s), ScaleSource::default())
            .expect("a world");
        assert!(fix.warnings.iter().any(|w| w.contains("line")), "{:?}", fix.warnings);
        let total = s.then(&fix.similarity);
        // The figure's mid-hip is straight above its mid-ankle.
        let z = total.rotation * Vector3::z();
        assert!(angle_deg(&z, &Vector3::z()) < 0.1);
        let origin = total.inverse().apply(&Point3::origin());
        assert!((origin.coords.xy() - nalgebra::Vector2::new(300.0, -200.0)).norm() < 150.0);
    }

    #[test]
    fn a_camera_overhead_gives_way_to_the_next() {
        let mut rig = shelf_rig();
        let people = crowd();
        // Put camera 0 straight above the crowd's centre.
        rig.cameras[0].center = Point3::new(0.0, 0.0, 4000.0);
        let fix = to_world(&rig, &moved(&people, &Similarity::identity()), ScaleSource::default())
            .expect("a world");
        assert!(fix.warnings.iter().any(|w| w.contains("straight above")), "{:?}", fix.warnings);
        let c1 = fix.similarity.apply(&rig.cameras[1].center);
        assert!(c1.y.abs() < 1e-6 && c1.x > 0.0);
    }

    #[test]
    fn too_little_input_is_refused() {
        let rig = shelf_rig();
        let people: Vec<Joints3> = crowd().into_iter().map(as_joints3).collect();
        // Two people: 16 bones.
        assert!(matches!(
            to_world(&rig, &people[..2], ScaleSource::default()),
            Err(CalibError::Degenerate(_))
        ));
        // Bones enough, ankles too few.
        let mut no_ankles = people.clone();
        for p in no_ankles.iter_mut().skip(4) {
            p[15] = None;
            p[16] = None;
        }
        match to_world(&rig, &no_ankles, ScaleSource::default()) {
            Err(CalibError::Degenerate(m)) => assert!(m.contains("ankle"), "{m}"),
            other => panic!("{other:?}"),
        }
        // Ankles but nothing above them.
        let mut legless: Vec<Joints3> = people.clone();
        for p in legless.iter_mut() {
            for q in p.iter_mut().take(13) {
                *q = None;
            }
        }
        assert!(matches!(
            to_world(&rig, &legless, ScaleSource::CameraDistance { a: 0, b: 1, distance_mm: 1.0 }),
            Err(CalibError::Degenerate(_))
        ));
        for bad in [
            ScaleSource::CameraDistance { a: 0, b: 9, distance_mm: 1000.0 },
            ScaleSource::CameraDistance { a: 2, b: 2, distance_mm: 1000.0 },
            ScaleSource::CameraDistance { a: 0, b: 1, distance_mm: -1.0 },
            ScaleSource::Proportions { height_mm: f64::NAN },
        ] {
            assert!(matches!(to_world(&rig, &people, bad), Err(CalibError::Input(_))), "{bad:?}");
        }
        let mut together = rig.clone();
        together.cameras[1].center = together.cameras[0].center;
        assert!(matches!(
            to_world(
                &together,
                &people,
                ScaleSource::CameraDistance { a: 0, b: 1, distance_mm: 1.0 }
            ),
            Err(CalibError::Degenerate(_))
        ));
        assert!(matches!(
            to_world(&Rig::new(Vec::new()), &people, ScaleSource::default()),
            Err(CalibError::Input(_))
        ));
    }

    #[test]
    fn the_fix_serialises() {
        let rig = shelf_rig();
        let people: Vec<Joints3> = crowd().into_iter().map(as_joints3).collect();
        let fix = to_world(&rig, &people, ScaleSource::default()).expect("a world");
        let json = serde_json::to_value(&fix).expect("json");
        assert!(json["similarity"]["scale"].as_f64().is_some());
        assert_eq!(json["floor_points"], 54);
    }
}
