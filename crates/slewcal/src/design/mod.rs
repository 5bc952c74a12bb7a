//! Designed slews: the greedy optimal slew of thesis §5.1 and §6.2 and its improved variant
//! (MODEL.md "Optimal slew", "Improved optimal slew"), and the motion they and a replayed rate
//! file share, [`RateHistory`].
//!
//! **Motion** ([`RateHistory`], in `history`). Between two decision points (t = 0 and every
//! fix) the body rate ramps linearly from the current rate to the chosen one,
//! `ω(s) = a + b s`. The attitude follows `Ċ = C[ω×]` exactly enough for a truth simulation:
//! the interval is cut into knots no more than [`KNOT_S`] apart, and from a knot the rotation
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
//! a time in a structure-of-arrays kernel (`lanes`) that vectorizes. This is the same discretization as [`crate::model::dynamics`]'s step
//! transition, so the chosen score is exactly what the filter then sees (a test).

use crate::filter::grid::breakpoints;

use crate::filter::System;
use crate::filter::{
    run_decided_calibration, CalibrationRecord, DecidedProfile, DecisionContext, FilterConfig,
    FilterError, FilterObserver,
};
use crate::maneuver::AttitudeProfile;
use crate::model::dynamics::{f_nn, Mat9};
use crate::model::instrument::Triad;
use crate::model::kinematics::AttitudeSample;
use crate::model::kinematics::{kinematics_of, Kinematics};
use crate::model::measurement::Observation;
use crate::model::state::{nav, NAV_DIM};
use crate::numerics::steps_in_span;
use nalgebra::{DMatrix, DVector, Matrix3, OMatrix, Vector3, U3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub mod objective;
pub mod orient;

mod lanes;

use crate::maneuver::rate_history::{build_knots, knot_slots, Knot};
use crate::maneuver::{RateHistory, Reorientation};

/// How a designed slew scores a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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

/// What every candidate of one decision shares: the filter's steps over the interval, the
/// reference motion at their midpoints, and the attitude-independent parts of Φ.
struct IntervalBasis {
    /// (midpoint, length) of each step.
    steps: Vec<(f64, f64)>,
    /// What every candidate shares at step j, with `G_j = Φ_nn(t₁, t_{j+1}) (I + F_nn,j Δt/2)
    /// Δt`: `G_j[obs, vel] C_I^E`, `−G_j[obs, att] C_I^E` and the specific force in I, so that
    /// a candidate's `C_P^I` finishes them.
    g_v_i: Vec<Matrix3<f64>>,
    g_a_i: Vec<Matrix3<f64>>,
    f_i: Vec<Vector3<f64>>,
    phi_nn: Mat9,
    q_nn: Mat9,
}

/// The basis of the interval `[t0, t1]` for a measurement of the navigation rows
/// `row..row + 3` at `t1`.
fn interval_basis(
    system: &System,
    t0: f64,
    t1: f64,
    events: &[f64],
    step_s: f64,
    row: usize,
) -> IntervalBasis {
    let grid = breakpoints(&[], events, t1);
    let mut steps = Vec::new();
    let mut t = t0;
    for bp in grid.iter().map(|g| g.t_s).filter(|bp| *bp > t0 + 1e-9) {
        let n = steps_in_span(bp - t, step_s);
        let h = (bp - t) / n as f64;
        for i in 0..n {
            steps.push((t + (i as f64 + 0.5) * h, h));
        }
        t = bp;
    }
    let level = AttitudeSample {
        c_p_to_i: Matrix3::identity(),
        omega_ip_p: Vector3::zeros(),
    };
    let kin: Vec<Kinematics> = steps
        .iter()
        .map(|&(tm, _)| kinematics_of(&system.earth, tm, &system.fixture.sample(tm), &level))
        .collect();
    let c_i_to_e: Vec<Matrix3<f64>> = steps
        .iter()
        .map(|&(tm, _)| system.earth.c_i_to_e(tm))
        .collect();
    // Backward: M = Φ_nn(t₁, t_{j+1}); G_j = M (I + F Δt/2) Δt; M ← M A_j.
    let mut m = Mat9::identity();
    let mut q = Mat9::zeros();
    let mut g_obs = vec![OMatrix::<f64, U3, nalgebra::U9>::zeros(); steps.len()];
    for j in (0..steps.len()).rev() {
        let (_, h) = steps[j];
        let f = f_nn(&system.earth, &kin[j].x_e, &kin[j].f_e);
        let fdt = f * h;
        let a = Mat9::identity() + fdt + fdt * fdt * 0.5;
        let half = (Mat9::identity() + fdt * 0.5) * h;
        g_obs[j] = (m * half).fixed_rows::<3>(row).into_owned();
        q += m * system.noise.q_nn(h) * m.transpose();
        m *= a;
    }
    let g_v_i = (0..steps.len())
        .map(|j| g_obs[j].fixed_columns::<3>(nav::VELOCITY_ROW) * c_i_to_e[j])
        .collect();
    let g_a_i = (0..steps.len())
        .map(|j| -(g_obs[j].fixed_columns::<3>(nav::ATTITUDE_ROW) * c_i_to_e[j]))
        .collect();
    let f_i = (0..steps.len())
        .map(|j| c_i_to_e[j].transpose() * kin[j].f_e)
        .collect();
    IntervalBasis {
        steps,
        g_v_i,
        g_a_i,
        f_i,
        phi_nn: m,
        q_nn: q,
    }
}

/// How each instrument term enters `Φ_ni[obs]`: an affine term (all of the thesis's) is
/// finished from the triad's input moments, any other by its own per-step products.
enum TermPlan {
    /// The non-zero entries `(b, r, c, S_b[r, c])` of the term's `[S₀, S_x, S_y, S_z]`, so
    /// that `Σ_b M_b S_b` costs one column update per entry (3 for a bias or scale factor, 6
    /// for a misalignment or non-orthogonality, instead of four 3×3 products).
    Affine(Vec<(usize, usize, usize, f64)>),
    General,
}

fn term_plans(system: &System) -> Vec<TermPlan> {
    system
        .model
        .terms()
        .iter()
        .map(|t| match t.term.affine_sensitivity() {
            Some(s) => {
                let mut entries = Vec::new();
                for (b, sb) in s.iter().enumerate() {
                    for c in 0..3 {
                        for r in 0..3 {
                            if sb[(r, c)] != 0.0 {
                                entries.push((b, r, c, sb[(r, c)]));
                            }
                        }
                    }
                }
                TermPlan::Affine(entries)
            }
            None => TermPlan::General,
        })
        .collect()
}

/// The input moments of both triads over an interval, `[triad][b]` with triad 0 the
/// accelerometer (u = f) and 1 the gyro (u = ω): `M₀ = Σ_j G_j`, `M_b = Σ_j u_j,b G_j`.
type Moments = [[Matrix3<f64>; 4]; 2];

/// `Φ_ni[obs]` (3 × n_i) over the interval for the motion given by `knots`.
///
/// Per step j the position rows of `G_j F_ni,j` are `G_v,j ∂δ_a/∂θ(f_j)` for an accelerometer
/// term and `G_a,j ∂δ_g/∂θ(ω_j)` for a gyro term, with `G_v,j = G_j[obs, vel] C_P^E` and
/// `G_a,j = −G_j[obs, att] C_P^E`. For an affine term, `S(u) = S₀ + Σ_b u_b S_b`, the sum over
/// the steps is `M₀ S₀ + Σ_b M_b S_b` ([`Moments`]): four 3×3 accumulations per triad per
/// step, whatever the number of terms. (The batched kernel of [`lanes`] computes the same
/// moments for several candidates at once.)
fn phi_ni_obs(
    system: &System,
    basis: &IntervalBasis,
    plans: &[TermPlan],
    knots: &[Knot],
) -> ObsRows {
    let general = plans.iter().any(|p| matches!(p, TermPlan::General));
    let mut moments: Moments = [[Matrix3::zeros(); 4]; 2];
    let mut steps = general.then(|| StepInputs::with_capacity(basis.steps.len()));
    walk_steps(basis, knots, Some(&mut moments), steps.as_mut());
    finish_phi_ni_obs(system, plans, &moments, |term, acc| {
        steps
            .as_ref()
            .expect("kept for general terms")
            .add(term, acc)
    })
}

/// What a term that is not affine in its input needs of a candidate's motion at every step:
/// `G_v,j`, `G_a,j` and the inputs.
struct StepInputs {
    g_v: Vec<Matrix3<f64>>,
    g_a: Vec<Matrix3<f64>>,
    inputs: Vec<crate::model::instrument::SensorInput>,
}

impl StepInputs {
    fn with_capacity(n: usize) -> Self {
        Self {
            g_v: Vec::with_capacity(n),
            g_a: Vec::with_capacity(n),
            inputs: Vec::with_capacity(n),
        }
    }

    /// `acc += Σ_j G_j ∂δ/∂θ(u_j)` of `term` (its triad's `G`).
    fn add(&self, term: &dyn crate::model::instrument::ErrorTerm, acc: &mut Matrix3<f64>) {
        let g = match term.triad() {
            Triad::Accel => &self.g_v,
            Triad::Gyro => &self.g_a,
        };
        term.add_left_products(g, &self.inputs, acc);
    }
}

/// Walk the steps of the interval on the motion `knots`: the affine terms' input moments
/// into `moments`, and for the general terms the per-step `G` and inputs into `steps`.
fn walk_steps(
    basis: &IntervalBasis,
    knots: &[Knot],
    mut moments: Option<&mut Moments>,
    mut steps: Option<&mut StepInputs>,
) {
    let mut k = 0;
    for (j, &(tm, _)) in basis.steps.iter().enumerate() {
        while k + 1 < knots.len() && knots[k + 1].t0 <= tm {
            k += 1;
        }
        let att = knots[k].sample(tm);
        let c = &att.c_p_to_i;
        let f_p = c.tr_mul(&basis.f_i[j]);
        let gv = basis.g_v_i[j] * c;
        let ga = basis.g_a_i[j] * c;
        if let Some(moments) = moments.as_deref_mut() {
            for (m, (g, u)) in moments
                .iter_mut()
                .zip([(&gv, &f_p), (&ga, &att.omega_ip_p)])
            {
                m[0] += g;
                m[1] += g * u.x;
                m[2] += g * u.y;
                m[3] += g * u.z;
            }
        }
        if let Some(steps) = steps.as_deref_mut() {
            steps.inputs.push(crate::model::instrument::SensorInput {
                omega_ip_p: att.omega_ip_p,
                f_p,
            });
            steps.g_v.push(gv);
            steps.g_a.push(ga);
        }
    }
}

/// `Φ_ni[obs]` (3 × n_i), its three rows contiguous (what the scores read).
#[derive(Debug, Clone, PartialEq)]
struct ObsRows {
    ni: usize,
    data: Vec<f64>,
}

impl ObsRows {
    fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.ni..(i + 1) * self.ni]
    }
}

