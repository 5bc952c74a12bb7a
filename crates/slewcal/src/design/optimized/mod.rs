//! The globally optimized slew (issue 13): the body rate at knots (linear ramps between them,
//! a [`RateHistory`]) chosen to minimize the mission index at the end of the calibration, by
//! bounded quasi-Newton descent from several starts, with the exact gradient of
//! [`super::adjoint`].
//!
//! **Problem.** Knot rates `ω_k` at the knot times (default: t = 0 and every fix), each axis
//! within `±rate_limit_rad_s`, consecutive knots at most `accel_limit_rad_s2 · Δt` apart per
//! axis, and the rotation vectors `r_j` (free) of ideal reorientations `C ← C exp([r_j×])` at
//! given times (none for flown motion only). The objective is `Σ_m w_m ln J_m` over the
//! missions designed for (one, or all of them for a joint design),
//! `J_m = Σ_k λ_kᵀ P_N,ii λ_k` of mission m's covectors; its gradient with respect to both
//! kinds of variable is [`Tape::motion_gradient`]. The caller's starts turn 90° about
//! platform x, y, z, x, … at the reorientations; a random start turns at random.
//!
//! **Method.** The rate bound by the transform `ω = L tanh(y)` (y free); the acceleration limit
//! by the penalty `μ Σ max(0, |Δω| − A Δt)²` (μ = [`ACCEL_PENALTY`] per (rad/s)², against an
//! objective of order 1 per e-fold of the index), and a final repair that moves each knot
//! into the band its predecessor allows (then the index is evaluated again, so what is
//! reported is what the motion gives). argmin's L-BFGS (More–Thuente line search) descends
//! from each start: the caller's (the greedy slew, the baseball stitch, …) and seeded random
//! ones; the starts run in parallel (rayon), each deterministic, and the best is kept (ties:
//! the first start), so the result depends on the seed only, not on the threads.
//!
//! **Jump times.** The reorientations sit at knots (the objective is not differentiable in a
//! jump's time across the knot grid), so their times are searched on it: after the starts,
//! each jump of the best motion in turn is tried one knot earlier and one later, each trial
//! scored by a short descent ([`SHIFT_ITERS`] iterations) from the best motion; it moves to
//! the better if that lowers the objective, and is then tried one knot further the same way
//! (a pattern search, `shifted_times`, between its neighbours); then the rates and rotations
//! descend again from the best with the new times. A round that moves no jump, or whose
//! descent does not improve, ends the search (at most `time_rounds` rounds).

use super::adjoint::Tape;
use crate::filter::{FilterConfig, FilterError, System};
use crate::maneuver::RateHistory;
use crate::mission::MissCovectors;
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

mod designer;
mod times;

pub use designer::{dwell_start, DesignSummary, OptimizedSlew, SlewSettings};
pub use times::SHIFT_ITERS;

/// The acceleration-limit penalty weight (per (rad/s)² of excess).
pub const ACCEL_PENALTY: f64 = 1e3;

/// Largest |tanh y| a start is mapped to (a start on the bound would have no gradient).
const START_LIMIT: f64 = 0.98;

/// The design's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimizeSettings {
    /// Bound of each body-rate axis (rad/s).
    pub rate_limit_rad_s: f64,
    /// Bound of each axis's angular acceleration between knots (rad/s²).
    pub accel_limit_rad_s2: f64,
    /// The knot times (s), increasing, the first 0.
    pub knot_times_s: Vec<f64>,
    /// The times (s) of the ideal reorientations, whose rotation vectors are design
    /// variables too (empty: flown motion only).
    pub reorient_times_s: Vec<f64>,
    /// Seeded random starts besides the caller's.
    pub random_starts: usize,
    pub seed: u64,
    /// L-BFGS iterations per start.
    pub max_iters: u64,
    /// Rounds of the jump-time search after the starts (0: the jumps stay at their times).
    pub time_rounds: usize,
}

/// One mission designed for: its covectors (full state vectors, the downrange and crossrange
/// of its design form; only their instrument parts count) and its weight.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignMission {
    pub name: String,
    pub covectors: Vec<DVector<f64>>,
    pub weight: f64,
}

