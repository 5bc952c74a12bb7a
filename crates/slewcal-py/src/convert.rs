//! Python ⇄ TOML/JSON/numpy conversions and the checks of rows given as arrays: the error
//! constructors, JSON and TOML values as Python objects and back, rows as numpy arrays, and
//! numpy arrays as rows checked as a file's rows are.

use numpy::{PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub(crate) fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// A TOML value as a Python object (through JSON).
pub(crate) fn toml_to_py(py: Python<'_>, v: &toml::Value) -> PyResult<PyObject> {
    json_to_py(py, &serde_json::to_value(v).map_err(runtime_error)?)
}

pub(crate) fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
    Ok(match v {
        serde_json::Value::Null => py.None(),
        serde_json::Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => i.into_pyobject(py)?.into_any().unbind(),
            None => n
                .as_f64()
                .unwrap_or(f64::NAN)
                .into_pyobject(py)?
                .into_any()
                .unbind(),
        },
        serde_json::Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        serde_json::Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any().unbind()
        }
        serde_json::Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any().unbind()
        }
    })
}

/// A Python value as TOML: a bool, a str, an integer (a Python int or a numpy integer: an
/// object with `__index__`) as a TOML integer, a float (or a numpy float) as a TOML float, a
/// list or tuple of them as an array. Anything else (a dict, a set, …) is a ValueError naming
/// the key.
pub(crate) fn py_to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() || (!v.is_instance_of::<PyFloat>() && v.hasattr("__index__")?) {
        let i = v.call_method0("__index__")?.extract::<i64>().map_err(|_| {
            PyValueError::new_err(format!(
                "scenario key `{key}`: the integer {v} does not fit in 64 bits"
            ))
        })?;
        return Ok(toml::Value::Integer(i));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for x in v.try_iter()? {
            out.push(py_to_toml(key, &x?)?);
        }
        return Ok(toml::Value::Array(out));
    }
    if !v.is_instance_of::<PyDict>() {
        if let Ok(f) = v.extract::<f64>() {
            // A float, or a numpy float scalar.
            return Ok(toml::Value::Float(f));
        }
    }
    Err(PyValueError::new_err(format!(
        "scenario key `{key}`: a bool, int, float, str, or a list or tuple of them is needed, not {}",
        v.get_type().name()?
    )))
}

/// A value serialized as the CLI writes it to JSON, as Python dicts and lists.
pub(crate) fn to_py(py: Python<'_>, v: &impl serde::Serialize) -> PyResult<PyObject> {
    json_to_py(py, &serde_json::to_value(v).map_err(runtime_error)?)
}

/// Rows as a numpy array of `columns` columns (an empty array keeps its column count).
pub(crate) fn array2<'py>(
    py: Python<'py>,
    rows: Vec<Vec<f64>>,
    columns: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, columns], false));
    }
    PyArray2::from_vec2(py, &rows).map_err(runtime_error)
}

/// `(t, v)` rows as `[t, v_x, v_y, v_z]`.
pub(crate) fn time_vectors(rows: &[(f64, nalgebra::Vector3<f64>)]) -> Vec<Vec<f64>> {
    rows.iter().map(|(t, v)| vec![*t, v.x, v.y, v.z]).collect()
}

/// Argument `name` as rows of `N` floats: anything `numpy.asarray(x, dtype=float64)` takes
/// of shape (n, N) (an empty sequence is no rows). ValueError naming `name` otherwise.
/// `value` as a numpy array of `dtype`, C-contiguous and aligned (`numpy.require(value, dtype,
/// "AC")`, which copies only when needed): what a slice of its data needs. A view of a buffer
/// (`np.frombuffer` at an odd offset), or an array that came back from another process in
/// Dask's frames, may be unaligned, and a slice of it would be undefined behaviour.
pub(crate) fn aligned<'py>(value: &Bound<'py, PyAny>, dtype: &str) -> PyResult<Bound<'py, PyAny>> {
    value
        .py()
        .import("numpy")?
        .call_method1("require", (value, dtype, "AC"))
}

pub(crate) fn rows_of<const N: usize>(
    name: &str,
    value: &Bound<'_, PyAny>,
) -> PyResult<Vec<[f64; N]>> {
    let array = aligned(value, "float64")
        .map_err(|e| PyValueError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.iter().product::<usize>() == 0 && shape.len() <= 2 {
        return Ok(Vec::new());
    }
    if shape.len() != 2 || shape[1] != N {
        return Err(PyValueError::new_err(format!(
            "{name}: an array of shape (n, {N}) is needed, not {shape:?}"
        )));
    }
    let array = array.downcast::<PyArray2<f64>>()?.readonly();
    let flat = array.as_slice().map_err(runtime_error)?;
    Ok(flat
        .chunks_exact(N)
        .map(|c| c.try_into().expect("N values"))
        .collect())
}

/// A data error of rows read as a file's ([`slewcal::sim::recorded::read_imu_rows`]: line =
/// row + 2) as a ValueError naming the argument, the row (0-based) and the column.
pub(crate) fn rows_error(name: &str, n_rows: usize, e: slewcal::sim::recorded::DataError) -> PyErr {
    let column = e
        .column_name
        .as_ref()
        .map(|c| format!(", column `{c}`"))
        .unwrap_or_default();
    match e.line.checked_sub(2).filter(|&r| r < n_rows) {
        Some(row) => PyValueError::new_err(format!("{name} row {row}{column}: {}", e.message)),
        None => PyValueError::new_err(format!("{name}: {}", e.message)),
    }
}
