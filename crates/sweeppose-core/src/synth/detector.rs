//! A 2D detector's errors as data, fitted on real detections against the
//! ground truth projected into each camera, and sampled by the synthetic
//! scenes in place of the release's 1 px noise.
//!
//! Per COCO-17 joint: a Gaussian core and a heavy tail (a Gamma(2) radius in
//! a random direction), both in pixels at a reference person size and scaled
//! by `(size / reference)^exponent`; how often the joint is missed while its
//! person is detected; and the detector's confidence, as a histogram for the
//! core and one for the tail, which is how confidence relates to error. Per
//! person and view: how often the detector misses the person and how often it
//! swaps left and right. Per view: how many detections match nobody.
//!
//! A person's size is the diagonal of the box around its projected body
//! joints (shoulders to ankles, the 12 joints every dataset has), so the
//! model reads the same on HRNet's COCO-17 and OpenPose's BODY_25B.
//! [`fit`] turns matched views into a model; [`DetectorModel::detect`]
//! draws one detection, and fitting what it draws gives the model back
//! (tested below).

use crate::pose::Keypoint2d;
use crate::skeleton::{COCO17_NAMES, coco};
use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Bins of the confidence histograms, over `[0, 1]`.
pub const CONFIDENCE_BINS: usize = 10;

/// Upper edges of the error bands confidence is given per, as a share of the
/// person's size; the last band is everything beyond.
pub const ERROR_BANDS: [f64; 3] = [0.05, 0.1, 0.2];

/// A confidence histogram per error band.
pub type ConfidenceByError = [[f64; CONFIDENCE_BINS]; ERROR_BANDS.len() + 1];

/// The band of an error `relative` to the person's size.
pub fn error_band(relative: f64) -> usize {
    ERROR_BANDS.iter().take_while(|&&edge| relative > edge).count()
}

/// The body joints a person's size is measured on (shoulders to ankles).
const BODY: std::ops::RangeInclusive<usize> = coco::LEFT_SHOULDER..=coco::RIGHT_ANKLE;

/// COCO-17's left/right pairs, as a detector confuses them.
pub const LEFT_RIGHT: [(usize, usize); 8] =
    [(1, 2), (3, 4), (5, 6), (7, 8), (9, 10), (11, 12), (13, 14), (15, 16)];

/// One joint's errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointErrors {
    pub joint: String,
    /// Standard deviation per axis of the core, px at the reference size.
    pub core_px: f64,
    /// Share of detections in the tail.
    pub tail_rate: f64,
    /// Scale of the tail's Gamma(2) radius (mean radius 2x this), px at the
    /// reference size.
    pub tail_px: f64,
    /// Probability of no keypoint while the person is detected and the joint
    /// lies in the image.
    pub missed_rate: f64,
    /// Per error band ([`ERROR_BANDS`]), the confidence histogram (each
    /// sums to 1): how confidence relates to error. A band with under 10 of
    /// the joint's keypoints has every joint's histogram.
    pub confidence: ConfidenceByError,
    /// Keypoints this joint was fitted on; 0 where the data has no ground
    /// truth for it and the median of the fitted joints stands in.
    pub fitted_on: usize,
}

/// A detector's error model (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectorModel {
    /// What it was fitted on, and the command that refits it.
    pub source: String,
    /// Person size the pixel figures are given at (the fit's median).
    pub reference_size_px: f64,
    /// Errors grow as `(size / reference)^exponent`.
    pub size_exponent: f64,
    /// COCO-17 order.
    pub joints: Vec<JointErrors>,
    /// Per person and view: left and right swapped.
    pub swap_rate: f64,
    /// Per person and view (hips in the image): not detected.
    pub missed_person_rate: f64,
    /// Per view: expected detections that match no ground-truth person.
    pub false_positives_per_view: f64,
}

/// Why a model file cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error("{0} joints, expected the 17 of COCO-17")]
    JointCount(usize),
    #[error("{what} is {value}, outside {range}")]
    OutOfRange { what: String, value: f64, range: &'static str },
}

