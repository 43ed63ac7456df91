//! Calibrating a rig from the people in it: every camera's pose (and, later,
//! its time offset) from multi-person 2D detections, with no board.
//!
//! The intrinsics (K, distortion) come from a starting calibration; what is
//! solved is each camera's rotation and centre. The data flows one way:
//!
//! detections -> [`observations`] (undistorted rays per camera, frame, pose)
//! -> [`essential`] and [`pairs`] (relative pose of camera pairs, by RANSAC
//! over person pairs, so that several people need no identities)
//! -> [`place`] (all cameras in one frame, incrementally)
//! -> [`adjust`] (bundle adjustment with a robust loss; people re-associated
//! with the rig found, then adjusted again)
//! -> [`world`] (metric scale from human proportions, z up from the floor)
//! -> [`report`] (per camera residuals and warnings; too large is an error);
//! [`sync`] finds cameras' frame offsets with a rig held, and `calibrate`
//! solves again on the frames shifted by them.
//!
//! [`align`] compares a rig found with a reference one (similarity alignment,
//! rotation and centre errors), for the acceptance figures and `--reference`.

pub mod adjust;
pub mod align;
pub mod bundle;
pub mod error;
pub mod essential;
pub mod geometry;
pub mod observations;
pub mod pairs;
pub mod place;
pub mod report;
pub mod sync;
pub mod world;

pub use error::CalibError;

use nalgebra::Point3;
use sweeppose_core::camera::Camera;
use sweeppose_core::pose::{Frame, shift_views};
use sweeppose_core::rig::Rig;

use crate::adjust::AdjustOptions;
use crate::essential::RelativePose;
use crate::observations::Observations;
use crate::pairs::PairOptions;
use crate::place::{MIN_PAIR_INLIERS, assign_camera, retriangulate};
use crate::report::{PairReport, Report};
use crate::world::ScaleSource;

/// One person's COCO-17 joints triangulated in some frame (`None`: not seen).
pub type Joints3 = [Option<Point3<f64>>; 17];

/// Everything `calibrate` can be told; `Default` is the command's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateOptions {
    /// Joints below this detector confidence are not used.
    pub min_confidence: f64,
    /// Where the metric scale comes from.
    pub scale: ScaleSource,
    /// RANSAC hypotheses per camera pair.
    pub hypotheses: usize,
    /// Frames that score each hypothesis, at most.
    pub scored_frames: usize,
    /// Inlier threshold as a fraction of each camera's image diagonal: noise
    /// of a detector grows with the people's size in pixels, which grows
    /// with the image.
    pub inlier_fraction: f64,
    /// A camera whose median reprojection error passes this fraction of its
    /// image diagonal fails the calibration.
    pub max_median_fraction: f64,
    /// A camera the rig explains fewer of its poses than this share of
    /// (poses of a person triangulated with other cameras) fails the calibration.
    pub min_explained: f64,
    /// Re-associate people with the adjusted rig and adjust again, this many times.
    pub reassociations: usize,
    pub adjust: AdjustOptions,
    /// Seed of the RANSAC draws (the result is deterministic for a seed).
    pub seed: u64,
    /// Start from the starting rig's camera poses (a board calibration that
    /// is roughly right): each pair's relative pose from them competes with
    /// the RANSAC hypotheses, and the result is put back in the start's
    /// world frame and scale (the similarity that best maps the solved
    /// centres onto the start's) instead of the floor frame. `scale` is not used.
    pub refine: bool,
    /// Also solve each camera's frame offset against the first, searched in
    /// `-n..=n` frames (`None`: the cameras are in step); the frames are
    /// shifted by the offsets found before the rig is solved again.
    pub sync_max_frames: Option<usize>,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            min_confidence: 0.3,
            scale: ScaleSource::Proportions { height_mm: world::DEFAULT_PERSON_HEIGHT_MM },
            hypotheses: 1000,
            scored_frames: 150,
            inlier_fraction: 0.01,
            max_median_fraction: 0.01,
            min_explained: 0.2,
            reassociations: 2,
            adjust: AdjustOptions::default(),
            seed: 0,
            refine: false,
            sync_max_frames: None,
        }
    }
}

/// A calibration: the rig (intrinsics of the start, poses solved, world mm,
/// z up), the people it rests on, and the report.
#[derive(Debug, Clone)]
pub struct Calibrated {
    pub rig: Rig,
    /// `(frame number, joints in world mm)` of every person triangulated.
    pub people: Vec<(u64, Joints3)>,
    pub report: Report,
}

