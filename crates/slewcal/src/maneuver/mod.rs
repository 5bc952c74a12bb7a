//! Platform attitude profiles during calibration (MODEL.md "Platform attitude during
//! calibration", thesis §3.2, §6.1).
//!
//! A profile gives the platform attitude relative to inertial space, `C_P^I(t)`, and its
//! inertial body rate `ω_IP^P(t)` (what ideal gyros read), together with its *events* — the
//! times where the attitude jumps or the rate changes — which the filter makes breakpoints of
//! its integration grid. The platform attitude in E is then `C_P^E = C_I^E(t) C_P^I(t)` with
//! `C_I^E = R_z(−Ω_E t)`, so that `Ċ = C[ω×] − [Ω_E×]C`.
//!
//! Profiles here:
//! * [`Stabilized`]: `C_P^I` constant, ω = 0 (inertially stabilized dwell);
//! * [`SixPosition`]: six orthogonal orientations held fixed in I, switched either `ideal`
//!   (an instantaneous jump the navigation knows exactly) or `flown` (a constant-rate turn
//!   along the shortest rotation, sensed by the gyros);
//! * [`BaseballStitch`]: `C_P^I(t) = C_0 R_z(ωt) R_x(2ωt)`,
//!   `ω_IP^P = (2ω, ω sin 2ωt, ω cos 2ωt)` (eq. 3.9–3.10), whose mean over a period is zero
//!   (eq. 3.11);
//! * [`RateHistory`]: a body rate ramped linearly between rows, from a rate file or decided by
//!   a designer ([`crate::design`]), with an optional [`Reorientation`];
//! * [`BodySequence`]: a rate table's rotations about body axes relative to a site fixed in E,
//!   optionally smoothed (zero phase), e.g. PSINS's 19-position sequence
//!   ([`body_sequence::psins_19_position`]).
//!
//! A profile decided as the filter runs (the greedy optimal slew) is not a profile of its own:
//! it is a designer that extends a [`RateHistory`] at every fix
//! ([`crate::filter::DecidedProfile`]).

pub mod body_sequence;
pub mod ramp;
pub mod rate_history;

use crate::model::kinematics::AttitudeSample;
pub use body_sequence::{BodyRotation, BodySequence};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
pub use rate_history::{RateHistory, Reorientation};

/// A platform attitude history.
pub trait AttitudeProfile: Send + Sync {
    /// Attitude and body rate at `t_s`. At an event the value after the event is returned.
    fn sample(&self, t_s: f64) -> AttitudeSample;
    /// Events in `(0, duration_s)`: times where the attitude jumps or the rate is not smooth.
    fn events(&self, duration_s: f64) -> Vec<f64>;
    /// Every time in `(0, duration_s)` where the attitude or the rate is not smooth: the
    /// events, and for a rate history its rows (where a ramped rate has a kink; for a slew
    /// decided as the filter runs, the decision points so far). The filter's grid has a
    /// breakpoint at each, and an interpolation of sampled readings must not cross them.
    fn rate_breaks(&self, duration_s: f64) -> Vec<f64> {
        self.events(duration_s)
    }
}

/// How a six-position dwell changes orientation.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum SwitchKind {
    /// An instantaneous jump of C known exactly to the navigation (the thesis).
    Ideal,
    /// A constant-rate turn along the shortest rotation, sensed by the gyros.
    Flown,
}

impl SwitchKind {
    pub fn as_str(self) -> &'static str {
        match self {
            SwitchKind::Ideal => "ideal",
            SwitchKind::Flown => "flown",
        }
    }
}

/// Inertially stabilized platform: constant `C_P^I`, ω = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Stabilized {
    pub c_p_to_i: Matrix3<f64>,
}

impl AttitudeProfile for Stabilized {
    fn sample(&self, _t_s: f64) -> AttitudeSample {
        AttitudeSample::steady(self.c_p_to_i, Vector3::zeros())
    }
    fn events(&self, _duration_s: f64) -> Vec<f64> {
        Vec::new()
    }
}

