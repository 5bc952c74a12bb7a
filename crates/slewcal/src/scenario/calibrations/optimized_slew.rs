//! The optimized slew (issue 13; [`crate::design::optimized`]): knot rates (and the rotations
//! of `reorientations` ideal reorientations) that minimize the mission index, by L-BFGS with
//! the exact adjoint gradient ([`crate::design::adjoint`]) from the greedy slew, the baseball
//! stitch, the six-position dwell and seeded random starts; designed for each mission, or for all of them jointly
//! (`design_for = "joint"`, `Σ_m w_m ln J_m`, starting also from each mission's own design).
//! Its class's floor ([`crate::design::floor`]) bounds it from below.

use super::optimal_slew::greedy_slew;
use super::{BaseballStitchKind, CalibrationKind, SixPositionKind};
use crate::design::optimized::{DesignMission, OptimizedSlew as Designed, SlewSettings};
use crate::design::Designer;
use crate::filter::System;
use crate::maneuver::AttitudeProfile;
use crate::scenario::{Scenario, ScenarioError};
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
        /// seeded random starts besides the greedy slew's, the baseball stitch's and the
        /// six-position dwell's, an integer
        pub random_starts: u32 = 2, range closed(0.0, 64.0);
        /// seed of the random starts, an integer
        pub seed: u32 = 1, range closed(0.0, 1e8);
        /// L-BFGS iterations per start, an integer
        pub max_iters: u32 = 150, range closed(1.0, 100000.0);
        /// ideal (known, instantaneous) reorientations the slew makes, at the knots nearest
        /// (j + 1)/(N + 1) of the calibration, their rotations designed (0: flown motion only,
        /// no external attitude reference), an integer
        pub reorientations: u32 = 0, range closed(0.0, 12.0);
        /// rounds of the search over the reorientations' times after the starts: each jump in
        /// turn is tried one knot earlier and later and moves where that lowers the objective,
        /// then once more one knot further the same way; then the
        /// rates and rotations descend again (0: the jumps stay where they were laid), an
        /// integer
        pub time_rounds: u32 = 2, range closed(0.0, 20.0);
        /// "each" (one slew designed for each mission of study.missions) or "joint" (one slew
        /// for all of them, minimizing Σ_m w_m ln index_m; its mission is written `joint`)
        pub design_for: DesignFor = DesignFor::Each;
        /// weights w_m of a joint design, one per mission of study.missions in order, each
        /// 0 < w ≤ 1e6; empty: 1 each
        pub mission_weights: Vec<f64> = Vec::new();
    }
}

/// Whom the optimized slew is designed for.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum DesignFor {
    /// One slew per mission.
    Each,
    /// One slew for every mission (`Σ_m w_m ln J_m`).
    Joint,
}

/// The weight of each mission of `study.missions` in a joint design.
pub fn joint_weights(s: &Scenario) -> Vec<f64> {
    let w = &s.optimized_slew.mission_weights;
    if w.is_empty() {
        vec![1.0; s.study.missions.len()]
    } else {
        w.clone()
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
/// (`Σ_m w_m ln J_m`). Its starts: the greedy slew designed for the first mission, the
/// baseball stitch, the six-position dwell (its jumps as the reorientations' rotations), the
/// random starts and, for more than one mission, each mission's own optimized slew without
/// the jump-time rounds (its jumps stay at the laid times, where the joint design's start
/// keeps them; with reorientations that is not the single design, which moves its jumps).
pub fn optimized_slew_for(s: &Scenario, system: &System, missions: Vec<DesignMission>) -> Designed {
    let o = &s.optimized_slew;
    let stitch: Box<dyn AttitudeProfile> = Box::new(BaseballStitchKind::stitch(s, system));
    let first = missions
        .first()
        .map(|m| m.covectors.clone())
        .unwrap_or_default();
    let greedy: Box<dyn Designer> = Box::new(greedy_slew(s, system, first, None));
    let mut start_designers = vec![("optimal_slew".to_string(), greedy)];
    if missions.len() > 1 {
        for m in &missions {
            let single = DesignMission {
                weight: 1.0,
                ..m.clone()
            };
            // Its jumps stay where they are laid (no jump-time rounds), where the joint
            // design's start keeps them.
            let mut own = optimized_slew_for(s, system, vec![single]);
            own.settings.time_rounds = 0;
            let own: Box<dyn Designer> = Box::new(own);
            start_designers.push((format!("optimized_slew/{}", m.name), own));
        }
    }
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
            time_rounds: o.time_rounds as usize,
        },
        start_designers,
        vec![("baseball_stitch".into(), stitch)],
        SixPositionKind
            .profile(s, system)
            .map(|six| ("six_position".to_string(), six))
            .into_iter()
            .collect(),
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

    fn designs_jointly(&self, s: &Scenario) -> bool {
        s.optimized_slew.design_for == DesignFor::Joint
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let w = &s.optimized_slew.mission_weights;
        if !w.is_empty() && w.len() != s.study.missions.len() {
            return Err(ScenarioError::range(
                "optimized_slew.mission_weights",
                format!("{} weights", w.len()),
                format!(
                    "none, or one per mission of study.missions ({})",
                    s.study.missions.len()
                ),
            ));
        }
        if let Some((i, v)) = w
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0 && **v <= 1e6))
        {
            return Err(ScenarioError::range(
                format!("optimized_slew.mission_weights[{i}]"),
                crate::scenario::show(*v),
                "0 < w ≤ 1e6",
            ));
        }
        Ok(())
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

    fn joint_designer(
        &self,
        s: &Scenario,
        system: &System,
        missions: Vec<DesignMission>,
    ) -> Option<Box<dyn Designer>> {
        Some(Box::new(optimized_slew_for(s, system, missions)))
    }
}
