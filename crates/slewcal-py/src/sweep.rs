//! Sweeps and Monte Carlo blocks from Python, for any executor: the plan of a sweep checked
//! here ([`SweepPlan`]: the grid's keys against their ranges before anything runs), the task a
//! worker runs for one point ([`run_point_task`]) or one block of Monte Carlo runs
//! ([`montecarlo_block_task`]) — from the scenario's TOML text, the overrides and the run
//! indices alone, its result plain arrays — and the results gathered back into the library's
//! table ([`SweepResult`]: `sweep.csv`'s and `sweep.json`'s text are the CLI's) or report.
//! Where the tasks run is the Python layer's business (`python/slewcal/_executor.py`).

use crate::convert::{aligned, json_to_py, py_to_toml, runtime_error, to_py, value_error};
use crate::progress::run_with_progress;
use crate::recorded::passes_of;
use crate::scenario::Scenario;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use slewcal::sim::estimate::PassPrior;
use slewcal::sim::montecarlo::{MonteCarloConfig, RunResult};
use slewcal::study::montecarlo::MonteCarloPlan;
use slewcal::study::sweep::{
    self, table::error_text, Axis, Job, JobOptions, Outcome, SweepGrid, SweepTable,
};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Run `f` on a rayon pool of `threads` threads (0: the global pool, every core): a worker
/// process of an executor usually gets one core, and the executor's processes are the
/// parallelism. The pools are kept, one per thread count.
fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    if threads == 0 {
        return Ok(f());
    }
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let pool = {
        let mut pools = POOLS
            .get_or_init(Default::default)
            .lock()
            .expect("not poisoned");
        match pools.get(&threads) {
            Some(p) => p.clone(),
            None => {
                let p = Arc::new(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()
                        .map_err(runtime_error)?,
                );
                pools.insert(threads, p.clone());
                p
            }
        }
    };
    Ok(pool.install(f))
}

fn job_of(what: &str) -> PyResult<Job> {
    Job::from_name(what).ok_or_else(|| {
        PyValueError::new_err(format!(
            "what = {what:?}: one of \"study\", \"design\", \"montecarlo\" is needed"
        ))
    })
}

/// The job's options as the tasks ship them (JSON).
fn options_of(json: &str) -> PyResult<JobOptions> {
    serde_json::from_str(json).map_err(value_error)
}

/// Overrides as the tasks ship them: a TOML table of `"section.key" = value`, in order.
fn overrides_text(o: &[(String, toml::Value)]) -> String {
    let table: toml::Table = o.iter().cloned().collect();
    toml::to_string(&table).expect("a table serializes")
}

fn overrides_of(text: &str) -> PyResult<Vec<(String, toml::Value)>> {
    let table: toml::Table = toml::from_str(text).map_err(value_error)?;
    Ok(table.into_iter().collect())
}

