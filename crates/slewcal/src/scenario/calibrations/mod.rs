//! The calibrations a scenario can list in `study.calibrations`: a typed catalogue, one place
//! that maps a name to its spec (its section of keys, its profile or designer, its switches,
//! whether it is designed for a mission, its checks, its doc). The rest of the code asks the
//! catalogue ([`calibration`]) and never compares a calibration's name.
//!
//! A new maneuver is one type implementing [`CalibrationKind`] in its own file (with its
//! section, declared with [`crate::section!`]) and one line in [`CALIBRATIONS`] (plus its
//! `mod` line here and its section's line in `scenario_sections!`, [`super::Scenario`]).

mod baseball_stitch;
mod handheld_sequence;
mod improved_optimal_slew;
mod optimal_slew;
mod optimized_slew;
mod replay;
mod six_position;
mod stabilized;
mod table_sequence;

pub use baseball_stitch::{BaseballStitch as BaseballStitchKind, BaseballStitchSection};
pub use improved_optimal_slew::{
    reorientation as improved_optimal_slew_reorientation, ImprovedOptimalSlew,
    ImprovedOptimalSlewSection,
};
pub use optimal_slew::{greedy_slew, OptimalSlew, OptimalSlewSection};
pub use optimized_slew::{
    joint_weights, optimized_slew, optimized_slew_for, DesignFor, OptimizedSlew,
    OptimizedSlewSection,
};
pub use replay::{Replay, ReplaySection};
pub use six_position::{SixPosition as SixPositionKind, SixPositionSection};
pub use stabilized::{Stabilized as StabilizedKind, StabilizedSection};
pub use table_sequence::TableSequence;

use super::{Scenario, ScenarioError};
use crate::design::Designer;
use crate::filter::System;
use crate::maneuver::{AttitudeProfile, Reorientation, SwitchKind};
use nalgebra::DVector;

/// A calibration kind (see the module doc).
pub trait CalibrationKind: Sync {
    /// Its name in `study.calibrations`.
    fn name(&self) -> &'static str;
    /// What it is, with the thesis's section.
    fn doc(&self) -> &'static str;
    /// Whether it is designed for a mission, one run per mission listed.
    fn designed(&self) -> bool {
        false
    }
    /// How its orientation changes, for a kind with switches.
    fn switches(&self, _scenario: &Scenario) -> Option<SwitchKind> {
        None
    }
    /// The reorientation its motion applies (a designed slew's, or its replay's).
    fn reorientation(&self, _scenario: &Scenario) -> Option<Reorientation> {
        None
    }
    /// Its motion, fixed in advance, on `system`'s fixture; `None` for a designed kind (see
    /// [`CalibrationKind::designer`]) or a replay without its rates.
    fn profile(&self, scenario: &Scenario, system: &System) -> Option<Box<dyn AttitudeProfile>>;
    /// A designed kind's designer, for the mission whose downrange and crossrange covectors
    /// (full state vectors) are `covectors`.
    fn designer(
        &self,
        _scenario: &Scenario,
        _system: &System,
        _covectors: Vec<DVector<f64>>,
    ) -> Option<Box<dyn Designer>> {
        None
    }
    /// Whether one run is designed for every mission together (instead of one per mission).
    fn designs_jointly(&self, _scenario: &Scenario) -> bool {
        false
    }
    /// A jointly designed kind's designer, for every one of `missions` together.
    fn joint_designer(
        &self,
        _scenario: &Scenario,
        _system: &System,
        _missions: Vec<crate::design::optimized::DesignMission>,
    ) -> Option<Box<dyn Designer>> {
        None
    }
    /// Its keys' checks that depend on other keys (whether it is listed or not).
    fn validate(&self, _scenario: &Scenario) -> Result<(), ScenarioError> {
        Ok(())
    }
    /// What it needs when `study.calibrations` lists it (at index `i`).
    fn validate_listed(&self, scenario: &Scenario, i: usize) -> Result<(), ScenarioError> {
        if self.designed() {
            let key = format!("study.calibrations[{i}]");
            if scenario.study.missions.is_empty() {
                return Err(ScenarioError::range(
                    key,
                    format!("\"{}\"", self.name()),
                    "a designed slew needs at least one mission in study.missions",
                ));
            }
            // The greedy designer's score sums 3 × 3 sensitivities (design::basis).
            for (j, name) in scenario.model_terms().iter().enumerate() {
                let dim = crate::model::instrument::term(name).map_or(3, |t| t.dim());
                if dim != 3 {
                    return Err(ScenarioError::range(
                        format!("model.terms[{j}]"),
                        format!("\"{name}\" ({dim} states)"),
                        format!(
                            "three-state terms only while study.calibrations lists the designed \
                             slew \"{}\"",
                            self.name()
                        ),
                    ));
                }
            }
            let form = scenario.optimal_slew.design_covector;
            if !scenario.study.covectors.contains(&form) {
                return Err(ScenarioError::range(
                    "optimal_slew.design_covector",
                    form.as_str(),
                    "one of the forms listed in study.covectors",
                ));
            }
        }
        Ok(())
    }
}

/// Every calibration kind, one line each, in the order the docs list them.
pub static CALIBRATIONS: &[&dyn CalibrationKind] = &[
    &SixPositionKind,
    &BaseballStitchKind,
    &OptimalSlew,
    &ImprovedOptimalSlew,
    &OptimizedSlew,
    &Replay,
    &StabilizedKind,
    &TableSequence,
    &handheld_sequence::HandheldSequence,
];

/// The calibration kind of that name.
pub fn calibration(name: &str) -> Option<&'static dyn CalibrationKind> {
    CALIBRATIONS.iter().copied().find(|c| c.name() == name)
}

/// The names of every calibration kind.
pub fn calibration_names() -> Vec<&'static str> {
    CALIBRATIONS.iter().map(|c| c.name()).collect()
}

/// The calibrations whose 1σ thesis Figures 6-1 to 6-8 compare: the six-position dwell
/// against the baseball stitch.
pub const THESIS_FIGURE_PAIR: (&str, &str) = ("six_position", "baseball_stitch");
