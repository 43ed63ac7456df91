//! OpenCV `FileStorage` YAML calibration as EasyMocap writes it: `intri.yml` + `extri.yml`.
//!
//! Wire format (both files start with `%YAML:1.0`, then `---`):
//! - `intri.yml`: `names` (list of camera names, flow `["2", "3"]` or block
//!   `- "2"`), and per camera `K_<cam>` 3x3 px, `dist_<cam>` 1x5 or 5x1
//!   `[k1, k2, p1, p2, k3]` (4 numbers also accepted), optional `H_<cam>` /
//!   `W_<cam>` image height / width in px.
//! - `extri.yml`: per camera `R_<cam>` Rodrigues 3x1 (or 1x3) and/or `Rot_<cam>`
//!   3x3, and `T_<cam>` 3x1, world to camera: `x_cam = Rot X + T`. `T` is in the
//!   file's length unit, [`CalibrationOptions::yaml_mm_per_unit`] mm each
//!   (default 1000: metres, as EasyMocap uses).
//! - Matrices are `!!opencv-matrix` maps with `rows`, `cols`, `dt` and `data`
//!   (row-major; the list may span lines).
//!
//! The path may name either file or the folder holding both; the other file is
//! looked for beside it. Cameras come in the order of `names` (intri's, else
//! extri's). When both `Rot_` and `R_` are present they must agree to 1e-6.
//! Without `H_`/`W_` the image size comes from [`CalibrationOptions::image_size`],
//! else it is estimated as `(2 cx, 2 cy)` with a note.
//!
//! The YAML is read by the small parser below, not a YAML crate: serde YAML
//! crates reject the `%YAML:1.0` directive and the `!!opencv-matrix` tag as
//! OpenCV writes them, and this subset (top-level `key: value`, matrix blocks,
//! string lists, scalars) is all `FileStorage` produces for a calibration.

use super::{
    Calibration, CalibrationFormat, CalibrationOptions, check_rotation, image_side,
    intrinsics_from_k, rotation_from_rodrigues, size_from_principal_point,
};
use crate::{ReadError, check_finite, read_text};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};
use sweeppose_core::camera::{Camera, Distortion};
use sweeppose_core::rig::Rig;

/// One top-level value of a `FileStorage` YAML file.
#[derive(Debug, Clone, PartialEq)]
enum Node {
    Scalar(String),
    List(Vec<String>),
    Matrix {
        rows: usize,
        cols: usize,
        data: Vec<f64>,
    },
    /// A nested map, a flow map or another tag: its key is known, it is never read.
    Other,
}

#[derive(Debug, Clone, PartialEq)]
struct Entry {
    key: String,
    /// 1-based line of the key.
    line: usize,
    node: Node,
}

/// A parsed file: its top-level entries in file order.
struct Document<'a> {
    path: &'a Path,
    entries: Vec<Entry>,
}

fn indent_of(line: &str) -> usize {
    line.len() - line.trim_start_matches([' ', '\t']).len()
}

/// Removes a `# comment` that is not inside quotes.
fn strip_comment(s: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '#') if prev_space => return s[..i].trim_end(),
            _ => {}
        }
        prev_space = c == ' ' || c == '\t';
    }
    s
}

fn unquote(s: &str) -> String {
    let s = s.trim();
    if s.len() >= 2 && s.starts_with('"') && s.ends_with('"') {
        let mut out = String::new();
        let mut chars = s[1..s.len() - 1].chars();
        while let Some(c) = chars.next() {
            if c == '\\' {
                match chars.next() {
                    Some('n') => out.push('\n'),
                    Some('t') => out.push('\t'),
                    Some(other) => out.push(other),
                    None => out.push('\\'),
                }
            } else {
                out.push(c);
            }
        }
        out
    } else if s.len() >= 2 && s.starts_with('\'') && s.ends_with('\'') {
        s[1..s.len() - 1].replace("''", "'")
    } else {
        s.to_string()
    }
}

/// Splits `key: rest` at the first colon followed by a blank or the end.
fn split_key(s: &str) -> Option<(String, &str)> {
    if let Some(quoted) = s.strip_prefix('"') {
        let end = quoted.find('"')?;
        let rest = quoted[end + 1..].trim_start().strip_prefix(':')?;
        return Some((quoted[..end].to_string(), rest.trim()));
    }
    let bytes = s.as_bytes();
    let i = (0..bytes.len()).find(|&i| {
        bytes[i] == b':' && bytes.get(i + 1).is_none_or(|b| *b == b' ' || *b == b'\t')
    })?;
    let key = s[..i].trim();
    if key.is_empty() {
        return None;
    }
    Some((key.to_string(), s[i + 1..].trim()))
}

