//! The greedy optimal slew designed for each mission (thesis §5.1, §6.2;
//! [`crate::design::DesignedSlew`]): its section also sets the greedy designer of the improved
//! slew.

use super::CalibrationKind;
use crate::design::{DesignedSlew, Designer, Greedy, SlewCriterion};
use crate::filter::System;
use crate::maneuver::{AttitudeProfile, Reorientation};
use crate::mission::CovectorForm;
use crate::scenario::Scenario;
use crate::section;
use nalgebra::DVector;

section! {
    /// The greedy optimal slew (§5.1, §6.2).
    pub struct OptimalSlewSection = "optimal_slew" {
        /// "thesis" (eq. 5.9, Σ_k |H P⁻ λ_k|²) or "exact" (the one-step drop of Σ_k λ_kᵀ P λ_k)
        pub criterion: SlewCriterion = SlewCriterion::Thesis;
        /// bound of each body-rate axis (rad/s)
        pub rate_limit_rad_s: f64 = 0.8, range above(0.0, 20.0);
        /// candidate rate levels per axis, evenly spread over ±rate_limit_rad_s (an odd count
        /// includes 0; 1 is 0 alone), an integer
        pub levels: u32 = 5, range closed(1.0, 15.0);
        /// covector form the slew is designed with: fixed_time or ground_impact, one listed in
        /// study.covectors
        pub design_covector: CovectorForm = CovectorForm::FixedTime;
    }
}

/// The greedy slew of the scenario's `[optimal_slew]` with `reorient`.
pub fn greedy_slew(
    s: &Scenario,
    system: &System,
    covectors: Vec<DVector<f64>>,
    reorient: Option<Reorientation>,
) -> DesignedSlew {
    let o = &s.optimal_slew;
    DesignedSlew::new(
        system.fixture.c_site_to_i(),
        Greedy {
            criterion: o.criterion,
            covectors,
            limit_rad_s: o.rate_limit_rad_s,
            levels: o.levels as usize,
        },
        reorient,
        s.calibration.step_s,
    )
}

/// `optimal_slew`.
pub struct OptimalSlew;

impl CalibrationKind for OptimalSlew {
    fn name(&self) -> &'static str {
        "optimal_slew"
    }

    fn doc(&self) -> &'static str {
        "greedy optimal slew designed for each mission (§5.1, §6.2)"
    }

    fn designed(&self) -> bool {
        true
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
        Some(Box::new(greedy_slew(s, system, covectors, None)))
    }
}
