//! The ballistic mission and its miss covectors (thesis §2.4, eq. 2.19–2.31; MODEL.md
//! "Mission and covector").
//!
//! **Flight.** From a launch site, along an azimuth and a launch elevation, at an initial speed,
//! the vehicle thrusts with specific force `T = thrust_g · g₀` along its ECEF velocity until
//! it reaches the burnout altitude, then coasts under gravity until impact at the impact
//! altitude (both geodetic):
//! `ẋ = v`, `v̇ = −μx/|x|³ + T v/|v| − 2[Ω×]v − [Ω×]²x` (eq. 2.19–2.20). It is integrated
//! with the classical RK4 method at a fixed step, burnout and impact located as events by
//! root-finding on the length of the last step (not the nearest step). The launch elevation is
//! solved for a requested WGS-84 geodesic ground range (Karney's algorithm, `geographiclib-rs`)
//! on the lofted branch (elevations above the one of maximum range).
//!
//! **Covectors.** At impact, `u_UP` is the geodetic normal, `u_DR` the normalized horizontal
//! part of the ECEF impact velocity and `u_CR = u_UP × u_DR`. The fixed-time miss is
//! `u_kᵀ δx(t_f)` (eq. 2.22–2.23), so `λ_k(t_f) = [u_k; 0]` (eq. 2.28–2.29); the ground-impact
//! miss moves a position error along the velocity back to the surface,
//! `δx − v (u_UPᵀδx)/(u_UPᵀv)`, so its position covector is
//! `u_k − u_UP (u_kᵀv)/(u_UPᵀv)`. Both are propagated backwards by `λ(t) = Φᵀ(t_f, t) λ(t_f)`
//! (eq. 2.31) with the error model of [`crate::dynamics`], written for the block structure
//! `Φ = [[Φ_nn, Φ_ni], [0, I]]`:
//!
//! * `λ_n(t) = Φ_nnᵀ(t_f, t) λ_n(t_f)`, i.e. `λ̇_n = −F_nnᵀ λ_n` integrated backwards by RK4
//!   (F_nn depends on the trajectory only, not on the attitude);
//! * `λ_i(t_0) = λ_i(t_f) + ∫ F_niᵀ(t) λ_n(t) dt`, by Gauss–Legendre quadrature on each step,
//!   `λ_n` between the RK4 nodes by cubic Hermite interpolation (λ̇_n is known at the nodes).
//!
//! The instrument part `λ_i(t_0)` is the sensitivity of each miss to each instrument error
//! (m per unit of the error). With a calibrated instrument covariance `P_ii`, the mission
//! index of Figures 6-9 and 6-10 is `Σ_k λ_{k,i}ᵀ P_ii λ_{k,i}` (§6.2), the 2×2 miss covariance
//! `Λᵀ P_ii Λ` gives the 1σ misses and the CEP.

use crate::attitude::{AttitudeProfile, BaseballStitch, Stabilized};
use crate::dynamics::Kinematics;
use crate::earth::{ecef_to_geodetic, Earth, Geodetic, G0_M_S2};
use crate::fixture::FixtureSample;
use crate::instrument::{ErrorModel, Triad};
use crate::state::{nav, NAV_DIM};
use nalgebra::{DMatrix, DVector, Matrix2, Vector3};
use serde::{Deserialize, Serialize};

/// Why a mission could not be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    #[error(
        "a launch at {elevation_deg:.3}° elevation never reaches the burnout altitude of \
         {burnout_altitude_m} m (it tips over under thrust and lands after {t_s:.1} s)"
    )]
    NoBurnout {
        elevation_deg: f64,
        burnout_altitude_m: f64,
        t_s: f64,
    },
    #[error("the flight did not reach impact within {max_time_s} s")]
    NoImpact { max_time_s: f64 },
    #[error(
        "ground range {requested_m:.0} m cannot be reached with this vehicle: reachable \
         {min_m:.0} m … {max_m:.0} m (lofted branch, elevations {max_range_elevation_deg:.2}° … \
         {max_elevation_deg:.2}°)"
    )]
    Unreachable {
        requested_m: f64,
        min_m: f64,
        max_m: f64,
        max_range_elevation_deg: f64,
        max_elevation_deg: f64,
    },
}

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
    /// RK4 step of the flight integration (s).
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
    earth: Earth,
}

fn thrust_m_s2(spec: &FlightSpec) -> f64 {
    spec.thrust_g * G0_M_S2
}

