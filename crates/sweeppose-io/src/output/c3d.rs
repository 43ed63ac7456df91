//! C3D files of 3D points (markers): one person per file, for Visual3D,
//! Mokka, OpenSim and the other biomechanics tools that read C3D.
//!
//! Written here rather than with the `c3dio` crate: a file of points only is
//! a header block, a few parameters and float frames (below, about 200 lines),
//! while `c3dio` (0.8, MIT/Apache-2.0) is a pre-1.0, reading-first library
//! whose writer serialises its whole file model (analog, force plates,
//! events, ...), with about a fifth of its API documented; building a points
//! file through it means filling that model by hand, for a dependency we
//! would not otherwise need. The tests read the files back with a reader of
//! their own here and with the independent Python `c3d` package
//! (`python/tests/test_c3d.py`).
//!
//! Layout (C3D.org specification; Intel processor type 84: little-endian
//! 16-bit integers and IEEE float32), in 512-byte blocks:
//!
//! * Block 1, the header: word 1 = parameter block 2 and the key 0x50;
//!   points per frame; 0 analog samples; first and last frame; max gap 0;
//!   POINT:SCALE (float, negative: float data); data start block; rate
//!   (float); word 150 = 12345 (4-character event labels), no events.
//! * Blocks 2..: the parameters. Groups and their parameters:
//!   `POINT` USED, FRAMES, SCALE, RATE, DATA_START, UNITS (`mm`), LABELS
//!   (the skeleton's joint names, [`Skeleton::joint_names`], in its order),
//!   DESCRIPTIONS; `ANALOG` USED 0, RATE 0 (no analog data); `TRIAL`
//!   ACTUAL_START_FIELD and ACTUAL_END_FIELD (the first and last frame as
//!   two 16-bit words, low first, for frame numbers past 65535);
//!   `MANUFACTURER` SOFTWARE and VERSION_LABEL. The last record's offset to
//!   the next is 0, which ends the section.
//! * Then one record per frame: per point x, y, z, w as float32, in mm. `w`
//!   is the C3D residual word: 0 for a point we placed (a residual of 0 with
//!   no camera bits means "computed, not measured", which is what a
//!   triangulated joint is), −1 for an invalid point. A joint that could not
//!   be placed (confidence 0 or a non-finite coordinate), or every joint of
//!   a frame without the person, is invalid: (0, 0, 0, −1), never a zero
//!   presented as a position. The file is padded with zeros to whole blocks.
//!
//! Frames: C3D frames are 1-based and contiguous, a frame's time being
//! (frame − first) / rate. The first frame is the first frame number + 1 (as
//! TRC's `Frame#`); a frame number missing between the first and the last is
//! written as a frame whose points are all invalid, so that times stay
//! right. More than 65535 frames: header frames 1..65535, POINT:FRAMES as a
//! float and the TRIAL fields exact, as the specification recommends.
//!
//! Rate: [`C3dOptions::rate_hz`] (CLI `--fps`, default 30) for POINT:RATE and
//! the header. POINT:SCALE is −(largest |coordinate| / 32000), as the
//! specification asks of float files (it scales residuals, and an integer
//! copy of the file).
//!
//! Axes: the calibration's world axes as they are, in mm (z up for the usual
//! rigs). C3D fixes no up axis (viewers let one choose it), so none is
//! converted and no POINT:X_SCREEN/Y_SCREEN hint is written. TRC's units and
//! Y-up options do not apply here.
//!
//! Which person: as TRC ([`super::trc`]). Without tracking
//! ([`C3dOptions::per_track`] false) the file holds the highest-score pose of
//! each frame; with tracking, one file per confirmed track id next to the
//! given path, named as TRC's (`poses.c3d` → `poses_track1.c3d`, ...), each
//! over every frame; poses without an id are not written. The frame count is
//! in the header, so frames are buffered and the files written on `finish`.

use super::trc::TrcOptions;
use super::{PersonFiles, PoseWriter};
use std::io::Write;
use std::path::{Path, PathBuf};
use sweeppose_core::pose::{Frame3d, Keypoint3d, Pose3d};
use sweeppose_core::skeleton::Skeleton;

/// The C3D block size: every section starts on a multiple of it.
pub const BLOCK: usize = 512;
/// Processor type 84 = 83 + 1: Intel (little-endian, IEEE floats).
const PROCESSOR_INTEL: u8 = 84;
/// The residual word of an invalid point.
const INVALID: f32 = -1.0;
/// The parameter section starts in block 2, right after the header.
const PARAMETER_BLOCK: u8 = 2;

