//! BVH (Biovision hierarchy) reader, forward kinematics, and the joint-name
//! conventions that map a BVH skeleton to COCO-17.
//!
//! Wire format:
//! ```text
//! HIERARCHY
//! ROOT <name> { OFFSET x y z  CHANNELS n <ch>...  (JOINT <name> {...} | End Site { OFFSET x y z })* }
//! MOTION
//! Frames: <n>
//! Frame Time: <seconds>
//! <one line per frame: every joint's channel values, in hierarchy order>
//! ```
//! Channels are `Xposition Yposition Zposition Xrotation Yrotation Zrotation`
//! in any order and number per joint; every joint's own CHANNELS line is
//! read. Rotations are degrees, composed in the listed order as intrinsic
//! rotations: `Zrotation Xrotation Yrotation` gives R = Rz·Rx·Ry (column
//! vectors). A joint's local translation is its OFFSET, except that a
//! position channel **replaces** that component of the OFFSET: Bandai's
//! non-root joints carry position channels equal to their OFFSET, so adding
//! them would double every bone (checked on `dataset-1_run_normal_001.bvh`:
//! `Spine` OFFSET 15.7357 0 0, channels 15.7357 ≈0 ≈0). Every root in the
//! data has OFFSET 0, where both readings agree.
//! World: `R_j = R_parent·R_local`, `p_j = p_parent + R_parent·t_j`.
//! Line endings may be LF, CRLF or mixed; tokens are split on any whitespace.
//!
//! Axes: the files are Y up, right-handed, with the rest pose's left on +X
//! and toes on +Z; output is z up via `(x, y, z) ↦ (x, −z, y)` (a rotation,
//! so left stays left; the person faces −y at rest).
//!
//! Units and first frames, per convention (see [`CONVENTIONS`] and
//! `docs/mocap.md`): cgspeed MotionBuilder- and 3dsMax-friendly files are in
//! CMU ASF units (inches × 0.45: 25.4/0.45 = 56.444 mm per unit); Daz-friendly
//! files are a fixed figure in ≈ cm (10 mm per unit; the root translation
//! was rescaled to that figure, so this is a figure scale, not the actor's);
//! Perfume and Bandai are cm. MotionBuilder and Daz files begin with an added
//! T-pose frame, and Perfume with a reference pose at the origin: that frame
//! is dropped. The data are not moved: every convention has its floor at
//! z ≈ 0 with the ankles 75–140 mm above it (median), like the release's
//! pool (see `docs/mocap.md` for the measured levels).

use super::{Motion, coco_from_body, yup_to_zup_mm};
use crate::{ReadError, read_text};
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// One channel of a joint: a translation or a rotation about an axis (0 x,
/// 1 y, 2 z).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Position(usize),
    Rotation(usize),
}

impl Channel {
    fn parse(s: &str) -> Option<Channel> {
        let lower = s.to_ascii_lowercase();
        let axis = match lower.as_bytes().first()? {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return None,
        };
        match &lower[1..] {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

/// One joint of the hierarchy. Joints are stored parents first (file order).
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: Vector3<f64>,
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame's values.
    pub first_channel: usize,
    /// The End Site offset, for joints that have one.
    pub end_site: Option<Vector3<f64>>,
}

/// A parsed BVH file, in its own units and axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub joints: Vec<Joint>,
    /// Seconds per frame from the header.
    pub frame_time: f64,
    /// Channel values per frame.
    pub frames: Vec<Vec<f64>>,
}

/// World position and rotation of one joint, source units and axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPose {
    pub position: Vector3<f64>,
    pub rotation: Matrix3<f64>,
}

impl Bvh {
    /// Number of channel values per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The index of the joint called `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Forward kinematics of frame `frame` (0-based), `None` past the end.
    pub fn pose(&self, frame: usize) -> Option<Vec<JointPose>> {
        self.frames.get(frame).map(|v| self.fk(Some(v)))
    }

    /// The rest pose: every joint at its OFFSET with no rotation.
    pub fn rest_pose(&self) -> Vec<JointPose> {
        self.fk(None)
    }

    /// End Site position of joint `j` in a pose.
    pub fn end_site(&self, pose: &[JointPose], j: usize) -> Option<Vector3<f64>> {
        let e = self.joints[j].end_site?;
        Some(pose[j].position + pose[j].rotation * e)
    }

    fn fk(&self, values: Option<&[f64]>) -> Vec<JointPose> {
        let mut out: Vec<JointPose> = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let mut t = j.offset;
            let mut r = Matrix3::identity();
            if let Some(values) = values {
                for (k, ch) in j.channels.iter().enumerate() {
                    let v = values[j.first_channel + k];
                    match *ch {
                        Channel::Position(a) => t[a] = v,
                        Channel::Rotation(a) => r *= axis_rotation(a, v.to_radians()),
                    }
                }
            }
            let pose = match j.parent {
                None => JointPose { position: t, rotation: r },
                Some(p) => {
                    let pp = out[p];
                    JointPose { position: pp.position + pp.rotation * t, rotation: pp.rotation * r }
                }
            };
            out.push(pose);
        }
        out
    }
}

