//! `import slewcal`: the Python layer over the slewcal library (issue 14). It owns no physics:
//! every function converts its arguments, calls the library with the GIL released, and
//! converts the result (dicts from the same serde types the CLI writes as JSON, numpy arrays
//! where the data are arrays).

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use slewcal::scenario::Scenario as Inner;
use std::sync::Arc;

/// A scenario: every key of `slewcal scenario`, validated.
#[pyclass(module = "slewcal")]
#[derive(Clone)]
struct Scenario {
    inner: Inner,
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn runtime_error(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// A TOML value as a Python object (through JSON).
fn toml_to_py(py: Python<'_>, v: &toml::Value) -> PyResult<PyObject> {
    json_to_py(py, &serde_json::to_value(v).map_err(runtime_error)?)
}

fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<PyObject> {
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

/// A Python value (bool, int, float, str, or a list of them) as TOML.
fn py_to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(items) = v.try_iter() {
        let mut out = Vec::new();
        for x in items {
            out.push(py_to_toml(key, &x?)?);
        }
        return Ok(toml::Value::Array(out));
    }
    if let Ok(f) = v.extract::<f64>() {
        // numpy scalars
        return Ok(toml::Value::Float(f));
    }
    Err(PyValueError::new_err(format!(
        "scenario key `{key}`: a bool, int, float, str or list is needed, not {}",
        v.get_type().name()?
    )))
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

/// The progress callback as a library callback: called (with the GIL) after every unit of
/// work; an exception it raises, or Ctrl-C, is kept and raised when the run returns.
struct Callback {
    callback: Option<PyObject>,
    error: std::sync::Mutex<Option<PyErr>>,
    count: std::sync::atomic::AtomicU64,
}

impl Callback {
    fn new(callback: Option<PyObject>) -> Arc<Self> {
        Arc::new(Callback {
            callback,
            error: std::sync::Mutex::new(None),
            count: std::sync::atomic::AtomicU64::new(0),
        })
    }

    fn tick(&self) {
        let n = self
            .count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        let mut error = self.error.lock().expect("not poisoned");
        if error.is_some() {
            return;
        }
        Python::with_gil(|py| {
            if let Err(e) = py.check_signals() {
                *error = Some(e);
                return;
            }
            if let Some(cb) = &self.callback {
                if let Err(e) = cb.call1(py, (n,)) {
                    *error = Some(e);
                }
            }
        });
    }

    fn raise(&self) -> PyResult<()> {
        match self.error.lock().expect("not poisoned").take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// What `run_study` returns: the summary and the histories behind it.
#[pyclass(module = "slewcal")]
struct Study {
    inner: slewcal::study::Study,
    summary_json: serde_json::Value,
}

impl Study {
    fn run(
        &self,
        calibration: &str,
        mission: Option<&str>,
    ) -> PyResult<&slewcal::study::CalibrationRun> {
        self.inner
            .calibrations
            .iter()
            .find(|c| {
                c.name == calibration && (mission.is_none() || c.mission.as_deref() == mission)
            })
            .ok_or_else(|| {
                let runs: Vec<String> = self
                    .inner
                    .calibrations
                    .iter()
                    .map(|c| match &c.mission {
                        Some(m) => format!("{}/{m}", c.name),
                        None => c.name.clone(),
                    })
                    .collect();
                PyValueError::new_err(format!(
                    "no run of calibration `{calibration}`{}; the study ran: {}",
                    mission
                        .map(|m| format!(" for mission `{m}`"))
                        .unwrap_or_default(),
                    runs.join(", ")
                ))
            })
    }

    /// Entry of `Study::mission_covectors` for `mission` and covector `form`.
    fn covector_entry(&self, mission: &str, form: Option<&str>) -> PyResult<usize> {
        let entries = self.inner.mission_covectors();
        entries
            .iter()
            .position(|(m, c)| m.name == mission && form.is_none_or(|f| c.form.as_str() == f))
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "no mission `{mission}`{} in the study; it judged: {}",
                    form.map(|f| format!(" with covector `{f}`"))
                        .unwrap_or_default(),
                    entries
                        .iter()
                        .map(|(m, c)| format!("{}/{}", m.name, c.form.as_str()))
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
    }
}

#[pymethods]
impl Study {
    /// summary.json's content, as dicts and lists.
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<PyObject> {
        json_to_py(py, &self.summary_json)
    }

    /// The state names, in the columns' order of `sigma`.
    #[getter]
    fn states(&self) -> Vec<String> {
        self.inner.layout.state_names()
    }

    /// The SI unit of every state, in the order of `states` (summary.json's `units`).
    #[getter]
    fn units(&self) -> Vec<String> {
        let units = &self.summary_json["units"];
        self.inner
            .layout
            .state_names()
            .iter()
            .map(|n| units[n].as_str().unwrap_or_default().to_string())
            .collect()
    }

    /// Times (s) of a run's rows: t = 0 and every fix.
    #[pyo3(signature = (calibration, mission=None))]
    fn time_s<'py>(
        &self,
        py: Python<'py>,
        calibration: &str,
        mission: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let run = self.run(calibration, mission)?;
        Ok(PyArray1::from_slice(py, &run.record.times_s))
    }

    /// 1σ of every state (columns, `states`) at t = 0 and after every fix (rows), as
    /// sigma_<calibration>.csv holds it. `mission` picks a designed slew's run.
    #[pyo3(signature = (calibration, mission=None))]
    fn sigma<'py>(
        &self,
        py: Python<'py>,
        calibration: &str,
        mission: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let run = self.run(calibration, mission)?;
        let rows: Vec<Vec<f64>> = run
            .record
            .sigma
            .iter()
            .map(|s| s.iter().copied().collect())
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(runtime_error)
    }

    /// The mission index (m²) at t = 0 and after every fix (rows) of every run that judges
    /// `mission` (columns, `index_columns(mission)`), for covector `form` (default: the first
    /// listed), as index_<mission>.csv holds it.
    #[pyo3(signature = (mission, form=None))]
    fn index<'py>(
        &self,
        py: Python<'py>,
        mission: &str,
        form: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let k = self.covector_entry(mission, form)?;
        let runs: Vec<_> = self.inner.runs_for_mission(mission).collect();
        let n = runs.first().map_or(0, |r| r.record.times_s.len());
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|row| {
                runs.iter()
                    .map(|r| r.index_history[k].get(row).copied().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, runs.len()], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(runtime_error)
    }

    /// The calibration of every column of `index(mission)`.
    fn index_columns(&self, mission: &str) -> Vec<String> {
        self.inner
            .runs_for_mission(mission)
            .map(|r| r.name.clone())
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Study(calibrations={:?}, missions={:?})",
            self.inner
                .calibrations
                .iter()
                .map(|c| c.name.clone())
                .collect::<Vec<_>>(),
            self.inner
                .missions
                .iter()
                .map(|m| m.name.clone())
                .collect::<Vec<_>>()
        )
    }
}

/// Run every calibration the scenario lists and judge them by its missions (`slewcal study`).
/// `progress(n)` is called after every fix of every run; Ctrl-C interrupts.
#[pyfunction]
#[pyo3(signature = (scenario, progress=None))]
fn run_study(py: Python<'_>, scenario: &Scenario, progress: Option<PyObject>) -> PyResult<Study> {
    let s = scenario.inner.clone();
    let cb = Callback::new(progress);
    let tick = cb.clone();
    let result =
        py.allow_threads(move || slewcal::study::run_study_with_progress(&s, &|| tick.tick()));
    cb.raise()?;
    let inner = result.map_err(value_error)?;
    let summary_json = serde_json::to_value(inner.summary()).map_err(runtime_error)?;
    Ok(Study {
        inner,
        summary_json,
    })
}

/// Solve and fly the scenario's missions (`slewcal mission --json`): a list of dicts.
#[pyfunction]
fn mission(py: Python<'_>, scenario: &Scenario) -> PyResult<PyObject> {
    let s = scenario.inner.clone();
    let study = py
        .allow_threads(move || slewcal::study::run_missions_study(&s))
        .map_err(value_error)?;
    let v = serde_json::to_value(study.summary().missions).map_err(runtime_error)?;
    json_to_py(py, &v)
}

/// Design one optimized slew (`slewcal design`): a dict with its index per mission, its
/// design report (starts, evaluations, floor), `slew` (rows time_s, ω_x, ω_y, ω_z in rad/s)
/// and `reorientations` (rows time_s, rotation vector in platform axes, rad) as numpy arrays.
#[pyfunction]
#[pyo3(signature = (scenario, mission=None, joint=false, reorientations=0, seed=None, starts=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn design(
    py: Python<'_>,
    scenario: &Scenario,
    mission: Option<String>,
    joint: bool,
    reorientations: usize,
    seed: Option<u64>,
    starts: Option<usize>,
    progress: Option<PyObject>,
) -> PyResult<PyObject> {
    let s = scenario.inner.clone();
    let request = slewcal::study::design::DesignRequest {
        mission,
        joint,
        reorientations,
        seed,
        random_starts: starts,
    };
    let cb = Callback::new(progress);
    let tick = cb.clone();
    let on_evaluation: slewcal::design::EvaluationProgress = Arc::new(move || tick.tick());
    let outcome = py.allow_threads(move || {
        slewcal::study::design::design_slew(&s, &request, Some(on_evaluation))
    });
    cb.raise()?;
    let outcome = outcome.map_err(value_error)?;
    let run = &outcome.design;
    let d = PyDict::new(py);
    d.set_item("calibration", &run.name)?;
    d.set_item("mission", &run.mission)?;
    // Each mission's index at the end, for its first covector form (the design's).
    let index = PyDict::new(py);
    let mut k = 0;
    for m in &outcome.missions {
        if let Some(v) = run.index_history.get(k).and_then(|h| h.last()) {
            index.set_item(&m.name, *v)?;
        }
        k += m.covectors.len();
    }
    d.set_item("index_m2", index)?;
    d.set_item(
        "design",
        json_to_py(
            py,
            &serde_json::to_value(&run.design).map_err(runtime_error)?,
        )?,
    )?;
    let slew: Vec<Vec<f64>> = run
        .slew
        .as_deref()
        .unwrap_or_default()
        .iter()
        .map(|(t, w)| vec![*t, w[0], w[1], w[2]])
        .collect();
    let rows = |v: Vec<Vec<f64>>| -> PyResult<PyObject> {
        if v.is_empty() {
            return Ok(PyArray2::<f64>::zeros(py, [0, 4], false)
                .into_any()
                .unbind());
        }
        Ok(PyArray2::from_vec2(py, &v)
            .map_err(runtime_error)?
            .into_any()
            .unbind())
    };
    d.set_item("slew", rows(slew)?)?;
    let jumps: Vec<Vec<f64>> = run
        .reorientations
        .iter()
        .map(|(t, r)| vec![*t, r[0], r[1], r[2]])
        .collect();
    d.set_item("reorientations", rows(jumps)?)?;
    Ok(d.into_any().unbind())
}

/// The Rust extension; `python/slewcal/__init__.py` re-exports it.
#[pymodule]
fn _slewcal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Study>()?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(mission, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