/// `C = R_z(yaw) R_y(pitch) R_x(roll)` from `[roll, pitch, yaw]` in degrees: how a scenario
/// gives an orientation.
pub fn rpy_deg_to_matrix(rpy: &[f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(
        rpy[0].to_radians(),
        rpy[1].to_radians(),
        rpy[2].to_radians(),
    )
    .into_inner()
}

/// The thesis's six platform orientations as `[roll, pitch, yaw]` (deg) of `C_P^L` (platform
/// axes in the site's NED at t = 0): z down, z up, x down, x up, y down, y up (MODEL.md, §6.1;
/// I, R_x(180°), R_y(−90°), R_y(+90°), R_x(+90°), R_x(−90°)). The default of
/// `six_position.orientations_rpy_deg` and of [`six_position_default_orientations`]: one list.
pub const SIX_POSITION_DEFAULT_RPY_DEG: [[f64; 3]; 6] = [
    [0.0, 0.0, 0.0],
    [180.0, 0.0, 0.0],
    [0.0, -90.0, 0.0],
    [0.0, 90.0, 0.0],
    [90.0, 0.0, 0.0],
    [-90.0, 0.0, 0.0],
];

/// [`SIX_POSITION_DEFAULT_RPY_DEG`] as matrices `C_P^L`.
pub fn six_position_default_orientations() -> Vec<Matrix3<f64>> {
    SIX_POSITION_DEFAULT_RPY_DEG
        .iter()
        .map(rpy_deg_to_matrix)
        .collect()
}

/// Six-position dwell: each orientation held fixed in inertial space for `dwell_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct SixPosition {
    /// `C_P^I` of each slot.
    c_p_to_i: Vec<Matrix3<f64>>,
    /// For slot k ≥ 1, the body-frame rotation vector from slot k−1 to slot k.
    turn_rotvec_p: Vec<Vector3<f64>>,
    dwell_s: f64,
    switches: SwitchKind,
    turn_s: f64,
}

impl SixPosition {
    /// `c_site_to_i`: the fixture site's NED frame in I at t = 0; `orientations`: `C_P^L`
    /// (platform to site NED) of each slot.
    pub fn new(
        c_site_to_i: &Matrix3<f64>,
        orientations: &[Matrix3<f64>],
        dwell_s: f64,
        switches: SwitchKind,
        turn_s: f64,
    ) -> Self {
        let c_p_to_i: Vec<Matrix3<f64>> = orientations.iter().map(|c| c_site_to_i * c).collect();
        let turn_rotvec_p = c_p_to_i
            .windows(2)
            .map(|w| shortest_rotation_vector(&(w[0].transpose() * w[1])))
            .collect();
        Self {
            c_p_to_i,
            turn_rotvec_p,
            dwell_s,
            switches,
            turn_s,
        }
    }

    pub fn switches(&self) -> SwitchKind {
        self.switches
    }

    fn slot(&self, t_s: f64) -> usize {
        let k = (t_s / self.dwell_s).floor();
        (k.max(0.0) as usize).min(self.c_p_to_i.len() - 1)
    }
}

/// The unit quaternion of `r` (nalgebra's `from_rotation_matrix`, Shepperd's method, then
/// normalized): exact half turns included, where `Rotation3::from_matrix` iterated from the
/// identity stalls (a 180° turn's cross terms vanish).
fn quaternion_of(r: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r))
}

/// The rotation nearest `r`, a product of rotation matrices (orthonormal to rounding): the
/// matrix of its quaternion (`quaternion_of`), orthonormal to rounding again.
pub fn nearest_rotation(r: &Matrix3<f64>) -> Matrix3<f64> {
    quaternion_of(r).to_rotation_matrix().into_inner()
}

