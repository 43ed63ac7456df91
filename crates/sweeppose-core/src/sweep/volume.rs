//! Score volume computation (see the parent module for the method).
//!
//! A point of the target ray at depth `d` is `C_t + d r_j` in the world, with
//! `r_j` the joint's ray scaled to unit camera depth; in reference camera `v`
//! that is `a_v + d b_vj` with `a_v = R_v (C_t - C_v)` and `b_vj = R_v r_j`.
//! Both are computed once per target pose and view.
//!
//! The work is laid out for vectors: per reference view, every joint is
//! projected at every plane into `[J, D]` rows (planes contiguous), then
//! every reference pose is matched at all planes at once, then the matched
//! joints are scored. Each loop runs over the planes of one row, so the
//! compiler vectorises it; [`Simd`] picks how wide.
//!
//! Deviations from the release, each harmless on its inputs and needed on
//! real ones: target joints that are missing get a zero row and take no part
//! in matching (the release's HRNet inputs have no missing joints); points
//! behind a reference camera get no weight (the release projects them
//! mirrored); a reference pose with no usable joint is never matched.

use super::simd::{self, Simd};
use crate::camera::{Camera, Distortion, Undistortion};
use crate::config::{Matching, ScoreFunction, SigmaUnit};
use crate::pose::Pose2d;
use nalgebra::{Point2, Vector3};

/// The release's gate on the matching distance: its padding slots have
/// distance 1e5 px², so a view whose real poses are all farther (RMS ≈ 316 px)
/// contributes nothing at that plane.
pub const MATCH_GATE_PX2: f64 = 1e5;

/// Keeps empty weight sums from dividing by zero, as the release does.
const EPS: f64 = 1e-8;

/// One reference view: its camera and its 2D poses (COCO-17).
#[derive(Debug, Clone, Copy)]
pub struct ReferenceView<'a> {
    pub camera: &'a Camera,
    pub poses: &'a [Pose2d],
}

/// How agreement is scored at one level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepParams {
    /// In `sigma_unit`s (pixels by default).
    pub sigma: f64,
    pub sigma_unit: SigmaUnit,
    pub score_function: ScoreFunction,
    pub matching: Matching,
    pub undistortion: Undistortion,
    /// How wide the loops run; a level this CPU lacks runs portable.
    pub simd: Simd,
}

/// No reference pose matched at this plane.
const UNMATCHED: u32 = u32::MAX;

/// Planes matched together, against one bound per pose
/// ([`Sweeper::match_planes`]): small enough that the target's projections
/// over a block stay near one spot, large enough to keep the loops long.
const BLOCK: usize = 16;

/// An axis-aligned box of image points, and the weight of the points in it
/// (the matching's: confidences, or one per joint).
#[derive(Debug, Clone, Copy)]
struct PoseBox {
    min: [f64; 2],
    max: [f64; 2],
    weight: f64,
}

impl PoseBox {
    const EMPTY: PoseBox =
        PoseBox { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2], weight: 0.0 };

    fn add(&mut self, x: f64, y: f64, weight: f64) {
        self.min = [self.min[0].min(x), self.min[1].min(y)];
        self.max = [self.max[0].max(x), self.max[1].max(y)];
        self.weight += weight;
    }

    /// The squared distance between the nearest points of two boxes (0
    /// where they overlap).
    fn gap2(&self, other: &PoseBox) -> f64 {
        let gap = |a: usize| (self.min[a] - other.max[a]).max(other.min[a] - self.max[a]).max(0.0);
        let (x, y) = (gap(0), gap(1));
        x * x + y * y
    }
}

