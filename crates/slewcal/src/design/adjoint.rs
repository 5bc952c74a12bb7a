//! The exact gradient of the mission index with respect to the rows of a flown rate history
//! (issue 13): reverse mode (the adjoint) through the covariance run of [`crate::filter`]
//! (thesis eq. 2.6–2.13: step transitions composed into each fix interval, `P⁻ = Φ P Φᵀ + Q`,
//! the Joseph update) and through the attitude the rates turn ([`crate::maneuver::ramp`]).
//!
//! **Objective.** `J = Σ_k λ_kᵀ P_N,ii λ_k = tr(Λ P_N)` with `Λ = Σ_k λ_k λ_kᵀ` on the instrument
//! block (the covectors' downrange and crossrange parts, [`crate::design::objective`]).
//!
//! **Covariance adjoint.** `W = ∂J/∂P`, from `W_N = Λ` back to the start:
//! * an update with the optimal gain, `P⁺ = A P⁻ Aᵀ + K R Kᵀ`, `A = I − K H`, is stationary in
//!   K, so `dP⁺ = A dP⁻ Aᵀ` and `W⁻ = Aᵀ W⁺ A`;
//! * a propagation `P⁻ = Φ P Φᵀ + Q` gives `Φ̄ = 2 W⁻ Φ P` and `W = Φᵀ W⁻ Φ`. Only the
//!   instrument columns of the navigation rows, `Φ_ni`, depend on the motion (`F_nn` depends
//!   on the position and the specific force in E, not on the attitude; Q likewise), and over
//!   an interval of steps `Φ_ni = Σ_j M_j Φ_ni,j` with `M_j = Φ_nn,m ⋯ Φ_nn,j+1`, so each
//!   step's `Φ̄_ni,j = M_jᵀ Φ̄_ni` and, with `Φ_ni,j = G_j F_ni,j`, `G_j = (I + F_nn,j Δ/2) Δ`
//!   ([`crate::model::dynamics::step_transition`]), `F̄_ni,j = G_jᵀ Φ̄_ni,j`.
//!
//! **Motion adjoint.** Column j of `F_ni` is `∓ C v_j(u)` (gyro terms on the attitude rows,
//! accelerometer terms on the velocity rows, [`crate::model::dynamics::f_ni_into`]), with the
//! inputs `u = (ω, f^P = Cᵀ f^E, ω̇)`. A body-frame perturbation of the attitude,
//! `δC = C [δα×]`, and of the inputs give `δ(C v) = −C [v×] δα + C (∂v/∂u) δu` and
//! `δf^P = f^P × δα`; `∂v/∂u` is the central difference of the term's columns, exact for the
//! columns of every term here (at most quadratic in the inputs). The attitude of a knot of
//! the history ([`crate::maneuver::rate_history`]) at `s` after its start is
//! `C = C₀ exp([Ω×])`, `Ω = a s + b s²/2 + (s³/12) a×b`, so
//! `δα = exp([Ω×])ᵀ δα₀ + J_r(Ω) δΩ` (J_r the right Jacobian of SO(3)); the next knot starts
//! where this one ends; the body rate is `ω = J_r(Ω) Ω̇`, `ω̇ = b`; and each knot's `(a, b)` is
//! linear in the rows' rates. Everything is differentiated in closed form, so the gradient is
//! that of the computed index to rounding (checked against central differences in
//! `xval_adjoint_gradient`).

use crate::filter::grid::breakpoints;
use crate::filter::propagate::{propagate_structured, PropagateWorkspace};
use crate::filter::update::{update, UpdateWorkspace};
use crate::filter::{FilterConfig, FilterError, System};
use crate::maneuver::ramp::{magnus, rodrigues, rodrigues_coefficients, SERIES_TH2};
use crate::maneuver::rate_history::Knot;
use crate::maneuver::{AttitudeProfile, RateHistory};
use crate::mission::MissCovectors;
use crate::model::dynamics::{f_nn, Mat9, NavTransition, StepWorkspace};
use crate::model::instrument::{SensorInput, Triad, MAX_TERM_DIM};
use crate::model::kinematics::Kinematics;
use crate::model::notation::skew;
use crate::model::state::{nav, NAV_DIM};
use crate::numerics::steps_in_span;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The index and its gradient.
#[derive(Debug, Clone)]
pub struct IndexGradient {
    /// `Σ_k λ_kᵀ P_N,ii λ_k` (m²).
    pub index_m2: f64,
    /// `∂J/∂ω_r` for every row r of the history (m² per rad/s).
    pub d_index_d_rows: Vec<Vector3<f64>>,
    /// `∂J/∂r_k` for the rotation vector of every ideal reorientation k (m² per rad).
    pub d_index_d_reorientations: Vec<Vector3<f64>>,
    /// The final covariance.
    pub p_final: DMatrix<f64>,
}