impl DetectorModel {
    /// Checks every figure, so that sampling cannot produce NaN or panic.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.joints.len() != 17 {
            return Err(ModelError::JointCount(self.joints.len()));
        }
        let bad = |what: String, value: f64, range| ModelError::OutOfRange { what, value, range };
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(what.into(), v, "(0, inf)")) }
        };
        let rate = |what: String, v: f64| {
            if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(bad(what, v, "[0, 1]")) }
        };
        positive("reference_size_px", self.reference_size_px)?;
        if !(0.0..=3.0).contains(&self.size_exponent) {
            return Err(bad("size_exponent".into(), self.size_exponent, "[0, 3]"));
        }
        rate("swap_rate".into(), self.swap_rate)?;
        rate("missed_person_rate".into(), self.missed_person_rate)?;
        if !(self.false_positives_per_view.is_finite() && self.false_positives_per_view >= 0.0) {
            return Err(bad(
                "false_positives_per_view".into(),
                self.false_positives_per_view,
                "[0, inf)",
            ));
        }
        for j in &self.joints {
            positive(&format!("{} core_px", j.joint), j.core_px)?;
            positive(&format!("{} tail_px", j.joint), j.tail_px)?;
            rate(format!("{} tail_rate", j.joint), j.tail_rate)?;
            rate(format!("{} missed_rate", j.joint), j.missed_rate)?;
            for (band, h) in j.confidence.iter().enumerate() {
                let sum: f64 = h.iter().sum();
                if h.iter().any(|p| !(p.is_finite() && *p >= 0.0)) || (sum - 1.0).abs() > 1e-6 {
                    let what = format!("{} confidence band {band} total", j.joint);
                    return Err(bad(what, sum, "1 (a histogram)"));
                }
            }
        }
        Ok(())
    }

    /// One detection of a person whose joints project to `truth` (`None`
    /// behind the camera), or `None` when the detector misses the person.
    /// A keypoint that lands outside the image (`contains` false) is missing.
    pub fn detect<R: Rng>(
        &self,
        truth: &[Option<Point2<f64>>; 17],
        contains: impl Fn(&Point2<f64>) -> bool,
        rng: &mut R,
    ) -> Option<Vec<Keypoint2d>> {
        let size = person_size(truth)?;
        if rng.random_bool(self.missed_person_rate) {
            return None;
        }
        let grow = (size / self.reference_size_px).powf(self.size_exponent);
        let mut keypoints: Vec<Keypoint2d> = truth
            .iter()
            .zip(&self.joints)
            .map(|(t, e)| {
                let Some(t) = t else { return Keypoint2d::MISSING };
                let tail = rng.random_bool(e.tail_rate);
                let offset = if tail {
                    // Gamma(2, s): the sum of two exponentials.
                    let r = -e.tail_px * grow * (unit_open(rng).ln() + unit_open(rng).ln());
                    let a = rng.random_range(0.0..std::f64::consts::TAU);
                    Vector2::new(r * a.cos(), r * a.sin())
                } else {
                    let (x, y): (f64, f64) =
                        (StandardNormal.sample(rng), StandardNormal.sample(rng));
                    Vector2::new(x, y) * e.core_px * grow
                };
                let p = t + offset;
                if !contains(t) || !contains(&p) || rng.random_bool(e.missed_rate) {
                    return Keypoint2d::MISSING;
                }
                let histogram = &e.confidence[error_band(offset.norm() / size)];
                Keypoint2d::from_raw(p.x, p.y, sample_confidence(histogram, rng))
            })
            .collect();
        if rng.random_bool(self.swap_rate) {
            for (l, r) in LEFT_RIGHT {
                keypoints.swap(l, r);
            }
        }
        Some(keypoints)
    }
}

/// A uniform number in (0, 1], safe to take the log of.
fn unit_open<R: Rng>(rng: &mut R) -> f64 {
    1.0 - rng.random_range(0.0..1.0)
}

fn sample_confidence<R: Rng>(histogram: &[f64; CONFIDENCE_BINS], rng: &mut R) -> f64 {
    let mut u = rng.random_range(0.0..1.0);
    let mut bin = CONFIDENCE_BINS - 1;
    for (b, p) in histogram.iter().enumerate() {
        if u < *p {
            bin = b;
            break;
        }
        u -= p;
    }
    let width = 1.0 / CONFIDENCE_BINS as f64;
    // Never 0: that is the missing keypoint.
    ((bin as f64 + rng.random_range(0.0..1.0)) * width).max(1e-3)
}