/// Reusable buffers: one per thread, no allocation per plane or pose.
/// `[J, D]` buffers are joint-major rows of planes.
#[derive(Debug, Default)]
pub struct Sweeper {
    rays: Vec<Vector3<f64>>,
    present: Vec<bool>,
    /// The rays in the current reference camera's frame.
    b: Vec<Vector3<f64>>,
    /// `[J, D]`: projected pixel, 1.0 where in front and inside the image
    /// (else 0.0), millimetres per pixel at the point's depth.
    px: Vec<f64>,
    py: Vec<f64>,
    visible: Vec<f64>,
    mm_per_px: Vec<f64>,
    /// `[J, D]`: weighted score and weight, summed over reference views.
    numerator: Vec<f64>,
    denominator: Vec<f64>,
    /// `[D]`: one reference pose's matching cost, the best so far and its index.
    cost: Vec<f64>,
    best_cost: Vec<f64>,
    best: Vec<u32>,
    /// Per reference pose: its box over the joints the target has; the
    /// poses of one block by their gap to the target's box.
    boxes: Vec<PoseBox>,
    order: Vec<(f64, u32)>,
    /// `[D]`: the matched pose's keypoint of one joint (confidence 0: none).
    mx: Vec<f64>,
    my: Vec<f64>,
    mc: Vec<f64>,
}

impl Sweeper {
    pub fn new() -> Self {
        Sweeper::default()
    }

    /// Writes the score volume of `target_pose` (seen by `target`) at the
    /// given plane depths into `out` (`[J, depths.len()]`, row-major).
    ///
    /// # Panics
    /// If `out.len() != J * depths.len()` (a programming error).
    pub fn score_volume(
        &mut self,
        target: &Camera,
        target_pose: &Pose2d,
        references: &[ReferenceView<'_>],
        depths_mm: &[f64],
        params: &SweepParams,
        out: &mut [f32],
    ) {
        let joints = target_pose.keypoints.len();
        let planes = depths_mm.len();
        assert_eq!(out.len(), joints * planes, "score volume buffer has the wrong size");
        self.rays.clear();
        self.present.clear();
        for k in &target_pose.keypoints {
            let n = target.normalised_from_pixel(&Point2::new(k.x, k.y), params.undistortion);
            self.rays.push(target.rotation.transpose() * Vector3::new(n.x, n.y, 1.0));
            self.present.push(k.is_present());
        }
        let cells = joints * planes;
        for buf in [&mut self.px, &mut self.py, &mut self.visible, &mut self.mm_per_px] {
            buf.resize(cells, 0.0);
        }
        for buf in [&mut self.numerator, &mut self.denominator] {
            buf.clear();
            buf.resize(cells, 0.0);
        }
        for buf in [&mut self.cost, &mut self.best_cost, &mut self.mx, &mut self.my, &mut self.mc] {
            buf.resize(planes, 0.0);
        }
        self.best.resize(planes, UNMATCHED);

        for view in references {
            if view.poses.is_empty() {
                continue;
            }
            let cam = view.camera;
            let a = cam.rotation * (target.center - cam.center);
            self.b.clear();
            self.b.extend(self.rays.iter().map(|r| cam.rotation * r));
            self.sweep_view(cam, a, view.poses, depths_mm, params);
        }
        for ((o, n), d) in out.iter_mut().zip(&self.numerator).zip(&self.denominator) {
            *o = (n / (d + EPS)) as f32;
        }
    }

    /// Runs [`Sweeper::view`] compiled for `params.simd`.
    fn sweep_view(
        &mut self,
        cam: &Camera,
        a: Vector3<f64>,
        poses: &[Pose2d],
        depths: &[f64],
        params: &SweepParams,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            /// `Sweeper::view` compiled with these target features.
            macro_rules! compiled_with {
                ($name:ident, $features:literal) => {
                    #[target_feature(enable = $features)]
                    fn $name(
                        s: &mut Sweeper,
                        cam: &Camera,
                        a: Vector3<f64>,
                        poses: &[Pose2d],
                        depths: &[f64],
                        params: &SweepParams,
                    ) {
                        s.view(cam, a, poses, depths, params);
                    }
                };
            }
            compiled_with!(avx512, "avx512f,avx512dq,avx512vl,avx2,fma");
            compiled_with!(avx2, "avx2,fma");
            if params.simd != Simd::Portable && params.simd.is_available() {
                // SAFETY: the CPU has the level's features (checked just above).
                match params.simd {
                    Simd::Avx512 => unsafe { avx512(self, cam, a, poses, depths, params) },
                    _ => unsafe { avx2(self, cam, a, poses, depths, params) },
                }
                return;
            }
        }
        self.view(cam, a, poses, depths, params);
    }

