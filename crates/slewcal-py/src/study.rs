//! The covariance study from Python: the `Study` pyclass (summary, σ and index histories as
//! numpy arrays) that `run_study` returns, and `mission` and `design`.

use crate::convert::{array2, json_to_py, runtime_error, time_vectors, to_py, value_error};
use crate::progress::run_with_progress;
use crate::scenario::Scenario;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// What `run_study` returns: the summary and the histories behind it.
#[pyclass(module = "slewcal")]
pub(crate) struct Study {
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
        array2(py, rows, runs.len())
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
pub(crate) fn run_study(
    py: Python<'_>,
    scenario: &Scenario,
    progress: Option<PyObject>,
) -> PyResult<Study> {
    let s = scenario.inner.clone();
    let inner = run_with_progress(py, progress, |cb| {
        slewcal::study::run_study_with_progress(&s, &|| cb.tick())
    })?;
    let summary_json = serde_json::to_value(inner.summary()).map_err(runtime_error)?;
    Ok(Study {
        inner,
        summary_json,
    })
}

/// Solve and fly the scenario's missions (`slewcal mission --json`): a list of dicts.
#[pyfunction]
pub(crate) fn mission(py: Python<'_>, scenario: &Scenario) -> PyResult<PyObject> {
    let s = scenario.inner.clone();
    let study = py
        .allow_threads(move || slewcal::study::run_missions_study(&s))
        .map_err(value_error)?;
    to_py(py, &study.summary().missions)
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
pub(crate) fn design(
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
    let outcome = run_with_progress(py, progress, move |cb| {
        let tick = cb.clone();
        let on_evaluation: slewcal::design::EvaluationProgress = Arc::new(move || tick.tick());
        slewcal::study::design::design_slew(&s, &request, Some(on_evaluation))
    })?;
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
    d.set_item("design", to_py(py, &run.design)?)?;
    let slew = run.slew.as_deref().map(time_vectors);
    d.set_item("slew", array2(py, slew.unwrap_or_default(), 4)?)?;
    d.set_item(
        "reorientations",
        array2(py, time_vectors(&run.reorientations), 4)?,
    )?;
    Ok(d.into_any().unbind())
}