/// `Λ = Σ_k w_k (λ_k λ_kᵀ)` on the instrument block of the full state (n × n), over the
/// downrange and crossrange covectors of each set, weighted by `weights` (1 if `None`).
pub fn index_weight(
    system: &System,
    covectors: &[&MissCovectors],
    weights: Option<&[f64]>,
) -> DMatrix<f64> {
    let n = system.model.layout().dim();
    let mut lambda = DMatrix::zeros(n, n);
    for (k, c) in covectors.iter().enumerate() {
        let w = weights.map_or(1.0, |w| w[k]);
        lambda += covector_weight(system, &[&c.downrange_t0, &c.crossrange_t0]) * w;
    }
    lambda
}

/// `Σ_k λ_k λ_kᵀ` of full-state covectors, on the instrument block of the full state (n × n)
/// ([`crate::mission::statistics::instrument_part`] of each).
pub fn covector_weight(system: &System, covectors: &[&DVector<f64>]) -> DMatrix<f64> {
    let layout = system.model.layout();
    let (n, r) = (layout.dim(), layout.instrument_range());
    let mut lambda = DMatrix::zeros(n, n);
    for v in covectors {
        let a = crate::mission::statistics::instrument_part(&system.model, v);
        let mut block = lambda.view_mut((r.start, r.start), (r.len(), r.len()));
        block += &a * a.transpose();
    }
    lambda
}

/// The right Jacobian of SO(3), `J_r(Ω) = I − c1 [Ω×] + c2 [Ω×]²`
/// ([`rodrigues_coefficients`]' c1, c2).
fn right_jacobian(om: &Vector3<f64>) -> Matrix3<f64> {
    let (_, c1, c2) = rodrigues_coefficients(om.norm_squared());
    let k = skew(om);
    Matrix3::identity() - k * c1 + k * k * c2
}

/// The adjoints at one step's midpoint `t_s`: of the body-frame attitude perturbation δα, of
/// the body rate and of the angular acceleration.
struct StepAdjoint {
    t_s: f64,
    alpha_bar: Vector3<f64>,
    omega_bar: Vector3<f64>,
    omega_dot_bar: Vector3<f64>,
}

/// One measurement's update: what the adjoint needs (`A = I − K H`).
struct UpdateRecord {
    a: DMatrix<f64>,
}

/// One propagation interval of the forward pass.
struct IntervalRecord {
    /// The steps: the kinematics at the midpoint (what F was formed from) and the length.
    steps: Vec<(Kinematics, f64)>,
    /// The covariance before the propagation.
    p_before: DMatrix<f64>,
    /// The interval's composed transition.
    transition: NavTransition,
    /// The updates at its end, in order (none for the tail after the last measurement).
    updates: Vec<UpdateRecord>,
}

/// `(sin θ/θ`-free) `dc1/dx`, `dc2/dx` of [`rodrigues_coefficients`]'s `c1 = (1 − cos θ)/θ²`
/// and `c2 = (θ − sin θ)/θ³`, `x = θ²`: their Taylor series below θ = 0.1 (to the x⁴ term,
/// remainder < 1e-17 relative), the closed forms above.
fn rodrigues_derivatives(x: f64) -> (f64, f64) {
    if x < SERIES_TH2 {
        rodrigues_derivatives_series(x)
    } else {
        rodrigues_derivatives_closed(x)
    }
}