/// The grid of `grid`: a dict `{key: values}` (a Cartesian grid, the first key slowest; the
/// values a list, or a string `V1,V2,…` or `LO:HI:N[:log]` as `slewcal sweep --vary` takes),
/// or a list of dicts with the same keys (one point each).
fn grid_of(grid: &Bound<'_, PyAny>) -> PyResult<SweepGrid> {
    let err = |e: sweep::SweepError| PyValueError::new_err(error_text(&e));
    if let Ok(d) = grid.downcast::<PyDict>() {
        let mut axes = Vec::new();
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let axis = if v.is_instance_of::<PyString>() {
                Axis::from_spec(&key, &v.extract::<String>()?).map_err(err)?
            } else {
                let mut values = Vec::new();
                for x in v.try_iter().map_err(|_| {
                    PyValueError::new_err(format!(
                        "grid[{key:?}]: a list of values or a string \"V1,V2,…\" or \"LO:HI:N[:log]\" is needed"
                    ))
                })? {
                    values.push(py_to_toml(&key, &x?)?);
                }
                Axis { key, values }
            };
            axes.push(axis);
        }
        return SweepGrid::cartesian(axes).map_err(err);
    }
    if let Ok(list) = grid.downcast::<PyList>() {
        let mut keys: Option<Vec<String>> = None;
        let mut points = Vec::new();
        for (i, p) in list.iter().enumerate() {
            let d = p.downcast::<PyDict>().map_err(|_| {
                PyValueError::new_err(format!("grid[{i}]: a dict of key → value is needed"))
            })?;
            let these: Vec<String> = d.keys().extract()?;
            match &keys {
                None => keys = Some(these.clone()),
                Some(k) if *k != these => {
                    return Err(PyValueError::new_err(format!(
                        "grid[{i}]: keys {these:?}, but grid[0] has {k:?}: every point sets the same keys"
                    )))
                }
                _ => {}
            }
            let mut row = Vec::new();
            for (k, v) in d.iter() {
                row.push(py_to_toml(&k.extract::<String>()?, &v)?);
            }
            points.push(row);
        }
        let keys = keys.ok_or_else(|| PyValueError::new_err("grid: no points"))?;
        return Ok(SweepGrid { keys, points });
    }
    Err(PyValueError::new_err(
        "grid: a dict {key: values} (a Cartesian grid) or a list of dicts (one point each) is needed",
    ))
}

/// A sweep checked and ready: every point's scenario valid, the job's options in range.
#[pyclass(module = "slewcal", frozen)]
pub(crate) struct SweepPlan {
    plan: sweep::SweepPlan,
    scenario_toml: String,
    options_json: String,
}

#[pymethods]
impl SweepPlan {
    /// Check `grid` on `scenario` for job `what` (ValueError naming the point, the key and
    /// its allowed range).
    #[new]
    #[pyo3(signature = (scenario, grid, what="study", calibration=None, mission=None, runs=50, seed=1, passes=1))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Scenario,
        grid: &Bound<'_, PyAny>,
        what: &str,
        calibration: Option<String>,
        mission: Option<String>,
        runs: usize,
        seed: u64,
        passes: usize,
    ) -> PyResult<Self> {
        let job = job_of(what)?;
        let grid = grid_of(grid)?;
        let options = JobOptions {
            calibration,
            mission,
            runs,
            seed,
            passes,
        };
        let base = scenario.inner.clone();
        let plan = py
            .allow_threads(|| sweep::SweepPlan::new(&base, grid, job, options))
            .map_err(|e| PyValueError::new_err(error_text(&e)))?;
        Ok(SweepPlan {
            scenario_toml: plan.base.to_toml_string(),
            options_json: serde_json::to_string(&plan.options).expect("options serialize"),
            plan,
        })
    }

    /// The number of points.
    fn __len__(&self) -> usize {
        self.plan.scenarios.len()
    }

    /// The varied keys.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.plan.grid.keys.clone()
    }

    /// Point `i`'s task arguments: (scenario TOML, overrides TOML, what, options JSON).
    fn task(&self, i: usize) -> PyResult<(String, String, &'static str, String)> {
        if i >= self.plan.scenarios.len() {
            return Err(PyValueError::new_err(format!("no point {i}")));
        }
        Ok((
            self.scenario_toml.clone(),
            overrides_text(&self.plan.overrides(i)),
            self.plan.job.as_str(),
            self.options_json.clone(),
        ))
    }

    /// Run every point here, in parallel (rayon); `progress(n)` after every point.
    #[pyo3(signature = (progress=None))]
    fn run_local(&self, py: Python<'_>, progress: Option<PyObject>) -> PyResult<SweepResult> {
        let todo: Vec<usize> = (0..self.plan.scenarios.len()).collect();
        let done = run_with_progress(py, progress, |cb| {
            Ok::<_, String>(sweep::run_sweep(&self.plan, &todo, &|_, _| cb.tick()))
        })?;
        let mut table = self.plan.table();
        for (i, o) in done {
            table.points[i].outcome = o;
        }
        self.result(table)
    }

    /// The result of every point's task, in point order: each `(columns, values)` or an
    /// error's text. ValueError unless there is one per point.
    fn gather(&self, outcomes: &Bound<'_, PyList>) -> PyResult<SweepResult> {
        let n = self.plan.scenarios.len();
        if outcomes.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} results gathered for {n} points",
                outcomes.len()
            )));
        }
        let mut table = self.plan.table();
        for (i, o) in outcomes.iter().enumerate() {
            table.points[i].outcome = if let Ok(e) = o.extract::<String>() {
                Outcome::Failed(e)
            } else {
                let (columns, values): (Vec<String>, Bound<'_, PyAny>) =
                    o.extract().map_err(|_| {
                        PyValueError::new_err(format!(
                            "point {i}: a task result (columns, values) or an error text is needed"
                        ))
                    })?;
                let values = aligned(&values, "float64")?;
                let values = values.downcast::<PyArray1<f64>>()?.readonly();
                let values = values.as_slice().map_err(runtime_error)?;
                if values.len() != columns.len() {
                    return Err(PyValueError::new_err(format!(
                        "point {i}: {} values for {} columns",
                        values.len(),
                        columns.len()
                    )));
                }
                Outcome::Done(columns.into_iter().zip(values.iter().copied()).collect())
            };
        }
        self.result(table)
    }
}