    /// Adds one reference view to the volume: project, match, score.
    #[inline(always)]
    fn view(
        &mut self,
        cam: &Camera,
        a: Vector3<f64>,
        poses: &[Pose2d],
        depths: &[f64],
        params: &SweepParams,
    ) {
        self.project(cam, a, depths);
        self.match_planes(poses, depths.len(), params.matching);
        let s = params.sigma;
        let (mm, planes) = (params.sigma_unit == SigmaUnit::Millimetres, depths.len());
        match params.score_function {
            ScoreFunction::ReleaseGaussian => {
                let k = -1.0 / (s * s);
                self.score(poses, planes, mm, |d2| simd::exp(d2 * k));
            }
            ScoreFunction::PaperGaussian => {
                let k = -1.0 / (2.0 * s * s);
                self.score(poses, planes, mm, |d2| simd::exp(d2 * k));
            }
            ScoreFunction::Laplacian => {
                let k = -1.0 / s;
                self.score(poses, planes, mm, |d2| simd::exp(d2.sqrt() * k));
            }
        }
    }

    /// Fills `px`, `py`, `visible` and `mm_per_px` for every joint and plane.
    #[inline(always)]
    fn project(&mut self, cam: &Camera, a: Vector3<f64>, depths: &[f64]) {
        let planes = depths.len();
        let (w1, h1) = (f64::from(cam.width) - 1.0, f64::from(cam.height) - 1.0);
        let focal = (cam.fx + cam.fy) / 2.0;
        let rows = self
            .px
            .chunks_exact_mut(planes)
            .zip(self.py.chunks_exact_mut(planes))
            .zip(self.visible.chunks_exact_mut(planes))
            .zip(self.mm_per_px.chunks_exact_mut(planes))
            .zip(&self.b);
        for ((((px, py), visible), mm_per_px), b) in rows {
            let cells = px.iter_mut().zip(py).zip(visible).zip(mm_per_px).zip(depths);
            if let Distortion::BrownConrady { k1, k2, k3, p1, p2 } = cam.distortion {
                // Camera::project_from_camera, inlined so that it vectorises.
                for ((((u, v), vis), mm), &d) in cells {
                    let (x, y, z) = (a.x + b.x * d, a.y + b.y * d, a.z + b.z * d);
                    let zz = if z.abs() < 1e-9 { 1e-9_f64.copysign(z) } else { z };
                    let (nx, ny) = (x / zz, y / zz);
                    let r2 = nx * nx + ny * ny;
                    let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                    let dx = nx * radial + 2.0 * p1 * nx * ny + p2 * (r2 + 2.0 * nx * nx);
                    let dy = ny * radial + 2.0 * p2 * nx * ny + p1 * (r2 + 2.0 * ny * ny);
                    *u = cam.fx * dx + cam.skew * dy + cam.cx;
                    *v = cam.fy * dy + cam.cy;
                    let inside = z > 0.0 && *u >= 0.0 && *v >= 0.0 && *u <= w1 && *v <= h1;
                    *vis = if inside { 1.0 } else { 0.0 };
                    *mm = z / focal;
                }
            } else {
                for ((((u, v), vis), mm), &d) in cells {
                    let p = cam.project_from_camera(&(a + b * d));
                    (*u, *v) = (p.pixel.x, p.pixel.y);
                    *vis = if p.in_front && cam.contains(&p.pixel) { 1.0 } else { 0.0 };
                    *mm = p.depth / focal;
                }
            }
        }
    }