/// Rotation by `angle` radians about axis 0 (x), 1 (y) or 2 (z).
pub(crate) fn axis_rotation(axis: usize, angle: f64) -> Matrix3<f64> {
    let a = match axis {
        0 => Vector3::x_axis(),
        1 => Vector3::y_axis(),
        _ => Vector3::z_axis(),
    };
    *Rotation3::from_axis_angle(&a, angle).matrix()
}

/// A token with its 1-based line number.
struct Tokens<'a> {
    toks: Vec<(&'a str, usize)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<(&'a str, usize)> {
        let t = self.toks.get(self.pos).copied();
        if let Some((_, l)) = t {
            self.pos += 1;
            self.last_line = l;
        }
        t
    }
}

struct Parser<'p, 'a> {
    path: &'p Path,
    toks: Tokens<'a>,
}

impl<'a> Parser<'_, 'a> {
    fn err(&self, line: usize, msg: impl Into<String>) -> ReadError {
        ReadError::format(self.path, format!("line {line}"), msg)
    }

    fn expect_any(&mut self, what: &str, inside: &str) -> Result<(&'a str, usize), ReadError> {
        let line = self.toks.last_line;
        self.toks.next().ok_or_else(|| {
            self.err(
                line,
                format!(
                    "hierarchy ends early: expected {what} in {inside} (missing '}}' or MOTION)"
                ),
            )
        })
    }

    fn expect(&mut self, want: &str, inside: &str) -> Result<usize, ReadError> {
        let (t, l) = self.expect_any(&format!("'{want}'"), inside)?;
        if t.eq_ignore_ascii_case(want) {
            Ok(l)
        } else {
            Err(self.err(l, format!("expected '{want}' in {inside}, found '{t}'")))
        }
    }

    fn number(&mut self, what: &str, inside: &str) -> Result<f64, ReadError> {
        let (t, l) = self.expect_any(what, inside)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(_) => Err(self.err(l, format!("{what} of {inside} is not finite: '{t}'"))),
            Err(_) => Err(self.err(l, format!("{what} of {inside} is not a number: '{t}'"))),
        }
    }

    fn offset(&mut self, inside: &str) -> Result<Vector3<f64>, ReadError> {
        self.expect("OFFSET", inside)?;
        let x = self.number("OFFSET x", inside)?;
        let y = self.number("OFFSET y", inside)?;
        let z = self.number("OFFSET z", inside)?;
        Ok(Vector3::new(x, y, z))
    }

    /// Parses one joint body after its name; `joints` gets it and its
    /// descendants, parents first.
    fn joint(
        &mut self,
        name: &str,
        parent: Option<usize>,
        depth: usize,
        joints: &mut Vec<Joint>,
        next_channel: &mut usize,
    ) -> Result<(), ReadError> {
        let inside = format!("joint '{name}'");
        // Real skeletons are ~10 deep; a limit keeps hostile files from
        // exhausting the stack.
        if depth > MAX_DEPTH {
            let line = self.toks.last_line;
            return Err(
                self.err(line, format!("{inside} is nested deeper than {MAX_DEPTH} joints"))
            );
        }
        self.expect("{", &inside)?;
        let offset = self.offset(&inside)?;
        let l = self.expect("CHANNELS", &inside)?;
        let n = self.number("channel count", &inside)?;
        if n < 0.0 || n.fract() != 0.0 || n > 6.0 {
            return Err(self.err(l, format!("{inside} has channel count {n}, expected 0..6")));
        }
        let mut channels = Vec::new();
        for _ in 0..n as usize {
            let (t, l) = self.expect_any("a channel name", &inside)?;
            let ch = Channel::parse(t).ok_or_else(|| {
                self.err(
                    l,
                    format!(
                        "{inside}: '{t}' is not a channel name (CHANNELS {n} lists fewer names?)"
                    ),
                )
            })?;
            if channels.contains(&ch) {
                return Err(self.err(l, format!("{inside}: channel '{t}' listed twice")));
            }
            channels.push(ch);
        }
        let me = joints.len();
        let count = channels.len();
        joints.push(Joint {
            name: name.to_string(),
            parent,
            offset,
            channels,
            first_channel: *next_channel,
            end_site: None,
        });
        *next_channel += count;
        loop {
            let (t, l) = self.expect_any("JOINT, End Site or '}'", &inside)?;
            match t {
                "}" => return Ok(()),
                "JOINT" => {
                    let (child, _) = self.expect_any("a joint name", &inside)?;
                    if joints.iter().any(|j| j.name == child) {
                        return Err(self.err(l, format!("joint name '{child}' used twice")));
                    }
                    self.joint(child, Some(me), depth + 1, joints, next_channel)?;
                }
                "End" => {
                    self.expect("Site", &inside)?;
                    let site = format!("the End Site of {inside}");
                    self.expect("{", &site)?;
                    let e = self.offset(&site)?;
                    self.expect("}", &site)?;
                    joints[me].end_site = Some(e);
                }
                other => {
                    return Err(self.err(
                        l,
                        format!("expected JOINT, End Site or '}}' in {inside}, found '{other}'"),
                    ));
                }
            }
        }
    }
}