/// `Φ_ni[obs]` from the moments; a non-affine term is summed by `general`.
fn finish_phi_ni_obs(
    system: &System,
    plans: &[TermPlan],
    moments: &Moments,
    mut general: impl FnMut(&dyn crate::model::instrument::ErrorTerm, &mut Matrix3<f64>),
) -> ObsRows {
    let ni = system.model.layout().instrument_dim();
    let mut out = ObsRows {
        ni,
        data: vec![0.0; 3 * ni],
    };
    for (t, plan) in system.model.terms().iter().zip(plans) {
        let m = match t.term.triad() {
            Triad::Accel => &moments[0],
            Triad::Gyro => &moments[1],
        };
        let col0 = t.range.start - NAV_DIM;
        match plan {
            TermPlan::Affine(entries) => {
                // (M_b S_b)[:, c] += S_b[r, c] M_b[:, r].
                for &(b, r, c, v) in entries {
                    for i in 0..3 {
                        out.data[i * ni + col0 + c] += v * m[b][(i, r)];
                    }
                }
            }
            TermPlan::General => {
                let mut acc = Matrix3::zeros();
                general(t.term.as_ref(), &mut acc);
                for i in 0..3 {
                    for c in 0..3 {
                        out.data[i * ni + col0 + c] = acc[(i, c)];
                    }
                }
            }
        }
    }
    out
}

