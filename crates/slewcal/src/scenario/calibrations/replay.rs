//! A rate history replayed from a file (`replay.file`; [`crate::maneuver::RateHistory`]): a
//! designed slew's `slew_` file, or a hand-written or test-stand one.

use super::improved_optimal_slew::reorientation;
use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::{AttitudeProfile, RateHistory, Reorientation, SwitchKind};
use crate::scenario::{Scenario, ScenarioError};
use crate::section;

section! {
    /// Replay of a rate history (`slew_<calibration>_<mission>.csv`, or a test stand's).
    pub struct ReplaySection = "replay" {
        /// rate file (time_s, omega_x_rad_s, omega_y_rad_s, omega_z_rad_s) for calibration
        /// replay, relative to the scenario
        pub file: String = String::new();
        /// apply [improved_optimal_slew]'s reorientation in the replay (true for an improved
        /// slew's file)
        pub reorient: bool = false;
    }
}

/// `replay`.
pub struct Replay;

impl CalibrationKind for Replay {
    fn name(&self) -> &'static str {
        "replay"
    }

    fn doc(&self) -> &'static str {
        "a rate history replayed from replay.file"
    }

    fn switches(&self, s: &Scenario) -> Option<SwitchKind> {
        s.replay
            .reorient
            .then_some(s.improved_optimal_slew.switches)
    }

    fn reorientation(&self, s: &Scenario) -> Option<Reorientation> {
        s.replay.reorient.then(|| reorientation(s))
    }

    fn profile(&self, s: &Scenario, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        let rates = s.replay_rates.as_ref()?;
        Some(Box::new(RateHistory::from_rows(
            system.fixture.c_site_to_i(),
            rates,
            self.reorientation(s),
        )?))
    }

    fn validate_listed(&self, s: &Scenario, _i: usize) -> Result<(), ScenarioError> {
        if s.replay.file.is_empty() && s.replay_rates.is_none() {
            return Err(ScenarioError::range(
                "replay.file",
                "\"\"",
                "the path of a rate file when study.calibrations lists replay",
            ));
        }
        Ok(())
    }
}