/// Deepest joint nesting accepted.
const MAX_DEPTH: usize = 256;

/// Value after a `Frames:` / `Frame Time:` label, however spaced.
fn header_value<'a>(line: &'a str, label: &str) -> Option<&'a str> {
    let words: Vec<&str> = label.split(' ').collect();
    let mut rest = line.trim_start();
    for w in words {
        rest = rest.strip_prefix(w)?.trim_start();
    }
    Some(rest.strip_prefix(':')?.trim())
}

/// Parses the hierarchy (the tokens before `MOTION`): the joints, parents
/// first, with their channels numbered in file order.
fn parse_hierarchy(path: &Path, header: &[&str]) -> Result<Vec<Joint>, ReadError> {
    let toks: Vec<(&str, usize)> = header
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (t, i + 1)))
        .collect();
    let mut p = Parser { path, toks: Tokens { toks, pos: 0, last_line: 1 } };
    p.expect("HIERARCHY", "the file header")?;
    let mut joints = Vec::new();
    let mut next_channel = 0;
    p.expect("ROOT", "the hierarchy")?;
    let (root, _) = p.expect_any("the root's name", "the hierarchy")?;
    p.joint(root, None, 0, &mut joints, &mut next_channel)?;
    if let Some((t, l)) = p.toks.next() {
        return Err(p.err(
            l,
            format!("unexpected '{t}' after the root joint (only one ROOT is supported)"),
        ));
    }
    Ok(joints)
}

/// The two lines after `MOTION`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MotionHeader {
    frames: usize,
    /// 1-based line of `Frames:`.
    frames_line: usize,
    frame_time: f64,
    /// Index (0-based) of the first line after the header.
    data_start: usize,
}

/// Reads `Frames:` and `Frame Time:` from the lines after `lines[motion_at]`
/// (blank lines between are skipped).
fn parse_motion_header(
    path: &Path,
    lines: &[&str],
    motion_at: usize,
) -> Result<MotionHeader, ReadError> {
    let mut at = motion_at + 1;
    let mut header = |label: &str| -> Result<(&str, usize), ReadError> {
        while at < lines.len() && lines[at].trim().is_empty() {
            at += 1;
        }
        let line = at + 1;
        let v = lines.get(at).and_then(|l| header_value(l, label)).ok_or_else(|| {
            ReadError::format(path, format!("line {line}"), format!("expected '{label}:'"))
        })?;
        at += 1;
        Ok((v, line))
    };
    let (n, frames_line) = header("Frames")?;
    let frames: usize = n.parse().map_err(|_| {
        ReadError::format(
            path,
            format!("line {frames_line}"),
            format!("frame count '{n}' is not a whole number"),
        )
    })?;
    let (ft, ft_line) = header("Frame Time")?;
    let frame_time: f64 =
        ft.parse().ok().filter(|v: &f64| v.is_finite() && *v > 0.0).ok_or_else(|| {
            ReadError::format(
                path,
                format!("line {ft_line}"),
                format!("frame time '{ft}' is not a positive number"),
            )
        })?;
    Ok(MotionHeader { frames, frames_line, frame_time, data_start: at })
}

/// The values of one frame line (`line_no` 1-based, frame `f` from 1): one
/// finite number per channel of `joints`.
fn parse_frame_line(
    path: &Path,
    joints: &[Joint],
    width: usize,
    line: &str,
    line_no: usize,
    f: usize,
) -> Result<Vec<f64>, ReadError> {
    let place = || format!("line {line_no} (frame {f})");
    let mut values = Vec::with_capacity(width);
    for (k, t) in line.split_whitespace().enumerate() {
        let what = || {
            // Name the joint and channel the value belongs to.
            match joints
                .iter()
                .find(|j| k >= j.first_channel && k < j.first_channel + j.channels.len())
            {
                Some(j) => format!("value {} (joint '{}')", k + 1, j.name),
                None => format!("value {}", k + 1),
            }
        };
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => values.push(v),
            Ok(_) => {
                return Err(ReadError::format(
                    path,
                    place(),
                    format!("{} is not finite: '{t}'", what()),
                ));
            }
            Err(_) => {
                return Err(ReadError::format(
                    path,
                    place(),
                    format!("{} is not a number: '{t}'", what()),
                ));
            }
        }
    }
    if values.len() != width {
        return Err(ReadError::format(
            path,
            place(),
            format!("{} values, but the hierarchy has {width} channels", values.len()),
        ));
    }
    Ok(values)
}