/// What the scores of one decision share: with `T_obs = [Φ_nn[obs] Φ_ni[obs]]`,
/// `H P⁻ λ = u + Φ_ni[obs] w` (`u = Φ_nn[obs] P_ni λ_i`, `w = P_ii λ_i`; Q λ = 0 since Q
/// lives on the navigation states) and `H P⁻ Hᵀ = A + B Φ_ni[obs]ᵀ + (B Φ_ni[obs]ᵀ)ᵀ +
/// Φ_ni[obs] P_ii Φ_ni[obs]ᵀ + Q_obs` (`A = Φ_nn[obs] P_nn Φ_nn[obs]ᵀ`, `B = Φ_nn[obs] P_ni`).
struct ScoreBasis {
    u: Vec<Vector3<f64>>,
    w: Vec<DVector<f64>>,
    a_plus_q_r: Matrix3<f64>,
    /// The rows of B, contiguous.
    b_rows: [Vec<f64>; 3],
    p_ii: DMatrix<f64>,
}

impl ScoreBasis {
    fn new(
        p: &DMatrix<f64>,
        phi_nn: &Mat9,
        q_nn: &Mat9,
        lam_i: &[DVector<f64>],
        row: usize,
        sigma: f64,
    ) -> Self {
        let n = p.nrows();
        let ni = n - NAV_DIM;
        let f_obs = DMatrix::from_fn(3, NAV_DIM, |i, j| phi_nn[(row + i, j)]);
        let p_nn = p.view((0, 0), (NAV_DIM, NAV_DIM));
        let p_ni = p.view((0, NAV_DIM), (NAV_DIM, ni));
        let p_ii = p.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
        let b = &f_obs * p_ni;
        let a = &f_obs * p_nn * f_obs.transpose();
        let q_obs = q_nn.fixed_view::<3, 3>(row, row);
        let a_plus_q_r = Matrix3::from_fn(|i, j| a[(i, j)] + q_obs[(i, j)])
            + Matrix3::identity() * sigma * sigma;
        let u = lam_i
            .iter()
            .map(|l| {
                let v = &b * l;
                Vector3::new(v[0], v[1], v[2])
            })
            .collect();
        let w = lam_i.iter().map(|l| &p_ii * l).collect();
        Self {
            u,
            w,
            a_plus_q_r,
            b_rows: std::array::from_fn(|i| b.row(i).iter().copied().collect()),
            p_ii,
        }
    }

