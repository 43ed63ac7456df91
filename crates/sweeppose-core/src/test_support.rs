//! Test helpers shared by the tests of every crate of the workspace (not part
//! of the API).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point3};

use crate::camera::{Camera, Distortion};
use crate::rig::Rig;
use crate::synth::figure::Figure;

/// The repository's root (this crate sits at `crates/sweeppose-core`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file under `../shared/data`, or `None` (with a note) where it is absent:
/// a user's clone has no shared data, and its tests skip instead of failing.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let p = repo_root().join("../shared/data").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found (../shared/data is absent)", p.display());
        None
    }
}

/// A file of the repository's own fixtures under `tests/data`.
pub fn fixture(rel: &str) -> PathBuf {
    repo_root().join("tests/data").join(rel)
}

/// Every camera's exact detection of every one of `people` (any joint set,
/// world mm), in that order, each joint at `confidence`: `[camera][person]`.
pub fn exact_views<P: AsRef<[Point3<f64>]>>(
    rig: &Rig,
    people: &[P],
    confidence: f64,
) -> Vec<Vec<crate::pose::Pose2d>> {
    rig.cameras
        .iter()
        .map(|cam| {
            people
                .iter()
                .map(|joints| crate::pose::Pose2d {
                    keypoints: joints
                        .as_ref()
                        .iter()
                        .map(|x| {
                            let q = cam.project(x).pixel;
                            crate::pose::Keypoint2d::from_raw(q.x, q.y, confidence)
                        })
                        .collect(),
                })
                .collect()
        })
        .collect()
}

/// Three standing people in the Shelf rig's floor area (COCO-17, world mm).
pub fn shelf_people() -> Vec<[Point3<f64>; 17]> {
    vec![
        Figure::standing(-500.0, -800.0, 0.4).joints(),
        Figure { arm_raise: 1.2, stride: -0.3, ..Figure::standing(800.0, 700.0, 2.5) }.joints(),
        Figure { height_mm: 1600.0, ..Figure::standing(1600.0, -1000.0, -1.3) }.joints(),
    ]
}

/// The Shelf rig (5 cameras) of `tests/data/calibration_shelf.json`, as the
/// VoxelPose reader of `sweeppose-io` gives it (a test there checks that the
/// two agree), so that the core's tests need no reader.
pub fn shelf_rig() -> Rig {
    type Row = (&'static str, [u32; 2], [f64; 5], [f64; 5], [f64; 9], [f64; 3]);
    // name, size, (fx, fy, cx, cy, skew), (k1, k2, k3, p1, p2), R (rows), C (mm):
    // printed from the reader's rig with `{:?}`, so every value round-trips.
    let rows: [Row; 5] = [
        (
            "0",
            [1032, 776],
            [1063.512085, 1071.863647, 511.738251, 350.088287, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [
                0.6509772092654172,
                -0.7587169232001305,
                0.024027140211370923,
                -0.01886203670862205,
                -0.047809847906227915,
                -0.9986783476246923,
                0.7588628970955239,
                0.6496636428898509,
                -0.04543406782225408,
            ],
            [-1586.4496077989998, -2109.46905869, 1104.209800652],
        ),
        (
            "1",
            [1032, 776],
            [1097.697754, 1086.668457, 521.652161, 376.587067, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -0.016770866809527718,
                -0.9998353681783774,
                0.006926367451056292,
                -0.029434843289096808,
                -0.00643063383766479,
                -0.9995460154234987,
                0.9994259992750858,
                -0.016967129635145732,
                -0.02932215007363491,
            ],
            [-3512.391424833, 311.47771461800005, 964.5481307480001],
        ),
        (
            "2",
            [1032, 776],
            [1130.065552, 1112.470337, 566.884338, 375.212708, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -0.7899860779119109,
                -0.6105270352822334,
                0.05638027930795286,
                -0.3704127508009344,
                0.4019620032643498,
                -0.8373893610357108,
                0.4885861139547877,
                -0.6824099113591463,
                -0.5436913850056495,
            ],
            [-1420.944211509, 2546.574076866, 2688.8728944060003],
        ),
        (
            "3",
            [1032, 776],
            [1056.162598, 1059.639648, 552.43573, 393.180389, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -0.9705681762494491,
                0.23564739366778276,
                -0.04967616238598821,
                0.09762977656201119,
                0.19643808375585517,
                -0.9756436367746062,
                -0.22014959000704468,
                -0.9517785378479118,
                -0.21366275508806273,
            ],
            [963.489306486, 3408.674914882, 1422.035001899],
        ),
        (
            "4",
            [1032, 776],
            [1089.654175, 1080.99939, 498.32962, 359.514832, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [
                -0.19410904575331617,
                0.9805545153231701,
                -0.028888074288214285,
                0.23304504950439692,
                0.017488091171684872,
                -0.9723086812163433,
                -0.9528964703776743,
                -0.19546613299115312,
                -0.23190797225463083,
            ],
            [3832.020978729, 273.55271850000014, 1439.4616998990002],
        ),
    ];
    let cameras = rows
        .iter()
        .map(|(name, [width, height], [fx, fy, cx, cy, skew], [k1, k2, k3, p1, p2], r, c)| Camera {
            name: name.to_string(),
            width: *width,
            height: *height,
            fx: *fx,
            fy: *fy,
            cx: *cx,
            cy: *cy,
            skew: *skew,
            distortion: Distortion::BrownConrady { k1: *k1, k2: *k2, k3: *k3, p1: *p1, p2: *p2 },
            rotation: Matrix3::from_row_slice(r),
            center: Point3::new(c[0], c[1], c[2]),
        })
        .collect();
    Rig::new(cameras)
}

/// A Shelf camera moved to `yaw_deg` on a ring of radius 4 m, 1.5 m up,
/// looking at the ring's middle (named by its yaw).
pub fn ring_camera(yaw_deg: f64) -> Camera {
    use nalgebra::Vector3;
    let a = yaw_deg.to_radians();
    let center = Point3::new(4000.0 * a.cos(), 4000.0 * a.sin(), 1500.0);
    let z = (-center.coords).normalize();
    let x = z.cross(&Vector3::z()).normalize();
    let y = z.cross(&x);
    let mut cam = shelf_rig().cameras[0].clone();
    cam.name = format!("{yaw_deg}");
    cam.center = center;
    cam.rotation = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    cam
}

/// A rig of identical cameras with these names (1000 x 1000 px, f = 1000 px,
/// 3 m behind the origin), for tests that need cameras but not geometry.
pub fn rig_of(names: &[&str]) -> Rig {
    Rig::new(
        names
            .iter()
            .map(|n| Camera {
                name: n.to_string(),
                width: 1000,
                height: 1000,
                fx: 1000.0,
                fy: 1000.0,
                cx: 500.0,
                cy: 500.0,
                skew: 0.0,
                distortion: Distortion::NONE,
                rotation: Matrix3::identity(),
                center: Point3::new(0.0, 0.0, -3000.0),
            })
            .collect(),
    )
}
