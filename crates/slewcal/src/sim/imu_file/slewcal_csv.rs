//! slewcal's own IMU CSV, rates or increments by the header
//! ([`crate::sim::recorded::read_imu_csv_with`]), as one of the [`super::FORMATS`].

use super::{first_line, ImuFileError, ImuFileOptions, ImuFileReader};
use crate::sim::recorded::{read_imu_csv_with, ImuReadReport, ImuRecord, SLEWCAL_CSV};
use std::path::Path;

/// `time_s,gyro_x_rad_s,…` (rates) or `time_s,dtheta_x_rad,…` (increments).
pub struct SlewcalCsv;

impl ImuFileReader for SlewcalCsv {
    fn name(&self) -> &'static str {
        SLEWCAL_CSV
    }
    fn description(&self) -> &'static str {
        "slewcal IMU CSV (header `time_s,gyro_x_rad_s,…` or `time_s,dtheta_x_rad,…`)"
    }
    fn detect(&self, head: &[u8]) -> bool {
        first_line(head).is_some_and(|l| l.trim_start().starts_with("time_s"))
    }
    fn read(
        &self,
        path: &Path,
        options: &ImuFileOptions,
    ) -> Result<(ImuRecord, ImuReadReport), ImuFileError> {
        let file = std::fs::File::open(path).map_err(|source| ImuFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        read_imu_csv_with(
            std::io::BufReader::new(file),
            &options.read,
            options.time_zero,
            options.counts,
        )
        .map_err(|source| ImuFileError::Data {
            path: path.to_path_buf(),
            source,
        })
    }
}
