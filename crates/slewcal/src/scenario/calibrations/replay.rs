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
        /// reorientation file (time_s, rx_deg, ry_deg, rz_deg: ideal reorientations, C ← C R
        /// at each time, the rotation vector in platform axes) replayed with replay.file,
        /// relative to the scenario: an optimized slew's reorient_ file
        pub reorient_file: String = String::new();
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
        let mut reorients: Vec<Reorientation> = self.reorientation(s).into_iter().collect();
        reorients.extend(
            s.replay_reorientations
                .iter()
                .flatten()
                .map(|(t, r)| Reorientation {
                    t_s: *t,
                    rotation_p: *r,
                    kind: SwitchKind::Ideal,
                    turn_s: 1.0,
                }),
        );
        let (&(t0, w0), rest) = rates.split_first()?;
        let mut h =
            RateHistory::with_reorientations(t0, system.fixture.c_site_to_i(), w0, reorients);
        for &(t, w) in rest {
            h.ramp_to(t, w);
        }
        h.hold();
        Some(Box::new(h))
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
