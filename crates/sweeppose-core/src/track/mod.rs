//! Tracking: a stable `track_id` for each person over frames, and optional
//! One-Euro smoothing of each track's joints.
//!
//! [`Tracker::update`] labels the poses of one frame in place
//! (`Pose3d::track_id`); frames must come in increasing frame-number order.
//! Frame numbers are moments (a reader of sampled frames numbers them by
//! their time stamps, as `sweeppose_io::mvor` does): numbers missing from the
//! input count as missed frames, so a gap of more than `max_gap` ends every
//! track, and no id, birth, velocity or filter is carried across it. The
//! steps per frame:
//!
//! 1. **Prediction.** Each live track predicts its joints with a constant
//!    velocity model: last seen joints + body velocity × frames since seen.
//!    The body velocity is that of the mean of the joints present in two
//!    consecutive sightings (mm per frame, exponentially smoothed with gain
//!    0.5, capped at 100 mm per frame so that one wrong match cannot fling the
//!    prediction away), one vector for the whole body, because per-joint
//!    velocities of noisy limbs over-shoot.
//! 2. **Cost.** Mean per-joint distance (mm) between prediction and detection
//!    over the joints with confidence > 0 in both; no joint in common means
//!    no match.
//! 3. **Gating.** A pair is allowed when its cost is at most
//!    `max_distance_mm + gate_growth_mm × (frames since seen − 1)`: the
//!    prediction gets less certain the longer a track was not seen.
//! 4. **Assignment.** One optimal assignment (Hungarian algorithm, [`assign()`])
//!    over all live tracks and the frame's poses, minimising the sum of
//!    (cost − gate) over the pairs inside their gates: leaving a track
//!    unmatched costs its gate, so one close pair is never traded for two
//!    far ones.
//! 5. **Life cycle.** An unmatched pose starts a *tentative* track. A tentative
//!    track is *confirmed* once it has been matched in `birth_frames`
//!    consecutive frames, and only then gets an id (1, 2, 3, ... in order of
//!    confirmation); a tentative track that misses one frame is dropped, so a
//!    ghost of one frame is never confirmed. A confirmed track that is not
//!    matched keeps its id for up to `max_gap` missed frames and can be
//!    re-identified in that time (with the wider gate of step 3); after more
//!    missed frames it dies and its id is never reused.
//!
//! A ghost is never confirmed on its own, but one that falls inside the gate
//! of a person who was missed in that frame takes that person's id for the
//! frame (nothing tells the two apart in 3D alone).
//!
//! Poses of tentative tracks stay in the frame with `track_id: None`; the
//! tracker never removes a pose. Earlier frames of a track that has just been
//! confirmed are not relabelled (the tracker works on a stream), but it says
//! which poses they were ([`Tracker::take_earlier_sightings`]): a run over a
//! whole file labels them, so that a track's first frames are not lost from
//! its output.
//!
//! Defaults ([`TrackerConfig::default`]): `max_distance_mm` 500,
//! `gate_growth_mm` 50 per missed frame, `birth_frames` 2, `max_gap` 10 frames
//! (a third of a second at 30 fps), no smoothing.
//!
//! **Smoothing** (off by default): a One-Euro filter (Casiez et al., CHI 2012)
//! per joint and axis of each track, applied to the poses written out; the
//! tracker's matching keeps using the raw joints so smoothing adds no lag to
//! it. Parameters ([`OneEuroConfig::default`]): `min_cutoff_hz` 1.0 (the
//! cutoff at rest: lower is smoother), `beta` 0.005 s/mm (how fast the cutoff
//! rises with joint speed in mm/s: higher lags less), `d_cutoff_hz` 1.0 (the
//! cutoff of the speed estimate), `rate_hz` 30 (frames per second of the
//! input; gaps in frame numbers count as longer time steps). A missing joint
//! (confidence 0) leaves its filter untouched and stays missing.