/// Parses BVH text; `path` is only used in errors.
pub fn parse(path: &Path, text: &str) -> Result<Bvh, ReadError> {
    let lines: Vec<&str> = text.lines().collect();
    let motion_at = lines
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("MOTION"))
        .ok_or_else(|| ReadError::format(path, "whole file", "no MOTION line"))?;
    let joints = parse_hierarchy(path, &lines[..motion_at])?;
    let header = parse_motion_header(path, &lines, motion_at)?;
    let width = joints.iter().map(|j| j.channels.len()).sum();
    // `Frames:` is a claim: reserve no more than the lines that follow.
    let mut frames =
        Vec::with_capacity(header.frames.min(lines.len().saturating_sub(header.data_start)));
    for (i, line) in lines.iter().enumerate().skip(header.data_start) {
        if line.trim().is_empty() {
            continue;
        }
        frames.push(parse_frame_line(path, &joints, width, line, i + 1, frames.len() + 1)?);
    }
    if frames.len() != header.frames {
        return Err(ReadError::format(
            path,
            format!("line {}", header.frames_line),
            format!("header says {} frames, the file has {}", header.frames, frames.len()),
        ));
    }
    Ok(Bvh { joints, frame_time: header.frame_time, frames })
}

/// How one family of BVH files names its joints, and its units.
#[derive(Debug, Clone, Copy)]
pub struct Convention {
    /// Written into [`Motion::source`].
    pub name: &'static str,
    /// Joints that tell this convention apart from the others.
    pub signature: &'static [&'static str],
    /// The joints whose origins are COCO-17 joints 5..16 (shoulders, elbows,
    /// wrists, hips, knees, ankles, left before right).
    pub body: [&'static str; 12],
    /// Neck base and head joint, for [`super::face_from_head`].
    pub neck: &'static str,
    pub head: &'static str,
    /// Millimetres per file unit.
    pub mm_per_unit: f64,
    /// Frame 1 is not motion (an added T-pose or a reference pose).
    pub drop_first_frame: bool,
    /// A conversion of the CMU database (file stems `<subject>_<trial>`).
    pub cmu: bool,
}

/// CMU ASF units: inches scaled by `length 0.45`.
pub const ASF_MM_PER_UNIT: f64 = 25.4 / 0.45;

/// The conventions known, tried in this order (the first whose joints are
/// all present wins; signatures keep look-alikes apart: 3dsMax and Perfume
/// both call the upper arm `LeftShoulder`, which is MotionBuilder's clavicle).
pub const CONVENTIONS: [Convention; 6] = [
    Convention {
        name: "cgspeed MotionBuilder-friendly BVH (CMU)",
        signature: &["LHipJoint", "Neck1", "LeftUpLeg"],
        body: [
            "LeftArm",
            "RightArm",
            "LeftForeArm",
            "RightForeArm",
            "LeftHand",
            "RightHand",
            "LeftUpLeg",
            "RightUpLeg",
            "LeftLeg",
            "RightLeg",
            "LeftFoot",
            "RightFoot",
        ],
        neck: "Neck",
        head: "Head",
        mm_per_unit: ASF_MM_PER_UNIT,
        drop_first_frame: true,
        cmu: true,
    },
    Convention {
        name: "cgspeed 3dsMax-friendly BVH (CMU)",
        signature: &["LHipJoint", "lowerneck", "LeftCollar"],
        body: [
            "LeftShoulder",
            "RightShoulder",
            "LeftElbow",
            "RightElbow",
            "LeftWrist",
            "RightWrist",
            "LeftHip",
            "RightHip",
            "LeftKnee",
            "RightKnee",
            "LeftAnkle",
            "RightAnkle",
        ],
        neck: "lowerneck",
        head: "Head",
        mm_per_unit: ASF_MM_PER_UNIT,
        drop_first_frame: false,
        cmu: true,
    },
    Convention {
        name: "cgspeed Daz-friendly BVH (CMU)",
        signature: &["hip", "abdomen", "lButtock"],
        body: [
            "lShldr", "rShldr", "lForeArm", "rForeArm", "lHand", "rHand", "lThigh", "rThigh",
            "lShin", "rShin", "lFoot", "rFoot",
        ],
        neck: "neck",
        head: "head",
        mm_per_unit: 10.0,
        drop_first_frame: true,
        cmu: true,
    },
    Convention {
        name: "Perfume BVH",
        signature: &["Chest4", "LeftCollar"],
        body: [
            "LeftShoulder",
            "RightShoulder",
            "LeftElbow",
            "RightElbow",
            "LeftWrist",
            "RightWrist",
            "LeftHip",
            "RightHip",
            "LeftKnee",
            "RightKnee",
            "LeftAnkle",
            "RightAnkle",
        ],
        neck: "Neck",
        head: "Head",
        mm_per_unit: 10.0,
        drop_first_frame: true,
        cmu: false,
    },
    Convention {
        name: "Bandai Namco Research Motion Dataset BVH",
        signature: &["joint_Root"],
        body: [
            "UpperArm_L",
            "UpperArm_R",
            "LowerArm_L",
            "LowerArm_R",
            "Hand_L",
            "Hand_R",
            "UpperLeg_L",
            "UpperLeg_R",
            "LowerLeg_L",
            "LowerLeg_R",
            "Foot_L",
            "Foot_R",
        ],
        neck: "Neck",
        head: "Head",
        mm_per_unit: 10.0,
        drop_first_frame: false,
        cmu: false,
    },
    // BVH files that keep the CMU ASF bone names (a joint's origin is the end
    // of its parent bone). None is in the data; the units are assumed to be
    // the ASF's and frame 1 is kept.
    Convention {
        name: "BVH with CMU ASF bone names",
        signature: &["lhipjoint"],
        body: [
            "lhumerus", "rhumerus", "lradius", "rradius", "lwrist", "rwrist", "lfemur", "rfemur",
            "ltibia", "rtibia", "lfoot", "rfoot",
        ],
        neck: "lowerneck",
        head: "head",
        mm_per_unit: ASF_MM_PER_UNIT,
        drop_first_frame: false,
        cmu: true,
    },
];