impl SweepPlan {
    fn result(&self, table: SweepTable) -> PyResult<SweepResult> {
        let report = table.report(&self.plan.base, &self.plan.options);
        Ok(SweepResult {
            report_json: serde_json::to_string_pretty(&report).map_err(runtime_error)?,
            report,
            table,
        })
    }
}

/// What `sweep` returns: numpy arrays and their names, the text of `sweep.csv` and
/// `sweep.json` as `slewcal sweep` writes them.
#[pyclass(module = "slewcal", frozen)]
pub(crate) struct SweepResult {
    table: SweepTable,
    report: sweep::SweepReport,
    report_json: String,
}

#[pymethods]
impl SweepResult {
    /// The varied keys (the columns of `overrides`).
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.table.keys.clone()
    }

    /// Every point's value of each key (points × keys; an object array).
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let rows = PyList::empty(py);
        for p in &self.table.points {
            let row = PyList::empty(py);
            for v in &p.overrides {
                row.append(crate::convert::toml_to_py(py, v)?)?;
            }
            rows.append(row)?;
        }
        py.import("numpy")?.call_method1("array", (rows, "object"))
    }

    /// The result columns (the columns of `values`), as sweep.csv names them.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.report.columns.clone()
    }

    /// Every point's value of each column (points × columns; NaN where a point has none, as
    /// a failed point).
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let columns = &self.report.columns;
        let rows: Vec<Vec<f64>> = (0..self.table.points.len())
            .map(|i| {
                columns
                    .iter()
                    .map(|c| self.table.value(i, c).unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        crate::convert::array2(py, rows, columns.len())
    }

    /// Every point's error (None where it ran).
    #[getter]
    fn errors(&self) -> Vec<Option<String>> {
        self.report.points.iter().map(|p| p.error.clone()).collect()
    }

    /// The points that failed.
    #[getter]
    fn failed(&self) -> Vec<usize> {
        self.report.failed.clone()
    }

    /// The best point (sweep.json's `best`), or None.
    #[getter]
    fn best(&self, py: Python<'_>) -> PyResult<PyObject> {
        to_py(py, &self.report.best)
    }

    /// sweep.json's content, as dicts and lists.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<PyObject> {
        json_to_py(
            py,
            &serde_json::from_str(&self.report_json).map_err(runtime_error)?,
        )
    }

    /// sweep.csv's text: the bytes `slewcal sweep` writes for the same sweep.
    fn to_csv(&self) -> String {
        self.table.csv()
    }

    /// sweep.json's text, as `slewcal sweep` writes it.
    fn to_json(&self) -> String {
        self.report_json.clone()
    }

    /// A pandas DataFrame: the keys, `error`, then the columns (pandas must be installed).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "to_pandas needs pandas (pip install pandas); the result's arrays need nothing: {e}"
            ))
        })?;
        let data = PyDict::new(py);
        let overrides = self.overrides(py)?;
        for (k, key) in self.table.keys.iter().enumerate() {
            let col = overrides.get_item((pyo3::types::PySlice::full(py), k))?;
            data.set_item(key, col)?;
        }
        data.set_item("error", self.errors())?;
        let values = self.values(py)?;
        for (k, c) in self.report.columns.iter().enumerate() {
            data.set_item(c, values.get_item((pyo3::types::PySlice::full(py), k))?)?;
        }
        pandas.call_method1("DataFrame", (data,))
    }

    fn __len__(&self) -> usize {
        self.table.points.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "SweepResult(what={:?}, keys={:?}, points={}, failed={})",
            self.table.job.as_str(),
            self.table.keys,
            self.table.points.len(),
            self.report.failed.len()
        )
    }
}

