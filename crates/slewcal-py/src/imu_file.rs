//! IMU logs from Python: `read_imu` (any format the library reads: slewcal's CSV, EuRoC /
//! TUM-VI / Kalibr CSV, ROS 2 bags in MCAP, ROS 1 bags, imu_tk's pair), and the options it
//! shares with `estimate` when `estimate` is given a path.

use crate::convert::{array2, value_error};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slewcal::sim::imu_file::{read_imu_file, ImuFileError, ImuFileOptions, StampSource};
use slewcal::sim::recorded::{CountsScale, ImuReadOptions, ImuReadReport, ImuRecord, TimeZero};
use std::path::PathBuf;

/// How a file is read, as `read_imu`'s keywords give it (`estimate`'s `imu_options`).
#[derive(Default)]
pub(crate) struct FileArgs {
    pub format: Option<String>,
    pub topic: Option<String>,
    pub stamp: Option<String>,
    pub time_zero: Option<String>,
    pub counts: Option<Py<PyDict>>,
    pub imu_gyro: Option<PathBuf>,
}

impl FileArgs {
    /// From a dict of `read_imu`'s keywords (a key not among them is a ValueError).
    pub fn from_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut a = FileArgs::default();
        let Some(d) = d else { return Ok(a) };
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            match key.as_str() {
                "format" => a.format = v.extract()?,
                "topic" => a.topic = v.extract()?,
                "stamp" => a.stamp = v.extract()?,
                "time_zero" => a.time_zero = v.extract()?,
                "counts" => a.counts = v.extract()?,
                "imu_gyro" => a.imu_gyro = v.extract()?,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "imu_options[{other:?}]: allowed keys: format, topic, stamp, time_zero, counts, imu_gyro"
                    )))
                }
            }
        }
        Ok(a)
    }

    /// The library's options; raw counts from `counts` (a dict of the scenario's
    /// `sensor.*_scale`/`*_offset` keys, the others from `sensor`) or from `sensor.counts`.
    pub fn options(
        &self,
        py: Python<'_>,
        max_gap_s: f64,
        sensor: &slewcal::scenario::SensorSection,
    ) -> PyResult<ImuFileOptions> {
        let stamp = match self.stamp.as_deref().unwrap_or("header") {
            "header" => StampSource::Header,
            "log" => StampSource::Log,
            other => {
                return Err(PyValueError::new_err(format!(
                    "stamp = {other:?}; allowed: \"header\" or \"log\""
                )))
            }
        };
        let time_zero = match self.time_zero.as_deref().unwrap_or("stamp") {
            "stamp" => TimeZero::Stamp,
            "first" => TimeZero::FirstSample,
            other => {
                return Err(PyValueError::new_err(format!(
                    "time_zero = {other:?}; allowed: \"stamp\" or \"first\""
                )))
            }
        };
        let counts = match &self.counts {
            Some(d) => {
                let mut s = sensor.clone();
                for (k, v) in d.bind(py).iter() {
                    let key: String = k.extract()?;
                    let x: f64 = v.extract().map_err(|_| {
                        PyValueError::new_err(format!("counts[{key:?}]: a number is needed"))
                    })?;
                    match key.as_str() {
                        "gyro_scale_rad_s" => s.gyro_scale_rad_s = x,
                        "gyro_offset_counts" => s.gyro_offset_counts = x,
                        "accel_scale_m_s2" => s.accel_scale_m_s2 = x,
                        "accel_offset_counts" => s.accel_offset_counts = x,
                        other => return Err(PyValueError::new_err(format!(
                            "counts[{other:?}]: allowed keys: gyro_scale_rad_s, gyro_offset_counts, accel_scale_m_s2, accel_offset_counts"
                        ))),
                    }
                }
                Some(counts_scale(&s)?)
            }
            None if sensor.counts => Some(counts_scale(sensor)?),
            None => None,
        };
        Ok(ImuFileOptions {
            format: self.format.clone(),
            topic: self.topic.clone(),
            stamp,
            time_zero,
            counts,
            gyro_file: self.imu_gyro.clone(),
            read: ImuReadOptions::bridging(max_gap_s).map_err(value_error)?,
        })
    }
}

