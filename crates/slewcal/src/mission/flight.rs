//! The flight (thesis §2.4, eq. 2.19–2.20; MODEL.md "Mission and covector").
//!
//! From a launch site, along an azimuth and a launch elevation, at an initial speed, the
//! vehicle thrusts with specific force `T = thrust_g · g₀` along its ECEF velocity until it
//! reaches the burnout altitude, then coasts under gravity until impact at the impact altitude
//! (both geodetic): `ẋ = v`, `v̇ = −μx/|x|³ + T v/|v| − 2[Ω×]v − [Ω×]²x` (eq. 2.19–2.20, with
//! the gravity of [`crate::model::earth`]).
//!
//! [`fly`] integrates it by RK4 with an adaptive step (`adaptive_step`: step doubling, a
//! full step against two half steps, accepted within 1 µm and 1 nm/s of estimated local error,
//! then Richardson-extrapolated), steps no longer than [`FlightSpec::step_s`] and, at launch,
//! starting from 1 ms. Burnout and impact are located as events by root-finding on the length
//! of the step that crosses the altitude (not the nearest node). Between the nodes the
//! [`Flight`] has a dense output: cubic Hermite interpolation of position with velocity and of
//! velocity with acceleration. The ground range is the WGS-84 geodesic from launch to impact
//! (Karney's algorithm, `geographiclib-rs`).

use super::MissionError;
use crate::maneuver::AttitudeProfile;
use crate::model::earth::{ecef_to_geodetic, Earth, Geodetic, G0_M_S2};
use crate::model::kinematics::{Kinematics, MotionSample, Translation};
use crate::numerics::{find_root, rk4_step, RootError, RootTolerance};
use nalgebra::Vector3;
use std::convert::Infallible;

/// The vehicle and its launch (MODEL.md defaults: 8 g to 30 km, 90° azimuth, 1 m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpec {
    pub launch: Geodetic,
    /// Launch azimuth from geodetic north (deg).
    pub azimuth_deg: f64,
    pub initial_speed_m_s: f64,
    /// Specific force during the boost, in units of g₀.
    pub thrust_g: f64,
    /// Geodetic altitude where the thrust stops (m).
    pub burnout_altitude_m: f64,
    /// Geodetic altitude of impact (m).
    pub impact_altitude_m: f64,
    /// Longest step of the adaptive RK4 flight integration (s).
    pub step_s: f64,
    /// Give up after this flight time (s).
    pub max_time_s: f64,
}

/// A point of the flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightNode {
    pub t_s: f64,
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
}

/// A flown trajectory, with dense output.
#[derive(Debug, Clone)]
pub struct Flight {
    pub spec: FlightSpec,
    pub elevation_deg: f64,
    /// Integration nodes, burnout and impact included.
    pub nodes: Vec<FlightNode>,
    /// Index of the burnout node in `nodes`.
    pub burnout_index: usize,
    pub apogee_m: f64,
    pub apogee_time_s: f64,
    /// Accelerations at both ends of each interval between nodes (the thrust of the
    /// interval's phase), for the dense output.
    interval_accel: Vec<(Vector3<f64>, Vector3<f64>)>,
    pub(super) earth: Earth,
}

/// The boost's specific force (m/s²).
pub fn thrust_m_s2(spec: &FlightSpec) -> f64 {
    spec.thrust_g * G0_M_S2
}

/// `v̇` of eq. 2.20 ([`Earth::nav_acceleration_e`]), with the thrust on or off.
fn accel(earth: &Earth, thrust: f64, x: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    earth.nav_acceleration_e(x, v, &thrust_vector(thrust, v))
}

/// The specific force of the boost, `T v/|v|`, or zero when the thrust is off.
pub fn thrust_vector(thrust: f64, v: &Vector3<f64>) -> Vector3<f64> {
    if thrust > 0.0 {
        thrust * v / v.norm()
    } else {
        Vector3::zeros()
    }
}

/// One RK4 step ([`rk4_step`]) of the point-mass flight of eq. 2.20.
fn rk4(earth: &Earth, thrust: f64, n: &FlightNode, h: f64) -> FlightNode {
    let y0 = Translation {
        x_e: n.x_e,
        v_e: n.v_e,
    };
    let y = rk4_step(&y0, h, |_, y| Translation {
        x_e: y.v_e,
        v_e: accel(earth, thrust, &y.x_e, &y.v_e),
    });
    FlightNode {
        t_s: n.t_s + h,
        x_e: y.x_e,
        v_e: y.v_e,
    }
}

/// The cubic Hermite basis `(h00, h10, h01, h11)` at `s ∈ [0, 1]`: a value interpolates as
/// `h00 y0 + h10 h y0' + h01 y1 + h11 h y1'` over an interval of length h.
pub(super) fn hermite_basis(s: f64) -> (f64, f64, f64, f64) {
    (
        (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s),
        s * (1.0 - s) * (1.0 - s),
        s * s * (3.0 - 2.0 * s),
        s * s * (s - 1.0),
    )
}