/// Splits a flow list's inside at commas outside quotes. A trailing comma is allowed.
fn split_items(inside: &str) -> Result<Vec<String>, String> {
    let mut items = Vec::new();
    let mut current = String::new();
    let mut quote = None;
    for c in inside.chars() {
        match (quote, c) {
            (None, '"' | '\'') => {
                quote = Some(c);
                current.push(c);
            }
            (Some(q), _) if c == q => {
                quote = None;
                current.push(c);
            }
            (None, ',') => items.push(std::mem::take(&mut current)),
            _ => current.push(c),
        }
    }
    if quote.is_some() {
        return Err("a quoted item is never closed".into());
    }
    items.push(current);
    if items.last().is_some_and(|s| s.trim().is_empty()) {
        items.pop();
    }
    if items.iter().any(|s| s.trim().is_empty()) {
        return Err("empty item between commas".into());
    }
    Ok(items.iter().map(|s| unquote(s)).collect())
}

/// `FileStorage` writes non-finite values as `.nan`, `.inf`, `-.inf`.
fn parse_number(s: &str) -> Option<f64> {
    let t = s.trim();
    match t.to_ascii_lowercase().as_str() {
        ".nan" => Some(f64::NAN),
        ".inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" => Some(f64::NEG_INFINITY),
        _ => t.parse().ok(),
    }
}

struct Parser<'a> {
    path: &'a Path,
    lines: Vec<&'a str>,
    /// Index of the next line to read.
    next: usize,
}

impl<'a> Parser<'a> {
    fn err(&self, line: usize, key: Option<&str>, message: impl Into<String>) -> ReadError {
        let place = match key {
            Some(k) => format!("line {line}, key \"{k}\""),
            None => format!("line {line}"),
        };
        ReadError::format(self.path, place, message)
    }

    fn is_blank(line: &str) -> bool {
        let t = line.trim();
        t.is_empty() || t.starts_with('#')
    }

    /// The next non-blank line that is indented, without consuming it.
    fn peek_indented(&self) -> Option<(usize, &'a str)> {
        let mut i = self.next;
        while i < self.lines.len() && Self::is_blank(self.lines[i]) {
            i += 1;
        }
        let line = *self.lines.get(i)?;
        (indent_of(line) > 0).then_some((i, line))
    }

    /// Skips every following indented (or blank) line.
    fn skip_block(&mut self) {
        while let Some((i, _)) = self.peek_indented() {
            self.next = i + 1;
        }
    }

    /// Gathers a bracketed flow value that starts in `first` and may go on over
    /// the following lines; returns what is between the brackets.
    fn gather(
        &mut self,
        start_line: usize,
        key: &str,
        first: &str,
        open: char,
        close: char,
    ) -> Result<String, ReadError> {
        let mut text = String::new();
        let mut depth = 0usize;
        let mut quote = None;
        let mut piece = first;
        loop {
            for (i, c) in piece.char_indices() {
                match (quote, c) {
                    (None, '"' | '\'') => quote = Some(c),
                    (Some(q), _) if c == q => quote = None,
                    (None, _) if c == open => depth += 1,
                    (None, _) if c == close => {
                        depth = depth.saturating_sub(1);
                        if depth == 0 {
                            text.push_str(&piece[..i]);
                            let after = strip_comment(piece[i + 1..].trim());
                            if !after.is_empty() {
                                return Err(self.err(
                                    self.next,
                                    Some(key),
                                    format!("unexpected text after '{close}': {after}"),
                                ));
                            }
                            // Drop the opening bracket kept at the front.
                            return Ok(text[1..].to_string());
                        }
                    }
                    _ => {}
                }
            }
            text.push_str(piece);
            text.push(' ');
            match self.lines.get(self.next) {
                Some(line) => {
                    piece = line.trim();
                    self.next += 1;
                }
                None => {
                    return Err(self.err(
                        start_line,
                        Some(key),
                        format!("'{open}' is never closed (file truncated?)"),
                    ));
                }
            }
        }
    }

