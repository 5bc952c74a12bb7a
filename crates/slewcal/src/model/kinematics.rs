//! The reference motion the error dynamics are linearized about: the IMU's position,
//! velocity and acceleration in E ([`MotionSample`], from a fixture or a flight), the
//! platform's attitude and body rate ([`AttitudeSample`], from a maneuver), and what F
//! depends on, [`Kinematics`] (MODEL.md "Frames and conventions": `C_P^E = C_I^E(t) C_P^I(t)`,
//! `f^E = a + 2Ω_E×v + Ω_E×(Ω_E×x) − g(x)`, `f^P = Cᵀ f^E`).

use crate::model::earth::Earth;
use crate::model::instrument::SensorInput;
use nalgebra::{Matrix3, Matrix6, UnitQuaternion, Vector3};

/// Reference motion of the IMU at one instant, in E.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSample {
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    pub a_e: Vector3<f64>,
}

/// Platform attitude and rate at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSample {
    /// `C_P^I`: platform → inertial.
    pub c_p_to_i: Matrix3<f64>,
    /// `ω_IP^P` (rad/s).
    pub omega_ip_p: Vector3<f64>,
    /// `ω̇_IP^P` (rad/s²): the derivative of `ω_IP^P` (in P, the same as that of ω_IP in I
    /// seen in P).
    pub omega_dot_ip_p: Vector3<f64>,
}

impl AttitudeSample {
    /// An attitude turning at a rate that does not change.
    pub fn steady(c_p_to_i: Matrix3<f64>, omega_ip_p: Vector3<f64>) -> Self {
        Self {
            c_p_to_i,
            omega_ip_p,
            omega_dot_ip_p: Vector3::zeros(),
        }
    }
}

/// Navigation state: ECEF position and velocity, and the attitude `C_P^E`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    pub q_p_to_e: UnitQuaternion<f64>,
}

/// ECEF position and velocity, the state of the translational navigation equation; also its
/// time derivative `(ẋ, v̇)` in the same two fields, so that it can be stepped by
/// [`crate::numerics::rk4_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Translation {
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
}

impl std::ops::Add for Translation {
    type Output = Translation;
    fn add(self, o: Translation) -> Translation {
        Translation {
            x_e: self.x_e + o.x_e,
            v_e: self.v_e + o.v_e,
        }
    }
}

impl std::ops::Mul<f64> for Translation {
    type Output = Translation;
    fn mul(self, h: f64) -> Translation {
        Translation {
            x_e: self.x_e * h,
            v_e: self.v_e * h,
        }
    }
}

/// The reference (true) motion at one instant, everything F depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    pub t_s: f64,
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    /// True specific force in E.
    pub f_e: Vector3<f64>,
    /// `C_P^E`.
    pub c_p_to_e: Matrix3<f64>,
    /// Inputs of the two triads in P (`ω_IP^P`, `f^P = Cᵀ f^E`).
    pub input: SensorInput,
    /// Where the readings were compensated by an estimate θ̂ (the estimator's strapdown): the
    /// map `(I + ∂δ/∂u)⁻¹` at θ̂ from the reading error `S(u) ε` of the instrument errors left,
    /// `ε = θ − θ̂`, to the error of the compensated input `[δω; δf]` (6 × 6 over the gyro and
    /// accelerometer inputs; see [`crate::sim::estimate`]). `None` is the identity: the
    /// first-order model about θ̂ = 0 of the covariance analysis.
    pub input_error_map: Option<Matrix6<f64>>,
}

/// The reference motion at `t_s` from a fixture (or flight) sample and an attitude sample.
pub fn kinematics_of(
    earth: &Earth,
    t_s: f64,
    motion: &MotionSample,
    att: &AttitudeSample,
) -> Kinematics {
    let c_p_to_e = earth.c_i_to_e(t_s) * att.c_p_to_i;
    let f_e = earth.specific_force_e(&motion.x_e, &motion.v_e, &motion.a_e);
    Kinematics {
        t_s,
        x_e: motion.x_e,
        v_e: motion.v_e,
        f_e,
        c_p_to_e,
        input: SensorInput {
            omega_ip_p: att.omega_ip_p,
            f_p: c_p_to_e.transpose() * f_e,
            omega_dot_ip_p: att.omega_dot_ip_p,
        },
        input_error_map: None,
    }
}
