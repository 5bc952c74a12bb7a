//! Monte Carlo validation of the covariance analysis on the nonlinear system: each run draws a
//! truth from the prior (instrument errors and the initial navigation error), simulates the
//! recorded data ([`crate::sim::sensor`]), estimates with the closed-loop filter
//! ([`crate::sim::estimate`]) and flies the mission with the residual instrument errors through the
//! nonlinear flight ([`crate::sim::impact::navigated_impact`], thesis §2.4). It reports:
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
//! (seed, k) ([`crate::sim::sensor::run_rng`]) and results are gathered in run order, so the output
//! is the same for a seed whatever the number of threads.

use crate::filter::{CalibrationRecord, System};
use crate::maneuver::AttitudeProfile;
use crate::mission::{CovectorForm, Flight, MissionRun};
use crate::sim::consistency::{chi2_mean_interval, Z_995, Z_9995};
use crate::sim::estimate::{estimate_passes, EstimateOptions, PassPrior};
use crate::sim::impact::navigated_impact;
use crate::sim::recorded::ImuFormat;
use crate::sim::sensor::{draw_truth, run_rng, simulate, SimOptions};
use nalgebra::{DMatrix, DVector, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Why a Monte Carlo could not run.
#[derive(Debug, thiserror::Error)]
pub enum MonteCarloError {
    /// No run was asked for.
    #[error("runs 0 is not allowed; allowed: at least 1 run")]
    NoRuns,
    #[error("run {run}: {source}")]
    Estimate {
        run: usize,
        #[source]
        source: crate::sim::estimate::EstimateError,
    },
    /// The progress callback stopped the Monte Carlo ([`crate::progress`]).
    #[error("{}", crate::progress::CANCELLED)]
    Cancelled,
    /// The runs given to [`MonteCarloRuns::report`] are not every run once, in order.
    #[error("the Monte Carlo's runs are incomplete: {0}")]
    Runs(String),
}

/// What a Monte Carlo runs on, prepared by the caller (see `crate::study::montecarlo` for a
/// scenario's): the system, the calibration's motion with every decision made and its
/// covariance-only run, how the truth is sampled, and the missions to fly.
pub struct MonteCarloSetup<'a> {
    pub system: &'a System,
    /// The calibration's name, and for a designed slew the mission it was designed for.
    pub calibration: &'a str,
    pub designed_for: Option<&'a str>,
    pub profile: &'a dyn AttitudeProfile,
    /// The covariance-only calibration of `profile`.
    pub record: &'a CalibrationRecord,
    pub duration_s: f64,
    /// The longest covariance step of each run's estimate
    /// ([`crate::sim::estimate::EstimateOptions::covariance_step_s`]; the scenario's
    /// `calibration.step_s`).
    pub covariance_step_s: f64,
    pub sim: SimOptions,
    /// The solved flight and the missions flown on it (empty: no mission is flown).
    pub flight: Option<&'a Flight>,
    pub missions: &'a [MissionRun],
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
    /// Passes of each run's estimate ([`crate::sim::estimate::estimate_passes`]).
    pub passes: usize,
    /// What the later passes do with the prior's mean.
    pub pass_prior: PassPrior,
}

impl Default for MonteCarloConfig {
    fn default() -> Self {
        Self {
            runs: 50,
            seed: 1,
            missions: true,
            flight_step_s: 0.05,
            passes: 1,
            pass_prior: PassPrior::Once,
        }
    }
}

/// NEES of the instrument states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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

/// What one run leaves: plain numbers, so that a block of runs can be run elsewhere (another
/// process, another machine) and its runs gathered into the same report
/// ([`MonteCarloRuns::report`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's index `k` (its stream `(seed, k)`).
    pub run: usize,
    /// `θ − θ̂` of every state (zero outside the instrument states), in layout order.
    pub error: Vec<f64>,
    /// The estimate's final variance of every state.
    pub variance: Vec<f64>,
    pub nees: f64,
    pub nis: f64,
    /// Per mission × form: `[downrange, crossrange]` nonlinear miss, then its linear
    /// prediction `λᵀε` `[downrange, crossrange]` (m).
    pub misses: Vec<[f64; 4]>,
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

/// A Monte Carlo made ready to run: `setup`, `config` and the error-free impact of every
/// mission. Any run, or block of runs, can be run on its own ([`MonteCarloRuns::run`],
/// [`MonteCarloRuns::block`]); the report is made from every run gathered in run order
/// ([`MonteCarloRuns::report`]), so that runs made anywhere give the report of runs made here.
pub struct MonteCarloRuns<'a> {
    setup: &'a MonteCarloSetup<'a>,
    config: MonteCarloConfig,
    /// The mission × form flights and each mission's error-free impact.
    flights: Vec<(&'a MissionRun, Vector3<f64>)>,
    /// The flight's miss axes (where missions are flown).
    axes: Option<crate::mission::MissAxes>,
}

