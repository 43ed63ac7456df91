//! numpy arrays inside pickles, decoded in one place for every reader that
//! meets them (the release's detections, `detections::release`, and its MoCap
//! pool, `mocap::release_pickle`).
//!
//! numpy pickles an array as `_reconstruct(ndarray, (0,), b'b')` followed by
//! BUILD with the state `(version, shape, dtype, fortran, raw bytes)` (the
//! oldest numpy leaves the version out). serde-pickle, with
//! `replace_unresolved_globals`, keeps that state tuple (BUILD replaces the
//! stand-in object by its state), and the dtype likewise becomes *its* state
//! `(3, byteorder, ...)`, which has lost the type code. So:
//!
//! * the element type is told from the item size (data bytes / element
//!   count): 8 → float64, 4 → float32 ([`NdArray::f64s`]), 1 → bool
//!   ([`NdArray::bools`]). An integer array of the same size would pass; its
//!   small integers read as subnormal floats, which no coordinate is, so
//!   those are refused;
//! * a dtype pickled once is referenced from the memo afterwards, and
//!   serde-pickle resolves such a reference to the stand-in (`None`), not to
//!   the state: only the first array of each dtype shows its byte order
//!   (`<`, `>`, `=` native, `|` not applicable). [`Arrays::of`] therefore
//!   scans the whole file first: arrays whose dtype is hidden take the one
//!   byte order the file shows, and are refused when it shows both;
//! * Python 2 pickles hold the byte order and the data as `str`, which
//!   serde-pickle gives as bytes (or as a latin-1 string); both are read;
//! * Fortran-order arrays are returned in C order.

use serde_pickle::{HashableValue, Value};
use std::collections::BTreeMap;

/// The order of an element's bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ByteOrder {
    Little,
    Big,
}

/// The machine's order, which numpy's `=` means; every machine that made
/// the release's files was little-endian.
const NATIVE: ByteOrder =
    if cfg!(target_endian = "big") { ByteOrder::Big } else { ByteOrder::Little };

/// A decoded numpy array: shape, element size, and its raw bytes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NdArray {
    pub(crate) shape: Vec<usize>,
    /// Bytes per element; 0 for an array with no element.
    pub(crate) item_size: usize,
    order: ByteOrder,
    fortran: bool,
    data: Vec<u8>,
}

/// Byte order of the arrays whose dtype is a memo reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Hidden {
    Known(ByteOrder),
    /// The file shows both orders: a hidden one could be either.
    Mixed,
}

/// Decodes the arrays of one pickled file (see the module doc for why it
/// must see the whole file first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Arrays {
    hidden: Hidden,
}

/// The fields of an array's state tuple, not yet checked.
struct State<'a> {
    shape: &'a Value,
    dtype: &'a Value,
    fortran: &'a Value,
    data: &'a Value,
}

fn state(v: &Value) -> Result<State<'_>, String> {
    let Value::Tuple(t) = v else {
        return Err(format!(
            "not a numpy array (expected its pickled state tuple), found {}",
            kind(v)
        ));
    };
    match t.as_slice() {
        [_, shape, dtype, fortran, data] | [shape, dtype, fortran, data] => {
            Ok(State { shape, dtype, fortran, data })
        }
        _ => Err(format!(
            "a tuple of {} values that is not a numpy array's state \
             (version, shape, dtype, Fortran flag, data)",
            t.len()
        )),
    }
}

/// A Python `str` of either major version, as bytes.
fn str_bytes(v: &Value) -> Option<&[u8]> {
    match v {
        Value::String(s) => Some(s.as_bytes()),
        Value::Bytes(b) => Some(b),
        _ => None,
    }
}

/// The byte order a dtype shows: `Ok(None)` when it has none to show (one
/// byte elements) or is hidden behind a memo reference.
fn shown_order(dtype: &Value) -> Result<Option<ByteOrder>, String> {
    match dtype {
        Value::None => Ok(None),
        Value::Tuple(d) => match d.get(1).and_then(str_bytes) {
            Some(b"<") => Ok(Some(ByteOrder::Little)),
            Some(b">") => Ok(Some(ByteOrder::Big)),
            Some(b"=") => Ok(Some(NATIVE)),
            Some(b"|") => Ok(None),
            Some(other) => Err(format!(
                "the array's dtype has byte order '{}', not one of < > = |",
                String::from_utf8_lossy(other)
            )),
            None => Err("the array's dtype state has no byte order".to_string()),
        },
        other => Err(format!("the array's dtype is {}, not a numpy dtype", kind(other))),
    }
}