/// One point, as a worker runs it: the base scenario's TOML, the point's overrides (TOML),
/// the job and its options (JSON), on `threads` threads (0: every core). Returns `(columns,
/// values)`, or the point's error as text (a failed point is recorded, not raised).
#[pyfunction]
#[pyo3(signature = (scenario_toml, overrides_toml, what, options_json, threads=1))]
pub(crate) fn run_point_task<'py>(
    py: Python<'py>,
    scenario_toml: &str,
    overrides_toml: &str,
    what: &str,
    options_json: &str,
    threads: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let job = job_of(what)?;
    let options = options_of(options_json)?;
    let overrides = overrides_of(overrides_toml)?;
    let result = py.allow_threads(|| {
        with_threads(threads, || {
            sweep::run_point_text(scenario_toml, &overrides, job, &options)
        })
    })?;
    match result {
        Ok(values) => {
            let (names, numbers): (Vec<String>, Vec<f64>) = values.into_iter().unzip();
            Ok((names, PyArray1::from_vec(py, numbers))
                .into_pyobject(py)?
                .into_any())
        }
        Err(e) => Ok(PyString::new(py, &error_text(&e)).into_any()),
    }
}

/// Parse the scenario of a task (the part of a task's cost that is not its job's).
#[pyfunction]
pub(crate) fn parse_scenario_task(py: Python<'_>, scenario_toml: &str) -> PyResult<usize> {
    let s = py
        .allow_threads(|| slewcal::scenario::Scenario::from_toml_str(scenario_toml))
        .map_err(value_error)?;
    Ok(s.study.calibrations.len())
}

/// The key of a Monte Carlo plan: the scenario's text, the calibration, mission and settings
/// (runs, seed, passes, pass prior).
type PlanKey = (String, String, Option<String>, usize, u64, usize, PassPrior);

/// A plan's key from a task's arguments (`passes` and `pass_prior` checked as `montecarlo`'s).
fn plan_key(
    scenario_toml: String,
    calibration: String,
    mission: Option<String>,
    runs: usize,
    seed: u64,
    passes: usize,
    pass_prior: &str,
) -> PyResult<PlanKey> {
    let (passes, pass_prior) = passes_of(passes, pass_prior)?;
    Ok((
        scenario_toml,
        calibration,
        mission,
        runs,
        seed,
        passes,
        pass_prior,
    ))
}

/// The plans this process made, with their keys.
type PlanCache = Mutex<Vec<(PlanKey, Arc<MonteCarloPlan>)>>;

/// The plans this process made, kept so that a worker's blocks of one Monte Carlo prepare its
/// calibration (its design, its covariance run, the missions) once: the last few.
fn plan_cache() -> &'static PlanCache {
    static CACHE: OnceLock<PlanCache> = OnceLock::new();
    CACHE.get_or_init(Default::default)
}