fn rodrigues_derivatives_series(x: f64) -> (f64, f64) {
    let dc1 = -1.0 / 24.0
        + x * (2.0 / 720.0
            + x * (-3.0 / 40320.0 + x * (4.0 / 3628800.0 + x * (-5.0 / 479001600.0))));
    let dc2 = -1.0 / 120.0
        + x * (2.0 / 5040.0
            + x * (-3.0 / 362880.0 + x * (4.0 / 39916800.0 + x * (-5.0 / 6227020800.0))));
    (dc1, dc2)
}

fn rodrigues_derivatives_closed(x: f64) -> (f64, f64) {
    let th = x.sqrt();
    let (sn, cs) = th.sin_cos();
    let dc1 = (th * sn - 2.0 + 2.0 * cs) / (2.0 * x * x);
    let dc2 = (th * (1.0 - cs) - 3.0 * th + 3.0 * sn) / (2.0 * x * x * th);
    (dc1, dc2)
}

/// The pieces of a knot's sample at `s`: `Ω`, `∂Ω/∂a`, `∂Ω/∂b`, the rotation `exp([Ω×])`,
/// `J_r(Ω)`, and the Jacobians of the body rate `ω = J_r(Ω) Ω̇` with respect to a and b.
struct KnotSample {
    rot: Matrix3<f64>,
    jr: Matrix3<f64>,
    d_om_da: Matrix3<f64>,
    d_om_db: Matrix3<f64>,
    d_rate_da: Matrix3<f64>,
    d_rate_db: Matrix3<f64>,
}

