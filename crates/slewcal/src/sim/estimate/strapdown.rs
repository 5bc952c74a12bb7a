//! One strapdown step of the estimator's navigation (thesis eq. 2.1–2.3; see [`super`]):
//! compensation of the raw readings by the current instrument estimate ([`compensate`],
//! [`Compensation`]), the coning attitude update and one [`crate::numerics::rk4_step`] of
//! position and velocity with [`crate::model::earth::Earth::nav_acceleration_e`]
//! ([`strapdown_step`], its gravity from a [`LocalGravity`] about the navigator's position),
//! and the closed-loop displacement of a navigation state
//! ([`displaced`]).

use super::readings::Readings;
use crate::filter::System;
use crate::model::earth::LocalGravity;
use crate::model::instrument::{ErrorModel, SensorInput, Triad};
use crate::model::kinematics::{Kinematics, NavState, Translation};
use crate::model::state::nav;
use crate::numerics::{rk4_step, Rk4Stage};
use nalgebra::{DVector, Matrix3, Matrix6, UnitQuaternion, Vector3, Vector6};

/// Compensate raw readings for instrument errors `theta`: the `u` with `u + δ(u, θ) = ũ`
/// (fixed point, three iterations: the error after them is of order |E|³ ≈ 1e-10).
pub fn compensate(model: &ErrorModel, raw: &SensorInput, theta: &DVector<f64>) -> SensorInput {
    let mut u = *raw;
    for _ in 0..3 {
        u = SensorInput {
            omega_ip_p: raw.omega_ip_p - model.reading_error(Triad::Gyro, &u, theta),
            f_p: raw.f_p - model.reading_error(Triad::Accel, &u, theta),
            omega_dot_ip_p: raw.omega_dot_ip_p,
        };
    }
    u
}

/// The compensation for one θ̂, prepared once per fix interval: each triad's affine part
/// `ũ = (I + A) u + c + N(u)` inverted once ([`Compensation::affine_inverse`]); where every
/// term is affine in its triad's input (`N = 0`), `u = (I + A)⁻¹ (ũ − c)` exactly, otherwise
/// [`compensate`].
///
/// It also gives the map from the reading error of the errors left, `S(u) ε` with
/// `ε = θ − θ̂`, to the error of the compensated input ([`Compensation::input_error_map`]):
/// from `û + δ(û, θ̂) = ũ = u + δ(u, θ)`, `(I + J)(û − u) = S(u) ε` to first order in
/// `û − u`, with `J = ∂δ/∂u` at θ̂ over both triads' inputs. Where θ̂ is large the factor
/// `(I + J)⁻¹` matters: a common rotation μ of both triads is unobservable through it, so
/// the model's null space is tilted by `J μ` (gyro errors of 5e-3 and μ ~ 5e-5 make a
/// direction of 2.5e-7, the size of what a stitch observes best).
pub struct Compensation<'a> {
    model: &'a ErrorModel,
    theta: DVector<f64>,
    /// `((I + A)⁻¹, c)` of the affine part of the gyro and the accelerometer triad (all of
    /// it where `varying` is empty); `None` where that `I + A` is singular.
    affine: [Option<(Matrix3<f64>, Vector3<f64>)>; 2],
    /// `I + J` of the terms affine in their triad's input (constant; block diagonal).
    i_plus_j_affine: Matrix6<f64>,
    /// The other terms (indices into [`ErrorModel::terms`]), whose J depends on the input.
    varying: Vec<usize>,
    /// Whether one of them is a gyro term (the gyro reading then depends on f or ω̇).
    gyro_varies: bool,
    /// `(I + J)⁻¹` where J is constant (no varying term); `None` where θ̂ = 0 (identity).
    constant_map: Option<Matrix6<f64>>,
    /// θ̂ has no instrument error at all (the map is the identity).
    zero: bool,
}