impl DesignMission {
    /// Mission `name` with the downrange and crossrange covectors of `c`.
    pub fn of(name: &str, c: &MissCovectors, weight: f64) -> Self {
        Self {
            name: name.to_string(),
            covectors: vec![c.downrange_t0.clone(), c.crossrange_t0.clone()],
            weight,
        }
    }

    /// `Λ = Σ_k λ_k λ_kᵀ` on the instrument block (n × n).
    fn weight_matrix(&self, system: &System) -> DMatrix<f64> {
        let v: Vec<&DVector<f64>> = self.covectors.iter().collect();
        super::adjoint::covector_weight(system, &v)
    }
}

/// How one start went.
#[derive(Debug, Clone, PartialEq)]
pub struct StartOutcome {
    pub label: String,
    /// The objective `Σ w ln J` at the start and at the end.
    pub initial_objective: f64,
    pub final_objective: f64,
    pub iterations: u64,
    /// Objective and gradient evaluations (each one forward and one adjoint pass).
    pub evaluations: usize,
    /// Why the descent stopped early, if an evaluation failed: the line search stepped to a
    /// motion whose covariance lost positive definiteness in double precision, and the best
    /// point evaluated before it is kept. A start whose own first evaluation fails is kept
    /// with infinite objectives (it cannot win).
    pub stopped: Option<String>,
}

/// The design found.
#[derive(Debug, Clone)]
pub struct OptimizedDesign {
    pub motion: RateHistory,
    /// The knot rates (rad/s), at the settings' knot times.
    pub knot_rates: Vec<Vector3<f64>>,
    /// The ideal reorientations (rotation vectors in platform axes), at the settings' times.
    pub reorientations: Vec<crate::maneuver::Reorientation>,
    /// Each mission's index (m²) of the repaired motion, in the missions' order.
    pub index_m2: Vec<f64>,
    /// Every start, in order; `best` indexes it.
    pub starts: Vec<StartOutcome>,
    pub best: usize,
    /// Each round of the jump-time search that moved a jump: its descent from the best.
    pub time_rounds: Vec<StartOutcome>,
    /// Evaluations of the short descents that scored the jump-time trials.
    pub time_trial_evaluations: usize,
}

impl OptimizedDesign {
    /// Evaluations over all starts and jump-time rounds.
    pub fn evaluations(&self) -> usize {
        self.starts
            .iter()
            .chain(&self.time_rounds)
            .map(|s| s.evaluations)
            .sum::<usize>()
            + self.time_trial_evaluations
    }
}

/// One evaluation kept: the free parameters, the cost and its gradient.
struct Evaluation {
    y: Vec<f64>,
    cost: f64,
    gradient: Vec<f64>,
}

/// The objective at some knot rates: `Σ w ln J`, each mission's J, and (if asked) the
/// gradient with respect to the rates.
struct ObjectiveValue {
    cost: f64,
    index_m2: Vec<f64>,
    gradient: Vec<Vector3<f64>>,
    /// With respect to the reorientations' rotation vectors.
    gradient_rotations: Vec<Vector3<f64>>,
}

/// A start: its label, knot rates at the settings' knot times and, if it has them, the
/// rotation vectors of its reorientations at the settings' times (without them, a start turns
/// 90° about platform x, y, z, x, … at the reorientations).
#[derive(Debug, Clone, PartialEq)]
pub struct SlewStart {
    pub label: String,
    pub rates: Vec<Vector3<f64>>,
    pub rotations: Option<Vec<Vector3<f64>>>,
}

impl SlewStart {
    /// A start of knot rates alone.
    pub fn rates(label: &str, rates: Vec<Vector3<f64>>) -> Self {
        Self {
            label: label.to_string(),
            rates,
            rotations: None,
        }
    }
}

/// A start as the search runs it: its label, knot rates and reorientation rotations.
struct Start {
    label: String,
    rates: Vec<Vector3<f64>>,
    rotations: Vec<Vector3<f64>>,
}

/// The best start's motion and indices.
struct Best {
    rates: Vec<Vector3<f64>>,
    rotations: Vec<Vector3<f64>>,
    index_m2: Vec<f64>,
}

/// What one start leaves: how it went, its repaired knot rates, its rotations and their
/// indices.
struct StartResult {
    outcome: StartOutcome,
    rates: Vec<Vector3<f64>>,
    rotations: Vec<Vector3<f64>>,
    index_m2: Vec<f64>,
}

