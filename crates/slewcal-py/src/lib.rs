//! `import slewcal`: the Python layer over the slewcal library (issue 14). It owns no physics:
//! every function converts its arguments, calls the library with the GIL released, and
//! converts the result (dicts from the same serde types the CLI writes as JSON, numpy arrays
//! where the data are arrays).

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use slewcal::scenario::Scenario as Inner;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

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

/// A Python value as TOML: a bool, a str, an integer (a Python int or a numpy integer: an
/// object with `__index__`) as a TOML integer, a float (or a numpy float) as a TOML float, a
/// list or tuple of them as an array. Anything else (a dict, a set, …) is a ValueError naming
/// the key.
fn py_to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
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

/// The progress callback as a library callback, told after every unit of work (from the
/// thread running the library call or from its worker threads; the calling thread waits in
/// [`Callback::run`]).
///
/// Each tick takes the GIL, numbers itself (so the numbers count up in the order the ticks get
/// the GIL) and calls `progress(n)`. The first error — an exception of the callback, or the
/// KeyboardInterrupt that Ctrl-C raises on the waiting main thread — is kept, the callback is
/// not called again, and every later tick returns `Break`: the library stops the run at its
/// next unit and returns its `Cancelled` error, and [`Callback::raise`] raises the kept error
/// instead. Without a callback a tick only says whether to stop.
struct Callback {
    callback: Option<PyObject>,
    /// Set by the first error: later ticks return `Break` at once, without the GIL.
    failed: AtomicBool,
    /// The first error.
    error: Mutex<Option<PyErr>>,
    /// Ticks numbered so far; only changed under the GIL.
    count: AtomicU64,
}

/// How often the waiting thread runs Python's signal handlers.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(20);

impl Callback {
    fn new(callback: Option<PyObject>) -> Arc<Self> {
        Arc::new(Callback {
            callback,
            failed: AtomicBool::new(false),
            error: Mutex::new(None),
            count: AtomicU64::new(0),
        })
    }

    /// Keep `e` if it is the first error; from now on every tick stops the run.
    fn fail(&self, e: PyErr) {
        let mut error = self.error.lock().expect("not poisoned");
        if !self.failed.swap(true, Ordering::AcqRel) {
            *error = Some(e);
        }
    }

