//! One strapdown step of the estimator's navigation (thesis eq. 2.1–2.3; see [`super`]):
//! compensation of the raw readings by the current instrument estimate ([`compensate`],
//! [`Compensation`]), the coning attitude update and one [`crate::numerics::rk4_step`] of
//! position and velocity with [`crate::model::earth::Earth::nav_acceleration_e`]
//! ([`strapdown_step`]), and the closed-loop displacement of a navigation state
//! ([`displaced`]).

use super::readings::Readings;
use crate::filter::System;
use crate::model::instrument::{ErrorModel, SensorInput, Triad};
use crate::model::kinematics::{Kinematics, NavState, Translation};
use crate::model::state::nav;
use crate::numerics::{rk4_step, Rk4Stage};
use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};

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

/// The compensation for one θ̂, prepared once per fix interval: where every term of a triad is
/// affine in that triad's input, `ũ = (I + A) u + c`, so `u = (I + A)⁻¹ (ũ − c)` exactly;
/// otherwise [`compensate`].
pub struct Compensation<'a> {
    model: &'a ErrorModel,
    theta: DVector<f64>,
    /// `((I + A)⁻¹, c)` of the gyro and the accelerometer triad, where affine.
    affine: [Option<(Matrix3<f64>, Vector3<f64>)>; 2],
}

impl<'a> Compensation<'a> {
    pub fn new(model: &'a ErrorModel, theta: &DVector<f64>) -> Self {
        let affine = [Triad::Gyro, Triad::Accel].map(|triad| {
            let terms = model.terms().iter().filter(|t| t.term.triad() == triad);
            if !terms.clone().all(|t| t.term.is_affine_in_input()) {
                return None;
            }
            let at = |u: Vector3<f64>| model.reading_error(triad, &SensorInput::new(u, u), theta);
            let c = at(Vector3::zeros());
            let mut m = Matrix3::identity();
            for i in 0..3 {
                let mut e = Vector3::zeros();
                e[i] = 1.0;
                m.set_column(i, &(e + at(e) - c));
            }
            m.try_inverse().map(|inv| (inv, c))
        });
        Self {
            model,
            theta: theta.clone(),
            affine,
        }
    }

    pub fn apply(&self, raw: &SensorInput) -> SensorInput {
        match &self.affine {
            [Some((mg, cg)), Some((ma, ca))] => SensorInput {
                omega_ip_p: mg * (raw.omega_ip_p - cg),
                f_p: ma * (raw.f_p - ca),
                omega_dot_ip_p: raw.omega_dot_ip_p,
            },
            _ => compensate(self.model, raw, &self.theta),
        }
    }
}

/// 2-point Gauss–Legendre nodes on [−1, 1] (weights 1).
const GL2: [f64; 2] = crate::numerics::gauss_legendre_nodes::<2>();

/// The midpoint of a strapdown step: what the linear model's F needs.
pub struct StepMid {
    pub kinematics: Kinematics,
}

/// One strapdown step from `a` to `b` (within one sample interval and one segment of the
/// readings, located by `at`), compensating with `comp`.
pub fn strapdown_step(
    system: &System,
    readings: &Readings<'_>,
    comp: &Compensation<'_>,
    s: &NavState,
    a: f64,
    b: f64,
    at: (usize, usize),
) -> (NavState, StepMid) {
    let earth = &system.earth;
    let reading = |t: f64| comp.apply(&readings.raw(t, at));
    let h = b - a;
    let m = 0.5 * (a + b);
    // Rotation vector of each quarter, by 2-point Gauss–Legendre.
    let quarter = |k: usize| -> Vector3<f64> {
        let (c, r) = (a + (k as f64 + 0.5) * 0.25 * h, 0.125 * h);
        GL2.iter().map(|x| reading(c + r * x).omega_ip_p * r).sum()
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
            v_e: earth.nav_acceleration_e(&y.x_e, &y.v_e, &(c * r.f_p)),
        }
    });
    let next = NavState {
        x_e: y.x_e,
        v_e: y.v_e,
        q_p_to_e: q_b,
    };
    let c_m = q_m.to_rotation_matrix().into_inner();
    let mid = StepMid {
        kinematics: Kinematics {
            t_s: m,
            x_e: mid_state.x_e,
            v_e: mid_state.v_e,
            f_e: c_m * r_m.f_p,
            c_p_to_e: c_m,
            input: r_m,
        },
    };
    (next, mid)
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