impl<'a> Compensation<'a> {
    pub fn new(model: &'a ErrorModel, theta: &DVector<f64>) -> Self {
        // J of the affine terms: the change of each one's error with a unit of its own input.
        let mut i_plus_j_affine = Matrix6::identity();
        let mut varying = Vec::new();
        for (k, t) in model.terms().iter().enumerate() {
            if !t.term.is_affine_in_input() {
                varying.push(k);
                continue;
            }
            let at = |u: Vector3<f64>| model.term_reading_error(k, &SensorInput::new(u, u), theta);
            let c = at(Vector3::zeros());
            let block = triad_row(t.term.triad());
            for i in 0..3 {
                let mut e = Vector3::zeros();
                e[i] = 1.0;
                let mut col = i_plus_j_affine.fixed_view_mut::<3, 1>(block, block + i);
                col += at(e) - c;
            }
        }
        // Each triad's affine part, `ũ = (I + A) u + c + N(u)`: I + A its block of I + J, c the
        // sum of its affine terms at zero input.
        let zero_input = SensorInput::new(Vector3::zeros(), Vector3::zeros());
        let affine = [Triad::Gyro, Triad::Accel].map(|triad| {
            let b = triad_row(triad);
            let c = (0..model.terms().len())
                .filter(|k| {
                    let t = &model.terms()[*k].term;
                    t.triad() == triad && t.is_affine_in_input()
                })
                .map(|k| model.term_reading_error(k, &zero_input, theta))
                .sum();
            let m: Matrix3<f64> = i_plus_j_affine.fixed_view::<3, 3>(b, b).into_owned();
            m.try_inverse().map(|inv| (inv, c))
        });
        let zero = theta.iter().all(|x| *x == 0.0);
        // With every term affine the map is constant: the two triads' inverses.
        let constant_map = match (&affine, zero || !varying.is_empty()) {
            ([Some((mg, _)), Some((ma, _))], false) => {
                let mut m = Matrix6::zeros();
                m.fixed_view_mut::<3, 3>(0, 0).copy_from(mg);
                m.fixed_view_mut::<3, 3>(3, 3).copy_from(ma);
                Some(m)
            }
            _ => None,
        };
        let gyro_varies = varying
            .iter()
            .any(|&k| model.terms()[k].term.triad() == Triad::Gyro);
        Self {
            model,
            theta: theta.clone(),
            affine,
            i_plus_j_affine,
            varying,
            gyro_varies,
            constant_map,
            zero,
        }
    }

    /// `(I + J)⁻¹` at the compensated input `u` (see the type's doc), `None` where θ̂ = 0
    /// (the identity). J of the terms affine in their triad's input is constant; the other
    /// terms' J is their [`crate::model::instrument::ErrorTerm::input_jacobian`] at `u` over
    /// ω and f (ω̇ is held fixed).
    pub fn input_error_map(&self, u: &SensorInput) -> Option<Matrix6<f64>> {
        if self.zero {
            return None;
        }
        if self.constant_map.is_some() {
            return self.constant_map;
        }
        let mut i_plus_j = self.i_plus_j_affine;
        for &k in &self.varying {
            let j = self.model.term_input_jacobian(k, u, &self.theta);
            let row = triad_row(self.model.terms()[k].term.triad());
            let mut rows = i_plus_j.fixed_rows_mut::<3>(row);
            rows += j;
        }
        // I + J is within |J| ≪ 1 of the identity for any error the priors allow.
        i_plus_j.try_inverse()
    }

