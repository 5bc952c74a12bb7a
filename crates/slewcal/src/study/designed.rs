//! Which design a designed calibration gets, and its report: the mission a slew is designed
//! for ([`designed_mission`]), the covectors of the scenario's design form
//! (`design_covector`; thesis §6.2's `λ(t₀)` of eq. 2.31), the one place that chooses a
//! per-mission or a joint design (`designed_run`; the joint objective `Σ_m w_m ln J_m`), and
//! the design's report with the floor of its maneuver class (`design_report`,
//! [`crate::design::floor`]). Running the design is [`super::run`]'s.

use super::StudyError;
use crate::design::optimized::DesignMission;
use crate::design::Designer;
use crate::filter::System;
use crate::mission::{MissCovectors, MissionRun};
use crate::scenario::{Scenario, ScenarioError};

/// The mission a designed slew is designed for: `mission` by name, or the first listed.
pub fn designed_mission<'a>(
    missions: &'a [MissionRun],
    mission: Option<&str>,
) -> Result<&'a MissionRun, StudyError> {
    match mission {
        Some(name) => missions.iter().find(|m| m.name == name),
        None => missions.first(),
    }
    .ok_or_else(|| {
        let listed: Vec<&str> = missions.iter().map(|m| m.name.as_str()).collect();
        StudyError::Argument {
            name: "mission".into(),
            value: mission.map_or_else(|| "(none)".into(), |m| format!("\"{m}\"")),
            allowed: if listed.is_empty() {
                "a mission listed in study.missions, which lists none (a designed slew needs one)"
                    .into()
            } else {
                format!("a mission listed in study.missions: {}", listed.join(", "))
            },
        }
    })
}

/// A designed calibration ready to run: its designer, the mission it is written under and the
/// missions its design report (and floor) is for.
pub(super) struct DesignedRun<'a> {
    pub name: String,
    pub designer: Box<dyn Designer>,
    /// The mission designed for, or [`super::JOINT`].
    pub mission: String,
    pub judged: Vec<&'a MissionRun>,
}

/// The covectors of `mission` in the scenario's design form (`optimal_slew.design_covector`),
/// which every designed slew is designed with, or an error naming that key when the mission
/// was not solved for that form.
pub(super) fn design_covector<'a>(
    scenario: &Scenario,
    mission: &'a MissionRun,
) -> Result<&'a MissCovectors, StudyError> {
    let form = scenario.optimal_slew.design_covector;
    mission
        .covectors
        .iter()
        .find(|c| c.form == form)
        .ok_or_else(|| {
            ScenarioError::range(
                "optimal_slew.design_covector",
                form.as_str(),
                format!("a form mission `{}` was solved for", mission.name),
            )
            .into()
        })
}

/// How designed calibration `name` is designed — the one place that chooses, for a study, a
/// design, an observation and a prepared run alike: when the scenario designs it jointly
/// ([`Scenario::designs_jointly`]: the optimized slew with `design_for = "joint"`), once for
/// every one of `missions`, its objective `Σ_m w_m ln J_m` with the weights
/// `optimized_slew.mission_weights` and its mission [`super::JOINT`]; else for `mission` by
/// name (default the first listed). Each mission is designed with its covectors of the design
/// form ([`design_covector`]; a mission without them is an error, never left out). A
/// calibration that is not designed is [`StudyError::Argument`] naming `calibration`, and a
/// mission named for a joint design one naming `mission`.
pub(super) fn designed_run<'a>(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    missions: &'a [MissionRun],
) -> Result<DesignedRun<'a>, StudyError> {
    let not_designed = || StudyError::Argument {
        name: "calibration".into(),
        value: format!("\"{name}\""),
        allowed: format!(
            "a designed calibration: {}",
            crate::scenario::calibrations::CALIBRATIONS
                .iter()
                .filter(|c| c.designed())
                .map(|c| c.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    if !Scenario::is_designed(name) {
        return Err(not_designed());
    }
    if scenario.designs_jointly(name) {
        if let Some(m) = mission {
            return Err(StudyError::Argument {
                name: "mission".into(),
                value: format!("\"{m}\""),
                allowed: format!(
                    "none: the scenario designs `{name}` once for every mission of \
                     study.missions (design_for = \"joint\")"
                ),
            });
        }
        let weights = crate::scenario::calibrations::joint_weights(scenario);
        let design_missions = missions
            .iter()
            .zip(weights)
            .map(|(m, w)| Ok(DesignMission::of(&m.name, design_covector(scenario, m)?, w)))
            .collect::<Result<Vec<_>, StudyError>>()?;
        let designer = scenario
            .joint_designer(name, system, design_missions)
            .ok_or_else(not_designed)?;
        return Ok(DesignedRun {
            name: name.to_string(),
            designer,
            mission: super::JOINT.to_string(),
            judged: missions.iter().collect(),
        });
    }
    let m = designed_mission(missions, mission)?;
    let cov = design_covector(scenario, m)?;
    let covectors = vec![cov.downrange_t0.clone(), cov.crossrange_t0.clone()];
    let designer = scenario
        .designer(name, system, covectors)
        .ok_or_else(not_designed)?;
    Ok(DesignedRun {
        name: name.to_string(),
        designer,
        mission: m.name.clone(),
        judged: vec![m],
    })
}

/// An optimizing designer's report with the floor of its class (flown motion, or with its
/// number of ideal reorientations) for the design covector form of each of `missions`.
pub(super) fn design_report(
    scenario: &Scenario,
    system: &System,
    name: &str,
    summary: crate::design::optimized::DesignSummary,
    missions: &[&MissionRun],
) -> Result<super::DesignReport, StudyError> {
    let cov = missions
        .iter()
        .map(|m| design_covector(scenario, m))
        .collect::<Result<Vec<&MissCovectors>, StudyError>>()?;
    let class = match summary.reorientations {
        0 => crate::design::floor::ManeuverClass::flown(),
        n => crate::design::floor::ManeuverClass::with_reorientations(n),
    };
    let floor =
        crate::design::floor::floor_index_m2(system, &scenario.filter_config(), &cov, &class)
            .map_err(|source| StudyError::Floor {
                name: name.to_string(),
                source,
            })?;
    Ok(super::DesignReport {
        summary,
        floor_index_m2: floor.index_m2,
    })
}
