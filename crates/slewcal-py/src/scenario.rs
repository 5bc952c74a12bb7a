//! The `Scenario` pyclass: a validated scenario, read from TOML or a file, read and set key
//! by key.

use crate::convert::{py_to_toml, toml_to_py, value_error};
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use slewcal::scenario::Scenario as Inner;

/// A scenario: every key of `slewcal scenario`, validated.
#[pyclass(module = "slewcal")]
#[derive(Clone)]
pub(crate) struct Scenario {
    pub(crate) inner: Inner,
}

#[pymethods]
impl Scenario {
    /// The embedded thesis default (`slewcal scenario`).
    #[staticmethod]
    fn default() -> Self {
        Scenario {
            inner: Inner::default(),
        }
    }

    /// Parse and validate TOML text; missing keys take their defaults. Raises ValueError naming
    /// the key (and line, column) and the allowed range.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Inner::from_toml_str(text)
            .map(|inner| Scenario { inner })
            .map_err(value_error)
    }

    /// Read a scenario file (files it names, such as replay.file, relative to it).
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Self> {
        Inner::from_file(&path)
            .map(|inner| Scenario { inner })
            .map_err(value_error)
    }

    /// The scenario as TOML (every key, no comments).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// `s["centrifuge.arm_length_m"]`
    fn __getitem__(&self, py: Python<'_>, key: &str) -> PyResult<PyObject> {
        let v = self
            .inner
            .get_key(key)
            .map_err(|e| PyKeyError::new_err(e.to_string()))?;
        toml_to_py(py, &v)
    }

    /// `s["centrifuge.arm_length_m"] = 5.0`: validated at once (ValueError naming the key and
    /// the allowed range; the scenario is unchanged then).
    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = py_to_toml(key, value)?;
        self.inner = self.inner.with_key(key, v).map_err(value_error)?;
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(fixture={:?}, calibrations={:?}, missions={:?})",
            self.inner.fixture.kind, self.inner.study.calibrations, self.inner.study.missions
        )
    }
}
