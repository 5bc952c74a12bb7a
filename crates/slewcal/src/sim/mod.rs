//! Simulation and recorded data: nonlinear strapdown navigation (the truth of the linear
//! model), the truth simulator, the recorded-data files and the files of a data set
//! (`truth.json`, `estimate.json`), static intervals and zero-velocity updates, the estimator,
//! its consistency tests and the Monte Carlo.

pub mod calibration_file;
pub mod consistency;
mod csv;
pub mod estimate;
pub mod exports;
pub mod files;
pub mod impact;
pub mod imu_file;
pub mod instrument_noise;
pub mod montecarlo;
pub mod recorded;
pub mod samples;
pub mod sensor;
pub mod static_intervals;
pub mod truth;
