//! The files of a recorded-data set, as the truth simulator's caller writes them and the
//! estimator's caller reads them: their names ([`IMU_CSV`], [`FIXES_CSV`], [`SLEW_CSV`],
//! [`SCENARIO_TOML`], [`TRUTH_JSON`], [`ESTIMATE_JSON`]), `truth.json` ([`Truth`]: the
//! instrument errors injected, [`draw_injected_errors`]), `estimate.json` ([`EstimateReport`]:
//! the estimate, its 1σ and consistency, and the compensation of the error model
//! `ũ = u + b + (diag(s) + [m×] + ñ) u`, MODEL.md "Instrument errors"), and reading the IMU
//! and fixes CSVs of a set from their paths ([`load_recorded`], the readers of
//! [`crate::sim::recorded`]). The library renders nothing to a terminal and writes nothing:
//! the caller serializes these and writes them.

use crate::filter::System;
use crate::mission::{CovectorForm, MissStatistics};
use crate::model::earth::SiteGravity;
use crate::model::instrument::ErrorModel;
use crate::model::state::{StateLayout, NAV_DIM};
use crate::sim::consistency::{estimate_consistency, Consistency};
use crate::sim::estimate::{Estimate, PassPrior};
use crate::sim::imu_file::{read_imu_file, ImuFileError, ImuFileOptions};
use crate::sim::recorded::{read_fixes_csv, DataError, ImuFormat, ImuReadReport, RecordedData};
use crate::sim::sensor::{draw_truth, SimOptions};
use crate::sim::static_intervals::{read_static_csv, StaticInterval};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The IMU samples ([`crate::sim::recorded::format_imu_csv`]).
pub const IMU_CSV: &str = "imu.csv";
/// The position fixes ([`crate::sim::recorded::format_fixes_csv`]).
pub const FIXES_CSV: &str = "fixes.csv";
/// The static intervals of a rate table's record
/// ([`crate::sim::static_intervals::format_static_csv`]).
pub const STATIC_CSV: &str = "static.csv";
/// A designed slew's rate history, the `replay.file` of [`SCENARIO_TOML`].
pub const SLEW_CSV: &str = "slew.csv";
/// An optimized slew's ideal reorientations, the `replay.reorient_file` of [`SCENARIO_TOML`].
pub const REORIENT_CSV: &str = "reorient.csv";
/// The scenario that estimates from the set.
pub const SCENARIO_TOML: &str = "scenario.toml";
/// What was injected ([`Truth`]); written last, it marks a complete set.
pub const TRUTH_JSON: &str = "truth.json";
/// The estimate from a set ([`EstimateReport`]).
pub const ESTIMATE_JSON: &str = "estimate.json";

/// The true state a record injects: instrument errors drawn from the prior of `model`
/// ([`draw_truth`], which draws every state, so the random stream is that of a full draw),
/// a zero navigation part (the record does not depend on the estimator's initial error), and
/// everything zero with `zero_errors`.
pub fn draw_injected_errors(
    model: &ErrorModel,
    rng: &mut impl rand::Rng,
    zero_errors: bool,
) -> DVector<f64> {
    let mut theta = draw_truth(model, rng);
    theta.rows_mut(0, NAV_DIM).fill(0.0);
    if zero_errors {
        theta.fill(0.0);
    }
    theta
}

/// An injected-errors file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InjectedErrorsError {
    #[error("not a TOML table of state = value: {0}")]
    Parse(String),
    #[error("`{key}` is not an instrument state of the model; allowed: {allowed}")]
    UnknownState { key: String, allowed: String },
    #[error("`{key}` = {value}: allowed: a finite number (the state's SI unit)")]
    NotFinite { key: String, value: String },
}

/// Instrument errors given by name: a TOML table `state = value` (SI units, e.g.
/// `gyro_bias_x = 4.8e-7`); the states it does not name are zero.
pub fn injected_errors_from_toml(
    model: &ErrorModel,
    text: &str,
) -> Result<DVector<f64>, InjectedErrorsError> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| InjectedErrorsError::Parse(e.message().to_string()))?;
    let layout = model.layout();
    let mut theta = DVector::zeros(layout.dim());
    for (key, value) in &table {
        let i = layout
            .index_of(key)
            .filter(|i| *i >= NAV_DIM)
            .ok_or_else(|| InjectedErrorsError::UnknownState {
                key: key.clone(),
                allowed: layout.state_names()[NAV_DIM..].join(", "),
            })?;
        let v = match value {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(n) => *n as f64,
            other => {
                return Err(InjectedErrorsError::NotFinite {
                    key: key.clone(),
                    value: other.to_string(),
                })
            }
        };
        if !v.is_finite() {
            return Err(InjectedErrorsError::NotFinite {
                key: key.clone(),
                value: v.to_string(),
            });
        }
        theta[i] = v;
    }
    Ok(theta)
}

