//! The physical system a calibration runs on: the Earth, the fixture, the error model and the
//! process noise, and the reference motion of a platform following a maneuver on it.

use crate::fixture::Fixture;
use crate::maneuver::AttitudeProfile;
use crate::model::dynamics::{
    self, f_ni_into, f_nn, Mat9, Mat9xN, NavTransition, ProcessNoise, StepWorkspace,
};
use crate::model::earth::Earth;
use crate::model::instrument::ErrorModel;
use crate::model::kinematics::{kinematics_of, Kinematics, NavState};
use nalgebra::{Rotation3, UnitQuaternion};

/// The physical system a calibration runs on: Earth, fixture, error model, process noise.
pub struct System {
    pub earth: Earth,
    pub fixture: Box<dyn Fixture>,
    pub model: ErrorModel,
    pub noise: ProcessNoise,
}

impl System {
    /// The reference motion at `t_s` for a platform following `profile`.
    pub fn kinematics(&self, profile: &dyn AttitudeProfile, t_s: f64) -> Kinematics {
        kinematics_of(
            &self.earth,
            t_s,
            &self.fixture.sample(t_s),
            &profile.sample(t_s),
        )
    }

    /// The reference navigation state at `t_s` of a platform following `profile`: the
    /// fixture's position and velocity, the profile's attitude in E (the truth a simulation
    /// flies, the nominal start of an estimate).
    pub fn reference_state(&self, profile: &dyn AttitudeProfile, t_s: f64) -> NavState {
        let k = self.kinematics(profile, t_s);
        NavState {
            x_e: k.x_e,
            v_e: k.v_e,
            q_p_to_e: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                k.c_p_to_e,
            )),
        }
    }

    /// `F_nn` at `k`.
    pub fn f_nn(&self, k: &Kinematics) -> Mat9 {
        f_nn(&self.earth, &k.x_e, &k.f_e)
    }

    /// `F_ni` at `k` into `out`.
    pub fn f_ni_into(&self, k: &Kinematics, out: &mut Mat9xN) {
        f_ni_into(&self.model, k, out)
    }

    /// The step transition over `[t, t + dt_s]` from the kinematics at its midpoint
    /// ([`dynamics::step_transition`]).
    pub fn step_transition(
        &self,
        k_mid: &Kinematics,
        dt_s: f64,
        ws: &mut StepWorkspace,
        out: &mut NavTransition,
    ) {
        dynamics::step_transition(&self.earth, &self.model, &self.noise, k_mid, dt_s, ws, out)
    }
}