/// The optimization problem: knot rates from free parameters, objective and gradient.
struct Problem<'a> {
    system: &'a System,
    config: &'a FilterConfig,
    p0: &'a DMatrix<f64>,
    c0_p_to_i: Matrix3<f64>,
    settings: OptimizeSettings,
    lambdas: Vec<(DMatrix<f64>, f64)>,
    /// The last evaluation: parameters, cost, gradient (argmin asks for both separately).
    cache: Mutex<Option<Evaluation>>,
    /// The lowest cost evaluated so far and its parameters (kept if a later evaluation fails).
    lowest: Mutex<Option<(f64, Vec<f64>)>>,
    evaluations: Mutex<usize>,
    /// Told at every evaluation; a `Break` sets `stop`.
    progress: &'a (dyn Fn() -> std::ops::ControlFlow<()> + Sync),
    /// Set once the progress asked the design to stop: every evaluation of every problem
    /// of the design fails with [`FilterError::Cancelled`] from then on.
    stop: &'a AtomicBool,
}

impl Problem<'_> {
    /// The free parameters of the rates: the first 3 × knots entries of y.
    fn rate_params(&self) -> usize {
        3 * self.settings.knot_times_s.len()
    }

    fn rates(&self, y: &[f64]) -> Vec<Vector3<f64>> {
        let l = self.settings.rate_limit_rad_s;
        y[..self.rate_params()]
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0].tanh(), c[1].tanh(), c[2].tanh()) * l)
            .collect()
    }

    /// The reorientations' rotation vectors: the rest of y (free).
    fn rotations(&self, y: &[f64]) -> Vec<Vector3<f64>> {
        y[self.rate_params()..]
            .chunks_exact(3)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect()
    }

    fn reorientations(&self, rotations: &[Vector3<f64>]) -> Vec<crate::maneuver::Reorientation> {
        self.settings
            .reorient_times_s
            .iter()
            .zip(rotations)
            .map(|(t, r)| crate::maneuver::Reorientation {
                t_s: *t,
                rotation_p: *r,
                kind: crate::maneuver::SwitchKind::Ideal,
                turn_s: 1.0,
            })
            .collect()
    }

    fn history(&self, rates: &[Vector3<f64>], rotations: &[Vector3<f64>]) -> RateHistory {
        let times = &self.settings.knot_times_s;
        let mut h = RateHistory::with_reorientations(
            0.0,
            self.c0_p_to_i,
            rates[0],
            self.reorientations(rotations),
        );
        for (t, w) in times.iter().zip(rates).skip(1) {
            h.ramp_to(*t, *w);
        }
        h.hold();
        h
    }

    /// `(Σ w ln J, J per mission)` of the motion and, if asked, the gradient with respect to
    /// the rates and the rotations.
    fn objective(
        &self,
        rates: &[Vector3<f64>],
        rotations: &[Vector3<f64>],
        with_gradient: bool,
    ) -> Result<ObjectiveValue, FilterError> {
        let history = self.history(rates, rotations);
        let tape = Tape::record(self.system, &history, self.config, self.p0.clone())?;
        let j: Vec<f64> = self.lambdas.iter().map(|(l, _)| tape.index(l)).collect();
        let cost: f64 = j
            .iter()
            .zip(&self.lambdas)
            .map(|(j, (_, w))| w * j.ln())
            .sum();
        let mut grad = vec![Vector3::zeros(); rates.len()];
        let mut grad_rot = vec![Vector3::zeros(); rotations.len()];
        if with_gradient {
            // ∇ Σ w ln J = ∇ tr((Σ (w/J) Λ) P).
            let mut lambda = DMatrix::zeros(self.p0.nrows(), self.p0.ncols());
            for ((l, w), jm) in self.lambdas.iter().zip(&j) {
                lambda += l * (w / jm);
            }
            let g = tape.motion_gradient(self.system, &history, &lambda);
            grad = g.rows;
            grad_rot = g.reorientations;
        }
        Ok(ObjectiveValue {
            cost,
            index_m2: j,
            gradient: grad,
            gradient_rotations: grad_rot,
        })
    }

    /// The cost (objective plus the acceleration penalty) and its gradient with respect to the
    /// free parameters y, counted and cached (argmin asks for the two separately).
    fn evaluate(&self, y: &[f64]) -> Result<(f64, Vec<f64>), FilterError> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(FilterError::Cancelled);
        }
        if let Some(e) = self.cache.lock().expect("not poisoned").as_ref() {
            if e.y.as_slice() == y {
                return Ok((e.cost, e.gradient.clone()));
            }
        }
        *self.evaluations.lock().expect("not poisoned") += 1;
        if (self.progress)().is_break() {
            self.stop.store(true, Ordering::Relaxed);
            return Err(FilterError::Cancelled);
        }
        let l = self.settings.rate_limit_rad_s;
        let rates = self.rates(y);
        let rotations = self.rotations(y);
        let value = self.objective(&rates, &rotations, true)?;
        let mut cost = value.cost;
        let mut grad_rates = value.gradient;
        // The acceleration penalty on consecutive knots.
        let times = &self.settings.knot_times_s;
        for k in 1..rates.len() {
            let band = self.settings.accel_limit_rad_s2 * (times[k] - times[k - 1]);
            for a in 0..3 {
                let d = rates[k][a] - rates[k - 1][a];
                let excess = d.abs() - band;
                if excess > 0.0 {
                    cost += ACCEL_PENALTY * excess * excess;
                    let g = 2.0 * ACCEL_PENALTY * excess * d.signum();
                    grad_rates[k][a] += g;
                    grad_rates[k - 1][a] -= g;
                }
            }
        }
        // Through ω = L tanh(y); the rotations are free.
        let nr = self.rate_params();
        let grad: Vec<f64> = y
            .iter()
            .enumerate()
            .map(|(i, yi)| {
                if i < nr {
                    let t = yi.tanh();
                    grad_rates[i / 3][i % 3] * l * (1.0 - t * t)
                } else {
                    value.gradient_rotations[(i - nr) / 3][(i - nr) % 3]
                }
            })
            .collect();
        {
            let mut lowest = self.lowest.lock().expect("not poisoned");
            if lowest.as_ref().is_none_or(|(c, _)| cost < *c) {
                *lowest = Some((cost, y.to_vec()));
            }
        }
        *self.cache.lock().expect("not poisoned") = Some(Evaluation {
            y: y.to_vec(),
            cost,
            gradient: grad.clone(),
        });
        Ok((cost, grad))
    }
}