impl Arrays {
    /// The decoder for the arrays anywhere in `top` (a whole file's value).
    pub(crate) fn of(top: &Value) -> Self {
        let (mut little, mut big) = (false, false);
        let mut todo = vec![top];
        while let Some(v) = todo.pop() {
            if let Ok(s) = state(v)
                && matches!(s.fortran, Value::Bool(_))
            {
                match shown_order(s.dtype) {
                    Ok(Some(ByteOrder::Little)) => little = true,
                    Ok(Some(ByteOrder::Big)) => big = true,
                    _ => {}
                }
                continue;
            }
            match v {
                // Sets hold only hashable values, never an array.
                Value::List(items) | Value::Tuple(items) => todo.extend(items),
                Value::Dict(d) => todo.extend(d.values()),
                _ => {}
            }
        }
        let hidden = match (little, big) {
            (true, true) => Hidden::Mixed,
            (false, true) => Hidden::Known(ByteOrder::Big),
            (true, false) => Hidden::Known(ByteOrder::Little),
            (false, false) => Hidden::Known(NATIVE),
        };
        Arrays { hidden }
    }

    /// The array whose pickled state is `v`.
    pub(crate) fn decode(&self, v: &Value) -> Result<NdArray, String> {
        let s = state(v)?;
        let shape = match s.shape {
            Value::Tuple(d) | Value::List(d) => d
                .iter()
                .map(|d| match d {
                    Value::I64(i) => usize::try_from(*i).ok(),
                    _ => None,
                })
                .collect::<Option<Vec<usize>>>()
                .ok_or("the array's shape is not a tuple of sizes")?,
            other => return Err(format!("the array's shape is {}, not a tuple", kind(other))),
        };
        let Value::Bool(fortran) = *s.fortran else {
            return Err(format!(
                "the array's Fortran flag is {}, not a bool: not a numpy array's state",
                kind(s.fortran)
            ));
        };
        let data = match s.data {
            Value::Bytes(b) => b.clone(),
            // A latin-1 string: each character is one byte.
            Value::String(t) => t
                .chars()
                .map(|c| u8::try_from(u32::from(c)).ok())
                .collect::<Option<Vec<u8>>>()
                .ok_or("the array's data is a string beyond latin-1, not raw bytes")?,
            other => {
                return Err(format!(
                    "the array holds {} instead of raw numbers (an object array?)",
                    kind(other)
                ));
            }
        };
        let count = shape
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
            .ok_or_else(|| format!("the array's shape {shape:?} is too large"))?;
        let item_size = match count {
            0 if data.is_empty() => 0,
            n if n > 0 && data.len() % n == 0 => data.len() / n,
            _ => {
                return Err(format!(
                    "the array of shape {shape:?} has {} data bytes, not a whole number \
                     per element",
                    data.len()
                ));
            }
        };
        let order = match (shown_order(s.dtype)?, self.hidden) {
            (Some(order), _) => order,
            (None, _) if item_size <= 1 => NATIVE,
            (None, Hidden::Known(order)) => order,
            (None, Hidden::Mixed) => {
                return Err("the array's dtype refers to an earlier one and the file holds both \
                            little- and big-endian arrays: its byte order is unknown"
                    .to_string());
            }
        };
        Ok(NdArray { shape, item_size, order, fortran, data })
    }
}

impl NdArray {
    /// Position in `data` of the element at C-order index `i`.
    fn source_index(&self, i: usize) -> usize {
        if !self.fortran || self.shape.len() < 2 {
            return i;
        }
        // Peel the C-order index from its last axis; Fortran strides grow
        // from the first axis.
        let (mut rest, mut at) = (i, 0);
        let mut fortran_stride: usize = self.shape.iter().product();
        for &d in self.shape.iter().rev() {
            fortran_stride /= d.max(1);
            at += (rest % d) * fortran_stride;
            rest /= d;
        }
        at
    }

