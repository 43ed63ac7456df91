//! Acclaim ASF skeleton + AMC motion (the CMU MoCap originals).
//!
//! ASF wire format (sections start with `:`; `#` lines are comments):
//! ```text
//! :units   length 0.45  angle deg        (mass is ignored)
//! :root    order TX TY TZ RX RY RZ  axis XYZ  position x y z  orientation a b c
//! :bonedata begin id n  name <bone>  direction dx dy dz  length l
//!                 axis ax ay az XYZ  dof rx ry rz  limits (lo hi)... end ...
//! :hierarchy begin <parent> <child>... end
//! ```
//! AMC: `:FULLY-SPECIFIED`, `:DEGREES|:RADIANS`, then per frame a line with
//! the frame number (from 1) and one line `bone v1 v2 ...` per bone with
//! DOFs, values in that bone's `dof` order (root: its `order`).
//!
//! Forward kinematics (the Acclaim convention; README "Parsing notes"):
//! `C` = the bone's `axis` rotation, applied in the axis order given (`XYZ`:
//! C = Rz·Ry·Rx); `M` = the frame's DOF rotations composed in the same axis
//! order (missing DOFs 0); world rotation relative to rest
//! `R_b = R_parent · C·M·C⁻¹`; a bone starts where its parent ends (the
//! root's children start at the root position = AMC TX TY TZ), and
//! `end = start + R_b · direction · length`. The root rotation is
//! `C_root·M_root·C_root⁻¹` with C_root from `orientation`.
//!
//! Units: `length L` means the file's lengths are inches × L (CMU FAQ), so
//! one unit is 25.4/L mm (56.444 mm for CMU's 0.45). Axes: Y up like BVH, and
//! out with `(x, y, z) ↦ (x, −z, y)`. COCO joints are bone ends (README
//! table): shoulder = end of `lclavicle`, elbow = end of `lhumerus`, wrist =
//! end of `lradius`, hip = end of `lhipjoint`, knee = end of `lfemur`,
//! ankle = end of `ltibia`; the face rule uses the end of `thorax` (neck base)
//! and of `upperneck` (head joint). No frame is dropped (AMC has no T-pose).

use super::{Motion, coco_from_body, yup_to_zup_mm};
use crate::{ReadError, read_text};
use nalgebra::{Matrix3, Point3, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::bvh::axis_rotation;

/// One degree of freedom of a bone (or the root).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dof {
    T(usize),
    R(usize),
    /// `l` (bone stretch): read and ignored.
    L,
}

fn parse_dof(s: &str) -> Option<Dof> {
    let s = s.to_ascii_lowercase();
    let axis = |c: u8| match c {
        b'x' => Some(0),
        b'y' => Some(1),
        b'z' => Some(2),
        _ => None,
    };
    match s.as_bytes() {
        [b't', a] => Some(Dof::T(axis(*a)?)),
        [b'r', a] => Some(Dof::R(axis(*a)?)),
        [b'l'] => Some(Dof::L),
        _ => None,
    }
}

/// An axis order like `XYZ` as axis indices, first applied first.
fn parse_order(s: &str) -> Option<[usize; 3]> {
    let b = s.to_ascii_uppercase();
    let b = b.as_bytes();
    if b.len() != 3 {
        return None;
    }
    let mut out = [0; 3];
    for (o, c) in out.iter_mut().zip(b) {
        *o = match c {
            b'X' => 0,
            b'Y' => 1,
            b'Z' => 2,
            _ => return None,
        };
    }
    let mut sorted = out;
    sorted.sort();
    (sorted == [0, 1, 2]).then_some(out)
}

/// Angles (radians, indexed by axis) composed in `order`, first applied
/// first: `XYZ` gives Rz·Ry·Rx.
fn euler(angles: [f64; 3], order: [usize; 3]) -> Matrix3<f64> {
    let mut r = Matrix3::identity();
    for &a in &order {
        r = axis_rotation(a, angles[a]) * r;
    }
    r
}

#[derive(Debug, Clone)]
pub struct Bone {
    pub name: String,
    pub parent: Option<usize>,
    /// Unit direction at rest, world.
    direction: Vector3<f64>,
    length: f64,
    /// C: the bone frame at rest.
    axis: Matrix3<f64>,
    order: [usize; 3],
    dofs: Vec<Dof>,
}

/// A parsed ASF skeleton: the bone tree. Bone 0 is the root (length 0).
#[derive(Debug, Clone)]
pub struct AsfSkeleton {
    pub bones: Vec<Bone>,
    /// Millimetres per length unit (25.4 / `length`).
    pub mm_per_unit: f64,
    /// Angles in degrees (else radians).
    pub degrees: bool,
    /// Bones in an order where parents come first.
    order: Vec<usize>,
}