use crate::pose::{Frame3d, Keypoint3d, Pose3d, mean_shared_joint_distance_mm};

mod assign;
mod one_euro;

pub use assign::assign;
use one_euro::OneEuro;
pub use one_euro::OneEuroConfig;

/// Tracker settings; see the module doc for their meaning and defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Gate for a track seen in the previous frame, mean per-joint mm.
    pub max_distance_mm: f64,
    /// Added to the gate for each further frame the track was not seen.
    pub gate_growth_mm: f64,
    /// Consecutive matched frames before a track gets an id (>= 1).
    pub birth_frames: u32,
    /// Missed frames a confirmed track survives (and can be re-identified).
    pub max_gap: u32,
    /// One-Euro smoothing of the output joints, off when `None`.
    pub smoothing: Option<OneEuroConfig>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            max_distance_mm: 500.0,
            gate_growth_mm: 50.0,
            birth_frames: 2,
            max_gap: 10,
            smoothing: None,
        }
    }
}

/// Mean of the joints present in both poses, for `a` and for `b`: the body
/// displacement measured on the same joints.
fn common_centroids(a: &[Keypoint3d], b: &[Keypoint3d]) -> Option<([f64; 3], [f64; 3])> {
    let (mut ca, mut cb, mut n) = ([0.0; 3], [0.0; 3], 0usize);
    for (p, q) in a.iter().zip(b) {
        if p.confidence > 0.0 && q.confidence > 0.0 {
            for (s, v) in ca.iter_mut().zip([p.x, p.y, p.z]) {
                *s += v;
            }
            for (s, v) in cb.iter_mut().zip([q.x, q.y, q.z]) {
                *s += v;
            }
            n += 1;
        }
    }
    (n > 0).then(|| (ca.map(|s| s / n as f64), cb.map(|s| s / n as f64)))
}

#[derive(Debug, Clone)]
struct Track {
    /// Set once confirmed.
    id: Option<u64>,
    /// Raw joints when last matched.
    last: Vec<Keypoint3d>,
    last_frame: u64,
    /// Body velocity, mm per frame; `None` until seen twice.
    velocity: Option<[f64; 3]>,
    /// Consecutive matched frames (for birth).
    hits: u32,
    /// While tentative: frame number and pose index of each sighting.
    sightings: Vec<(u64, usize)>,
    /// One filter per joint and axis.
    filters: Vec<[OneEuro; 3]>,
}

impl Track {
    fn predict(&self, frames_ahead: f64) -> Vec<Keypoint3d> {
        let v = self.velocity.unwrap_or([0.0; 3]);
        self.last
            .iter()
            .map(|k| Keypoint3d {
                x: k.x + v[0] * frames_ahead,
                y: k.y + v[1] * frames_ahead,
                z: k.z + v[2] * frames_ahead,
                confidence: k.confidence,
            })
            .collect()
    }
}

/// How much of a new velocity measurement replaces the old estimate.
const VELOCITY_GAIN: f64 = 0.5;

/// Body speed limit for the velocity estimate: 100 mm per frame is 3 m/s at
/// 30 fps, a run.
const MAX_SPEED_MM_PER_FRAME: f64 = 100.0;

/// Gives poses stable ids over frames; see the module doc.
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    /// Sightings of tracks confirmed since the last
    /// [`Tracker::take_earlier_sightings`], in frames before the confirmation.
    earlier: Vec<EarlierSighting>,
}

/// A pose of an earlier frame that belongs to a track confirmed since: it was
/// labelled `None` then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EarlierSighting {
    /// The frame's number.
    pub frame: u64,
    /// The pose's index in that frame.
    pub pose: usize,
    pub track_id: u64,
}

impl Tracker {
    pub fn new(config: TrackerConfig) -> Self {
        Tracker { config, tracks: Vec::new(), next_id: 1, earlier: Vec::new() }
    }

