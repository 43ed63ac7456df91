//! All cameras in one frame, incrementally, and the people they see.
//!
//! The seed is the pair with the most inlier joints: its first camera at the
//! origin, the second where the pair's relative pose puts it (baseline 1).
//! The seed's person matches are triangulated into people. Then, while a
//! camera is left, the one with the strongest pair to a placed camera comes
//! next: its rotation from that pair, its centre by RANSAC over the people the
//! pair's matches name (a linear solve per guess, since the rotation is
//! known), then its whole pose refitted on the people that agree, and its
//! poses attach to the people they reproject onto. A camera that no
//! placed camera shares enough joints with is left unplaced, and said so.

use std::collections::HashSet;

use nalgebra::{Matrix3, Point3};

use crate::Joints3;
use crate::adjust::{cauchy, resect_points};
use crate::geometry::{CamPose, center_from_rays, triangulate};
use crate::observations::{JOINTS, Observations};
use crate::pairs::{MIN_SHARED_JOINTS, PairModel};

/// One person in one frame: which pose of each camera is theirs, and where
/// their joints are.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    pub frame: usize,
    /// Per camera, the index of this person's pose in that camera's view.
    pub members: Vec<Option<usize>>,
    pub joints: Joints3,
}

impl Person {
    pub fn views(&self) -> usize {
        self.members.iter().flatten().count()
    }
}

/// The rig and people being solved.
#[derive(Debug, Clone)]
pub struct Placement {
    pub cameras: Vec<Option<CamPose>>,
    pub people: Vec<Person>,
    /// The seed pair: its first camera is the gauge (fixed at the origin).
    pub seed: (usize, usize),
}

/// A camera needs at least this many inlier joints with a placed camera.
pub const MIN_PAIR_INLIERS: usize = 60;

/// Joint `j` of `person` triangulated from its members; `None` if fewer than
/// two see it or any member reprojects it further than `thr_px`.
fn triangulate_joint(
    obs: &Observations,
    cams: &[Option<CamPose>],
    person: &Person,
    j: usize,
    thr_px: f64,
) -> Option<Point3<f64>> {
    let views: Vec<_> = person
        .members
        .iter()
        .enumerate()
        .filter_map(|(c, m)| {
            let pose = &obs.poses[person.frame][c][(*m)?];
            (pose.weight[j] > 0.0).then_some((cams[c]?, pose.rays[j], pose.weight[j]))
        })
        .collect();
    let x = triangulate(&views)?;
    let ok = person.members.iter().enumerate().all(|(c, m)| {
        let (Some(m), Some(cam)) = (m, cams[c]) else { return true };
        let pose = &obs.poses[person.frame][c][*m];
        pose.weight[j] == 0.0 || cam.error_px(&x, &pose.rays[j], obs.focal_px[c]) < thr_px
    });
    ok.then_some(x)
}

/// Re-triangulates every joint of `person`.
pub fn retriangulate(
    obs: &Observations,
    cams: &[Option<CamPose>],
    person: &mut Person,
    thr_px: f64,
) {
    for j in 0..JOINTS {
        person.joints[j] = triangulate_joint(obs, cams, person, j, thr_px);
    }
}

/// Median reprojection error (px) of `person` in pose `pose` of camera `c`,
/// over at least [`MIN_SHARED_JOINTS`] joints.
pub fn pose_error(
    obs: &Observations,
    cam: &CamPose,
    c: usize,
    person: &Person,
    pose: usize,
) -> Option<f64> {
    let p = &obs.poses[person.frame][c][pose];
    let mut e: Vec<f64> = (0..JOINTS)
        .filter_map(|j| {
            let x = person.joints[j]?;
            (p.weight[j] > 0.0).then(|| cam.error_px(&x, &p.rays[j], obs.focal_px[c]))
        })
        .collect();
    if e.len() < MIN_SHARED_JOINTS {
        return None;
    }
    e.sort_by(f64::total_cmp);
    Some(e[e.len() / 2])
}

/// Gives camera `c`'s poses to the people they reproject onto (median within
/// `thr_px`), one pose per person and person per pose, best first; poses
/// already given stay unless `reset`.
pub fn assign_camera(
    obs: &Observations,
    placement: &mut Placement,
    c: usize,
    thr_px: f64,
    reset: bool,
) {
    let Some(cam) = placement.cameras[c] else { return };
    let mut by_frame: Vec<Vec<usize>> = vec![Vec::new(); obs.poses.len()];
    for (i, p) in placement.people.iter_mut().enumerate() {
        if reset {
            p.members[c] = None;
        }
        by_frame[p.frame].push(i);
    }
    for (f, people) in by_frame.iter().enumerate() {
        let view = &obs.poses[f][c];
        let mut used: HashSet<usize> =
            people.iter().filter_map(|&i| placement.people[i].members[c]).collect();
        let mut candidates = Vec::new();
        for &i in people {
            let person = &placement.people[i];
            if person.members[c].is_some() {
                continue;
            }
            for k in 0..view.len() {
                if used.contains(&k) {
                    continue;
                }
                if let Some(e) = pose_error(obs, &cam, c, person, k).filter(|&e| e < thr_px) {
                    candidates.push((e, i, k));
                }
            }
        }
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut taken: HashSet<usize> = HashSet::new();
        for (_, i, k) in candidates {
            if taken.contains(&i) || used.contains(&k) {
                continue;
            }
            taken.insert(i);
            used.insert(k);
            placement.people[i].members[c] = Some(k);
        }
    }
}

