//! Designed slews: the greedy optimal slew of thesis §5.1 and §6.2 and its improved variant
//! (MODEL.md "Optimal slew", "Improved optimal slew"), behind the [`Designer`] trait, flown as
//! a [`RateHistory`] (the motion a replayed rate file also flies). A new designer is one type
//! implementing [`Designer`] (and [`DecidedProfile`] if it decides at the fixes while the
//! filter runs), registered by the calibration kind that uses it
//! (`scenario::calibrations`).
//!
//! **Motion** ([`RateHistory`], in [`crate::maneuver::rate_history`]). Between two decision points (t = 0 and every
//! fix) the body rate ramps linearly from the current rate to the chosen one,
//! `ω(s) = a + b s`. The attitude follows `Ċ = C[ω×]` exactly enough for a truth simulation:
//! the interval is cut into knots no more than [`KNOT_S`](crate::maneuver::ramp::KNOT_S) apart, and from a knot the rotation
//! is the fourth-order Magnus expansion of a linear rate,
//! `C(s) = C_knot exp([(a s + b s²/2 + (s³/12) a×b)×])` (the third term's error is
//! O(s⁵|a|²|b|), below 1e-8 rad per interval at the thesis's rates).
//!
//! **Decision.** At each decision point every candidate rate of a grid (levels per axis
//! within ±limit) is scored by the next fix it would produce, and the best is kept (ties:
//! the candidate nearest the current rate, then the first in order):
//! * `thesis` — eq. 5.9 for a 3-D fix: `Σ_k |H P⁻(ω) λ_k|²`;
//! * `exact` — the drop of `Σ_k λ_kᵀ P λ_k` the next update gives:
//!   `Σ_k (H P⁻ λ_k)ᵀ (H P⁻ Hᵀ + R)⁻¹ (H P⁻ λ_k)`.
//!
//! λ_k are the mission's downrange and crossrange covectors restricted to the instrument
//! states. A candidate never costs a covariance propagation: F_nn does not depend on the
//! attitude, so `Φ_nn` and Q over the interval and the weights
//! `G_j = Φ_nn(t₁, t_{j+1}) (I + F_nn,j Δt/2) Δt` are computed once per decision, and a
//! candidate only needs the position rows of `Φ_ni = Σ_j G_j F_ni,j(ω)`: with λ zero on the
//! navigation states (and `obs` the rows of the navigation block the next measurement observes:
//! the position for a position fix), `H P⁻ λ = Φ_nn[obs] P_ni λ_i + Φ_ni[obs] P_ii λ_i`, and
//! `H P⁻ Hᵀ = T_obs P T_obsᵀ + Q_obs`, `T_obs = [Φ_nn[obs] Φ_ni[obs]]`. An error term affine in
//! its input (all of the thesis's) enters `Φ_ni[obs]` through the triad's input moments
//! `Σ_j u_j,b G_j` (see `phi_ni_obs`), and candidates are scored in parallel (rayon), four at
//! a time in a structure-of-arrays kernel (`lanes`) that vectorizes. This is the same
//! discretization as [`crate::model::dynamics`]'s step transition, so the chosen score is
//! exactly what the filter then sees (a test).
//!
//! Files: this one holds the greedy designer ([`Greedy`], [`DesignedSlew`], the [`Designer`]
//! and [`DecidedProfile`] implementations); `basis` what a decision's candidates share and
//! how each term enters `Φ_ni[obs]`; `score` the two criteria's scores; `lanes` the four-wide
//! kernel; [`objective`] the public mission index any optimizer calls; [`orient`] the §3.3
//! orientation design.

use crate::filter::System;
use crate::filter::{
    run_decided_calibration, CalibrationRecord, DecidedProfile, DecisionContext, FilterConfig,
    FilterError, FilterObserver,
};
use crate::maneuver::AttitudeProfile;
use crate::model::measurement::Observation;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub mod adjoint;
pub mod floor;
pub mod objective;
pub mod optimized;
pub mod orient;
pub mod table;

mod basis;
mod lanes;
mod score;

use basis::{
    finish_phi_ni_obs, interval_basis, phi_ni_obs, term_plans, walk_steps, StepInputs, TermPlan,
};
use score::ScoreBasis;

use crate::maneuver::rate_history::{build_knots, knot_slots};
use crate::maneuver::{RateHistory, Reorientation};