impl CostFunction for &Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, y: &Self::Param) -> Result<f64, argmin::core::Error> {
        let (cost, _) = self.evaluate(y).map_err(argmin::core::Error::msg)?;
        Ok(cost)
    }
}

impl Gradient for &Problem<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, y: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        let (_, gradient) = self.evaluate(y).map_err(argmin::core::Error::msg)?;
        Ok(gradient)
    }
}

/// Move every knot into the band its predecessor allows (and the rate bound): a feasible
/// motion nearest, knot by knot, to the one given.
pub fn repair(rates: &mut [Vector3<f64>], settings: &OptimizeSettings) {
    let l = settings.rate_limit_rad_s;
    let times = &settings.knot_times_s;
    for k in 0..rates.len() {
        let prev = (k > 0).then(|| {
            let band = settings.accel_limit_rad_s2 * (times[k] - times[k - 1]);
            (rates[k - 1], band)
        });
        for (a, v) in rates[k].iter_mut().enumerate() {
            *v = v.clamp(-l, l);
            if let Some((p, band)) = prev {
                *v = v.clamp(p[a] - band, p[a] + band);
            }
        }
    }
}

/// Why a design failed.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    #[error(transparent)]
    Filter(#[from] FilterError),
    #[error("{0}")]
    Settings(String),
}

/// Design the slew: minimize `Σ_m w_m ln J_m` over the knot rates (and the reorientations'
/// rotations) from each of `starts` and the settings' random starts.
pub fn optimize_slew(
    system: &System,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    c0_p_to_i: Matrix3<f64>,
    missions: &[DesignMission],
    starts: &[SlewStart],
    settings: &OptimizeSettings,
) -> Result<OptimizedDesign, OptimizeError> {
    optimize_slew_with_progress(
        system,
        config,
        p0,
        c0_p_to_i,
        missions,
        starts,
        settings,
        &crate::progress::go_on,
    )
}