impl<'a> MonteCarloRuns<'a> {
    /// The runs of `setup` under `config` (the error-free impacts flown here).
    pub fn new(setup: &'a MonteCarloSetup<'a>, config: &MonteCarloConfig) -> Self {
        let system = setup.system;
        let n = system.model.layout().dim();
        let flights = match (setup.flight, config.missions) {
            (Some(f), true) => setup
                .missions
                .iter()
                .map(|m| {
                    let zero = DVector::zeros(n);
                    let x0 = navigated_impact(
                        &system.earth,
                        &system.model,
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
        MonteCarloRuns {
            setup,
            config: *config,
            axes: setup.flight.map(|f| f.miss_axes()),
            flights,
        }
    }

    /// Run `k`: a truth drawn from the stream `(seed, k)`, simulated, estimated, and each
    /// mission flown with the residual errors.
    pub fn run(&self, k: usize) -> Result<RunResult, MonteCarloError> {
        let setup = self.setup;
        let config = &self.config;
        let system = setup.system;
        let model = &system.model;
        let layout = model.layout();
        let n = layout.dim();
        let inst = layout.instrument_range();
        let prior = model.prior_sigma();
        let profile = setup.profile;
        let mut rng = run_rng(config.seed, k as u64);
        let truth = draw_truth(model, &mut rng);
        let data = simulate(
            system,
            profile,
            setup.duration_s,
            &truth,
            &setup.sim,
            &mut rng,
        );
        let est = estimate_passes(
            system,
            profile,
            &data,
            Some(&truth.as_slice()[..crate::model::state::NAV_DIM]),
            EstimateOptions::passes(config.passes)
                .with_pass_prior(config.pass_prior)
                .with_covariance_step_s(setup.covariance_step_s),
        )
        .map_err(|source| MonteCarloError::Estimate { run: k, source })?;
        let mut error = DVector::zeros(n);
        for i in inst.clone() {
            error[i] = truth[i] - est.theta[i];
        }
        let nees = instrument_nees(&error, &est.p_final, inst.clone(), &prior);
        let mut misses = Vec::new();
        if let (Some(f), Some(ax)) = (setup.flight, &self.axes) {
            for (m, x0) in &self.flights {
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
                    misses.push([
                        dr.dot(&dx),
                        cr.dot(&dx),
                        c.downrange_t0.dot(&error),
                        c.crossrange_t0.dot(&error),
                    ]);
                }
            }
        }
        Ok(RunResult {
            run: k,
            error: error.iter().copied().collect(),
            variance: est.p_final.diagonal().iter().copied().collect(),
            nees,
            nis: est.nis_mean,
            misses,
        })
    }

    /// Runs `runs` in parallel (rayon), in run order. `progress` is called once per finished
    /// run (from worker threads); a `Break` stops the block ([`MonteCarloError::Cancelled`]:
    /// runs begun finish, the others are skipped).
    pub fn block(
        &self,
        runs: std::ops::Range<usize>,
        progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
    ) -> Result<Vec<RunResult>, MonteCarloError> {
        let stop = std::sync::atomic::AtomicBool::new(false);
        runs.into_par_iter()
            .map(|k| {
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(MonteCarloError::Cancelled);
                }
                let r = self.run(k)?;
                if progress().is_break() {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                    return Err(MonteCarloError::Cancelled);
                }
                Ok(r)
            })
            .collect()
    }

    /// The report of `results`: every run `0..config.runs` exactly once, in run order, each of
    /// this setup's shape ([`MonteCarloError::Runs`] otherwise: a missing, repeated or foreign
    /// run is never summarized into a shorter report).
    pub fn report(&self, results: &[RunResult]) -> Result<MonteCarloReport, MonteCarloError> {
        let n = self.setup.system.model.layout().dim();
        let forms: usize = self.flights.iter().map(|(m, _)| m.covectors.len()).sum();
        if results.len() != self.config.runs {
            return Err(MonteCarloError::Runs(format!(
                "{} runs gathered, {} asked for",
                results.len(),
                self.config.runs
            )));
        }
        for (k, r) in results.iter().enumerate() {
            if r.run != k {
                return Err(MonteCarloError::Runs(format!(
                    "run {} gathered where run {k} belongs",
                    r.run
                )));
            }
            if r.error.len() != n || r.variance.len() != n || r.misses.len() != forms {
                return Err(MonteCarloError::Runs(format!(
                    "run {k} has {} errors, {} variances and {} misses; this Monte Carlo \
                     has {n} states and {forms} mission covectors",
                    r.error.len(),
                    r.variance.len(),
                    r.misses.len()
                )));
            }
        }
        Ok(summarize(self.setup, &self.flights, results, &self.config))
    }
}

/// Run a Monte Carlo of `setup`: every run ([`MonteCarloRuns::block`]) and their report.
/// `progress` is called once per finished run (from worker threads); a `Break` stops it
/// ([`MonteCarloError::Cancelled`]: runs begun finish, the others are skipped).
pub fn run_montecarlo(
    setup: &MonteCarloSetup<'_>,
    config: &MonteCarloConfig,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<MonteCarloReport, MonteCarloError> {
    if config.runs == 0 {
        return Err(MonteCarloError::NoRuns);
    }
    let runs = MonteCarloRuns::new(setup, config);
    let results = runs.block(0..config.runs, progress)?;
    runs.report(&results)
}

fn summarize(
    setup: &MonteCarloSetup<'_>,
    flights: &[(&MissionRun, Vector3<f64>)],
    results: &[RunResult],
    config: &MonteCarloConfig,
) -> MonteCarloReport {
    let model = &setup.system.model;
    let layout = model.layout();
    let inst = layout.instrument_range();
    let runs = results.len().max(1) as f64;
    let prior = model.prior_sigma();
    let cov_sigma = setup.record.final_sigma();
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
            let st = c.statistics(model, &setup.record.p_final);
            let rms = |axis: usize| {
                (results
                    .iter()
                    .map(|r| r.misses[col][axis].powi(2))
                    .sum::<f64>()
                    / runs)
                    .sqrt()
            };
            let lin = results
                .iter()
                .flat_map(|r| (0..2).map(move |a| (r.misses[col][a] - r.misses[col][2 + a]).abs()))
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
        calibration: setup.calibration.to_string(),
        mission: setup.designed_for.map(str::to_string),
        runs: results.len(),
        seed: config.seed,
        sensor_rate_hz: setup.sim.rate_hz,
        sensor_format: setup.sim.format,
        duration_s: setup.duration_s,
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
