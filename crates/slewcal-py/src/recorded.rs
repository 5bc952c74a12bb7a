//! Simulation and recorded data from Python: `observe` (one calibration's observability),
//! `simulate` (a calibration's data on the nonlinear system), `estimate` (instrument errors
//! from recorded rows) and `montecarlo`.

use crate::convert::{
    array2, rows_error, rows_of, runtime_error, time_vectors, to_py, value_error,
};
use crate::progress::{run_with_progress, run_with_progress_raising};
use crate::scenario::Scenario;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The prior-free and information analysis of one calibration (`slewcal observe --json`):
/// rank, unobservable and weakest combinations, spectrum, λᵀPλ, correlated pairs. A designed
/// slew is designed for `mission` (default the first listed). `progress(n)` is called after
/// every fix of the calibration's covariance run (one per time of the fixture's schedule); an
/// exception it raises, or the KeyboardInterrupt of Ctrl-C, stops the run at its next fix and
/// is raised.
#[pyfunction]
#[pyo3(signature = (scenario, calibration, mission=None, progress=None))]
pub(crate) fn observe(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    mission: Option<String>,
    progress: Option<PyObject>,
) -> PyResult<PyObject> {
    let s = scenario.inner.clone();
    let run = run_with_progress(py, progress, |cb| {
        let system = s.system()?;
        slewcal::study::run_calibration_judged_with_progress(
            &s,
            &system,
            &calibration,
            mission.as_deref(),
            &|| cb.tick(),
        )
    })?;
    to_py(py, &run.observability)
}

/// Simulate a calibration on the nonlinear system (`slewcal simulate`): a dict with `imu`
/// (rows: the columns `imu_columns`, in `imu_format`), `fixes` (rows time_s, x_m, y_m, z_m),
/// `static_intervals` (rows start_s, end_s; a rate table's zero-velocity updates), `truth`
/// (truth.json's content), and a designed slew's `slew` (rows time_s, ω in rad/s) and
/// `reorientations` (rows time_s, rotation vector in rad), as numpy arrays. `errors` gives
/// the injected instrument errors by state name (the others zero), instead of the prior's
/// draw; the noise is the seed's either way. `progress(n)` is called after every 100 IMU
/// samples of the simulated record and after its last sample (the covariance run, or a
/// designed slew's design, that prepares the calibration is not counted); an exception it
/// raises, or the KeyboardInterrupt of Ctrl-C, stops the simulation at its next block and is
/// raised.
#[pyfunction]
#[pyo3(signature = (scenario, calibration, seed=1, mission=None, zero_errors=false, errors=None, noise=true, progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    seed: u64,
    mission: Option<String>,
    zero_errors: bool,
    errors: Option<&Bound<'_, PyDict>>,
    noise: bool,
    progress: Option<PyObject>,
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
    let sim = run_with_progress(py, progress, |cb| {
        let system = s.system().map_err(|e| e.to_string())?;
        let request = slewcal::study::pipeline::SimulateRequest {
            calibration: &calibration,
            mission: mission.as_deref(),
            seed,
            zero_errors,
            errors_toml: errors_toml.as_deref(),
            noise,
        };
        slewcal::study::pipeline::simulate_calibration_with_progress(&s, &system, &request, &|| {
            cb.tick()
        })
        .map_err(|e| match e {
            slewcal::study::pipeline::SimulateError::Errors(e) => format!("errors: {e}"),
            e => e.to_string(),
        })
    })?;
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

/// The `passes` (1 to 100) and `pass_prior` ("once" or "each") arguments of `estimate` and
/// `montecarlo`, else a ValueError naming the argument.
pub(crate) fn passes_of(
    passes: usize,
    pass_prior: &str,
) -> PyResult<(usize, slewcal::sim::estimate::PassPrior)> {
    use slewcal::sim::estimate::PassPrior;
    if !(1..=100).contains(&passes) {
        return Err(PyValueError::new_err(format!(
            "passes = {passes}; allowed: 1 ≤ passes ≤ 100"
        )));
    }
    let prior = match pass_prior {
        "once" => PassPrior::Once,
        "each" => PassPrior::Each,
        other => {
            return Err(PyValueError::new_err(format!(
                "pass_prior = {other:?}; allowed: \"once\" or \"each\""
            )))
        }
    };
    Ok((passes, prior))
}

/// What a recorded array is called in `estimate.json` (`imu_file`, `fixes_file`,
/// `static_source`).
const ARRAY_SOURCE: &str = "(array)";

