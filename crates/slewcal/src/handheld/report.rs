//! The batch fit as the files `slewcal estimate --method batch` writes: `estimate.json`
//! ([`BatchReport`]: the detector's settings and trials, every static interval it kept, the
//! states with their 1σ, imu_tk's residuals, each stage's end), and the estimate in the
//! model's full state layout for `calibration.json` ([`full_layout`]).

use super::batch::{BatchFit, StageReport, ThresholdTrial, INITIAL_HEADING};
use super::detect::{DetectorOptions, Static};
use super::suggest::Suggestion;
use crate::model::earth::SiteGravity;
use crate::model::instrument::ErrorModel;
use crate::sim::recorded::ImuFormat;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The largest χ²/dof of a stage that still counts as explained by the record's own noise.
pub const MAX_CHI2_PER_DOF: f64 = 2.0;

/// The detector's settings (`[handheld]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DetectorReport {
    pub window_s: f64,
    pub initial_rest_s: f64,
    pub threshold_multiple_min: u32,
    pub threshold_multiple_max: u32,
    pub min_static_s: f64,
}

impl From<&DetectorOptions> for DetectorReport {
    fn from(o: &DetectorOptions) -> Self {
        Self {
            window_s: o.window_s,
            initial_rest_s: o.initial_rest_s,
            threshold_multiple_min: o.multiple_min,
            threshold_multiple_max: o.multiple_max,
            min_static_s: o.min_static_s,
        }
    }
}

/// One state of the batch fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BatchState {
    pub name: String,
    pub unit: String,
    pub estimate: f64,
    pub sigma: f64,
    /// The scenario's prior 1σ (the fit uses no prior: for comparison).
    pub prior_sigma: f64,
}

/// `estimate.json` of `slewcal estimate --method batch`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BatchReport {
    pub slewcal_version: String,
    /// `batch`: imu_tk's two costs by Levenberg–Marquardt ([`super::batch`]).
    pub method: String,
    pub imu_file: String,
    /// The IMU file's format (`slewcal_csv`, `euroc`, `mcap_ros2`, `rosbag1`, `imu_tk`).
    pub imu_file_format: String,
    pub imu_format: ImuFormat,
    pub samples: usize,
    /// The gravity whose magnitude the accelerometer cost uses.
    pub gravity: SiteGravity,
    pub detector: DetectorReport,
    /// The threshold multiple kept, and every one tried.
    pub threshold_multiple: u32,
    pub trials: Vec<ThresholdTrial>,
    /// Every static interval the kept threshold found (sample indices and times, s).
    pub statics: Vec<Static>,
    pub states: Vec<BatchState>,
    /// The nuisance heading of the first static (rad), and its 1σ.
    pub initial_heading_rad: f64,
    pub initial_heading_sigma_rad: f64,
    /// imu_tk's residuals: RMS of `|a| − |g|` over the statics' samples (m/s²), and of the
    /// angle between the predicted and the measured gravity direction after each motion (rad).
    pub accel_rms_m_s2: f64,
    pub gyro_rms_rad: f64,
    pub accel: StageReport,
    pub gyro: StageReport,
    /// The worst-observed states and the orientation to add ([`super::suggest`]); `None` when
    /// the fit's covariance cannot be inverted.
    pub suggestion: Option<Suggestion>,
    /// Both stages converged.
    pub converged: bool,
    /// Converged, and each stage's χ²/dof at most [`MAX_CHI2_PER_DOF`].
    pub consistent: bool,
}

impl BatchReport {
    /// The report of `fit`, with the units and prior 1σ of the states from `model`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        fit: &BatchFit,
        model: &ErrorModel,
        detector: &DetectorOptions,
        imu_file: &str,
        imu_file_format: &str,
        imu_format: ImuFormat,
        samples: usize,
        gravity: SiteGravity,
        suggestion: Option<Suggestion>,
    ) -> Self {
        let layout = model.layout();
        let names = layout.state_names();
        let prior = model.prior_sigma();
        let sigma = fit.sigma();
        let k_heading = fit.names.iter().position(|n| *n == INITIAL_HEADING);
        let states = fit
            .names
            .iter()
            .enumerate()
            .filter(|(_, n)| **n != INITIAL_HEADING)
            .map(|(k, n)| {
                let i = names.iter().position(|m| m == n);
                BatchState {
                    name: n.to_string(),
                    unit: i
                        .and_then(|i| layout.state(i))
                        .map(|(_, u)| u.to_string())
                        .unwrap_or_default(),
                    estimate: fit.value[k],
                    sigma: sigma[k],
                    prior_sigma: i.map_or(f64::NAN, |i| prior[i]),
                }
            })
            .collect();
        let converged = fit.converged();
        BatchReport {
            slewcal_version: env!("CARGO_PKG_VERSION").into(),
            method: "batch".into(),
            imu_file: imu_file.into(),
            imu_file_format: imu_file_format.into(),
            imu_format,
            samples,
            gravity,
            detector: detector.into(),
            threshold_multiple: fit.threshold_multiple,
            trials: fit.trials.clone(),
            statics: fit.statics.clone(),
            states,
            initial_heading_rad: k_heading.map_or(0.0, |k| fit.value[k]),
            initial_heading_sigma_rad: k_heading.map_or(0.0, |k| sigma[k]),
            accel_rms_m_s2: fit.accel_rms_m_s2,
            gyro_rms_rad: fit.gyro_rms_rad,
            accel: fit.accel.clone(),
            gyro: fit.gyro.clone(),
            suggestion,
            converged,
            consistent: converged
                && fit.accel.chi2_per_dof <= MAX_CHI2_PER_DOF
                && fit.gyro.chi2_per_dof <= MAX_CHI2_PER_DOF,
        }
    }
}

/// A state the batch fit estimates that the model lacks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the model has no state `{0}`; the batch fit estimates the blocks gyro_bias, accel_bias, gyro_scale_matrix and accel_scale_matrix (model.terms)")]
pub struct MissingState(pub String);

/// The fit in `model`'s full state layout, for [`crate::sim::calibration_file::CalibrationFile`]:
/// the fitted states' values and covariance where the fit has them; a state of the model the
/// fit does not estimate keeps 0 and its prior variance (the record has told nothing of it);
/// the navigation states 0.
pub fn full_layout(
    model: &ErrorModel,
    fit: &BatchFit,
) -> Result<(DVector<f64>, DMatrix<f64>), MissingState> {
    let names = model.layout().state_names();
    let prior = model.prior_sigma();
    let n = names.len();
    let mut theta = DVector::zeros(n);
    let mut p = DMatrix::zeros(n, n);
    let nav = crate::model::state::NAV_DIM;
    for i in nav..n {
        p[(i, i)] = prior[i] * prior[i];
    }
    let index: Vec<(usize, usize)> = fit
        .names
        .iter()
        .enumerate()
        .filter(|(_, name)| **name != INITIAL_HEADING)
        .map(|(k, name)| {
            names
                .iter()
                .position(|m| m == name)
                .map(|i| (k, i))
                .ok_or_else(|| MissingState(name.to_string()))
        })
        .collect::<Result<_, _>>()?;
    for &(k, i) in &index {
        theta[i] = fit.value[k];
        for &(l, j) in &index {
            p[(i, j)] = fit.covariance[(k, l)];
        }
    }
    Ok((theta, p))
}