/// How C3D files are written; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct C3dOptions {
    /// Frames per second (POINT:RATE).
    pub rate_hz: f64,
    /// One file per track id instead of the best pose per frame.
    pub per_track: bool,
}

impl Default for C3dOptions {
    fn default() -> Self {
        C3dOptions { rate_hz: 30.0, per_track: false }
    }
}

impl From<&TrcOptions> for C3dOptions {
    /// The rate and the choice of person of the TRC options (`infer` and the
    /// Python `write` take one set); units and axes are TRC's alone.
    fn from(trc: &TrcOptions) -> Self {
        C3dOptions { rate_hz: trc.rate_hz, per_track: trc.per_track }
    }
}

fn invalid_input(message: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, message)
}

/// The parameter section as it is built: group and parameter records, each
/// with the offset from its offset word to the next record.
struct Params {
    bytes: Vec<u8>,
    /// Where the last record's offset word is, to set it to 0 at the end.
    last_offset_at: Option<usize>,
}

impl Params {
    fn new() -> Self {
        // Bytes 1-2 are ignored by readers; 0x01 0x50 is what most writers
        // put there. Byte 3 (the block count) is set by `finish`.
        Params { bytes: vec![0x01, 0x50, 0, PROCESSOR_INTEL], last_offset_at: None }
    }

    /// Starts a record: name length, id, name, and a placeholder offset.
    fn start(&mut self, id: i8, name: &str) -> usize {
        debug_assert!(!name.is_empty() && name.len() <= 127 && name.is_ascii());
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        let at = self.bytes.len();
        self.bytes.extend_from_slice(&[0, 0]);
        at
    }

    /// Ends a record started at `at` with its description.
    fn end(&mut self, at: usize, description: &str) -> std::io::Result<()> {
        let d = description.as_bytes();
        let len = u8::try_from(d.len()).map_err(|_| {
            invalid_input(format!("C3D description longer than 255 bytes: {description}"))
        })?;
        self.bytes.push(len);
        self.bytes.extend_from_slice(d);
        let offset = i16::try_from(self.bytes.len() - at).map_err(|_| {
            invalid_input(format!("C3D parameter too large for its 16-bit offset ({description})"))
        })?;
        self.bytes[at..at + 2].copy_from_slice(&offset.to_le_bytes());
        self.last_offset_at = Some(at);
        Ok(())
    }

    /// A group: ids are negative in its record, positive in its parameters'.
    fn group(&mut self, id: i8, name: &str, description: &str) -> std::io::Result<()> {
        let at = self.start(-id, name);
        self.end(at, description)
    }

    /// A parameter: `size` is the bytes per element (−1 characters, 2 int16,
    /// 4 float), `dims` its dimensions (none for a scalar), `data` its
    /// elements, first dimension fastest (Fortran order).
    fn param(
        &mut self,
        group: i8,
        name: &str,
        size: i8,
        dims: &[usize],
        data: &[u8],
        description: &str,
    ) -> std::io::Result<()> {
        let at = self.start(group, name);
        self.bytes.push(size as u8);
        self.bytes.push(dims.len() as u8);
        for &d in dims {
            let d = u8::try_from(d).map_err(|_| {
                invalid_input(format!(
                    "C3D parameter {name}: dimension {d} is over 255, the format's limit"
                ))
            })?;
            self.bytes.push(d);
        }
        self.bytes.extend_from_slice(data);
        self.end(at, description)
    }

    fn int16(&mut self, group: i8, name: &str, values: &[u16], desc: &str) -> std::io::Result<()> {
        // C3D readers take these words as unsigned (frame counts to 65535).
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let dims: &[usize] = if values.len() == 1 { &[] } else { &[values.len()] };
        self.param(group, name, 2, dims, &data, desc)
    }

    fn float(&mut self, group: i8, name: &str, value: f32, desc: &str) -> std::io::Result<()> {
        self.param(group, name, 4, &[], &value.to_le_bytes(), desc)
    }

    /// One string: a character array of its length (an empty one is a
    /// space: a dimension of 0 would mean no element).
    fn string(&mut self, group: i8, name: &str, value: &str, desc: &str) -> std::io::Result<()> {
        let value = if value.is_empty() { " " } else { value };
        self.param(group, name, -1, &[value.len()], value.as_bytes(), desc)
    }