    fn len(&self) -> usize {
        self.data.len().checked_div(self.item_size).unwrap_or(0)
    }

    /// The elements as float64 (float32 widened), in C order.
    pub(crate) fn f64s(&self) -> Result<Vec<f64>, String> {
        let big = self.order == ByteOrder::Big;
        let raw: Vec<f64> = match self.item_size {
            0 => Vec::new(),
            8 => self
                .data
                .chunks_exact(8)
                .map(|c| {
                    let b: [u8; 8] = c.try_into().unwrap_or([0; 8]);
                    if big { f64::from_be_bytes(b) } else { f64::from_le_bytes(b) }
                })
                .collect(),
            4 => {
                let narrow: Vec<f32> = self
                    .data
                    .chunks_exact(4)
                    .map(|c| {
                        let b: [u8; 4] = c.try_into().unwrap_or([0; 4]);
                        if big { f32::from_be_bytes(b) } else { f32::from_le_bytes(b) }
                    })
                    .collect();
                if narrow.iter().any(|v| v.is_subnormal()) {
                    return Err(subnormal());
                }
                narrow.into_iter().map(f64::from).collect()
            }
            s => return Err(format!("the array has {s}-byte elements: not float64 or float32")),
        };
        if raw.iter().any(|v| v.is_subnormal()) {
            return Err(subnormal());
        }
        Ok((0..self.len()).map(|i| raw[self.source_index(i)]).collect())
    }

    /// The elements of a bool (one byte) array, in C order.
    pub(crate) fn bools(&self) -> Result<Vec<bool>, String> {
        if self.item_size > 1 {
            return Err(format!("the array has {}-byte elements: not bool", self.item_size));
        }
        Ok((0..self.len()).map(|i| self.data[self.source_index(i)] != 0).collect())
    }
}

fn subnormal() -> String {
    "the array's values are subnormal floats: it is probably an integer array, \
     expected float64 or float32"
        .to_string()
}

/// A dict's value under a string key, pickled as Python 3 `str` or as
/// Python 2 `str` (bytes).
pub(crate) fn dict_get<'a>(
    dict: &'a BTreeMap<HashableValue, Value>,
    key: &str,
) -> Option<&'a Value> {
    dict.get(&HashableValue::String(key.to_string()))
        .or_else(|| dict.get(&HashableValue::Bytes(key.as_bytes().to_vec())))
}

