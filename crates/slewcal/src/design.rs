//! Designed slews: the greedy optimal slew of thesis §5.1 and §6.2, its improved variant, and
//! the replay of a designed rate history (MODEL.md "Optimal slew", "Improved optimal slew").
//!
//! **Motion.** Between two decision points (t = 0 and every fix) the body rate ramps linearly
//! from the current rate to the chosen one, `ω(s) = a + b s`. The attitude follows
//! `Ċ = C[ω×]` exactly enough for a truth simulation: the interval is cut into knots no more
//! than [`KNOT_S`] apart, and from a knot the rotation is the fourth-order Magnus expansion of
//! a linear rate, `C(s) = C_knot exp([(a s + b s²/2 + (s³/12) a×b)×])` (the third term's
//! error is O(s⁵|a|²|b|), below 1e-8 rad per interval at the thesis's rates).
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
//! navigation states, `H P⁻ λ = Φ_nn[pos] P_ni λ_i + Φ_ni[pos] P_ii λ_i`, and
//! `H P⁻ Hᵀ = T_pos P T_posᵀ + Q_pos`, `T_pos = [Φ_nn[pos] Φ_ni[pos]]`. Candidates are scored
//! in parallel (rayon). This is the same discretization as [`crate::dynamics`]'s step
//! transition, so the chosen score is exactly what the filter then sees (a test).

use crate::attitude::{AttitudeProfile, AttitudeSample, DecisionContext, SwitchKind};
use crate::dynamics::{f_nn, kinematics_of, Kinematics, Mat9, System};
use crate::filter::{breakpoints, steps_in_span};
use crate::instrument::Triad;
use crate::state::{nav, NAV_DIM};
use nalgebra::{DMatrix, DVector, Matrix3, OMatrix, Rotation3, Vector3, U3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Largest spacing of the attitude knots of a ramp (s).
pub const KNOT_S: f64 = 0.025;

/// The Magnus rotation vector of a linear body rate `a + b s` over `[0, s]` (fourth order):
/// `Ω = a s + b s²/2 + (s³/12) a×b`.
fn magnus(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Vector3<f64> {
    a * s + b * (0.5 * s * s) + a.cross(b) * (s * s * s / 12.0)
}

/// `exp([Ω×])` of the Magnus expansion of a linear body rate `a + b s` over `[0, s]`.
pub fn ramp_rotation(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Matrix3<f64> {
    Rotation3::new(magnus(a, b, s)).into_inner()
}

/// The rotation of [`ramp_rotation`] and its exact body rate `J_r(Ω) Ω̇`, with `J_r` the right
/// Jacobian of SO(3), `J_r(θ) = I − (1 − cos|θ|)/|θ|² [θ×] + (|θ| − sin|θ|)/|θ|³ [θ×]²`. The
/// rate differs from the nominal `a + b s` by the Magnus truncation (≲ 1e-8 rad/s), but is the
/// true derivative of the attitude returned, so a truth simulation reading it is consistent.
pub fn ramp_sample(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let om = magnus(a, b, s);
    let om_dot = a + b * s + a.cross(b) * (0.25 * s * s);
    let th2 = om.norm_squared();
    let k = crate::notation::skew(&om);
    let k2 = k * k;
    // sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, by series near 0.
    let (s1, c1, c2) = if th2 < 1e-8 {
        (1.0 - th2 / 6.0, 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0)
    } else {
        let th = th2.sqrt();
        let (sn, cs) = th.sin_cos();
        (sn / th, (1.0 - cs) / th2, (th - sn) / (th2 * th))
    };
    // Rodrigues, exp([Ω×]) = I + (sin θ/θ) K + ((1 − cos θ)/θ²) K² (one sin/cos for both).
    let rot = Matrix3::identity() + k * s1 + k2 * c1;
    let jr = Matrix3::identity() - k * c1 + k2 * c2;
    (rot, jr * om_dot)
}

/// How a designed slew scores a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlewCriterion {
    /// Eq. 5.9: `Σ_k |H P⁻ λ_k|²`.
    Thesis,
    /// The one-step drop of `Σ_k λ_kᵀ P λ_k`.
    Exact,
}

/// A reorientation of the platform during the slew (the improved optimal slew's 90° x-turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reorientation {
    pub t_s: f64,
    /// Rotation vector in the platform frame (rad), e.g. (π/2, 0, 0).
    pub rotation_p: Vector3<f64>,
    pub kind: SwitchKind,
    /// Length of a flown turn (s).
    pub turn_s: f64,
}

/// One linear-rate piece of the motion: from `t0` the rate is `w0 + b (t − t0)`, the attitude
/// `c0 · ramp_rotation(w0, b, t − t0)`, plus the constant `extra` body rate of a flown turn.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot {
    t0: f64,
    c0: Matrix3<f64>,
    w0: Vector3<f64>,
    b: Vector3<f64>,
}