/// How a designed slew scores a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SlewCriterion {
    /// Eq. 5.9: `Σ_k |H P⁻ λ_k|²`.
    Thesis,
    /// The one-step drop of `Σ_k λ_kᵀ P λ_k`.
    Exact,
}

/// How the greedy slew decides: the candidate grid and what it scores.
#[derive(Debug, Clone, PartialEq)]
pub struct Greedy {
    pub criterion: SlewCriterion,
    /// The mission's covectors (full state vectors; only their instrument parts are used).
    pub covectors: Vec<DVector<f64>>,
    /// Rate bound per axis (rad/s) and levels per axis of the candidate grid.
    pub limit_rad_s: f64,
    pub levels: usize,
}

/// What a designer calls after every objective evaluation (the caller's progress bar); a
/// `Break` stops the design ([`crate::filter::FilterError::Cancelled`]).
pub type EvaluationProgress = std::sync::Arc<dyn Fn() -> std::ops::ControlFlow<()> + Send + Sync>;

/// A maneuver designer: it designs a calibration's motion by running the covariance filter
/// (once, as the greedy slew decides while it runs, or many times, as an optimizer would) and
/// gives the run's record and the motion designed. `observer` sees the run whose record is
/// returned. A new designer is one type implementing this trait; a calibration kind returns
/// it ([`crate::scenario::CalibrationKind::designer`]).
pub trait Designer: Send {
    /// Design the motion, from the prior covariance `p0`.
    fn design(
        &mut self,
        system: &System,
        config: &FilterConfig,
        p0: DMatrix<f64>,
        observer: &mut dyn FilterObserver,
    ) -> Result<CalibrationRecord, FilterError>;
    /// The motion designed (after [`Designer::design`]).
    fn motion(&self) -> &RateHistory;
    /// What a designer reports besides its motion (an optimizer's starts and evaluations).
    fn design_summary(&self) -> Option<optimized::DesignSummary> {
        None
    }
    /// Tell `on_evaluation` after every objective evaluation of the design (an optimizer's
    /// progress; a designer that runs once ignores it).
    fn set_progress(&mut self, _on_evaluation: EvaluationProgress) {}
}

/// The greedy slew: a [`RateHistory`] whose next row is decided at t = 0 and after every fix.
#[derive(Debug, Clone)]
pub struct DesignedSlew {
    greedy: Greedy,
    /// Largest integration step of the filter (s), to score candidates on its grid.
    step_s: f64,
    /// The motion decided so far: rows at t = 0 and at every decision point.
    motion: RateHistory,
    /// The score of the chosen candidate at each greedy decision.
    scores: Vec<f64>,
}

impl DesignedSlew {
    /// A slew starting at rest in `c0_p_to_i` at t = 0.
    pub fn new(
        c0_p_to_i: Matrix3<f64>,
        greedy: Greedy,
        reorient: Option<Reorientation>,
        step_s: f64,
    ) -> Self {
        Self {
            greedy,
            step_s,
            motion: RateHistory::new(0.0, c0_p_to_i, Vector3::zeros(), reorient),
            scores: Vec::new(),
        }
    }

    /// The rate history `(t, ω_x, ω_y, ω_z)`: the rate at t = 0 and at every decision point.
    pub fn rate_history(&self) -> &[(f64, Vector3<f64>)] {
        self.motion.rows()
    }

    /// The motion decided so far.
    pub fn motion(&self) -> &RateHistory {
        &self.motion
    }

    /// The chosen candidate's score at each greedy decision.
    pub fn scores(&self) -> &[f64] {
        &self.scores
    }

    /// The candidate grid, in order: x slowest, z fastest.
    pub fn candidate_grid(limit: f64, levels: usize) -> Vec<Vector3<f64>> {
        let lv: Vec<f64> = if levels == 1 {
            vec![0.0]
        } else {
            (0..levels)
                .map(|i| -limit + 2.0 * limit * i as f64 / (levels - 1) as f64)
                .collect()
        };
        let mut out = Vec::with_capacity(levels.pow(3));
        for &x in &lv {
            for &y in &lv {
                for &z in &lv {
                    out.push(Vector3::new(x, y, z));
                }
            }
        }
        out
    }
}

