//! `slewcal compensate`: a calibration.json applied to recorded IMU data.

use crate::error::{bad_arg, CliError};
use crate::output::{print, write_file};
use slewcal::sim::calibration_file::{
    compensate_record, parse_calibration_json, CalibrationFileError,
};
use slewcal::sim::recorded::{format_imu_csv, read_imu_csv, ImuReadOptions};
use std::path::Path;

pub fn run(
    calibration: &Path,
    imu: &Path,
    out: &Path,
    max_gap_s: f64,
    quiet: bool,
) -> Result<(), CliError> {
    let options = ImuReadOptions::bridging(max_gap_s).map_err(|e| {
        bad_arg(
            "--max-gap-s",
            &e.value,
            &format!(
                "0 ≤ seconds ≤ {} (0: no gap is bridged)",
                ImuReadOptions::MAX_GAP_LIMIT_S
            ),
        )
    })?;
    let read_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CliError::ReadData { path, source }
    };
    let text = std::fs::read_to_string(calibration).map_err(read_err(calibration))?;
    let file = parse_calibration_json(&text)
        .and_then(|f| f.compensator().map(|c| (f, c)))
        .map_err(|e| match e {
            CalibrationFileError::Parse(source) => CliError::DataFile {
                path: calibration.to_path_buf(),
                source,
            },
            e => CliError::ReadData {
                path: calibration.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
            },
        });
    let (file, comp) = file?;
    let reader = std::fs::File::open(imu)
        .map(std::io::BufReader::new)
        .map_err(read_err(imu))?;
    let (record, _) = read_imu_csv(reader, &options).map_err(|source| CliError::DataFile {
        path: imu.to_path_buf(),
        source,
    })?;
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