    /// The criterion for one candidate's `Φ_ni[obs]` (a few hundred multiply-adds).
    fn score(&self, criterion: SlewCriterion, phi: &ObsRows) -> f64 {
        fn dot(a: &[f64], b: &[f64]) -> f64 {
            a.iter().zip(b).map(|(x, y)| x * y).sum()
        }
        let rows: [&[f64]; 3] = std::array::from_fn(|i| phi.row(i));
        let hp: Vec<Vector3<f64>> = self
            .u
            .iter()
            .zip(&self.w)
            .map(|(u, w)| {
                let w = w.as_slice();
                u + Vector3::new(dot(rows[0], w), dot(rows[1], w), dot(rows[2], w))
            })
            .collect();
        match criterion {
            SlewCriterion::Thesis => hp.iter().map(|v| v.norm_squared()).sum(),
            SlewCriterion::Exact => {
                let y = rows_times_symmetric(rows, self.p_ii.as_slice());
                let b_rows = &self.b_rows;
                let s = self.a_plus_q_r
                    + Matrix3::from_fn(|i, j| {
                        dot(&b_rows[i], rows[j]) + dot(&b_rows[j], rows[i]) + dot(&y[i], rows[j])
                    });
                let s_inv = s.try_inverse().unwrap_or_else(Matrix3::zeros);
                hp.iter().map(|v| v.dot(&(s_inv * v))).sum()
            }
        }
    }
}

/// `Y = R P` for the three rows `R` and a symmetric `P` (column-major, n × n): row i of Y is
/// `Σ_d R[i, d] P[d, :]` (P's rows are its contiguous columns), as axpys; compiled for AVX2
/// where the CPU has it (no FMA: the same result either way).
fn rows_times_symmetric(rows: [&[f64]; 3], p: &[f64]) -> [Vec<f64>; 3] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, the only feature this build is compiled for.
        return unsafe { rows_times_symmetric_avx2(rows, p) };
    }
    rows_times_symmetric_body(rows, p)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn rows_times_symmetric_avx2(rows: [&[f64]; 3], p: &[f64]) -> [Vec<f64>; 3] {
    rows_times_symmetric_body(rows, p)
}

#[inline(always)]
fn rows_times_symmetric_body(rows: [&[f64]; 3], p: &[f64]) -> [Vec<f64>; 3] {
    // Plain loops (no closures), so that all of it is compiled with the caller's features.
    let n = rows[0].len();
    let mut y = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for (yi, r) in y.iter_mut().zip(rows) {
        for (col, &x) in p.chunks_exact(n).zip(r) {
            for (acc, pv) in yi.iter_mut().zip(col) {
                *acc += x * pv;
            }
        }
    }
    y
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
        let slots = knot_slots(t0, t1, self.motion.reorientation());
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
            let slots = knot_slots(t0, t1, reorient.as_ref());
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
                let sigma = [t.prior().default; 3];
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