/// `v̇` of eq. 2.20, with the thrust on or off.
fn accel(earth: &Earth, thrust: f64, x: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let w = earth.omega_ie_e();
    earth.gravity_e(x) - 2.0 * w.cross(v) - w.cross(&w.cross(x)) + thrust_vector(thrust, v)
}

/// The specific force of the boost, `T v/|v|`, or zero when the thrust is off.
fn thrust_vector(thrust: f64, v: &Vector3<f64>) -> Vector3<f64> {
    if thrust > 0.0 {
        thrust * v / v.norm()
    } else {
        Vector3::zeros()
    }
}

fn rk4(earth: &Earth, thrust: f64, n: &FlightNode, h: f64) -> FlightNode {
    let f = |x: &Vector3<f64>, v: &Vector3<f64>| (*v, accel(earth, thrust, x, v));
    let (k1x, k1v) = f(&n.x_e, &n.v_e);
    let (k2x, k2v) = f(&(n.x_e + k1x * (h / 2.0)), &(n.v_e + k1v * (h / 2.0)));
    let (k3x, k3v) = f(&(n.x_e + k2x * (h / 2.0)), &(n.v_e + k2v * (h / 2.0)));
    let (k4x, k4v) = f(&(n.x_e + k3x * h), &(n.v_e + k3v * h));
    FlightNode {
        t_s: n.t_s + h,
        x_e: n.x_e + (k1x + 2.0 * k2x + 2.0 * k3x + k4x) * (h / 6.0),
        v_e: n.v_e + (k1v + 2.0 * k2v + 2.0 * k3v + k4v) * (h / 6.0),
    }
}

/// The cubic Hermite basis `(h00, h10, h01, h11)` at `s ∈ [0, 1]`: a value interpolates as
/// `h00 y0 + h10 h y0' + h01 y1 + h11 h y1'` over an interval of length h.
fn hermite_basis(s: f64) -> (f64, f64, f64, f64) {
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

/// Root of `f` in the bracket `[a, b]` (`f(a)`, `f(b)` of opposite signs) by the Illinois
/// variant of regula falsi; stops when the bracket is shorter than `x_tol` or `|f| ≤ f_tol`.
/// Returns the last point evaluated, or `Err` of `f`'s first error.
pub fn illinois<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    x_tol: f64,
    f_tol: f64,
) -> Result<f64, E> {
    if fa.abs() <= f_tol {
        return Ok(a);
    }
    if fb.abs() <= f_tol {
        return Ok(b);
    }
    let mut side = 0;
    let mut c = 0.5 * (a + b);
    for _ in 0..200 {
        c = (a * fb - b * fa) / (fb - fa);
        if !c.is_finite() || c <= a.min(b) || c >= a.max(b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c)?;
        if fc.abs() <= f_tol || (b - a).abs() < x_tol {
            break;
        }
        if fc.signum() == fb.signum() {
            b = c;
            fb = fc;
            if side == -1 {
                fa /= 2.0;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb /= 2.0;
            }
            side = 1;
        }
    }
    Ok(c)
}

/// The node where the altitude crosses `target` within the RK4 step `(0, h]` from `n`,
/// located on the length of the step (to 1e-10 s).
fn locate(earth: &Earth, thrust: f64, n: &FlightNode, h: f64, target: f64) -> FlightNode {
    let g = |tau: f64| Ok::<f64, ()>(altitude_m(&rk4(earth, thrust, n, tau).x_e) - target);
    let f0 = altitude_m(&n.x_e) - target;
    let fh = g(h).expect("infallible");
    let tau = illinois(g, (0.0, f0), (h, fh), 1e-10, 0.0).expect("infallible");
    rk4(earth, thrust, n, tau)
}

/// One adaptive step: RK4 by step doubling (a full step against two half steps), accepted
/// when the estimated local error is within `tol` (position 1 µm and velocity 1 nm/s per step
/// at `tol = 1`), then extrapolated (Richardson, fifth order). Returns the new node and the next
/// step length; on rejection, `None` and the shorter step to retry with.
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
    fn interpolate(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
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
    pub fn sample(&self, t_s: f64) -> FixtureSample {
        let (x, v, thrust) = self.interpolate(t_s);
        FixtureSample {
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
            input: crate::instrument::SensorInput {
                omega_ip_p: att.omega_ip_p,
                f_p: c_p_to_e.transpose() * f_e,
            },
        }
    }

    /// The impact frame: up (geodetic normal), downrange, crossrange.
    pub fn miss_axes(&self) -> MissAxes {
        let imp = self.impact();
        let g = ecef_to_geodetic(&imp.x_e);
        let u_up = -g.c_ned_to_ecef().column(2).into_owned();
        let horiz = imp.v_e - u_up * imp.v_e.dot(&u_up);
        let u_dr = horiz.normalize();
        MissAxes {
            u_up,
            u_dr,
            u_cr: u_up.cross(&u_dr),
            v_impact_e: imp.v_e,
        }
    }
}