/// Solves every camera's pose of `start` (whose intrinsics are used and whose
/// extrinsics are ignored) from `frames` of COCO-17 detections in rig order.
///
/// A result whose residuals pass the limit is still returned, so that its
/// report can be kept: call [`Report::check`] before trusting it.
pub fn calibrate(
    start: &Rig,
    frames: &[Frame],
    options: &CalibrateOptions,
) -> Result<Calibrated, CalibError> {
    if options.adjust.refine_focal && start.len() < MIN_CAMERAS_FOR_FOCAL {
        // Measured on `sweeppose eval calibration --refine-focal
        // --focal-error-percent 3`: the dome's 2-camera cut with 6 people
        // passed every check with its focal lengths 83 % off.
        return Err(CalibError::Input(format!(
            "refining focal lengths needs at least {MIN_CAMERAS_FOR_FOCAL} cameras; with {}, \
             the focal lengths and the people's depths trade off and the images do not hold \
             them",
            start.len()
        )));
    }
    let Some(max) = options.sync_max_frames else {
        return calibrate_synchronised(start, frames, options);
    };
    // Offsets from each camera's pair with the first (no rig yet), the rig
    // from the frames shifted by them, then the offsets again with the rig
    // held and, where they change, the rig again.
    let mut offsets = sync::pair_offsets(start, frames, max, options)?;
    let mut found = calibrate_synchronised(start, &shift_views(frames, &offsets), options)?;
    for _ in 0..2 {
        let next = sync::offsets(&found.rig, &shift_views(frames, &offsets), max, options)?;
        if next.iter().all(|&d| d == 0) {
            break;
        }
        for (o, d) in offsets.iter_mut().zip(next) {
            *o += d;
        }
        found = calibrate_synchronised(start, &shift_views(frames, &offsets), options)?;
    }
    for (camera, &d) in found.report.cameras.iter_mut().zip(&offsets) {
        camera.time_offset_frames = d;
    }
    Ok(found)
}

/// [`calibrate`] on frames whose cameras are in step.
fn calibrate_synchronised(
    start: &Rig,
    frames: &[Frame],
    options: &CalibrateOptions,
) -> Result<Calibrated, CalibError> {
    let obs = Observations::new(start, frames, options.min_confidence)?;
    if frames.is_empty() {
        return Err(CalibError::Input("no frames of detections".into()));
    }
    let thr: Vec<f64> = obs.diagonal_px.iter().map(|d| d * options.inlier_fraction).collect();
    let clock = std::time::Instant::now();
    let mut seconds = report::StageSeconds::default();
    let pairs = pairs::solve_pairs(&obs, &|a, b| PairOptions {
        hypotheses: options.hypotheses,
        scored_frames: options.scored_frames,
        inlier_px: 0.5 * (thr[a] + thr[b]),
        seed: options.seed,
        hint: if options.refine {
            let (ca, cb) = (&start.cameras[a], &start.cameras[b]);
            RelativePose::between((&ca.rotation, &ca.center), (&cb.rotation, &cb.center))
        } else {
            None
        },
    });
    seconds.pairs = clock.elapsed().as_secs_f64();
    // Only the strongest pair seeds the placement. Measured on the synthetic
    // sets of `sweeppose eval calibration`: trying the second and third
    // strongest where the first gives a rig the check refuses turned a
    // refused wrong rig (Campus, 6 people) into a wrong rig the check
    // accepts, while rescuing one refused case (the dome cut to 8 cameras, 3
    // people); a refusal is the better answer.
    solve_from(start, frames, &obs, &pairs, &thr, options, seconds, clock)
}

