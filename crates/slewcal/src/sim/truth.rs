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
//! with the classical fourth-order Runge–Kutta method, the readings being given as functions of
//! time (so each stage reads the instruments at its own time).

use crate::model::earth::Earth;
use crate::model::kinematics::NavState;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One reading of both triads, in P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuReading {
    pub omega_ip_p: Vector3<f64>,
    pub f_p: Vector3<f64>,
}

struct Derivative {
    x: Vector3<f64>,
    v: Vector3<f64>,
    q: Quaternion<f64>,
}

fn derivative(
    earth: &Earth,
    x: &Vector3<f64>,
    v: &Vector3<f64>,
    q: &Quaternion<f64>,
    r: &ImuReading,
) -> Derivative {
    let w = earth.omega_ie_e();
    let c = UnitQuaternion::new_normalize(*q);
    let a = c * r.f_p + earth.gravity_e(x) - 2.0 * w.cross(v) - w.cross(&w.cross(x));
    let body = Quaternion::from_parts(0.0, r.omega_ip_p);
    let earth_rate = Quaternion::from_parts(0.0, w);
    Derivative {
        x: *v,
        v: a,
        q: (q * body - earth_rate * q) * 0.5,
    }
}

impl NavState {
    /// One RK4 step of length `h_s` from `t_s`, reading the instruments through `imu(t)`.
    pub fn rk4_step(
        &self,
        earth: &Earth,
        t_s: f64,
        h_s: f64,
        imu: &impl Fn(f64) -> ImuReading,
    ) -> NavState {
        let (x0, v0, q0) = (self.x_e, self.v_e, *self.q_p_to_e.quaternion());
        let r0 = imu(t_s);
        let rm = imu(t_s + 0.5 * h_s);
        let r1 = imu(t_s + h_s);
        let k1 = derivative(earth, &x0, &v0, &q0, &r0);
        let k2 = derivative(
            earth,
            &(x0 + k1.x * (0.5 * h_s)),
            &(v0 + k1.v * (0.5 * h_s)),
            &(q0 + k1.q * (0.5 * h_s)),
            &rm,
        );
        let k3 = derivative(
            earth,
            &(x0 + k2.x * (0.5 * h_s)),
            &(v0 + k2.v * (0.5 * h_s)),
            &(q0 + k2.q * (0.5 * h_s)),
            &rm,
        );
        let k4 = derivative(
            earth,
            &(x0 + k3.x * h_s),
            &(v0 + k3.v * h_s),
            &(q0 + k3.q * h_s),
            &r1,
        );
        let s = h_s / 6.0;
        NavState {
            x_e: x0 + (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x) * s,
            v_e: v0 + (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v) * s,
            q_p_to_e: UnitQuaternion::new_normalize(
                q0 + (k1.q + k2.q * 2.0 + k3.q * 2.0 + k4.q) * s,
            ),
        }
    }

    /// Navigate from `t0_s` to `t1_s` in equal steps of at most `step_s`.
    pub fn navigate(
        &self,
        earth: &Earth,
        t0_s: f64,
        t1_s: f64,
        step_s: f64,
        imu: &impl Fn(f64) -> ImuReading,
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
            ImuReading {
                omega_ip_p: prof.sample(t).omega_ip_p,
                f_p: c_at(t).transpose() * f_e,
            }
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
