//! MATLAB MAT-file level 5 reader: numeric and cell arrays (what benchmark
//! ground truth such as Shelf/Campus `actorsGT.mat` holds).
//!
//! Wire format: a 128-byte header (116 bytes of text starting `MATLAB 5.0
//! MAT-file` — MATLAB writes a comma after it, scipy does not; both load —,
//! 8 bytes subsystem offset, version 0x0100, endian mark `IM`), then data
//! elements. An element is a tag (type u32, byte count u32; or the "small"
//! form with the count in the upper 16 bits and up to 4 data bytes inline)
//! followed by its data padded to 8 bytes. `miCOMPRESSED` (15) elements hold
//! a zlib stream of further elements; `miMATRIX` (14) elements hold array
//! flags, dimensions, a name and the data (column-major), or for cell arrays
//! one `miMATRIX` per cell. Numeric data of any stored type is widened to
//! f64 (MATLAB stores integer-valued doubles in smaller types). Big-endian
//! files, complex, struct, sparse and object arrays are refused with a clear
//! error.

use super::ReadError;
use flate2::read::ZlibDecoder;

/// The most a compressed element may inflate to. Benchmark ground truth is
/// a few MB; this bounds what a crafted zlib stream can make us allocate.
pub const MAX_INFLATED_BYTES: u64 = 512 << 20;
/// How deeply cell arrays may nest (actorsGT nests 2 deep); beyond it a
/// crafted file would exhaust the stack.
pub const MAX_CELL_DEPTH: usize = 16;
use std::io::Read;
use std::path::Path;

/// One MATLAB array.
#[derive(Debug, Clone, PartialEq)]
pub enum MatArray {
    /// Real numeric data, column-major, widened to f64.
    Numeric { dims: Vec<usize>, data: Vec<f64> },
    /// A cell array, column-major.
    Cell { dims: Vec<usize>, cells: Vec<MatArray> },
    /// Character data as text.
    Char(String),
}

impl MatArray {
    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            MatArray::Numeric { data, .. } => data.len(),
            MatArray::Cell { cells, .. } => cells.len(),
            MatArray::Char(s) => s.chars().count(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn dims(&self) -> Vec<usize> {
        match self {
            MatArray::Numeric { dims, .. } | MatArray::Cell { dims, .. } => dims.clone(),
            MatArray::Char(s) => vec![1, s.chars().count()],
        }
    }
}

/// The named variables of a MAT-file, in file order.
pub fn read_mat(path: &Path) -> Result<Vec<(String, MatArray)>, ReadError> {
    let bytes = super::read_bytes(path)?;
    parse_mat(path, &bytes)
}

/// [`read_mat`] on bytes already in memory; `path` names them in errors.
pub fn parse_mat(path: &Path, bytes: &[u8]) -> Result<Vec<(String, MatArray)>, ReadError> {
    if bytes.len() < 128 || !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err(ReadError::format(path, "header", "not a MATLAB 5.0 MAT-file"));
    }
    match &bytes[126..128] {
        b"IM" => {}
        b"MI" => {
            return Err(ReadError::format(
                path,
                "header",
                "big-endian MAT-files are not supported",
            ));
        }
        _ => return Err(ReadError::format(path, "header", "bad endian indicator")),
    }
    let mut vars = Vec::new();
    let mut r = Reader { path, bytes, pos: 128, base: 0 };
    while r.pos < bytes.len() {
        if let Some(var) = r.top_element()? {
            vars.push(var);
        }
    }
    Ok(vars)
}

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;

const MX_CELL: u8 = 1;
const MX_CHAR: u8 = 4;

struct Reader<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
    /// Offset of `bytes` in what the error should point at: the file, or
    /// for an inflated stream the stream itself.
    base: usize,
}

struct Element<'a> {
    kind: u32,
    data: &'a [u8],
    offset: usize,
}

impl<'a> Reader<'a> {
    fn err(&self, at: usize, msg: impl Into<String>) -> ReadError {
        ReadError::format(self.path, format!("byte {}", self.base + at), msg)
    }

