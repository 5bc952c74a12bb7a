//! Nonlinear ECEF strapdown navigation (thesis eq. 2.1–2.3; MODEL.md "Frames and
//! conventions"): the reference the linear error model is checked against.
//!
//! The navigator integrates, from gyro readings ω̃ (rad/s, in P) and accelerometer readings
//! f̃ (m/s², in P),
//!
//! * `ẋ = v`
//! * `v̇ = C f̃ + g(x) − 2Ω_E×v − Ω_E×(Ω_E×x)`
//! * `Ċ = C[ω̃×] − [Ω_E×]C`, as the unit quaternion of `C = C_P^E`:
//!   `q̇ = ½ (q ⊗ (0, ω̃) − (0, Ω_E) ⊗ q)` (appendix A, scalar first),
//!
//! with the classical fourth-order Runge–Kutta step ([`crate::numerics::rk4_step`]), the
//! readings being given as functions of time (so each stage reads the instruments at its own
//! time) and the acceleration being [`Earth::nav_acceleration_e`].

use crate::model::earth::Earth;
use crate::model::instrument::SensorInput;
use crate::model::kinematics::NavState;
use crate::numerics::{rk4_step, Rk4Stage};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::{Add, Mul};

/// The navigator's state with its attitude as a plain (unnormalized) quaternion, and its
/// time derivative in the same fields, as RK4 steps it.
#[derive(Clone)]
struct Integrand {
    x: Vector3<f64>,
    v: Vector3<f64>,
    q: Quaternion<f64>,
}

impl Add for Integrand {
    type Output = Integrand;
    fn add(self, o: Integrand) -> Integrand {
        Integrand {
            x: self.x + o.x,
            v: self.v + o.v,
            q: self.q + o.q,
        }
    }
}

impl Mul<f64> for Integrand {
    type Output = Integrand;
    fn mul(self, h: f64) -> Integrand {
        Integrand {
            x: self.x * h,
            v: self.v * h,
            q: self.q * h,
        }
    }
}

fn derivative(earth: &Earth, y: &Integrand, r: &SensorInput) -> Integrand {
    let w = earth.omega_ie_e();
    let c = UnitQuaternion::new_normalize(y.q);
    let body = Quaternion::from_parts(0.0, r.omega_ip_p);
    let earth_rate = Quaternion::from_parts(0.0, w);
    Integrand {
        x: y.v,
        v: earth.nav_acceleration_e(&y.x, &y.v, &(c * r.f_p)),
        q: (y.q * body - earth_rate * y.q) * 0.5,
    }
}

impl NavState {
    /// One RK4 step of length `h_s` from `t_s`, reading the instruments (their readings
    /// `ω̃, f̃` in P) through `imu(t)`.
    pub fn rk4_step(
        &self,
        earth: &Earth,
        t_s: f64,
        h_s: f64,
        imu: &impl Fn(f64) -> SensorInput,
    ) -> NavState {
        let y0 = Integrand {
            x: self.x_e,
            v: self.v_e,
            q: *self.q_p_to_e.quaternion(),
        };
        let r0 = imu(t_s);
        let rm = imu(t_s + 0.5 * h_s);
        let r1 = imu(t_s + h_s);
        let y = rk4_step(&y0, h_s, |stage, y| {
            let r = match stage {
                Rk4Stage::Start => &r0,
                Rk4Stage::FirstMid | Rk4Stage::SecondMid => &rm,
                Rk4Stage::End => &r1,
            };
            derivative(earth, y, r)
        });
        NavState {
            x_e: y.x,
            v_e: y.v,
            q_p_to_e: UnitQuaternion::new_normalize(y.q),
        }
    }

    /// Navigate from `t0_s` to `t1_s` in equal steps of at most `step_s`.
    pub fn navigate(
        &self,
        earth: &Earth,
        t0_s: f64,
        t1_s: f64,
        step_s: f64,
        imu: &impl Fn(f64) -> SensorInput,
    ) -> NavState {
        let n = crate::numerics::steps_in_span(t1_s - t0_s, step_s);
        let h = (t1_s - t0_s) / n as f64;
        let mut s = *self;
        for i in 0..n {
            s = s.rk4_step(earth, t0_s + i as f64 * h, h, imu);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::{Centrifuge, Fixture};
    use crate::maneuver::{AttitudeProfile, BaseballStitch};
    use nalgebra::Rotation3;

    /// With perfect instruments, navigation follows the true centrifuge motion.
    #[test]
    fn xval_perfect_instruments_follow_the_centrifuge() {
        let earth = Earth::default();
        let site = crate::model::earth::Geodetic::from_degrees(42.36, -71.09, 0.0);
        let cf = Centrifuge::new(site, 10.0, 2.6, 6, 1e-3);
        let prof = BaseballStitch {
            c0_p_to_i: site.c_ned_to_ecef(),
            rate_rad_s: 0.8,
        };
        let c_at = |t: f64| earth.c_i_to_e(t) * prof.sample(t).c_p_to_i;
        let imu = |t: f64| {
            let s = cf.sample(t);
            let f_e = earth.specific_force_e(&s.x_e, &s.v_e, &s.a_e);
            SensorInput::new(prof.sample(t).omega_ip_p, c_at(t).transpose() * f_e)
        };
        let s0 = cf.sample(0.0);
        let start = NavState {
            x_e: s0.x_e,
            v_e: s0.v_e,
            q_p_to_e: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                c_at(0.0),
            )),
        };
        let end = start.navigate(&earth, 0.0, 30.0, 0.01, &imu);
        let truth = cf.sample(30.0);
        assert!(
            (end.x_e - truth.x_e).norm() < 1e-5,
            "{}",
            (end.x_e - truth.x_e).norm()
        );
        assert!((end.v_e - truth.v_e).norm() < 1e-6);
        let c_err = end.q_p_to_e.to_rotation_matrix().into_inner() * c_at(30.0).transpose();
        let c_err_norm = (c_err - nalgebra::Matrix3::identity()).norm();
        // RK4 local error ~ (|ω| h)⁵/120 ≈ 2e-11 per step, 3000 steps: a few 1e-8 at most.
        assert!(c_err_norm < 5e-8, "{c_err_norm:e}");
    }
}