/// `truth.json`: what was injected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    pub slewcal_version: String,
    pub calibration: String,
    pub mission: Option<String>,
    pub seed: u64,
    pub noise: bool,
    pub sensor_rate_hz: f64,
    pub sensor_format: ImuFormat,
    /// The true instrument errors, per state.
    pub instrument_errors: Vec<StateValue>,
}

/// One state's value, with its name and unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateValue {
    pub name: String,
    pub unit: String,
    pub value: f64,
}

impl Truth {
    /// The truth of a record of calibration `calibration` (designed for `mission`), simulated
    /// with `options` from `seed`, with injected state `theta` (full layout; its instrument
    /// part is written).
    pub fn new(
        layout: &StateLayout,
        calibration: &str,
        mission: Option<String>,
        seed: u64,
        options: &SimOptions,
        theta: &DVector<f64>,
    ) -> Truth {
        Truth {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            calibration: calibration.to_string(),
            mission,
            seed,
            noise: options.noise,
            sensor_rate_hz: options.rate_hz,
            sensor_format: options.format,
            instrument_errors: layout
                .instrument_range()
                .map(|i| {
                    let (name, unit) = layout.state(i).expect("in layout");
                    StateValue {
                        name,
                        unit: unit.to_string(),
                        value: theta[i],
                    }
                })
                .collect(),
        }
    }
}

/// How the compensation reads (the `error_model` of `estimate.json`).
pub const ERROR_MODEL_TEXT: &str = "reading = u + b + (diag(s) + [m×] + ñ) u, ñ = [[0,n3,n2],[n3,0,n1],[n2,n1,0]]; with the rate-table terms also + δK_g ω + G f (gyro), + δK_a f + K2 f² + row_a([ω̇×] + [ω×]²) r_a + τ ω × f (accelerometer); compensate by solving for u";

/// `estimate.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct EstimateReport {
    pub slewcal_version: String,
    pub imu_file: String,
    /// The fixes file, or "" when there is none.
    pub fixes_file: String,
    /// Where the zero-velocity updates came from: the static-intervals file, `detector`, or
    /// "" when there are none.
    #[serde(default)]
    pub static_source: String,
    pub imu_format: ImuFormat,
    /// The IMU file's format ([`crate::sim::imu_file::FORMATS`]: `slewcal_csv`, `euroc`,
    /// `mcap_ros2`, `rosbag1`, `imu_tk`).
    #[serde(default = "slewcal_csv")]
    pub imu_file_format: String,
    /// Exact duplicates among the IMU samples (the same stamp and readings as the sample
    /// before), dropped.
    #[serde(default)]
    pub duplicates_dropped: usize,
    pub calibration: String,
    /// The gravity the estimate navigated in (`earth.gravity`, the site's survey), beside
    /// WGS-84 normal gravity at the site: a model off the site's gravity is absorbed by the
    /// accelerometer scale factors (its magnitude) and the gyro biases (its tilt).
    pub gravity: SiteGravity,
    /// Every reference used: position fixes and zero-velocity updates.
    pub fixes: usize,
    /// Of them, zero-velocity updates.
    #[serde(default)]
    pub zupts: usize,
    /// Passes over the record ([`crate::sim::estimate::estimate_passes`]).
    #[serde(default = "one")]
    pub passes: usize,
    /// What the passes after the first did with the prior's mean: `once` (counted once, the
    /// Bayesian estimate) or `each` (each pass restarts from the prior about the last
    /// estimate, PSINS's).
    #[serde(default)]
    pub pass_prior: PassPrior,
    pub steps: usize,
    /// The largest gap in the IMU samples that was accepted (s; 0: none).
    pub max_gap_s: f64,
    /// Gaps (intervals longer than 1.5 median intervals) integrated across.
    pub gaps_bridged: usize,
    /// RMS of the residuals of the most numerous reference over the second half of them
    /// (`residual_kind`; m for position fixes, m/s for zero-velocity updates).
    pub residual_rms_m: f64,
    #[serde(default)]
    pub residual_kind: String,
    #[serde(default)]
    pub residual_unit: String,
    /// Mean normalized innovation squared (3 expected).
    pub nis_mean: f64,
    /// The time stamp subtracted from every recorded time (s).
    pub time_offset_s: f64,
    /// Whether every consistency test passes.
    pub consistent: bool,
    /// The filter's consistency tests on these data (NIS, residual, prior).
    pub consistency: Consistency,
    /// How to compensate: the IMU reads `ũ = u + b + (diag(s) + [m×] + ñ) u` for true input
    /// `u` (gyro: ω_IP^P in rad/s; accel: f^P in m/s²), `ñ = [[0,n3,n2],[n3,0,n1],[n2,n1,0]]`;
    /// solve for u ([`ERROR_MODEL_TEXT`]).
    pub error_model: String,
    /// Per instrument state: estimate, its 1σ, the prior 1σ, and the covariance analysis's 1σ.
    pub states: Vec<StateEstimate>,
    /// Block name (`gyro_bias`, …) → the estimates of its states, in its order (`[x, y, z]`
    /// for a vector block).
    pub compensation: BTreeMap<String, Vec<f64>>,
    /// What the fitted calibration buys each mission of the scenario (thesis §6.2, for the
    /// calibration obtained): per mission and covector form, the miss its fitted instrument
    /// covariance leaves, beside the covariance analysis's and the prior's. Empty when the
    /// scenario lists no mission.
    #[serde(default)]
    pub missions: Vec<FittedMission>,
    /// On a hand-held record (issue 25): how the filter found its start and its statics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub handheld: Option<HandheldStart>,
}

