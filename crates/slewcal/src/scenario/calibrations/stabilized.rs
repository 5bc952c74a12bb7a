//! The inertially stabilized dwell in one orientation ([`crate::maneuver::Stabilized`]).

use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::{rpy_deg_to_matrix, AttitudeProfile};
use crate::scenario::Scenario;
use crate::section;

section! {
    /// The inertially stabilized dwell (ω = 0 throughout).
    pub struct StabilizedSection = "stabilized" {
        /// fixed C_P^L of the stabilized dwell, [roll, pitch, yaw] (deg)
        pub orientation_rpy_deg: [f64; 3] = [0.0; 3], range each(-360.0, 360.0);
    }
}

/// `stabilized`.
pub struct Stabilized;

impl CalibrationKind for Stabilized {
    fn name(&self) -> &'static str {
        "stabilized"
    }

    fn doc(&self) -> &'static str {
        "inertially stabilized dwell in one orientation"
    }

    fn profile(&self, s: &Scenario, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        Some(Box::new(crate::maneuver::Stabilized {
            c_p_to_i: system.fixture.c_site_to_i()
                * rpy_deg_to_matrix(&s.stabilized.orientation_rpy_deg),
        }))
    }
}