/// The rotation of camera `c` from the pair `(p, c)` or `(c, p)` and placed `p`.
fn rotation_via(pair: &PairModel, p: &CamPose, c: usize) -> Matrix3<f64> {
    if pair.b == c {
        pair.pose.rotation * p.rotation
    } else {
        pair.pose.rotation.transpose() * p.rotation
    }
}

/// Builds the placement from the strongest pair (the first of equals);
/// cameras that cannot be placed stay `None`.
pub fn place(obs: &Observations, pairs: &[PairModel], thr_px: &[f64]) -> Option<Placement> {
    let n = obs.cameras();
    let seed = pairs.iter().min_by_key(|p| std::cmp::Reverse(p.inlier_joints))?;
    if seed.inlier_joints < MIN_PAIR_INLIERS {
        return None;
    }
    let mut cameras = vec![None; n];
    cameras[seed.a] = Some(CamPose::ORIGIN);
    let rb = seed.pose.rotation;
    cameras[seed.b] = Some(CamPose {
        rotation: rb,
        center: Point3::from(-(rb.transpose() * seed.pose.translation)),
    });
    let mut placement = Placement { cameras, people: Vec::new(), seed: (seed.a, seed.b) };
    add_pair_people(obs, &mut placement, seed, thr_px);
    loop {
        // Unplaced cameras by their pairs to placed ones, strongest first;
        // the first pair that places its camera wins (a pair whose relative
        // pose disagrees with the people triangulated so far places nothing,
        // and the next is tried).
        let mut links: Vec<(usize, usize, &PairModel)> = pairs
            .iter()
            .filter_map(|pair| {
                let (pa, pb) =
                    (placement.cameras[pair.a].is_some(), placement.cameras[pair.b].is_some());
                match (pa, pb) {
                    (true, false) => Some((pair.b, pair.a, pair)),
                    (false, true) => Some((pair.a, pair.b, pair)),
                    _ => None,
                }
            })
            .filter(|(_, _, pair)| pair.inlier_joints >= MIN_PAIR_INLIERS)
            .collect();
        links.sort_by_key(|(_, _, pair)| std::cmp::Reverse(pair.inlier_joints));
        let next = links.iter().find_map(|&(c, p, pair)| {
            let p_pose = placement.cameras[p]?;
            let rotation = rotation_via(pair, &p_pose, c);
            locate(obs, &placement, c, p, pair, &rotation, thr_px[c]).map(|cam| (c, cam))
        });
        let Some((c, cam)) = next else { break };
        placement.cameras[c] = Some(cam);
        assign_camera(obs, &mut placement, c, thr_px[c], false);
        let linked: Vec<&PairModel> = pairs
            .iter()
            .filter(|q| {
                (q.a == c && placement.cameras[q.b].is_some())
                    || (q.b == c && placement.cameras[q.a].is_some())
            })
            .collect();
        for other in linked {
            add_pair_people(obs, &mut placement, other, thr_px);
        }
        for (k, &thr) in thr_px.iter().enumerate().take(n) {
            if placement.cameras[k].is_some() && k != c {
                assign_camera(obs, &mut placement, k, thr, false);
            }
        }
        let cams = placement.cameras.clone();
        for person in &mut placement.people {
            retriangulate(obs, &cams, person, thr_px.iter().cloned().fold(0.0, f64::max));
        }
        placement.people.retain(|p| p.views() >= 2);
    }
    Some(placement)
}

/// New people from a pair's matches whose poses belong to no one yet.
pub fn add_pair_people(
    obs: &Observations,
    placement: &mut Placement,
    pair: &PairModel,
    thr_px: &[f64],
) {
    let n = obs.cameras();
    let mut owned: HashSet<(usize, usize, usize)> = HashSet::new();
    for p in &placement.people {
        for (c, m) in p.members.iter().enumerate() {
            if let Some(m) = m {
                owned.insert((p.frame, c, *m));
            }
        }
    }
    let thr = thr_px[pair.a].max(thr_px[pair.b]);
    for m in &pair.matches {
        if owned.contains(&(m.frame, pair.a, m.pose_a))
            || owned.contains(&(m.frame, pair.b, m.pose_b))
        {
            continue;
        }
        let mut members = vec![None; n];
        members[pair.a] = Some(m.pose_a);
        members[pair.b] = Some(m.pose_b);
        let mut person = Person { frame: m.frame, members, joints: [None; JOINTS] };
        retriangulate(obs, &placement.cameras, &mut person, thr);
        if person.joints.iter().flatten().count() >= MIN_SHARED_JOINTS {
            placement.people.push(person);
        }
    }
}