/// The rest of [`calibrate`]: placement, adjustment, world frame, report.
#[allow(clippy::too_many_arguments)]
fn solve_from(
    start: &Rig,
    frames: &[Frame],
    obs: &Observations,
    pairs: &[pairs::PairModel],
    thr: &[f64],
    options: &CalibrateOptions,
    mut seconds: report::StageSeconds,
    clock: std::time::Instant,
) -> Result<Calibrated, CalibError> {
    let thr = thr.to_vec();
    let Some(mut placement) = place::place(obs, pairs, &thr) else {
        let best = pairs.iter().map(|p| p.inlier_joints).max().unwrap_or(0);
        return Err(CalibError::Input(format!(
            "no pair of cameras shares enough sightings of the people: the best pair has \
             {best} inlier joints, {MIN_PAIR_INLIERS} are needed"
        )));
    };
    if let Some(c) = placement.cameras.iter().position(Option::is_none) {
        let best = pairs
            .iter()
            .filter(|p| p.a == c || p.b == c)
            .map(|p| p.inlier_joints)
            .max()
            .unwrap_or(0);
        return Err(CalibError::Camera {
            camera: obs.camera_names[c].clone(),
            reason: format!(
                "too few sightings shared with the other cameras to place it ({} poses seen, \
                 best pair {best} inlier joints, {MIN_PAIR_INLIERS} needed)",
                obs.poses_per_camera()[c]
            ),
        });
    }
    seconds.placement = clock.elapsed().as_secs_f64() - seconds.pairs;
    // The intrinsics as solved: the start's, with `refine_focal` their focal
    // lengths scaled by what each adjustment finds, the rays undistorted again.
    let mut working = start.clone();
    let mut obs = std::borrow::Cow::Borrowed(obs);
    let mut focal_sigma = vec![None; start.len()];
    let mut adjust_and_fold = |obs: &mut std::borrow::Cow<'_, Observations>,
                               placement: &mut place::Placement|
     -> Result<(usize, f64), CalibError> {
        let (rounds, adjusted) = adjust::adjust(obs, placement, &options.adjust);
        let moved = fold_focal(&mut working, &adjusted.focal_scale);
        focal_sigma = adjusted.focal_sigma;
        if moved > 0.0 {
            *obs = std::borrow::Cow::Owned(Observations::new(
                &working,
                frames,
                options.min_confidence,
            )?);
        }
        Ok((rounds, moved))
    };
    let (mut rounds, mut moved) = adjust_and_fold(&mut obs, &mut placement)?;
    for _ in 0..options.reassociations {
        for (c, &t) in thr.iter().enumerate() {
            assign_camera(&obs, &mut placement, c, t, true);
        }
        placement.people.retain(|p| p.views() >= 2);
        let cams = placement.cameras.clone();
        let loose = thr.iter().cloned().fold(0.0, f64::max) * 2.0;
        for person in &mut placement.people {
            retriangulate(&obs, &cams, person, loose);
        }
        let (r, m) = adjust_and_fold(&mut obs, &mut placement)?;
        (rounds, moved) = (rounds + r, m);
    }
    // Focal lengths still moving: adjust again on the rays undistorted with
    // them, until they settle.
    for _ in 0..FOCAL_SETTLE_ROUNDS {
        if moved <= FOCAL_SETTLED {
            break;
        }
        let (r, m) = adjust_and_fold(&mut obs, &mut placement)?;
        (rounds, moved) = (rounds + r, m);
    }
    let obs: &Observations = &obs;

    // The solver's frame -> metric, z-up world.
    seconds.adjustment = clock.elapsed().as_secs_f64() - seconds.pairs - seconds.placement;
    let solved = Rig::new(
        working
            .cameras
            .iter()
            .zip(&placement.cameras)
            .map(|(camera, pose)| {
                let pose = pose.unwrap_or(geometry::CamPose::ORIGIN);
                Camera { rotation: pose.rotation, center: pose.center, ..camera.clone() }
            })
            .collect(),
    );
    let joints: Vec<Joints3> = placement.people.iter().map(|p| p.joints).collect();
    let fix = if options.refine {
        in_start_frame(&solved, start)?
    } else {
        world::to_world(&solved, &joints, options.scale)?
    };
    let rig = align::transform_rig(&solved, &fix.similarity);
    for person in &mut placement.people {
        for x in person.joints.iter_mut().flatten() {
            *x = fix.similarity.apply(x);
        }
    }

    let mut cameras =
        report::camera_reports(&rig, frames, obs, &placement.people, options.min_confidence, &thr);
    for (c, report) in cameras.iter_mut().enumerate() {
        report.focal_scale = working.cameras[c].fx / start.cameras[c].fx;
        report.focal_sigma = focal_sigma[c];
    }
    let mut warnings = fix.warnings.clone();
    for c in &cameras {
        if c.frames < 10 {
            warnings.push(format!("camera '{}' rests on only {} frames", c.name, c.frames));
        }
        if let Some(sigma) = c.focal_sigma.filter(|&s| s > WEAK_FOCAL_SIGMA) {
            warnings.push(format!(
                "camera '{}': the images hold its focal length only to ±{:.1} % (one standard \
                 deviation, a lower bound on its error): the focal length found is not to be \
                 trusted",
                c.name,
                100.0 * sigma
            ));
        }
    }
    let limit_px =
        obs.diagonal_px.iter().cloned().fold(0.0, f64::max) * options.max_median_fraction;
    let report = Report {
        cameras,
        pairs: pair_reports(obs, pairs),
        seed: [
            obs.camera_names[placement.seed.0].clone(),
            obs.camera_names[placement.seed.1].clone(),
        ],
        people: placement.people.len(),
        frames: frames.len(),
        scale_from: fix.scale_from.clone(),
        world_frame: if options.refine {
            "the starting calibration's (the similarity that best maps the solved camera \
             centres onto its centres)"
                .into()
        } else {
            "z up from the floor under the people's ankles, origin on the floor under them, \
             x toward the first camera"
                .into()
        },
        adjustment_rounds: rounds,
        seconds,
        limit_px,
        min_explained: options.min_explained,
        warnings,
    };
    let people = placement.people.iter().map(|p| (obs.frame_numbers[p.frame], p.joints)).collect();
    Ok(Calibrated { rig, people, report })
}