fn confidence_bin(c: f64) -> usize {
    ((c.clamp(0.0, 1.0) * CONFIDENCE_BINS as f64) as usize).min(CONFIDENCE_BINS - 1)
}

/// The diagonal of the box around the body joints in `truth`, px; `None`
/// with fewer than 4 of them.
pub fn person_size(truth: &[Option<Point2<f64>>; 17]) -> Option<f64> {
    if truth[BODY].iter().flatten().count() < 4 {
        return None;
    }
    crate::retriangulate::diagonal(truth[BODY].iter().flatten().copied()).filter(|d| *d > 1.0)
}

/// One view of a real set: the ground-truth people projected (COCO-17, `None`
/// where the set has no truth for the joint or it is behind the camera) and
/// the detector's poses (COCO-17).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FitView {
    pub truths: Vec<[Option<Point2<f64>>; 17]>,
    pub detections: Vec<Vec<Keypoint2d>>,
    pub width: f64,
    pub height: f64,
}

impl FitView {
    /// Whether `p` lies in this view's image.
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        p.x >= 0.0 && p.y >= 0.0 && p.x <= self.width - 1.0 && p.y <= self.height - 1.0
    }
}

/// A detection paired with its truth, for the fit and for plots.
#[derive(Debug, Clone, PartialEq)]
pub struct JointError {
    pub joint: usize,
    /// Distance to the truth, px.
    pub error_px: f64,
    pub size_px: f64,
    pub confidence: f64,
}

/// What [`match_views`] found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Matched {
    pub errors: Vec<JointError>,
    /// Per joint: (missed, in the image) over matched persons.
    pub missed: [(usize, usize); 17],
    pub persons: usize,
    pub swapped: usize,
    /// Ground-truth persons with hips in the image, and those with no detection.
    pub visible_persons: usize,
    pub missed_persons: usize,
    pub views: usize,
    pub false_positives: usize,
}

/// Detections further than this from a person (median over joints, in units
/// of its size) are not that person.
const MATCH_GATE: f64 = 0.25;

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Median distance between `truth` and `keypoints` over the joints both
/// have, in px.
fn pose_distance(truth: &[Option<Point2<f64>>; 17], keypoints: &[Keypoint2d]) -> Option<f64> {
    let d = truth
        .iter()
        .zip(keypoints)
        .filter_map(|(t, k)| {
            let t = t.as_ref()?;
            k.is_present().then(|| (Point2::new(k.x, k.y) - t).norm())
        })
        .collect::<Vec<_>>();
    (d.len() >= 4).then(|| median(d)).flatten()
}

fn mirrored(keypoints: &[Keypoint2d]) -> Vec<Keypoint2d> {
    let mut m = keypoints.to_vec();
    for (l, r) in LEFT_RIGHT {
        m.swap(l, r);
    }
    m
}