impl Convention {
    fn required(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.signature
            .iter()
            .copied()
            .chain(self.body.iter().copied())
            .chain([self.neck, self.head])
    }
}

/// The convention of a parsed file, or an error listing, per convention,
/// the joints the file lacks.
pub fn recognise(path: &Path, bvh: &Bvh) -> Result<&'static Convention, ReadError> {
    let names: HashMap<&str, usize> =
        bvh.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
    let mut report = Vec::new();
    for c in &CONVENTIONS {
        let mut missing: Vec<&str> = c.required().filter(|n| !names.contains_key(n)).collect();
        if missing.is_empty() {
            return Ok(c);
        }
        missing.dedup();
        report.push(format!("{} lacks {}", c.name, missing.join(", ")));
    }
    Err(ReadError::format(
        path,
        "HIERARCHY",
        format!("joint names match no known convention: {}", report.join("; ")),
    ))
}

/// COCO-17 of one posed skeleton, given the convention's joint indices.
fn coco_frame(pose: &[JointPose], idx: &ConventionIndices, mm: f64) -> [Point3<f64>; 17] {
    let body: [Point3<f64>; 12] =
        std::array::from_fn(|k| yup_to_zup_mm(&pose[idx.body[k]].position, mm));
    let neck = yup_to_zup_mm(&pose[idx.neck].position, mm);
    let head = yup_to_zup_mm(&pose[idx.head].position, mm);
    coco_from_body(&body, &neck, &head)
}

struct ConventionIndices {
    body: [usize; 12],
    neck: usize,
    head: usize,
}

fn indices(bvh: &Bvh, c: &Convention) -> Option<ConventionIndices> {
    let mut body = [0; 12];
    for (b, n) in body.iter_mut().zip(c.body) {
        *b = bvh.joint(n)?;
    }
    Some(ConventionIndices { body, neck: bvh.joint(c.neck)?, head: bvh.joint(c.head)? })
}

/// Turns a parsed file into COCO-17 z-up mm, with the convention's scale and
/// first-frame rule.
pub fn to_motion(path: &Path, bvh: &Bvh) -> Result<Motion, ReadError> {
    let c = recognise(path, bvh)?;
    let idx = indices(bvh, c)
        .ok_or_else(|| ReadError::format(path, "HIERARCHY", "joint lookup failed"))?;
    let skip = usize::from(c.drop_first_frame);
    let frames = bvh.frames[skip.min(bvh.frames.len())..]
        .iter()
        .map(|values| coco_frame(&bvh.fk(Some(values)), &idx, c.mm_per_unit))
        .collect();
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let mut source = c.name.to_string();
    if c.drop_first_frame {
        source.push_str(", frame 1 dropped");
    }
    let mut fps = header_fps(bvh.frame_time);
    if c.cmu
        && let Some(subject) = cmu_60fps_subject(&name)
    {
        fps = 60.0;
        source.push_str(&format!(
            ", 60 fps (CMU subject {subject} was captured at 60 fps; the header says {:.0})",
            header_fps(bvh.frame_time)
        ));
    }
    Ok(Motion::all_valid(name, fps, frames, source))
}

/// Frames per second from a header frame time. Headers round the time
/// (`.0083333`, `0.0333333`), so a rate within 0.01 of a whole number is
/// taken to be that number.
fn header_fps(frame_time: f64) -> f64 {
    let fps = 1.0 / frame_time;
    if (fps - fps.round()).abs() < 0.01 { fps.round() } else { fps }
}

/// CMU subjects captured at 60 fps whose cgspeed BVH headers still say 120
/// (the data README, from CMU's listing; subject 136 is only partly 60 fps
/// and is left out). `name` is a file stem like `60_01`.
fn cmu_60fps_subject(name: &str) -> Option<u32> {
    const SUBJECTS: [u32; 14] = [33, 34, 42, 60, 61, 62, 74, 75, 77, 79, 80, 87, 88, 89];
    let (subject, trial) = name.split_once('_')?;
    if trial.is_empty() || !trial.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let s: u32 = subject.parse().ok()?;
    SUBJECTS.contains(&s).then_some(s)
}