fn montecarlo_plan(key: &PlanKey) -> Result<Arc<MonteCarloPlan>, slewcal::study::StudyError> {
    if let Some((_, p)) = plan_cache()
        .lock()
        .expect("not poisoned")
        .iter()
        .find(|(k, _)| k == key)
    {
        return Ok(p.clone());
    }
    let (text, calibration, mission, runs, seed, passes, pass_prior) = key;
    let scenario = slewcal::scenario::Scenario::from_toml_str(text)?;
    let config = MonteCarloConfig {
        runs: *runs,
        seed: *seed,
        missions: !scenario.study.missions.is_empty(),
        passes: *passes,
        pass_prior: *pass_prior,
        ..MonteCarloConfig::default()
    };
    let plan = Arc::new(MonteCarloPlan::new(
        &scenario,
        calibration,
        mission.as_deref(),
        &config,
    )?);
    let mut cache = plan_cache().lock().expect("not poisoned");
    cache.push((key.clone(), plan.clone()));
    if cache.len() > 4 {
        cache.remove(0);
    }
    Ok(plan)
}

/// Runs `start..stop` of a Monte Carlo, as a worker runs them: the scenario's TOML, the
/// calibration, mission and settings, on `threads` threads (0: every core). Returns plain
/// arrays: `run` (n), `error` and `variance` (n × states), `nees`, `nis` (n), `misses`
/// (n × mission covectors × 4: downrange, crossrange nonlinear, then linear).
#[pyfunction]
#[pyo3(signature = (scenario_toml, calibration, mission, runs, seed, passes, start, stop, threads=1, pass_prior="once"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn montecarlo_block_task<'py>(
    py: Python<'py>,
    scenario_toml: String,
    calibration: String,
    mission: Option<String>,
    runs: usize,
    seed: u64,
    passes: usize,
    start: usize,
    stop: usize,
    threads: usize,
    pass_prior: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let key = plan_key(
        scenario_toml,
        calibration,
        mission,
        runs,
        seed,
        passes,
        pass_prior,
    )?;
    let results = py
        .allow_threads(|| {
            with_threads(threads, || {
                montecarlo_plan(&key)
                    .and_then(|p| p.block(start..stop, &slewcal::progress::go_on))
                    .map_err(|e| error_text(&e))
            })
        })?
        .map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    let rows = |f: &dyn Fn(&RunResult) -> Vec<f64>, width: usize| {
        crate::convert::array2(py, results.iter().map(f).collect(), width)
    };
    let n = results.first().map_or(0, |r| r.error.len());
    let k = results.first().map_or(0, |r| r.misses.len());
    d.set_item(
        "run",
        PyArray1::from_vec(py, results.iter().map(|r| r.run as u64).collect()),
    )?;
    d.set_item("error", rows(&|r| r.error.clone(), n)?)?;
    d.set_item("variance", rows(&|r| r.variance.clone(), n)?)?;
    d.set_item(
        "nees",
        PyArray1::from_vec(py, results.iter().map(|r| r.nees).collect()),
    )?;
    d.set_item(
        "nis",
        PyArray1::from_vec(py, results.iter().map(|r| r.nis).collect()),
    )?;
    d.set_item(
        "misses",
        rows(&|r| r.misses.iter().flatten().copied().collect(), 4 * k)?,
    )?;
    d.set_item("mission_covectors", k)?;
    Ok(d)
}

fn f64_rows(d: &Bound<'_, PyDict>, name: &str) -> PyResult<(Vec<f64>, usize, usize)> {
    let a = d
        .get_item(name)?
        .ok_or_else(|| PyValueError::new_err(format!("a block without `{name}`")))?;
    let a = aligned(&a, "float64")?;
    let a = a.downcast::<PyArray2<f64>>()?.readonly();
    let shape = a.shape().to_vec();
    Ok((
        a.as_slice().map_err(runtime_error)?.to_vec(),
        shape[0],
        shape[1],
    ))
}

