//! Limb lengths held constant over a track (see [`super`]'s doc): a
//! person's bones do not change length, triangulated ones do by
//! centimetres, which OpenSim's rigid segments must absorb.

use nalgebra::Point3;

use crate::pose::Frame3d;
use crate::skeleton::coco;

/// The limbs whose lengths are held, in chain order (parent first), so that
/// a child is placed after its parent has moved.
const CHAINS: [(usize, usize); 8] = [
    (coco::LEFT_HIP, coco::LEFT_KNEE),
    (coco::LEFT_KNEE, coco::LEFT_ANKLE),
    (coco::RIGHT_HIP, coco::RIGHT_KNEE),
    (coco::RIGHT_KNEE, coco::RIGHT_ANKLE),
    (coco::LEFT_SHOULDER, coco::LEFT_ELBOW),
    (coco::LEFT_ELBOW, coco::LEFT_WRIST),
    (coco::RIGHT_SHOULDER, coco::RIGHT_ELBOW),
    (coco::RIGHT_ELBOW, coco::RIGHT_WRIST),
];

/// Sets each frame's limbs of one track (its `(frame, pose)` members) to the
/// track's median lengths; see the module doc.
pub(super) fn hold_limb_lengths(frames: &mut [Frame3d], members: &[(usize, usize)]) {
    let at = |k: &crate::pose::Keypoint3d| (k.confidence > 0.0).then(|| Point3::new(k.x, k.y, k.z));
    let lengths: Vec<Option<f64>> = CHAINS
        .iter()
        .map(|&(a, b)| {
            let mut l: Vec<f64> = members
                .iter()
                .filter_map(|&(f, p)| {
                    let k = &frames[f].poses[p].keypoints;
                    Some((at(&k[b])? - at(&k[a])?).norm())
                })
                .collect();
            if l.is_empty() {
                return None;
            }
            let mid = l.len() / 2;
            Some(*l.select_nth_unstable_by(mid, f64::total_cmp).1)
        })
        .collect();
    for &(f, p) in members {
        let k = &mut frames[f].poses[p].keypoints;
        // Where each joint was before this frame's limbs moved: a child
        // keeps its own direction from its parent's old place.
        let before: Vec<Option<Point3<f64>>> = k.iter().map(at).collect();
        for (&(a, b), len) in CHAINS.iter().zip(&lengths) {
            let (Some(len), Some(pa), Some(pb), Some(na)) = (len, before[a], before[b], at(&k[a]))
            else {
                continue;
            };
            let dir = pb - pa;
            if dir.norm() > 1e-9 {
                let nb = na + dir.normalize() * *len;
                (k[b].x, k[b].y, k[b].z) = (nb.x, nb.y, nb.z);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{Keypoint3d, Pose3d};
    use crate::test_support::shelf_people;

    #[test]
    fn limb_lengths_are_held_at_the_tracks_median() {
        let person = shelf_people()[0];
        let pose = Pose3d {
            keypoints: person
                .iter()
                .map(|p| Keypoint3d { x: p.x, y: p.y, z: p.z, confidence: 0.9 })
                .collect(),
            score: 0.9,
            track_id: Some(1),
        };
        let mut frames: Vec<Frame3d> =
            (0..31).map(|f| Frame3d { number: f, poses: vec![pose.clone()] }).collect();
        // Frame 7's left shin is 80 mm too long, along its own direction.
        let (knee, ankle) = (person[coco::LEFT_KNEE], person[coco::LEFT_ANKLE]);
        let long = ankle + (ankle - knee).normalize() * 80.0;
        let k = &mut frames[7].poses[0].keypoints[coco::LEFT_ANKLE];
        (k.x, k.y, k.z) = (long.x, long.y, long.z);
        let members: Vec<(usize, usize)> = (0..frames.len()).map(|f| (f, 0)).collect();
        hold_limb_lengths(&mut frames, &members);
        let a = &frames[7].poses[0].keypoints[coco::LEFT_ANKLE];
        let moved_back = (Point3::new(a.x, a.y, a.z) - ankle).norm();
        assert!(moved_back < 1e-9, "ankle {moved_back} mm from the truth");
        assert_eq!(frames[3].poses[0], pose, "a frame of the median lengths is left as it was");
    }
}