    fn u32_at(&self, at: usize) -> Result<u32, ReadError> {
        let b = self.bytes.get(at..at + 4).ok_or_else(|| self.err(at, "truncated file"))?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn element(&mut self) -> Result<Element<'a>, ReadError> {
        let start = self.pos;
        let first = self.u32_at(start)?;
        if first >> 16 != 0 {
            // Small data element: count in the upper half, data inline.
            let kind = first & 0xffff;
            let size = (first >> 16) as usize;
            if size > 4 {
                return Err(self.err(start, "small data element longer than 4 bytes"));
            }
            let data = self
                .bytes
                .get(start + 4..start + 4 + size)
                .ok_or_else(|| self.err(start, "truncated file"))?;
            self.pos = start + 8;
            return Ok(Element { kind, data, offset: start });
        }
        let size = self.u32_at(start + 4)? as usize;
        let data_start = start + 8;
        let data =
            self.bytes.get(data_start..data_start.saturating_add(size)).ok_or_else(|| {
                self.err(
                    start,
                    format!("truncated file: element of {size} bytes runs past the end"),
                )
            })?;
        let padded = if first == MI_COMPRESSED { size } else { size.div_ceil(8) * 8 };
        self.pos = (data_start + padded).min(self.bytes.len());
        Ok(Element { kind: first, data, offset: start })
    }

    fn top_element(&mut self) -> Result<Option<(String, MatArray)>, ReadError> {
        let el = self.element()?;
        match el.kind {
            MI_COMPRESSED => {
                let mut inflated = Vec::new();
                ZlibDecoder::new(el.data)
                    .take(MAX_INFLATED_BYTES + 1)
                    .read_to_end(&mut inflated)
                    .map_err(|e| {
                    self.err(el.offset, format!("compressed element does not inflate: {e}"))
                })?;
                if inflated.len() as u64 > MAX_INFLATED_BYTES {
                    return Err(self.err(
                        el.offset,
                        format!("compressed element inflates past {MAX_INFLATED_BYTES} bytes"),
                    ));
                }
                let mut inner = Reader { path: self.path, bytes: &inflated, pos: 0, base: 0 };
                let inner_el = inner
                    .element()
                    .map_err(|e| self.err(el.offset, format!("inside compressed element: {e}")))?;
                if inner_el.kind != MI_MATRIX {
                    return Ok(None);
                }
                let (name, array) = inner
                    .matrix(inner_el.data, inner_el.offset, 0)
                    .map_err(|e| self.err(el.offset, format!("inside compressed element: {e}")))?;
                Ok(Some((name, array)))
            }
            MI_MATRIX => {
                let (name, array) = self.matrix(el.data, el.offset, 0)?;
                Ok(Some((name, array)))
            }
            // Other top-level elements (e.g. subsystem data) are not variables.
            _ => Ok(None),
        }
    }

    fn matrix(
        &self,
        data: &'a [u8],
        offset: usize,
        depth: usize,
    ) -> Result<(String, MatArray), ReadError> {
        if depth > MAX_CELL_DEPTH {
            return Err(self.err(offset, format!("cells nest deeper than {MAX_CELL_DEPTH}")));
        }
        if data.is_empty() {
            return Ok((String::new(), MatArray::Numeric { dims: vec![0, 0], data: Vec::new() }));
        }
        let mut r = Reader { path: self.path, bytes: data, pos: 0, base: self.base + offset + 8 };
        let flags = r.element()?;
        if flags.kind != MI_UINT32 || flags.data.len() < 8 {
            return Err(r.err(flags.offset, "array flags missing"));
        }
        let class = flags.data[0];
        let complex = flags.data[1] & 0x08 != 0;
        let dims_el = r.element()?;
        let dims: Vec<usize> =
            numbers(&r, &dims_el)?.into_iter().map(|d| d.max(0.0) as usize).collect();
        let count = dims
            .iter()
            .try_fold(1usize, |n, d| n.checked_mul(*d))
            .ok_or_else(|| r.err(dims_el.offset, format!("dimensions {dims:?} overflow")))?;
        let name_el = r.element()?;
        let name = String::from_utf8_lossy(name_el.data).into_owned();
        match class {
            MX_CELL => {
                // Every cell is an element of at least a tag (8 bytes): a
                // claim beyond what is left is a bad file, not an allocation.
                let left = r.bytes.len().saturating_sub(r.pos);
                if count > left / 8 {
                    return Err(r.err(
                        dims_el.offset,
                        format!("claims {count} cells but only {left} bytes follow"),
                    ));
                }
                let mut cells = Vec::with_capacity(count);
                for _ in 0..count {
                    let el = r.element()?;
                    if el.kind != MI_MATRIX {
                        return Err(r.err(el.offset, format!("cell of variable \"{name}\" is not an array")));
                    }
                    cells.push(r.matrix(el.data, el.offset, depth + 1)?.1);
                }
                Ok((name, MatArray::Cell { dims, cells }))
            }
            MX_CHAR => {
                let el = r.element()?;
                let text = match el.kind {
                    MI_UTF8 | MI_UINT8 | MI_INT8 => String::from_utf8_lossy(el.data).into_owned(),
                    _ => numbers(&r, &el)?.into_iter().filter_map(|c| char::from_u32(c as u32)).collect(),
                };
                Ok((name, MatArray::Char(text)))
            }
            6..=15 => {
                let el = r.element()?;
                let data = numbers(&r, &el)?;
                if data.len() != count {
                    return Err(r.err(
                        el.offset,
                        format!("variable \"{name}\": {} values for dimensions {dims:?}", data.len()),
                    ));
                }
                // An imaginary part, if any, follows and is not used: ground
                // truth is real. Saying so beats silently taking half a number.
                if complex {
                    return Err(r.err(el.offset, format!("variable \"{name}\" is complex")));
                }
                Ok((name, MatArray::Numeric { dims, data }))
            }
            other => Err(r.err(offset, format!("variable \"{name}\": array class {other} (struct, object or sparse) is not supported"))),
        }
    }
}

