//! `slewcal compensate`: a calibration.json applied to recorded IMU data.

use crate::error::CliError;
use crate::input::{load_data, ImuGapArgs};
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
    gaps: &ImuGapArgs,
    quiet: bool,
) -> Result<(), CliError> {
    let options = gaps.options()?;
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
    let record = load_data(imu, None, &options)?.0.imu;
    let corrected = compensate_record(&comp, &record);
    write_file(out, format_imu_csv(&corrected))?;
    if quiet {
        return Ok(());
    }
    print(&format!(
        "slewcal compensate — {} ({} samples, {}) with {} (calibration `{}`{})\nwrote {}\n",
        imu.display(),
        record.times_s.len(),
        record.format.as_str(),
        calibration.display(),
        file.calibration,
        match file.nonlinear_terms.len() {
            0 => String::new(),
            n => format!(", {n} nonlinear term{}", if n == 1 { "" } else { "s" }),
        },
        out.display()
    ))
}