impl Knot {
    fn sample(&self, t: f64) -> AttitudeSample {
        let (r, w) = ramp_sample(&self.w0, &self.b, t - self.t0);
        AttitudeSample {
            c_p_to_i: self.c0 * r,
            omega_ip_p: w,
        }
    }
}

/// Knots of the motion from `(t0, c0)` with the rate ramping from `w_start` at `t0` to
/// `w_end` at `t1`, cut at the reorientations that fall inside.
fn build_knots(
    t0: f64,
    t1: f64,
    c0: &Matrix3<f64>,
    w_start: &Vector3<f64>,
    w_end: &Vector3<f64>,
    reorient: Option<&Reorientation>,
    out: &mut Vec<Knot>,
) -> Matrix3<f64> {
    let ramp_b = (w_end - w_start) / (t1 - t0);
    let rate_at = |t: f64| w_start + ramp_b * (t - t0);
    // Cut points: the ends, the ideal jump or the flown turn's start and end.
    let mut cuts = vec![t0, t1];
    if let Some(r) = reorient {
        for t in [
            r.t_s,
            r.t_s
                + if r.kind == SwitchKind::Flown {
                    r.turn_s
                } else {
                    0.0
                },
        ] {
            if t > t0 && t < t1 {
                cuts.push(t);
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut c = *c0;
    for w in cuts.windows(2) {
        let (a, bnd) = (w[0], w[1]);
        if let Some(r) = reorient {
            if r.kind == SwitchKind::Ideal && (a - r.t_s).abs() < 1e-12 {
                c *= Rotation3::new(r.rotation_p).into_inner();
            }
        }
        let extra = match reorient {
            Some(r)
                if r.kind == SwitchKind::Flown
                    && a >= r.t_s - 1e-12
                    && bnd <= r.t_s + r.turn_s + 1e-12 =>
            {
                r.rotation_p / r.turn_s
            }
            _ => Vector3::zeros(),
        };
        let n = steps_in_span(bnd - a, KNOT_S);
        let h = (bnd - a) / n as f64;
        for i in 0..n {
            let ts = a + i as f64 * h;
            let k = Knot {
                t0: ts,
                c0: c,
                w0: rate_at(ts) + extra,
                b: ramp_b,
            };
            c = k.sample(ts + h).c_p_to_i;
            out.push(k);
        }
    }
    // (A jump exactly at t1 belongs to the next interval, which starts there.)
    c
}

/// Where the decisions of a designed slew come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Decisions {
    /// Greedy: score the candidate grid against these covectors (full state vectors; only
    /// their instrument parts are used).
    Greedy {
        criterion: SlewCriterion,
        covectors: Vec<DVector<f64>>,
        /// Rate bound per axis (rad/s) and levels per axis of the candidate grid.
        limit_rad_s: f64,
        levels: usize,
    },
    /// Replay: the rate reached at each decision time, `(t, ω)`, as a designed slew wrote it.
    Replay(Vec<(f64, Vector3<f64>)>),
}

/// A slew decided at t = 0 and after every fix.
#[derive(Debug, Clone)]
pub struct DesignedSlew {
    decisions: Decisions,
    reorient: Option<Reorientation>,
    /// Largest integration step of the filter (s), to score candidates on its grid.
    step_s: f64,
    knots: Vec<Knot>,
    /// Attitude and rate at the end of the decided motion.
    c_end: Matrix3<f64>,
    w_end: Vector3<f64>,
    t_end: f64,
    /// `(t, ω)` at every decision point: the rate history.
    history: Vec<(f64, Vector3<f64>)>,
    /// The score of the chosen candidate at each greedy decision.
    scores: Vec<f64>,
}

impl DesignedSlew {
    /// A slew starting at rest in `c0_p_to_i`.
    pub fn new(
        c0_p_to_i: Matrix3<f64>,
        decisions: Decisions,
        reorient: Option<Reorientation>,
        step_s: f64,
    ) -> Self {
        Self {
            decisions,
            reorient,
            step_s,
            knots: Vec::new(),
            c_end: c0_p_to_i,
            w_end: Vector3::zeros(),
            t_end: 0.0,
            history: vec![(0.0, Vector3::zeros())],
            scores: Vec::new(),
        }
    }

    /// The rate history `(t, ω_x, ω_y, ω_z)`: the rate at t = 0 and at every decision point.
    pub fn rate_history(&self) -> &[(f64, Vector3<f64>)] {
        &self.history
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

    fn extend(&mut self, t1: f64, w1: Vector3<f64>) {
        let mut knots = Vec::new();
        let c = build_knots(
            self.t_end,
            t1,
            &self.c_end,
            &self.w_end,
            &w1,
            self.reorient.as_ref(),
            &mut knots,
        );
        self.knots.extend(knots);
        self.c_end = c;
        self.w_end = w1;
        self.t_end = t1;
        self.history.push((t1, w1));
    }
}

/// What every candidate of one decision shares: the filter's steps over the interval, the
/// reference motion at their midpoints, and the attitude-independent parts of Φ.
struct IntervalBasis {
    /// (midpoint, length) of each step.
    steps: Vec<(f64, f64)>,
    /// What every candidate shares at step j, with `G_j = Φ_nn(t₁, t_{j+1}) (I + F_nn,j Δt/2)
    /// Δt`: `G_j[pos, vel] C_I^E`, `−G_j[pos, att] C_I^E` and the specific force in I, so that
    /// a candidate's `C_P^I` finishes them.
    g_v_i: Vec<Matrix3<f64>>,
    g_a_i: Vec<Matrix3<f64>>,
    f_i: Vec<Vector3<f64>>,
    phi_nn: Mat9,
    q_nn: Mat9,
}

fn interval_basis(system: &System, t0: f64, t1: f64, events: &[f64], step_s: f64) -> IntervalBasis {
    let grid = breakpoints(&[], events, t1);
    let mut steps = Vec::new();
    let mut t = t0;
    for &(bp, _) in grid.iter().filter(|g| g.0 > t0 + 1e-9) {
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
    let mut g_pos = vec![OMatrix::<f64, U3, nalgebra::U9>::zeros(); steps.len()];
    for j in (0..steps.len()).rev() {
        let (_, h) = steps[j];
        let f = f_nn(&system.earth, &kin[j].x_e, &kin[j].f_e);
        let fdt = f * h;
        let a = Mat9::identity() + fdt + fdt * fdt * 0.5;
        let half = (Mat9::identity() + fdt * 0.5) * h;
        g_pos[j] = (m * half).fixed_rows::<3>(nav::POSITION_ROW).into_owned();
        q += m * system.noise.q_nn(h) * m.transpose();
        m *= a;
    }
    let g_v_i = (0..steps.len())
        .map(|j| g_pos[j].fixed_columns::<3>(nav::VELOCITY_ROW) * c_i_to_e[j])
        .collect();
    let g_a_i = (0..steps.len())
        .map(|j| -(g_pos[j].fixed_columns::<3>(nav::ATTITUDE_ROW) * c_i_to_e[j]))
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

/// `Φ_ni[pos]` (3 × n_i) over the interval for the motion given by `knots`.
fn phi_ni_pos(system: &System, basis: &IntervalBasis, knots: &[Knot]) -> DMatrix<f64> {
    // Per step: G[pos, vel] C_P^E, −G[pos, att] C_P^E (the position rows of G_j F_ni,j before
    // S) and the inputs; then each term sums over the steps in one call.
    let n = basis.steps.len();
    let mut g_v = Vec::with_capacity(n);
    let mut g_a = Vec::with_capacity(n);
    let mut inputs = Vec::with_capacity(n);
    let mut k = 0;
    for (j, &(tm, _)) in basis.steps.iter().enumerate() {
        while k + 1 < knots.len() && knots[k + 1].t0 <= tm {
            k += 1;
        }
        let att = knots[k].sample(tm);
        let c = &att.c_p_to_i;
        inputs.push(crate::instrument::SensorInput {
            omega_ip_p: att.omega_ip_p,
            f_p: c.transpose() * basis.f_i[j],
        });
        g_v.push(basis.g_v_i[j] * c);
        g_a.push(basis.g_a_i[j] * c);
    }
    let mut out = DMatrix::zeros(3, system.model.layout().instrument_dim());
    for t in system.model.terms() {
        let g = match t.term.triad() {
            Triad::Accel => &g_v,
            Triad::Gyro => &g_a,
        };
        let mut acc = Matrix3::zeros();
        t.term.add_left_products(g, &inputs, &mut acc);
        out.fixed_view_mut::<3, 3>(0, t.range.start - NAV_DIM)
            .copy_from(&acc);
    }
    out
}

/// What the scores of one decision share: with `T_pos = [Φ_nn[pos] Φ_ni[pos]]`,
/// `H P⁻ λ = u + Φ_ni[pos] w` (`u = Φ_nn[pos] P_ni λ_i`, `w = P_ii λ_i`; Q λ = 0 since Q
/// lives on the navigation states) and `H P⁻ Hᵀ = A + B Φ_ni[pos]ᵀ + (B Φ_ni[pos]ᵀ)ᵀ +
/// Φ_ni[pos] P_ii Φ_ni[pos]ᵀ + Q_pos` (`A = Φ_nn[pos] P_nn Φ_nn[pos]ᵀ`, `B = Φ_nn[pos] P_ni`).
struct ScoreBasis {
    u: Vec<Vector3<f64>>,
    w: Vec<DVector<f64>>,
    a_plus_q_r: Matrix3<f64>,
    b: DMatrix<f64>,
    p_ii: DMatrix<f64>,
}

impl ScoreBasis {
    fn new(
        p: &DMatrix<f64>,
        phi_nn: &Mat9,
        q_nn: &Mat9,
        lam_i: &[DVector<f64>],
        sigma_m: f64,
    ) -> Self {
        let n = p.nrows();
        let ni = n - NAV_DIM;
        let f_pos = DMatrix::from_fn(3, NAV_DIM, |i, j| phi_nn[(nav::POSITION_ROW + i, j)]);
        let p_nn = p.view((0, 0), (NAV_DIM, NAV_DIM));
        let p_ni = p.view((0, NAV_DIM), (NAV_DIM, ni));
        let p_ii = p.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
        let b = &f_pos * p_ni;
        let a = &f_pos * p_nn * f_pos.transpose();
        let q_pos = q_nn.fixed_view::<3, 3>(nav::POSITION_ROW, nav::POSITION_ROW);
        let a_plus_q_r = Matrix3::from_fn(|i, j| a[(i, j)] + q_pos[(i, j)])
            + Matrix3::identity() * sigma_m * sigma_m;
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
            b,
            p_ii,
        }
    }

    fn score(&self, criterion: SlewCriterion, phi_ni_pos: &DMatrix<f64>) -> f64 {
        let hp: Vec<Vector3<f64>> = self
            .u
            .iter()
            .zip(&self.w)
            .map(|(u, w)| {
                let v = phi_ni_pos * w;
                u + Vector3::new(v[0], v[1], v[2])
            })
            .collect();
        match criterion {
            SlewCriterion::Thesis => hp.iter().map(|v| v.norm_squared()).sum(),
            SlewCriterion::Exact => {
                let bt = &self.b * phi_ni_pos.transpose();
                let c = phi_ni_pos * &self.p_ii * phi_ni_pos.transpose();
                let s =
                    self.a_plus_q_r + Matrix3::from_fn(|i, j| bt[(i, j)] + bt[(j, i)] + c[(i, j)]);
                let s_inv = s.try_inverse().unwrap_or_else(Matrix3::zeros);
                hp.iter().map(|v| v.dot(&(s_inv * v))).sum()
            }
        }
    }
}

impl DesignedSlew {
    /// Score every candidate for the interval `[t0, t1]` from covariance `p` (pub for tests).
    pub fn score_candidates(
        &self,
        system: &System,
        p: &DMatrix<f64>,
        t1: f64,
        candidates: &[Vector3<f64>],
        criterion: SlewCriterion,
        covectors: &[DVector<f64>],
    ) -> Vec<f64> {
        let t0 = self.t_end;
        let events = self.events(t1 + 1.0);
        let basis = interval_basis(system, t0, t1, &events, self.step_s);
        let r = system.model.layout().instrument_range();
        let lam_i: Vec<DVector<f64>> = covectors
            .iter()
            .map(|l| l.rows(r.start, r.len()).into_owned())
            .collect();
        let sb = ScoreBasis::new(
            p,
            &basis.phi_nn,
            &basis.q_nn,
            &lam_i,
            system.fixture.fix_sigma_m(),
        );
        candidates
            .par_iter()
            .map(|w| {
                let mut knots = Vec::new();
                build_knots(
                    t0,
                    t1,
                    &self.c_end,
                    &self.w_end,
                    w,
                    self.reorient.as_ref(),
                    &mut knots,
                );
                sb.score(criterion, &phi_ni_pos(system, &basis, &knots))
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

impl AttitudeProfile for DesignedSlew {
    fn sample(&self, t_s: f64) -> AttitudeSample {
        if self.knots.is_empty() {
            return AttitudeSample {
                c_p_to_i: self.c_end,
                omega_ip_p: self.w_end,
            };
        }
        let i = self.knots.partition_point(|k| k.t0 <= t_s).max(1) - 1;
        self.knots[i].sample(t_s)
    }

    fn events(&self, duration_s: f64) -> Vec<f64> {
        match self.reorient {
            Some(r) => {
                let mut e = vec![r.t_s];
                if r.kind == SwitchKind::Flown {
                    e.push(r.t_s + r.turn_s);
                }
                e.retain(|t| *t > 0.0 && *t < duration_s);
                e
            }
            None => Vec::new(),
        }
    }

    fn rate_breaks(&self, duration_s: f64) -> Vec<f64> {
        let mut b = self.events(duration_s);
        b.extend(
            self.history
                .iter()
                .map(|h| h.0)
                .filter(|t| *t > 0.0 && *t < duration_s),
        );
        b.sort_by(f64::total_cmp);
        b.dedup_by(|x, y| (*x - *y).abs() < 1e-9);
        b
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>) {
        let Some(t1) = ctx.next_t_s else {
            // After the last fix the rate is held: one constant-rate knot (exact for any span).
            self.knots.push(Knot {
                t0: self.t_end,
                c0: self.c_end,
                w0: self.w_end,
                b: Vector3::zeros(),
            });
            return;
        };
        let w1 = match &self.decisions {
            Decisions::Replay(rates) => {
                // The rate the file gives at t1 (linear between its rows, clamped at its ends).
                let i = rates.partition_point(|r| r.0 <= t1 + 1e-9);
                if i == 0 {
                    rates.first().map(|r| r.1).unwrap_or_default()
                } else if i >= rates.len() {
                    rates.last().map(|r| r.1).unwrap_or_default()
                } else {
                    let (ta, wa) = rates[i - 1];
                    let (tb, wb) = rates[i];
                    if (t1 - ta).abs() < 1e-9 {
                        wa
                    } else {
                        wa + (wb - wa) * ((t1 - ta) / (tb - ta))
                    }
                }
            }
            Decisions::Greedy {
                criterion,
                covectors,
                limit_rad_s,
                levels,
            } => {
                let cands = Self::candidate_grid(*limit_rad_s, *levels);
                let scores =
                    self.score_candidates(ctx.system, ctx.p, t1, &cands, *criterion, covectors);
                let i = pick(&scores, &cands, &self.w_end);
                self.scores.push(scores[i]);
                cands[i]
            }
        };
        self.extend(t1, w1);
    }
}

/// A rate file that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct RateCsvError {
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// The header of a rate file.
pub const RATE_CSV_HEADER: &str = "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s";

/// A rate history as CSV: the header, then `(t, ω_x, ω_y, ω_z)` at t = 0 and at every decision
/// point, with round-trip precision (the rate ramps linearly between rows).
pub fn format_rate_csv(rates: &[(f64, Vector3<f64>)]) -> String {
    let mut out = String::from(RATE_CSV_HEADER);
    out.push('\n');
    for (t, w) in rates {
        out.push_str(&format!("{t:?},{:?},{:?},{:?}\n", w.x, w.y, w.z));
    }
    out
}

/// Parse a rate file written by [`format_rate_csv`] (or by hand, or by a test stand): a header
/// naming the four columns, then rows with increasing finite times starting at 0.
pub fn parse_rate_csv(text: &str) -> Result<Vec<(f64, Vector3<f64>)>, RateCsvError> {
    let err = |line: usize, column: usize, message: String| RateCsvError {
        line,
        column,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| err(1, 1, "empty file".into()))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let want: Vec<&str> = RATE_CSV_HEADER.split(',').collect();
    if cols != want {
        return Err(err(
            1,
            1,
            format!("header must be `{RATE_CSV_HEADER}`, found `{header}`"),
        ));
    }
    let mut out: Vec<(f64, Vector3<f64>)> = Vec::new();
    for (i, l) in lines {
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != 4 {
            return Err(err(
                i + 1,
                fields.len().min(4) + 1,
                format!("expected 4 columns, found {}", fields.len()),
            ));
        }
        let mut v = [0.0; 4];
        for (c, f) in fields.iter().enumerate() {
            v[c] = f
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        i + 1,
                        c + 1,
                        format!("`{f}` is not a finite number ({})", want[c]),
                    )
                })?;
        }
        if let Some(last) = out.last() {
            if v[0] <= last.0 {
                return Err(err(
                    i + 1,
                    1,
                    format!("time {} does not increase (previous {})", v[0], last.0),
                ));
            }
        } else if v[0] != 0.0 {
            return Err(err(
                i + 1,
                1,
                format!("the first row must be at time 0, found {}", v[0]),
            ));
        }
        out.push((v[0], Vector3::new(v[1], v[2], v[3])));
    }
    if out.is_empty() {
        return Err(err(2, 1, "no rows".into()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rate `ramp_sample` returns is the derivative of its attitude (central difference),
    /// and close to the nominal ramp; integrating it (RK4 on the quaternion) over the knots of
    /// a 0.4 s ramp reproduces the knots' attitude.
    #[test]
    fn xval_ramp_rate_is_the_derivative_of_the_attitude() {
        let a = Vector3::new(0.3, -0.8, 0.5);
        let b = Vector3::new(2.0, 1.0, -3.0);
        for &s in &[0.0, 1e-6, 0.005, 0.025] {
            let h = 1e-6;
            let (c, w) = ramp_sample(&a, &b, s);
            let dc = (ramp_rotation(&a, &b, s + h) - ramp_rotation(&a, &b, s - h)) / (2.0 * h);
            let m = c.transpose() * dc;
            let num = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
            assert!((num - w).norm() < 1e-8, "s={s}: {:e}", (num - w).norm());
            assert!((w - (a + b * s)).norm() < 1e-5, "s={s}");
        }
        let t_total = 0.4;
        let mut knots = Vec::new();
        let c_end = build_knots(
            0.0,
            t_total,
            &Matrix3::identity(),
            &a,
            &(a + b * t_total),
            None,
            &mut knots,
        );
        let mut q = nalgebra::UnitQuaternion::identity();
        // Integrate knot by knot so no RK4 step straddles a knot.
        for k in &knots {
            let n = 50;
            let h = KNOT_S / n as f64;
            for i in 0..n {
                let t = k.t0 + i as f64 * h;
                let qd = |q: &nalgebra::Quaternion<f64>, t: f64| {
                    q * nalgebra::Quaternion::from_parts(0.0, k.sample(t).omega_ip_p) * 0.5
                };
                let q0 = *q.quaternion();
                let k1 = qd(&q0, t);
                let k2 = qd(&(q0 + k1 * (h / 2.0)), t + h / 2.0);
                let k3 = qd(&(q0 + k2 * (h / 2.0)), t + h / 2.0);
                let k4 = qd(&(q0 + k3 * h), t + h);
                q = nalgebra::UnitQuaternion::new_normalize(
                    q0 + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0),
                );
            }
        }
        let err = (q.to_rotation_matrix().into_inner() - c_end).norm();
        assert!(err < 1e-11, "{err:e}");
    }

    #[test]
    fn rate_csv_round_trips_and_rejects_bad_rows() {
        let rates = vec![
            (0.0, Vector3::zeros()),
            (0.4027682889217683, Vector3::new(0.8, -0.4, 0.0)),
            (0.8055365778435366, Vector3::new(-0.8, 0.4, 0.4)),
        ];
        assert_eq!(parse_rate_csv(&format_rate_csv(&rates)).unwrap(), rates);
        let bad = |t: &str| parse_rate_csv(t).unwrap_err();
        assert_eq!(
            bad("time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,x,0,0\n").line,
            3
        );
        assert_eq!(
            bad(
                "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,1,0,0\n0.2,0,0,0\n"
            )
            .line,
            4
        );
        assert_eq!(bad("t,w\n").line, 1);
        assert_eq!(
            bad("time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,nan,0,0\n").column,
            2
        );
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