fn counts_scale(s: &slewcal::scenario::SensorSection) -> PyResult<CountsScale> {
    s.counts_scale()
        .map_err(|e| PyValueError::new_err(format!("counts: {e}")))
}

/// A file's error as a ValueError (OSError when it cannot be read), with its place.
pub(crate) fn file_error(e: ImuFileError) -> PyErr {
    let mut text = e.to_string();
    if let ImuFileError::Data { source, .. } = &e {
        text.push_str(&format!(": {source}"));
    }
    match e {
        ImuFileError::Read { source, .. } => {
            pyo3::exceptions::PyOSError::new_err(format!("{text}: {source}"))
        }
        _ => PyValueError::new_err(text),
    }
}

/// Read `path` with `options` (the GIL released).
pub(crate) fn read(
    py: Python<'_>,
    path: &std::path::Path,
    options: &ImuFileOptions,
) -> PyResult<(ImuRecord, ImuReadReport)> {
    py.allow_threads(|| read_imu_file(path, options))
        .map_err(file_error)
}

/// The samples of `imu` as rows `(time_s, gyro xyz, accel xyz)`.
pub(crate) fn imu_rows(imu: &ImuRecord) -> Vec<Vec<f64>> {
    imu.times_s
        .iter()
        .zip(&imu.gyro)
        .zip(&imu.accel)
        .map(|((t, g), a)| vec![*t, g.x, g.y, g.z, a.x, a.y, a.z])
        .collect()
}

/// Read an IMU log (`slewcal estimate --imu`'s reader): `format` one of "slewcal_csv",
/// "euroc", "mcap_ros2", "rosbag1", "imu_tk" (detected by content when None); a bag's
/// `topic` (its only IMU topic when None) and `stamp` ("header" or "log"); `time_zero`
/// ("stamp": the file's stamps, Unix seconds in a bag; "first": t = 0 at the first sample);
/// `counts` a dict of the scale and offset of raw counts (keys gyro_scale_rad_s,
/// gyro_offset_counts, accel_scale_m_s2, accel_offset_counts; imu_tk's files need it);
/// `imu_gyro` imu_tk's gyro file (`path` is then its accelerometer file). Returns a dict:
/// `imu` (rows time_s, gyro xyz, accel xyz, numpy), `imu_columns`, `imu_format` ("rates" or
/// "increments"), `read` (median_interval_s, gaps_bridged, longest_gap_s, duplicates_dropped,
/// file_format). A file that cannot be used is a ValueError naming it and the line or message.
#[pyfunction]
#[pyo3(signature = (path, format=None, topic=None, stamp="header", time_zero="stamp", counts=None, imu_gyro=None, max_gap_s=0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn read_imu(
    py: Python<'_>,
    path: PathBuf,
    format: Option<String>,
    topic: Option<String>,
    stamp: &str,
    time_zero: &str,
    counts: Option<Py<PyDict>>,
    imu_gyro: Option<PathBuf>,
    max_gap_s: f64,
) -> PyResult<PyObject> {
    let args = FileArgs {
        format,
        topic,
        stamp: Some(stamp.into()),
        time_zero: Some(time_zero.into()),
        counts,
        imu_gyro,
    };
    let options = args.options(py, max_gap_s, &slewcal::scenario::SensorSection::default())?;
    let (imu, report) = read(py, &path, &options)?;
    let d = PyDict::new(py);
    d.set_item("imu", array2(py, imu_rows(&imu), 7)?)?;
    d.set_item(
        "imu_columns",
        imu.format.header().split(',').collect::<Vec<_>>(),
    )?;
    d.set_item("imu_format", imu.format.as_str())?;
    d.set_item("read", crate::convert::to_py(py, &report)?)?;
    Ok(d.into_any().unbind())
}