/// A refined focal length whose standard deviation passes this fraction is
/// warned of: on `sweeppose eval calibration --refine-focal` every synthetic
/// set past it ended more than 1 % off.
const WEAK_FOCAL_SIGMA: f64 = 0.01;

/// `refine_focal` needs at least this many cameras.
pub const MIN_CAMERAS_FOR_FOCAL: usize = 3;

/// Adjustments after the last re-association, at most, while focal lengths
/// still move (`refine_focal`).
const FOCAL_SETTLE_ROUNDS: usize = 5;
/// A focal length moving by less than this fraction has settled.
const FOCAL_SETTLED: f64 = 1e-10;

/// Multiplies each camera's focal lengths (fx and fy) by its `scale`;
/// returns the largest relative change.
fn fold_focal(rig: &mut Rig, scale: &[f64]) -> f64 {
    let mut moved: f64 = 0.0;
    for (camera, &s) in rig.cameras.iter_mut().zip(scale) {
        if s != 1.0 {
            camera.fx *= s;
            camera.fy *= s;
            moved = moved.max((s - 1.0).abs());
        }
    }
    moved
}

/// How well `rig` as it is (intrinsics and camera poses) explains `frames`:
/// people associated and triangulated with the cameras held, then the same
/// per-camera report as [`calibrate`] gives. To judge an existing calibration
/// on detections, or a reference beside a rig found.
pub fn check(
    rig: &Rig,
    frames: &[Frame],
    options: &CalibrateOptions,
) -> Result<Report, CalibError> {
    let obs = Observations::new(rig, frames, options.min_confidence)?;
    let thr: Vec<f64> = obs.diagonal_px.iter().map(|d| d * options.inlier_fraction).collect();
    let n = rig.len();
    let cameras: Vec<Option<geometry::CamPose>> = rig
        .cameras
        .iter()
        .map(|c| Some(geometry::CamPose { rotation: c.rotation, center: c.center }))
        .collect();
    let mut pairs: Vec<pairs::PairModel> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .filter_map(|(a, b)| {
            let (ca, cb) = (&rig.cameras[a], &rig.cameras[b]);
            let pose =
                RelativePose::between((&ca.rotation, &ca.center), (&cb.rotation, &cb.center))?;
            let o = PairOptions {
                hypotheses: 0,
                scored_frames: options.scored_frames,
                inlier_px: 0.5 * (thr[a] + thr[b]),
                seed: options.seed,
                hint: None,
            };
            pairs::pair_at(&obs, a, b, o, pose)
        })
        .collect();
    pairs.sort_by_key(|p| std::cmp::Reverse(p.inlier_joints));
    let mut placement = place::Placement { cameras, people: Vec::new(), seed: (0, 1.min(n - 1)) };
    for pair in &pairs {
        place::add_pair_people(&obs, &mut placement, pair, &thr);
    }
    for (c, &t) in thr.iter().enumerate() {
        assign_camera(&obs, &mut placement, c, t, false);
    }
    placement.people.retain(|p| p.views() >= 2);
    adjust::intersect_all(&obs, &mut placement, options.adjust.cauchy_px);
    let cameras =
        report::camera_reports(rig, frames, &obs, &placement.people, options.min_confidence, &thr);
    let limit_px =
        obs.diagonal_px.iter().cloned().fold(0.0, f64::max) * options.max_median_fraction;
    Ok(Report {
        cameras,
        pairs: pair_reports(&obs, &pairs),
        seed: [rig.cameras[0].name.clone(), rig.cameras[1.min(n - 1)].name.clone()],
        people: placement.people.len(),
        frames: frames.len(),
        scale_from: "the calibration checked".into(),
        world_frame: "the calibration checked".into(),
        adjustment_rounds: 0,
        seconds: report::StageSeconds::default(),
        limit_px,
        min_explained: options.min_explained,
        warnings: Vec::new(),
    })
}

fn pair_reports(obs: &Observations, pairs: &[pairs::PairModel]) -> Vec<PairReport> {
    pairs
        .iter()
        .map(|p| PairReport {
            cameras: [obs.camera_names[p.a].clone(), obs.camera_names[p.b].clone()],
            inlier_joints: p.inlier_joints,
            person_matches: p.matches.len(),
            median_px: p.median_px,
        })
        .collect()
}

/// `--refine`'s world frame: the start's, by the similarity that maps the
/// solved centres onto the starting centres (its scale is the start's too).
fn in_start_frame(solved: &Rig, start: &Rig) -> Result<world::WorldFix, CalibError> {
    let cmp = align::compare_rigs(solved, start)?;
    Ok(world::WorldFix {
        similarity: cmp.similarity,
        scale_from: format!(
            "the starting calibration (its camera centres; {:.1} mm worst centre change)",
            cmp.worst_center_mm
        ),
        floor_points: 0,
        warnings: Vec::new(),
    })
}