    /// Reads the indented `rows/cols/dt/data` map after an `!!opencv-matrix` tag.
    fn matrix(&mut self, line: usize, key: &str) -> Result<Node, ReadError> {
        let (mut rows, mut cols, mut dt, mut data) = (None, None, None, None);
        while let Some((i, text)) = self.peek_indented() {
            self.next = i + 1;
            let here = i + 1;
            let Some((field, rest)) = split_key(text.trim()) else {
                return Err(self.err(here, Some(key), "expected 'field: value' in a matrix"));
            };
            let rest = strip_comment(rest);
            let whole = |v: &str| -> Result<usize, ReadError> {
                v.trim().parse().map_err(|_| {
                    self.err(
                        here,
                        Some(key),
                        format!("matrix \"{field}\" must be a whole number, got '{v}'"),
                    )
                })
            };
            match field.as_str() {
                "rows" => rows = Some(whole(rest)?),
                "cols" => cols = Some(whole(rest)?),
                "dt" => dt = Some(unquote(rest)),
                "data" => {
                    if !rest.starts_with('[') {
                        return Err(self.err(here, Some(key), "matrix \"data\" must be a [list]"));
                    }
                    let inside = self.gather(here, key, rest, '[', ']')?;
                    let items = split_items(&inside)
                        .map_err(|m| self.err(here, Some(key), format!("matrix \"data\": {m}")))?;
                    let mut numbers = Vec::with_capacity(items.len());
                    for (n, item) in items.iter().enumerate() {
                        numbers.push(parse_number(item).ok_or_else(|| {
                            self.err(
                                here,
                                Some(key),
                                format!("matrix \"data\" item {n} is not a number: '{item}'"),
                            )
                        })?);
                    }
                    data = Some(numbers);
                }
                other => {
                    return Err(self.err(
                        here,
                        Some(key),
                        format!("unexpected matrix field \"{other}\""),
                    ));
                }
            }
        }
        let missing = |what: &str| self.err(line, Some(key), format!("matrix has no \"{what}\""));
        let rows = rows.ok_or_else(|| missing("rows"))?;
        let cols = cols.ok_or_else(|| missing("cols"))?;
        let dt = dt.ok_or_else(|| missing("dt"))?;
        let data = data.ok_or_else(|| missing("data"))?;
        // Single-channel numeric types only; "3d" and the like are image-style data.
        if !matches!(dt.as_str(), "u" | "c" | "w" | "s" | "i" | "f" | "d") {
            return Err(self.err(
                line,
                Some(key),
                format!("matrix element type dt: '{dt}' is not a single-channel number type"),
            ));
        }
        if data.len() != rows * cols {
            return Err(self.err(
                line,
                Some(key),
                format!(
                    "matrix is {rows}x{cols} but \"data\" has {} numbers (file truncated?)",
                    data.len()
                ),
            ));
        }
        Ok(Node::Matrix { rows, cols, data })
    }

    fn value(&mut self, line: usize, key: &str, rest: &str) -> Result<Node, ReadError> {
        let rest = strip_comment(rest);
        if let Some(after) = rest.strip_prefix("!!opencv-matrix") {
            if !after.trim().is_empty() {
                return Err(self.err(
                    line,
                    Some(key),
                    "only block-style matrices are read (rows, cols, dt, data on their own lines)",
                ));
            }
            return self.matrix(line, key);
        }
        if rest.starts_with("!!") {
            self.skip_block();
            return Ok(Node::Other);
        }
        if rest.starts_with('[') {
            let inside = self.gather(line, key, rest, '[', ']')?;
            let items = split_items(&inside).map_err(|m| self.err(line, Some(key), m))?;
            return Ok(Node::List(items));
        }
        if rest.starts_with('{') {
            self.gather(line, key, rest, '{', '}')?;
            return Ok(Node::Other);
        }
        if !rest.is_empty() {
            return Ok(Node::Scalar(unquote(rest)));
        }
        match self.peek_indented() {
            None => Ok(Node::Scalar(String::new())),
            Some((_, first)) if first.trim_start().starts_with('-') => {
                let mut items = Vec::new();
                while let Some((i, text)) = self.peek_indented() {
                    let t = text.trim();
                    let item = t.strip_prefix('-').filter(|r| r.is_empty() || r.starts_with(' '));
                    let Some(item) = item else {
                        return Err(self.err(
                            i + 1,
                            Some(key),
                            format!("expected a list item '- value', got '{t}'"),
                        ));
                    };
                    self.next = i + 1;
                    items.push(unquote(strip_comment(item)));
                }
                Ok(Node::List(items))
            }
            Some(_) => {
                self.skip_block();
                Ok(Node::Other)
            }
        }
    }
}

