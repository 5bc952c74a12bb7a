//! The Monte Carlo of a scenario's calibration ([`crate::sim::montecarlo`]): its missions
//! solved, the calibration prepared ([`crate::study::prepare`]), then the runs.

use crate::scenario::Scenario;
use crate::sim::montecarlo::{MonteCarloConfig, MonteCarloReport, MonteCarloSetup};
use crate::study::prepare::prepare_validated;
use crate::study::run::solve_missions;
use crate::study::StudyError;

/// Run a Monte Carlo of calibration `name` of `scenario` (a designed slew for `mission`,
/// default the first listed). `progress` is called once per finished run (from worker
/// threads).
pub fn run_montecarlo(
    scenario: &Scenario,
    name: &str,
    mission: Option<&str>,
    config: &MonteCarloConfig,
    progress: &(dyn Fn() + Sync),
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
        sim: scenario.sim_options(),
        flight: flight.as_ref(),
        missions: &missions,
    };
    Ok(crate::sim::montecarlo::run_montecarlo(
        &setup, config, progress,
    )?)
}