/// The first pass of [`locate`] counts a guess's people within this many
/// inlier thresholds: the rotation chained through two pairs can be a degree
/// or two off (one person, noisy joints), which moves every reprojection by
/// tens of px, more than the threshold, before the pose is refitted.
/// Measured on `sweeppose eval calibration`: with 1 (no loose pass), Shelf
/// and the dome cut to 8 cameras, 3 people each, came out wrong (65° and
/// 68°); with 4, every rig that passes is right.
const LOOSE_FACTOR: f64 = 4.0;

/// Camera `c`'s pose by RANSAC over the people that the pair `(p, c)`'s
/// matches name: each guess is one person's joints, the centre from them with
/// the pair's rotation held (a linear solve), scored with a loose threshold;
/// the best guess's people then refit the whole pose (rotation too), scored
/// with the inlier threshold. `None` if fewer than two people agree.
fn locate(
    obs: &Observations,
    placement: &Placement,
    c: usize,
    p: usize,
    pair: &PairModel,
    rotation: &Matrix3<f64>,
    thr_px: f64,
) -> Option<CamPose> {
    // (person, pose of c) guesses.
    let mut owner = std::collections::HashMap::new();
    for (i, person) in placement.people.iter().enumerate() {
        if let Some(m) = person.members[p] {
            owner.insert((person.frame, m), i);
        }
    }
    let guesses: Vec<(usize, usize)> = pair
        .matches
        .iter()
        .filter_map(|m| {
            let (pose_p, pose_c) =
                if pair.a == p { (m.pose_a, m.pose_b) } else { (m.pose_b, m.pose_a) };
            owner.get(&(m.frame, pose_p)).map(|&i| (i, pose_c))
        })
        .collect();
    if guesses.len() < 3 {
        return None;
    }
    let correspondences = |subset: &[(usize, usize)], cam: Option<&CamPose>| {
        let mut out = Vec::new();
        for &(i, k) in subset {
            let person = &placement.people[i];
            let pose = &obs.poses[person.frame][c][k];
            for j in 0..JOINTS {
                if let Some(x) = person.joints[j].filter(|_| pose.weight[j] > 0.0) {
                    let robust = cam.map_or(1.0, |cam| {
                        cauchy(cam.error_px(&x, &pose.rays[j], obs.focal_px[c]), thr_px)
                    });
                    out.push((x, pose.rays[j], pose.weight[j] * robust));
                }
            }
        }
        out
    };
    // A person triangulated by cameras that see them small reprojects into a
    // camera that sees them large (nearer) with its error magnified in px by
    // about the ratio of the two sizes: a guess's threshold grows with it.
    let magnification: Vec<f64> = guesses
        .iter()
        .map(|&(i, k)| {
            let person = &placement.people[i];
            let source = person
                .members
                .iter()
                .enumerate()
                .filter_map(|(m, pose)| {
                    Some(obs.poses[person.frame][m][(*pose)?].extent() * obs.focal_px[m])
                })
                .fold(0.0, f64::max);
            let here = obs.poses[person.frame][c][k].extent() * obs.focal_px[c];
            if source > 0.0 { (here / source).max(1.0) } else { 1.0 }
        })
        .collect();
    let cost = |cam: &CamPose, thr: f64| -> (f64, Vec<(usize, usize)>) {
        let mut total = 0.0;
        let mut inliers = Vec::new();
        for (&(i, k), &m) in guesses.iter().zip(&magnification) {
            let e = pose_error(obs, cam, c, &placement.people[i], k).unwrap_or(f64::INFINITY);
            total += (e / m).min(thr);
            if e < thr * m {
                inliers.push((i, k));
            }
        }
        (total, inliers)
    };
    let loose = LOOSE_FACTOR * thr_px;
    let stride = (guesses.len() / 300).max(1);
    // (score, pose, inlier (person, pose) pairs)
    type Best = (f64, CamPose, Vec<(usize, usize)>);
    let mut best: Option<Best> = None;
    for g in guesses.iter().step_by(stride) {
        let Some(center) =
            center_from_rays(rotation, &correspondences(std::slice::from_ref(g), None))
        else {
            continue;
        };
        let cam = CamPose { rotation: *rotation, center };
        let (score, inliers) = cost(&cam, loose);
        if best.as_ref().is_none_or(|b| score < b.0) {
            best = Some((score, cam, inliers));
        }
    }
    let (_, mut cam, mut inliers) = best?;
    for _ in 0..3 {
        if inliers.len() < 2 {
            break;
        }
        cam = resect_points(cam, obs.focal_px[c], correspondences(&inliers, Some(&cam)));
        inliers = cost(&cam, thr_px).1;
    }
    (inliers.len() >= 2).then_some(cam)
}