impl AsfSkeleton {
    pub fn bone(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }
}

impl Bone {
    /// A bone with no length, frame or DOFs yet.
    fn rest(name: &str) -> Bone {
        Bone {
            name: name.into(),
            parent: None,
            direction: Vector3::zeros(),
            length: 0.0,
            axis: Matrix3::identity(),
            order: [0, 1, 2],
            dofs: Vec::new(),
        }
    }
}

fn fmt_err(path: &Path, line: usize, msg: impl Into<String>) -> ReadError {
    ReadError::format(path, format!("line {line}"), msg)
}

fn num(path: &Path, line: usize, what: &str, t: Option<&str>) -> Result<f64, ReadError> {
    let t = t.ok_or_else(|| fmt_err(path, line, format!("{what}: value missing")))?;
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(fmt_err(path, line, format!("{what}: '{t}' is not a finite number"))),
    }
}

fn vec3(path: &Path, line: usize, what: &str, w: &[&str]) -> Result<Vector3<f64>, ReadError> {
    Ok(Vector3::new(
        num(path, line, what, w.get(1).copied())?,
        num(path, line, what, w.get(2).copied())?,
        num(path, line, what, w.get(3).copied())?,
    ))
}

/// The DOFs after a line's key; an unknown one is an error starting `what`.
fn dofs(path: &Path, line: usize, what: &str, w: &[&str]) -> Result<Vec<Dof>, ReadError> {
    w[1..]
        .iter()
        .map(|d| {
            parse_dof(d).ok_or_else(|| fmt_err(path, line, format!("{what}'{d}' is not a DOF")))
        })
        .collect()
}

fn angle_scale(degrees: bool) -> f64 {
    if degrees { 1f64.to_radians() } else { 1.0 }
}

/// The rotation of Euler angles given in the file's angle unit.
fn axis_frame(angles: Vector3<f64>, order: [usize; 3], degrees: bool) -> Matrix3<f64> {
    let s = angle_scale(degrees);
    euler([angles.x * s, angles.y * s, angles.z * s], order)
}

/// The ASF section a line belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Section {
    None,
    Units,
    Root,
    Bones,
    Hierarchy,
    Other,
}

/// A bone between its `begin` and `end`: the bone, the line of its `begin`
/// and its `axis` angles (turned into its frame at `end`, once the angle
/// unit is known for sure).
struct OpenBone {
    bone: Bone,
    begin: usize,
    axis_angles: Vector3<f64>,
}

/// What an ASF file has said so far, line by line.
struct AsfReader<'a> {
    path: &'a Path,
    length_unit: f64,
    degrees: bool,
    root: Bone,
    root_orientation: Vector3<f64>,
    bones: Vec<Bone>,
    current: Option<OpenBone>,
    /// Parent, child and the line naming them.
    edges: Vec<(String, String, usize)>,
    in_hierarchy_block: bool,
}

impl<'a> AsfReader<'a> {
    fn new(path: &'a Path) -> Self {
        AsfReader {
            path,
            length_unit: 1.0,
            degrees: true,
            root: Bone::rest("root"),
            root_orientation: Vector3::zeros(),
            bones: Vec::new(),
            current: None,
            edges: Vec::new(),
            in_hierarchy_block: false,
        }
    }

    fn err(&self, line: usize, msg: impl Into<String>) -> ReadError {
        fmt_err(self.path, line, msg)
    }

