//! Test fixtures: where the IMU is and when it is measured (thesis §2.2, eq. 2.4–2.5;
//! MODEL.md "Centrifuge fixture").
//!
//! A [`Fixture`] gives the IMU's reference position, velocity and acceleration in E at any
//! time, the site's NED frame (the reference of the platform's initial attitude) and its
//! position-fix schedule with the fix noise. The [`Centrifuge`] carries the IMU on an arm of
//! length r_a turning at ω_c in the site's horizontal plane:
//! `x(t) = r_c + r_a (cos ω_c t u_N + sin ω_c t u_E)` (eq. 2.4), v and a by differentiation
//! (eq. 2.5), fixes `n` times per revolution at `t_k = k·2π/(n ω_c)`, k ≥ 1.

use crate::earth::Geodetic;
use nalgebra::{Matrix3, Vector3};

/// Reference motion of the IMU at one instant, in E.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixtureSample {
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    pub a_e: Vector3<f64>,
}

/// A test fixture with position fixes.
pub trait Fixture: Send + Sync {
    /// Reference position, velocity and acceleration of the IMU at `t_s`.
    fn sample(&self, t_s: f64) -> FixtureSample;
    /// `C_L^E` of the site: the platform's axes at t = 0 by default.
    fn c_ned_to_ecef(&self) -> Matrix3<f64>;
    /// Times of the position fixes in `(0, duration_s]`, increasing.
    fn fix_times(&self, duration_s: f64) -> Vec<f64>;
    /// 1σ of each axis of a position fix (m); fixes are white, `R = σ² I`.
    fn fix_sigma_m(&self) -> f64;
}

/// The thesis's centrifuge.
#[derive(Debug, Clone, PartialEq)]
pub struct Centrifuge {
    pub site: Geodetic,
    pub arm_length_m: f64,
    pub arm_rate_rad_s: f64,
    pub fixes_per_revolution: u32,
    pub fix_sigma_m: f64,
    r_c_e: Vector3<f64>,
    c_l_to_e: Matrix3<f64>,
}

impl Centrifuge {
    pub fn new(
        site: Geodetic,
        arm_length_m: f64,
        arm_rate_rad_s: f64,
        fixes_per_revolution: u32,
        fix_sigma_m: f64,
    ) -> Self {
        Self {
            site,
            arm_length_m,
            arm_rate_rad_s,
            fixes_per_revolution,
            fix_sigma_m,
            r_c_e: site.to_ecef(),
            c_l_to_e: site.c_ned_to_ecef(),
        }
    }

    /// Time between fixes, `2π/(n ω_c)` (s).
    pub fn fix_interval_s(&self) -> f64 {
        std::f64::consts::TAU / (self.fixes_per_revolution as f64 * self.arm_rate_rad_s)
    }

    /// Centre of the centrifuge, r_c (m, E).
    pub fn centre_e(&self) -> Vector3<f64> {
        self.r_c_e
    }
}

impl Fixture for Centrifuge {
    fn sample(&self, t_s: f64) -> FixtureSample {
        let u_n = self.c_l_to_e.column(0).into_owned();
        let u_e = self.c_l_to_e.column(1).into_owned();
        let (s, c) = (self.arm_rate_rad_s * t_s).sin_cos();
        let ra = self.arm_length_m;
        let w = self.arm_rate_rad_s;
        FixtureSample {
            x_e: self.r_c_e + ra * (c * u_n + s * u_e),
            v_e: ra * w * (-s * u_n + c * u_e),
            a_e: -ra * w * w * (c * u_n + s * u_e),
        }
    }

    fn c_ned_to_ecef(&self) -> Matrix3<f64> {
        self.c_l_to_e
    }

    fn fix_times(&self, duration_s: f64) -> Vec<f64> {
        let dt = self.fix_interval_s();
        // k·dt rather than accumulation, so fix times carry no drift; a fix that falls within
        // 1e-9 s of the end is kept.
        (1..)
            .map(|k| k as f64 * dt)
            .take_while(|t| *t <= duration_s + 1e-9)
            .collect()
    }

    fn fix_sigma_m(&self) -> f64 {
        self.fix_sigma_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis() -> Centrifuge {
        Centrifuge::new(
            Geodetic::from_degrees(42.36, -71.09, 0.0),
            10.0,
            2.6,
            6,
            1e-3,
        )
    }

    #[test]
    fn thesis_schedule_has_74_fixes_in_30_s() {
        let c = thesis();
        let t = c.fix_times(30.0);
        assert_eq!(t.len(), 74);
        assert!((t[0] - 0.402_76).abs() < 1e-5);
        assert!(t.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn xval_velocity_and_acceleration_are_derivatives_of_position() {
        let c = thesis();
        let h = 1e-4;
        for &t in &[0.0, 0.7, 3.3, 29.0] {
            let (m, s, p) = (c.sample(t - h), c.sample(t), c.sample(t + h));
            let v_num = (p.x_e - m.x_e) / (2.0 * h);
            let a_num = (p.v_e - m.v_e) / (2.0 * h);
            assert!((v_num - s.v_e).norm() < 1e-5, "{}", (v_num - s.v_e).norm());
            assert!((a_num - s.a_e).norm() < 1e-5);
            // The arm stays in the horizontal plane at radius r_a.
            let r = s.x_e - c.centre_e();
            assert!((r.norm() - 10.0).abs() < 1e-8);
            assert!(r.dot(&c.c_ned_to_ecef().column(2)).abs() < 1e-8);
        }
    }
}