/// Decodes a numeric element of any stored type to f64.
fn numbers(r: &Reader<'_>, el: &Element<'_>) -> Result<Vec<f64>, ReadError> {
    let d = el.data;
    macro_rules! decode {
        ($t:ty, $n:expr) => {
            d.chunks_exact($n)
                .map(|c| <$t>::from_le_bytes(c.try_into().expect("chunk size")) as f64)
                .collect()
        };
    }
    Ok(match el.kind {
        MI_INT8 => d.iter().map(|&b| b as i8 as f64).collect(),
        MI_UINT8 => d.iter().map(|&b| b as f64).collect(),
        MI_INT16 => decode!(i16, 2),
        MI_UINT16 => decode!(u16, 2),
        MI_INT32 => decode!(i32, 4),
        MI_UINT32 => decode!(u32, 4),
        MI_SINGLE => decode!(f32, 4),
        MI_DOUBLE => decode!(f64, 8),
        MI_INT64 => decode!(i64, 8),
        MI_UINT64 => decode!(u64, 8),
        other => return Err(r.err(el.offset, format!("data type {other} is not numeric"))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use sweeppose_core::test_support::shared;

    /// A MAT-file of `elements` after a scipy-style header.
    fn mat_file(elements: &[u8]) -> Vec<u8> {
        let mut b = b"MATLAB 5.0 MAT-file".to_vec();
        b.resize(124, b' ');
        b.extend([0x00, 0x01, b'I', b'M']);
        b.extend(elements);
        b
    }

    /// A data element: tag, data, padding to 8 bytes.
    fn element(kind: u32, data: &[u8]) -> Vec<u8> {
        let mut b = kind.to_le_bytes().to_vec();
        b.extend((data.len() as u32).to_le_bytes());
        b.extend(data);
        b.resize(b.len().div_ceil(8) * 8, 0);
        b
    }

    /// An miMATRIX of class `class` with these dimensions and `body` after
    /// its name.
    fn matrix(class: u8, dims: &[i32], body: &[u8]) -> Vec<u8> {
        let mut m = element(MI_UINT32, &[class, 0, 0, 0, 0, 0, 0, 0]);
        let d: Vec<u8> = dims.iter().flat_map(|d| d.to_le_bytes()).collect();
        m.extend(element(5, &d)); // miINT32
        m.extend(element(1, b"x")); // miINT8 name
        m.extend(body);
        element(MI_MATRIX, &m)
    }

    #[test]
    fn a_cell_array_claiming_more_cells_than_bytes_is_an_error_not_an_allocation() {
        let bytes = mat_file(&matrix(MX_CELL, &[1_000_000_000, 1], &[]));
        let err = parse_mat(Path::new("huge.mat"), &bytes).unwrap_err().to_string();
        assert!(err.contains("claims 1000000000 cells"), "{err}");
    }

    #[test]
    fn dimensions_whose_product_overflows_are_an_error() {
        let bytes = mat_file(&matrix(MX_CELL, &[i32::MAX, i32::MAX, i32::MAX], &[]));
        let err = parse_mat(Path::new("overflow.mat"), &bytes).unwrap_err().to_string();
        assert!(err.contains("overflow"), "{err}");
    }

    #[test]
    fn cells_nested_too_deep_are_an_error_not_a_stack_overflow() {
        let mut inner = matrix(MX_CELL, &[0, 0], &[]);
        for _ in 0..(MAX_CELL_DEPTH + 4) {
            inner = matrix(MX_CELL, &[1, 1], &inner);
        }
        let err = parse_mat(Path::new("deep.mat"), &mat_file(&inner)).unwrap_err().to_string();
        assert!(err.contains("nest deeper"), "{err}");
        // Within the cap it reads.
        let mut ok = matrix(MX_CELL, &[0, 0], &[]);
        for _ in 0..3 {
            ok = matrix(MX_CELL, &[1, 1], &ok);
        }
        assert!(parse_mat(Path::new("ok.mat"), &mat_file(&ok)).is_ok());
    }

    fn actor3d(vars: &[(String, MatArray)]) -> &MatArray {
        &vars.iter().find(|(n, _)| n == "actor3D").expect("actor3D").1
    }

    #[test]
    fn scipy_written_fixture_without_comma() {
        let Some(p) = shared("mmpose-testdata/shelf/actorsGT.mat") else {
            return;
        };
        let vars = read_mat(&p).unwrap();
        let MatArray::Cell { dims, cells } = actor3d(&vars) else { panic!("not a cell") };
        assert_eq!(dims, &vec![1, 4]);
        let MatArray::Cell { cells: frames, .. } = &cells[0] else { panic!() };
        assert_eq!(frames.len(), 3);
        assert_eq!(frames[0].dims(), vec![14, 3]);
        assert!(
            cells[1].len() == 3
                && matches!(&cells[1], MatArray::Cell { cells, .. } if cells[0].is_empty())
        );
    }

    #[test]
    fn matlab_written_compressed_file_matches_the_json_dump() {
        let (Some(mat), Some(json)) =
            (shared("shelf/actorsGT.mat"), shared("shelf/actorsGT.actor3D.json"))
        else {
            return;
        };
        let vars = read_mat(&mat).unwrap();
        let MatArray::Cell { cells: persons, .. } = actor3d(&vars) else { panic!() };
        let dump: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
        assert_eq!(persons.len(), 4);
        let mut compared = 0;
        for (p, person) in persons.iter().enumerate() {
            let MatArray::Cell { cells: frames, .. } = person else { panic!() };
            assert_eq!(frames.len(), 3200);
            for f in [0usize, 300, 301, 450, 600, 3199] {
                let expect = &dump["actor3D"][p][f];
                match &frames[f] {
                    MatArray::Numeric { data, .. } if data.is_empty() => assert!(expect.is_null()),
                    MatArray::Numeric { dims, data } => {
                        assert_eq!(dims, &vec![14, 3]);
                        for j in 0..14 {
                            for a in 0..3 {
                                let e = expect[j][a].as_f64().unwrap();
                                assert!((data[a * 14 + j] - e).abs() < 1e-12);
                            }
                        }
                        compared += 1;
                    }
                    other => panic!("unexpected {other:?}"),
                }
            }
        }
        assert!(compared > 0);
    }

    #[test]
    fn broken_files_are_clear_errors() {
        let Some(p) = shared("mmpose-testdata/campus/actorsGT.mat") else {
            return;
        };
        let bytes = std::fs::read(&p).unwrap();
        let name = Path::new("broken.mat");
        for cut in [10, 130, 200, bytes.len() - 7] {
            let err = parse_mat(name, &bytes[..cut]).unwrap_err().to_string();
            assert!(err.starts_with("broken.mat: "), "{err}");
        }
        let mut flipped = bytes.clone();
        flipped[126] = b'M';
        flipped[127] = b'I';
        assert!(parse_mat(name, &flipped).unwrap_err().to_string().contains("big-endian"));
    }
}
