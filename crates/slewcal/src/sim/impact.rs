//! The mission flown with erroneous instruments (thesis §2.4; the nonlinear check of the
//! miss covectors): the true flight's readings plus the instrument errors, navigated by the
//! nonlinear strapdown of [`crate::sim::truth`] from the true launch state. The Monte Carlo
//! flies it with each run's residual errors.

use crate::mission::{thrust_m_s2, thrust_vector, Flight, MissionPlatform};
use crate::model::earth::Earth;
use crate::model::instrument::ErrorModel;
use crate::model::instrument::SensorInput;
use crate::model::kinematics::NavState;
use nalgebra::{DVector, Rotation3, UnitQuaternion, Vector3};

/// The navigated position at the nominal impact time when the IMU has instrument errors
/// `theta` (full state vector; only the instrument part is read): the nonlinear strapdown
/// navigation of [`crate::sim::truth`] (RK4, steps of at most `step_s`, burnout a breakpoint) fed
/// with the true flight's readings plus their errors, from the true launch state.
pub fn navigated_impact(
    earth: &Earth,
    model: &ErrorModel,
    flight: &Flight,
    platform: &MissionPlatform,
    theta: &DVector<f64>,
    step_s: f64,
) -> Vector3<f64> {
    let profile = platform.profile(&flight.spec.launch);
    let t_bo = flight.burnout().t_s;
    let t_f = flight.flight_time_s();
    let thrust = thrust_m_s2(&flight.spec);
    let c_p_to_e = |t: f64| earth.c_i_to_e(t) * profile.sample(t).c_p_to_i;
    // The true readings plus their errors; `boost` says which side of burnout we are on (so
    // the specific force is not read off the interpolation's own burnout test). One attitude
    // sample and no gravity per reading: this runs at every RK4 stage of every flight.
    let reading = |t: f64, boost: bool| {
        let (_, v_e, _) = flight.interpolate(t);
        let att = profile.sample(t);
        let f_e = thrust_vector(if boost { thrust } else { 0.0 }, &v_e);
        let input = SensorInput {
            omega_ip_p: att.omega_ip_p,
            f_p: (earth.c_i_to_e(t) * att.c_p_to_i).transpose() * f_e,
            omega_dot_ip_p: att.omega_dot_ip_p,
        };
        crate::sim::sensor::erroneous(model, &input, theta)
    };
    let n0 = &flight.nodes[0];
    let start = NavState {
        x_e: n0.x_e,
        v_e: n0.v_e,
        q_p_to_e: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            c_p_to_e(0.0),
        )),
    };
    let at_bo = start.navigate(earth, 0.0, t_bo, step_s, &|t| reading(t, true));
    at_bo
        .navigate(earth, t_bo, t_f, step_s, &|t| reading(t, false))
        .x_e
}