    /// Strings as a [width, count] character array, padded with spaces.
    fn strings(
        &mut self,
        group: i8,
        name: &str,
        values: &[String],
        desc: &str,
    ) -> std::io::Result<()> {
        let width = values.iter().map(String::len).max().unwrap_or(0).max(1);
        let mut data = Vec::with_capacity(width * values.len());
        for v in values {
            data.extend_from_slice(v.as_bytes());
            data.resize(data.len() + width - v.len(), b' ');
        }
        self.param(group, name, -1, &[width, values.len()], &data, desc)
    }

    /// The section padded to whole blocks, its block count in byte 3.
    fn finish(mut self) -> std::io::Result<Vec<u8>> {
        if let Some(at) = self.last_offset_at {
            self.bytes[at..at + 2].copy_from_slice(&[0, 0]);
        }
        let blocks = self.bytes.len().div_ceil(BLOCK);
        self.bytes[2] = u8::try_from(blocks)
            .map_err(|_| invalid_input("C3D parameter section over 255 blocks".into()))?;
        self.bytes.resize(blocks * BLOCK, 0);
        Ok(self.bytes)
    }
}

/// The position of a placed joint, as float32; `None` for an invalid point.
fn placed(k: Option<&Keypoint3d>) -> Option<[f32; 3]> {
    let k = k.filter(|k| k.confidence > 0.0)?;
    let p = [k.x as f32, k.y as f32, k.z as f32];
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// POINT:FRAMES: an integer word up to 65535 frames, else a float, as the
/// specification recommends (returns the bytes per element and the data).
fn frames_value(count: u32) -> (i8, Vec<u8>) {
    match u16::try_from(count) {
        Ok(n) => (2, n.to_le_bytes().to_vec()),
        Err(_) => (4, (count as f32).to_le_bytes().to_vec()),
    }
}

/// A 32-bit frame number as TRIAL's two 16-bit words, low word first.
fn field_words(frame: u32) -> [u16; 2] {
    [(frame & 0xffff) as u16, (frame >> 16) as u16]
}

/// Writes one C3D file of the points of `skeleton`: `rows` are (frame
/// number, the person's pose in that frame if any), frame numbers strictly
/// increasing; `person` says whose points they are (in POINT:DESCRIPTIONS).
pub fn write_c3d<W: Write>(
    out: &mut W,
    skeleton: Skeleton,
    rows: &[(u64, Option<&Pose3d>)],
    options: &C3dOptions,
    person: &str,
) -> std::io::Result<()> {
    let (Some(&(first_number, _)), Some(&(last_number, _))) = (rows.first(), rows.last()) else {
        return Err(invalid_input("no frame to write: a C3D file holds at least one".into()));
    };
    if let Some(w) = rows.windows(2).find(|w| w[1].0 <= w[0].0) {
        return Err(invalid_input(format!(
            "C3D frames must come in increasing frame order: frame {} after frame {}",
            w[1].0, w[0].0
        )));
    }
    let rate = options.rate_hz as f32;
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(invalid_input(format!("C3D rate {} Hz: must be positive", options.rate_hz)));
    }
    // C3D frames are 1-based; TRIAL's fields hold 32 bits.
    let c3d_frame = |n: u64| {
        n.checked_add(1).and_then(|f| u32::try_from(f).ok()).ok_or_else(|| {
            invalid_input(format!("frame {n}: past the 32-bit frame numbers of C3D"))
        })
    };
    let (first, last) = (c3d_frame(first_number)?, c3d_frame(last_number)?);
    let count = last - first + 1;
    let names = skeleton.joint_names();
    let points = u16::try_from(names.len())
        .map_err(|_| invalid_input(format!("{} points: over C3D's 65535", names.len())))?;

    // Float files still carry a scale: the largest coordinate over 32000.
    let largest = rows
        .iter()
        .filter_map(|(_, p)| *p)
        .flat_map(|p| p.keypoints.iter())
        .filter_map(|k| placed(Some(k)))
        .flatten()
        .fold(0.0f32, |m, v| m.max(v.abs()));
    let scale = if largest > 0.0 { -(largest / 32000.0) } else { -1.0 };

    const POINT: i8 = 1;
    const ANALOG: i8 = 2;
    const TRIAL: i8 = 3;
    const MANUFACTURER: i8 = 4;
    let labels: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    let descriptions: Vec<String> =
        names.iter().map(|_| format!("{} joint, {person}", skeleton.name())).collect();
    // The data start depends on the parameter section's size, which holds
    // it: a 16-bit value does not change that size, so build twice.
    let build = |data_start: u16| -> std::io::Result<Vec<u8>> {
        let mut p = Params::new();
        p.group(POINT, "POINT", "3D points")?;
        p.int16(POINT, "USED", &[points], "number of points per frame")?;
        let (size, frames) = frames_value(count);
        p.param(POINT, "FRAMES", size, &[], &frames, "number of frames")?;
        p.float(POINT, "SCALE", scale, "negative: float data; largest coordinate / 32000")?;
        p.float(POINT, "RATE", rate, "frames per second")?;
        p.int16(POINT, "DATA_START", &[data_start], "first block of the data")?;
        p.string(POINT, "UNITS", "mm", "length unit")?;
        p.strings(POINT, "LABELS", &labels, "joint names")?;
        p.strings(POINT, "DESCRIPTIONS", &descriptions, "")?;
        p.group(ANALOG, "ANALOG", "analog data: none")?;
        p.int16(ANALOG, "USED", &[0], "number of analog channels")?;
        p.float(ANALOG, "RATE", 0.0, "no analog samples")?;
        p.group(TRIAL, "TRIAL", "frame range")?;
        p.int16(TRIAL, "ACTUAL_START_FIELD", &field_words(first), "first frame")?;
        p.int16(TRIAL, "ACTUAL_END_FIELD", &field_words(last), "last frame")?;
        p.group(MANUFACTURER, "MANUFACTURER", "the writer")?;
        p.string(MANUFACTURER, "SOFTWARE", "sweeppose", "")?;
        p.string(MANUFACTURER, "VERSION_LABEL", env!("CARGO_PKG_VERSION"), "")?;
        p.finish()
    };
    let blocks = build(0)?.len() / BLOCK;
    let data_start = u16::from(PARAMETER_BLOCK) + blocks as u16;
    let params = build(data_start)?;

    let mut header = [0u8; BLOCK];
    let mut word = |n: usize, bytes: &[u8]| {
        header[2 * (n - 1)..2 * (n - 1) + bytes.len()].copy_from_slice(bytes)
    };
    word(1, &[PARAMETER_BLOCK, 0x50]);
    word(2, &points.to_le_bytes());
    // Words 4-5 hold 16 bits: past that, 1..65535 and the exact range in
    // TRIAL, as the specification recommends.
    let (head_first, head_last) = match (u16::try_from(first), u16::try_from(last)) {
        (Ok(f), Ok(l)) => (f, l),
        _ => (1, u16::try_from(count).unwrap_or(u16::MAX)),
    };
    word(4, &head_first.to_le_bytes());
    word(5, &head_last.to_le_bytes());
    word(7, &scale.to_le_bytes());
    word(9, &data_start.to_le_bytes());
    word(11, &rate.to_le_bytes());
    word(150, &12345u16.to_le_bytes());
    out.write_all(&header)?;
    out.write_all(&params)?;

    let invalid = [0.0, 0.0, 0.0, INVALID];
    let mut record = Vec::with_capacity(names.len() * 16);
    let mut next = rows.iter().peekable();
    for number in first_number..=last_number {
        let pose = match next.peek() {
            Some((n, pose)) if *n == number => {
                next.next();
                *pose
            }
            _ => None,
        };
        record.clear();
        for j in 0..names.len() {
            let w = match placed(pose.and_then(|p| p.keypoints.get(j))) {
                Some([x, y, z]) => [x, y, z, 0.0],
                None => invalid,
            };
            for v in w {
                record.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.write_all(&record)?;
    }
    let data_bytes = count as usize * names.len() * 16;
    out.write_all(&vec![0u8; data_bytes.div_ceil(BLOCK) * BLOCK - data_bytes])?;
    out.flush()
}

/// The file of track `id` for the output path `path`: `<stem>_track<id>.c3d`,
/// named as TRC's ([`super::trc::track_path`]).
pub fn track_path(path: &Path, id: u64) -> PathBuf {
    super::trc::track_path(path, id).with_extension("c3d")
}

/// Buffers frames and writes the C3D file(s) on `finish`.
pub struct C3dWriter {
    files: PersonFiles,
    options: C3dOptions,
}

impl C3dWriter {
    pub fn new(path: impl Into<PathBuf>, options: C3dOptions) -> Self {
        C3dWriter { files: PersonFiles::new(path.into()), options }
    }

    /// The files written by `finish`.
    pub fn written(&self) -> &[PathBuf] {
        self.files.written()
    }
}

impl PoseWriter for C3dWriter {
    fn write_frame(&mut self, frame: &Frame3d, skeleton: Skeleton) -> std::io::Result<()> {
        self.files.push(frame, skeleton);
        Ok(())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        let options = &self.options;
        self.files.finish(options.per_track, track_path, |out, _, skeleton, rows, person| {
            write_c3d(out, skeleton, rows, options, person)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// A parameter as read: bytes per element, dimensions, data.
    type Param = (i8, Vec<u8>, Vec<u8>);

    /// What the tests read back: the fields this writer writes, decoded
    /// independently of it (offsets followed as a C3D reader follows them).
    struct Read {
        header: Vec<u16>,
        scale: f32,
        rate: f32,
        processor: u8,
        param_blocks: u8,
        /// "GROUP:NAME" → the parameter.
        params: HashMap<String, Param>,
        frames: Vec<Vec<[f32; 4]>>,
        len: usize,
    }

    impl Read {
        fn int16(&self, key: &str) -> Vec<u16> {
            let (size, _, data) = &self.params[key];
            assert_eq!(*size, 2, "{key}");
            data.chunks(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()
        }

        fn float(&self, key: &str) -> f32 {
            let (size, dims, data) = &self.params[key];
            assert_eq!((*size, dims.len()), (4, 0), "{key}");
            f32::from_le_bytes(data[..4].try_into().unwrap())
        }

        fn strings(&self, key: &str) -> Vec<String> {
            let (size, dims, data) = &self.params[key];
            assert_eq!(*size, -1, "{key}");
            let width = dims[0] as usize;
            data.chunks(width).map(|c| String::from_utf8_lossy(c).trim_end().to_string()).collect()
        }
    }

    fn read(bytes: &[u8]) -> Read {
        let word = |n: usize| u16::from_le_bytes([bytes[2 * n - 2], bytes[2 * n - 1]]);
        let f32_at = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        let header: Vec<u16> = (1..=256).map(word).collect();
        let start = (bytes[0] as usize - 1) * BLOCK;
        let (param_blocks, processor) = (bytes[start + 2], bytes[start + 3]);
        let end = start + param_blocks as usize * BLOCK;
        let mut groups: HashMap<i8, String> = HashMap::new();
        let mut raw: Vec<(i8, String, Param)> = Vec::new();
        let mut at = start + 4;
        while at < end {
            let (len, id) = (bytes[at] as i8, bytes[at + 1] as i8);
            if len == 0 || id == 0 {
                break;
            }
            let name = String::from_utf8(bytes[at + 2..at + 2 + len as usize].to_vec()).unwrap();
            let off_at = at + 2 + len as usize;
            let offset = i16::from_le_bytes([bytes[off_at], bytes[off_at + 1]]);
            let body = off_at + 2;
            if id < 0 {
                groups.insert(-id, name);
            } else {
                let size = bytes[body] as i8;
                let ndims = bytes[body + 1] as usize;
                let dims = bytes[body + 2..body + 2 + ndims].to_vec();
                let n: usize = dims.iter().map(|&d| d as usize).product();
                let data_at = body + 2 + ndims;
                let data = bytes[data_at..data_at + n * size.unsigned_abs() as usize].to_vec();
                raw.push((id, name, (size, dims, data)));
            }
            if offset == 0 {
                break;
            }
            at = off_at + offset as usize;
        }
        let params = raw
            .into_iter()
            .map(|(id, name, param)| (format!("{}:{name}", groups[&id]), param))
            .collect();
        let points = header[1] as usize;
        let frame_count = (header[4] - header[3] + 1) as usize;
        let mut frames = Vec::new();
        let mut at = (header[8] as usize - 1) * BLOCK;
        for _ in 0..frame_count {
            let frame = (0..points)
                .map(|_| {
                    let p = [f32_at(at), f32_at(at + 4), f32_at(at + 8), f32_at(at + 12)];
                    at += 16;
                    p
                })
                .collect();
            frames.push(frame);
        }
        Read {
            scale: f32_at(12),
            rate: f32_at(20),
            header,
            processor,
            param_blocks,
            params,
            frames,
            len: bytes.len(),
        }
    }

    fn pose(x: f64, score: f64, track_id: Option<u64>) -> Pose3d {
        let mut keypoints: Vec<Keypoint3d> = (0..17)
            .map(|j| Keypoint3d { x: x + j as f64, y: 2000.0, z: 1500.5, confidence: 0.8 })
            .collect();
        keypoints[3] = Keypoint3d::default();
        keypoints[4].z = f64::NAN;
        Pose3d { keypoints, score, track_id }
    }

    fn write(rows: &[(u64, Option<&Pose3d>)], options: &C3dOptions) -> Read {
        let mut buf = Vec::new();
        write_c3d(&mut buf, Skeleton::Coco17, rows, options, "track 7").unwrap();
        read(&buf)
    }

    #[test]
    fn c3d_header_and_parameters_decode_to_what_was_written() {
        let (a, b) = (pose(100.0, 0.5, None), pose(-3200.0, 0.9, None));
        let options = C3dOptions { rate_hz: 60.0, ..Default::default() };
        let r = write(&[(9, Some(&a)), (10, None), (11, Some(&b))], &options);
        assert_eq!(r.header[0].to_le_bytes(), [2, 0x50], "parameters in block 2, key 0x50");
        assert_eq!(&r.header[1..6], [17, 0, 10, 12, 0], "points, analog, first, last, gap");
        assert_eq!(r.processor, 84, "Intel");
        assert_eq!(r.header[149], 12345);
        let scale = -(3200.0f32 / 32000.0);
        assert_eq!((r.scale, r.rate), (scale, 60.0));
        assert_eq!(r.float("POINT:SCALE"), r.scale, "the header's copy is the parameter's");
        assert_eq!(r.float("POINT:RATE"), r.rate);
        assert_eq!(r.int16("POINT:USED"), [17]);
        assert_eq!(r.int16("POINT:FRAMES"), [3]);
        assert_eq!(r.int16("POINT:DATA_START"), [r.header[8]]);
        assert_eq!(r.header[8], 2 + u16::from(r.param_blocks), "data right after the parameters");
        assert_eq!(r.strings("POINT:UNITS"), ["mm"]);
        let labels = r.strings("POINT:LABELS");
        assert_eq!(labels.len(), 17);
        assert_eq!((labels[0].as_str(), labels[16].as_str()), ("nose", "right_ankle"));
        assert_eq!(labels, Skeleton::Coco17.joint_names());
        assert_eq!(r.strings("POINT:DESCRIPTIONS")[0], "coco17 joint, track 7");
        assert_eq!(r.int16("ANALOG:USED"), [0]);
        assert_eq!(r.float("ANALOG:RATE"), 0.0);
        assert_eq!(r.int16("TRIAL:ACTUAL_START_FIELD"), [10, 0]);
        assert_eq!(r.int16("TRIAL:ACTUAL_END_FIELD"), [12, 0]);
        assert_eq!(r.strings("MANUFACTURER:SOFTWARE"), ["sweeppose"]);
        // Header, parameters, 3 frames × 17 points × 16 bytes, padded to blocks.
        assert_eq!(r.len, (1 + r.param_blocks as usize + 2) * BLOCK);
        assert_eq!(r.frames[0][0], [100.0, 2000.0, 1500.5, 0.0], "placed: residual 0");
        assert_eq!(r.frames[2][16], [-3184.0, 2000.0, 1500.5, 0.0]);
    }

    #[test]
    fn missing_joints_absent_people_and_skipped_frames_are_invalid_points() {
        let a = pose(100.0, 0.5, None);
        let r = write(&[(0, Some(&a)), (1, None), (3, Some(&a))], &C3dOptions::default());
        assert_eq!(r.frames.len(), 4, "frame 2, not given, is still a frame");
        assert_eq!(r.int16("POINT:FRAMES"), [4]);
        let invalid = [0.0, 0.0, 0.0, -1.0];
        assert_eq!(r.frames[0][3], invalid, "confidence 0");
        assert_eq!(r.frames[0][4], invalid, "a NaN coordinate");
        assert_eq!(r.frames[0][5][3], 0.0);
        assert!(r.frames[1].iter().chain(&r.frames[2]).all(|p| *p == invalid), "absent");
        assert_eq!(r.frames[3][0], [100.0, 2000.0, 1500.5, 0.0]);
        // Nobody placed at all: still a valid (negative) scale.
        let r = write(&[(0, None)], &C3dOptions::default());
        assert_eq!((r.scale, r.float("POINT:SCALE")), (-1.0, -1.0));
    }

    #[test]
    fn frame_numbers_past_16_bits_go_to_the_trial_fields() {
        let a = pose(0.0, 0.5, None);
        let r = write(&[(69_999, Some(&a)), (70_000, Some(&a))], &C3dOptions::default());
        assert_eq!(&r.header[3..5], [1, 2], "header range 1..count");
        assert_eq!(r.int16("TRIAL:ACTUAL_START_FIELD"), [(70_000 - 65_536) as u16, 1]);
        assert_eq!(r.int16("TRIAL:ACTUAL_END_FIELD"), [(70_001 - 65_536) as u16, 1]);
        assert_eq!(r.frames.len(), 2);
        // More frames than a word holds: POINT:FRAMES becomes a float.
        assert_eq!(frames_value(65_535), (2, 65_535u16.to_le_bytes().to_vec()));
        assert_eq!(frames_value(100_000), (4, 100_000f32.to_le_bytes().to_vec()));
    }

    #[test]
    fn bad_c3d_input_is_refused_with_a_reason() {
        let a = pose(0.0, 0.5, None);
        let mut buf = Vec::new();
        let mut go = |rows: &[(u64, Option<&Pose3d>)], rate_hz: f64| {
            let options = C3dOptions { rate_hz, ..Default::default() };
            write_c3d(&mut buf, Skeleton::Coco17, rows, &options, "").unwrap_err().to_string()
        };
        assert!(go(&[], 30.0).contains("no frame"));
        let e = go(&[(5, Some(&a)), (5, None)], 30.0);
        assert!(e.contains("frame 5 after frame 5"), "{e}");
        assert!(go(&[(0, Some(&a))], 0.0).contains("must be positive"));
        assert!(go(&[(u64::MAX, Some(&a))], 30.0).contains("32-bit"));
    }

    #[test]
    fn best_pose_per_frame_without_tracking_and_one_c3d_per_track_with_it() {
        let dir = tempfile::tempdir().unwrap();
        let frames = [
            Frame3d { number: 0, poses: vec![pose(0.0, 0.4, Some(2)), pose(500.0, 0.9, None)] },
            Frame3d { number: 1, poses: vec![pose(10.0, 0.4, Some(2)), pose(600.0, 0.9, Some(5))] },
        ];
        let path = dir.path().join("poses.c3d");
        let run = |per_track: bool| {
            let mut w = C3dWriter::new(&path, C3dOptions { per_track, ..Default::default() });
            for f in &frames {
                w.write_frame(f, Skeleton::Coco17).unwrap();
            }
            w.finish().map(|()| w.written().to_vec())
        };
        assert_eq!(run(false).unwrap(), std::slice::from_ref(&path));
        let r = read(&std::fs::read(&path).unwrap());
        assert_eq!((r.frames[0][0][0], r.frames[1][0][0]), (500.0, 600.0), "highest score");

        let t2 = dir.path().join("poses_track2.c3d");
        let t5 = dir.path().join("poses_track5.c3d");
        assert_eq!(run(true).unwrap(), [t2.clone(), t5.clone()]);
        assert_eq!(track_path(&path, 2), t2);
        let (r2, r5) = (read(&std::fs::read(&t2).unwrap()), read(&std::fs::read(&t5).unwrap()));
        assert_eq!((r2.frames[0][0][0], r2.frames[1][0][0]), (0.0, 10.0));
        assert_eq!(r5.frames.len(), 2, "every frame, the track's absence included");
        assert_eq!((r5.frames[0][0][3], r5.frames[1][0][0]), (-1.0, 600.0));
        assert_eq!(r5.strings("POINT:DESCRIPTIONS")[0], "coco17 joint, track 5");

        // Tracking on but nobody confirmed: an error, not a silent empty run.
        let mut w = C3dWriter::new(&path, C3dOptions { per_track: true, ..Default::default() });
        w.write_frame(&Frame3d { number: 0, poses: vec![pose(0.0, 0.5, None)] }, Skeleton::Coco17)
            .unwrap();
        assert!(w.finish().unwrap_err().to_string().contains("no track was confirmed"));
    }
}