/// Estimate every instrument error, with its 1σ, from recorded data (`slewcal estimate`):
/// `imu` has the columns of an IMU file in `imu_format` ("rates": time_s, ω xyz rad/s, f xyz
/// m/s²; "increments": time_s, Δθ xyz rad, Δv xyz m/s), or is the path (str or os.PathLike) of
/// an IMU log in any format `read_imu` reads, read with `imu_options` (a dict of `read_imu`'s
/// keywords; raw counts also from the scenario's sensor.counts), `fixes` the rows time_s, x_m, y_m,
/// z_m, `static_intervals` the rows start_s, end_s (a rate table; without them its detector
/// finds them). The rows are checked as the files' rows are (ValueError naming the argument,
/// row and column). Returns a dict: `estimate` (estimate.json's content, `consistent` false
/// when the data do not fit the model) and `calibration` (calibration.json's).
/// `progress(n)` is called after every measurement update (each fix and each zero-velocity
/// update) of every pass, `passes × (fixes + zero-velocity updates)` calls (the covariance
/// run, or a designed slew's design, that prepares the calibration is not counted); an
/// exception it raises, or the KeyboardInterrupt of Ctrl-C, stops the estimate at its next
/// update and is raised.
#[pyfunction]
#[pyo3(signature = (scenario, imu, fixes=None, static_intervals=None, calibration=None, mission=None, imu_format="rates", passes=1, time_offset_s=0.0, max_gap_s=0.0, progress=None, pass_prior="once", imu_options=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn estimate(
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
    progress: Option<PyObject>,
    pass_prior: &str,
    imu_options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyObject> {
    use slewcal::sim::recorded::{ImuFormat, ImuReadOptions, RecordedData};
    // A path (str or os.PathLike): an IMU log; anything else: rows.
    let imu_path: Option<std::path::PathBuf> =
        if imu.is_instance_of::<pyo3::types::PyString>() || imu.hasattr("__fspath__")? {
            Some(imu.extract()?)
        } else {
            if imu_options.is_some() {
                return Err(PyValueError::new_err(
                    "imu_options: they apply to a path of an IMU log, not to rows",
                ));
            }
            None
        };
    let file_options = match &imu_path {
        Some(_) => Some(crate::imu_file::FileArgs::from_dict(imu_options)?.options(
            py,
            max_gap_s,
            &scenario.inner.sensor,
        )?),
        None => None,
    };
    let format = match imu_format {
        "rates" => ImuFormat::Rates,
        "increments" => ImuFormat::Increments,
        other => {
            return Err(PyValueError::new_err(format!(
                "imu_format = {other:?}; allowed: \"rates\" or \"increments\""
            )))
        }
    };
    let (passes, pass_prior) = passes_of(passes, pass_prior)?;
    if !time_offset_s.is_finite() {
        return Err(PyValueError::new_err(format!(
            "time_offset_s = {time_offset_s}; allowed: a finite time (s)"
        )));
    }
    let options = ImuReadOptions::bridging(max_gap_s).map_err(value_error)?;
    let imu_rows = match imu_path {
        Some(_) => Vec::new(),
        None => rows_of::<7>("imu", imu)?,
    };
    let fix_rows = fixes.map(|f| rows_of::<4>("fixes", f)).transpose()?;
    let static_rows = static_intervals
        .map(|s| rows_of::<2>("static_intervals", s))
        .transpose()?;
    let s = scenario.inner.clone();
    let (report, calibration_file) = run_with_progress_raising(py, progress, |cb| {
        use slewcal::study::pipeline::{
            add_zero_velocity_updates, estimate_calibration_with_progress, ZuptSource,
        };
        let (imu, read) = match (&imu_path, &file_options) {
            (Some(path), Some(o)) => slewcal::sim::imu_file::read_imu_file(path, o)
                .map_err(crate::imu_file::file_error)?,
            _ => slewcal::sim::recorded::read_imu_rows(format, &imu_rows, &options)
                .map_err(|e| rows_error("imu", imu_rows.len(), e))?,
        };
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
            imu_file: imu_path
                .as_ref()
                .map_or(ARRAY_SOURCE.into(), |p| p.display().to_string()),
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
            pass_prior,
            max_gap_s,
            read,
            time_offset_s,
            gravity: s.site_gravity(),
        };
        let outcome = estimate_calibration_with_progress(
            &s,
            &system,
            &data,
            calibration.as_deref(),
            mission.as_deref(),
            &source,
            &|| cb.tick(),
        )
        .map_err(value_error)?;
        let calibration_file = slewcal::sim::calibration_file::CalibrationFile::new(
            &system.model,
            &outcome.estimate.theta,
            &outcome.estimate.p_final,
            &outcome.calibration,
            s.model.platform_frame,
            Some(outcome.report.gravity),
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
#[pyo3(signature = (scenario, calibration, runs=50, seed=1, mission=None, passes=1, progress=None, pass_prior="once"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn montecarlo(
    py: Python<'_>,
    scenario: &Scenario,
    calibration: String,
    runs: usize,
    seed: u64,
    mission: Option<String>,
    passes: usize,
    progress: Option<PyObject>,
    pass_prior: &str,
) -> PyResult<PyObject> {
    let (passes, pass_prior) = passes_of(passes, pass_prior)?;
    let s = scenario.inner.clone();
    let config = slewcal::sim::montecarlo::MonteCarloConfig {
        runs,
        seed,
        missions: !s.study.missions.is_empty(),
        passes,
        pass_prior,
        ..slewcal::sim::montecarlo::MonteCarloConfig::default()
    };
    let report = run_with_progress(py, progress, |cb| {
        slewcal::study::montecarlo::run_montecarlo(
            &s,
            &calibration,
            mission.as_deref(),
            &config,
            &|| cb.tick(),
        )
    })?;
    to_py(py, &report)
}