/// How the hand-held filter started and passed (`estimate.json`'s `handheld`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct HandheldStart {
    /// The threshold multiple of imu_tk's detector kept (none when the statics were given).
    pub threshold_multiple: Option<u32>,
    /// Every static interval the zero-velocity updates were taken in (s); the first is the
    /// initial rest the start was levelled on.
    pub statics: Vec<StaticInterval>,
    /// The mean specific force read in the initial rest, through the nominal compensation
    /// (P, m/s²): the gravity-only alignment's up.
    pub rest_f_p_m_s2: [f64; 3],
    /// The start's heading found by the multi-position gyrocompass, about down from the
    /// levelled frame (rad; the batch fit's `initial_heading_rad` convention), and its 1σ.
    pub initial_heading_rad: f64,
    pub initial_heading_sigma_rad: f64,
    /// Per pass: the largest change of a state from the pass before (in its 1σ; null for the
    /// first), the heading the pass started from (rad) and the gyrocompass's correction (rad).
    pub passes: Vec<HandheldPass>,
    /// Whether the passes converged (module `handheld::filter`).
    pub converged: bool,
    /// The worst-observed states: the largest fraction of their prior 1σ left, worst first.
    #[serde(default)]
    pub worst_observed: Vec<WorstObserved>,
    /// The orientation to add, by the greedy measure over the candidates on the filter's own
    /// covariance (module `handheld::suggest`, [`Suggestion`]); none when no candidate's
    /// covariance run succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<Suggestion>,
}

/// A state of an estimate and how much of its prior 1σ it keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct WorstObserved {
    pub name: String,
    pub sigma: f64,
    pub prior_sigma: f64,
    /// σ / prior σ.
    pub fraction_of_prior: f64,
}

/// A state of a hand-held estimate (the batch fit's or the filter's) and how much of its prior
/// is left (module `handheld::suggest`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct WorstState {
    pub name: String,
    pub sigma: f64,
    pub prior_sigma: f64,
    /// σ / prior σ.
    pub fraction_of_prior: f64,
    /// The 1σ with the suggested orientation added.
    pub sigma_with_suggestion: f64,
}

/// A candidate orientation and its measure.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Candidate {
    /// How to put the IMU down, e.g. "+z down, turned 45° about x toward +y down".
    pub orientation: String,
    /// The unit specific force in the body (the up direction), which the candidate gives.
    pub up_in_body: [f64; 3],
    /// `Σ log(σ'/σ)` over the worst states (more negative is better).
    pub measure: f64,
}

/// The judgement of a hand-held record: its worst-observed states and the orientation to add
/// (module `handheld::suggest`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Suggestion {
    /// The worst-observed states, worst first.
    pub worst: Vec<WorstState>,
    /// The orientation to add.
    pub suggested: Candidate,
    /// Every candidate, best first.
    pub candidates: Vec<Candidate>,
}