/// The impact frame and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissAxes {
    pub u_up: Vector3<f64>,
    pub u_dr: Vector3<f64>,
    pub u_cr: Vector3<f64>,
    pub v_impact_e: Vector3<f64>,
}

/// Which miss is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovectorForm {
    /// Position error at the nominal impact time, projected (eq. 2.22–2.23).
    FixedTime,
    /// Position error carried along the velocity back to the ground.
    GroundImpact,
}

impl CovectorForm {
    pub fn as_str(self) -> &'static str {
        match self {
            CovectorForm::FixedTime => "fixed_time",
            CovectorForm::GroundImpact => "ground_impact",
        }
    }
}

impl MissAxes {
    /// Position covectors at t_f of the downrange and crossrange miss.
    pub fn position_covectors(&self, form: CovectorForm) -> [Vector3<f64>; 2] {
        let to_ground = |u: Vector3<f64>| match form {
            CovectorForm::FixedTime => u,
            CovectorForm::GroundImpact => {
                u - self.u_up * (u.dot(&self.v_impact_e) / self.u_up.dot(&self.v_impact_e))
            }
        };
        [to_ground(self.u_dr), to_ground(self.u_cr)]
    }
}

/// Solve the launch elevation for a ground range, on the lofted branch.
///
/// A scan in 1.5° steps downwards from 89.5° follows the lofted branch, where the range grows
/// as the elevation falls, until it passes the range (a bracket) or the branch ends (the range
/// stops growing, or the flight fails: the boundary is then bisected). Without a bracket the
/// branch's maximum is searched between the scan's points ([`lofted_branch_maximum`]): a
/// range up to it lies between the maximum's elevation and the scan point above, and only a
/// range beyond it is [`MissionError::Unreachable`], with the interval the branch reaches.
/// The bracket is refined by the Illinois method until the range is within `tol_m`.
pub fn solve_for_range(
    earth: &Earth,
    spec: &FlightSpec,
    range_m: f64,
    tol_m: f64,
) -> Result<Flight, MissionError> {
    let max_el = 89.5;
    let range_at = |el: f64| fly(earth, spec, el).map(|f| f.ground_range_m());
    let r_top = range_at(max_el)?;
    // Scan down the lofted branch, where the range grows as the elevation falls, until the
    // range is passed (a bracket), or the branch ends: the range stops growing, or the flight
    // fails (it tips over under thrust, or does not come down). At a failure the boundary is
    // bisected, since the longest ranges lie just before it.
    let mut prev = (max_el, r_top);
    let mut bracket = None;
    if range_m >= r_top {
        let mut el = max_el;
        while el > 2.0 && bracket.is_none() {
            el -= 1.5;
            match range_at(el) {
                Ok(r) if r >= range_m => bracket = Some((el, prev.0)),
                Ok(r) if r > prev.1 => prev = (el, r),
                Ok(_) => break,
                Err(_) => {
                    let (mut bad, mut good) = (el, prev.0);
                    for _ in 0..40 {
                        let mid = 0.5 * (bad + good);
                        match range_at(mid) {
                            Ok(r) if r >= range_m => {
                                bracket = Some((mid, good));
                                break;
                            }
                            Ok(r) if r > prev.1 => {
                                prev = (mid, r);
                                good = mid;
                            }
                            _ => bad = mid,
                        }
                    }
                    break;
                }
            }
        }
    }
    if bracket.is_none() && range_m >= r_top {
        // The scan stepped over the branch's maximum (it lies within 1.5° of the last point
        // that grew): search it, and bracket between it and a point above it, where the
        // range is still short of the request (the last point that grew, or 89.5°).
        let (el_max, r_max) = lofted_branch_maximum(earth, spec, max_el, r_top);
        if r_max >= range_m {
            let hi = if prev.0 > el_max { prev.0 } else { max_el };
            bracket = Some((el_max, hi));
        }
    }
    let Some((lo, hi)) = bracket else {
        let (max_range_elevation_deg, max_m) = lofted_branch_maximum(earth, spec, max_el, r_top);
        return Err(MissionError::Unreachable {
            requested_m: range_m,
            min_m: r_top,
            max_m: max_m.max(prev.1),
            max_range_elevation_deg,
            max_elevation_deg: max_el,
        });
    };
    // On the lofted branch the range falls as the elevation rises: f(lo) ≥ 0 ≥ f(hi); widen
    // once if a boundary point missed.
    let f = |el: f64| fly(earth, spec, el).map(|fl| fl.ground_range_m() - range_m);
    let mut a = (lo, f(lo)?);
    let b = (hi, f(hi)?);
    if a.1.signum() == b.1.signum() {
        let el = (lo - 1.5).max(0.6);
        a = (el, f(el)?);
    }
    let el = illinois(f, a, b, 1e-12, tol_m)?;
    fly(earth, spec, el)
}