/// [`optimize_slew`], telling `progress` at every objective-and-gradient evaluation; a
/// `Break` stops the design (`OptimizeError::Filter(FilterError::Cancelled)`: descents
/// under way stop at their next evaluation, starts not begun are skipped).
#[allow(clippy::too_many_arguments)]
pub fn optimize_slew_with_progress(
    system: &System,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    c0_p_to_i: Matrix3<f64>,
    missions: &[DesignMission],
    starts: &[SlewStart],
    settings: &OptimizeSettings,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<OptimizedDesign, OptimizeError> {
    let k = settings.knot_times_s.len();
    if k < 2 || settings.knot_times_s[0] != 0.0 {
        return Err(OptimizeError::Settings(
            "at least two knot times, the first 0".into(),
        ));
    }
    if missions.is_empty() {
        return Err(OptimizeError::Settings("no mission to design for".into()));
    }
    let lambdas: Vec<(DMatrix<f64>, f64)> = missions
        .iter()
        .map(|m| (m.weight_matrix(system), m.weight))
        .collect();
    let stop = AtomicBool::new(false);
    let cancelled = || {
        stop.load(Ordering::Relaxed)
            .then_some(OptimizeError::Filter(FilterError::Cancelled))
    };
    // A problem with its own cache and count (one per start and per set of jump times,
    // sharing the system).
    let problem = |settings: &OptimizeSettings| Problem {
        system,
        config,
        p0: &p0,
        c0_p_to_i,
        settings: settings.clone(),
        lambdas: lambdas.clone(),
        cache: Mutex::new(None),
        lowest: Mutex::new(None),
        evaluations: Mutex::new(0),
        progress,
        stop: &stop,
    };
    let l = settings.rate_limit_rad_s;
    let nj = settings.reorient_times_s.len();
    // The caller's starts turn 90° about platform x, y, z, x, … at the reorientations.
    let quarter_turns: Vec<Vector3<f64>> = (0..nj)
        .map(|j| {
            let mut r = Vector3::zeros();
            r[j % 3] = std::f64::consts::FRAC_PI_2;
            r
        })
        .collect();
    let mut all: Vec<Start> = starts
        .iter()
        .map(|s| Start {
            label: s.label.clone(),
            rates: s.rates.clone(),
            rotations: s
                .rotations
                .clone()
                .filter(|r| r.len() == nj)
                .unwrap_or_else(|| quarter_turns.clone()),
        })
        .collect();
    for s in 0..settings.random_starts {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
        rng.set_stream(s as u64);
        let mut unit = || {
            Vector3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            )
        };
        let rates = (0..k).map(|_| unit() * (0.7 * l)).collect();
        let rotations = (0..nj).map(|_| unit() * 2.0).collect();
        all.push(Start {
            label: format!("random {}", s + 1),
            rates,
            rotations,
        });
    }
    let outcomes: Vec<Result<StartResult, OptimizeError>> = all
        .par_iter()
        .map(|start| descend(&problem(settings), start))
        .collect();
    if let Some(e) = cancelled() {
        return Err(e);
    }
    let mut starts_out: Vec<StartOutcome> = Vec::new();
    let mut best: Option<(usize, Best)> = None;
    let mut first_error = None;
    for (i, (o, start)) in outcomes.into_iter().zip(&all).enumerate() {
        let r = match o {
            Ok(r) => r,
            // A start whose own first evaluation fails: kept in the list, never the best.
            Err(OptimizeError::Filter(e)) if e.is_numerical() => {
                starts_out.push(StartOutcome {
                    label: start.label.clone(),
                    initial_objective: f64::INFINITY,
                    final_objective: f64::INFINITY,
                    iterations: 0,
                    evaluations: 1,
                    stopped: Some(format!("its first evaluation failed ({e})")),
                });
                first_error.get_or_insert(e);
                continue;
            }
            Err(e) => return Err(e),
        };
        let better = best
            .as_ref()
            .is_none_or(|(b, ..)| r.outcome.final_objective < starts_out[*b].final_objective);
        starts_out.push(r.outcome);
        if better {
            best = Some((
                i,
                Best {
                    rates: r.rates,
                    rotations: r.rotations,
                    index_m2: r.index_m2,
                },
            ));
        }
    }
    let Some((best_index, best)) = best else {
        return Err(match first_error {
            Some(e) => OptimizeError::Filter(e),
            None => OptimizeError::Settings("no start to descend from".into()),
        });
    };
    let best_cost = starts_out[best_index].final_objective;
    let searched = times::search_jump_times(&problem, settings, best, best_cost);
    if let Some(e) = cancelled() {
        return Err(e);
    }
    let searched = searched?;
    let best = searched.best;
    let times = searched.times;
    let Best {
        rates: knot_rates,
        rotations,
        index_m2,
    } = best;
    // The same rotations with angles in [0, π] (the design variables are free).
    let rotations: Vec<Vector3<f64>> = rotations.iter().map(principal_rotation).collect();
    let final_settings = OptimizeSettings {
        reorient_times_s: times,
        ..settings.clone()
    };
    let problem = problem(&final_settings);
    let motion = problem.history(&knot_rates, &rotations);
    Ok(OptimizedDesign {
        motion,
        knot_rates,
        reorientations: problem.reorientations(&rotations),
        index_m2,
        starts: starts_out,
        best: best_index,
        time_rounds: searched.rounds,
        time_trial_evaluations: searched.trial_evaluations,
    })
}