impl DesignedSlew {
    /// Score every candidate for the interval `[t0, t1]` from covariance `p`, for the
    /// measurement at `t1` of the navigation rows `row..row + 3` with noise `sigma` (pub for
    /// tests).
    #[allow(clippy::too_many_arguments)]
    pub fn score_candidates(
        &self,
        system: &System,
        p: &DMatrix<f64>,
        t1: f64,
        (row, sigma): (usize, f64),
        candidates: &[Vector3<f64>],
        criterion: SlewCriterion,
        covectors: &[DVector<f64>],
    ) -> Vec<f64> {
        let (t0, c_start, w_start) = self.motion.end();
        let events = self.motion.events(t1 + 1.0);
        let basis = interval_basis(system, t0, t1, &events, self.step_s, row);
        let r = system.model.layout().instrument_range();
        let lam_i: Vec<DVector<f64>> = covectors
            .iter()
            .map(|l| l.rows(r.start, r.len()).into_owned())
            .collect();
        let sb = ScoreBasis::new(p, &basis.phi_nn, &basis.q_nn, &lam_i, row, sigma);
        let plans = term_plans(system);
        let slots = knot_slots(t0, t1, self.motion.reorientations());
        let scalar = |w: &Vector3<f64>| {
            let mut knots = Vec::with_capacity(slots.len());
            build_knots(&slots, t0, t1, c_start, w_start, w, &mut knots);
            sb.score(criterion, &phi_ni_obs(system, &basis, &plans, &knots))
        };
        // The affine terms' moments from the batched kernel, lanes::L candidates per call (the
        // last batch padded with copies of its last candidate); a term that is not affine is
        // summed per step on each candidate's own motion.
        let general = plans.iter().any(|p| matches!(p, TermPlan::General));
        let iv = lanes::Interval {
            basis: &basis,
            slots: &slots,
            t0,
            t1,
            c_start,
            w_start,
        };
        candidates
            .par_chunks(lanes::L)
            .flat_map_iter(|chunk| {
                let batch: [Vector3<f64>; lanes::L] =
                    std::array::from_fn(|l| chunk[l.min(chunk.len() - 1)]);
                let scores: Vec<f64> = match lanes::moments(&iv, &batch) {
                    Some(m) => m
                        .iter()
                        .zip(chunk)
                        .map(|(m, w)| {
                            let steps = general.then(|| {
                                let mut knots = Vec::with_capacity(slots.len());
                                build_knots(&slots, t0, t1, c_start, w_start, w, &mut knots);
                                let mut steps = StepInputs::with_capacity(basis.steps.len());
                                walk_steps(&basis, &knots, None, Some(&mut steps));
                                steps
                            });
                            let phi = finish_phi_ni_obs(system, &plans, m, |term, acc| {
                                steps
                                    .as_ref()
                                    .expect("kept for general terms")
                                    .add(term, acc)
                            });
                            sb.score(criterion, &phi)
                        })
                        .collect(),
                    None => chunk.iter().map(scalar).collect(),
                };
                scores
            })
            .collect()
    }
}

/// Index of the best candidate: the largest score; among scores within 1e-12 (relative) of
/// it, the one nearest the current rate, then the first.
pub fn pick(scores: &[f64], candidates: &[Vector3<f64>], current: &Vector3<f64>) -> usize {
    let best = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tol = 1e-12 * best.abs();
    let mut chosen = None::<(usize, f64)>;
    for (i, (s, c)) in scores.iter().zip(candidates).enumerate() {
        if *s >= best - tol {
            let d = (c - current).norm();
            match chosen {
                Some((_, dc)) if d >= dc - 1e-15 => {}
                _ => chosen = Some((i, d)),
            }
        }
    }
    chosen.map(|c| c.0).unwrap_or(0)
}

impl Designer for DesignedSlew {
    fn design(
        &mut self,
        system: &System,
        config: &FilterConfig,
        p0: DMatrix<f64>,
        observer: &mut dyn FilterObserver,
    ) -> Result<CalibrationRecord, FilterError> {
        if let Some(t) = system.model.terms().iter().find(|t| t.term.dim() != 3) {
            return Err(FilterError::Config(format!(
                "the greedy slew scores three-state error terms; `{}` has {}",
                t.term.block_name(),
                t.term.dim()
            )));
        }
        run_decided_calibration(system, self, config, p0, observer)
    }

