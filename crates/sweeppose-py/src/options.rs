//! `sweeppose.Options`: the core's [`Options`], made from keyword arguments.
//!
//! Python writes no default of its own: a keyword names a field of the
//! core's `Options` (the same name), and what is not given keeps the core's
//! default. Values cross as JSON values (None, bool, int, float, str, a path,
//! a list or tuple), so the core's serde reading is the one that decides what
//! each field takes, and its errors are prefixed with the option's name.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Value};
use sweeppose_core::options::Options;

use crate::errors::value_error;

/// The options of the method (the core's `Options`): every field a keyword
/// argument of the same name, every default the library's.
///
/// ``sp.Options(fusion_threshold=60.0, track=False)``; ``Options()`` alone is
/// the defaults. ``Pipeline(rig, options=opts)`` takes one, and
/// ``Pipeline(rig, **kwargs)`` the same keywords directly.
/// ``sp.Options().to_dict()`` lists every option with its default.
///
/// Raises:
///     sweeppose.Error: an unknown option, or a value of the wrong kind
///         (named by the option).
#[pyclass(name = "Options", module = "sweeppose", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyOptions {
    pub inner: Options,
}

#[pymethods]
impl PyOptions {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyOptions { inner: with_kwargs(Options::default(), kwargs)? })
    }

    /// Every option and its value, as a dict (names as the keywords).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.inner)
    }

    /// These options with `kwargs` changed.
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyOptions { inner: with_kwargs(self.inner.clone(), kwargs)? })
    }

    /// Checks the options without building anything: what a `Pipeline`
    /// would refuse (an option given where it would be ignored, a value out
    /// of range) raises here.
    fn check(&self) -> PyResult<()> {
        self.inner.check().map_err(|e| value_error(e.to_string()))
    }

    fn __repr__(&self) -> String {
        let changed = changed_fields(&self.inner);
        format!("Options({})", changed.join(", "))
    }
}

/// `field=value` for each field that is not the default's.
fn changed_fields(options: &Options) -> Vec<String> {
    let (Ok(Value::Object(now)), Ok(Value::Object(default))) =
        (serde_json::to_value(options), serde_json::to_value(Options::default()))
    else {
        return Vec::new();
    };
    now.iter()
        .filter(|(k, v)| default.get(*k) != Some(v))
        .map(|(k, v)| format!("{k}={v}"))
        .collect()
}

/// The core's options as a Python dict.
pub fn to_python<'py>(py: Python<'py>, options: &Options) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(options).map_err(|e| value_error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `base` with each keyword of `kwargs` set on its field.
///
/// # Errors
/// An unknown keyword, or a value the field does not take.
pub fn with_kwargs(base: Options, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Options> {
    let Some(kwargs) = kwargs else {
        return Ok(base);
    };
    let Value::Object(mut fields) =
        serde_json::to_value(&base).map_err(|e| value_error(e.to_string()))?
    else {
        return Err(value_error("options: not a table"));
    };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        if !fields.contains_key(&key) {
            let known: Vec<&str> = fields.keys().map(String::as_str).collect();
            return Err(value_error(format!(
                "unknown option '{key}' (options: {})",
                known.join(", ")
            )));
        }
        let value = to_json(&value).map_err(|why| value_error(format!("{key}: {why}")))?;
        // Read the one field alone first, so that its error names it.
        let mut alone = Map::new();
        alone.insert(key.clone(), value.clone());
        serde_json::from_value::<Options>(Value::Object(alone))
            .map_err(|e| value_error(format!("{key}={}: {e}", short(&value))))?;
        fields.insert(key, value);
    }
    serde_json::from_value(Value::Object(fields)).map_err(|e| value_error(e.to_string()))
}

fn short(value: &Value) -> String {
    // By characters, not bytes: a user's string may hold any character.
    let text = value.to_string();
    if text.chars().count() > 60 {
        format!("{}...", text.chars().take(57).collect::<String>())
    } else {
        text
    }
}

/// A Python value as the JSON value serde reads.
fn to_json(obj: &Bound<'_, PyAny>) -> Result<Value, String> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.cast::<PyInt>().is_ok() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return Err("an integer out of range".into());
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let v = f.value();
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| format!("{v}: not a finite number"));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow().map_err(|e| e.to_string())?.into_owned()));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let items: Vec<Value> = obj
            .try_iter()
            .map_err(|e| e.to_string())?
            .map(|item| item.map_err(|e| e.to_string()).and_then(|i| to_json(&i)))
            .collect::<Result<_, _>>()?;
        return Ok(Value::Array(items));
    }
    if let Ok(path) = obj.extract::<std::path::PathBuf>() {
        return Ok(Value::String(path.to_string_lossy().into_owned()));
    }
    // numpy scalars and other numbers: an integer where it has __index__,
    // else through float().
    if let Ok(i) = obj.extract::<i64>() {
        return Ok(Value::from(i));
    }
    if let Ok(v) = obj.extract::<f64>() {
        return serde_json::Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| format!("{v}: not a finite number"));
    }
    let type_name = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    Err(format!("a value of type {type_name} is none an option takes"))
}