/// One pass of the hand-held filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct HandheldPass {
    pub max_increment_sigma: Option<f64>,
    pub start_heading_rad: f64,
    pub heading_correction_rad: f64,
    pub heading_sigma_rad: f64,
}

/// The miss one mission keeps after the fitted calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FittedMission {
    pub mission: String,
    pub covector: CovectorForm,
    /// Of the estimate's instrument covariance (its final P).
    pub fitted: MissStatistics,
    /// Of the covariance analysis of the same calibration (what the design promised).
    pub covariance_analysis: MissStatistics,
    /// Of the prior (no calibration).
    pub uncalibrated: MissStatistics,
}

/// One instrument state of an estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StateEstimate {
    pub name: String,
    pub unit: String,
    pub estimate: f64,
    pub sigma: f64,
    pub prior_sigma: f64,
    pub covariance_sigma: f64,
}

fn one() -> usize {
    1
}

fn slewcal_csv() -> String {
    crate::sim::recorded::SLEWCAL_CSV.into()
}

/// Where the data of an estimate came from, and how they were read.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateSource {
    /// The IMU and fixes files as the caller names them ("" for no fixes file).
    pub imu_file: String,
    pub fixes_file: String,
    /// The static-intervals file, `detector`, or "".
    pub static_source: String,
    /// Passes over the record.
    pub passes: usize,
    /// What the later passes do with the prior's mean.
    pub pass_prior: PassPrior,
    /// The longest gap accepted ([`crate::sim::recorded::ImuReadOptions::max_gap_s`], s).
    pub max_gap_s: f64,
    /// What reading the IMU file found.
    pub read: ImuReadReport,
    /// Subtracted from every recorded time ([`RecordedData::shift_time_s`], s).
    pub time_offset_s: f64,
    /// The gravity at the site the estimate navigates in (`Scenario::site_gravity`, set by the caller).
    pub gravity: SiteGravity,
}

impl EstimateReport {
    /// The report of estimate `est` of calibration `calibration` on `system` from `data`
    /// (read as `source` says), beside `covariance_sigma`, the final 1σ of the covariance
    /// analysis of the same calibration (full layout).
    pub fn new(
        system: &System,
        calibration: &str,
        est: &Estimate,
        covariance_sigma: &DVector<f64>,
        data: &RecordedData,
        source: &EstimateSource,
    ) -> EstimateReport {
        let layout = system.model.layout();
        let prior = system.model.prior_sigma();
        let states = layout
            .instrument_range()
            .map(|i| {
                let (n, u) = layout.state(i).expect("in layout");
                StateEstimate {
                    name: n,
                    unit: u.to_string(),
                    estimate: est.theta[i],
                    sigma: est.p_final[(i, i)].sqrt(),
                    prior_sigma: prior[i],
                    covariance_sigma: covariance_sigma[i],
                }
            })
            .collect();
        let compensation = layout
            .instrument_blocks()
            .map(|b| {
                (
                    b.name.clone(),
                    est.theta.as_slice()[b.range.clone()].to_vec(),
                )
            })
            .collect();
        let consistency = estimate_consistency(est, &system.model);
        EstimateReport {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            imu_file: source.imu_file.clone(),
            fixes_file: source.fixes_file.clone(),
            static_source: source.static_source.clone(),
            imu_format: data.imu.format,
            imu_file_format: source.read.file_format.to_string(),
            duplicates_dropped: source.read.duplicates_dropped,
            calibration: calibration.to_string(),
            gravity: source.gravity,
            fixes: est.n_fixes,
            zupts: data.zupts.len(),
            passes: source.passes,
            pass_prior: source.pass_prior,
            steps: est.n_steps,
            max_gap_s: source.max_gap_s,
            gaps_bridged: source.read.gaps_bridged,
            residual_rms_m: est.residual_rms_m,
            residual_kind: est.residual_kind.to_string(),
            residual_unit: est.residual_unit.to_string(),
            nis_mean: est.nis_mean,
            time_offset_s: source.time_offset_s,
            consistent: consistency.consistent(),
            consistency,
            error_model: ERROR_MODEL_TEXT.into(),
            states,
            compensation,
            missions: Vec::new(),
            handheld: None,
        }
    }
}

/// Which file of a recorded-data set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordedFile {
    Imu,
    Fixes,
    /// A static-intervals file ([`crate::sim::static_intervals`]).
    Static,
}

