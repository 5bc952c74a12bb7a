//! `allan`: the noise of a record at rest from Python (`slewcal allan`): the library's
//! overlapping Allan deviation and noise terms (`slewcal::noise`), numpy arrays in and out.

use crate::convert::{array2, rows_error, rows_of, to_py};
use crate::progress::run_with_progress_raising;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Rows per progress unit while the rows are taken (as the CLI's reading).
const ROW_UNIT: usize = slewcal::noise::record::READ_UNIT_SAMPLES;

/// The overlapping Allan deviation of a record at rest (`slewcal allan`): `imu` has the
/// columns of an IMU file in `imu_format` ("rates": time_s, ω xyz rad/s, f xyz m/s²;
/// "increments": time_s, Δθ xyz rad, Δv xyz m/s), checked as `slewcal allan` checks a file
/// (a gap, a value that is not a number, a saturated channel or fewer than 100 rows:
/// ValueError naming the row and the column, or the length). Returns allan.json's content as
/// a dict, with `tau_s` (n_τ,) and `adev`, `lower`, `upper` (n_τ, 6; the channels gyro xyz,
/// accel xyz) as numpy arrays. `progress(n)` is called after every 65 536 rows taken and
/// every 16 384 phase points of each channel summed; an exception it raises, or the
/// KeyboardInterrupt of Ctrl-C, stops the analysis and is raised.
///
/// `imu` may instead be the path (str or os.PathLike) of an IMU log in any format `read_imu`
/// reads, read with `imu_options` (a dict of `read_imu`'s keywords but max_gap_s, which the
/// analysis refuses): slewcal's CSV streams, the others are read whole first.
#[pyfunction]
#[pyo3(signature = (imu, imu_format="rates", progress=None, imu_options=None))]
pub(crate) fn allan(
    py: Python<'_>,
    imu: &Bound<'_, PyAny>,
    imu_format: &str,
    progress: Option<PyObject>,
    imu_options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyObject> {
    use slewcal::sim::recorded::ImuFormat;
    if imu.is_instance_of::<pyo3::types::PyString>() || imu.hasattr("__fspath__")? {
        let path: std::path::PathBuf = imu.extract()?;
        let options = crate::imu_file::FileArgs::from_dict(imu_options)?.options(
            py,
            0.0,
            &slewcal::scenario::SensorSection::default(),
        )?;
        let report = run_with_progress_raising(py, progress, |cb| {
            let record = slewcal::noise::read_rest_file(&path, &options, &|| cb.tick())
                .map_err(crate::imu_file::file_error)?;
            let analysis = slewcal::noise::allan_analysis(&record, &|| cb.tick())
                .map_err(crate::convert::value_error)?;
            Ok(slewcal::noise::AllanReport::new(
                &path.display().to_string(),
                &record,
                analysis,
            ))
        })?;
        return report_to_py(py, &report);
    }
    if imu_options.is_some() {
        return Err(PyValueError::new_err(
            "imu_options: they apply to a path of an IMU log, not to rows",
        ));
    }
    let format = match imu_format {
        "rates" => ImuFormat::Rates,
        "increments" => ImuFormat::Increments,
        other => {
            return Err(PyValueError::new_err(format!(
                "imu_format = {other:?}; allowed: \"rates\" or \"increments\""
            )))
        }
    };
    let rows = rows_of::<7>("imu", imu)?;
    let n_rows = rows.len();
    let report = run_with_progress_raising(py, progress, |cb| {
        let mut b = slewcal::noise::RestRecordBuilder::new(format);
        let mut t_prev = f64::NEG_INFINITY;
        for (k, r) in rows.iter().enumerate() {
            let line = k + 2;
            if r[0] <= t_prev || r[0].is_nan() {
                return Err(PyValueError::new_err(format!(
                    "imu row {k}, column `time_s`: {} is not after the previous row's {}",
                    r[0], t_prev
                )));
            }
            t_prev = r[0];
            b.push(line, r[0], &[r[1], r[2], r[3], r[4], r[5], r[6]])
                .map_err(|e| rows_error("imu", n_rows, e))?;
            if (k + 1) % ROW_UNIT == 0 && cb.tick().is_break() {
                return Err(PyValueError::new_err(slewcal::progress::CANCELLED));
            }
        }
        drop(rows);
        let record = b.finish().map_err(|e| rows_error("imu", n_rows, e))?;
        let analysis = slewcal::noise::allan_analysis(&record, &|| cb.tick())
            .map_err(crate::convert::value_error)?;
        Ok(slewcal::noise::AllanReport::new(
            "(array)", &record, analysis,
        ))
    })?;
    report_to_py(py, &report)
}

/// allan.json's content as a dict, with the curves as numpy arrays.
fn report_to_py(py: Python<'_>, report: &slewcal::noise::AllanReport) -> PyResult<PyObject> {
    let out = to_py(py, report)?;
    let dict = out.downcast_bound::<PyDict>(py)?;
    dict.set_item("tau_s", PyArray1::from_slice(py, &report.tau_s))?;
    let table = |f: &dyn Fn(&slewcal::noise::report::ChannelAllan) -> &Vec<f64>| {
        (0..report.tau_s.len())
            .map(|k| report.channels.iter().map(|c| f(c)[k]).collect())
            .collect::<Vec<Vec<f64>>>()
    };
    dict.set_item("adev", array2(py, table(&|c| &c.adev), 6)?)?;
    dict.set_item("lower", array2(py, table(&|c| &c.lower), 6)?)?;
    dict.set_item("upper", array2(py, table(&|c| &c.upper), 6)?)?;
    Ok(out)
}