/// Rotation vector θa of the shortest rotation equal to `r` (angle in [0, π]).
pub fn shortest_rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = quaternion_of(r);
    // Pick the hemisphere with w ≥ 0 so the angle is at most π.
    let q = if q.w < 0.0 {
        UnitQuaternion::new_unchecked(-q.into_inner())
    } else {
        q
    };
    q.scaled_axis()
}

impl AttitudeProfile for SixPosition {
    fn sample(&self, t_s: f64) -> AttitudeSample {
        let k = self.slot(t_s);
        let tau = t_s - k as f64 * self.dwell_s;
        if self.switches == SwitchKind::Flown && k > 0 && tau < self.turn_s {
            let omega = self.turn_rotvec_p[k - 1] / self.turn_s;
            let turned = Rotation3::new(omega * tau).into_inner();
            AttitudeSample::steady(self.c_p_to_i[k - 1] * turned, omega)
        } else {
            AttitudeSample::steady(self.c_p_to_i[k], Vector3::zeros())
        }
    }

    fn events(&self, duration_s: f64) -> Vec<f64> {
        let mut e = Vec::new();
        for k in 1..self.c_p_to_i.len() {
            let t = k as f64 * self.dwell_s;
            e.push(t);
            if self.switches == SwitchKind::Flown {
                e.push(t + self.turn_s);
            }
        }
        e.retain(|t| *t > 0.0 && *t < duration_s);
        e
    }
}

/// Baseball-stitch slew, `C_P^I(t) = C_0 R_z(ωt) R_x(2ωt)` (eq. 3.9).
#[derive(Debug, Clone, PartialEq)]
pub struct BaseballStitch {
    /// `C_0`: platform → I at t = 0.
    pub c0_p_to_i: Matrix3<f64>,
    /// ω (rad/s).
    pub rate_rad_s: f64,
}

impl BaseballStitch {
    /// Period `2π/|ω|` (s), positive whatever the sense of the rotation.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.rate_rad_s.abs()
    }
}