    /// The affine part of a triad's reading model, inverted: `((I + A)⁻¹, c)` with
    /// `ũ = (I + A) u + c + N(u)`, where A and c sum the triad's terms affine in its own input
    /// and N the others (zero where every term is affine); `None` if `I + A` is singular.
    /// A calibration file's `u = M (ũ − b − N(u))` takes `M = (I + A)⁻¹`, `b = c`.
    pub fn affine_inverse(&self, triad: Triad) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        self.affine[triad_row(triad) / 3]
    }

    /// The compensated input of raw readings: exact where every term is affine in its
    /// triad's input (no varying term); otherwise the fixed point of
    /// `u = (I + A)⁻¹ (ũ − c − N(u))` per triad, in which only the varying terms N are
    /// evaluated (three iterations: N is of the order of the errors, so the error after them
    /// is of order |N′|³ ≪ 1e-12), or, where an `I + A` is singular, [`compensate`].
    pub fn apply(&self, raw: &SensorInput) -> SensorInput {
        let [Some((mg, cg)), Some((ma, ca))] = &self.affine else {
            return compensate(self.model, raw, &self.theta);
        };
        let mut u = SensorInput {
            omega_ip_p: mg * (raw.omega_ip_p - cg),
            f_p: ma * (raw.f_p - ca),
            omega_dot_ip_p: raw.omega_dot_ip_p,
        };
        if self.varying.is_empty() {
            return u;
        }
        for _ in 0..3 {
            let n = self.varying_error(&u);
            u.omega_ip_p = mg * (raw.omega_ip_p - cg - n.fixed_rows::<3>(0));
            u.f_p = ma * (raw.f_p - ca - n.fixed_rows::<3>(3));
        }
        u
    }

    /// The compensated gyro rate of a raw rate alone, where no varying term reads into the
    /// gyro (then ω does not depend on f or ω̇): `(I + A_g)⁻¹ (ω̃ − c_g)`; `None` otherwise.
    pub fn gyro_alone(&self, raw_omega: &Vector3<f64>) -> Option<Vector3<f64>> {
        let (mg, cg) = self.affine[0].as_ref()?;
        (!self.gyro_varies).then(|| mg * (raw_omega - cg))
    }

    /// `N(u)` of both triads: the varying terms' reading error at `u`.
    fn varying_error(&self, u: &SensorInput) -> Vector6<f64> {
        let mut d = Vector6::zeros();
        for &k in &self.varying {
            let e = self.model.term_reading_error(k, u, &self.theta);
            let row = triad_row(self.model.terms()[k].term.triad());
            let mut part = d.fixed_rows_mut::<3>(row);
            part += e;
        }
        d
    }
}

/// The first row of a triad's input in `(ω, f)`.
fn triad_row(triad: Triad) -> usize {
    match triad {
        Triad::Gyro => 0,
        Triad::Accel => 3,
    }
}

/// 2-point Gauss–Legendre nodes on [−1, 1] (weights 1).
const GL2: [f64; 2] = crate::numerics::gauss_legendre_nodes::<2>();

/// A point of a strapdown step, its midpoint or its end: what the linear model's F needs there
/// ([`StepPoint::kinematics`]).
#[derive(Debug, Clone, Copy)]
pub struct StepPoint {
    pub t_s: f64,
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    pub c_p_to_e: Matrix3<f64>,
    /// The compensated input there.
    pub input: SensorInput,
}

impl StepPoint {
    /// The kinematics F is evaluated at, with the compensated input's error map `comp` gives
    /// ([`Compensation::input_error_map`]).
    pub fn kinematics(&self, comp: &Compensation<'_>) -> Kinematics {
        Kinematics {
            t_s: self.t_s,
            x_e: self.x_e,
            v_e: self.v_e,
            f_e: self.c_p_to_e * self.input.f_p,
            c_p_to_e: self.c_p_to_e,
            input: self.input,
            input_error_map: comp.input_error_map(&self.input),
        }
    }
}

/// What a strapdown step leaves: the state at its end, and its midpoint and end as
/// [`StepPoint`]s.
pub struct StepResult {
    pub next: NavState,
    pub mid: StepPoint,
    pub end: StepPoint,
}

