//! `slewcal compensate`: a calibration.json applied to recorded IMU data.

use crate::error::CliError;
use crate::input::ImuFileArgs;
use crate::output::{print, write_file};
use slewcal::sim::calibration_file::{
    compensate_record, read_calibration_json, CalibrationFileError,
};
use slewcal::sim::recorded::format_imu_csv;
use std::path::Path;

pub fn run(
    calibration: &Path,
    imu: &Path,
    out: &Path,
    imu_args: &ImuFileArgs,
    quiet: bool,
) -> Result<(), CliError> {
    // No scenario: raw counts only by --counts.
    let sensor = slewcal::scenario::SensorSection::default();
    imu_args.options(&sensor)?;
    let text = std::fs::read_to_string(calibration).map_err(|source| CliError::ReadData {
        path: calibration.to_path_buf(),
        source,
    })?;
    let file = read_calibration_json(&text).map_err(|e| match e {
        CalibrationFileError::At(source) => CliError::DataFile {
            path: calibration.to_path_buf(),
            source,
        },
        e => CliError::ReadData {
            path: calibration.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
        },
    });
    let (file, comp) = file?;
    let (record, read) = imu_args.read(imu, &sensor)?;
    let corrected = compensate_record(&comp, &record);
    write_file(out, format_imu_csv(&corrected))?;
    if quiet {
        return Ok(());
    }
    print(&format!(
        "slewcal compensate — {} ({}, {} samples, {}{}) with {} (calibration `{}`{})\nwrote {}\n",
        imu.display(),
        read.file_format,
        record.times_s.len(),
        record.format.as_str(),
        match read.duplicates_dropped {
            0 => String::new(),
            n => format!(", {n} exact duplicates dropped"),
        },
        calibration.display(),
        file.calibration,
        match file.nonlinear_terms.len() {
            0 => String::new(),
            n => format!(", {n} nonlinear term{}", if n == 1 { "" } else { "s" }),
        },
        out.display()
    ))
}