impl AttitudeProfile for BaseballStitch {
    fn sample(&self, t_s: f64) -> AttitudeSample {
        let w = self.rate_rad_s;
        let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), w * t_s).into_inner();
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), 2.0 * w * t_s).into_inner();
        let (s2, c2) = (2.0 * w * t_s).sin_cos();
        AttitudeSample {
            c_p_to_i: self.c0_p_to_i * rz * rx,
            omega_ip_p: Vector3::new(2.0 * w, w * s2, w * c2),
            omega_dot_ip_p: Vector3::new(0.0, 2.0 * w * w * c2, -2.0 * w * w * s2),
        }
    }

    fn events(&self, _duration_s: f64) -> Vec<f64> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c_l_to_i() -> Matrix3<f64> {
        crate::model::earth::Geodetic::from_degrees(42.36, -71.09, 0.0).c_ned_to_ecef()
    }

    /// `C⁻¹ dC/dt`, by central difference, as a body rate vector.
    fn numerical_body_rate(p: &dyn AttitudeProfile, t: f64) -> Vector3<f64> {
        let h = 1e-6;
        let c = p.sample(t).c_p_to_i;
        let dc = (p.sample(t + h).c_p_to_i - p.sample(t - h).c_p_to_i) / (2.0 * h);
        let w = c.transpose() * dc;
        Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)])
    }

    #[test]
    fn xval_baseball_rate_is_derivative_of_attitude() {
        let b = BaseballStitch {
            c0_p_to_i: c_l_to_i(),
            rate_rad_s: 0.8,
        };
        for &t in &[0.0, 0.37, 2.0, 11.1] {
            let w = numerical_body_rate(&b, t);
            assert!((w - b.sample(t).omega_ip_p).norm() < 1e-8, "t={t}");
        }
    }

    #[test]
    fn xval_baseball_mean_attitude_over_a_period_is_zero() {
        // Eq. 3.11: ∫ C_P^I dt over one period = 0 (Simpson's rule, 4000 panels).
        let b = BaseballStitch {
            c0_p_to_i: c_l_to_i(),
            rate_rad_s: 0.8,
        };
        let n = 4000;
        let t_p = b.period_s();
        let h = t_p / n as f64;
        let mut sum = Matrix3::zeros();
        for i in 0..=n {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * b.sample(i as f64 * h).c_p_to_i;
        }
        let mean = sum * h / 3.0 / t_p;
        assert!(mean.norm() < 1e-12, "{mean}");
        // ... while a quarter period does not average out.
        let mut q = Matrix3::zeros();
        for i in 0..1000 {
            q += b.sample((i as f64 + 0.5) * t_p / 4000.0).c_p_to_i;
        }
        assert!(q.norm() / 1000.0 > 0.1);
    }

    /// The six-position dwell the study runs (the scenario's default profile, sampled in each
    /// slot) points each platform axis down once and up once, in MODEL.md's order, and holds
    /// orthogonal orientations.
    #[test]
    fn six_position_points_each_axis_down_and_up_once() {
        let scenario = crate::scenario::Scenario::default();
        let system = scenario.system().unwrap();
        let profile = scenario.profile("six_position", &system).unwrap();
        let c_l_to_i = system.fixture.c_site_to_i();
        let dwell = scenario.six_position.dwell_s;
        let o: Vec<Matrix3<f64>> = (0..6)
            .map(|k| c_l_to_i.transpose() * profile.sample((k as f64 + 0.5) * dwell).c_p_to_i)
            .collect();
        // The helper the other tests use is the same list.
        for (a, b) in o.iter().zip(six_position_default_orientations()) {
            assert!((a - b).norm() < 1e-12);
        }
        // Platform axis i expressed in NED is column i of C_P^L; its down component is row 2.
        let downs: Vec<(usize, f64)> = o
            .iter()
            .map(|c| {
                let row = c.row(2);
                let i = (0..3).find(|&i| row[i].abs() > 0.5).unwrap();
                assert!((row[i].abs() - 1.0).abs() < 1e-12, "axis {i} not vertical");
                (i, row[i].round())
            })
            .collect();
        assert_eq!(
            downs,
            vec![
                (2, 1.0),
                (2, -1.0),
                (0, 1.0),
                (0, -1.0),
                (1, 1.0),
                (1, -1.0)
            ]
        );
    }

    #[test]
    fn flown_switch_turns_into_the_next_orientation() {
        let c = c_l_to_i();
        let o = six_position_default_orientations();
        let p = SixPosition::new(&c, &o, 5.0, SwitchKind::Flown, 1.0);
        for k in 1..6 {
            let t = k as f64 * 5.0;
            // Start of the turn: previous orientation; end: the new one.
            assert!((p.sample(t).c_p_to_i - c * o[k - 1]).norm() < 1e-12);
            assert!((p.sample(t + 1.0).c_p_to_i - c * o[k]).norm() < 1e-12);
            assert!((p.sample(t + 1.0 - 1e-9).c_p_to_i - c * o[k]).norm() < 1e-8);
            let w = numerical_body_rate(&p, t + 0.5);
            assert!((w - p.sample(t + 0.5).omega_ip_p).norm() < 1e-7);
            // Shortest rotation: the turn angle is the angle of C_{k-1}ᵀ C_k, from its trace.
            let rel = o[k - 1].transpose() * o[k];
            let angle_from_trace = ((rel.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
            let angle = p.sample(t + 0.5).omega_ip_p.norm() * 1.0;
            assert!(
                (angle - angle_from_trace).abs() < 1e-7,
                "{angle} {angle_from_trace}"
            );
        }
        assert_eq!(p.events(30.0).len(), 10);
        let ideal = SixPosition::new(&c, &o, 5.0, SwitchKind::Ideal, 1.0);
        assert_eq!(ideal.events(30.0), vec![5.0, 10.0, 15.0, 20.0, 25.0]);
        assert_eq!(ideal.sample(7.0).omega_ip_p, Vector3::zeros());
        assert!((ideal.sample(5.0).c_p_to_i - c * o[1]).norm() < 1e-15);
    }
}