/// One start's descent: L-BFGS from its rates and rotations (repaired into the bounds first),
/// then the repair of the result and its objective evaluated again.
fn descend(own: &Problem<'_>, start: &Start) -> Result<StartResult, OptimizeError> {
    let settings = &own.settings;
    let k = settings.knot_times_s.len();
    let l = settings.rate_limit_rad_s;
    let mut rates0 = start.rates.clone();
    rates0.resize(k, *rates0.last().unwrap_or(&Vector3::zeros()));
    repair(&mut rates0, settings);
    let y0: Vec<f64> = rates0
        .iter()
        .flat_map(|w| (0..3).map(move |a| (w[a] / l).clamp(-START_LIMIT, START_LIMIT).atanh()))
        .chain(start.rotations.iter().flat_map(|r| r.iter().copied()))
        .collect();
    // Through the cache: L-BFGS's first evaluation, at y0, is this one (the repaired start
    // has no acceleration penalty, so this is its objective).
    let (initial, _) = own.evaluate(&y0)?;
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 10)
        .with_tolerance_cost(1e-10)
        .map_err(|e| OptimizeError::Settings(e.to_string()))?;
    let run = Executor::new(own, solver)
        .configure(|s| s.param(y0.clone()).max_iters(settings.max_iters))
        .run();
    let (best_y, iterations, stopped) = match run {
        Ok(res) => {
            let state = res.state();
            let y = state.get_best_param().cloned().unwrap_or(y0);
            (y, state.get_iter(), None)
        }
        // An evaluation failed mid-descent (see StartOutcome::stopped): the lowest point
        // evaluated before it (the start itself was evaluated above).
        Err(e) => {
            let lowest = own.lowest.lock().expect("not poisoned").take();
            let y = lowest.map_or(y0, |(_, y)| y);
            let n = *own.evaluations.lock().expect("not poisoned");
            let why =
                format!("stopped after {n} evaluations ({e}); the best point before that is kept");
            (y, 0, Some(why))
        }
    };
    if own.stop.load(Ordering::Relaxed) {
        return Err(FilterError::Cancelled.into());
    }
    let mut rates = own.rates(&best_y);
    repair(&mut rates, settings);
    let rotations = own.rotations(&best_y);
    let last = own.objective(&rates, &rotations, false)?;
    let evaluations = *own.evaluations.lock().expect("not poisoned");
    Ok(StartResult {
        outcome: StartOutcome {
            label: start.label.clone(),
            initial_objective: initial,
            final_objective: last.cost,
            iterations,
            evaluations,
            stopped,
        },
        rates,
        rotations,
        index_m2: last.index_m2,
    })
}

/// The rotation vector of the same rotation with its angle in [0, π].
pub fn principal_rotation(r: &Vector3<f64>) -> Vector3<f64> {
    nalgebra::Rotation3::new(*r).scaled_axis()
}