/// The largest range of the lofted branch below `max_el` and its elevation (for the message
/// of an unreachable range): a 1.5° scan down from `max_el`, refined by golden-section search.
fn lofted_branch_maximum(earth: &Earth, spec: &FlightSpec, max_el: f64, r_top: f64) -> (f64, f64) {
    let range_at = |el: f64| fly(earth, spec, el).map(|f| f.ground_range_m()).ok();
    let mut best = (max_el, r_top);
    let mut el = max_el;
    while el > 2.0 {
        el -= 1.5;
        match range_at(el) {
            Some(r) if r > best.1 => best = (el, r),
            _ => break,
        }
    }
    // The maximum lies within 1.5° of the best scanned elevation (or at the end of the
    // branch, where flights start to fail); refine where flights succeed.
    let (mut a, mut b) = (best.0 - 1.5, (best.0 + 1.5).min(max_el));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..30 {
        let c = b - phi * (b - a);
        let d = a + phi * (b - a);
        let (rc, rd) = (range_at(c), range_at(d));
        if let Some(r) = rc.filter(|r| *r > best.1) {
            best = (c, r);
        }
        if let Some(r) = rd.filter(|r| *r > best.1) {
            best = (d, r);
        }
        if rc.unwrap_or(f64::NEG_INFINITY) > rd.unwrap_or(f64::NEG_INFINITY) {
            b = d;
        } else {
            a = c;
        }
    }
    best
}

/// How the platform moves during the flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum MissionPlatform {
    /// ω = 0: axes fixed in I (the launch site's NED at launch).
    Stabilized,
    /// The baseball stitch at this rate, starting from the launch site's NED.
    Slewing { rate_rad_s: f64 },
}

impl MissionPlatform {
    /// The flight's attitude profile; its I frame is E at launch.
    pub fn profile(&self, launch: &Geodetic) -> Box<dyn AttitudeProfile> {
        let c_l_to_i = launch.c_ned_to_ecef();
        match *self {
            MissionPlatform::Stabilized => Box::new(Stabilized { c_p_to_i: c_l_to_i }),
            MissionPlatform::Slewing { rate_rad_s } => Box::new(BaseballStitch {
                c0_p_to_i: c_l_to_i,
                rate_rad_s,
            }),
        }
    }
}

/// Settings of the covector sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CovectorConfig {
    /// RK4 step of the backward `λ_n` sweep, and the quadrature interval (s).
    pub step_s: f64,
    /// Gauss–Legendre points per step for `∫ F_niᵀ λ_n dt`.
    pub gauss_points: usize,
}

impl Default for CovectorConfig {
    fn default() -> Self {
        Self {
            step_s: 0.3,
            gauss_points: 3,
        }
    }
}

