//! The missions that judge a study's calibrations: the flight solved for the scenario's range
//! and the miss covectors λ(t₀) of every mission it lists (thesis eq. 2.19–2.31, MODEL.md
//! "Mission and covector"), and a study of the missions alone.

use super::{Study, StudyError};
use crate::filter::System;
use crate::mission::{miss_covectors, solve_for_range, Flight, MissionRun};
use crate::scenario::{Scenario, ScenarioError};

/// Solve the scenario's flight and compute the covectors of every mission it lists. What the
/// missions need of the scenario is validated first ([`Scenario::validate_missions`]; the
/// calibrations need not be listed).
pub fn run_missions(
    scenario: &Scenario,
    system: &System,
) -> Result<(Option<Flight>, Vec<MissionRun>), StudyError> {
    if scenario.study.missions.is_empty() {
        return Ok((None, Vec::new()));
    }
    scenario.validate_missions()?;
    solve_missions(scenario, system)
}

/// [`run_missions`] on a scenario already validated.
pub(super) fn solve_missions(
    scenario: &Scenario,
    system: &System,
) -> Result<(Option<Flight>, Vec<MissionRun>), StudyError> {
    if scenario.study.missions.is_empty() {
        return Ok((None, Vec::new()));
    }
    // The flight's Earth is the model's: the site's survey holds at the site alone.
    let flight = solve_for_range(
        &scenario.earth_model(),
        &scenario.flight_spec(),
        scenario.mission.range_m,
        scenario.mission.range_tolerance_m,
    )?;
    // Each mission's covectors are independent of the others': computed in parallel (rayon),
    // kept in the listed order; the first failing mission in that order is the error.
    let missions = {
        use rayon::prelude::*;
        scenario
            .study
            .missions
            .par_iter()
            .enumerate()
            .map(|(i, name)| {
                let platform = scenario.mission_platform(name).ok_or_else(|| {
                    ScenarioError::range(
                        format!("study.missions[{i}]"),
                        format!("\"{name}\""),
                        format!("one of {}", crate::scenario::mission_names().join(", ")),
                    )
                })?;
                Ok(MissionRun {
                    name: name.clone(),
                    platform,
                    covectors: miss_covectors(
                        &system.model,
                        &flight,
                        &platform,
                        &scenario.study.covectors,
                        &scenario.covector_config(),
                    )?,
                })
            })
            .collect::<Vec<Result<MissionRun, StudyError>>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?
    };
    Ok((Some(flight), missions))
}

/// A study of the scenario's missions alone: the flight and the covectors of every mission it
/// lists ([`run_missions`]), or of every mission the catalogue knows when it lists none; no
/// calibration is run (the calibrations need not be listed, and are not kept).
pub fn run_missions_study(scenario: &Scenario) -> Result<Study, StudyError> {
    let mut scenario = scenario.clone();
    if scenario.study.missions.is_empty() {
        scenario.study.missions = crate::scenario::mission_names()
            .iter()
            .map(|m| m.to_string())
            .collect();
    }
    scenario.study.calibrations.clear();
    let system = scenario.system()?;
    let (flight, missions) = run_missions(&scenario, &system)?;
    Ok(Study::new(scenario, system, flight, missions, Vec::new()))
}