fn parse_document<'a>(path: &'a Path, text: &str) -> Result<Document<'a>, ReadError> {
    let mut p = Parser { path, lines: text.lines().collect(), next: 0 };
    let mut entries: Vec<Entry> = Vec::new();
    while let Some(&raw) = p.lines.get(p.next) {
        p.next += 1;
        let line = p.next;
        let t = raw.trim();
        if Parser::is_blank(raw) || t == "---" || t == "..." || t.starts_with('%') {
            continue;
        }
        if indent_of(raw) > 0 {
            return Err(p.err(line, None, "unexpected indentation (expected 'key: value')"));
        }
        let Some((key, rest)) = split_key(t) else {
            return Err(p.err(line, None, format!("expected 'key: value', got '{t}'")));
        };
        let node = p.value(line, &key, rest)?;
        if let Some(first) = entries.iter().find(|e| e.key == key) {
            return Err(p.err(
                line,
                Some(&key),
                format!("key appears twice (first on line {})", first.line),
            ));
        }
        entries.push(Entry { key, line, node });
    }
    if entries.is_empty() {
        return Err(ReadError::format(path, "whole file", "no entries (empty or truncated file)"));
    }
    Ok(Document { path, entries })
}

/// A matrix as read: shape, row-major data, and the line of its key.
struct Mat<'d> {
    rows: usize,
    cols: usize,
    data: &'d [f64],
    line: usize,
}

impl Document<'_> {
    fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn has_prefix(&self, prefix: &str) -> bool {
        self.entries.iter().any(|e| e.key.starts_with(prefix))
    }

    fn place(&self, camera: &str, key: &str, line: Option<usize>) -> String {
        match line {
            Some(l) => format!("camera \"{camera}\", key \"{key}\" (line {l})"),
            None => format!("camera \"{camera}\", key \"{key}\""),
        }
    }

    /// The matrix at `key`, if present; any other kind of value is an error.
    fn matrix(&self, camera: &str, key: &str) -> Result<Option<Mat<'_>>, ReadError> {
        let Some(e) = self.get(key) else {
            return Ok(None);
        };
        match &e.node {
            Node::Matrix { rows, cols, data } => {
                let place = self.place(camera, key, Some(e.line));
                check_finite(self.path, &place, "data", data)?;
                Ok(Some(Mat { rows: *rows, cols: *cols, data, line: e.line }))
            }
            _ => Err(ReadError::format(
                self.path,
                self.place(camera, key, Some(e.line)),
                "expected an !!opencv-matrix",
            )),
        }
    }

    fn required_matrix(&self, camera: &str, key: &str) -> Result<Mat<'_>, ReadError> {
        self.matrix(camera, key)?
            .ok_or_else(|| ReadError::format(self.path, self.place(camera, key, None), "missing"))
    }

    /// The matrix as a vector of `n` numbers (1xn or nx1).
    fn vector<'d>(
        &self,
        camera: &str,
        key: &str,
        m: &Mat<'d>,
        n: &[usize],
    ) -> Result<&'d [f64], ReadError> {
        if (m.rows == 1 || m.cols == 1) && n.contains(&m.data.len()) {
            return Ok(m.data);
        }
        let wanted: Vec<String> = n.iter().map(|k| format!("1x{k} or {k}x1")).collect();
        Err(ReadError::format(
            self.path,
            self.place(camera, key, Some(m.line)),
            format!("expected {}, got {}x{}", wanted.join(" or "), m.rows, m.cols),
        ))
    }

    fn shaped<'d>(
        &self,
        camera: &str,
        key: &str,
        m: &Mat<'d>,
        rows: usize,
        cols: usize,
    ) -> Result<&'d [f64], ReadError> {
        if m.rows == rows && m.cols == cols {
            return Ok(m.data);
        }
        Err(ReadError::format(
            self.path,
            self.place(camera, key, Some(m.line)),
            format!("expected {rows}x{cols}, got {}x{}", m.rows, m.cols),
        ))
    }

    /// An optional whole-number scalar such as `H_2: 1080`.
    fn size(&self, camera: &str, key: &str) -> Result<Option<u32>, ReadError> {
        let Some(e) = self.get(key) else {
            return Ok(None);
        };
        let place = self.place(camera, key, Some(e.line));
        let value = match &e.node {
            Node::Scalar(s) => parse_number(s),
            _ => None,
        }
        .ok_or_else(|| ReadError::format(self.path, place.clone(), "expected a number"))?;
        // `image_side` adds its own field name; the key is the field here.
        let side =
            image_side(self.path, &format!("camera \"{camera}\" (line {})", e.line), key, value)?;
        Ok(Some(side))
    }

    fn names(&self) -> Result<Option<Vec<String>>, ReadError> {
        let Some(e) = self.get("names") else {
            return Ok(None);
        };
        match &e.node {
            Node::List(items) if !items.is_empty() => Ok(Some(items.clone())),
            Node::List(_) => Err(ReadError::format(
                self.path,
                format!("line {}, key \"names\"", e.line),
                "the list of camera names is empty",
            )),
            _ => Err(ReadError::format(
                self.path,
                format!("line {}, key \"names\"", e.line),
                "expected a list of camera names",
            )),
        }
    }
}

