//! The six-position dwell (thesis §6.1): six orthogonal orientations held fixed in I, switched
//! `ideal` (a known jump) or `flown` ([`crate::maneuver::SixPosition`]).

use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::{rpy_deg_to_matrix, AttitudeProfile, SwitchKind};
use crate::scenario::{show, Scenario, ScenarioError};
use crate::section;
use nalgebra::Matrix3;

section! {
    /// The six-position dwell (§6.1).
    pub struct SixPositionSection = "six_position" {
        /// "ideal" (known instantaneous jump, the thesis) or "flown" (gyro-sensed turn)
        pub switches: SwitchKind = SwitchKind::Ideal;
        /// time in each orientation (s)
        pub dwell_s: f64 = 5.0, range closed(0.01, 1e6);
        /// length of a flown turn at the start of a slot (s)
        pub turn_s: f64 = 1.0, range closed(0.01, 1e6), note "and turn_s < dwell_s";
        /// each slot's C_P^L as [roll, pitch, yaw] (deg), C = Rz(yaw) Ry(pitch) Rx(roll); 1…1000
        /// slots
        pub orientations_rpy_deg: Vec<[f64; 3]> =
            crate::maneuver::SIX_POSITION_DEFAULT_RPY_DEG.to_vec(),
            range each(-360.0, 360.0);
    }
}

/// `six_position`.
pub struct SixPosition;

impl CalibrationKind for SixPosition {
    fn name(&self) -> &'static str {
        "six_position"
    }

    fn doc(&self) -> &'static str {
        "six-position dwell, inertially stabilized (§6.1)"
    }

    fn switches(&self, s: &Scenario) -> Option<SwitchKind> {
        Some(s.six_position.switches)
    }

    fn profile(&self, s: &Scenario, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        let sp = &s.six_position;
        let o: Vec<Matrix3<f64>> = sp
            .orientations_rpy_deg
            .iter()
            .map(rpy_deg_to_matrix)
            .collect();
        Some(Box::new(crate::maneuver::SixPosition::new(
            &system.fixture.c_site_to_i(),
            &o,
            sp.dwell_s,
            sp.switches,
            sp.turn_s,
        )))
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let sp = &s.six_position;
        if sp.turn_s >= sp.dwell_s {
            return Err(ScenarioError::range(
                "six_position.turn_s",
                show(sp.turn_s),
                format!("turn_s < dwell_s = {} s", show(sp.dwell_s)),
            ));
        }
        if sp.orientations_rpy_deg.is_empty() || sp.orientations_rpy_deg.len() > 1000 {
            return Err(ScenarioError::range(
                "six_position.orientations_rpy_deg",
                format!("a list of {}", sp.orientations_rpy_deg.len()),
                "1…1000 [roll, pitch, yaw] triples",
            ));
        }
        Ok(())
    }
}
