//! Monte Carlo validation of the covariance analysis on the nonlinear system: each run draws a
//! truth from the prior (instrument errors and the initial navigation error), simulates the
//! recorded data ([`crate::sensor`]), estimates with the closed-loop filter
//! ([`crate::estimate`]) and flies the mission with the residual instrument errors through the
//! nonlinear flight ([`crate::mission::navigated_impact`], thesis §2.4). It reports:
//!
//! * per state, the sample RMS of the estimation error `θ − θ̂` against the predicted 1σ (the
//!   filter's own, RMS over the runs) and against the covariance-only calibration
//!   ([`crate::filter::run_calibration`]);
//! * the NEES `εᵀ P_ii⁻¹ ε` of the instrument states, its mean over the runs and the χ²
//!   interval that mean lies in with probability 99% (and 99.9%) if the filter is consistent:
//!   `N · mean ~ χ²(N · n_i)`;
//! * per mission and covector form, the sample RMS of the downrange and crossrange miss against
//!   the covariance prediction `σ = √(λᵀ P_ii λ)` of the calibration (MODEL.md "Mission and
//!   covector"; the instrument errors only, as the mission index).
//!
//! Runs are independent and run in parallel (rayon); run k draws from the ChaCha stream
//! (seed, k) ([`crate::sensor::run_rng`]) and results are gathered in run order, so the output
//! is the same for a seed whatever the number of threads.

use crate::attitude::AttitudeProfile;
use crate::consistency::{chi2_mean_interval, Z_995, Z_9995};
use crate::dynamics::System;
use crate::estimate::estimate;
use crate::filter::{prior_covariance, run_calibration, CalibrationRecord, NoObserver};
use crate::mission::{navigated_impact, CovectorForm};
use crate::recorded::ImuFormat;
use crate::scenario::Scenario;
use crate::sensor::{draw_truth, run_rng, simulate, SimOptions};
use crate::study::{
    designed_mission, run_designed_calibration, run_missions, MissionRun, StudyError,
};
use nalgebra::{DMatrix, DVector, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Why a Monte Carlo could not run.
#[derive(Debug, thiserror::Error)]
pub enum MonteCarloError {
    #[error(transparent)]
    Study(#[from] StudyError),
    #[error("run {run}: {source}")]
    Estimate {
        run: usize,
        #[source]
        source: crate::estimate::EstimateError,
    },
}

/// A calibration ready to simulate and estimate: its profile with every decision made (a
/// designed slew is replayed from its rate history), and its covariance-only run.
pub struct PreparedCalibration {
    pub name: String,
    /// The mission a designed slew was designed for.
    pub mission: Option<String>,
    pub profile: Box<dyn AttitudeProfile>,
    pub record: CalibrationRecord,
    /// The rate history of a designed slew (what `replay.file` takes).
    pub slew: Option<Vec<(f64, Vector3<f64>)>>,
}

/// [`prepare_calibration`] for a caller without missions at hand: the scenario's missions are
/// solved only when the calibration is a designed slew (which needs them).
pub fn prepare_calibration_alone(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
) -> Result<PreparedCalibration, StudyError> {
    let missions = if Scenario::is_designed(name) {
        run_missions(scenario, system)?.1
    } else {
        Vec::new()
    };
    prepare_calibration(scenario, system, name, mission, &missions)
}

/// Prepare calibration `name` of `scenario` (designed slews for `mission`, default the first
/// listed): fix its profile and run the covariance filter on it.
pub fn prepare_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    missions: &[MissionRun],
) -> Result<PreparedCalibration, StudyError> {
    let unknown = |name: &str, value: String, allowed: &str| StudyError::Argument {
        name: name.into(),
        value,
        allowed: allowed.into(),
    };
    let (mut profile, designed_for, slew) = if Scenario::is_designed(name) {
        let m = designed_mission(missions, mission)?;
        let run = run_designed_calibration(scenario, system, name, m, missions)?;
        let mut replay = scenario.clone();
        replay.replay_rates = run.slew;
        replay.replay.reorient = name == "improved_optimal_slew";
        let p = replay.profile("replay", system).expect("rates given");
        (p, Some(m.name.clone()), replay.replay_rates)
    } else {
        let known: Vec<&str> = crate::scenario::CALIBRATIONS.iter().map(|c| c.0).collect();
        let p = scenario.profile(name, system).ok_or_else(|| {
            unknown(
                "calibration",
                format!("\"{name}\""),
                &format!("one of {} (replay needs replay.file)", known.join(", ")),
            )
        })?;
        (p, None, None)
    };
    // The filter makes the profile's decisions (a replay extends its knots at every fix).
    let record = run_calibration(
        system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(system),
        &mut NoObserver,
    )
    .map_err(|source| StudyError::Filter {
        name: name.to_string(),
        source,
    })?;
    Ok(PreparedCalibration {
        name: name.to_string(),
        mission: designed_for,
        profile,
        record,
        slew,
    })
}

/// Settings of a Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloConfig {
    pub runs: usize,
    pub seed: u64,
    /// Fly the scenario's missions with each run's residual errors.
    pub missions: bool,
    /// Largest RK4 step of the nonlinear mission flight (s).
    pub flight_step_s: f64,
}