fn f64_col(d: &Bound<'_, PyDict>, name: &str) -> PyResult<Vec<f64>> {
    let a = d
        .get_item(name)?
        .ok_or_else(|| PyValueError::new_err(format!("a block without `{name}`")))?;
    let a = aligned(&a, "float64")?;
    let a = a.downcast::<PyArray1<f64>>()?.readonly();
    Ok(a.as_slice().map_err(runtime_error)?.to_vec())
}

/// The Monte Carlo report of `blocks` (what [`montecarlo_block_task`] returned for each block,
/// in run order): the calibration prepared here, every run checked to be there once, in order
/// (ValueError otherwise: never a report of fewer runs), then the report the library makes of
/// them — montecarlo_<calibration>.json's content.
#[pyfunction]
#[pyo3(signature = (scenario_toml, calibration, mission, runs, seed, passes, blocks, pass_prior="once"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn montecarlo_report(
    py: Python<'_>,
    scenario_toml: String,
    calibration: String,
    mission: Option<String>,
    runs: usize,
    seed: u64,
    passes: usize,
    blocks: &Bound<'_, PyList>,
    pass_prior: &str,
) -> PyResult<PyObject> {
    let key = plan_key(
        scenario_toml,
        calibration,
        mission,
        runs,
        seed,
        passes,
        pass_prior,
    )?;
    let mut results = Vec::with_capacity(runs);
    for b in blocks.iter() {
        let d = b.downcast::<PyDict>()?;
        let run: Vec<u64> = {
            let a = d
                .get_item("run")?
                .ok_or_else(|| PyValueError::new_err("a block without `run`"))?;
            let a = aligned(&a, "uint64")?;
            let a = a.downcast::<PyArray1<u64>>()?.readonly();
            a.as_slice().map_err(runtime_error)?.to_vec()
        };
        let (error, ne, we) = f64_rows(d, "error")?;
        let (variance, nv, wv) = f64_rows(d, "variance")?;
        let (misses, nm, wm) = f64_rows(d, "misses")?;
        let nees = f64_col(d, "nees")?;
        let nis = f64_col(d, "nis")?;
        let n = run.len();
        if [ne, nv, nm, nees.len(), nis.len()].iter().any(|&x| x != n) {
            return Err(PyValueError::new_err(
                "a Monte Carlo block whose arrays have different numbers of runs",
            ));
        }
        for i in 0..n {
            results.push(RunResult {
                run: run[i] as usize,
                error: error[i * we..(i + 1) * we].to_vec(),
                variance: variance[i * wv..(i + 1) * wv].to_vec(),
                nees: nees[i],
                nis: nis[i],
                misses: misses[i * wm..(i + 1) * wm]
                    .chunks_exact(4)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect(),
            });
        }
    }
    let report = py
        .allow_threads(|| montecarlo_plan(&key).and_then(|p| p.report(&results)))
        .map_err(|e| PyValueError::new_err(error_text(&e)))?;
    to_py(py, &report)
}

/// Prepare (and keep, for [`montecarlo_report`]) a Monte Carlo's plan here: its errors
/// (a bad calibration, mission or setting) raised before any task is shipped.
#[pyfunction]
#[pyo3(signature = (scenario_toml, calibration, mission, runs, seed, passes, pass_prior="once"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn montecarlo_prepare(
    py: Python<'_>,
    scenario_toml: String,
    calibration: String,
    mission: Option<String>,
    runs: usize,
    seed: u64,
    passes: usize,
    pass_prior: &str,
) -> PyResult<()> {
    let key = plan_key(
        scenario_toml,
        calibration,
        mission,
        runs,
        seed,
        passes,
        pass_prior,
    )?;
    py.allow_threads(|| montecarlo_plan(&key).map(|_| ()))
        .map_err(|e| PyValueError::new_err(error_text(&e)))
}
