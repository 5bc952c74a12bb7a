//! The Monte Carlo of a scenario's calibration ([`crate::sim::montecarlo`]): its missions
//! solved, the calibration prepared ([`crate::study::prepare`]), then the runs. A
//! [`MonteCarloPlan`] holds what every run needs, so that blocks of runs can be run apart (in
//! other processes, from the scenario's text alone) and gathered into the report a run of all
//! of them here gives, bit for bit: run `k` draws from the stream `(seed, k)` wherever it runs.

use crate::filter::System;
use crate::mission::{Flight, MissionRun};
use crate::scenario::Scenario;
use crate::sim::montecarlo::{
    MonteCarloConfig, MonteCarloError, MonteCarloReport, MonteCarloRuns, MonteCarloSetup, RunResult,
};
use crate::sim::sensor::SimOptions;
use crate::study::missions::solve_missions;
use crate::study::prepare::{prepare_validated, PreparedCalibration};
use crate::study::StudyError;

/// A Monte Carlo of one calibration of a scenario, made ready: the system, the missions, the
/// prepared calibration (a designed slew designed) and the settings.
pub struct MonteCarloPlan {
    system: System,
    flight: Option<Flight>,
    missions: Vec<MissionRun>,
    prepared: PreparedCalibration,
    duration_s: f64,
    /// The longest covariance step of each run's estimate (`calibration.step_s`).
    covariance_step_s: f64,
    sim: SimOptions,
    config: MonteCarloConfig,
}

fn study_error(e: MonteCarloError) -> StudyError {
    match e {
        MonteCarloError::Cancelled => StudyError::Cancelled,
        e => e.into(),
    }
}

impl MonteCarloPlan {
    /// The Monte Carlo of calibration `name` of `scenario` (a designed slew for `mission`,
    /// default the first listed) under `config`.
    pub fn new(
        scenario: &Scenario,
        name: &str,
        mission: Option<&str>,
        config: &MonteCarloConfig,
    ) -> Result<MonteCarloPlan, StudyError> {
        scenario.validate()?;
        if config.runs == 0 {
            return Err(StudyError::Argument {
                name: "runs".into(),
                value: "0".into(),
                allowed: "at least 1 run".into(),
            });
        }
        let system = scenario.system()?;
        let (flight, missions) = if config.missions || Scenario::is_designed(name) {
            solve_missions(scenario, &system)?
        } else {
            (None, Vec::new())
        };
        let prepared = prepare_validated(scenario, &system, name, mission, &missions)?;
        Ok(MonteCarloPlan {
            system,
            flight,
            missions,
            prepared,
            duration_s: scenario.calibration.duration_s,
            covariance_step_s: scenario.calibration.step_s,
            sim: scenario.sim_options(),
            config: *config,
        })
    }

    /// The settings.
    pub fn config(&self) -> &MonteCarloConfig {
        &self.config
    }

    /// The calibration's name and, for a designed slew, the mission it was designed for.
    pub fn calibration(&self) -> (&str, Option<&str>) {
        (&self.prepared.name, self.prepared.mission.as_deref())
    }

    fn with_runs<T>(&self, f: impl FnOnce(&MonteCarloRuns<'_>) -> T) -> T {
        let setup = MonteCarloSetup {
            system: &self.system,
            calibration: &self.prepared.name,
            designed_for: self.prepared.mission.as_deref(),
            profile: self.prepared.profile.as_ref(),
            record: &self.prepared.record,
            duration_s: self.duration_s,
            covariance_step_s: self.covariance_step_s,
            sim: self.sim,
            flight: self.flight.as_ref(),
            missions: &self.missions,
        };
        f(&MonteCarloRuns::new(&setup, &self.config))
    }

    /// Runs `runs` (each index below `config.runs`), in run order; `progress` once per
    /// finished run, a `Break` stops them ([`StudyError::Cancelled`]).
    pub fn block(
        &self,
        runs: std::ops::Range<usize>,
        progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
    ) -> Result<Vec<RunResult>, StudyError> {
        if runs.end > self.config.runs {
            return Err(StudyError::Argument {
                name: "runs".into(),
                value: format!("{}..{}", runs.start, runs.end),
                allowed: format!("runs below {}", self.config.runs),
            });
        }
        self.with_runs(|r| r.block(runs, progress))
            .map_err(study_error)
    }

    /// The report of every run, gathered in run order (an error unless `results` holds each
    /// run `0..config.runs` once, in order).
    pub fn report(&self, results: &[RunResult]) -> Result<MonteCarloReport, StudyError> {
        self.with_runs(|r| r.report(results)).map_err(study_error)
    }
}

/// Run a Monte Carlo of calibration `name` of `scenario` (a designed slew for `mission`,
/// default the first listed): its plan, every run, the report. `progress` is called once per
/// finished run (from worker threads); a `Break` stops it ([`StudyError::Cancelled`]).
pub fn run_montecarlo(
    scenario: &Scenario,
    name: &str,
    mission: Option<&str>,
    config: &MonteCarloConfig,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<MonteCarloReport, StudyError> {
    let plan = MonteCarloPlan::new(scenario, name, mission, config)?;
    let results = plan.block(0..config.runs, progress)?;
    plan.report(&results)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ops::ControlFlow;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A `Break` from the progress stops the Monte Carlo: `Cancelled`; the runs under way
    /// finish (one per worker at most), the others are skipped.
    #[test]
    fn prop_a_break_stops_the_montecarlo_before_its_other_runs() {
        let config = MonteCarloConfig {
            runs: 200,
            missions: false,
            ..MonteCarloConfig::default()
        };
        let told = AtomicUsize::new(0);
        let e = run_montecarlo(
            &Scenario::default(),
            "baseball_stitch",
            None,
            &config,
            &|| {
                if told.fetch_add(1, Ordering::Relaxed) + 1 >= 2 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
        )
        .unwrap_err();
        assert!(matches!(e, StudyError::Cancelled), "{e}");
        let told = told.into_inner();
        assert!(
            (2..=2 + rayon::current_num_threads()).contains(&told),
            "{told} runs told"
        );
    }
}
