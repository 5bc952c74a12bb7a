//! The improved optimal slew: the greedy slew with one reorientation (thesis §6.2).

use super::optimal_slew::greedy_slew;
use super::CalibrationKind;
use crate::design::Designer;
use crate::filter::System;
use crate::maneuver::{AttitudeProfile, Reorientation, SwitchKind};
use crate::scenario::{show, Scenario, ScenarioError};
use crate::section;
use nalgebra::DVector;

section! {
    /// The improved optimal slew: the greedy slew with one reorientation (§6.2).
    pub struct ImprovedOptimalSlewSection = "improved_optimal_slew" {
        /// time of the reorientation (s)
        pub reorient_at_s: f64 = 15.0, range above(0.0, 1e6),
            note "and reorient_at_s < calibration.duration_s";
        /// rotation vector of the reorientation in platform axes (deg), [90, 0, 0] = Rx(+90°)
        pub rotation_deg: [f64; 3] = [90.0, 0.0, 0.0], range each(-360.0, 360.0);
        /// "ideal" (known jump) or "flown" (gyro-sensed turn over turn_s)
        pub switches: SwitchKind = SwitchKind::Ideal;
        /// length of a flown reorientation (s)
        pub turn_s: f64 = 1.0, range closed(0.01, 1000.0);
    }
}

/// The scenario's reorientation of the improved slew.
pub fn reorientation(s: &Scenario) -> Reorientation {
    let r = &s.improved_optimal_slew;
    Reorientation {
        t_s: r.reorient_at_s,
        rotation_p: nalgebra::Vector3::from(r.rotation_deg.map(f64::to_radians)),
        kind: r.switches,
        turn_s: r.turn_s,
    }
}

/// `improved_optimal_slew`.
pub struct ImprovedOptimalSlew;

impl CalibrationKind for ImprovedOptimalSlew {
    fn name(&self) -> &'static str {
        "improved_optimal_slew"
    }

    fn doc(&self) -> &'static str {
        "greedy optimal slew with a reorientation at 15 s (§6.2)"
    }

    fn designed(&self) -> bool {
        true
    }

    fn switches(&self, s: &Scenario) -> Option<SwitchKind> {
        Some(s.improved_optimal_slew.switches)
    }

    fn reorientation(&self, s: &Scenario) -> Option<Reorientation> {
        Some(reorientation(s))
    }

    fn profile(&self, _s: &Scenario, _system: &System) -> Option<Box<dyn AttitudeProfile>> {
        None
    }

    fn designer(
        &self,
        s: &Scenario,
        system: &System,
        covectors: Vec<DVector<f64>>,
    ) -> Option<Box<dyn Designer>> {
        Some(Box::new(greedy_slew(
            s,
            system,
            covectors,
            Some(reorientation(s)),
        )))
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let r = &s.improved_optimal_slew;
        if r.reorient_at_s >= s.calibration.duration_s {
            return Err(ScenarioError::range(
                "improved_optimal_slew.reorient_at_s",
                show(r.reorient_at_s),
                format!(
                    "reorient_at_s < calibration.duration_s = {} s",
                    show(s.calibration.duration_s)
                ),
            ));
        }
        Ok(())
    }
}