fn altitude_m(x: &Vector3<f64>) -> f64 {
    ecef_to_geodetic(x).height_m
}

/// The node where the altitude crosses `target` within the RK4 step `(0, h]` from `n`,
/// located on the length of the step by [`find_root`] to full precision (a few ulp of the
/// step length: misses of millimetres, differences of two flights, rest on it). The accepted step that
/// crossed is the extrapolated one; should the plain RK4 step of length h not cross (the two
/// differ by the local error, µm), the crossing is at the step's end and the node is its end.
fn locate(earth: &Earth, thrust: f64, n: &FlightNode, h: f64, target: f64) -> FlightNode {
    let g = |tau: f64| Ok::<f64, Infallible>(altitude_m(&rk4(earth, thrust, n, tau).x_e) - target);
    let f0 = altitude_m(&n.x_e) - target;
    let Ok(fh) = g(h);
    let tol = RootTolerance { x: 0.0, f: 0.0 };
    let tau = match find_root(g, (0.0, f0), (h, fh), tol) {
        Ok(root) => root.x,
        Err(RootError::NotBracketed { .. }) => h,
        Err(RootError::Function(never)) => match never {},
    };
    rk4(earth, thrust, n, tau)
}

/// One adaptive step of length `h`: RK4 by step doubling (a full step against two half
/// steps), accepted when the estimated local error is within 1 µm in position and 1 nm/s in
/// velocity, then extrapolated (Richardson, fifth order). Returns the new node and the next step
/// length (the step scaled by `0.9 err^(−1/5)` within [0.2, 2], at most `h_max`); on
/// rejection, `None` and the shorter step to retry with.
fn adaptive_step(
    earth: &Earth,
    thrust: f64,
    n: &FlightNode,
    h: f64,
    h_max: f64,
) -> (Option<FlightNode>, f64) {
    const TOL_X_M: f64 = 1e-6;
    const TOL_V_M_S: f64 = 1e-9;
    let full = rk4(earth, thrust, n, h);
    let half = rk4(earth, thrust, &rk4(earth, thrust, n, 0.5 * h), 0.5 * h);
    let dx = (half.x_e - full.x_e) / 15.0;
    let dv = (half.v_e - full.v_e) / 15.0;
    let err = (dx.norm() / TOL_X_M).max(dv.norm() / TOL_V_M_S);
    let factor = if err > 0.0 {
        (0.9 * err.powf(-0.2)).clamp(0.2, 2.0)
    } else {
        2.0
    };
    let next_h = (h * factor).min(h_max);
    if err <= 1.0 {
        let node = FlightNode {
            t_s: half.t_s,
            x_e: half.x_e + dx,
            v_e: half.v_e + dv,
        };
        (Some(node), next_h)
    } else {
        (None, next_h)
    }
}

/// Fly the mission at a launch elevation.
pub fn fly(earth: &Earth, spec: &FlightSpec, elevation_deg: f64) -> Result<Flight, MissionError> {
    let c_l = spec.launch.c_ned_to_ecef();
    let (se, ce) = elevation_deg.to_radians().sin_cos();
    let (sa, ca) = spec.azimuth_deg.to_radians().sin_cos();
    let dir_ned = Vector3::new(ce * ca, ce * sa, -se);
    let start = FlightNode {
        t_s: 0.0,
        x_e: spec.launch.to_ecef(),
        v_e: c_l * dir_ned * spec.initial_speed_m_s,
    };
    let thrust = thrust_m_s2(spec);
    let mut nodes = vec![start];
    let mut burnout_index = None;
    let mut alt = altitude_m(&start.x_e);
    let (mut apogee_m, mut apogee_time_s) = (alt, 0.0);
    // Start small: at launch the speed is tiny and the thrust turns it fast.
    let mut h = spec.step_s.min(1e-3);
    loop {
        let n = *nodes.last().expect("non-empty");
        if n.t_s > spec.max_time_s {
            return Err(MissionError::NoImpact {
                max_time_s: spec.max_time_s,
            });
        }
        let boosting = burnout_index.is_none();
        let th = if boosting { thrust } else { 0.0 };
        let (accepted, next_h) = adaptive_step(earth, th, &n, h, spec.step_s);
        let Some(next) = accepted else {
            h = next_h;
            continue;
        };
        let h_taken = h;
        h = next_h;
        let alt_next = altitude_m(&next.x_e);
        if boosting && alt_next >= spec.burnout_altitude_m {
            let bo = locate(earth, th, &n, h_taken, spec.burnout_altitude_m);
            nodes.push(bo);
            burnout_index = Some(nodes.len() - 1);
            alt = spec.burnout_altitude_m;
            continue;
        }
        if alt_next <= spec.impact_altitude_m && alt_next < alt {
            if boosting {
                return Err(MissionError::NoBurnout {
                    elevation_deg,
                    burnout_altitude_m: spec.burnout_altitude_m,
                    t_s: next.t_s,
                });
            }
            nodes.push(locate(earth, 0.0, &n, h_taken, spec.impact_altitude_m));
            break;
        }
        if alt_next > apogee_m {
            apogee_m = alt_next;
            apogee_time_s = next.t_s;
        }
        alt = alt_next;
        nodes.push(next);
    }
    let burnout_index = burnout_index.expect("impact only after burnout");
    let interval_accel = nodes
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            let th = if i < burnout_index { thrust } else { 0.0 };
            (
                accel(earth, th, &w[0].x_e, &w[0].v_e),
                accel(earth, th, &w[1].x_e, &w[1].v_e),
            )
        })
        .collect();
    Ok(Flight {
        spec: *spec,
        elevation_deg,
        nodes,
        burnout_index,
        apogee_m,
        apogee_time_s,
        interval_accel,
        earth: *earth,
    })
}