    /// `:units`: `length L`, `angle deg|rad` (mass is ignored).
    fn units(&mut self, line: usize, w: &[&str]) -> Result<(), ReadError> {
        match w[0] {
            "length" => {
                self.length_unit = num(self.path, line, "units length", w.get(1).copied())?;
                if self.length_unit <= 0.0 {
                    return Err(self.err(line, "units length must be positive"));
                }
            }
            "angle" => {
                self.degrees = match w.get(1).map(|s| s.to_ascii_lowercase()).as_deref() {
                    Some("deg") => true,
                    Some("rad") => false,
                    other => {
                        return Err(
                            self.err(line, format!("angle unit {other:?} is not deg or rad"))
                        );
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// `:root`: `order`, `axis`, `orientation` (the rest position is
    /// replaced by the AMC's TX TY TZ).
    fn root(&mut self, line: usize, w: &[&str]) -> Result<(), ReadError> {
        match w[0] {
            "order" => self.root.dofs = dofs(self.path, line, "root order: ", w)?,
            "axis" => {
                self.root.order = w
                    .get(1)
                    .and_then(|s| parse_order(s))
                    .ok_or_else(|| self.err(line, "root axis is not an axis order like XYZ"))?;
            }
            "orientation" => self.root_orientation = vec3(self.path, line, "root orientation", w)?,
            _ => {}
        }
        Ok(())
    }

    /// `:bonedata`: `begin`, the bone's fields, `end`.
    fn bonedata(&mut self, line: usize, w: &[&str]) -> Result<(), ReadError> {
        let key = w[0];
        match key {
            "begin" => {
                if self.current.is_some() {
                    return Err(self.err(line, "'begin' inside a bone (missing 'end')"));
                }
                let bone = Bone::rest("");
                self.current = Some(OpenBone { bone, begin: line, axis_angles: Vector3::zeros() });
                return Ok(());
            }
            "end" => return self.end_bone(line),
            _ => {}
        }
        let path = self.path;
        let Some(open) = self.current.as_mut() else {
            return Err(fmt_err(path, line, format!("'{key}' outside a bone's begin/end")));
        };
        let bone = &mut open.bone;
        match key {
            "name" => bone.name = w.get(1).copied().unwrap_or("").to_string(),
            "direction" => {
                let d = vec3(path, line, "direction", w)?;
                bone.direction = d
                    .try_normalize(1e-12)
                    .ok_or_else(|| fmt_err(path, line, "direction is zero"))?;
            }
            "length" => bone.length = num(path, line, "length", w.get(1).copied())?,
            "axis" => {
                open.axis_angles = vec3(path, line, "axis", w)?;
                bone.order = w.get(4).and_then(|s| parse_order(s)).ok_or_else(|| {
                    fmt_err(path, line, "axis needs an order like XYZ after its angles")
                })?;
            }
            "dof" => bone.dofs = dofs(path, line, "", w)?,
            // id, limits and their continuation lines "(lo hi)", bodymass, cofmass.
            _ => {}
        }
        Ok(())
    }

    /// A bone's `end`: checks its name and keeps it.
    fn end_bone(&mut self, line: usize) -> Result<(), ReadError> {
        let Some(OpenBone { mut bone, begin, axis_angles }) = self.current.take() else {
            return Err(self.err(line, "'end' outside a bone's begin/end"));
        };
        if bone.name.is_empty() {
            return Err(self.err(begin, "bone without a name"));
        }
        if self.bones.iter().any(|o| o.name == bone.name) || bone.name == "root" {
            return Err(self.err(begin, format!("bone '{}' defined twice", bone.name)));
        }
        bone.axis = axis_frame(axis_angles, bone.order, self.degrees);
        self.bones.push(bone);
        Ok(())
    }

    /// `:hierarchy`: `begin`, lines `parent child...`, `end`.
    fn hierarchy(&mut self, line: usize, w: &[&str]) -> Result<(), ReadError> {
        match w[0] {
            "begin" => self.in_hierarchy_block = true,
            "end" => self.in_hierarchy_block = false,
            parent if self.in_hierarchy_block => {
                for c in &w[1..] {
                    self.edges.push((parent.to_string(), c.to_string(), line));
                }
            }
            _ => return Err(self.err(line, "hierarchy line outside begin/end")),
        }
        Ok(())
    }

    /// After the last line: every block closed, the root's frame, the
    /// hierarchy linked and ordered parents first.
    fn finish(self, last_line: usize) -> Result<AsfSkeleton, ReadError> {
        if let Some(open) = &self.current {
            return Err(self.err(
                open.begin,
                format!("bone '{}' has no 'end' (file ends at line {last_line})", open.bone.name),
            ));
        }
        if self.in_hierarchy_block {
            return Err(self.err(last_line, "hierarchy has no 'end'"));
        }
        let mut root = self.root;
        root.axis = axis_frame(self.root_orientation, root.order, self.degrees);
        let mut all = vec![root];
        all.extend(self.bones);
        link_parents(self.path, &mut all, &self.edges)?;
        let order = parents_first(self.path, &all)?;
        Ok(AsfSkeleton {
            bones: all,
            mm_per_unit: 25.4 / self.length_unit,
            degrees: self.degrees,
            order,
        })
    }
}

/// Sets each bone's parent from the hierarchy's (parent, child, line) edges.
fn link_parents(
    path: &Path,
    all: &mut [Bone],
    edges: &[(String, String, usize)],
) -> Result<(), ReadError> {
    let index: HashMap<String, usize> =
        all.iter().enumerate().map(|(i, b)| (b.name.clone(), i)).collect();
    for (p, c, line) in edges {
        let known = |name: &String| {
            index.get(name).copied().ok_or_else(|| {
                fmt_err(path, *line, format!("hierarchy names unknown bone '{name}'"))
            })
        };
        let (pi, ci) = (known(p)?, known(c)?);
        if ci == 0 || all[ci].parent.is_some() {
            return Err(fmt_err(path, *line, format!("bone '{c}' is given a second parent")));
        }
        all[ci].parent = Some(pi);
    }
    Ok(())
}

/// Parents-first order by walking down from the root; a bone never reached
/// has no parent, which the hierarchy must give.
fn parents_first(path: &Path, all: &[Bone]) -> Result<Vec<usize>, ReadError> {
    let mut order = vec![0];
    let mut k = 0;
    while k < order.len() {
        let p = order[k];
        order.extend((0..all.len()).filter(|&c| all[c].parent == Some(p)));
        k += 1;
    }
    if let Some(b) = (0..all.len()).find(|b| !order.contains(b)) {
        return Err(ReadError::format(
            path,
            ":hierarchy",
            format!("bone '{}' is not connected to the root", all[b].name),
        ));
    }
    Ok(order)
}

/// Parses ASF text.
pub fn parse_asf(path: &Path, text: &str) -> Result<AsfSkeleton, ReadError> {
    let mut reader = AsfReader::new(path);
    let mut section = Section::None;
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last_line = line;
        let w: Vec<&str> = raw.split_whitespace().collect();
        let Some(&key) = w.first() else { continue };
        if key.starts_with('#') {
            continue;
        }
        if key.starts_with(':') {
            if reader.current.is_some() {
                return Err(fmt_err(
                    path,
                    line,
                    format!("section '{key}' starts inside a bone (missing 'end')"),
                ));
            }
            section = match key {
                ":units" => Section::Units,
                ":root" => Section::Root,
                ":bonedata" => Section::Bones,
                ":hierarchy" => Section::Hierarchy,
                _ => Section::Other,
            };
            continue;
        }
        match section {
            Section::Units => reader.units(line, &w)?,
            Section::Root => reader.root(line, &w)?,
            Section::Bones => reader.bonedata(line, &w)?,
            Section::Hierarchy => reader.hierarchy(line, &w)?,
            Section::None | Section::Other => {}
        }
    }
    reader.finish(last_line)
}

/// The values of one AMC bone line (`w` = `bone v1 v2 ...`): as many finite
/// numbers as the bone has DOFs. `place` names the line, frame and bone in
/// errors.
fn amc_values(
    path: &Path,
    place: &dyn Fn() -> String,
    w: &[&str],
    want: usize,
) -> Result<Vec<f64>, ReadError> {
    if w.len() - 1 != want {
        return Err(ReadError::format(
            path,
            place(),
            format!("{} values, the bone has {want} DOFs", w.len() - 1),
        ));
    }
    let mut vals = Vec::with_capacity(want);
    for (k, t) in w[1..].iter().enumerate() {
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => vals.push(v),
            _ => {
                return Err(ReadError::format(
                    path,
                    place(),
                    format!("value {}: '{t}' is not a finite number", k + 1),
                ));
            }
        }
    }
    Ok(vals)
}

/// Every frame's values for every bone, angles in radians: a bone a frame
/// does not list is all zeros, which a `:FULLY-SPECIFIED` file may not do
/// for a bone with DOFs (`frame_lines`: the line of each frame's number).
fn complete_frames(
    path: &Path,
    sk: &AsfSkeleton,
    frames: Vec<Vec<Option<Vec<f64>>>>,
    frame_lines: &[usize],
    fully: bool,
    degrees: bool,
) -> Result<Vec<Vec<Vec<f64>>>, ReadError> {
    let scale = angle_scale(degrees);
    let mut out = Vec::with_capacity(frames.len());
    for (f, fr) in frames.into_iter().enumerate() {
        let mut bones = Vec::with_capacity(fr.len());
        for (b, v) in fr.into_iter().enumerate() {
            let dofs = &sk.bones[b].dofs;
            let mut v = match v {
                Some(v) => v,
                None if fully && !dofs.is_empty() => {
                    return Err(ReadError::format(
                        path,
                        format!("line {} (frame {})", frame_lines[f], f + 1),
                        format!("bone '{}' missing in a :FULLY-SPECIFIED file", sk.bones[b].name),
                    ));
                }
                None => vec![0.0; dofs.len()],
            };
            // Store angles in radians, translations as they are.
            for (x, d) in v.iter_mut().zip(dofs) {
                if let Dof::R(_) = d {
                    *x *= scale;
                }
            }
            bones.push(v);
        }
        out.push(bones);
    }
    Ok(out)
}

/// AMC frames: per frame, per bone, the DOF values (empty for bones that
/// have none).
pub fn parse_amc(
    path: &Path,
    text: &str,
    sk: &AsfSkeleton,
) -> Result<Vec<Vec<Vec<f64>>>, ReadError> {
    let index: HashMap<&str, usize> =
        sk.bones.iter().enumerate().map(|(i, b)| (b.name.as_str(), i)).collect();
    let mut degrees = sk.degrees;
    let mut fully = false;
    let mut frames: Vec<Vec<Option<Vec<f64>>>> = Vec::new();
    let mut frame_lines: Vec<usize> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let w: Vec<&str> = raw.split_whitespace().collect();
        let Some(&key) = w.first() else { continue };
        if key.starts_with('#') {
            continue;
        }
        if let Some(opt) = key.strip_prefix(':') {
            match opt.to_ascii_uppercase().as_str() {
                "FULLY-SPECIFIED" => fully = true,
                "DEGREES" => degrees = true,
                "RADIANS" => degrees = false,
                _ => {}
            }
            continue;
        }
        if w.len() == 1 && key.bytes().all(|c| c.is_ascii_digit()) {
            let n: usize = key.parse().map_err(|_| fmt_err(path, line, "bad frame number"))?;
            if n != frames.len() + 1 {
                return Err(fmt_err(
                    path,
                    line,
                    format!(
                        "frame number {n}, expected {} (frames count from 1)",
                        frames.len() + 1
                    ),
                ));
            }
            frames.push(vec![None; sk.bones.len()]);
            frame_lines.push(line);
            continue;
        }
        let f = frames.len();
        let Some(cur) = frames.last_mut() else {
            return Err(fmt_err(path, line, format!("'{key}' before the first frame number")));
        };
        let place = || format!("line {line} (frame {f}, bone '{key}')");
        let &b = index.get(key).ok_or_else(|| {
            ReadError::format(
                path,
                place(),
                format!("unknown bone '{key}' (not in the ASF skeleton)"),
            )
        })?;
        let vals = amc_values(path, &place, &w, sk.bones[b].dofs.len())?;
        if cur[b].is_some() {
            return Err(ReadError::format(path, place(), "bone listed twice in one frame"));
        }
        cur[b] = Some(vals);
    }
    complete_frames(path, sk, frames, &frame_lines, fully, degrees)
}

impl AsfSkeleton {
    /// Start and end of every bone (root: both at the root position) for one
    /// frame's values, source units and axes.
    pub fn pose(&self, values: &[Vec<f64>]) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        let n = self.bones.len();
        let mut rot = vec![Matrix3::identity(); n];
        let mut ends = vec![(Vector3::zeros(), Vector3::zeros()); n];
        for &b in &self.order {
            let bone = &self.bones[b];
            let mut angles = [0.0; 3];
            let mut t = Vector3::zeros();
            for (d, v) in bone.dofs.iter().zip(&values[b]) {
                match *d {
                    Dof::T(a) => t[a] = *v,
                    Dof::R(a) => angles[a] = *v,
                    Dof::L => {}
                }
            }
            let local = bone.axis * euler(angles, bone.order) * bone.axis.transpose();
            let (r, start) = match bone.parent {
                None => (local, t),
                Some(p) => (rot[p] * local, ends[p].1),
            };
            rot[b] = r;
            ends[b] = (start, start + r * bone.direction * bone.length);
        }
        ends
    }
}

/// The COCO joints as bone ends, then the face rule's neck and head.
const BODY_ENDS: [&str; 12] = [
    "lclavicle",
    "rclavicle",
    "lhumerus",
    "rhumerus",
    "lradius",
    "rradius",
    "lhipjoint",
    "rhipjoint",
    "lfemur",
    "rfemur",
    "ltibia",
    "rtibia",
];
const NECK_END: &str = "thorax";
const HEAD_END: &str = "upperneck";

/// AMC files store no rate; CMU's are 120 fps except the subjects listed
/// in the data README (none of which is in ASF/AMC form here).
pub const AMC_FPS: f64 = 120.0;

/// Reads an ASF skeleton and an AMC motion into COCO-17 z-up mm.
pub fn read(asf: &Path, amc: &Path) -> Result<Motion, ReadError> {
    let sk = parse_asf(asf, &read_text(asf)?)?;
    let lookup = |n: &str| {
        sk.bone(n).ok_or_else(|| {
            ReadError::format(
                asf,
                ":bonedata",
                format!("no bone '{n}' (needed for COCO-17; is this a CMU skeleton?)"),
            )
        })
    };
    let mut body = [0; 12];
    for (b, n) in body.iter_mut().zip(BODY_ENDS) {
        *b = lookup(n)?;
    }
    let neck = lookup(NECK_END)?;
    let head = lookup(HEAD_END)?;
    let frames = parse_amc(amc, &read_text(amc)?, &sk)?;
    let mm = sk.mm_per_unit;
    let out = frames
        .iter()
        .map(|f| {
            let p = sk.pose(f);
            let b: [Point3<f64>; 12] = std::array::from_fn(|k| yup_to_zup_mm(&p[body[k]].1, mm));
            coco_from_body(&b, &yup_to_zup_mm(&p[neck].1, mm), &yup_to_zup_mm(&p[head].1, mm))
        })
        .collect();
    let name = amc.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(Motion::all_valid(name, AMC_FPS, out, "CMU ASF/AMC (Acclaim)".to_string()))
}

/// The ASF for an AMC: `<subject>.asf` beside `<subject>_<trial>.amc`, else
/// the only `.asf` in the same folder.
pub fn find_asf(amc: &Path) -> Result<PathBuf, ReadError> {
    let dir = amc.parent().unwrap_or(Path::new("."));
    let stem = amc.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    if let Some((subject, _)) = stem.split_once('_') {
        let p = dir.join(format!("{subject}.asf"));
        if p.is_file() {
            return Ok(p);
        }
    }
    let asfs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| ReadError::Io { path: dir.to_path_buf(), source })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("asf"))
        })
        .collect();
    match asfs.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(ReadError::format(amc, "file name", "no .asf skeleton beside this .amc")),
        _ => Err(ReadError::format(
            amc,
            "file name",
            format!(
                "several .asf files beside this .amc and none named '{}.asf'",
                stem.split('_').next().unwrap_or(stem)
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mocap::bvh;
    use crate::mocap::test_util::{local, shared, write_tmp};
    use sweeppose_core::skeleton::coco;

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    }

    /// The same take as ASF/AMC and as MotionBuilder BVH: after the BVH's
    /// T-pose frame is dropped the legs agree (README: to 1e-4 units).
    #[test]
    fn amc_01_01_matches_the_motionbuilder_bvh() {
        let (Some(asf), Some(amc), Some(mb)) = (
            shared("mocap/cmu-asf-amc/01/01.asf"),
            shared("mocap/cmu-asf-amc/01/01_01.amc"),
            shared("mocap/cmu-more/mb/01/01_01.bvh"),
        ) else {
            return;
        };
        let a = read(&asf, &amc).unwrap();
        let b = bvh::read(&mb).unwrap();
        assert_eq!(a.frames.len(), 2751);
        assert_eq!(b.frames.len(), a.frames.len());
        let mut worst: f64 = 0.0;
        for (fa, fb) in a.frames.iter().zip(&b.frames) {
            for j in coco::LEFT_HIP..=coco::RIGHT_ANKLE {
                worst = worst.max((fa[j] - fb[j]).norm());
            }
        }
        eprintln!("01_01 legs, ASF/AMC vs MotionBuilder BVH: worst {worst:.4} mm");
        assert!(worst < 0.1, "legs differ by {worst} mm");
        // Above the chest the BVH lacks the thorax bone (README): its
        // shoulders sit lower, by roughly the thorax length (≈ 117 mm).
        let dz = median(
            a.frames
                .iter()
                .zip(&b.frames)
                .map(|(fa, fb)| fa[coco::LEFT_SHOULDER].z - fb[coco::LEFT_SHOULDER].z)
                .collect(),
        );
        assert!((60.0..160.0).contains(&dz), "{dz}");
    }

    #[test]
    fn cmu_subjects_are_human_sized_upright_and_sided() {
        let takes = [
            ("mocap/cmu-asf-amc/01/01.asf", "mocap/cmu-asf-amc/01/01_01.amc", 2751),
            ("mocap/cmu-more/asf-amc/09/09.asf", "mocap/cmu-more/asf-amc/09/09_12.amc", 1918),
            ("mocap/cmu-more/asf-amc/11/11.asf", "mocap/cmu-more/asf-amc/11/11_01.amc", 597),
        ];
        for (asf, amc, n) in takes {
            let (Some(asf), Some(amc)) = (shared(asf), shared(amc)) else {
                return;
            };
            let m = read(&asf, &amc).unwrap();
            assert_eq!(m.frames.len(), n);
            assert_eq!(m.fps, 120.0);
            let sk = parse_asf(&asf, &read_text(&asf).unwrap()).unwrap();
            let values = parse_amc(&amc, &read_text(&amc).unwrap(), &sk).unwrap();
            let b = |name: &str| sk.bone(name).unwrap();
            let (head, ltib, rtib, ltoe, rtoe) =
                (b("head"), b("ltibia"), b("rtibia"), b("ltoes"), b("rtoes"));
            let mm = sk.mm_per_unit;
            let (mut tops, mut hips, mut ankles) = (Vec::new(), Vec::new(), Vec::new());
            let (mut sided, mut total) = (0, 0);
            for (f, pose) in values.iter().zip(&m.frames).step_by(5) {
                let p = sk.pose(f);
                tops.push(yup_to_zup_mm(&p[head].1, mm).z);
                hips.push((pose[coco::LEFT_HIP].z + pose[coco::RIGHT_HIP].z) / 2.0);
                ankles.push(pose[coco::LEFT_ANKLE].z.min(pose[coco::RIGHT_ANKLE].z));
                // Facing from the feet: ankle (tibia end) → toe tip.
                let mut fwd =
                    yup_to_zup_mm(&(p[ltoe].1 - p[ltib].1 + p[rtoe].1 - p[rtib].1), 1.0).coords;
                fwd.z = 0.0;
                let left = Vector3::z().cross(&fwd);
                let hip_lr = pose[coco::LEFT_HIP] - pose[coco::RIGHT_HIP];
                let sh_lr = pose[coco::LEFT_SHOULDER] - pose[coco::RIGHT_SHOULDER];
                if hip_lr.dot(&left) > 0.0 && sh_lr.dot(&left) > 0.0 {
                    sided += 1;
                }
                total += 1;
            }
            let (height, hip, ankle) = (median(tops), median(hips), median(ankles));
            eprintln!(
                "{}: head top {height:.0} mm, hips {hip:.0} mm, lower ankle {ankle:.0} mm, sided {sided}/{total}",
                m.name
            );
            assert!((1500.0..1950.0).contains(&height), "{}: height {height}", m.name);
            assert!((800.0..1050.0).contains(&hip), "{}: hips {hip}", m.name);
            assert!((0.0..200.0).contains(&ankle), "{}: ankle {ankle}", m.name);
            assert!(sided as f64 >= 0.95 * total as f64, "{}: {sided}/{total}", m.name);
        }
    }

    #[test]
    fn local_clip_reads_without_shared_data() {
        let amc = local("11_01.amc");
        let asf = find_asf(&amc).unwrap();
        assert_eq!(asf, local("11.asf"));
        let m = read(&asf, &amc).unwrap();
        assert_eq!(m.frames.len(), 597);
        assert_eq!(m.source, "CMU ASF/AMC (Acclaim)");
        let f = &m.frames[0];
        assert!(
            f[coco::NOSE].z > f[coco::LEFT_HIP].z && f[coco::LEFT_HIP].z > f[coco::LEFT_ANKLE].z
        );
    }

    /// A root and one bone `b` along +x, its frame turned 90° about z, one
    /// DOF `rx`.
    const ONE_BONE_ASF: &str = "\
:units\n  length 1\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n\
:bonedata\n  begin\n    id 1\n    name b\n    direction 1 0 0\n    length 2\n    axis 0 0 90 XYZ\n    dof rx\n    limits (-180 180)\n  end\n\
:hierarchy\n  begin\n    root b\n  end\n";

    #[test]
    fn frames_are_completed_with_zeros_and_angles_in_radians() {
        let p = Path::new("t.amc");
        let sk = parse_asf(Path::new("t.asf"), ONE_BONE_ASF).unwrap();
        // Frame 1 lists both, frame 2 only the root: b is zero there.
        let amc = ":DEGREES\n1\nroot 1 2 3 180 0 90\nb 90\n2\nroot 4 5 6 0 0 0\n";
        let frames = parse_amc(p, amc, &sk).unwrap();
        let pi = std::f64::consts::PI;
        assert_eq!(frames.len(), 2);
        // Translations as they are, rotations in radians.
        assert_eq!(&frames[0][0][..3], &[1.0, 2.0, 3.0]);
        assert!((frames[0][0][3] - pi).abs() < 1e-12 && (frames[0][0][5] - pi / 2.0).abs() < 1e-12);
        assert!((frames[0][1][0] - pi / 2.0).abs() < 1e-12);
        assert_eq!(frames[1][1], vec![0.0]);
        // :RADIANS values are kept; a :FULLY-SPECIFIED file may not leave b out.
        let amc = ":RADIANS\n1\nroot 0 0 0 0 0 0\nb 0.5\n";
        assert_eq!(parse_amc(p, amc, &sk).unwrap()[0][1], vec![0.5]);
        let amc = ":FULLY-SPECIFIED\n1\nroot 0 0 0 0 0 0\n";
        let err = parse_amc(p, amc, &sk).unwrap_err().to_string();
        assert!(err.contains("line 2 (frame 1)") && err.contains("bone 'b' missing"), "{err}");
    }

    #[test]
    fn axis_frame_turns_the_dof_rotation() {
        // A bone along +x whose frame C is turned 90° about z: its local x
        // axis is world +y. A 90° rx then turns the bone about world +y,
        // sending +x to −z; without C it would not move.
        let asf = ONE_BONE_ASF;
        let (_d, p) = write_tmp("t.asf", asf);
        let sk = parse_asf(&p, asf).unwrap();
        assert!((sk.mm_per_unit - 25.4).abs() < 1e-12);
        let amc = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nb 90\n";
        let (_d2, q) = write_tmp("t.amc", amc);
        let frames = parse_amc(&q, amc, &sk).unwrap();
        let pose = sk.pose(&frames[0]);
        let b = sk.bone("b").unwrap();
        assert!((pose[b].0 - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        assert!((pose[b].1 - Vector3::new(1.0, 2.0, 1.0)).norm() < 1e-12, "{:?}", pose[b].1);
    }

    #[test]
    fn broken_files_name_the_place() {
        let asf = local("11.asf");
        let good = ":FULLY-SPECIFIED\r\n:DEGREES\r\n1\r\nroot 1 2 3 0 0 0\r\n";
        let sk = parse_asf(&asf, &read_text(&asf).unwrap()).unwrap();
        // Every bone with DOFs, zeros, to make a complete frame.
        let mut frame = String::from(good);
        for b in sk.bones.iter().skip(1).filter(|b| !b.dofs.is_empty()) {
            frame.push_str(&format!("{} {}\r\n", b.name, vec!["0"; b.dofs.len()].join(" ")));
        }
        let (_d, p) = write_tmp("ok.amc", &frame);
        assert_eq!(parse_amc(&p, &frame, &sk).unwrap().len(), 1);
        let cases = [
            (frame.replace("lfemur 0 0 0", "lfemurx 0 0 0"), "line", "unknown bone 'lfemurx'"),
            (
                frame.replace("lfemur 0 0 0", "lfemur 0 0"),
                "bone 'lfemur'",
                "2 values, the bone has 3 DOFs",
            ),
            (frame.replace("lfemur 0 0 0", "lfemur 0 a 0"), "frame 1, bone 'lfemur'", "value 2"),
            (
                frame.replace("lfemur 0 0 0", "lfemur 0 nan 0"),
                "frame 1, bone 'lfemur'",
                "not a finite number",
            ),
            (frame.replace("lfemur 0 0 0\r\n", ""), "frame 1", "bone 'lfemur' missing"),
            (frame.replace("\r\n1\r\n", "\r\n2\r\n"), "line 3", "frame number 2, expected 1"),
        ];
        for (text, place, msg) in cases {
            let (_d, p) = write_tmp("bad.amc", &text);
            let err = parse_amc(&p, &text, &sk).unwrap_err().to_string();
            assert!(
                err.contains("bad.amc") && err.contains(place) && err.contains(msg),
                "expected '{place}' / '{msg}' in: {err}"
            );
        }
        let asf_text = read_text(&asf).unwrap();
        let asf_cases = [
            (asf_text.replacen("  end", "", 1), "'begin' inside a bone (missing 'end')"),
            (
                asf_text.replace("  begin\r\n    root", "    root"),
                "hierarchy line outside begin/end",
            ),
            (asf_text.replace("lfemur ltibia", "lfemur ltibiax"), "unknown bone 'ltibiax'"),
            (
                asf_text.replace("length 7", "length x7"),
                "length: 'x7.33161' is not a finite number",
            ),
            (asf_text.replace("angle deg", "angle grad"), "not deg or rad"),
        ];
        for (text, msg) in asf_cases {
            let (_d, p) = write_tmp("bad.asf", &text);
            let err = parse_asf(&p, &text).unwrap_err().to_string();
            assert!(
                err.contains("bad.asf") && err.contains("line") && err.contains(msg),
                "expected '{msg}' in: {err}"
            );
        }
    }

    #[test]
    fn the_hierarchy_links_each_bone_once_and_to_the_root() {
        let bones = |names: &[&str]| -> Vec<Bone> {
            std::iter::once("root").chain(names.iter().copied()).map(Bone::rest).collect()
        };
        let p = Path::new("h.asf");
        let edge = |a: &str, b: &str, line| (a.to_string(), b.to_string(), line);
        let mut all = bones(&["a", "b"]);
        link_parents(p, &mut all, &[edge("root", "a", 3), edge("a", "b", 4)]).unwrap();
        assert_eq!((all[1].parent, all[2].parent), (Some(0), Some(1)));
        assert_eq!(parents_first(p, &all).unwrap(), vec![0, 1, 2]);
        // Children listed before their parents still come out parents first.
        let mut all = bones(&["b", "a"]);
        link_parents(p, &mut all, &[edge("a", "b", 3), edge("root", "a", 4)]).unwrap();
        assert_eq!(parents_first(p, &all).unwrap(), vec![0, 2, 1]);
        let mut all = bones(&["a", "b"]);
        let err = link_parents(p, &mut all, &[edge("root", "a", 3), edge("b", "a", 7)]);
        let err = err.unwrap_err().to_string();
        assert!(
            err.contains("line 7") && err.contains("bone 'a' is given a second parent"),
            "{err}"
        );
        let mut all = bones(&["a", "b"]);
        link_parents(p, &mut all, &[edge("root", "a", 3)]).unwrap();
        let err = parents_first(p, &all).unwrap_err().to_string();
        assert!(err.contains("bone 'b' is not connected to the root"), "{err}");
    }
}