impl Default for MonteCarloConfig {
    fn default() -> Self {
        Self {
            runs: 50,
            seed: 1,
            missions: true,
            flight_step_s: 0.05,
        }
    }
}

/// NEES of the instrument states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nees {
    /// Mean over the runs of `εᵀ P_ii⁻¹ ε`.
    pub instrument_mean: f64,
    /// Degrees of freedom of one run's NEES (the instrument states).
    pub dof: usize,
    /// The mean's 99% interval if the filter is consistent (χ², Wilson–Hilferty).
    pub interval_99: [f64; 2],
    /// The same at 99.9%.
    pub interval_999: [f64; 2],
    /// Whether the mean lies inside `interval_99`: the Monte Carlo agrees with the filter's
    /// covariance (false alarm 1 % for a consistent filter).
    pub consistent: bool,
    /// Every run's NEES, in run order.
    pub per_run: Vec<f64>,
}

/// One state's statistics over the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateStatistics {
    pub name: String,
    pub unit: String,
    pub prior_sigma: f64,
    /// The filter's 1σ at the end, RMS over the runs.
    pub predicted_sigma: f64,
    /// The covariance-only calibration's 1σ at the end.
    pub covariance_sigma: f64,
    /// RMS over the runs of the error `θ − θ̂`.
    pub sample_rms: f64,
    pub sample_mean: f64,
    /// `sample_rms / predicted_sigma`.
    pub ratio: f64,
}

/// One mission's miss over the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionMiss {
    pub mission: String,
    pub covector: CovectorForm,
    /// The covariance prediction of the calibration (as `summary.json`'s results).
    pub predicted_sigma_downrange_m: f64,
    pub predicted_sigma_crossrange_m: f64,
    /// RMS over the runs of the nonlinear flight's miss.
    pub sample_rms_downrange_m: f64,
    pub sample_rms_crossrange_m: f64,
    /// The miss of the mean of the linear prediction `λᵀε` against the nonlinear miss: the
    /// largest difference over the runs (m), a check of linearity.
    pub max_linear_difference_m: f64,
}

/// Everything a Monte Carlo reports (`montecarlo_<calibration>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloReport {
    pub calibration: String,
    /// The mission a designed slew was designed for.
    pub mission: Option<String>,
    pub runs: usize,
    pub seed: u64,
    pub sensor_rate_hz: f64,
    pub sensor_format: ImuFormat,
    pub duration_s: f64,
    pub nees: Nees,
    pub states: Vec<StateStatistics>,
    /// Smallest and largest `σ_filter / σ_covariance` over the instrument states.
    pub filter_vs_covariance_sigma: [f64; 2],
    /// Mean normalized innovation squared over all runs and fixes (3 expected).
    pub nis_mean: f64,
    pub missions: Vec<MissionMiss>,
}