/// What a value is, for error messages.
pub(crate) fn kind(v: &Value) -> &'static str {
    match v {
        Value::None => "None",
        Value::Bool(_) => "a bool",
        Value::I64(_) | Value::Int(_) => "an integer",
        Value::F64(_) => "a float",
        Value::Bytes(_) => "bytes",
        Value::String(_) => "a string",
        Value::List(_) => "a list",
        Value::Tuple(_) => "a tuple",
        Value::Set(_) | Value::FrozenSet(_) => "a set",
        Value::Dict(_) => "a dict",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One array to pickle: shape, dtype code, byte order, Fortran flag and
    /// raw data.
    struct Spec {
        shape: Vec<u8>,
        code: &'static str,
        order: u8,
        fortran: bool,
        data: Vec<u8>,
    }

    /// A pickle of a list of arrays written as numpy writes them: each dtype
    /// pickled once and referenced from the memo after. With `py2`, strings
    /// are Python 2 `str` (SHORT_BINSTRING, BINSTRING) as Python 2 writes them.
    fn pickle(arrays: &[Spec], py2: bool) -> Vec<u8> {
        let text = |out: &mut Vec<u8>, s: &[u8]| {
            if py2 {
                out.push(b'U');
                out.push(s.len() as u8);
            } else {
                out.push(b'X');
                out.extend_from_slice(&(s.len() as u32).to_le_bytes());
            }
            out.extend_from_slice(s);
        };
        let mut out = b"\x80\x02](".to_vec();
        let mut memo: Vec<(&str, u8)> = Vec::new();
        for a in arrays {
            out.extend_from_slice(
                b"cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85",
            );
            text(&mut out, b"b");
            out.extend_from_slice(b"\x87R(K\x01(");
            for &d in &a.shape {
                out.extend_from_slice(&[b'K', d]);
            }
            out.push(b't');
            match memo.iter().position(|&m| m == (a.code, a.order)) {
                Some(i) => out.extend_from_slice(&[b'h', i as u8]),
                None => {
                    out.extend_from_slice(b"cnumpy\ndtype\n");
                    text(&mut out, a.code.as_bytes());
                    out.extend_from_slice(&[0x89, 0x88, 0x87, b'R', b'q', memo.len() as u8]);
                    memo.push((a.code, a.order));
                    out.extend_from_slice(b"(K\x03");
                    text(&mut out, &[a.order]);
                    out.extend_from_slice(b"NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tb");
                }
            }
            out.push(if a.fortran { 0x88 } else { 0x89 });
            out.push(if py2 { b'T' } else { b'B' });
            out.extend_from_slice(&(a.data.len() as u32).to_le_bytes());
            out.extend_from_slice(&a.data);
            out.extend_from_slice(b"tb");
        }
        out.extend_from_slice(b"e.");
        out
    }

    fn f8(order: u8, values: &[f64]) -> Spec {
        let data = values
            .iter()
            .flat_map(|v| if order == b'>' { v.to_be_bytes() } else { v.to_le_bytes() })
            .collect();
        Spec { shape: vec![values.len() as u8], code: "f8", order, fortran: false, data }
    }

    fn decode_all(bytes: &[u8]) -> Vec<Result<NdArray, String>> {
        let opts = serde_pickle::DeOptions::new().replace_unresolved_globals();
        let top = serde_pickle::value_from_slice(bytes, opts).expect("a pickle");
        let arrays = Arrays::of(&top);
        let Value::List(items) = top else { panic!("a list: {top:?}") };
        items.iter().map(|v| arrays.decode(v)).collect()
    }

    #[test]
    fn big_endian_arrays_decode_even_behind_a_memo_reference() {
        for py2 in [false, true] {
            let bytes = pickle(&[f8(b'>', &[1.5, -2.0]), f8(b'>', &[3.25, 1e6])], py2);
            let got = decode_all(&bytes);
            assert_eq!(got[0].as_ref().unwrap().f64s().unwrap(), [1.5, -2.0], "py2 {py2}");
            // The second array's dtype is a memo reference: no byte order shown.
            assert_eq!(got[1].as_ref().unwrap().f64s().unwrap(), [3.25, 1e6], "py2 {py2}");
        }
    }

    #[test]
    fn little_endian_and_native_and_float32() {
        let f4 = Spec {
            shape: vec![3],
            code: "f4",
            order: b'<',
            fortran: false,
            data: [0.5f32, 2.0, -8.0].iter().flat_map(|v| v.to_le_bytes()).collect(),
        };
        let bytes = pickle(&[f8(b'<', &[7.0]), f8(b'=', &[9.0]), f4, f8(b'<', &[11.0])], true);
        let got: Vec<Vec<f64>> =
            decode_all(&bytes).into_iter().map(|a| a.unwrap().f64s().unwrap()).collect();
        assert_eq!(got, [vec![7.0], vec![9.0], vec![0.5, 2.0, -8.0], vec![11.0]]);
    }

    #[test]
    fn hidden_byte_order_in_a_mixed_file_is_an_error() {
        let bytes = pickle(&[f8(b'<', &[1.0]), f8(b'>', &[2.0]), f8(b'>', &[3.0])], false);
        let got = decode_all(&bytes);
        assert_eq!(got[0].as_ref().unwrap().f64s().unwrap(), [1.0]);
        assert_eq!(got[1].as_ref().unwrap().f64s().unwrap(), [2.0]);
        let err = got[2].as_ref().unwrap_err();
        assert!(err.contains("byte order is unknown"), "{err}");
    }

    #[test]
    fn fortran_order_comes_back_in_c_order() {
        // A (2, 3, 2) array with element (i, j, k) = 100 i + 10 j + k, stored
        // column-major: the first index varies fastest.
        let mut values = Vec::new();
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..2 {
                    values.push(f64::from(100 * i + 10 * j + k));
                }
            }
        }
        let mut spec = f8(b'<', &values);
        spec.shape = vec![2, 3, 2];
        spec.fortran = true;
        let a = decode_all(&pickle(&[spec], false)).remove(0).unwrap();
        assert_eq!(a.shape, [2, 3, 2]);
        let mut c_order = Vec::new();
        for i in 0..2 {
            for j in 0..3 {
                for k in 0..2 {
                    c_order.push(f64::from(100 * i + 10 * j + k));
                }
            }
        }
        assert_eq!(a.f64s().unwrap(), c_order);
        // Fortran (2, 3) bools.
        let b = Spec {
            shape: vec![2, 3],
            code: "b1",
            order: b'|',
            fortran: true,
            data: vec![1, 0, 0, 1, 1, 1],
        };
        let b = decode_all(&pickle(&[b], false)).remove(0).unwrap();
        assert_eq!(b.bools().unwrap(), [true, false, true, false, true, true]);
    }

    #[test]
    fn integer_arrays_and_wrong_sizes_are_refused() {
        let i8s = Spec {
            shape: vec![3],
            code: "i8",
            order: b'<',
            fortran: false,
            data: [0i64, 1, 2].iter().flat_map(|v| v.to_le_bytes()).collect(),
        };
        let i4s = Spec {
            shape: vec![2],
            code: "i4",
            order: b'<',
            fortran: false,
            data: [5i32, 6].iter().flat_map(|v| v.to_le_bytes()).collect(),
        };
        let odd =
            Spec { shape: vec![2], code: "f8", order: b'<', fortran: false, data: vec![0; 15] };
        let i2s =
            Spec { shape: vec![2], code: "i2", order: b'<', fortran: false, data: vec![0; 4] };
        let got = decode_all(&pickle(&[i8s, i4s, odd, i2s], false));
        for a in &got[..2] {
            let err = a.as_ref().unwrap().f64s().unwrap_err();
            assert!(err.contains("integer array"), "{err}");
        }
        let err = got[2].as_ref().unwrap_err();
        assert!(err.contains("[2]") && err.contains("15 data bytes"), "{err}");
        let err = got[3].as_ref().unwrap().f64s().unwrap_err();
        assert!(err.contains("2-byte"), "{err}");
        assert!(got[3].as_ref().unwrap().bools().unwrap_err().contains("not bool"));
    }

    #[test]
    fn state_values_in_other_forms() {
        let arrays = Arrays { hidden: Hidden::Known(ByteOrder::Little) };
        // Python 2 data as a latin-1 string, no version field, list shape.
        let raw: String = 2.5f64.to_le_bytes().iter().map(|&b| char::from(b)).collect();
        let v = Value::Tuple(vec![
            Value::List(vec![Value::I64(1)]),
            Value::None,
            Value::Bool(false),
            Value::String(raw),
        ]);
        assert_eq!(arrays.decode(&v).unwrap().f64s().unwrap(), [2.5]);
        // An empty array.
        let v = Value::Tuple(vec![
            Value::I64(1),
            Value::Tuple(vec![Value::I64(0), Value::I64(3)]),
            Value::None,
            Value::Bool(false),
            Value::Bytes(Vec::new()),
        ]);
        let a = arrays.decode(&v).unwrap();
        assert_eq!((a.shape.as_slice(), a.f64s().unwrap()), ([0, 3].as_slice(), vec![]));
        // Not array states.
        let err = arrays.decode(&Value::I64(1)).unwrap_err();
        assert!(err.contains("not a numpy array") && err.contains("an integer"), "{err}");
        let err = arrays.decode(&Value::Tuple(vec![Value::None; 3])).unwrap_err();
        assert!(err.contains("3 values"), "{err}");
        let mut object = match v {
            Value::Tuple(t) => t,
            _ => unreachable!(),
        };
        object[4] = Value::List(Vec::new());
        let err = arrays.decode(&Value::Tuple(object)).unwrap_err();
        assert!(err.contains("object array"), "{err}");
    }

    #[test]
    fn keys_of_either_python() {
        let mut d = BTreeMap::new();
        d.insert(HashableValue::Bytes(b"pose".to_vec()), Value::I64(1));
        d.insert(HashableValue::String("vis".to_string()), Value::I64(2));
        assert_eq!(dict_get(&d, "pose"), Some(&Value::I64(1)));
        assert_eq!(dict_get(&d, "vis"), Some(&Value::I64(2)));
        assert_eq!(dict_get(&d, "pred"), None);
    }
}
