//! The baseball-stitch slew (thesis §3.2, eq. 3.9–3.11; [`crate::maneuver::BaseballStitch`]).

use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::{rpy_deg_to_matrix, AttitudeProfile};
use crate::scenario::Scenario;
use crate::section;

section! {
    /// The baseball-stitch slew (eq. 3.9–3.11).
    pub struct BaseballStitchSection = "baseball_stitch" {
        /// stitch rate ω (rad/s): C = C0 Rz(ωt) Rx(2ωt)
        pub rate_rad_s: f64 = 0.8, range abs_above(0.0, 20.0);
        /// C0 relative to the site's NED at t = 0, [roll, pitch, yaw] (deg)
        pub initial_rpy_deg: [f64; 3] = [0.0; 3], range each(-360.0, 360.0);
    }
}

/// `baseball_stitch`.
pub struct BaseballStitch;

impl BaseballStitch {
    /// The scenario's stitch: `C₀ = C_S^I · rpy(baseball_stitch.initial_rpy_deg)`.
    pub fn stitch(s: &Scenario, system: &System) -> crate::maneuver::BaseballStitch {
        crate::maneuver::BaseballStitch {
            c0_p_to_i: system.fixture.c_site_to_i()
                * rpy_deg_to_matrix(&s.baseball_stitch.initial_rpy_deg),
            rate_rad_s: s.baseball_stitch.rate_rad_s,
        }
    }
}

impl CalibrationKind for BaseballStitch {
    fn name(&self) -> &'static str {
        "baseball_stitch"
    }

    fn doc(&self) -> &'static str {
        "baseball-stitch slew (§3.2)"
    }

    fn profile(&self, s: &Scenario, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        Some(Box::new(Self::stitch(s, system)))
    }
}
