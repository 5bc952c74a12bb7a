//! The Monte Carlo of a scenario's calibration ([`crate::sim::montecarlo`]): its missions
//! solved, the calibration prepared ([`crate::study::prepare`]), then the runs.

use crate::scenario::Scenario;
use crate::sim::montecarlo::{MonteCarloConfig, MonteCarloReport, MonteCarloSetup};
use crate::study::missions::solve_missions;
use crate::study::prepare::prepare_validated;
use crate::study::StudyError;

/// Run a Monte Carlo of calibration `name` of `scenario` (a designed slew for `mission`,
/// default the first listed). `progress` is called once per finished run (from worker
/// threads); a `Break` stops it ([`StudyError::Cancelled`]).
pub fn run_montecarlo(
    scenario: &Scenario,
    name: &str,
    mission: Option<&str>,
    config: &MonteCarloConfig,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<MonteCarloReport, StudyError> {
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
    let setup = MonteCarloSetup {
        system: &system,
        calibration: &prepared.name,
        designed_for: prepared.mission.as_deref(),
        profile: prepared.profile.as_ref(),
        record: &prepared.record,
        duration_s: scenario.calibration.duration_s,
        covariance_step_s: scenario.calibration.step_s,
        sim: scenario.sim_options(),
        flight: flight.as_ref(),
        missions: &missions,
    };
    crate::sim::montecarlo::run_montecarlo(&setup, config, progress).map_err(|e| match e {
        crate::sim::montecarlo::MonteCarloError::Cancelled => StudyError::Cancelled,
        e => e.into(),
    })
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