fn knot_sample(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> KnotSample {
    let om = magnus(a, b, s);
    let v = a + b * s + a.cross(b) * (0.25 * s * s);
    let x = om.norm_squared();
    let (s1, c1, c2) = rodrigues_coefficients(x);
    let (dc1, dc2) = rodrigues_derivatives(x);
    let k = skew(&om);
    let jr = Matrix3::identity() - k * c1 + k * k * c2;
    let om_x_v = om.cross(&v);
    // ∂ω/∂Ω at fixed Ω̇ = v.
    let d_rate_d_om = skew(&v) * c1
        - skew(&om_x_v) * c2
        - k * skew(&v) * c2
        - om_x_v * om.transpose() * (2.0 * dc1)
        + om.cross(&om_x_v) * om.transpose() * (2.0 * dc2);
    let s2 = s * s;
    let s3 = s2 * s;
    let i = Matrix3::identity();
    let d_om_da = i * s - skew(b) * (s3 / 12.0);
    let d_om_db = i * (0.5 * s2) + skew(a) * (s3 / 12.0);
    let d_v_da = i - skew(b) * (0.25 * s2);
    let d_v_db = i * s + skew(a) * (0.25 * s2);
    KnotSample {
        rot: rodrigues(&om, x, s1, c1),
        jr,
        d_om_da,
        d_om_db,
        d_rate_da: jr * d_v_da + d_rate_d_om * d_om_da,
        d_rate_db: jr * d_v_db + d_rate_d_om * d_om_db,
    }
}

/// A term's columns `v_j(u)` at `input` (3-vectors, in P), into `buf`; their count.
fn term_columns(
    term: &dyn crate::model::instrument::ErrorTerm,
    input: &SensorInput,
    buf: &mut [Vector3<f64>; MAX_TERM_DIM],
) -> usize {
    let mut scratch = [Vector3::zeros(); MAX_TERM_DIM];
    let cols = term.columns(input, &mut scratch);
    buf[..cols.len()].copy_from_slice(cols);
    cols.len()
}

/// How each term's columns move with the nine input coordinates (ω, f, ω̇):
/// `∂v_j/∂u_q`, constant for a term affine in its triad's input (read once), otherwise by a
/// central difference at each step (exact: every term's columns are at most quadratic in
/// the inputs).
struct ColumnDerivatives {
    /// Per term: `Some(d[q][j])` where constant.
    constant: Vec<Option<[[Vector3<f64>; MAX_TERM_DIM]; 9]>>,
    /// The input coordinates any term reads (ω̇ only if a term does).
    coordinates: usize,
}

impl ColumnDerivatives {
    fn new(system: &System) -> Self {
        let model = &system.model;
        let coordinates = if model.reads_angular_acceleration() {
            9
        } else {
            6
        };
        let constant = model
            .terms()
            .iter()
            .map(|t| {
                if !t.term.is_affine_in_input() {
                    return None;
                }
                let zero = SensorInput::new(Vector3::zeros(), Vector3::zeros());
                Some(Self::at(t.term.as_ref(), &zero, coordinates))
            })
            .collect();
        Self {
            constant,
            coordinates,
        }
    }

    /// `∂v_j/∂u_q` of `term` at `u` by central differences (step 1: exact for columns at most
    /// quadratic in u, and far above rounding).
    fn at(
        term: &dyn crate::model::instrument::ErrorTerm,
        u: &SensorInput,
        coordinates: usize,
    ) -> [[Vector3<f64>; MAX_TERM_DIM]; 9] {
        let mut d = [[Vector3::zeros(); MAX_TERM_DIM]; 9];
        let (mut p, mut m) = (
            [Vector3::zeros(); MAX_TERM_DIM],
            [Vector3::zeros(); MAX_TERM_DIM],
        );
        for (q, dq) in d.iter_mut().enumerate().take(coordinates) {
            let n = term_columns(term, &u.moved(q, 1.0), &mut p);
            term_columns(term, &u.moved(q, -1.0), &mut m);
            for j in 0..n {
                dq[j] = (p[j] - m[j]) * 0.5;
            }
        }
        d
    }
}

/// The adjoint of one step's `F_ni` (9 × n_i, `f_bar`) as the adjoints of the body-frame
/// attitude perturbation and the inputs `(ω, ω̇)` at its midpoint (the `f^P` part folded
/// into the attitude through `f^P = Cᵀ f^E`).
fn step_motion_adjoint(
    system: &System,
    derivatives: &ColumnDerivatives,
    k: &Kinematics,
    f_bar: &DMatrix<f64>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let c = &k.c_p_to_e;
    let mut alpha_bar = Vector3::zeros();
    // Adjoint of the nine input coordinates (ω, f, ω̇).
    let mut u_bar = [0.0; 9];
    let mut cols = [Vector3::zeros(); MAX_TERM_DIM];
    for (t, constant) in system.model.terms().iter().zip(&derivatives.constant) {
        let (row, sign) = match t.term.triad() {
            Triad::Accel => (nav::VELOCITY_ROW, 1.0),
            Triad::Gyro => (nav::ATTITUDE_ROW, -1.0),
        };
        let n = term_columns(t.term.as_ref(), &k.input, &mut cols);
        let d = match constant {
            Some(d) => *d,
            None => ColumnDerivatives::at(t.term.as_ref(), &k.input, derivatives.coordinates),
        };
        for (j, v) in cols.iter().enumerate().take(n) {
            let col = t.range.start - NAV_DIM + j;
            let g = Vector3::new(
                f_bar[(row, col)],
                f_bar[(row + 1, col)],
                f_bar[(row + 2, col)],
            );
            let v_bar = c.transpose() * g * sign;
            alpha_bar += v.cross(&v_bar);
            for (q, dq) in d.iter().enumerate().take(derivatives.coordinates) {
                u_bar[q] += dq[j].dot(&v_bar);
            }
        }
    }
    let f_p_bar = Vector3::new(u_bar[3], u_bar[4], u_bar[5]);
    alpha_bar += f_p_bar.cross(&k.input.f_p);
    (
        alpha_bar,
        Vector3::new(u_bar[0], u_bar[1], u_bar[2]),
        Vector3::new(u_bar[6], u_bar[7], u_bar[8]),
    )
}

/// The index of `history` flown for `config` from `p0`, with `Λ` of [`index_weight`], and its
/// exact gradient with respect to every row's rate ([`Tape::record`], then
/// [`Tape::gradient`]).
pub fn index_gradient(
    system: &System,
    history: &RateHistory,
    config: &FilterConfig,
    lambda: &DMatrix<f64>,
    p0: DMatrix<f64>,
) -> Result<IndexGradient, FilterError> {
    let tape = Tape::record(system, history, config, p0)?;
    let g = tape.motion_gradient(system, history, lambda);
    Ok(IndexGradient {
        index_m2: tape.index(lambda),
        d_index_d_rows: g.rows,
        d_index_d_reorientations: g.reorientations,
        p_final: tape.p_final,
    })
}

/// The forward pass of a covariance run, kept for its adjoint: every interval's steps, the
/// covariance before it, its transition and its updates.
pub struct Tape {
    records: Vec<IntervalRecord>,
    /// The final covariance.
    pub p_final: DMatrix<f64>,
}

impl Tape {
    /// The covariance run of `history` for `config` from `p0` ([`crate::filter::run_calibration`]'s
    /// grid, steps and updates).
    pub fn record(
        system: &System,
        history: &RateHistory,
        config: &FilterConfig,
        p0: DMatrix<f64>,
    ) -> Result<Self, FilterError> {
        let n = system.model.layout().dim();
        let ni = n - NAV_DIM;
        if p0.nrows() != n || p0.ncols() != n {
            return Err(FilterError::Config(format!(
                "prior covariance is {}×{}, the layout has {n} states",
                p0.nrows(),
                p0.ncols()
            )));
        }
        // Forward: the covariance run of `run_calibration`, keeping each interval.
        let schedule = system.fixture.schedule(config.duration_s);
        let measurements = system.fixture.measurements();
        let events = history.rate_breaks(config.duration_s);
        let grid = breakpoints(&schedule, &events, config.duration_s);
        let mut p = p0;
        let mut step = NavTransition::identity(ni);
        let mut interval = NavTransition::identity(ni);
        let mut step_ws = StepWorkspace::new(ni);
        let mut prop = PropagateWorkspace::new(ni);
        let mut upd = UpdateWorkspace::new(n);
        let mut records: Vec<IntervalRecord> = Vec::new();
        let mut steps = Vec::new();
        let mut t = 0.0;
        for bp in &grid {
            let t_end = bp.t_s;
            let m = steps_in_span(t_end - t, config.step_s);
            let h = (t_end - t) / m as f64;
            for i in 0..m {
                let tm = t + (i as f64 + 0.5) * h;
                let k = system.kinematics(history, tm);
                system.step_transition(&k, h, &mut step_ws, &mut step);
                interval.compose_after(&step);
                steps.push((k, h));
            }
            t = t_end;
            if bp.measurements.is_empty() {
                continue;
            }
            let p_before = p.clone();
            propagate_structured(&mut p, &interval, &mut prop);
            let mut updates = Vec::new();
            for &mi in &bp.measurements {
                let meas = measurements[mi].as_ref();
                let hm = meas.observation().matrix(n);
                let u = update(&mut p, meas, t, &mut upd)?;
                let a = DMatrix::identity(n, n) - u.gain() * hm;
                updates.push(UpdateRecord { a });
            }
            records.push(IntervalRecord {
                steps: std::mem::take(&mut steps),
                p_before,
                transition: interval.clone(),
                updates,
            });
            interval.reset();
        }
        if !steps.is_empty() {
            let p_before = p.clone();
            propagate_structured(&mut p, &interval, &mut prop);
            records.push(IntervalRecord {
                steps: std::mem::take(&mut steps),
                p_before,
                transition: interval.clone(),
                updates: Vec::new(),
            });
        }
        Ok(Self {
            records,
            p_final: p,
        })
    }

    /// `tr(Λ P_N)`.
    pub fn index(&self, lambda: &DMatrix<f64>) -> f64 {
        lambda.component_mul(&self.p_final).sum()
    }

    /// `∂ tr(Λ P_N) / ∂ω_r` for every row r of `history` (the one recorded).
    pub fn gradient(
        &self,
        system: &System,
        history: &RateHistory,
        lambda: &DMatrix<f64>,
    ) -> Vec<Vector3<f64>> {
        self.motion_gradient(system, history, lambda).rows
    }

    /// The gradient with respect to the rows' rates and to the rotation vector of every ideal
    /// reorientation of `history` (the one recorded).
    pub fn motion_gradient(
        &self,
        system: &System,
        history: &RateHistory,
        lambda: &DMatrix<f64>,
    ) -> MotionGradient {
        let ni = system.model.layout().dim() - NAV_DIM;
        let records = &self.records;
        // Backward: W from Λ, and each step's attitude and input adjoints.
        let mut w = lambda.clone();
        let derivatives = ColumnDerivatives::new(system);
        let mut motion_bar: Vec<StepAdjoint> = Vec::new();
        for rec in records.iter().rev() {
            for u in rec.updates.iter().rev() {
                w = u.a.transpose() * &w * &u.a;
            }
            let phi = rec.transition.dense_phi();
            let phi_bar = (&w * &phi * &rec.p_before) * 2.0;
            // Φ̄_ni of the interval, then back over its steps.
            let mut x = phi_bar.view((0, NAV_DIM), (NAV_DIM, ni)).into_owned();
            for &(ref k, h) in rec.steps.iter().rev() {
                let fnn = f_nn(&system.earth, &k.x_e, &k.f_e);
                let g: Mat9 = (Mat9::identity() + fnn * (0.5 * h)) * h;
                let f_bar = DMatrix::from_fn(NAV_DIM, ni, |r, c| {
                    (0..NAV_DIM).map(|q| g[(q, r)] * x[(q, c)]).sum::<f64>()
                });
                let (a_bar, w_bar, wd_bar) = step_motion_adjoint(system, &derivatives, k, &f_bar);
                motion_bar.push(StepAdjoint {
                    t_s: k.t_s,
                    alpha_bar: a_bar,
                    omega_bar: w_bar,
                    omega_dot_bar: wd_bar,
                });
                let phi_nn = Mat9::identity() + g * fnn;
                x = DMatrix::from_fn(NAV_DIM, ni, |r, c| {
                    (0..NAV_DIM)
                        .map(|q| phi_nn[(q, r)] * x[(q, c)])
                        .sum::<f64>()
                });
            }
            w = phi.transpose() * &w * &phi;
        }
        motion_bar.reverse();
        rows_adjoint(history, &motion_bar)
    }
}

/// The gradient of an index with respect to a history's motion.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionGradient {
    /// `∂J/∂ω_r` for every row r (m² per rad/s).
    pub rows: Vec<Vector3<f64>>,
    /// `∂J/∂r_k` for the rotation vector (rad, platform axes) of every reorientation k of the
    /// history, in its order; zero for a flown turn (its rotation is not differentiated).
    pub reorientations: Vec<Vector3<f64>>,
}