/// What one run leaves.
struct RunResult {
    error: DVector<f64>,
    variance: DVector<f64>,
    nees: f64,
    nis: f64,
    /// Per mission × form: (downrange, crossrange) nonlinear miss and its linear prediction.
    misses: Vec<([f64; 2], [f64; 2])>,
}

/// The NEES `εᵀ P_ii⁻¹ ε` of the instrument part, scaled by the prior for conditioning.
pub fn instrument_nees(
    error: &DVector<f64>,
    p: &DMatrix<f64>,
    range: std::ops::Range<usize>,
    scale: &DVector<f64>,
) -> f64 {
    let k = range.len();
    let d = DVector::from_fn(k, |i, _| 1.0 / scale[range.start + i]);
    let pii = p.view((range.start, range.start), (k, k));
    let m = DMatrix::from_fn(k, k, |i, j| pii[(i, j)] * d[i] * d[j]);
    let e = DVector::from_fn(k, |i, _| error[range.start + i] * d[i]);
    match m.cholesky() {
        Some(c) => e.dot(&c.solve(&e)),
        None => f64::INFINITY,
    }
}

/// Run a Monte Carlo of calibration `name`. `progress` is called once per finished run (from
/// worker threads).
pub fn run_montecarlo(
    scenario: &Scenario,
    name: &str,
    mission: Option<&str>,
    config: &MonteCarloConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<MonteCarloReport, MonteCarloError> {
    scenario.validate().map_err(StudyError::from)?;
    if config.runs == 0 {
        return Err(StudyError::Argument {
            name: "runs".into(),
            value: "0".into(),
            allowed: "at least 1 run".into(),
        }
        .into());
    }
    let system = scenario.system();
    let (flight, missions) = if config.missions || Scenario::is_designed(name) {
        run_missions(scenario, &system)?
    } else {
        (None, Vec::new())
    };
    let prepared = prepare_calibration(scenario, &system, name, mission, &missions)?;
    let model = &system.model;
    let layout = model.layout();
    let n = layout.dim();
    let inst = layout.instrument_range();
    let prior = model.prior_sigma();
    let opts = SimOptions::of(scenario);
    let duration = scenario.calibration.duration_s;
    // (mission index, covector index) of every mission × form, and the error-free impact.
    let flights: Vec<(&MissionRun, Vector3<f64>)> = match (&flight, config.missions) {
        (Some(f), true) => missions
            .iter()
            .map(|m| {
                let zero = DVector::zeros(n);
                let x0 = navigated_impact(
                    &system.earth,
                    model,
                    f,
                    &m.platform,
                    &zero,
                    config.flight_step_s,
                );
                (m, x0)
            })
            .collect(),
        _ => Vec::new(),
    };
    let axes = flight.as_ref().map(|f| f.miss_axes());
    let profile = prepared.profile.as_ref();
    let one_run = |k: usize| -> Result<RunResult, MonteCarloError> {
        let mut rng = run_rng(config.seed, k as u64);
        let truth = draw_truth(model, &mut rng);
        let data = simulate(&system, profile, duration, &truth, &opts, &mut rng);
        let est = estimate(
            &system,
            profile,
            &data,
            Some(&truth.as_slice()[..crate::state::NAV_DIM]),
        )
        .map_err(|source| MonteCarloError::Estimate { run: k, source })?;
        let mut error = DVector::zeros(n);
        for i in inst.clone() {
            error[i] = truth[i] - est.theta[i];
        }
        let nees = instrument_nees(&error, &est.p_final, inst.clone(), &prior);
        let mut misses = Vec::new();
        if let (Some(f), Some(ax)) = (&flight, &axes) {
            for (m, x0) in &flights {
                let x = navigated_impact(
                    &system.earth,
                    model,
                    f,
                    &m.platform,
                    &error,
                    config.flight_step_s,
                );
                let dx = x - x0;
                for c in &m.covectors {
                    // The miss of an impact-point error dx in this covector form.
                    let [dr, cr] = ax.position_covectors(c.form);
                    let lin = [c.downrange_t0.dot(&error), c.crossrange_t0.dot(&error)];
                    misses.push(([dr.dot(&dx), cr.dot(&dx)], lin));
                }
            }
        }
        progress();
        Ok(RunResult {
            error,
            variance: est.p_final.diagonal(),
            nees,
            nis: est.nis_mean,
            misses,
        })
    };
    let results: Vec<RunResult> = (0..config.runs)
        .into_par_iter()
        .map(one_run)
        .collect::<Result<_, _>>()?;
    Ok(summarize(
        scenario, &system, &prepared, &flights, &results, config,
    ))
}

fn summarize(
    scenario: &Scenario,
    system: &System,
    prepared: &PreparedCalibration,
    flights: &[(&MissionRun, Vector3<f64>)],
    results: &[RunResult],
    config: &MonteCarloConfig,
) -> MonteCarloReport {
    let model = &system.model;
    let layout = model.layout();
    let inst = layout.instrument_range();
    let runs = results.len().max(1) as f64;
    let prior = model.prior_sigma();
    let cov_sigma = prepared.record.final_sigma();
    let mut states = Vec::new();
    let (mut lo, mut hi) = (f64::MAX, 0.0f64);
    for i in inst.clone() {
        let (name, unit) = layout.state(i).expect("in layout");
        let rms = (results.iter().map(|r| r.error[i].powi(2)).sum::<f64>() / runs).sqrt();
        let mean = results.iter().map(|r| r.error[i]).sum::<f64>() / runs;
        let predicted = (results.iter().map(|r| r.variance[i]).sum::<f64>() / runs).sqrt();
        lo = lo.min(predicted / cov_sigma[i]);
        hi = hi.max(predicted / cov_sigma[i]);
        states.push(StateStatistics {
            name,
            unit: unit.to_string(),
            prior_sigma: prior[i],
            predicted_sigma: predicted,
            covariance_sigma: cov_sigma[i],
            sample_rms: rms,
            sample_mean: mean,
            ratio: rms / predicted,
        });
    }
    let dof = inst.len();
    let per_run: Vec<f64> = results.iter().map(|r| r.nees).collect();
    let interval = |z: f64| chi2_mean_interval(results.len(), dof, z);
    let mut missions = Vec::new();
    let mut col = 0;
    for (m, _) in flights {
        for c in &m.covectors {
            let st = c.statistics(model, &prepared.record.p_final);
            let rms = |axis: usize| {
                (results
                    .iter()
                    .map(|r| r.misses[col].0[axis].powi(2))
                    .sum::<f64>()
                    / runs)
                    .sqrt()
            };
            let lin = results
                .iter()
                .flat_map(|r| (0..2).map(move |a| (r.misses[col].0[a] - r.misses[col].1[a]).abs()))
                .fold(0.0, f64::max);
            missions.push(MissionMiss {
                mission: m.name.clone(),
                covector: c.form,
                predicted_sigma_downrange_m: st.sigma_downrange_m,
                predicted_sigma_crossrange_m: st.sigma_crossrange_m,
                sample_rms_downrange_m: rms(0),
                sample_rms_crossrange_m: rms(1),
                max_linear_difference_m: lin,
            });
            col += 1;
        }
    }
    MonteCarloReport {
        calibration: prepared.name.clone(),
        mission: prepared.mission.clone(),
        runs: results.len(),
        seed: config.seed,
        sensor_rate_hz: scenario.sensor.rate_hz,
        sensor_format: scenario.sensor.format,
        duration_s: scenario.calibration.duration_s,
        nees: {
            let instrument_mean = per_run.iter().sum::<f64>() / runs;
            let interval_99 = interval(Z_995);
            Nees {
                instrument_mean,
                dof,
                interval_99,
                interval_999: interval(Z_9995),
                consistent: instrument_mean >= interval_99[0] && instrument_mean <= interval_99[1],
                per_run,
            }
        },
        states,
        filter_vs_covariance_sigma: [lo, hi],
        nis_mean: results.iter().map(|r| r.nis).sum::<f64>() / runs,
        missions,
    }
}