/// Pairs every view's detections with its people (cheapest first, one to
/// one, within `MATCH_GATE`), undoes left/right swaps, and collects the
/// per-joint errors and the failure counts.
pub fn match_views(views: &[FitView]) -> Matched {
    let mut m = Matched::default();
    for view in views {
        m.views += 1;
        let sizes: Vec<Option<f64>> = view.truths.iter().map(person_size).collect();
        let mut pairs = Vec::new();
        for (t, truth) in view.truths.iter().enumerate() {
            let Some(size) = sizes[t] else { continue };
            for (d, det) in view.detections.iter().enumerate() {
                if let Some(dist) = pose_distance(truth, det) {
                    let swapped = pose_distance(truth, &mirrored(det)).unwrap_or(f64::INFINITY);
                    let cost = dist.min(swapped) / size;
                    if cost <= MATCH_GATE {
                        pairs.push((cost, t, d));
                    }
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut truth_used, mut det_used) =
            (vec![false; view.truths.len()], vec![false; view.detections.len()]);
        for (_, t, d) in pairs {
            if truth_used[t] || det_used[d] {
                continue;
            }
            truth_used[t] = true;
            det_used[d] = true;
            let (truth, size) = (&view.truths[t], sizes[t].unwrap_or(1.0));
            let mut det = view.detections[d].clone();
            let as_is = pose_distance(truth, &det).unwrap_or(f64::INFINITY);
            let swapped = pose_distance(truth, &mirrored(&det)).unwrap_or(f64::INFINITY);
            // A swap only where it clearly explains the errors, not where a
            // person seen from the side has left and right close together.
            if swapped < 0.5 * as_is && as_is > 0.05 * size {
                det = mirrored(&det);
                m.swapped += 1;
            }
            m.persons += 1;
            for (j, (t, k)) in truth.iter().zip(&det).enumerate() {
                let Some(t) = t else { continue };
                if !view.contains(t) {
                    continue;
                }
                m.missed[j].1 += 1;
                if !k.is_present() {
                    m.missed[j].0 += 1;
                    continue;
                }
                m.errors.push(JointError {
                    joint: j,
                    error_px: (Point2::new(k.x, k.y) - t).norm(),
                    size_px: size,
                    confidence: k.confidence,
                });
            }
        }
        for (t, truth) in view.truths.iter().enumerate() {
            let hips = [coco::LEFT_HIP, coco::RIGHT_HIP];
            if sizes[t].is_some()
                && hips.iter().all(|&h| truth[h].is_some_and(|p| view.contains(&p)))
            {
                m.visible_persons += 1;
                if !truth_used[t] {
                    m.missed_persons += 1;
                }
            }
        }
        m.false_positives += det_used.iter().filter(|u| !**u).count();
    }
    m
}

/// The core/tail mixture of one joint's radii (px at the reference size):
/// `(core sigma, tail rate, tail scale, core responsibility per radius)`, by
/// expectation-maximisation of a Rayleigh core and a Gamma(2) tail.
pub fn fit_mixture(radii: &[f64]) -> (f64, f64, f64, Vec<f64>) {
    let n = radii.len() as f64;
    let med = median(radii.to_vec()).unwrap_or(1.0).max(1e-3);
    // Rayleigh median = 1.1774 sigma.
    let (mut sigma, mut rate, mut scale) = (med / 1.1774, 0.1, 3.0 * med);
    let mut w = vec![1.0; radii.len()];
    for _ in 0..200 {
        for (wi, &r) in w.iter_mut().zip(radii) {
            let core = (1.0 - rate) * r / (sigma * sigma) * (-r * r / (2.0 * sigma * sigma)).exp();
            let tail = rate * r / (scale * scale) * (-r / scale).exp();
            *wi = if core + tail > 0.0 { core / (core + tail) } else { 0.0 };
        }
        let wc: f64 = w.iter().sum();
        let wt = n - wc;
        if wc > 0.0 {
            sigma = (w.iter().zip(radii).map(|(w, r)| w * r * r).sum::<f64>() / (2.0 * wc))
                .sqrt()
                .max(1e-3);
        }
        rate = (wt / n).clamp(1e-4, 0.5);
        if wt > 1e-9 {
            // The tail stays wider than the core, so the two cannot trade places.
            scale = (w.iter().zip(radii).map(|(w, r)| (1.0 - w) * r).sum::<f64>() / (2.0 * wt))
                .max(sigma);
        }
    }
    (sigma, rate, scale, w)
}

/// Fits a model to `views` (see the module docs); `source` says what on.
/// `None` when no detection could be matched.
pub fn fit(views: &[FitView], source: &str) -> Option<DetectorModel> {
    let m = match_views(views);
    if m.errors.is_empty() {
        return None;
    }
    let reference = median(m.errors.iter().map(|e| e.size_px).collect())?;
    // Pass 1 with errors proportional to size; then the exponent from how
    // core errors grow with size, and pass 2 with it.
    let mut exponent = 1.0;
    let mut joints = Vec::new();
    let pooled = pooled_confidence(&m);
    for pass in 0..2 {
        joints =
            (0..17).map(|j| fit_joint(&m, j, reference, exponent, &pooled)).collect::<Vec<_>>();
        if pass == 0 {
            exponent = size_exponent(&m, &joints, reference);
        }
    }
    // Joints the data has no truth for take the fitted joints' medians.
    let fitted: Vec<&(JointErrors, Vec<f64>)> =
        joints.iter().filter(|(e, _)| e.fitted_on > 0).collect();
    let stand_in = |f: fn(&JointErrors) -> f64| median(fitted.iter().map(|(e, _)| f(e)).collect());
    let core = stand_in(|e| e.core_px)?;
    let tail_rate = stand_in(|e| e.tail_rate)?;
    let tail = stand_in(|e| e.tail_px)?;
    let missed = stand_in(|e| e.missed_rate)?;
    let joints = joints
        .into_iter()
        .map(|(e, _)| {
            if e.fitted_on > 0 {
                e
            } else {
                JointErrors {
                    core_px: core,
                    tail_rate,
                    tail_px: tail,
                    missed_rate: missed,
                    confidence: pooled,
                    ..e
                }
            }
        })
        .collect();
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Some(DetectorModel {
        source: source.to_string(),
        reference_size_px: reference,
        size_exponent: exponent,
        joints,
        swap_rate: ratio(m.swapped, m.persons),
        missed_person_rate: ratio(m.missed_persons, m.visible_persons),
        false_positives_per_view: ratio(m.false_positives, m.views),
    })
}

/// One joint's errors, and the core responsibility of each of its radii.
/// One joint's errors; `pooled` (every joint's confidence histograms) stands
/// in for a band with too few keypoints of its own.
fn fit_joint(
    m: &Matched,
    j: usize,
    reference: f64,
    exponent: f64,
    pooled: &ConfidenceByError,
) -> (JointErrors, Vec<f64>) {
    let errors: Vec<&JointError> = m.errors.iter().filter(|e| e.joint == j).collect();
    let radii: Vec<f64> =
        errors.iter().map(|e| e.error_px / (e.size_px / reference).powf(exponent)).collect();
    let (missed, seen) = m.missed[j];
    let mut e = JointErrors {
        joint: COCO17_NAMES[j].to_string(),
        core_px: 1.0,
        tail_rate: 0.0,
        tail_px: 1.0,
        missed_rate: if seen == 0 { 0.0 } else { missed as f64 / seen as f64 },
        confidence: [uniform_histogram(); ERROR_BANDS.len() + 1],
        fitted_on: radii.len(),
    };
    // Too few keypoints for a mixture: treat the joint as unfitted.
    if radii.len() < 20 {
        e.fitted_on = 0;
        return (e, Vec::new());
    }
    let (sigma, rate, scale, w) = fit_mixture(&radii);
    e.core_px = sigma;
    e.tail_rate = rate;
    e.tail_px = scale;
    let (own, counts) = confidence_histograms(errors.iter().copied());
    for (band, h) in e.confidence.iter_mut().enumerate() {
        *h = if counts[band] >= 10 { own[band] } else { pooled[band] };
    }
    (e, w)
}

/// Confidence histograms per error band of `errors`, and the count per band.
fn confidence_histograms<'a>(
    errors: impl Iterator<Item = &'a JointError>,
) -> (ConfidenceByError, [usize; ERROR_BANDS.len() + 1]) {
    let mut h = [[0.0; CONFIDENCE_BINS]; ERROR_BANDS.len() + 1];
    let mut counts = [0; ERROR_BANDS.len() + 1];
    for e in errors {
        let band = error_band(e.error_px / e.size_px);
        h[band][confidence_bin(e.confidence)] += 1.0;
        counts[band] += 1;
    }
    (h.map(normalised), counts)
}

/// Every joint's keypoints together.
fn pooled_confidence(m: &Matched) -> ConfidenceByError {
    confidence_histograms(m.errors.iter()).0
}

fn uniform_histogram() -> [f64; CONFIDENCE_BINS] {
    [1.0 / CONFIDENCE_BINS as f64; CONFIDENCE_BINS]
}

fn normalised(h: [f64; CONFIDENCE_BINS]) -> [f64; CONFIDENCE_BINS] {
    let sum: f64 = h.iter().sum();
    if sum > 0.0 { h.map(|p| p / sum) } else { uniform_histogram() }
}

/// The slope of log error over log size among core keypoints (each joint's
/// own mean taken out), clamped to `[0, 2]`.
fn size_exponent(m: &Matched, joints: &[(JointErrors, Vec<f64>)], reference: f64) -> f64 {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for (j, (_, w)) in joints.iter().enumerate() {
        let errors: Vec<&JointError> = m.errors.iter().filter(|e| e.joint == j).collect();
        if w.len() != errors.len() {
            continue;
        }
        let core: Vec<(f64, f64)> = errors
            .iter()
            .zip(w)
            .filter(|(e, w)| **w > 0.5 && e.error_px > 0.0)
            .map(|(e, _)| ((e.size_px / reference).ln(), e.error_px.ln()))
            .collect();
        if core.len() < 10 {
            continue;
        }
        let (mx, my) = (
            core.iter().map(|c| c.0).sum::<f64>() / core.len() as f64,
            core.iter().map(|c| c.1).sum::<f64>() / core.len() as f64,
        );
        xs.extend(core.iter().map(|c| c.0 - mx));
        ys.extend(core.iter().map(|c| c.1 - my));
    }
    let sxx: f64 = xs.iter().map(|x| x * x).sum();
    if sxx < 1e-9 {
        return 1.0;
    }
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| x * y).sum();
    (sxy / sxx).clamp(0.0, 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    fn model() -> DetectorModel {
        // Confidence falls as error grows.
        let mut confidence = [[0.0; CONFIDENCE_BINS]; ERROR_BANDS.len() + 1];
        for (band, h) in confidence.iter_mut().enumerate() {
            h[9 - 2 * band] = 0.6;
            h[8 - 2 * band] = 0.4;
        }
        DetectorModel {
            source: "test".into(),
            reference_size_px: 200.0,
            size_exponent: 0.7,
            joints: (0..17)
                .map(|j| JointErrors {
                    joint: COCO17_NAMES[j].into(),
                    core_px: 2.0 + 0.1 * j as f64,
                    tail_rate: if j == coco::LEFT_WRIST { 0.15 } else { 0.06 },
                    tail_px: 15.0,
                    missed_rate: 0.03,
                    confidence,
                    fitted_on: 1,
                })
                .collect(),
            swap_rate: 0.04,
            missed_person_rate: 0.05,
            false_positives_per_view: 0.0,
        }
    }

    /// A standing figure, seen facing the camera, of body height `h` px at `x`.
    fn figure(x: f64, h: f64) -> [Option<Point2<f64>>; 17] {
        // Unit figure: (x, y) per COCO joint, y down, height 1.
        const UNIT: [(f64, f64); 17] = [
            (0.0, 0.05),
            (0.03, 0.03),
            (-0.03, 0.03),
            (0.07, 0.05),
            (-0.07, 0.05),
            (0.2, 0.18),
            (-0.2, 0.18),
            (0.3, 0.38),
            (-0.3, 0.38),
            (0.32, 0.55),
            (-0.32, 0.55),
            (0.12, 0.52),
            (-0.12, 0.52),
            (0.13, 0.75),
            (-0.13, 0.75),
            (0.14, 0.97),
            (-0.14, 0.97),
        ];
        UNIT.map(|(u, v)| Some(Point2::new(x + u * h, 20.0 + v * h)))
    }

    fn sampled_views(model: &DetectorModel, n: usize, rng: &mut StdRng) -> Vec<FitView> {
        (0..n)
            .map(|i| {
                // Two people far apart, of sizes that vary as in a real scene.
                let truths = vec![
                    figure(300.0, 120.0 + (i % 7) as f64 * 40.0),
                    figure(1200.0, 350.0 - (i % 5) as f64 * 30.0),
                ];
                let (w, h) = (1600.0, 500.0);
                let inside =
                    |p: &Point2<f64>| p.x >= 0.0 && p.y >= 0.0 && p.x <= w - 1.0 && p.y <= h - 1.0;
                let detections =
                    truths.iter().filter_map(|t| model.detect(t, inside, rng)).collect();
                FitView { truths, detections, width: w, height: h }
            })
            .collect()
    }

    #[test]
    fn fitting_what_the_model_samples_gives_the_model_back() {
        let truth = model();
        truth.validate().unwrap();
        let mut rng = StdRng::seed_from_u64(7);
        let views = sampled_views(&truth, 6000, &mut rng);
        let fitted = fit(&views, "sampled").expect("matches");
        fitted.validate().unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        // The reference size differs (the fit's median), so compare the
        // errors at the true model's reference.
        let at_ref =
            |m: &DetectorModel, v: f64| v * (200.0 / m.reference_size_px).powf(m.size_exponent);
        assert!((fitted.size_exponent - 0.7).abs() < 0.1, "exponent {}", fitted.size_exponent);
        for (j, (f, t)) in fitted.joints.iter().zip(&truth.joints).enumerate() {
            assert!(
                rel(at_ref(&fitted, f.core_px), t.core_px) < 0.1,
                "{j} core {} vs {}",
                at_ref(&fitted, f.core_px),
                t.core_px
            );
            assert!(
                (f.tail_rate - t.tail_rate).abs() < 0.03,
                "{j} tail rate {} vs {}",
                f.tail_rate,
                t.tail_rate
            );
            assert!(
                rel(at_ref(&fitted, f.tail_px), t.tail_px) < 0.25,
                "{j} tail {} vs {}",
                at_ref(&fitted, f.tail_px),
                t.tail_px
            );
            assert!((f.missed_rate - t.missed_rate).abs() < 0.01, "{j} missed {}", f.missed_rate);
            let mean = |h: &[f64; CONFIDENCE_BINS]| {
                h.iter().enumerate().map(|(b, p)| (b as f64 + 0.5) / 10.0 * p).sum::<f64>()
            };
            for band in 0..ERROR_BANDS.len() {
                let (a, b) = (mean(&f.confidence[band]), mean(&t.confidence[band]));
                assert!((a - b).abs() < 0.03, "{j} band {band}: confidence {a} vs {b}");
            }
        }
        assert!((fitted.swap_rate - 0.04).abs() < 0.01, "swaps {}", fitted.swap_rate);
        assert!((fitted.missed_person_rate - 0.05).abs() < 0.01, "{}", fitted.missed_person_rate);
        assert_eq!(fitted.false_positives_per_view, 0.0);
    }

    #[test]
    fn a_joint_without_truth_takes_the_fitted_medians() {
        let mut rng = StdRng::seed_from_u64(3);
        let mut views = sampled_views(&model(), 500, &mut rng);
        for v in &mut views {
            for t in &mut v.truths {
                t[coco::NOSE] = None;
            }
        }
        let fitted = fit(&views, "no nose").unwrap();
        let nose = &fitted.joints[coco::NOSE];
        assert_eq!(nose.fitted_on, 0);
        let mut cores: Vec<f64> = fitted.joints[1..].iter().map(|j| j.core_px).collect();
        cores.sort_by(f64::total_cmp);
        assert_eq!(nose.core_px, cores[cores.len() / 2]);
        fitted.validate().unwrap();
    }

    #[test]
    fn unmatched_detections_are_false_positives_and_people_without_one_are_missed() {
        let truths = vec![figure(300.0, 200.0), figure(1000.0, 200.0)];
        let far = figure(600.0, 200.0)
            .map(|p| Keypoint2d::from_raw(p.unwrap().x, p.unwrap().y, 0.9))
            .to_vec();
        let near = truths[0].map(|p| Keypoint2d::from_raw(p.unwrap().x + 1.0, p.unwrap().y, 0.9));
        let view =
            FitView { truths, detections: vec![far, near.to_vec()], width: 1600.0, height: 500.0 };
        let m = match_views(&[view]);
        assert_eq!(
            (m.persons, m.false_positives, m.visible_persons, m.missed_persons),
            (1, 1, 2, 1)
        );
        assert!(m.errors.iter().all(|e| (e.error_px - 1.0).abs() < 1e-9));
    }

    #[test]
    fn a_bad_model_is_refused_by_name() {
        let mut m = model();
        m.joints[9].tail_rate = 1.5;
        let err = m.validate().unwrap_err();
        assert!(err.to_string().contains("left_wrist tail_rate"), "{err}");
        m.joints.pop();
        assert_eq!(m.validate(), Err(ModelError::JointCount(16)));
    }
}