    fn tick(&self) -> ControlFlow<()> {
        if self.failed.load(Ordering::Acquire) {
            return ControlFlow::Break(());
        }
        let Some(cb) = &self.callback else {
            return ControlFlow::Continue(());
        };
        Python::with_gil(|py| {
            // Another tick may have failed while this one waited for the GIL.
            if self.failed.load(Ordering::Acquire) {
                return;
            }
            let n = self.count.fetch_add(1, Ordering::Relaxed) + 1;
            if let Err(e) = cb.call1(py, (n,)) {
                // Dropped here, with the GIL, if another call (run while this one let go of
                // the GIL) failed first.
                self.fail(e);
            }
        });
        if self.failed.load(Ordering::Acquire) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// Run `work` (the library call, which gets the ticks) on a thread of its own while this
    /// thread, without the GIL, waits for it and every [`SIGNAL_POLL`] runs Python's signal
    /// handlers (they run only on Python's main thread): a KeyboardInterrupt stops the run at
    /// its next tick.
    fn run<T: Send>(&self, py: Python<'_>, work: impl FnOnce() -> T + Send) -> T {
        let done = (Mutex::new(false), std::sync::Condvar::new());
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let out = work();
                *done.0.lock().expect("not poisoned") = true;
                done.1.notify_all();
                out
            });
            // Until the work is done (or has panicked: then it is finished, not done).
            while !worker.is_finished() {
                let finished = py.allow_threads(|| {
                    let guard = done.0.lock().expect("not poisoned");
                    let (guard, _) = done
                        .1
                        .wait_timeout_while(guard, SIGNAL_POLL, |finished| !*finished)
                        .expect("not poisoned");
                    *guard
                });
                if finished {
                    break;
                }
                if let Err(e) = py.check_signals() {
                    self.fail(e);
                }
            }
            match worker.join() {
                Ok(out) => out,
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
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
/// `progress(n)` is called after every fix of every run. An exception the callback raises,
/// or the KeyboardInterrupt of Ctrl-C, stops the run at its next fix and is raised; the
/// callback is not called after it.
#[pyfunction]
#[pyo3(signature = (scenario, progress=None))]
fn run_study(py: Python<'_>, scenario: &Scenario, progress: Option<PyObject>) -> PyResult<Study> {
    let s = scenario.inner.clone();
    let cb = Callback::new(progress);
    let result = cb.run(py, || {
        slewcal::study::run_study_with_progress(&s, &|| cb.tick())
    });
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
/// `progress(n)` is called after every design evaluation (from the library's worker threads,
/// one at a time under the GIL). An exception the callback raises, or the KeyboardInterrupt
/// of Ctrl-C, stops the design at its next evaluation (descents under way stop, starts not
/// begun are skipped) and is raised; the callback is not called after it. The comparison runs
/// after the design (six_position, baseball_stitch, the greedy slews) are not interrupted.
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
    let outcome = cb.run(py, move || {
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

/// A value serialized as the CLI writes it to JSON, as Python dicts and lists.
fn to_py(py: Python<'_>, v: &impl serde::Serialize) -> PyResult<PyObject> {
    json_to_py(py, &serde_json::to_value(v).map_err(runtime_error)?)
}

/// Rows as a numpy array of `columns` columns (an empty array keeps its column count).
fn array2(py: Python<'_>, rows: Vec<Vec<f64>>, columns: usize) -> PyResult<PyObject> {
    if rows.is_empty() {
        return Ok(PyArray2::<f64>::zeros(py, [0, columns], false)
            .into_any()
            .unbind());
    }
    Ok(PyArray2::from_vec2(py, &rows)
        .map_err(runtime_error)?
        .into_any()
        .unbind())
}

/// `(t, v)` rows as `[t, v_x, v_y, v_z]`.
fn time_vectors(rows: &[(f64, nalgebra::Vector3<f64>)]) -> Vec<Vec<f64>> {
    rows.iter().map(|(t, v)| vec![*t, v.x, v.y, v.z]).collect()
}

/// Argument `name` as rows of `N` floats: anything `numpy.asarray(x, dtype=float64)` takes
/// of shape (n, N) (an empty sequence is no rows). ValueError naming `name` otherwise.
fn rows_of<const N: usize>(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; N]>> {
    let py = value.py();
    let array = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (value, "float64"))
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
fn rows_error(name: &str, n_rows: usize, e: slewcal::sim::recorded::DataError) -> PyErr {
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

/// The prior-free and information analysis of one calibration (`slewcal observe --json`):
/// rank, unobservable and weakest combinations, spectrum, λᵀPλ, correlated pairs. A designed
/// slew is designed for `mission` (default the first listed).
#[pyfunction]
#[pyo3(signature = (scenario, calibration, mission=None))]
fn observe(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    mission: Option<String>,
) -> PyResult<PyObject> {
    let s = scenario.inner.clone();
    let run = py
        .allow_threads(move || {
            let system = s.system()?;
            slewcal::study::run_calibration_judged(&s, &system, &calibration, mission.as_deref())
        })
        .map_err(value_error)?;
    to_py(py, &run.observability)
}

/// Simulate a calibration on the nonlinear system (`slewcal simulate`): a dict with `imu`
/// (rows: the columns `imu_columns`, in `imu_format`), `fixes` (rows time_s, x_m, y_m, z_m),
/// `static_intervals` (rows start_s, end_s; a rate table's zero-velocity updates), `truth`
/// (truth.json's content), and a designed slew's `slew` (rows time_s, ω in rad/s) and
/// `reorientations` (rows time_s, rotation vector in rad), as numpy arrays. `errors` gives
/// the injected instrument errors by state name (the others zero), instead of the prior's
/// draw; the noise is the seed's either way.
#[pyfunction]
#[pyo3(signature = (scenario, calibration, seed=1, mission=None, zero_errors=false, errors=None, noise=true))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    seed: u64,
    mission: Option<String>,
    zero_errors: bool,
    errors: Option<&Bound<'_, PyDict>>,
    noise: bool,
) -> PyResult<PyObject> {
    let errors_toml = match errors {
        Some(d) => {
            let mut table = toml::Table::new();
            for (k, v) in d.iter() {
                let key: String = k.extract()?;
                let value: f64 = v.extract().map_err(|_| {
                    PyValueError::new_err(format!("errors[{key:?}]: a number is needed"))
                })?;
                table.insert(key, toml::Value::Float(value));
            }
            Some(table.to_string())
        }
        None => None,
    };
    let s = scenario.inner.clone();
    let sim = py
        .allow_threads(move || {
            let system = s.system().map_err(|e| e.to_string())?;
            let request = slewcal::study::pipeline::SimulateRequest {
                calibration: &calibration,
                mission: mission.as_deref(),
                seed,
                zero_errors,
                errors_toml: errors_toml.as_deref(),
                noise,
            };
            slewcal::study::pipeline::simulate_calibration(&s, &system, &request).map_err(|e| match e
            {
                slewcal::study::pipeline::SimulateError::Errors(e) => format!("errors: {e}"),
                e => e.to_string(),
            })
        })
        .map_err(PyValueError::new_err)?;
    let imu = &sim.data.imu;
    let imu_rows: Vec<Vec<f64>> = imu
        .times_s
        .iter()
        .zip(&imu.gyro)
        .zip(&imu.accel)
        .map(|((t, g), a)| vec![*t, g.x, g.y, g.z, a.x, a.y, a.z])
        .collect();
    let fixes: Vec<Vec<f64>> = sim
        .data
        .fixes
        .iter()
        .map(|f| vec![f.t_s, f.x_e.x, f.x_e.y, f.x_e.z])
        .collect();
    let statics: Vec<Vec<f64>> = sim
        .static_intervals
        .iter()
        .map(|i| vec![i.start_s, i.end_s])
        .collect();
    let d = PyDict::new(py);
    d.set_item("imu", array2(py, imu_rows, 7)?)?;
    d.set_item(
        "imu_columns",
        imu.format.header().split(',').collect::<Vec<_>>(),
    )?;
    d.set_item("imu_format", imu.format.as_str())?;
    d.set_item("fixes", array2(py, fixes, 4)?)?;
    d.set_item(
        "fixes_columns",
        slewcal::sim::recorded::FIXES_HEADER
            .split(',')
            .collect::<Vec<_>>(),
    )?;
    d.set_item("static_intervals", array2(py, statics, 2)?)?;
    d.set_item(
        "static_columns",
        slewcal::sim::static_intervals::STATIC_HEADER
            .split(',')
            .collect::<Vec<_>>(),
    )?;
    d.set_item("truth", to_py(py, &sim.truth)?)?;
    let slew = sim.prepared.slew.as_deref().map(time_vectors);
    d.set_item("slew", array2(py, slew.unwrap_or_default(), 4)?)?;
    d.set_item(
        "reorientations",
        array2(py, time_vectors(&sim.prepared.reorientations), 4)?,
    )?;
    Ok(d.into_any().unbind())
}

/// What a recorded array is called in `estimate.json` (`imu_file`, `fixes_file`,
/// `static_source`).
const ARRAY_SOURCE: &str = "(array)";

/// Estimate every instrument error, with its 1σ, from recorded data (`slewcal estimate`):
/// `imu` has the columns of an IMU file in `imu_format` ("rates": time_s, ω xyz rad/s, f xyz
/// m/s²; "increments": time_s, Δθ xyz rad, Δv xyz m/s), `fixes` the rows time_s, x_m, y_m,
/// z_m, `static_intervals` the rows start_s, end_s (a rate table; without them its detector
/// finds them). The rows are checked as the files' rows are (ValueError naming the argument,
/// row and column). Returns a dict: `estimate` (estimate.json's content, `consistent` false
/// when the data do not fit the model) and `calibration` (calibration.json's).
#[pyfunction]
#[pyo3(signature = (scenario, imu, fixes=None, static_intervals=None, calibration=None, mission=None, imu_format="rates", passes=1, time_offset_s=0.0, max_gap_s=0.0))]
#[allow(clippy::too_many_arguments)]
fn estimate(
    py: Python<'_>,
    scenario: &Scenario,
    imu: &Bound<'_, PyAny>,
    fixes: Option<&Bound<'_, PyAny>>,
    static_intervals: Option<&Bound<'_, PyAny>>,
    calibration: Option<String>,
    mission: Option<String>,
    imu_format: &str,
    passes: usize,
    time_offset_s: f64,
    max_gap_s: f64,
) -> PyResult<PyObject> {
    use slewcal::sim::recorded::{ImuFormat, ImuReadOptions, RecordedData};
    let format = match imu_format {
        "rates" => ImuFormat::Rates,
        "increments" => ImuFormat::Increments,
        other => {
            return Err(PyValueError::new_err(format!(
                "imu_format = {other:?}; allowed: \"rates\" or \"increments\""
            )))
        }
    };
    if !(1..=100).contains(&passes) {
        return Err(PyValueError::new_err(format!(
            "passes = {passes}; allowed: 1 ≤ passes ≤ 100"
        )));
    }
    if !time_offset_s.is_finite() {
        return Err(PyValueError::new_err(format!(
            "time_offset_s = {time_offset_s}; allowed: a finite time (s)"
        )));
    }
    let options = ImuReadOptions::bridging(max_gap_s).map_err(value_error)?;
    let imu_rows = rows_of::<7>("imu", imu)?;
    let fix_rows = fixes.map(|f| rows_of::<4>("fixes", f)).transpose()?;
    let static_rows = static_intervals
        .map(|s| rows_of::<2>("static_intervals", s))
        .transpose()?;
    let s = scenario.inner.clone();
    let (report, calibration_file) = py.allow_threads(move || -> PyResult<_> {
        use slewcal::study::pipeline::{add_zero_velocity_updates, estimate_calibration, ZuptSource};
        let (imu, read) = slewcal::sim::recorded::read_imu_rows(format, &imu_rows, &options)
            .map_err(|e| rows_error("imu", imu_rows.len(), e))?;
        let fixes = match &fix_rows {
            Some(rows) => slewcal::sim::recorded::read_fixes_rows(rows, Some(imu.span_s()))
                .map_err(|e| rows_error("fixes", rows.len(), e))?,
            None => Vec::new(),
        };
        let given = static_rows
            .as_ref()
            .map(|rows| {
                slewcal::sim::static_intervals::read_static_rows(rows)
                    .map_err(|e| rows_error("static_intervals", rows.len(), e))
            })
            .transpose()?;
        let mut data = RecordedData {
            imu,
            fixes,
            zupts: Vec::new(),
        };
        data.shift_time_s(time_offset_s);
        let zupts =
            add_zero_velocity_updates(&s, &mut data, given.as_deref()).map_err(|e| match e {
                slewcal::study::pipeline::ReferencesError::StaticWithoutZupts => {
                    PyValueError::new_err(format!("static_intervals: {e}"))
                }
                e => PyValueError::new_err(format!(
                    "fixes: {e}; give fixes, or on a rate table static intervals or a record \
                     in which the detector finds some"
                )),
            })?;
        let system = s.system().map_err(value_error)?;
        let source = slewcal::sim::files::EstimateSource {
            imu_file: ARRAY_SOURCE.into(),
            fixes_file: if fix_rows.is_some() {
                ARRAY_SOURCE.into()
            } else {
                String::new()
            },
            static_source: match zupts {
                ZuptSource::Given => ARRAY_SOURCE.into(),
                ZuptSource::Detector => "detector".into(),
                ZuptSource::None => String::new(),
            },
            passes,
            max_gap_s,
            read,
            time_offset_s,
        };
        let outcome = estimate_calibration(
            &s,
            &system,
            &data,
            calibration.as_deref(),
            mission.as_deref(),
            &source,
        )
        .map_err(value_error)?;
        let calibration_file = slewcal::sim::calibration_file::CalibrationFile::new(
            &system.model,
            &outcome.estimate.theta,
            &outcome.estimate.p_final,
            &outcome.calibration,
            s.model.platform_frame,
        )
        .map_err(runtime_error)?;
        Ok((outcome.report, calibration_file))
    })?;
    let d = PyDict::new(py);
    d.set_item("estimate", to_py(py, &report)?)?;
    d.set_item("calibration", to_py(py, &calibration_file)?)?;
    Ok(d.into_any().unbind())
}

/// Simulate and estimate `runs` times against the covariance analysis (`slewcal
/// montecarlo`): run k draws a truth from the prior with the stream (seed, k). Returns the
/// report (montecarlo_<calibration>.json's content). `progress(n)` is called after every run;
/// an exception it raises, or the KeyboardInterrupt of Ctrl-C, stops the Monte Carlo (runs
/// under way finish, the others are skipped) and is raised.
#[pyfunction]
#[pyo3(signature = (scenario, calibration, runs=50, seed=1, mission=None, passes=1, progress=None))]
#[allow(clippy::too_many_arguments)]
fn montecarlo(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    runs: usize,
    seed: u64,
    mission: Option<String>,
    passes: usize,
    progress: Option<PyObject>,
) -> PyResult<PyObject> {
    if !(1..=100).contains(&passes) {
        return Err(PyValueError::new_err(format!(
            "passes = {passes}; allowed: 1 ≤ passes ≤ 100"
        )));
    }
    let s = scenario.inner.clone();
    let config = slewcal::sim::montecarlo::MonteCarloConfig {
        runs,
        seed,
        missions: !s.study.missions.is_empty(),
        passes,
        ..slewcal::sim::montecarlo::MonteCarloConfig::default()
    };
    let cb = Callback::new(progress);
    let result = cb.run(py, || {
        slewcal::study::montecarlo::run_montecarlo(
            &s,
            &calibration,
            mission.as_deref(),
            &config,
            &|| cb.tick(),
        )
    });
    cb.raise()?;
    let report = result.map_err(value_error)?;
    to_py(py, &report)
}

/// The Rust extension; `python/slewcal/__init__.py` re-exports it.
#[pymodule]
fn _slewcal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Study>()?;
    m.add_function(wrap_pyfunction!(run_study, m)?)?;
    m.add_function(wrap_pyfunction!(mission, m)?)?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(observe, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