/// One strapdown step from `a` to `b` (within one sample interval and one segment of the
/// readings, located by `at`), compensating with `comp`, with the gravity of `gravity`.
#[allow(clippy::too_many_arguments)]
pub fn strapdown_step(
    system: &System,
    readings: &Readings<'_>,
    comp: &Compensation<'_>,
    gravity: &mut LocalGravity,
    s: &NavState,
    a: f64,
    b: f64,
    at: (usize, usize),
) -> StepResult {
    let earth = &system.earth;
    let step = readings.at_step(at);
    let reading = |t: f64| comp.apply(&step.raw(t));
    // The gyro alone where it needs nothing of the accelerometers.
    let rate = |t: f64| {
        let raw = step.gyro(t);
        comp.gyro_alone(&raw)
            .unwrap_or_else(|| reading(t).omega_ip_p)
    };
    let h = b - a;
    let m = 0.5 * (a + b);
    // Rotation vector of each quarter, by 2-point Gauss–Legendre.
    let quarter = |k: usize| -> Vector3<f64> {
        let (c, r) = (a + (k as f64 + 0.5) * 0.25 * h, 0.125 * h);
        GL2.iter().map(|x| rate(c + r * x) * r).sum()
    };
    let q: [Vector3<f64>; 4] = std::array::from_fn(quarter);
    let half = |p: &Vector3<f64>, r: &Vector3<f64>| p + r + p.cross(r) * (2.0 / 3.0);
    let earth_half = UnitQuaternion::from_scaled_axis(-earth.omega_ie_e() * (0.5 * h));
    let q_a = s.q_p_to_e;
    let q_m = earth_half * q_a * UnitQuaternion::from_scaled_axis(half(&q[0], &q[1]));
    let q_b = earth_half * q_m * UnitQuaternion::from_scaled_axis(half(&q[2], &q[3]));
    let (r_a, r_m, r_b) = (reading(a), reading(m), reading(b));
    let y0 = Translation {
        x_e: s.x_e,
        v_e: s.v_e,
    };
    // The attitude and the reading of each stage; the second midpoint's input state is the
    // step's midpoint the linear model is evaluated at.
    let mut mid_state = y0;
    let y = rk4_step(&y0, h, |stage, y| {
        let (c, r) = match stage {
            Rk4Stage::Start => (&q_a, &r_a),
            Rk4Stage::FirstMid => (&q_m, &r_m),
            Rk4Stage::SecondMid => {
                mid_state = *y;
                (&q_m, &r_m)
            }
            Rk4Stage::End => (&q_b, &r_b),
        };
        Translation {
            x_e: y.v_e,
            v_e: earth.nav_acceleration_near_e(gravity, &y.x_e, &y.v_e, &(c * r.f_p)),
        }
    });
    let next = NavState {
        x_e: y.x_e,
        v_e: y.v_e,
        q_p_to_e: q_b,
    };
    StepResult {
        next,
        mid: StepPoint {
            t_s: m,
            x_e: mid_state.x_e,
            v_e: mid_state.v_e,
            c_p_to_e: q_m.to_rotation_matrix().into_inner(),
            input: r_m,
        },
        end: StepPoint {
            t_s: b,
            x_e: y.x_e,
            v_e: y.v_e,
            c_p_to_e: q_b.to_rotation_matrix().into_inner(),
            input: r_b,
        },
    }
}

/// `state` displaced by the navigation error `e = (δx, δv, φ)`: `x + δx`, `v + δv`,
/// `Ĉ = exp(−[φ×]) C`.
pub fn displaced(state: &NavState, e: &[f64]) -> NavState {
    let v3 = |i: usize| Vector3::new(e[i], e[i + 1], e[i + 2]);
    NavState {
        x_e: state.x_e + v3(nav::POSITION_ROW),
        v_e: state.v_e + v3(nav::VELOCITY_ROW),
        q_p_to_e: UnitQuaternion::from_scaled_axis(-v3(nav::ATTITUDE_ROW)) * state.q_p_to_e,
    }
}