    /// The poses of earlier frames that belong to the tracks confirmed since
    /// the last call (a track's first `birth_frames - 1` sightings), for a
    /// caller that holds those frames to label.
    pub fn take_earlier_sightings(&mut self) -> Vec<EarlierSighting> {
        std::mem::take(&mut self.earlier)
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Number of confirmed tracks alive (seen within `max_gap` frames).
    pub fn live_confirmed(&self) -> usize {
        self.tracks.iter().filter(|t| t.id.is_some()).count()
    }

    /// Labels (and, with smoothing, smooths) the poses of the next frame.
    pub fn update(&mut self, frame: &mut Frame3d) {
        let now = frame.number;
        // Tracks that can no longer be matched go before matching, not after:
        // a confirmed track last seen more than `max_gap` frames ago, or a
        // tentative one that missed a frame. Otherwise a gap in the frame
        // numbers (sampled frames, a cut in a recording) would be bridged by
        // a gate grown wide with the gap, and one person's id handed to
        // whoever stands near their old place.
        self.retire(now, false);
        // Frames since each track was seen; a frame number that does not
        // advance counts as one step so that nothing divides by zero.
        let gaps: Vec<u64> =
            self.tracks.iter().map(|t| now.saturating_sub(t.last_frame).max(1)).collect();
        let costs: Vec<Vec<Option<f64>>> = self
            .tracks
            .iter()
            .zip(&gaps)
            .map(|(t, &gap)| {
                let predicted = t.predict(gap as f64);
                let gate = self.config.max_distance_mm
                    + self.config.gate_growth_mm * (gap.saturating_sub(1)) as f64;
                // Cost relative to the gate: a pair saves `gate - d` over
                // leaving the track unmatched, so the assignment never takes
                // two far pairs over one close one just to match more; a pair
                // outside the gate saves nothing and is dropped below.
                frame
                    .poses
                    .iter()
                    .map(|p| match mean_shared_joint_distance_mm(&predicted, &p.keypoints) {
                        Some(d) if d <= gate => Some(d - gate),
                        _ => None,
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        let flat: Vec<Vec<f64>> =
            costs.iter().map(|row| row.iter().map(|c| c.unwrap_or(0.0)).collect()).collect();
        let matches: Vec<Option<usize>> = assign(&flat)
            .into_iter()
            .enumerate()
            .map(|(t, m)| m.filter(|&p| costs[t][p].is_some()))
            .collect();

        let birth = self.config.birth_frames.max(1);
        let mut taken = vec![false; frame.poses.len()];
        for (t, m) in matches.iter().enumerate() {
            let Some(p) = *m else { continue };
            taken[p] = true;
            let track = &mut self.tracks[t];
            let pose = &mut frame.poses[p];
            track.observe(&pose.keypoints, now, gaps[t] as f64);
            if track.id.is_none() {
                if track.hits >= birth {
                    let id = self.next_id;
                    track.id = Some(id);
                    self.next_id += 1;
                    self.earlier.extend(
                        track.sightings.drain(..).map(|(frame, pose)| EarlierSighting {
                            frame,
                            pose,
                            track_id: id,
                        }),
                    );
                } else {
                    track.sightings.push((now, p));
                }
            }
            pose.track_id = track.id;
            if let Some(c) = &self.config.smoothing {
                track.smooth(pose, now, c);
            }
        }
        // Life cycle of the tracks not matched now (before births, whose
        // `last_frame` is `now` anyway): a tentative one missed this frame.
        self.retire(now, true);
        // Births: unmatched poses start tentative tracks.
        for (p, (pose, _)) in
            frame.poses.iter_mut().zip(&taken).enumerate().filter(|(_, (_, taken))| !**taken)
        {
            let mut track = Track {
                id: None,
                last: pose.keypoints.clone(),
                last_frame: now,
                velocity: None,
                hits: 1,
                sightings: if birth > 1 { vec![(now, p)] } else { Vec::new() },
                filters: vec![[OneEuro::default(); 3]; pose.keypoints.len()],
            };
            if birth <= 1 {
                track.id = Some(self.next_id);
                self.next_id += 1;
            }
            pose.track_id = track.id;
            if let Some(c) = &self.config.smoothing {
                track.smooth(pose, now, c);
            }
            self.tracks.push(track);
        }
    }
}

/// Labels the frames of a whole run (in increasing frame-number order), a
/// track's sightings before its confirmation included: what a file's run
/// does, where a stream cannot go back.
pub fn track_run(frames: &mut [Frame3d], config: TrackerConfig) {
    let mut tracker = Tracker::new(config);
    let mut at = std::collections::HashMap::with_capacity(frames.len());
    for i in 0..frames.len() {
        at.insert(frames[i].number, i);
        tracker.update(&mut frames[i]);
        for e in tracker.take_earlier_sightings() {
            if let Some(pose) = at.get(&e.frame).and_then(|&f| frames[f].poses.get_mut(e.pose)) {
                pose.track_id = Some(e.track_id);
            }
        }
    }
}

impl Tracker {
    /// Drops the tracks that have missed more frames than they may: a
    /// confirmed one `max_gap`, a tentative one none. The frames missed
    /// before `now` are those between the last sighting and `now`; once
    /// `now` has been matched (`now_matched`), `now` counts too.
    fn retire(&mut self, now: u64, now_matched: bool) {
        let max_gap = self.config.max_gap as u64;
        self.tracks.retain(|t| {
            let missed = now.saturating_sub(t.last_frame).saturating_sub(u64::from(!now_matched));
            missed <= if t.id.is_some() { max_gap } else { 0 }
        });
    }
}

impl Track {
    /// Takes a matched pose seen `gap` frames after the last one.
    fn observe(&mut self, keypoints: &[Keypoint3d], now: u64, gap: f64) {
        if let Some((a, b)) = common_centroids(&self.last, keypoints) {
            let mut measured = [0, 1, 2].map(|i| (b[i] - a[i]) / gap);
            // A wrong match (a ghost taken while the person was not seen)
            // must not throw the prediction far off: no body moves faster
            // than this.
            let speed = measured.iter().map(|v| v * v).sum::<f64>().sqrt();
            if speed > MAX_SPEED_MM_PER_FRAME {
                measured = measured.map(|v| v * MAX_SPEED_MM_PER_FRAME / speed);
            }
            self.velocity = Some(match self.velocity {
                None => measured,
                Some(v) => [0, 1, 2].map(|i| v[i] + VELOCITY_GAIN * (measured[i] - v[i])),
            });
        }
        // A joint missing now keeps its predicted position, so that later
        // predictions still have it.
        let predicted = self.predict(gap);
        let mut last = keypoints.to_vec();
        for (k, old) in last.iter_mut().zip(predicted) {
            if k.confidence <= 0.0 && old.confidence > 0.0 {
                *k = old;
            }
        }
        self.last = last;
        self.last_frame = now;
        // A tentative track that misses a frame is dropped, so for it this
        // counts consecutive frames.
        self.hits = self.hits.saturating_add(1);
    }

    /// Filters the present joints of `pose` (frame `now`) in place.
    fn smooth(&mut self, pose: &mut Pose3d, now: u64, c: &OneEuroConfig) {
        let t = now as f64 / c.rate_hz.max(1e-9);
        if self.filters.len() < pose.keypoints.len() {
            self.filters.resize(pose.keypoints.len(), [OneEuro::default(); 3]);
        }
        for (k, f) in pose.keypoints.iter_mut().zip(self.filters.iter_mut()) {
            if k.confidence <= 0.0 {
                continue;
            }
            k.x = f[0].filter(k.x, t, c);
            k.y = f[1].filter(k.y, t, c);
            k.z = f[2].filter(k.z, t, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::figure::Figure;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    fn pose_of(figure: &Figure) -> Pose3d {
        let keypoints = figure
            .joints()
            .iter()
            .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 0.9 })
            .collect();
        Pose3d { keypoints, score: 0.9, track_id: None }
    }

    /// A synthetic sequence: per frame, the poses and the true person of each
    /// (`None` for a ghost).
    struct Sequence {
        frames: Vec<(Frame3d, Vec<Option<usize>>)>,
    }

    struct Noise {
        joint_mm: f64,
        drop_pose: f64,
        drop_joint: f64,
        ghost: f64,
    }

    fn sequence(
        frames: u64,
        people: &dyn Fn(u64) -> Vec<Figure>,
        noise: &Noise,
        hidden: &dyn Fn(u64, usize) -> bool,
        seed: u64,
    ) -> Sequence {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let normal = Normal::new(0.0, noise.joint_mm.max(1e-12)).expect("valid sigma");
        let mut out = Vec::new();
        for f in 0..frames {
            let mut poses = Vec::new();
            let mut who = Vec::new();
            for (i, fig) in people(f).iter().enumerate() {
                if hidden(f, i) || rng.random_bool(noise.drop_pose) {
                    continue;
                }
                let mut p = pose_of(fig);
                for k in &mut p.keypoints {
                    k.x += normal.sample(&mut rng);
                    k.y += normal.sample(&mut rng);
                    k.z += normal.sample(&mut rng);
                    if rng.random_bool(noise.drop_joint) {
                        *k = Keypoint3d::default();
                    }
                }
                poses.push(p);
                who.push(Some(i));
            }
            if rng.random_bool(noise.ghost) {
                let fig = Figure::standing(
                    rng.random_range(-3000.0..3000.0),
                    rng.random_range(-3000.0..3000.0),
                    rng.random_range(-3.0..3.0),
                );
                poses.push(pose_of(&fig));
                who.push(None);
            }
            // Detection order carries no identity.
            if rng.random_bool(0.5) {
                poses.reverse();
                who.reverse();
            }
            out.push((Frame3d { number: f, poses }, who));
        }
        Sequence { frames: out }
    }

    /// Identity switches (a person's id differs from the one it had last),
    /// ids shared by two people, ids given to ghosts, and the ids used.
    struct Score {
        switches: usize,
        shared: usize,
        ghost_ids: usize,
        ids: std::collections::BTreeSet<u64>,
        labelled: usize,
    }

    fn run(seq: &mut Sequence, config: TrackerConfig) -> Score {
        let mut tracker = Tracker::new(config);
        let mut last: std::collections::BTreeMap<usize, u64> = Default::default();
        let mut owner: std::collections::BTreeMap<u64, usize> = Default::default();
        let mut s =
            Score { switches: 0, shared: 0, ghost_ids: 0, ids: Default::default(), labelled: 0 };
        for (frame, who) in &mut seq.frames {
            tracker.update(frame);
            for (pose, w) in frame.poses.iter().zip(who.iter()) {
                let Some(id) = pose.track_id else { continue };
                s.ids.insert(id);
                s.labelled += 1;
                let Some(person) = *w else {
                    s.ghost_ids += 1;
                    continue;
                };
                if last.insert(person, id).is_some_and(|prev| prev != id) {
                    s.switches += 1;
                }
                if *owner.entry(id).or_insert(person) != person {
                    s.shared += 1;
                }
            }
        }
        s
    }

    const STANDARD: Noise = Noise { joint_mm: 15.0, drop_pose: 0.05, drop_joint: 0.03, ghost: 0.0 };

    fn walker(x: f64, y: f64, heading: f64) -> Figure {
        // Figures face +y at yaw 0; a heading along +x is yaw -pi/2.
        Figure::standing(x, y, heading - std::f64::consts::FRAC_PI_2)
    }

    /// At frame `f`: A walking along +x, B along +y, 40 mm per frame.
    fn crossing_walkers(f: u64) -> Vec<Figure> {
        let t = f as f64;
        vec![
            walker(-2000.0 + 40.0 * t, 0.0, 0.0),
            walker(250.0, -2000.0 + 40.0 * t, std::f64::consts::FRAC_PI_2),
        ]
    }

    #[test]
    fn two_walkers_crossing_paths_keep_their_ids() {
        // A walks along +x, B along +y; they pass within ~180 mm of each other
        // at frame 53, at 1.2 m/s (40 mm per frame at 30 fps).
        let people = crossing_walkers;
        for seed in 0..10 {
            let mut seq = sequence(100, &people, &STANDARD, &|_, _| false, seed);
            let s = run(&mut seq, TrackerConfig::default());
            assert_eq!(s.switches, 0, "seed {seed}: identity switches");
            assert_eq!(s.shared, 0, "seed {seed}: an id given to both people");
            assert_eq!(s.ids.len(), 2, "seed {seed}: ids {:?}", s.ids);
        }
    }

    #[test]
    fn walkers_passing_head_on_keep_their_ids() {
        // Opposite directions, 400 mm apart sideways: closer than the gate,
        // so only the velocity prediction tells them apart.
        let people = |f: u64| {
            let t = f as f64;
            vec![
                walker(-2000.0 + 40.0 * t, -200.0, 0.0),
                walker(2000.0 - 40.0 * t, 200.0, std::f64::consts::PI),
            ]
        };
        for seed in 0..10 {
            let mut seq = sequence(100, &people, &STANDARD, &|_, _| false, 100 + seed);
            let s = run(&mut seq, TrackerConfig::default());
            assert_eq!((s.switches, s.shared, s.ids.len()), (0, 0, 2), "seed {seed}");
        }
    }

    #[test]
    fn short_gaps_are_reidentified_and_long_ones_are_new_people() {
        let people = |f: u64| vec![walker(-1500.0 + 30.0 * f as f64, 0.0, 0.0)];
        let quiet = Noise { joint_mm: 10.0, drop_pose: 0.0, drop_joint: 0.0, ghost: 0.0 };
        // Unseen for frames 20..=29: a gap of 10 missed frames (= max_gap).
        let mut seq = sequence(60, &people, &quiet, &|f, _| (20..30).contains(&f), 1);
        let s = run(&mut seq, TrackerConfig::default());
        assert_eq!((s.switches, s.ids.len()), (0, 1), "a gap of max_gap frames is bridged");
        // Unseen for 11 frames: the track died; the person comes back as a
        // new track, confirmed again after birth_frames.
        let mut seq = sequence(60, &people, &quiet, &|f, _| (20..31).contains(&f), 1);
        let s = run(&mut seq, TrackerConfig::default());
        assert_eq!(s.ids.len(), 2);
        let back = &seq.frames[31].0.poses[0];
        assert_eq!(back.track_id, None, "tentative again on its first frame back");
        assert_eq!(seq.frames[32].0.poses[0].track_id, Some(2));
    }

    #[test]
    fn a_gap_in_the_frame_numbers_is_never_bridged() {
        // Sampled frames (MVOR's kind) or a cut: no frames at all between
        // 19 and 100, one person standing where they stood. Nothing may
        // carry an id, a birth or a filter across the gap.
        let still = pose_of(&walker(0.0, 0.0, 0.0));
        let numbers: Vec<u64> = (0..20).chain(100..120).collect();
        let mut frames: Vec<Frame3d> =
            numbers.iter().map(|&number| Frame3d { number, poses: vec![still.clone()] }).collect();
        let config =
            TrackerConfig { smoothing: Some(OneEuroConfig::default()), ..Default::default() };
        track_run(&mut frames, config);
        assert_eq!(frames[19].poses[0].track_id, Some(1));
        assert_eq!(frames[20].poses[0].track_id, Some(2), "a new person after the gap");
        assert!(frames[20..].iter().all(|f| f.poses[0].track_id == Some(2)));
        // A tentative track is not confirmed by a sighting after a gap.
        let mut sampled: Vec<Frame3d> =
            [0, 5, 10].map(|number| Frame3d { number, poses: vec![still.clone()] }).to_vec();
        track_run(&mut sampled, TrackerConfig::default());
        assert!(sampled.iter().all(|f| f.poses[0].track_id.is_none()), "{sampled:?}");
        // Within `max_gap` missing frame numbers are missed frames, as
        // empty frames are.
        let mut near: Vec<Frame3d> =
            [0, 1, 5, 6].map(|number| Frame3d { number, poses: vec![still.clone()] }).to_vec();
        track_run(&mut near, TrackerConfig::default());
        assert!(near.iter().all(|f| f.poses[0].track_id == Some(1)), "{near:?}");
    }

    #[test]
    fn ghosts_of_one_frame_are_never_confirmed() {
        let people = crossing_walkers;
        let noisy = Noise { ghost: 0.3, ..STANDARD };
        let mut seq = sequence(100, &people, &noisy, &|_, _| false, 7);
        let ghosts = seq.frames.iter().flat_map(|(_, w)| w).filter(|w| w.is_none()).count();
        assert!(ghosts > 10, "the sequence has ghosts: {ghosts}");
        let s = run(&mut seq, TrackerConfig::default());
        assert_eq!(s.ghost_ids, 0);
        assert_eq!((s.switches, s.ids.len()), (0, 2));
    }

    #[test]
    fn ids_come_after_birth_frames_and_in_order() {
        let people = |_: u64| vec![walker(0.0, 0.0, 0.0), walker(2000.0, 0.0, 0.0)];
        let exact = Noise { joint_mm: 0.0, drop_pose: 0.0, drop_joint: 0.0, ghost: 0.0 };
        for birth in [1, 2, 3] {
            let mut seq = sequence(5, &people, &exact, &|_, _| false, 3);
            let config = TrackerConfig { birth_frames: birth, ..TrackerConfig::default() };
            run(&mut seq, config);
            for (f, (frame, _)) in seq.frames.iter().enumerate() {
                let mut ids: Vec<_> = frame.poses.iter().map(|p| p.track_id).collect();
                ids.sort_unstable();
                if f + 1 < birth as usize {
                    assert_eq!(ids, [None, None], "birth {birth}, frame {f}");
                } else {
                    assert_eq!(ids, [Some(1), Some(2)], "birth {birth}, frame {f}");
                }
            }
        }
    }

    #[test]
    fn a_whole_run_labels_a_track_from_its_first_sighting() {
        let people = |_: u64| vec![walker(0.0, 0.0, 0.0), walker(2000.0, 0.0, 0.0)];
        let exact = Noise { joint_mm: 0.0, drop_pose: 0.0, drop_joint: 0.0, ghost: 0.0 };
        for birth in [1, 2, 3] {
            let seq = sequence(5, &people, &exact, &|_, _| false, 3);
            let (mut frames, who): (Vec<Frame3d>, Vec<_>) = seq.frames.into_iter().unzip();
            let config = TrackerConfig { birth_frames: birth, ..TrackerConfig::default() };
            track_run(&mut frames, config);
            // Person i's id in every frame, the first ones included.
            let mut id_of = [None, None];
            for (frame, who) in frames.iter().zip(&who) {
                for (pose, w) in frame.poses.iter().zip(who) {
                    let i = w.expect("no ghosts here");
                    assert!(pose.track_id.is_some(), "birth {birth}, frame {}", frame.number);
                    assert_eq!(*id_of[i].get_or_insert(pose.track_id), pose.track_id);
                }
            }
            let mut ids = id_of.to_vec();
            ids.sort_unstable();
            assert_eq!(ids, [Some(Some(1)), Some(Some(2))], "birth {birth}");
        }
    }

    #[test]
    fn one_close_match_beats_two_far_ones() {
        let at = |x: f64| pose_of(&walker(x, 0.0, 0.0));
        let config = TrackerConfig { birth_frames: 1, ..Default::default() };
        let mut tracker = Tracker::new(config);
        let mut first = Frame3d { number: 0, poses: vec![at(0.0), at(450.0)] };
        tracker.update(&mut first);
        assert_eq!(first.poses.iter().map(|p| p.track_id).collect::<Vec<_>>(), [Some(1), Some(2)]);
        // Matching both tracks would pair 1 with -440 (450 mm) and 2 with 10
        // (440 mm); the person at 10 is 10 mm from track 1.
        let mut next = Frame3d { number: 1, poses: vec![at(10.0), at(-440.0)] };
        tracker.update(&mut next);
        assert_eq!(next.poses[0].track_id, Some(1));
        assert_eq!(next.poses[1].track_id, Some(3), "a new person");
    }

    #[test]
    fn distance_uses_only_joints_present_in_both() {
        let k = |x: f64, c: f64| Keypoint3d { x, y: 0.0, z: 0.0, confidence: c };
        let a = [k(0.0, 1.0), k(0.0, 0.0), k(10.0, 1.0)];
        let b = [k(3.0, 1.0), k(1000.0, 1.0), k(10.0, 0.0)];
        assert_eq!(mean_shared_joint_distance_mm(&a, &b), Some(3.0));
        assert_eq!(mean_shared_joint_distance_mm(&a[1..2], &b[1..2]), None);
    }

    #[test]
    fn one_euro_smooths_jitter_and_keeps_missing_joints_missing() {
        let people = |_: u64| vec![walker(0.0, 0.0, 0.0)];
        let jitter = Noise { joint_mm: 20.0, drop_pose: 0.0, drop_joint: 0.1, ghost: 0.0 };
        let truth = pose_of(&walker(0.0, 0.0, 0.0));
        let err = |seq: &Sequence| {
            let (mut sum, mut n) = (0.0, 0);
            for (frame, _) in &seq.frames[10..] {
                for p in &frame.poses {
                    for (k, t) in p.keypoints.iter().zip(&truth.keypoints) {
                        if k.confidence > 0.0 {
                            sum += ((k.x - t.x).powi(2) + (k.y - t.y).powi(2)).sqrt();
                            n += 1;
                        }
                    }
                }
            }
            sum / n as f64
        };
        let raw = sequence(60, &people, &jitter, &|_, _| false, 9);
        let mut smoothed = sequence(60, &people, &jitter, &|_, _| false, 9);
        let config =
            TrackerConfig { smoothing: Some(OneEuroConfig::default()), ..Default::default() };
        run(&mut smoothed, config);
        let (e_raw, e_smooth) = (err(&raw), err(&smoothed));
        assert!(e_smooth < 0.6 * e_raw, "smoothed {e_smooth:.1} mm vs raw {e_raw:.1} mm");
        for ((a, _), (b, _)) in raw.frames.iter().zip(&smoothed.frames) {
            for (p, q) in a.poses.iter().zip(&b.poses) {
                for (k, l) in p.keypoints.iter().zip(&q.keypoints) {
                    assert_eq!(k.confidence > 0.0, l.confidence > 0.0);
                    if k.confidence <= 0.0 {
                        assert_eq!((l.x, l.y, l.z), (0.0, 0.0, 0.0));
                    }
                }
            }
        }
        // Off by default: poses are left as they were.
        let mut plain = sequence(60, &people, &jitter, &|_, _| false, 9);
        run(&mut plain, TrackerConfig::default());
        for ((a, _), (b, _)) in raw.frames.iter().zip(&plain.frames) {
            for (p, q) in a.poses.iter().zip(&b.poses) {
                assert_eq!(p.keypoints, q.keypoints);
            }
        }
    }
}