/// Gauss–Legendre nodes and weights on [0, 1] (Golub–Welsch: eigen-decomposition of the
/// Jacobi matrix of the Legendre polynomials).
pub fn gauss_legendre_unit(n: usize) -> Vec<(f64, f64)> {
    let j = DMatrix::from_fn(n, n, |r, c| {
        if r.abs_diff(c) == 1 {
            let k = r.max(c) as f64;
            k / (4.0 * k * k - 1.0).sqrt()
        } else {
            0.0
        }
    });
    let e = j.symmetric_eigen();
    let mut out: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let x = e.eigenvalues[i];
            let w = 2.0 * e.eigenvectors[(0, i)].powi(2);
            (0.5 * (x + 1.0), 0.5 * w)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

type Vector9 = nalgebra::SVector<f64, NAV_DIM>;

/// The blocks of `F_nn` that its transpose needs: `G − [Ω×]²` (symmetric), Ω and f^E.
struct AdjointBlocks {
    g_minus_w2: nalgebra::Matrix3<f64>,
    omega: Vector3<f64>,
    f_e: Vector3<f64>,
}

impl AdjointBlocks {
    fn new(earth: &Earth, x_e: &Vector3<f64>, f_e: &Vector3<f64>) -> Self {
        let w = crate::notation::skew(&earth.omega_ie_e());
        Self {
            g_minus_w2: earth.gravity_gradient_e(x_e) - w * w,
            omega: earth.omega_ie_e(),
            f_e: *f_e,
        }
    }

    /// `F_nnᵀ λ` from the blocks of [`f_nn`]: with `W = [Ω×]` (Wᵀ = −W, [f×]ᵀ = −[f×]),
    /// `(Fᵀλ)_x = (G − W²) λ_v`, `(Fᵀλ)_v = λ_x + 2 Ω×λ_v`, `(Fᵀλ)_φ = −f×λ_v + Ω×λ_φ`.
    fn f_nn_transpose_times(&self, l: &Vector9) -> Vector9 {
        let lx = l.fixed_rows::<3>(nav::POSITION_ROW);
        let lv: Vector3<f64> = l.fixed_rows::<3>(nav::VELOCITY_ROW).into_owned();
        let lp: Vector3<f64> = l.fixed_rows::<3>(nav::ATTITUDE_ROW).into_owned();
        let mut out = Vector9::zeros();
        out.fixed_rows_mut::<3>(nav::POSITION_ROW)
            .copy_from(&(self.g_minus_w2 * lv));
        out.fixed_rows_mut::<3>(nav::VELOCITY_ROW)
            .copy_from(&(lx + 2.0 * self.omega.cross(&lv)));
        out.fixed_rows_mut::<3>(nav::ATTITUDE_ROW)
            .copy_from(&(self.omega.cross(&lp) - self.f_e.cross(&lv)));
        out
    }
}

/// `out[:, c] += w · F_niᵀ λ_n[c]` at `k` for every covector c: `S_jᵀ (Cᵀ λ_v)` for
/// accelerometer terms, `−S_jᵀ (Cᵀ λ_φ)` for gyro terms (the transpose of `F_ni`).
fn add_instrument_rate(
    model: &ErrorModel,
    k: &Kinematics,
    lam: &[Vector9],
    w: f64,
    out: &mut DMatrix<f64>,
) {
    let ct = k.c_p_to_e.transpose();
    let mut mu_v = [Vector3::zeros(); 8];
    let mut mu_phi = [Vector3::zeros(); 8];
    for (c, l) in lam.iter().enumerate() {
        mu_v[c] = ct * l.fixed_rows::<3>(nav::VELOCITY_ROW) * w;
        mu_phi[c] = -(ct * l.fixed_rows::<3>(nav::ATTITUDE_ROW)) * w;
    }
    for t in model.terms() {
        let mu = match t.term.triad() {
            Triad::Accel => &mu_v,
            Triad::Gyro => &mu_phi,
        };
        for (c, m) in mu.iter().enumerate().take(lam.len()) {
            let mut acc = Vector3::zeros();
            t.term.add_transpose_product(m, &k.input, &mut acc);
            let mut dst = out.fixed_view_mut::<3, 1>(t.range.start, c);
            dst += acc;
        }
    }
}

/// Propagate covectors given at t_f (full state vectors, one per column, at most 8) back to
/// launch: returns `λ(t_0) = Φᵀ(t_f, t_0) λ(t_f)` column by column.
pub fn propagate_covectors(
    model: &ErrorModel,
    flight: &Flight,
    profile: &dyn AttitudeProfile,
    lambda_tf: &DMatrix<f64>,
    config: &CovectorConfig,
) -> DMatrix<f64> {
    let earth = &flight.earth;
    assert!(lambda_tf.ncols() <= 8, "at most 8 covectors at once");
    let t_f = flight.flight_time_s();
    let mut ends: Vec<f64> = vec![0.0, flight.burnout().t_s, t_f];
    ends.extend(profile.events(t_f));
    ends.sort_by(f64::total_cmp);
    ends.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let gl = gauss_legendre_unit(config.gauss_points);

    let mut lam: Vec<Vector9> = (0..lambda_tf.ncols())
        .map(|c| lambda_tf.fixed_view::<NAV_DIM, 1>(0, c).into_owned())
        .collect();
    let mut out = lambda_tf.clone();
    // In reversed time s = t_b − t the adjoint is dλ/ds = F_nnᵀ λ, by blocks.
    let rate = |f: &AdjointBlocks, l: &Vector9| f.f_nn_transpose_times(l);
    let f_at = |t: f64| {
        let (x, v, thrust) = flight.interpolate(t);
        AdjointBlocks::new(earth, &x, &thrust_vector(thrust, &v))
    };
    let mut la = lam.clone();
    let mut da = lam.clone();
    let mut db = lam.clone();
    let mut lt = lam.clone();
    for seg in ends.windows(2).rev() {
        let (t0, t1) = (seg[0], seg[1]);
        let steps = crate::filter::steps_in_span(t1 - t0, config.step_s);
        let h = (t1 - t0) / steps as f64;
        // Evaluate a segment's ends from inside it (the thrust switches off at burnout).
        let eps = 1e-9 * h;
        let mut f_b = f_at(t1 - eps);
        for i in (0..steps).rev() {
            let ta = t0 + i as f64 * h;
            let f_m = f_at(ta + 0.5 * h);
            let f_a = f_at(ta + eps);
            for c in 0..lam.len() {
                let lb = lam[c];
                let k1 = rate(&f_b, &lb);
                let k2 = rate(&f_m, &(lb + k1 * (h / 2.0)));
                let k3 = rate(&f_m, &(lb + k2 * (h / 2.0)));
                let k4 = rate(&f_a, &(lb + k3 * h));
                la[c] = lb + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
                // Time derivatives λ̇ = −dλ/ds at both ends, for the Hermite interpolant.
                db[c] = -k1;
                da[c] = -rate(&f_a, &la[c]);
            }
            // ∫ F_niᵀ λ_n over [ta, ta + h].
            for &(s, w) in &gl {
                let (h00, h10, h01, h11) = hermite_basis(s);
                for c in 0..lam.len() {
                    lt[c] = la[c] * h00 + da[c] * (h10 * h) + lam[c] * h01 + db[c] * (h11 * h);
                }
                let k = flight.kinematics(profile, ta + s * h);
                add_instrument_rate(model, &k, &lt, w * h, &mut out);
            }
            lam.copy_from_slice(&la);
            f_b = f_a;
        }
    }
    for (c, l) in lam.iter().enumerate() {
        out.fixed_view_mut::<NAV_DIM, 1>(0, c).copy_from(l);
    }
    out
}

/// The downrange and crossrange covectors of one form, at t_0 and t_f.
#[derive(Debug, Clone, PartialEq)]
pub struct MissCovectors {
    pub form: CovectorForm,
    /// `λ_DR(t_0)`, `λ_CR(t_0)` (full state vectors).
    pub downrange_t0: DVector<f64>,
    pub crossrange_t0: DVector<f64>,
    pub downrange_tf: DVector<f64>,
    pub crossrange_tf: DVector<f64>,
}

/// Covectors of every requested form for a flight and platform.
pub fn miss_covectors(
    model: &ErrorModel,
    flight: &Flight,
    platform: &MissionPlatform,
    forms: &[CovectorForm],
    config: &CovectorConfig,
) -> Vec<MissCovectors> {
    let n = model.layout().dim();
    let axes = flight.miss_axes();
    let mut lam_tf = DMatrix::zeros(n, 2 * forms.len());
    for (j, form) in forms.iter().enumerate() {
        let [dr, cr] = axes.position_covectors(*form);
        lam_tf.fixed_view_mut::<3, 1>(0, 2 * j).copy_from(&dr);
        lam_tf.fixed_view_mut::<3, 1>(0, 2 * j + 1).copy_from(&cr);
    }
    let profile = platform.profile(&flight.spec.launch);
    let lam_t0 = propagate_covectors(model, flight, profile.as_ref(), &lam_tf, config);
    forms
        .iter()
        .enumerate()
        .map(|(j, form)| MissCovectors {
            form: *form,
            downrange_t0: lam_t0.column(2 * j).into_owned(),
            crossrange_t0: lam_t0.column(2 * j + 1).into_owned(),
            downrange_tf: lam_tf.column(2 * j).into_owned(),
            crossrange_tf: lam_tf.column(2 * j + 1).into_owned(),
        })
        .collect()
}

/// The navigated position at the nominal impact time when the IMU has instrument errors
/// `theta` (full state vector; only the instrument part is read): the nonlinear strapdown
/// navigation of [`crate::truth`] (RK4, steps of at most `step_s`, burnout a breakpoint) fed
/// with the true flight's readings plus their errors, from the true launch state.
pub fn navigated_impact(
    earth: &Earth,
    model: &ErrorModel,
    flight: &Flight,
    platform: &MissionPlatform,
    theta: &DVector<f64>,
    step_s: f64,
) -> Vector3<f64> {
    use crate::truth::{ImuReading, NavState};
    use nalgebra::{Rotation3, UnitQuaternion};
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
        let input = crate::instrument::SensorInput {
            omega_ip_p: att.omega_ip_p,
            f_p: (earth.c_i_to_e(t) * att.c_p_to_i).transpose() * f_e,
        };
        let r = crate::sensor::erroneous(model, &input, theta);
        ImuReading {
            omega_ip_p: r.omega_ip_p,
            f_p: r.f_p,
        }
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

/// The miss that an instrument covariance leaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissStatistics {
    /// `λ_DRᵀ P_ii λ_DR + λ_CRᵀ P_ii λ_CR` (m²), the index of Figures 6-9 and 6-10.
    pub index_m2: f64,
    pub sigma_downrange_m: f64,
    pub sigma_crossrange_m: f64,
    /// Downrange/crossrange correlation coefficient.
    pub correlation: f64,
    /// Exact circular error probable of the 2×2 miss covariance (m).
    pub cep_m: f64,
}

/// The instrument part of a covector.
pub fn instrument_part(model: &ErrorModel, lam: &DVector<f64>) -> DVector<f64> {
    let r = model.layout().instrument_range();
    lam.rows(r.start, r.len()).into_owned()
}

impl MissCovectors {
    /// The 2×2 downrange/crossrange miss covariance `Λᵀ P_ii Λ` of the instrument errors in
    /// `p` (a full covariance; only its instrument block is used).
    pub fn miss_covariance(&self, model: &ErrorModel, p: &DMatrix<f64>) -> Matrix2<f64> {
        let r = model.layout().instrument_range();
        let pii = p.view((r.start, r.start), (r.len(), r.len()));
        let a = instrument_part(model, &self.downrange_t0);
        let b = instrument_part(model, &self.crossrange_t0);
        let pa = pii * &a;
        let pb = pii * &b;
        Matrix2::new(a.dot(&pa), a.dot(&pb), b.dot(&pa), b.dot(&pb))
    }

    pub fn statistics(&self, model: &ErrorModel, p: &DMatrix<f64>) -> MissStatistics {
        let m = self.miss_covariance(model, p);
        let (sd, sc) = (m[(0, 0)].sqrt(), m[(1, 1)].sqrt());
        MissStatistics {
            index_m2: m[(0, 0)] + m[(1, 1)],
            sigma_downrange_m: sd,
            sigma_crossrange_m: sc,
            correlation: if sd > 0.0 && sc > 0.0 {
                m[(0, 1)] / (sd * sc)
            } else {
                0.0
            },
            cep_m: cep_m(&m),
        }
    }

    /// The mission index `Σ_k λ_kᵀ P_ii λ_k` (m²) only.
    pub fn index_m2(&self, model: &ErrorModel, p: &DMatrix<f64>) -> f64 {
        let m = self.miss_covariance(model, p);
        m[(0, 0)] + m[(1, 1)]
    }
}

/// Probability that a zero-mean 2-D Gaussian with principal standard deviations `s1 ≥ s2`
/// lands within radius `r`. With `x = s1 ρ cos ψ`, `y = s2 ρ sin ψ` the density is the
/// standard normal in (ρ, ψ), and the circle is `ρ ≤ r/√(s1² cos²ψ + s2² sin²ψ)`, so
/// `P(r) = 1/(2π) ∫₀^{2π} (1 − exp(−r² / (2 (s1² cos²ψ + s2² sin²ψ)))) dψ`,
/// a smooth periodic integrand (even as s2 → 0), integrated by the trapezoidal rule.
pub fn probability_within(s1: f64, s2: f64, r: f64) -> f64 {
    let n = 720;
    let mut sum = 0.0;
    for i in 0..n {
        let psi = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
        let d = (s1 * psi.cos()).powi(2) + (s2 * psi.sin()).powi(2);
        sum += -(-0.5 * r * r / d).exp_m1();
    }
    sum / n as f64
}

/// Exact CEP of a 2×2 covariance: the radius with `P(r) = ½`, by bisection on
/// [`probability_within`]. A degenerate ellipse (s2 = 0) gives the 1-D median `0.6744897… s1`.
pub fn cep_m(cov: &Matrix2<f64>) -> f64 {
    let e = cov.symmetric_eigenvalues();
    let s1 = e.max().max(0.0).sqrt();
    let s2 = e.min().max(0.0).sqrt();
    if s1 == 0.0 {
        return 0.0;
    }
    if s2 == 0.0 {
        // A line: the 1-D median of |x|.
        return 0.674_489_750_196_081_7 * s1;
    }
    let (mut lo, mut hi) = (0.0, 1.2 * s1 + 1.2 * s2);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if probability_within(s1, s2, mid) < 0.5 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Contribution of each instrument-error block to the variance of one miss (m²): block `b`
/// alone gives `λ_bᵀ P_bb λ_b`; what the correlations between blocks add (negative when the
/// calibration has learnt how errors offset each other) is the entry `correlation`, so the
/// entries sum to `λ_iᵀ P_ii λ_i`.
pub fn budget_m2(
    model: &ErrorModel,
    lam: &DVector<f64>,
    p: &DMatrix<f64>,
) -> indexmap::IndexMap<String, f64> {
    let r = model.layout().instrument_range();
    let li = lam.rows(r.start, r.len());
    let total = li.dot(&(p.view((r.start, r.start), (r.len(), r.len())) * li));
    let mut out = indexmap::IndexMap::new();
    let mut sum = 0.0;
    for b in model.layout().instrument_blocks() {
        let lb = lam.rows(b.range.start, 3);
        let pb = p.view((b.range.start, b.range.start), (3, 3));
        let v = lb.dot(&(pb * lb));
        sum += v;
        out.insert(b.name.clone(), v);
    }
    // Below roundoff of the sum, the remainder is zero (an uncorrelated covariance).
    let rest = total - sum;
    let rest = if rest.abs() <= 1e-12 * total.abs() {
        0.0
    } else {
        rest
    };
    out.insert("correlation".to_string(), rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::f_nn;

    /// A range within the lofted branch's reach but beyond every 1.5° scan point (the issue's
    /// 1.9e7 m, where the maximum is about 1.9935e7 m) is solved; one beyond the maximum is
    /// unreachable with an interval that excludes it.
    #[test]
    fn ranges_near_the_branch_maximum_are_solved_or_refused_consistently() {
        let scenario = crate::scenario::Scenario::default();
        let (earth, spec) = (Earth::default(), scenario.flight_spec());
        let f = solve_for_range(&earth, &spec, 1.9e7, 0.1).unwrap();
        assert!(
            (f.ground_range_m() - 1.9e7).abs() <= 0.1,
            "{}",
            f.ground_range_m()
        );
        match solve_for_range(&earth, &spec, 1.999e7, 0.1) {
            Err(MissionError::Unreachable {
                requested_m,
                min_m,
                max_m,
                ..
            }) => assert!(min_m <= max_m && !(min_m..=max_m).contains(&requested_m)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn xval_cep_circular_and_degenerate_cases() {
        // Circular: CEP = σ √(2 ln 2).
        let c = cep_m(&Matrix2::new(4.0, 0.0, 0.0, 4.0));
        assert!(
            (c - 2.0 * (2.0f64 * 2.0f64.ln()).sqrt()).abs() < 1e-9,
            "{c}"
        );
        // Very elongated: tends to the 1-D median 0.6745 σ₁.
        let c = cep_m(&Matrix2::new(1.0, 0.0, 0.0, 1e-6));
        assert!((c - 0.674_489_75).abs() < 2e-3, "{c}");
        // Rotation invariance, and the 0.59(σ₁+σ₂) rule within its known ~3 % for σ₂/σ₁ = 0.5.
        let r = nalgebra::Rotation2::new(0.7).into_inner();
        let d = Matrix2::new(4.0, 0.0, 0.0, 1.0);
        let c1 = cep_m(&d);
        let c2 = cep_m(&(r * d * r.transpose()));
        assert!((c1 - c2).abs() < 1e-9);
        assert!((c1 / (0.59 * 3.0) - 1.0).abs() < 0.03, "{c1}");
    }

    /// The block formula of the adjoint equals the transpose of the full F_nn.
    #[test]
    fn adjoint_blocks_equal_the_transpose_of_f_nn() {
        let earth = Earth::default();
        let x = Geodetic::from_degrees(40.0, -60.0, 120_000.0).to_ecef();
        let f = Vector3::new(30.0, -50.0, 12.0);
        let l = Vector9::from_fn(|i, _| (i as f64 * 0.7).sin() + 0.1 * i as f64);
        let want = f_nn(&earth, &x, &f).tr_mul(&l);
        let got = AdjointBlocks::new(&earth, &x, &f).f_nn_transpose_times(&l);
        assert!(
            (want - got).norm() <= 1e-14 * want.norm(),
            "{want} vs {got}"
        );
    }

    #[test]
    fn xval_gauss_legendre_integrates_polynomials_exactly() {
        let gl = gauss_legendre_unit(8);
        let total: f64 = gl.iter().map(|p| p.1).sum();
        assert!((total - 1.0).abs() < 1e-14);
        // Degree 15 is exact: ∫₀¹ x¹⁵ dx = 1/16.
        let i15: f64 = gl.iter().map(|(x, w)| w * x.powi(15)).sum();
        assert!((i15 - 1.0 / 16.0).abs() < 1e-14);
    }
}