/// A file of a recorded-data set that could not be read or used.
#[derive(Debug, thiserror::Error)]
pub enum RecordedFileError {
    #[error("cannot read data file {}", path.display())]
    Read {
        path: PathBuf,
        file: RecordedFile,
        #[source]
        source: std::io::Error,
    },
    /// The file's text is not a valid data file: `source` names the line and column.
    #[error("cannot use data file {}", path.display())]
    Data {
        path: PathBuf,
        file: RecordedFile,
        #[source]
        source: DataError,
    },
    /// The IMU log could not be read or used ([`read_imu_file`]).
    #[error(transparent)]
    Imu(ImuFileError),
}

/// Read the recorded-data set of IMU file `imu` and fixes file `fixes`, if any (each streamed,
/// see [`read_imu_file`], in any of its formats, and [`read_fixes_csv`]; every fix within the IMU's time span), and
/// what reading the IMU file found. The set holds no zero-velocity updates yet (see
/// [`load_static_intervals`] and [`crate::sim::static_intervals::zupts_in`]).
pub fn load_recorded(
    imu: &Path,
    fixes: Option<&Path>,
    options: &ImuFileOptions,
) -> Result<(RecordedData, ImuReadReport), RecordedFileError> {
    let open = |path: &Path, file: RecordedFile| {
        std::fs::File::open(path)
            .map(std::io::BufReader::new)
            .map_err(|source| RecordedFileError::Read {
                path: path.to_path_buf(),
                file,
                source,
            })
    };
    let data_err = |path: &Path, file: RecordedFile, source: DataError| RecordedFileError::Data {
        path: path.to_path_buf(),
        file,
        source,
    };
    let (imu_rec, report) = read_imu_file(imu, options).map_err(RecordedFileError::Imu)?;
    let fixes_rec = match fixes {
        Some(fixes) => read_fixes_csv(open(fixes, RecordedFile::Fixes)?, Some(imu_rec.span_s()))
            .map_err(|e| data_err(fixes, RecordedFile::Fixes, e))?,
        None => Vec::new(),
    };
    Ok((
        RecordedData {
            imu: imu_rec,
            fixes: fixes_rec,
            zupts: Vec::new(),
        },
        report,
    ))
}

/// Read a static-intervals file ([`read_static_csv`]).
pub fn load_static_intervals(path: &Path) -> Result<Vec<StaticInterval>, RecordedFileError> {
    let file = std::fs::File::open(path).map_err(|source| RecordedFileError::Read {
        path: path.to_path_buf(),
        file: RecordedFile::Static,
        source,
    })?;
    read_static_csv(std::io::BufReader::new(file)).map_err(|source| RecordedFileError::Data {
        path: path.to_path_buf(),
        file: RecordedFile::Static,
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::recorded::{FIXES_HEADER, IMU_RATES_HEADER};

    #[test]
    fn load_recorded_reads_both_files_and_names_the_one_that_fails() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let imu = dir.join(IMU_CSV);
        let fixes = dir.join(FIXES_CSV);
        let mut text = format!("{IMU_RATES_HEADER}\n");
        for k in 0..5 {
            text.push_str(&format!("{},0.1,0,0,0,0,-9.8\n", k as f64 * 0.01));
        }
        std::fs::write(&imu, &text).unwrap();
        std::fs::write(&fixes, format!("{FIXES_HEADER}\n0.02,1,2,3\n")).unwrap();
        let options = ImuFileOptions::default();
        let (data, report) = load_recorded(&imu, Some(&fixes), &options).unwrap();
        assert_eq!(data.imu.times_s.len(), 5);
        assert_eq!(data.fixes.len(), 1);
        assert_eq!(report.gaps_bridged, 0);
        // A fix outside the IMU's span: the fixes file's error, naming its line.
        std::fs::write(&fixes, format!("{FIXES_HEADER}\n0.5,1,2,3\n")).unwrap();
        match load_recorded(&imu, Some(&fixes), &options).unwrap_err() {
            RecordedFileError::Data { path, file, source } => {
                assert_eq!(
                    (path, file, source.line),
                    (fixes.clone(), RecordedFile::Fixes, 2)
                );
            }
            e => panic!("{e}"),
        }
        // A missing IMU file.
        let none = dir.join("none.csv");
        let e = load_recorded(&none, Some(&fixes), &options).unwrap_err();
        assert!(
            matches!(&e, RecordedFileError::Imu(ImuFileError::Read { .. })),
            "{e}"
        );
        assert!(e.to_string().contains("none.csv"), "{e}");
    }
}