    fn motion(&self) -> &RateHistory {
        &self.motion
    }
}

impl DecidedProfile for DesignedSlew {
    fn decides_in_parallel(&self) -> bool {
        true
    }

    fn profile(&self) -> &dyn AttitudeProfile {
        &self.motion
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>) -> Result<(), FilterError> {
        let (Some(t1), Some(meas)) = (ctx.next_t_s, ctx.next_measurement) else {
            // After the last measurement the rate is held.
            self.motion.hold();
            return Ok(());
        };
        let Observation::NavBlock { row } = meas.observation() else {
            return Err(FilterError::Config(format!(
                "the greedy slew scores measurements of one navigation block; `{}` at t = {t1} s has a general H",
                meas.kind()
            )));
        };
        let g = &self.greedy;
        let cands = Self::candidate_grid(g.limit_rad_s, g.levels);
        let scores = self.score_candidates(
            ctx.system,
            ctx.p,
            t1,
            (row, meas.sigma()),
            &cands,
            g.criterion,
            &g.covectors,
        );
        let i = pick(&scores, &cands, self.motion.end().2);
        self.scores.push(scores[i]);
        self.motion.ramp_to(t1, cands[i]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maneuver::SwitchKind;
    use crate::model::instrument::Triad;
    use crate::model::state::nav;
    use nalgebra::Rotation3;

    /// The batched kernel against the scalar path (per-candidate knots, nalgebra products) on
    /// intervals with no reorientation, an ideal jump and a flown turn inside; and its AVX2
    /// build against the portable one, bit for bit.
    #[test]
    fn lanes_kernel_matches_the_scalar_path() {
        let scenario = crate::scenario::Scenario::default();
        let system = scenario.system().unwrap();
        let plans = term_plans(&system);
        let (t0, t1) = (0.1, 0.505);
        let c_start = Rotation3::new(Vector3::new(0.3, -0.2, 1.1)).into_inner();
        let w_start = Vector3::new(0.2, -0.3, 0.1);
        let batch = [
            Vector3::new(0.8, -0.8, 0.0),
            Vector3::zeros(),
            Vector3::new(-0.4, 0.8, 0.4),
            Vector3::new(0.8, 0.8, -0.8),
        ];
        for reorient in [
            None,
            Some(Reorientation {
                t_s: 0.3,
                rotation_p: Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
                kind: SwitchKind::Ideal,
                turn_s: 0.0,
            }),
            Some(Reorientation {
                t_s: 0.2,
                rotation_p: Vector3::new(0.0, 0.3, 0.0),
                kind: SwitchKind::Flown,
                turn_s: 0.2,
            }),
        ] {
            let events: Vec<f64> = match &reorient {
                Some(r) if r.kind == SwitchKind::Flown => vec![r.t_s, r.t_s + r.turn_s],
                Some(r) => vec![r.t_s],
                None => vec![],
            };
            let basis = interval_basis(
                &system,
                t0,
                t1,
                &events,
                scenario.calibration.step_s,
                nav::POSITION_ROW,
            );
            let slots = knot_slots(t0, t1, reorient.as_slice());
            let iv = lanes::Interval {
                basis: &basis,
                slots: &slots,
                t0,
                t1,
                c_start: &c_start,
                w_start: &w_start,
            };
            let fast = lanes::moments(&iv, &batch).expect("small knot angles");
            let portable = lanes::moments_portable(&iv, &batch).expect("small knot angles");
            for (l, w) in batch.iter().enumerate() {
                for (a, b) in fast[l].iter().flatten().zip(portable[l].iter().flatten()) {
                    assert_eq!(a, b, "AVX2 and portable builds differ");
                }
                let mut knots = Vec::new();
                build_knots(&slots, t0, t1, &c_start, &w_start, w, &mut knots);
                let scalar = phi_ni_obs(&system, &basis, &plans, &knots);
                let batched = finish_phi_ni_obs(&system, &plans, &fast[l], |_, _| {});
                let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let diff: Vec<f64> = scalar
                    .data
                    .iter()
                    .zip(&batched.data)
                    .map(|(a, b)| a - b)
                    .collect();
                let err = norm(&diff) / norm(&scalar.data);
                assert!(err < 1e-13, "{reorient:?} lane {l}: {err:e}");
            }
        }
    }

    /// A term that hides its affinity takes the per-step path; its scores equal those of the
    /// moment path for the same model.
    #[test]
    fn non_affine_terms_take_the_per_step_path_with_the_same_scores() {
        use crate::model::instrument::{
            term, ErrorModel, ErrorTerm, NavPrior, PriorDecl, SensorInput, THESIS_TERMS,
        };
        /// A term that keeps the default `is_affine_in_input` (false).
        #[derive(Debug)]
        struct Opaque(Box<dyn ErrorTerm>);
        impl ErrorTerm for Opaque {
            fn triad(&self) -> Triad {
                self.0.triad()
            }
            fn kind(&self) -> &'static str {
                self.0.kind()
            }
            fn unit(&self) -> &'static str {
                self.0.unit()
            }
            fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
                self.0.jacobian_into(input, out)
            }
            fn sensitivity(&self, input: &SensorInput) -> Matrix3<f64> {
                self.0.sensitivity(input)
            }
            fn prior(&self) -> PriorDecl {
                self.0.prior()
            }
        }
        let scenario = crate::scenario::Scenario::default();
        let affine = scenario.system().unwrap();
        let mut opaque = scenario.system().unwrap();
        // The thesis's model, with both scale factors hidden behind `Opaque`.
        let terms = THESIS_TERMS
            .iter()
            .map(|name| {
                let t = term(name).unwrap();
                let sigma = vec![t.prior().default; 3];
                let t: Box<dyn ErrorTerm> = if t.kind() == "scale_factor" {
                    Box::new(Opaque(t))
                } else {
                    t
                };
                (t, sigma)
            })
            .collect();
        opaque.model = ErrorModel::new(NavPrior::THESIS, terms).unwrap();
        assert_eq!(
            opaque.model.layout().state_names(),
            affine.model.layout().state_names()
        );
        assert!(matches!(term_plans(&opaque)[1], TermPlan::General));
        let p0 = crate::filter::prior_covariance(&affine);
        let n = p0.nrows();
        let lam = vec![DVector::from_fn(n, |i, _| {
            ((i * 7 % 11) as f64 - 5.0) * 1e3
        })];
        let slew = DesignedSlew::new(
            Matrix3::identity(),
            Greedy {
                criterion: SlewCriterion::Thesis,
                covectors: Vec::new(),
                limit_rad_s: 0.8,
                levels: 3,
            },
            None,
            0.01,
        );
        let cands = DesignedSlew::candidate_grid(0.8, 3);
        for criterion in [SlewCriterion::Thesis, SlewCriterion::Exact] {
            let fix = (nav::POSITION_ROW, 1e-3);
            let a = slew.score_candidates(&affine, &p0, 0.405, fix, &cands, criterion, &lam);
            let o = slew.score_candidates(&opaque, &p0, 0.405, fix, &cands, criterion, &lam);
            for (x, y) in a.iter().zip(&o) {
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs().max(1e-300),
                    "{criterion:?}: {x} {y}"
                );
            }
        }
    }

    #[test]
    fn candidate_grid_and_tie_rule() {
        let g = DesignedSlew::candidate_grid(0.8, 5);
        assert_eq!(g.len(), 125);
        assert_eq!(g[0], Vector3::new(-0.8, -0.8, -0.8));
        assert_eq!(g[62], Vector3::zeros());
        // Equal scores: the one nearest the current rate wins, then the first.
        let scores = vec![1.0; 125];
        assert_eq!(pick(&scores, &g, &Vector3::zeros()), 62);
        assert_eq!(pick(&scores, &g, &Vector3::new(0.8, 0.8, 0.8)), 124);
        let mut s2 = vec![0.0; 125];
        s2[3] = 2.0;
        s2[7] = 2.0;
        assert_eq!(pick(&s2, &g, &g[7]), 7);
        // g[7] = (−0.8, −0.4, 0) is nearer (5, 5, 5) than g[3] = (−0.8, −0.8, 0.4).
        assert_eq!(pick(&s2, &g, &Vector3::new(5.0, 5.0, 5.0)), 7);
        // Equidistant from the current rate: the first in order.
        let mut s3 = vec![0.0; 125];
        s3[61] = 1.0;
        s3[63] = 1.0;
        assert_eq!(pick(&s3, &g, &Vector3::zeros()), 61);
    }
}