/// Reads a BVH file into COCO-17 poses.
pub fn read(path: &Path) -> Result<Motion, ReadError> {
    let text = read_text(path)?;
    let bvh = parse(path, &text)?;
    to_motion(path, &bvh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::test_util::{shared, write_tmp};
    use sweeppose_core::skeleton::coco;

    /// One BVH file per convention (two for Daz: its salsa files are 60 fps
    /// with mixed line endings), with the frames kept and a word of the
    /// source. Walks, not runs: the sidedness check takes the facing from the
    /// feet, and Bandai's ankle → toe-joint vector points ≈ 45° down even
    /// when standing, so a running foot hanging in the air has no reliable
    /// forward direction (dataset-2 run: 9 of 14 sampled frames).
    const FILES: [(&str, usize, &str, f64); 7] = [
        ("mocap/cmu-more/mb/01/01_01.bvh", 2751, "MotionBuilder", 120.0),
        ("mocap/cmu-bvh/131/131_01.bvh", 994, "3dsMax", 120.0),
        ("mocap/cmu-more/daz/02/02_01.bvh", 343, "Daz", 120.0),
        ("mocap/cmu-more/daz/60/60_01.bvh", 2242, "Daz", 60.0),
        ("mocap/other/perfume/A_test.bvh", 1299, "Perfume", 40.0),
        ("mocap/other/bandai-namco/dataset-1/dataset-1_walk_normal_001.bvh", 195, "Bandai", 30.0),
        ("mocap/other/bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh", 273, "Bandai", 30.0),
    ];

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    }

    /// The toe of an ankle joint: its first child joint, else its End Site.
    fn toe(bvh: &Bvh, pose: &[JointPose], ankle: usize) -> Vector3<f64> {
        match bvh.joints.iter().position(|j| j.parent == Some(ankle)) {
            Some(c) => pose[c].position,
            None => bvh.end_site(pose, ankle).unwrap_or(pose[ankle].position),
        }
    }

    #[test]
    fn every_convention_loads_upright_with_left_on_the_left() {
        for (rel, frames, word, fps) in FILES {
            let Some(p) = shared(rel) else { return };
            let m = read(&p).unwrap();
            assert_eq!(m.frames.len(), frames, "{rel}");
            assert!(m.source.contains(word), "{rel}: {}", m.source);
            assert_eq!(m.fps, fps, "{rel}");
            let bvh = parse(&p, &read_text(&p).unwrap()).unwrap();
            let c = recognise(&p, &bvh).unwrap();
            let (la, ra) = (bvh.joint(c.body[10]).unwrap(), bvh.joint(c.body[11]).unwrap());
            let skip = usize::from(c.drop_first_frame);
            let (mut sided, mut total) = (0, 0);
            let mut hips = Vec::new();
            let mut ankles = Vec::new();
            for (k, pose) in m.frames.iter().enumerate().step_by(5) {
                let raw = bvh.pose(k + skip).unwrap();
                // Facing from the feet (ankle → toe, both feet), independent
                // of the COCO joints being checked.
                let mut fwd = Vector3::zeros();
                for a in [la, ra] {
                    let d = yup_to_zup_mm(&(toe(&bvh, &raw, a) - raw[a].position), 1.0).coords;
                    fwd += d;
                }
                fwd.z = 0.0;
                let left = Vector3::z().cross(&fwd);
                let hip_lr = pose[coco::LEFT_HIP] - pose[coco::RIGHT_HIP];
                let sh_lr = pose[coco::LEFT_SHOULDER] - pose[coco::RIGHT_SHOULDER];
                if hip_lr.dot(&left) > 0.0 && sh_lr.dot(&left) > 0.0 {
                    sided += 1;
                }
                total += 1;
                let hip = (pose[coco::LEFT_HIP].z + pose[coco::RIGHT_HIP].z) / 2.0;
                let ankle = pose[coco::LEFT_ANKLE].z.min(pose[coco::RIGHT_ANKLE].z);
                // z up: head above shoulders above hips above ankles.
                assert!(
                    pose[coco::NOSE].z
                        > pose[coco::LEFT_SHOULDER].z.min(pose[coco::RIGHT_SHOULDER].z) - 400.0
                );
                hips.push(hip);
                ankles.push(ankle);
            }
            assert!(sided as f64 >= 0.9 * total as f64, "{rel}: {sided} of {total} frames sided");
            let (hip, ankle) = (median(hips), median(ankles));
            eprintln!(
                "{rel}: median hip z {hip:.0} mm, median lower ankle z {ankle:.0} mm, sided {sided}/{total}"
            );
            assert!((700.0..1100.0).contains(&hip), "{rel}: hip {hip}");
            assert!((0.0..200.0).contains(&ankle), "{rel}: ankle {ankle}");
        }
    }

    /// Height of the CMU MotionBuilder and 3dsMax subjects: median of the
    /// head top (Head End Site) above the floor (z = 0, where the data put it).
    #[test]
    fn cmu_heights_and_hip_heights_are_human() {
        for rel in ["mocap/cmu-more/mb/01/01_01.bvh", "mocap/cmu-bvh/131/131_03.bvh"] {
            let Some(p) = shared(rel) else { return };
            let bvh = parse(&p, &read_text(&p).unwrap()).unwrap();
            let c = recognise(&p, &bvh).unwrap();
            let head = bvh.joint("Head").unwrap();
            let tops: Vec<f64> = (1..bvh.frames.len())
                .map(|f| {
                    let pose = bvh.pose(f).unwrap();
                    yup_to_zup_mm(&bvh.end_site(&pose, head).unwrap(), c.mm_per_unit).z
                })
                .collect();
            let height = median(tops);
            // The first frame of the MotionBuilder file is the T-pose: hips at
            // standing height.
            let m = to_motion(&p, &bvh).unwrap();
            let t = bvh.pose(0).unwrap();
            let hip_t = yup_to_zup_mm(&t[bvh.joint(c.body[6]).unwrap()].position, c.mm_per_unit).z;
            eprintln!(
                "{rel}: head top median {height:.0} mm, frame-1 hip z {hip_t:.0} mm, {} frames",
                m.frames.len()
            );
            // Both files drop the ASF thorax (≈ 117 mm for subject 01), so the
            // head is lower than the actor's; still an adult's height.
            assert!((1400.0..1950.0).contains(&height), "{rel}: {height}");
            assert!((800.0..1000.0).contains(&hip_t), "{rel}: {hip_t}");
        }
    }

    const TINY: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n  OFFSET 0 0 0\r\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\r\n\
  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Xrotation Yrotation Zrotation\n\
    End Site\n    {\n      OFFSET 0 5 0\n    }\n  }\n}\nMOTION\nFrames:\t2\nFrame Time: .0083333\n\
