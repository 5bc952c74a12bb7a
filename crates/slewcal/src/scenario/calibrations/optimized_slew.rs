//! The optimized slew (issue 13; [`crate::design::optimized`]): knot rates that minimize the
//! mission index, by L-BFGS with the exact adjoint gradient ([`crate::design::adjoint`]) from
//! the greedy slew, the baseball stitch and seeded random starts. Flown motion only (no
//! reorientation, so no external attitude reference); the flown class's floor
//! ([`crate::design::floor`]) bounds it from below.

use super::optimal_slew::greedy_slew;
use super::{BaseballStitchKind, CalibrationKind};
use crate::design::optimized::{DesignMission, OptimizedSlew as Designed, SlewSettings};
use crate::design::Designer;
use crate::filter::System;
use crate::maneuver::AttitudeProfile;
use crate::scenario::Scenario;
use crate::section;
use nalgebra::DVector;

section! {
    /// The optimized slew (issue 13): knot rates minimizing the mission index.
    pub struct OptimizedSlewSection = "optimized_slew" {
        /// bound of each body-rate axis (rad/s)
        pub rate_limit_rad_s: f64 = 1.6, range above(0.0, 20.0);
        /// bound of each axis's angular acceleration between knots (rad/s²)
        pub accel_limit_rad_s2: f64 = 10.0, range above(0.0, 1000.0);
        /// spacing of the rate knots (s), linear ramps between them; 0: a knot at t = 0 and at
        /// every measurement
        pub knot_interval_s: f64 = 0.0, range closed(0.0, 60.0);
        /// seeded random starts besides the greedy slew's and the baseball stitch's, an integer
        pub random_starts: u32 = 2, range closed(0.0, 64.0);
        /// seed of the random starts, an integer
        pub seed: u32 = 1, range closed(0.0, 1e8);
        /// L-BFGS iterations per start, an integer
        pub max_iters: u32 = 150, range closed(1.0, 100000.0);
        /// ideal (known, instantaneous) reorientations the slew makes, at the knots nearest
        /// (j + 1)/(N + 1) of the calibration, their rotations designed (0: flown motion only,
        /// no external attitude reference), an integer
        pub reorientations: u32 = 0, range closed(0.0, 12.0);
    }
}

/// The optimized slew of the scenario's `[optimized_slew]` for the mission whose downrange
/// and crossrange covectors are `covectors`.
pub fn optimized_slew(s: &Scenario, system: &System, covectors: Vec<DVector<f64>>) -> Designed {
    optimized_slew_for(
        s,
        system,
        vec![DesignMission {
            name: String::new(),
            covectors,
            weight: 1.0,
        }],
    )
}

/// The optimized slew of the scenario's `[optimized_slew]` for `missions` jointly
/// (`Σ_m w_m ln J_m`; the greedy start is the first mission's).
pub fn optimized_slew_for(s: &Scenario, system: &System, missions: Vec<DesignMission>) -> Designed {
    let o = &s.optimized_slew;
    let stitch: Box<dyn AttitudeProfile> = Box::new(BaseballStitchKind::stitch(s, system));
    let first = missions
        .first()
        .map(|m| m.covectors.clone())
        .unwrap_or_default();
    let greedy: Box<dyn Designer> = Box::new(greedy_slew(s, system, first, None));
    Designed::new(
        system.fixture.c_site_to_i(),
        missions,
        SlewSettings {
            rate_limit_rad_s: o.rate_limit_rad_s,
            accel_limit_rad_s2: o.accel_limit_rad_s2,
            knot_interval_s: o.knot_interval_s,
            random_starts: o.random_starts as usize,
            seed: u64::from(o.seed),
            max_iters: u64::from(o.max_iters),
            reorientations: o.reorientations as usize,
        },
        Some(("optimal_slew".into(), greedy)),
        vec![("baseball_stitch".into(), stitch)],
    )
}

/// `optimized_slew`.
pub struct OptimizedSlew;

impl CalibrationKind for OptimizedSlew {
    fn name(&self) -> &'static str {
        "optimized_slew"
    }

    fn doc(&self) -> &'static str {
        "optimized slew: knot rates minimizing the mission index from several starts (issue 13)"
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
        Some(Box::new(optimized_slew(s, system, covectors)))
    }
}