/// Finds `(intri, extri)` from a folder or either file.
fn locate(path: &Path) -> Result<(PathBuf, PathBuf), ReadError> {
    if path.is_dir() {
        let pick = |stem: &str| {
            let yml = path.join(format!("{stem}.yml"));
            let yaml = path.join(format!("{stem}.yaml"));
            if !yml.exists() && yaml.exists() { yaml } else { yml }
        };
        return Ok((pick("intri"), pick("extri")));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if name.contains("intri") {
        return Ok((path.to_path_buf(), dir.join(name.replacen("intri", "extri", 1))));
    }
    if name.contains("extri") {
        return Ok((dir.join(name.replacen("extri", "intri", 1)), path.to_path_buf()));
    }
    // A renamed file: tell the two apart by content (intrinsics have K_ keys).
    let text = read_text(path)?;
    let doc = parse_document(path, &text)?;
    let intrinsics = doc.has_prefix("K_");
    if intrinsics && (doc.has_prefix("R_") || doc.has_prefix("Rot_")) {
        // One file with both key sets (as `write_calibration` writes a
        // `*.yml` path that is not named intri or extri).
        Ok((path.to_path_buf(), path.to_path_buf()))
    } else if intrinsics {
        Ok((path.to_path_buf(), dir.join("extri.yml")))
    } else {
        Ok((dir.join("intri.yml"), path.to_path_buf()))
    }
}

fn read_camera(
    intri: &Document<'_>,
    extri: &Document<'_>,
    name: &str,
    options: &CalibrationOptions,
    notes: &mut Vec<String>,
) -> Result<Camera, ReadError> {
    let k_key = format!("K_{name}");
    let k = intri.required_matrix(name, &k_key)?;
    let k_data = intri.shaped(name, &k_key, &k, 3, 3)?;
    let k_place = intri.place(name, &k_key, Some(k.line));
    let intr = intrinsics_from_k(intri.path, &k_place, "data", k_data)?;

    let dist_key = format!("dist_{name}");
    let distortion = match intri.matrix(name, &dist_key)? {
        None => Distortion::NONE,
        Some(m) => {
            let d = intri.vector(name, &dist_key, &m, &[4, 5])?;
            Distortion::BrownConrady {
                k1: d[0],
                k2: d[1],
                p1: d[2],
                p2: d[3],
                k3: d.get(4).copied().unwrap_or(0.0),
            }
        }
    };

    let rot_key = format!("Rot_{name}");
    let rvec_key = format!("R_{name}");
    let from_matrix = match extri.matrix(name, &rot_key)? {
        Some(m) => {
            let r = Matrix3::from_row_slice(extri.shaped(name, &rot_key, &m, 3, 3)?);
            check_rotation(extri.path, &extri.place(name, &rot_key, Some(m.line)), "data", &r)?;
            Some(r)
        }
        None => None,
    };
    let from_rodrigues = match extri.matrix(name, &rvec_key)? {
        Some(m) => {
            let v = extri.vector(name, &rvec_key, &m, &[3])?;
            Some((rotation_from_rodrigues(&Vector3::new(v[0], v[1], v[2])), m.line))
        }
        None => None,
    };
    let rotation = match (from_matrix, from_rodrigues) {
        (Some(r), Some((rv, line))) => {
            let diff = (r - rv).abs().max();
            if diff > 1e-6 {
                return Err(ReadError::format(
                    extri.path,
                    extri.place(name, &rvec_key, Some(line)),
                    format!("disagrees with \"{rot_key}\" by {diff:.2e} (more than 1e-6)"),
                ));
            }
            r
        }
        (Some(r), None) => r,
        (None, Some((rv, _))) => rv,
        (None, None) => {
            return Err(ReadError::format(
                extri.path,
                format!("camera \"{name}\""),
                format!("missing both \"{rot_key}\" and \"{rvec_key}\""),
            ));
        }
    };
    let t_key = format!("T_{name}");
    let t = extri.required_matrix(name, &t_key)?;
    let t = extri.vector(name, &t_key, &t, &[3])?;
    let t_mm = Vector3::new(t[0], t[1], t[2]) * options.yaml_mm_per_unit;

    let height = intri.size(name, &format!("H_{name}"))?;
    let width = intri.size(name, &format!("W_{name}"))?;
    let (width, height) = match (width, height, options.image_size) {
        (Some(w), Some(h), _) => (w, h),
        (_, _, Some(size)) => size,
        (w, h, None) => {
            let guess = size_from_principal_point(intr.cx, intr.cy);
            let size = (w.unwrap_or(guess.0), h.unwrap_or(guess.1));
            notes.push(format!(
                "camera \"{name}\": {} has no image size (H_{name}/W_{name}); assumed {}x{} \
                 from the principal point (give --image-size WxH to set it)",
                intri.path.display(),
                size.0,
                size.1
            ));
            size
        }
    };
    Ok(Camera {
        name: name.to_string(),
        width,
        height,
        fx: intr.fx,
        fy: intr.fy,
        cx: intr.cx,
        cy: intr.cy,
        skew: intr.skew,
        distortion,
        rotation,
        center: Camera::center_from_opencv(&rotation, &t_mm),
    })
}

pub fn read(path: &Path, options: &CalibrationOptions) -> Result<Calibration, ReadError> {
    let unit = options.yaml_mm_per_unit;
    if !(unit.is_finite() && unit > 0.0) {
        return Err(ReadError::format(
            path,
            "options",
            format!("the length unit must be a positive number of mm, got {unit}"),
        ));
    }
    let (intri_path, extri_path) = locate(path)?;
    let intri_text = read_text(&intri_path)?;
    let extri_text = read_text(&extri_path)?;
    let intri = parse_document(&intri_path, &intri_text)?;
    let extri = parse_document(&extri_path, &extri_text)?;
    let names = match intri.names()? {
        Some(n) => n,
        None => extri.names()?.ok_or_else(|| {
            ReadError::format(&intri_path, "key \"names\"", "missing (in extri too)")
        })?,
    };
    let mut notes = Vec::new();
    let mut cameras = Vec::with_capacity(names.len());
    for name in &names {
        cameras.push(read_camera(&intri, &extri, name, options, &mut notes)?);
    }
    Ok(Calibration { rig: Rig::new(cameras), format: CalibrationFormat::OpencvYaml, notes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::read_calibration;
    use nalgebra::Point3;

    use sweeppose_core::test_support::shared;

    fn fixture() -> PathBuf {
        sweeppose_core::test_support::repo_root().join("tests/data/easymocap")
    }

    fn check_sample(cal: &Calibration) {
        assert_eq!(cal.format, CalibrationFormat::OpencvYaml);
        assert_eq!(cal.rig.names(), ["2", "3", "4", "5", "6", "7"]);
        for cam in &cal.rig.cameras {
            assert_eq!((cam.width, cam.height), (1920, 1080));
            assert!(cam.distortion.is_none());
            let c = cam.center;
            let height = c.z.abs();
            let dist = (c.x * c.x + c.y * c.y).sqrt();
            assert!((1100.0..1800.0).contains(&height), "{}: {c}", cam.name);
            assert!((4000.0..6500.0).contains(&dist), "{}: {c}", cam.name);
        }
        // No H_/W_: one note per camera.
        assert_eq!(cal.notes.len(), 6);
    }

    #[test]
    fn real_sample_reads_from_folder_or_either_file() {
        let Some(dir) = shared("real/easymocap_yaml_calib_sample_A-NeRF") else {
            return;
        };
        for p in [dir.clone(), dir.join("intri.yml"), dir.join("extri.yml")] {
            let cal = read_calibration(&p, &CalibrationOptions::default()).unwrap();
            check_sample(&cal);
        }
    }

    // The literals are the file's digits verbatim, to show they parse to the same f64.
    #[allow(clippy::excessive_precision)]
    #[test]
    fn fixture_matches_the_file_values() {
        let cal = read_calibration(&fixture(), &CalibrationOptions::default()).unwrap();
        check_sample(&cal);
        let c2 = &cal.rig.cameras[0];
        assert_eq!(c2.fx, 1.2705470221290213e+03);
        assert_eq!(c2.fy, 1.2918693479263814e+03);
        assert_eq!((c2.cx, c2.cy), (960.0, 540.0));
        // Rot_2 row 0 and T_2 from extri.yml: x_cam = Rot X + T (m).
        assert_eq!(c2.rotation[(0, 1)], 3.0023724952507469e-01);
        let t = c2.translation();
        let expect =
            Vector3::new(1.3811055048575024e-01, 1.3941702782968118e-01, 5.8653820170920312);
        assert!((t - expect * 1000.0).norm() < 1e-9, "{t}");
        // The world origin is in front of camera "2", about 5.9 m away.
        let p = c2.project(&Point3::origin());
        assert!(p.in_front && (p.depth - 5865.382).abs() < 0.01);
    }

    #[test]
    fn image_size_option_and_unit() {
        let opts = CalibrationOptions {
            image_size: Some((1000, 500)),
            yaml_mm_per_unit: 10.0,
            ..Default::default()
        };
        let cal = read(&fixture(), &opts).unwrap();
        assert!(cal.notes.is_empty());
        assert_eq!((cal.rig.cameras[0].width, cal.rig.cameras[0].height), (1000, 500));
        let metres = read(&fixture(), &CalibrationOptions::default()).unwrap();
        let a = cal.rig.cameras[1].center.coords * 100.0;
        assert!((a - metres.rig.cameras[1].center.coords).norm() < 1e-9);
    }

    const INTRI: &str = "%YAML:1.0\n---\nnames: [\"a\", 'b']\n\
K_a: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1000., 0., 640., 0., 1001.,\n       360., 0., 0., 1. ]\n\
dist_a: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ -0.1, 0.01, 0.001, -0.002, 0.0 ]\n\
H_a: 720\nW_a: 1280\n\
K_b: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 900., 0., 400., 0., 900., 300., 0., 0., 1. ]\n";

    const EXTRI: &str = "%YAML:1.0\n---\nnames:\n  - \"a\"\n  - \"b\"\n\
R_a: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0.1, 0.2, 0.3 ]\n\
T_a: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0.5, -0.25, 4. ]\n\
Rot_b: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n\
T_b: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: [ 0., 0., 3. ]\n";

    fn write_pair(intri: &str, extri: &str) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("intri.yml"), intri).unwrap();
        std::fs::write(dir.path().join("extri.yml"), extri).unwrap();
        dir
    }

    #[test]
    fn synthetic_pair_reads_every_variant() {
        let dir = write_pair(INTRI, EXTRI);
        let cal = read_calibration(dir.path(), &CalibrationOptions::default()).unwrap();
        assert_eq!(cal.rig.names(), ["a", "b"]);
        let a = &cal.rig.cameras[0];
        assert_eq!((a.width, a.height), (1280, 720));
        assert_eq!(a.distortion.coefficients(), vec![-0.1, 0.01, 0.0, 0.001, -0.002]);
        let r = rotation_from_rodrigues(&Vector3::new(0.1, 0.2, 0.3));
        assert!((a.rotation - r).norm() < 1e-15);
        assert!((a.translation() - Vector3::new(500.0, -250.0, 4000.0)).norm() < 1e-9);
        let b = &cal.rig.cameras[1];
        assert_eq!((b.width, b.height), (800, 600));
        assert_eq!(cal.notes.len(), 1);
        assert!(cal.notes[0].contains("camera \"b\""), "{:?}", cal.notes);
        assert!((b.center - Point3::new(0.0, 0.0, -3000.0)).norm() < 1e-12);
    }

    #[test]
    fn parser_reads_the_subset() {
        let text = "%YAML:1.0\n---\n# a comment\nnames: [ \"1\", \"2\",\n   \"3\" ]\n\
nested:\n   a: 1\n   b: 2\nscalar: 'it''s'  # trailing\nempty:\nm: !!opencv-matrix\n  rows: 1\n  cols: 2\n  dt: f\n  data: [ .5, -.Inf ]\n";
        let doc = parse_document(Path::new("x.yml"), text).unwrap();
        let nodes: Vec<(&str, &Node)> =
            doc.entries.iter().map(|e| (e.key.as_str(), &e.node)).collect();
        assert_eq!(nodes[0], ("names", &Node::List(vec!["1".into(), "2".into(), "3".into()])));
        assert_eq!(nodes[1], ("nested", &Node::Other));
        assert_eq!(nodes[2], ("scalar", &Node::Scalar("it's".into())));
        assert_eq!(nodes[3], ("empty", &Node::Scalar(String::new())));
        assert_eq!(
            nodes[4],
            ("m", &Node::Matrix { rows: 1, cols: 2, data: vec![0.5, f64::NEG_INFINITY] })
        );
        assert_eq!(doc.entries[4].line, 11);
    }

    #[test]
    fn broken_files_name_file_and_place() {
        let truncated = &INTRI[..INTRI.find("360.").unwrap()];
        let rvec_off = EXTRI.replace(
            "Rot_b: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n",
            "Rot_b: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n\
R_b: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0.001 ]\n",
        );
        // (intri, extri, file that must be named, text that must appear)
        let cases: Vec<(String, String, &str, &str)> = vec![
            (
                truncated.into(),
                EXTRI.into(),
                "intri.yml",
                "line 8, key \"K_a\": '[' is never closed",
            ),
            (
                INTRI.replace(
                    "rows: 3\n   cols: 3\n   dt: d\n   data: [ 1000.",
                    "rows: 2\n   cols: 3\n   dt: d\n   data: [ 1000.",
                ),
                EXTRI.into(),
                "intri.yml",
                "key \"K_a\": matrix is 2x3",
            ),
            (
                INTRI.replace("360., 0., 0., 1.", "360., 0., 1."),
                EXTRI.into(),
                "intri.yml",
                "matrix is 3x3 but \"data\" has 8",
            ),
            (
                INTRI.replace("1001.,", "abc,"),
                EXTRI.into(),
                "intri.yml",
                "key \"K_a\": matrix \"data\" item 4 is not a number",
            ),
            (
                INTRI.replace("1001.,", ".nan,"),
                EXTRI.into(),
                "intri.yml",
                "camera \"a\", key \"K_a\" (line 4): field \"data\" has a non-finite",
            ),
            (
                INTRI.replace("0.0 ]", "0.0, 0.3 ]").replace("rows: 5", "rows: 6"),
                EXTRI.into(),
                "intri.yml",
                "camera \"a\", key \"dist_a\" (line 10): expected 1x4 or 4x1 or 1x5 or 5x1, got 6x1",
            ),
            (
                INTRI.replace("K_b", "K_c"),
                EXTRI.into(),
                "intri.yml",
                "camera \"b\", key \"K_b\": missing",
            ),
            (
                INTRI.replace("H_a: 720", "H_a: tall"),
                EXTRI.into(),
                "intri.yml",
                "key \"H_a\" (line 15): expected a number",
            ),
            (
                INTRI.replace("W_a: 1280", "W_a: -3"),
                EXTRI.into(),
                "intri.yml",
                "field \"W_a\": image size must be a positive whole number",
            ),
            (
                INTRI.replace("names: [\"a\", 'b']", "names: 3"),
                EXTRI.into(),
                "intri.yml",
                "line 3, key \"names\": expected a list",
            ),
            (
                INTRI.replace("names: [\"a\", 'b']\n", ""),
                EXTRI.replace("names:\n  - \"a\"\n  - \"b\"\n", ""),
                "intri.yml",
                "key \"names\": missing",
            ),
            (
                INTRI.replace("H_a: 720\n", "H_a: 720\n  oops: 1\n"),
                EXTRI.into(),
                "intri.yml",
                "line 16: unexpected indentation",
            ),
            (
                INTRI.replace("dt: d\n   data: [ -0.1", "dt: 3d\n   data: [ -0.1"),
                EXTRI.into(),
                "intri.yml",
                "key \"dist_a\": matrix element type",
            ),
            (
                INTRI.replace("W_a: 1280", "H_a: 1280"),
                EXTRI.into(),
                "intri.yml",
                "key \"H_a\": key appears twice",
            ),
            (
                INTRI.into(),
                EXTRI.replace("T_b", "T_x"),
                "extri.yml",
                "camera \"b\", key \"T_b\": missing",
            ),
            (
                INTRI.into(),
                EXTRI.replace("data: [ 0., 0., 3. ]", "data: [ 0., 0. ]").replace(
                    "cols: 3\n   dt: d\n   data: [ 0., 0. ]",
                    "cols: 2\n   dt: d\n   data: [ 0., 0. ]",
                ),
                "extri.yml",
                "key \"T_b\" (line 21): expected 1x3 or 3x1, got 1x2",
            ),
            (
                INTRI.into(),
                EXTRI.replace("data: [ 1., 0., 0., 0., 1.,", "data: [ 2., 0., 0., 0., 1.,"),
                "extri.yml",
                "key \"Rot_b\" (line 16), field \"data\": not a rotation matrix",
            ),
            (
                INTRI.into(),
                rvec_off,
                "extri.yml",
                "key \"R_b\" (line 21): disagrees with \"Rot_b\"",
            ),
            (INTRI.into(), EXTRI.replace("R_a", "Q_a"), "extri.yml", "camera \"a\": missing both"),
            (
                INTRI.into(),
                EXTRI.replace("T_a: !!opencv-matrix", "T_a: [1, 2, 3]\nT_z: !!opencv-matrix"),
                "extri.yml",
                "key \"T_a\" (line 11): expected an !!opencv-matrix",
            ),
            (INTRI.into(), String::new(), "extri.yml", "no entries"),
        ];
        for (intri, extri, file, expect) in cases {
            let dir = write_pair(&intri, &extri);
            let err = read_calibration(dir.path(), &CalibrationOptions::default())
                .unwrap_err()
                .to_string();
            let named = dir.path().join(file).display().to_string();
            assert!(err.contains(&named), "expected {named} in: {err}");
            assert!(err.contains(expect), "expected '{expect}' in: {err}");
        }
    }

    #[test]
    fn missing_partner_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let intri = dir.path().join("intri.yml");
        std::fs::write(&intri, INTRI).unwrap();
        let err = read_calibration(&intri, &CalibrationOptions::default()).unwrap_err().to_string();
        assert!(err.contains(&dir.path().join("extri.yml").display().to_string()), "{err}");
    }
}