0 90 0 0 0 0 0 0 0\n1 2 3 90 0 0 0 0 90\n";

    #[test]
    fn forward_kinematics_by_hand() {
        let (_d, p) = write_tmp("tiny.bvh", TINY);
        let b = parse(&p, &read_text(&p).unwrap()).unwrap();
        assert_eq!(b.joints.len(), 2);
        assert_eq!(b.channel_count(), 9);
        assert_eq!(b.frames.len(), 2);
        assert_eq!(
            b.joints[1].channels,
            vec![Channel::Rotation(0), Channel::Rotation(1), Channel::Rotation(2)]
        );
        let f0 = b.pose(0).unwrap();
        assert!((f0[1].position - Vector3::new(0.0, 100.0, 0.0)).norm() < 1e-12);
        // Frame 2: root at (1, 2, 3) turned 90° about z: the spine's +y
        // offset points to −x; the spine's own 90° about z turns its End Site
        // a further 90°: −y.
        let f1 = b.pose(1).unwrap();
        assert!((f1[1].position - Vector3::new(-9.0, 2.0, 3.0)).norm() < 1e-9);
        assert!((b.end_site(&f1, 1).unwrap() - Vector3::new(-9.0, -3.0, 3.0)).norm() < 1e-9);
    }

    #[test]
    fn a_huge_frame_count_claim_reserves_nothing_and_is_an_error() {
        let text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
End Site\n{\nOFFSET 0 0 1\n}\n}\nMOTION\nFrames: 1000000000000000\nFrame Time: 0.1\n90 90 90\n";
        let err = parse(Path::new("claims.bvh"), text).unwrap_err().to_string();
        assert!(err.contains("claims.bvh"), "{err}");
    }

    #[test]
    fn rotation_order_is_the_listed_one() {
        // Zrotation Xrotation Yrotation: R = Rz·Rx·Ry. With 90° each, Ry
        // first sends +z to +x, Rx leaves it, Rz sends +x to +y.
        let text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
End Site\n{\nOFFSET 0 0 1\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n90 90 90\n";
        let (_d, p) = write_tmp("order.bvh", text);
        let b = parse(&p, text).unwrap();
        let e = b.end_site(&b.pose(0).unwrap(), 0).unwrap();
        assert!((e - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{e}");
    }

    #[test]
    fn position_channels_replace_the_offset() {
        let text = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n\
JOINT c\n{\nOFFSET 5 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
End Site\n{\nOFFSET 1 0 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 5 0 0 0 0 0\n";
        let (_d, p) = write_tmp("pos.bvh", text);
        let b = parse(&p, text).unwrap();
        assert_eq!(b.pose(0).unwrap()[1].position, Vector3::new(5.0, 0.0, 0.0));
    }

    #[test]
    fn unknown_convention_lists_missing_joints() {
        let (_d, p) = write_tmp("tiny.bvh", TINY);
        let err = read(&p).unwrap_err().to_string();
        assert!(err.contains("tiny.bvh") && err.contains("no known convention"), "{err}");
        assert!(
            err.contains("LeftUpLeg") && err.contains("lShldr") && err.contains("UpperArm_L"),
            "{err}"
        );
    }

    #[test]
    fn asf_named_bvh_is_recognised() {
        let names = [
            "root",
            "lhipjoint",
            "lfemur",
            "ltibia",
            "lfoot",
            "rfemur",
            "rtibia",
            "rfoot",
            "lowerneck",
            "head",
            "lhumerus",
            "lradius",
            "lwrist",
            "rhumerus",
            "rradius",
            "rwrist",
        ];
        let joints = names
            .iter()
            .enumerate()
            .map(|(i, n)| Joint {
                name: n.to_string(),
                parent: (i > 0).then_some(0),
                offset: Vector3::zeros(),
                channels: vec![],
                first_channel: 0,
                end_site: None,
            })
            .collect();
        let b = Bvh { joints, frame_time: 0.01, frames: vec![vec![]] };
        let c = recognise(Path::new("x.bvh"), &b).unwrap();
        assert!(c.name.contains("ASF"));
        assert_eq!(to_motion(Path::new("x.bvh"), &b).unwrap().frames.len(), 1);
    }

    #[test]
    fn broken_files_name_the_place() {
        let cases: Vec<(String, &str)> = vec![
            // Truncated hierarchy: the joint's '}' never comes.
            (TINY.replace("    }\n  }\n}\n", "    }\n"), "missing '}'"),
            (
                TINY.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"),
                "line 10: joint 'Spine': 'End' is not a channel name",
            ),
            (TINY.replace("1 2 3 90", "1 2 3"), "line 20 (frame 2): 8 values"),
            (TINY.replace("1 2 3 90", "1 2 x 90"), "value 3 (joint 'Hips') is not a number"),
            (
                TINY.replace("0 90 0 0", "0 NaN 0 0"),
                "line 19 (frame 1): value 2 (joint 'Hips') is not finite",
            ),
            (TINY.replace("Frames:\t2", "Frames:\t3"), "header says 3 frames"),
            (TINY.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), "line 8: OFFSET y"),
            (TINY.replace("MOTION", "MOTON"), "no MOTION"),
            (TINY.replace("Frame Time: .0083333", "Frame Time: -1"), "frame time"),
        ];
        for (text, want) in cases {
            let (_d, p) = write_tmp("bad.bvh", &text);
            let err = read(&p).unwrap_err().to_string();
            assert!(err.contains("bad.bvh") && err.contains(want), "expected '{want}' in: {err}");
        }
    }

    #[test]
    fn absurd_nesting_is_an_error_not_a_stack_overflow() {
        let mut text = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
        for k in 1..400 {
            text.push_str(&format!("JOINT j{k}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n"));
        }
        text.push_str("MOTION\nFrames: 0\nFrame Time: 0.1\n");
        let (_d, p) = write_tmp("deep.bvh", &text);
        let err = parse(&p, &text).unwrap_err().to_string();
        assert!(err.contains("nested deeper than 256"), "{err}");
    }

    #[test]
    fn fps_from_headers() {
        assert_eq!(header_fps(0.0083333), 120.0);
        assert_eq!(header_fps(0.0333333), 30.0);
        assert_eq!(cmu_60fps_subject("60_01"), Some(60));
        assert_eq!(cmu_60fps_subject("02_01"), None);
        assert_eq!(cmu_60fps_subject("dataset-1_walk"), None);
    }

    #[test]
    fn the_motion_header_skips_blank_lines() {
        let lines = ["HIERARCHY", "MOTION", "", "Frames:  2", "  ", "Frame Time: 0.0083333", "1 2"];
        let h = parse_motion_header(Path::new("h.bvh"), &lines, 1).unwrap();
        assert_eq!((h.frames, h.frames_line, h.data_start), (2, 4, 6));
        assert!((h.frame_time - 0.0083333).abs() < 1e-12);
        let lines = ["MOTION", "Frames: 2", "Frame Time: -1"];
        let err = parse_motion_header(Path::new("h.bvh"), &lines, 0).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("not a positive number"), "{err}");
    }

    #[test]
    fn a_frame_line_names_the_joint_of_a_bad_value() {
        let joint = |name: &str, first_channel, n| Joint {
            name: name.into(),
            parent: None,
            offset: Vector3::zeros(),
            channels: vec![Channel::Rotation(0); n],
            first_channel,
            end_site: None,
        };
        let joints = [joint("Hips", 0, 2), joint("Spine", 2, 1)];
        let p = Path::new("f.bvh");
        assert_eq!(parse_frame_line(p, &joints, 3, " 1 2.5\t-3 ", 9, 2).unwrap(), [1.0, 2.5, -3.0]);
        let err = parse_frame_line(p, &joints, 3, "1 2 x", 9, 2).unwrap_err().to_string();
        assert!(
            err.contains("line 9 (frame 2)") && err.contains("value 3 (joint 'Spine')"),
            "{err}"
        );
        let err = parse_frame_line(p, &joints, 3, "1 2", 9, 2).unwrap_err().to_string();
        assert!(err.contains("2 values, but the hierarchy has 3 channels"), "{err}");
    }
}