/// Ground range of a flight: the WGS-84 geodesic from launch to impact (m).
pub fn geodesic_range_m(a: &Geodetic, b: &Geodetic) -> f64 {
    use geographiclib_rs::{Geodesic, InverseGeodesic};
    Geodesic::wgs84().inverse(
        a.latitude_rad.to_degrees(),
        a.longitude_rad.to_degrees(),
        b.latitude_rad.to_degrees(),
        b.longitude_rad.to_degrees(),
    )
}

impl Flight {
    pub fn burnout(&self) -> &FlightNode {
        &self.nodes[self.burnout_index]
    }

    pub fn impact(&self) -> &FlightNode {
        self.nodes.last().expect("non-empty")
    }

    pub fn flight_time_s(&self) -> f64 {
        self.impact().t_s
    }

    pub fn impact_geodetic(&self) -> Geodetic {
        ecef_to_geodetic(&self.impact().x_e)
    }

    pub fn ground_range_m(&self) -> f64 {
        geodesic_range_m(&self.spec.launch, &self.impact_geodetic())
    }

    /// Whether the thrust is on in the interval that starts at node `i`.
    fn boosting_after(&self, i: usize) -> bool {
        i < self.burnout_index
    }

    /// Specific force in E at `t_s`: the thrust during the boost, zero in the coast.
    pub fn specific_force_e(&self, t_s: f64) -> Vector3<f64> {
        self.thrust_e(t_s, &self.sample(t_s).v_e)
    }

    /// The thrust vector at `t_s` for the velocity `v_e` there.
    fn thrust_e(&self, t_s: f64, v_e: &Vector3<f64>) -> Vector3<f64> {
        let on = t_s < self.burnout().t_s;
        thrust_vector(if on { thrust_m_s2(&self.spec) } else { 0.0 }, v_e)
    }

    /// Position and velocity at `t_s` ∈ [0, t_f] by cubic Hermite interpolation between the
    /// RK4 nodes (position with velocity, velocity with acceleration), and the thrust of the
    /// interval.
    pub fn interpolate(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
        let i = self
            .nodes
            .partition_point(|n| n.t_s <= t_s)
            .clamp(1, self.nodes.len() - 1)
            - 1;
        let (n0, n1) = (&self.nodes[i], &self.nodes[i + 1]);
        let (a0, a1) = &self.interval_accel[i];
        let thrust = if self.boosting_after(i) {
            thrust_m_s2(&self.spec)
        } else {
            0.0
        };
        let h = n1.t_s - n0.t_s;
        let s = ((t_s - n0.t_s) / h).clamp(0.0, 1.0);
        let (h00, h10, h01, h11) = hermite_basis(s);
        let x = n0.x_e * h00 + n0.v_e * (h10 * h) + n1.x_e * h01 + n1.v_e * (h11 * h);
        let v = n0.v_e * h00 + a0 * (h10 * h) + n1.v_e * h01 + a1 * (h11 * h);
        (x, v, thrust)
    }

    /// Position, velocity and acceleration at `t_s` ∈ [0, t_f]: the dense output of the
    /// integration, the acceleration from the equations of motion.
    pub fn sample(&self, t_s: f64) -> MotionSample {
        let (x, v, thrust) = self.interpolate(t_s);
        MotionSample {
            x_e: x,
            v_e: v,
            a_e: accel(&self.earth, thrust, &x, &v),
        }
    }

    /// Everything F depends on at `t_s`, for a platform following `profile` (whose I frame is
    /// E at launch). The specific force is the thrust itself (exactly zero in the coast).
    pub fn kinematics(&self, profile: &dyn AttitudeProfile, t_s: f64) -> Kinematics {
        let (x, v, thrust) = self.interpolate(t_s);
        let att = profile.sample(t_s);
        let c_p_to_e = self.earth.c_i_to_e(t_s) * att.c_p_to_i;
        let f_e = thrust_vector(thrust, &v);
        Kinematics {
            t_s,
            x_e: x,
            v_e: v,
            f_e,
            c_p_to_e,
            input: crate::model::instrument::SensorInput {
                omega_ip_p: att.omega_ip_p,
                f_p: c_p_to_e.transpose() * f_e,
                omega_dot_ip_p: att.omega_dot_ip_p,
            },
            input_error_map: None,
        }
    }
}