/// From the steps' attitude and input adjoints to the rows' rates and the reorientations'
/// rotations, back through the knots. An ideal jump `C ← C exp([r×])` at the start of a knot
/// gives `δα₀ = exp([r×])ᵀ δα_before + J_r(r) δr`, so `r̄ = J_r(r)ᵀ ᾱ₀`.
fn rows_adjoint(history: &RateHistory, motion_bar: &[StepAdjoint]) -> MotionGradient {
    let knots: &[Knot] = history.knots();
    let rows = history.rows();
    let mut rows_bar = vec![Vector3::zeros(); rows.len()];
    let mut reorient_bar = vec![Vector3::zeros(); history.reorientations().len()];
    if knots.is_empty() {
        return MotionGradient {
            rows: rows_bar,
            reorientations: reorient_bar,
        };
    }
    // The adjoints of each knot's (a, b) and of its start attitude δα₀.
    let nk = knots.len();
    let mut a_bar = vec![Vector3::zeros(); nk];
    let mut b_bar = vec![Vector3::zeros(); nk];
    let mut c0_bar = vec![Vector3::zeros(); nk];
    for m in motion_bar {
        let (tm, al, wb, wdb) = (m.t_s, m.alpha_bar, m.omega_bar, m.omega_dot_bar);
        let i = knots.partition_point(|k| k.t0 <= tm).max(1) - 1;
        let kn = &knots[i];
        let ks = knot_sample(&kn.w0, &kn.b, tm - kn.t0);
        c0_bar[i] += ks.rot * al;
        let om_bar = ks.jr.transpose() * al;
        a_bar[i] += ks.d_om_da.transpose() * om_bar + ks.d_rate_da.transpose() * wb;
        b_bar[i] += ks.d_om_db.transpose() * om_bar + ks.d_rate_db.transpose() * wb + wdb;
    }
    // The chain of knots: C₀,ᵢ₊₁ = C₀,ᵢ exp([Ωᵢ(hᵢ)×]) J (J an ideal jump, else I).
    for i in (0..nk.saturating_sub(1)).rev() {
        let (kn, next) = (&knots[i], &knots[i + 1]);
        let ks = knot_sample(&kn.w0, &kn.b, next.t0 - kn.t0);
        let end = kn.c0 * ks.rot;
        let jump = end.transpose() * next.c0;
        let carried = jump * c0_bar[i + 1];
        c0_bar[i] += ks.rot * carried;
        let om_bar = ks.jr.transpose() * carried;
        a_bar[i] += ks.d_om_da.transpose() * om_bar;
        b_bar[i] += ks.d_om_db.transpose() * om_bar;
    }
    // Each knot's (a, b) from its rows: on the ramp [t_r, t_r+1], a = ω_r + (ω_r+1 − ω_r) τ
    // (+ a constant), b = (ω_r+1 − ω_r)/(t_r+1 − t_r); held after the last row, a = ω_last.
    let last = rows.len() - 1;
    for (i, kn) in knots.iter().enumerate() {
        let r = rows.partition_point(|row| row.0 <= kn.t0 + 1e-12).max(1) - 1;
        if r >= last {
            rows_bar[last] += a_bar[i];
            continue;
        }
        let (t0, t1) = (rows[r].0, rows[r + 1].0);
        let tau = (kn.t0 - t0) / (t1 - t0);
        let inv = 1.0 / (t1 - t0);
        rows_bar[r] += a_bar[i] * (1.0 - tau) - b_bar[i] * inv;
        rows_bar[r + 1] += a_bar[i] * tau + b_bar[i] * inv;
    }
    for (k, r) in history.reorientations().iter().enumerate() {
        if r.kind != crate::maneuver::SwitchKind::Ideal {
            continue;
        }
        if let Some(i) = knots.iter().position(|kn| (kn.t0 - r.t_s).abs() < 1e-12) {
            reorient_bar[k] = right_jacobian(&r.rotation_p).transpose() * c0_bar[i];
        }
    }
    MotionGradient {
        rows: rows_bar,
        reorientations: reorient_bar,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivatives of c1, c2: the series against central differences of the series
    /// coefficients below the switch, the closed forms against central differences of the
    /// closed forms well above it (where neither cancels), and the two branches against each
    /// other around the switch (θ = 0.1, where the series' remainder is ~1e-20).
    #[test]
    fn xval_rodrigues_derivatives() {
        let fd = |x: f64| {
            let h = 1e-4 * x.max(1e-2);
            let (_, c1p, c2p) = rodrigues_coefficients(x + h);
            let (_, c1m, c2m) = rodrigues_coefficients(x - h);
            ((c1p - c1m) / (2.0 * h), (c2p - c2m) / (2.0 * h))
        };
        for &x in &[1e-6f64, 1e-3, 5e-3, 0.3, 1.0, 2.0] {
            let (f1, f2) = fd(x);
            let (d1, d2) = rodrigues_derivatives(x);
            assert!((f1 - d1).abs() < 1e-9 && (f2 - d2).abs() < 1e-9, "x={x}");
        }
        for &x in &[5e-3f64, 9.9e-3, 1.01e-2, 2e-2] {
            let (s1, s2) = rodrigues_derivatives_series(x);
            let (c1, c2) = rodrigues_derivatives_closed(x);
            // The closed forms' own cancellation: ~ε/θ⁴ and ~ε/θ⁵.
            let tol = 8.0 * f64::EPSILON / (x * x * x.sqrt());
            assert!((s1 - c1).abs() < tol && (s2 - c2).abs() < tol, "x={x}");
        }
    }

    /// `right_jacobian` is the derivative of the rotation: `exp(Ω)ᵀ exp(Ω + δ) ≈ exp(J_r δ)`.
    #[test]
    fn xval_right_jacobian() {
        let om = Vector3::new(0.3, -0.2, 0.5);
        let d = Vector3::new(1e-6, 2e-6, -1.5e-6);
        let r = |v: &Vector3<f64>| nalgebra::Rotation3::new(*v).into_inner();
        let m = r(&om).transpose() * r(&(om + d));
        let got = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
        assert!((got - right_jacobian(&om) * d).norm() < 1e-11);
    }
}
