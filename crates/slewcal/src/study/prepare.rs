//! A calibration of a scenario made ready to fly again: its profile with every decision made (a
//! designed slew is designed, then replayed from its rate history) and its covariance-only
//! run — what `simulate`, `estimate` and the Monte Carlo start from.

use crate::filter::{prior_covariance, run_calibration, CalibrationRecord, NoObserver, System};
use crate::maneuver::{AttitudeProfile, RateHistory};
use crate::mission::MissionRun;
use crate::scenario::Scenario;
use crate::study::designed::designed_run;
use crate::study::missions::solve_missions;
use crate::study::run::calibration_kind;
use crate::study::StudyError;
use nalgebra::Vector3;

/// A calibration ready to simulate and estimate: its profile with every decision made (a
/// designed slew is replayed from its rate history), and its covariance-only run.
pub struct PreparedCalibration {
    pub name: String,
    /// The mission a designed slew was designed for ([`crate::study::JOINT`] for every
    /// mission together).
    pub mission: Option<String>,
    pub profile: Box<dyn AttitudeProfile>,
    pub record: CalibrationRecord,
    /// The rate history of a designed slew (what `replay.file` takes).
    pub slew: Option<Vec<(f64, Vector3<f64>)>>,
    /// The ideal reorientations a designed slew chose itself, `(t, rotation vector)` (what
    /// `replay.reorient_file` takes; an improved slew's comes from its scenario instead).
    pub reorientations: Vec<(f64, Vector3<f64>)>,
}

/// [`prepare_calibration`] for a caller without missions at hand: the scenario's missions are
/// solved only when the calibration is a designed slew (which needs them).
pub fn prepare_calibration_alone(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
) -> Result<PreparedCalibration, StudyError> {
    scenario.validate()?;
    let missions = if Scenario::is_designed(name) {
        solve_missions(scenario, system)?.1
    } else {
        Vec::new()
    };
    prepare_validated(scenario, system, name, mission, &missions)
}

/// Prepare calibration `name` of `scenario` (a designed slew designed as
/// [`crate::study::run`] chooses: for `mission`, default the first listed, or for every
/// mission jointly): validate the scenario, fix its profile and run the covariance filter on
/// it.
pub fn prepare_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    missions: &[MissionRun],
) -> Result<PreparedCalibration, StudyError> {
    scenario.validate()?;
    prepare_validated(scenario, system, name, mission, missions)
}

/// [`prepare_calibration`] on a scenario already validated.
pub(super) fn prepare_validated(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    missions: &[MissionRun],
) -> Result<PreparedCalibration, StudyError> {
    let kind = calibration_kind(name)?;
    let mut own_reorientations = Vec::new();
    let (profile, designed_for, slew): (Box<dyn AttitudeProfile>, _, _) = if kind.designed() {
        let designed = designed_run(scenario, system, name, mission, missions)?;
        let mut designer = designed.designer;
        // Designed without observers (nothing of the design run is kept but its rates).
        designer
            .design(
                system,
                &scenario.filter_config(),
                prior_covariance(system),
                &mut NoObserver,
            )
            .map_err(|source| StudyError::Filter {
                name: name.to_string(),
                source,
            })?;
        let rates = designer.motion().rows().to_vec();
        // The designed motion replayed from its rate history and its reorientations (the
        // scenario's for an improved slew, the design's own for an optimized one), as
        // `simulate` writes them.
        let mut reorients: Vec<crate::maneuver::Reorientation> =
            kind.reorientation(scenario).into_iter().collect();
        if reorients.is_empty() {
            own_reorientations = crate::study::ideal_reorientations(designer.motion());
            reorients = designer.motion().reorientations().to_vec();
        }
        let (&(t0, w0), rest) = rates
            .split_first()
            .ok_or_else(|| StudyError::NoDesignedSlew { name: name.into() })?;
        let mut replay =
            RateHistory::with_reorientations(t0, system.fixture.c_site_to_i(), w0, reorients);
        for &(t, w) in rest {
            replay.ramp_to(t, w);
        }
        replay.hold();
        (Box::new(replay), Some(designed.mission), Some(rates))
    } else {
        let p = kind
            .profile(scenario, system)
            .ok_or_else(|| StudyError::Argument {
                name: "calibration".into(),
                value: format!("\"{name}\""),
                allowed: "a calibration with its motion given (replay needs replay.file)".into(),
            })?;
        (p, None, None)
    };
    let record = run_calibration(
        system,
        profile.as_ref(),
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
        reorientations: own_reorientations,
    })
}

impl PreparedCalibration {
    /// The scenario that estimates from data recorded on this calibration: `scenario` with this
    /// calibration only; a designed slew as the `replay` of its rate history, the file
    /// `slew_file` (relative to the scenario's file), with the improved slew's reorientation
    /// where the calibration has it. Not resolved: [`Scenario::replay_rates`] is empty until
    /// the written scenario is read back ([`Scenario::from_file`]).
    pub fn estimate_scenario(&self, scenario: &Scenario, slew_file: &str) -> Scenario {
        self.estimate_scenario_with(scenario, slew_file, "")
    }

    /// [`PreparedCalibration::estimate_scenario`] with the design's own reorientations in
    /// `reorient_file` (where it has any).
    pub fn estimate_scenario_with(
        &self,
        scenario: &Scenario,
        slew_file: &str,
        reorient_file: &str,
    ) -> Scenario {
        let mut s = scenario.clone();
        match &self.slew {
            Some(_) => {
                s.study.calibrations = vec!["replay".into()];
                s.replay.file = slew_file.into();
                s.replay.reorient = crate::scenario::calibration(&self.name)
                    .and_then(|k| k.reorientation(scenario))
                    .is_some();
                if !self.reorientations.is_empty() {
                    s.replay.reorient_file = reorient_file.into();
                }
            }
            None => s.study.calibrations = vec![self.name.clone()],
        }
        s.replay_rates = None;
        s.replay_reorientations = None;
        s
    }
}