    /// Sets `best[i]` to the reference pose nearest to the projected target
    /// joints at plane `i`, or [`UNMATCHED`] when none is within
    /// [`MATCH_GATE_PX2`]: the first such pose in the view's order where
    /// two are equally near.
    ///
    /// Planes go in blocks of [`BLOCK`]. In a block, a pose's cost is at
    /// least what the gap between its bounding box and that of the projected
    /// target joints allows ([`Sweeper::lower_bound`]), so poses are tried
    /// nearest box first and one whose bound exceeds the block's best cost at
    /// every plane, or the gate, is passed over: in a crowd most of a view's
    /// poses are far from the target's rays at any one depth, and the work
    /// grows with the poses near them, not with all of them. The result is
    /// the exhaustive search's, bit for bit (the tests hold it to the plain
    /// sweep).
    #[inline(always)]
    fn match_planes(&mut self, poses: &[Pose2d], planes: usize, matching: Matching) {
        self.best_cost.fill(f64::INFINITY);
        self.best.fill(UNMATCHED);
        // Each pose's box and weight over the joints both sides have.
        self.boxes.clear();
        for pose in poses {
            let mut b = PoseBox::EMPTY;
            for (k, &present) in pose.keypoints.iter().zip(&self.present) {
                if k.is_present() && present {
                    b.add(
                        k.x,
                        k.y,
                        match matching {
                            Matching::ReleaseWeightedSquared => k.confidence,
                            Matching::PaperSumDistance => 1.0,
                        },
                    );
                }
            }
            self.boxes.push(b);
        }
        let mut start = 0;
        while start < planes {
            let end = (start + BLOCK).min(planes);
            let target = self.projected_box(planes, start..end);
            self.order.clear();
            self.order.extend(
                self.boxes
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| b.weight > 0.0)
                    .map(|(r, b)| (b.gap2(&target), r as u32)),
            );
            // NaN gaps (never from finite input) sort last and are tried.
            self.order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for i in 0..self.order.len() {
                let (gap2, r) = self.order[i];
                let weight = self.boxes[r as usize].weight;
                let (cost_bound, d2_bound) = Sweeper::lower_bound(gap2, weight, matching);
                let worst = self.best_cost[start..end].iter().fold(0.0f64, |m, &c| m.max(c));
                // Margins for rounding: a pose is passed over only when its
                // bound clears the mark by more than arithmetic could err.
                if d2_bound > MATCH_GATE_PX2 * (1.0 + 1e-9) || cost_bound > worst * (1.0 + 1e-9) {
                    continue;
                }
                self.match_block(&poses[r as usize], r, weight, start..end, planes, matching);
            }
            start = end;
        }
    }

    /// The box of the present target joints' projections at planes `range`.
    #[inline(always)]
    fn projected_box(&self, planes: usize, range: std::ops::Range<usize>) -> PoseBox {
        let mut b = PoseBox::EMPTY;
        let rows = self.px.chunks_exact(planes).zip(self.py.chunks_exact(planes));
        for ((px, py), &present) in rows.zip(&self.present) {
            if !present {
                continue;
            }
            for (&x, &y) in px[range.clone()].iter().zip(&py[range.clone()]) {
                b.add(x, y, 1.0);
            }
        }
        b
    }

    /// The least matching cost and mean squared distance a pose of this
    /// weight can have when every joint is at least `gap2.sqrt()` away.
    fn lower_bound(gap2: f64, weight: f64, matching: Matching) -> (f64, f64) {
        match matching {
            // sum c d² >= W g², cost = sum / (W + EPS).
            Matching::ReleaseWeightedSquared => {
                let c = gap2 * weight / (weight + EPS);
                (c, c)
            }
            // sum d >= n g; the gate reads (sum / n)² >= g².
            Matching::PaperSumDistance => (gap2.sqrt() * weight, gap2),
        }
    }

    /// Matches pose `r` at the planes of `range`: its cost there, and the
    /// best so far replaced where it is lower (or equal and `r` comes first).
    #[inline(always)]
    fn match_block(
        &mut self,
        pose: &Pose2d,
        r: u32,
        weight: f64,
        range: std::ops::Range<usize>,
        planes: usize,
        matching: Matching,
    ) {
        let cost = &mut self.cost[range.clone()];
        cost.fill(0.0);
        let rows = self.px.chunks_exact(planes).zip(self.py.chunks_exact(planes));
        for ((k, &present), (px, py)) in pose.keypoints.iter().zip(&self.present).zip(rows) {
            if !(k.is_present() && present) {
                continue;
            }
            let cells = cost.iter_mut().zip(&px[range.clone()]).zip(&py[range.clone()]);
            match matching {
                Matching::ReleaseWeightedSquared => {
                    for ((c, x), y) in cells {
                        *c += k.confidence * ((x - k.x) * (x - k.x) + (y - k.y) * (y - k.y));
                    }
                }
                Matching::PaperSumDistance => {
                    for ((c, x), y) in cells {
                        *c += ((x - k.x) * (x - k.x) + (y - k.y) * (y - k.y)).sqrt();
                    }
                }
            }
        }
        let cells = cost.iter().zip(&mut self.best_cost[range.clone()]).zip(&mut self.best[range]);
        // Both costs gate on the same mean squared distance.
        for ((&sum, best_cost), best) in cells {
            let (cost, mean_d2) = match matching {
                Matching::ReleaseWeightedSquared => {
                    let c = sum / (weight + EPS);
                    (c, c)
                }
                Matching::PaperSumDistance => (sum, (sum / weight) * (sum / weight)),
            };
            let nearer = cost < *best_cost || (cost == *best_cost && r < *best);
            let better = mean_d2 <= MATCH_GATE_PX2 && nearer;
            *best_cost = if better { cost } else { *best_cost };
            *best = if better { r } else { *best };
        }
    }

    /// Adds each present target joint's score against its matched keypoint,
    /// weighted by that keypoint's confidence, where the joint is visible.
    #[inline(always)]
    fn score(&mut self, poses: &[Pose2d], planes: usize, mm: bool, score: impl Fn(f64) -> f64) {
        let rows = self
            .px
            .chunks_exact(planes)
            .zip(self.py.chunks_exact(planes))
            .zip(self.visible.chunks_exact(planes))
            .zip(self.mm_per_px.chunks_exact(planes))
            .zip(self.numerator.chunks_exact_mut(planes))
            .zip(self.denominator.chunks_exact_mut(planes));
        for (j, (((((px, py), visible), mm_per_px), num), den)) in rows.enumerate() {
            if !self.present[j] {
                continue;
            }
            let gathered = self.mx.iter_mut().zip(&mut self.my).zip(&mut self.mc).zip(&self.best);
            for (((mx, my), mc), &r) in gathered {
                let k = poses.get(r as usize).and_then(|p| p.keypoints.get(j));
                (*mx, *my, *mc) = match k {
                    Some(k) if k.is_present() => (k.x, k.y, k.confidence),
                    _ => (0.0, 0.0, 0.0),
                };
            }
            let cells = px.iter().zip(py).zip(visible).zip(mm_per_px).zip(num).zip(den);
            let matched = self.mx.iter().zip(&self.my).zip(&self.mc);
            for ((((((x, y), vis), mmpp), num), den), ((mx, my), mc)) in cells.zip(matched) {
                let mut d2 = (x - mx) * (x - mx) + (y - my) * (y - my);
                if mm {
                    d2 *= mmpp * mmpp;
                }
                let w = mc * vis;
                // A select, not a product: a weightless cell adds nothing,
                // even where its distance overflowed.
                *num += if w > 0.0 { w * score(d2) } else { 0.0 };
                *den += w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::Keypoint2d;
    use crate::sweep::Planes;
    use crate::synth::{ObserveParams, observe};
    use crate::test_support::{shelf_people, shelf_rig};
    use rand::{Rng, SeedableRng};

    /// The sweep written plainly, one plane at a time (the loops of the
    /// first version): the oracle for the vectorised one.
    fn reference(
        target: &Camera,
        target_pose: &Pose2d,
        references: &[ReferenceView<'_>],
        depths: &[f64],
        params: &SweepParams,
    ) -> Vec<f32> {
        let s = params.sigma;
        let score = |d2: f64| match params.score_function {
            ScoreFunction::ReleaseGaussian => (-d2 / (s * s)).exp(),
            ScoreFunction::PaperGaussian => (-d2 / (2.0 * s * s)).exp(),
            ScoreFunction::Laplacian => (-d2.sqrt() / s).exp(),
        };
        let joints = target_pose.keypoints.len();
        let mut out = vec![0.0f32; joints * depths.len()];
        let present: Vec<bool> = target_pose.keypoints.iter().map(Keypoint2d::is_present).collect();
        let rays: Vec<Vector3<f64>> = target_pose
            .keypoints
            .iter()
            .map(|k| {
                let n = target.normalised_from_pixel(&Point2::new(k.x, k.y), params.undistortion);
                target.rotation.transpose() * Vector3::new(n.x, n.y, 1.0)
            })
            .collect();
        for (i, &depth) in depths.iter().enumerate() {
            let (mut num, mut den) = (vec![0.0; joints], vec![0.0; joints]);
            for view in references {
                let cam = view.camera;
                let a = cam.rotation * (target.center - cam.center);
                let projected: Vec<_> = rays
                    .iter()
                    .map(|r| cam.project_from_camera(&(a + cam.rotation * r * depth)))
                    .collect();
                let mut best = None;
                let mut best_cost = f64::INFINITY;
                for (r, pose) in view.poses.iter().enumerate() {
                    let (mut sum, mut weight) = (0.0, 0.0);
                    for (j, k) in pose.keypoints.iter().enumerate() {
                        if !(k.is_present() && present[j]) {
                            continue;
                        }
                        let q = projected[j].pixel;
                        let d2 = (q.x - k.x).powi(2) + (q.y - k.y).powi(2);
                        match params.matching {
                            Matching::ReleaseWeightedSquared => {
                                sum += k.confidence * d2;
                                weight += k.confidence;
                            }
                            Matching::PaperSumDistance => {
                                sum += d2.sqrt();
                                weight += 1.0;
                            }
                        }
                    }
                    if weight == 0.0 {
                        continue;
                    }
                    let (cost, mean_d2) = match params.matching {
                        Matching::ReleaseWeightedSquared => {
                            (sum / (weight + EPS), sum / (weight + EPS))
                        }
                        Matching::PaperSumDistance => (sum, (sum / weight).powi(2)),
                    };
                    if mean_d2 <= MATCH_GATE_PX2 && cost < best_cost {
                        best_cost = cost;
                        best = Some(r);
                    }
                }
                let Some(best) = best else { continue };
                for j in 0..joints {
                    let (q, m) = (&projected[j], &view.poses[best].keypoints[j]);
                    if !(present[j] && q.in_front && cam.contains(&q.pixel) && m.is_present()) {
                        continue;
                    }
                    let mut d2 = (q.pixel.x - m.x).powi(2) + (q.pixel.y - m.y).powi(2);
                    if params.sigma_unit == SigmaUnit::Millimetres {
                        let mm_per_px = q.depth / ((cam.fx + cam.fy) / 2.0);
                        d2 *= mm_per_px * mm_per_px;
                    }
                    num[j] += m.confidence * score(d2);
                    den[j] += m.confidence;
                }
            }
            for j in 0..joints {
                out[j * depths.len() + i] = (num[j] / (den[j] + EPS)) as f32;
            }
        }
        out
    }

    /// A Shelf frame with lens distortion, missing joints, uneven
    /// confidences, a pose far outside every image, an empty view and a
    /// crowd.
    fn hard_scene(distortion: Distortion) -> (crate::rig::Rig, crate::pose::Frame) {
        let mut rig = shelf_rig();
        for cam in &mut rig.cameras {
            cam.distortion = distortion;
        }
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let (mut frame, _) =
            observe(&rig, &shelf_people(), &ObserveParams { noise_px: 2.0 }, 0, &mut rng);
        for pose in frame.views.iter_mut().flatten() {
            for k in &mut pose.keypoints {
                k.confidence =
                    if rng.random_bool(0.15) { 0.0 } else { rng.random_range(0.05..1.0) };
            }
        }
        let mut far = frame.views[1][0].clone();
        for k in &mut far.keypoints {
            (k.x, k.y) = (k.x + 1e7, k.y - 3e6);
        }
        frame.views[1].push(far);
        frame.views[3].clear();
        // A crowd in the reference views: people shifted up to a few hundred
        // pixels, and one exact copy (two poses equally near: the first wins).
        for v in [1, 4] {
            let people = frame.views[v].clone();
            for (i, pose) in people.iter().cycle().take(40).enumerate() {
                let mut other = pose.clone();
                let (dx, dy) = if i == 0 {
                    (0.0, 0.0)
                } else {
                    (rng.random_range(-400.0..400.0), rng.random_range(-300.0..300.0))
                };
                for k in &mut other.keypoints {
                    (k.x, k.y) = (k.x + dx, k.y + dy);
                }
                frame.views[v].push(other);
            }
        }
        (rig, frame)
    }

    #[test]
    fn every_level_matches_the_plain_sweep() {
        for simd in Simd::ALL.into_iter().filter(|s| !s.is_available()) {
            eprintln!("skipped: {simd:?} (this CPU lacks its features)");
        }
        let distortions = [
            Distortion::NONE,
            Distortion::BrownConrady { k1: -0.21, k2: 0.05, k3: -0.004, p1: 0.001, p2: -0.0007 },
            Distortion::Fisheye { k1: 0.02, k2: -0.01, k3: 0.003, k4: -0.0005 },
        ];
        let mut depths = Vec::new();
        Planes::new(500.0, 9000.0, 37).fill(&mut depths);
        let mut sweeper = Sweeper::new();
        let mut checked = 0;
        for distortion in distortions {
            let (rig, frame) = hard_scene(distortion);
            for (unit, sigma) in [(SigmaUnit::Pixels, 10.0), (SigmaUnit::Millimetres, 40.0)] {
                for score_function in [
                    ScoreFunction::ReleaseGaussian,
                    ScoreFunction::PaperGaussian,
                    ScoreFunction::Laplacian,
                ] {
                    for matching in [Matching::ReleaseWeightedSquared, Matching::PaperSumDistance] {
                        for target in [0, 2] {
                            let refs: Vec<ReferenceView<'_>> = (0..rig.len())
                                .filter(|&v| v != target)
                                .map(|v| ReferenceView {
                                    camera: &rig.cameras[v],
                                    poses: &frame.views[v],
                                })
                                .collect();
                            for pose in &frame.views[target] {
                                let mut params = SweepParams {
                                    sigma,
                                    sigma_unit: unit,
                                    score_function,
                                    matching,
                                    undistortion: Undistortion::Exact,
                                    simd: Simd::Portable,
                                };
                                let cam = &rig.cameras[target];
                                let want = reference(cam, pose, &refs, &depths, &params);
                                let mut portable = vec![0.0; want.len()];
                                sweeper.score_volume(
                                    cam,
                                    pose,
                                    &refs,
                                    &depths,
                                    &params,
                                    &mut portable,
                                );
                                for (a, b) in portable.iter().zip(&want) {
                                    assert!((a - b).abs() <= 1e-6, "{a} vs {b}: {params:?}");
                                }
                                assert!(want.iter().any(|&s| s > 0.1), "the scene has agreement");
                                for simd in Simd::ALL.into_iter().filter(|s| s.is_available()) {
                                    params.simd = simd;
                                    let mut got = vec![0.0; want.len()];
                                    sweeper
                                        .score_volume(cam, pose, &refs, &depths, &params, &mut got);
                                    assert_eq!(got, portable, "{simd:?} differs from portable");
                                }
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
        assert!(checked >= 3 * 2 * 3 * 2 * 6, "{checked} volumes checked");
    }
}
