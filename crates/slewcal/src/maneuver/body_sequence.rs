//! A rate table's sequence of rotations about body axes (issue 12; the motion of PSINS's
//! multi-position systematic calibration): the platform starts at an attitude relative to the
//! site, `C_P^S(0) = C₀`, and turns about its own axes one rotation after another, each a
//! constant-rate ramp of the angle, with dwells between.
//!
//! **Attitude.** With rotation j turning by `θ_j(t)` about the unit body axis `a_j`,
//! `C_P^S(t) = C₀ R(a_1, θ_1(t)) R(a_2, θ_2(t)) ⋯ R(a_N, θ_N(t))` (body axes: each rotation
//! post-multiplies), so the body rate relative to the site is
//! `ω_SP^P = Σ_j (R_{j+1} ⋯ R_N)ᵀ a_j θ̇_j`. The site is fixed in E, so
//! `C_P^I(t) = C_E^I(t) C_S^E C_P^S(t)` and `ω_IP^P = ω_SP^P + C_P^Eᵀ Ω_E`.
//!
//! **Smoothing.** Without it, `θ_j` is the ramp `Θ_j clamp((t − t_j)/T_j, 0, 1)`, whose rate
//! steps at both ends (rate breaks). With a time constant τ > 0 the angle is the ramp smoothed
//! by a first-order filter run forward and backward (zero phase), in continuous time the
//! convolution with `k(u) = e^{−|u|/τ}/(2τ)`. For the unit ramp `r(s) = max(s, 0)` that is
//! `r_τ(s) = s + (τ/2) e^{−s/τ}` for s ≥ 0 and `(τ/2) e^{s/τ}` for s < 0, so
//! `θ_j = (Θ_j/T_j) (r_τ(t − t_j) − r_τ(t − t_j − T_j))`: twice continuously differentiable,
//! the same total angle, centred on the same instant, and no rate breaks.
//!
//! **Settled rotations.** A rotation whose smoothed ramp is more than [`SETTLED_TAUS`] time
//! constants past its end has turned its whole angle at rest, and one that many before its
//! start has not begun (its angle and rates are within `e^{−40}` ≈ 4e-18 of the ramp's ends,
//! below the rounding of the angle): [`BodySequence::new`] keeps the products
//! `C₀ R(a_1, Θ_1) ⋯ R(a_k, Θ_k)` of the whole angles, so that an attitude multiplies only
//! the rotations still moving.
//!
//! PSINS gives attitudes as `(pitch, roll, yaw)` in east-north-up ([`psins_attitude_to_ned`]
//! turns one into `C₀` for a NED site).

use super::AttitudeProfile;
use crate::model::earth::Earth;
use crate::model::kinematics::AttitudeSample;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// One rotation of the sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyRotation {
    /// The body axis turned about (unit, in P).
    pub axis_p: Unit<Vector3<f64>>,
    /// The angle turned (rad; its sign with the axis gives the sense).
    pub angle_rad: f64,
    /// When the turn starts (s).
    pub start_s: f64,
    /// How long it takes (s, > 0).
    pub duration_s: f64,
}

/// How many smoothing time constants past its end a rotation counts as settled, and before
/// its start as not begun (module doc, "Settled rotations").
pub const SETTLED_TAUS: f64 = 40.0;

/// Rotations about body axes from an initial attitude relative to a site fixed in E
/// ([`BodySequence::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BodySequence {
    /// `C_S^E`: the site's frame in E.
    c_site_to_e: Matrix3<f64>,
    /// The rotations, in time order.
    rotations: Vec<BodyRotation>,
    /// Zero-phase smoothing time constant τ (s); 0: plain ramps.
    smoothing_s: f64,
    /// Earth rate and `C_E^I(t)`.
    earth: Earth,
    /// `settled[k] = C₀ R(a_1, Θ_1) ⋯ R(a_k, Θ_k)`, the first k rotations turned through their
    /// whole angles (`settled[0] = C₀ = C_P^S(0)`).
    settled: Vec<Matrix3<f64>>,
}

/// The unit ramp `max(s, 0)` smoothed with time constant `tau` (see the module doc), and its
/// first and second derivatives.
fn smoothed_ramp(s: f64, tau: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return if s > 0.0 {
            (s, 1.0, 0.0)
        } else {
            (0.0, 0.0, 0.0)
        };
    }
    let e = (-s.abs() / tau).exp();
    if s >= 0.0 {
        (s + 0.5 * tau * e, 1.0 - 0.5 * e, 0.5 * e / tau)
    } else {
        (0.5 * tau * e, 0.5 * e, 0.5 * e / tau)
    }
}

impl BodyRotation {
    /// `(θ, θ̇, θ̈)` at `t_s`.
    pub fn angle(&self, t_s: f64, tau: f64) -> (f64, f64, f64) {
        let k = self.angle_rad / self.duration_s;
        let s = t_s - self.start_s;
        let (a0, a1, a2) = smoothed_ramp(s, tau);
        let (b0, b1, b2) = smoothed_ramp(s - self.duration_s, tau);
        (k * (a0 - b0), k * (a1 - b1), k * (a2 - b2))
    }

    /// When the turn ends (s).
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }
}

impl BodySequence {
    /// The sequence `rotations` (in time order) from `C₀ = c0_p_to_site`, smoothed with time
    /// constant `smoothing_s` (0: plain ramps), at the site `c_site_to_e` of `earth`.
    pub fn new(
        c_site_to_e: Matrix3<f64>,
        c0_p_to_site: Matrix3<f64>,
        rotations: Vec<BodyRotation>,
        smoothing_s: f64,
        earth: Earth,
    ) -> Self {
        let mut settled = Vec::with_capacity(rotations.len() + 1);
        let mut c = c0_p_to_site;
        settled.push(c);
        for r in &rotations {
            c *= Rotation3::from_axis_angle(&r.axis_p, r.angle_rad).into_inner();
            settled.push(c);
        }
        Self {
            c_site_to_e,
            rotations,
            smoothing_s,
            earth,
            settled,
        }
    }

    /// `C_S^E`: the site's frame in E.
    pub fn c_site_to_e(&self) -> Matrix3<f64> {
        self.c_site_to_e
    }

    /// The rotations, in time order.
    pub fn rotations(&self) -> &[BodyRotation] {
        &self.rotations
    }

    /// `C_P^S(t)`, `ω_SP^P(t)` and `ω̇_SP^P(t)`: the settled rotations' product
    /// ([`SETTLED_TAUS`]), then the rotations still moving; those not begun are the identity.
    pub fn relative_to_site(&self, t_s: f64) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>) {
        let margin_s = SETTLED_TAUS * self.smoothing_s;
        let done = self
            .rotations
            .iter()
            .take_while(|r| t_s - r.end_s() > margin_s)
            .count();
        let mut c = self.settled[done];
        let mut w = Vector3::zeros();
        let mut w_dot = Vector3::zeros();
        for r in &self.rotations[done..] {
            if r.start_s - t_s > margin_s {
                continue;
            }
            let (theta, rate, accel) = r.angle(t_s, self.smoothing_s);
            let a = r.axis_p.into_inner();
            let step = Rotation3::from_axis_angle(&r.axis_p, theta).into_inner();
            // ω after this rotation: the earlier rates seen in the turned axes, plus this one,
            // w' = Rᵀ w + a θ̇; with d(Rᵀ)/dt = −θ̇ [a×] Rᵀ,
            // ẇ' = Rᵀ ẇ − θ̇ a × (Rᵀ w) + a θ̈.
            let w_turned = step.transpose() * w;
            w_dot = step.transpose() * w_dot - a.cross(&w_turned) * rate + a * accel;
            w = w_turned + a * rate;
            c *= step;
        }
        (c, w, w_dot)
    }

    /// How long the sequence lasts: the end of its last rotation (s).
    pub fn last_turn_end_s(&self) -> f64 {
        self.rotations
            .iter()
            .map(BodyRotation::end_s)
            .fold(0.0, f64::max)
    }
}

impl AttitudeProfile for BodySequence {
    fn sample(&self, t_s: f64) -> AttitudeSample {
        let (c_p_to_s, w_sp_p, w_dot_sp_p) = self.relative_to_site(t_s);
        let c_p_to_e = self.c_site_to_e * c_p_to_s;
        let w_ie_p = c_p_to_e.transpose() * self.earth.omega_ie_e();
        // d(C_P^Eᵀ)/dt = −[ω_SP^P ×] C_P^Eᵀ (the site is fixed in E).
        AttitudeSample {
            c_p_to_i: self.earth.c_e_to_i(t_s) * c_p_to_e,
            omega_ip_p: w_sp_p + w_ie_p,
            omega_dot_ip_p: w_dot_sp_p - w_sp_p.cross(&w_ie_p),
        }
    }

    /// Plain ramps step their rate at both ends; smoothed ones have no breaks.
    fn events(&self, duration_s: f64) -> Vec<f64> {
        if self.smoothing_s > 0.0 {
            return Vec::new();
        }
        let mut e: Vec<f64> = self
            .rotations
            .iter()
            .flat_map(|r| [r.start_s, r.end_s()])
            .filter(|t| *t > 0.0 && *t < duration_s)
            .collect();
        e.sort_by(f64::total_cmp);
        e.dedup();
        e
    }
}

/// PSINS's 19-position systematic-calibration sequence (demo
/// `test_system_calibration_19pos.m`): 18 rotations of 90° at 10 °/s (9 s each) about body
/// axes, in the order +y +y +y, −y −y −y, +z, +x +x +x, −x −x −x, +z +z, −z −z −z, with a dwell
/// of 70 s before the first, 90 s after it, 40 s between the others and 20 s at the end
/// (982 s in all). Returns the rotations and the total length.
pub fn psins_19_position() -> (Vec<BodyRotation>, f64) {
    let (x, y, z) = (Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis());
    let neg = |a: Unit<Vector3<f64>>| -a;
    let axes = [
        y,
        y,
        y,
        neg(y),
        neg(y),
        neg(y),
        z,
        x,
        x,
        x,
        neg(x),
        neg(x),
        neg(x),
        z,
        z,
        neg(z),
        neg(z),
        neg(z),
    ];
    let turn_s = 9.0;
    let mut t = 70.0;
    let mut rotations = Vec::with_capacity(axes.len());
    for (k, axis_p) in axes.into_iter().enumerate() {
        rotations.push(BodyRotation {
            axis_p,
            angle_rad: 90f64.to_radians(),
            start_s: t,
            duration_s: turn_s,
        });
        t += turn_s + if k == 0 { 90.0 } else { 40.0 };
    }
    // The last dwell is 20 s, not 40.
    let total_s = t - 40.0 + 20.0;
    (rotations, total_s)
}

/// PSINS's attitude `(pitch, roll, yaw)` (rad) as `C_P^S` for a site frame S = NED: PSINS's
/// `a2mat` gives `C_b^n = R_z(yaw) R_x(pitch) R_y(roll)` with n = east-north-up, so
/// `C_P^S = C_ENU^NED C_b^n` (the platform frame P is PSINS's body frame).
pub fn psins_attitude_to_ned(pitch_rad: f64, roll_rad: f64, yaw_rad: f64) -> Matrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_rad);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), pitch_rad);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), roll_rad);
    let c_b_to_enu = (rz * rx * ry).into_inner();
    // ENU → NED: north = y_ENU, east = x_ENU, down = −z_ENU.
    let c_enu_to_ned = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    c_enu_to_ned * c_b_to_enu
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::notation::skew;

    fn sequence(smoothing_s: f64) -> (BodySequence, f64) {
        let (rotations, total_s) = psins_19_position();
        let site = crate::model::earth::Geodetic::from_degrees(34.0, 0.0, 0.0);
        (
            BodySequence::new(
                site.c_ned_to_ecef(),
                Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner(),
                rotations,
                smoothing_s,
                Earth::default(),
            ),
            total_s,
        )
    }

    /// PSINS's `a2mat` written out (i = pitch, j = roll, k = yaw), against the composition; and
    /// the demo's initial attitude (pitch 1°, roll −91°, yaw −91°) has body +x up.
    #[test]
    fn xval_psins_attitude_matches_a2mat() {
        let (i, j, k) = (0.3_f64, -0.7_f64, 1.9_f64);
        let (si, sj, sk, ci, cj, ck) = (i.sin(), j.sin(), k.sin(), i.cos(), j.cos(), k.cos());
        let a2mat = Matrix3::new(
            cj * ck - si * sj * sk,
            -ci * sk,
            sj * ck + si * cj * sk,
            cj * sk + si * sj * ck,
            ci * ck,
            sj * sk - si * cj * ck,
            -ci * sj,
            si,
            ci * cj,
        );
        let ned = psins_attitude_to_ned(i, j, k);
        // Back to ENU: rows (east, north, up) = (NED row 1, NED row 0, −NED row 2).
        let enu = Matrix3::from_rows(&[
            ned.row(1).into_owned(),
            ned.row(0).into_owned(),
            -ned.row(2),
        ]);
        assert!((enu - a2mat).norm() < 1e-15);
        let demo =
            psins_attitude_to_ned(1f64.to_radians(), -91f64.to_radians(), -91f64.to_radians());
        let x_body_down = (demo * Vector3::x()).z;
        assert!(x_body_down < -0.999, "{x_body_down}");
    }

    /// The demo's timing: 18 rotations, 19 positions, 982 s.
    #[test]
    fn xval_psins_19_position_timing() {
        let (rot, total) = psins_19_position();
        assert_eq!(rot.len(), 18);
        assert!((total - 982.0).abs() < 1e-12, "{total}");
        assert_eq!(rot[0].start_s, 70.0);
        assert_eq!(rot[1].start_s, 70.0 + 9.0 + 90.0);
        assert!((rot[17].end_s() + 20.0 - total).abs() < 1e-12);
    }

    /// Between turns the attitude is the product of the whole turns so far, smoothed or not.
    #[test]
    fn xval_dwell_attitude_is_the_product_of_the_turns() {
        for tau in [0.0, 0.1] {
            let (s, _) = sequence(tau);
            for k in 0..s.rotations.len() {
                let t = s.rotations[k].end_s() + 15.0;
                let mut want = s.settled[0];
                for r in &s.rotations[..=k] {
                    want *= Rotation3::from_axis_angle(&r.axis_p, r.angle_rad).into_inner();
                }
                let (c, w, _) = s.relative_to_site(t);
                assert!((c - want).norm() < 1e-12, "tau {tau}, after turn {k}");
                assert!(w.norm() < 1e-12, "tau {tau}, after turn {k}: {w}");
            }
        }
    }

    /// The settled rotations' shortcut changes nothing: at times across the whole sequence
    /// (in turns, at their smoothed edges, in dwells, 40 τ either side of each end), the
    /// attitude and rates equal the product over every rotation, written out here, to 1e-15.
    #[test]
    fn prop_settled_rotations_change_nothing() {
        for tau in [0.0, 0.1] {
            let (s, total_s) = sequence(tau);
            let full = |t: f64| {
                let (mut c, mut w, mut w_dot) = (s.settled[0], Vector3::zeros(), Vector3::zeros());
                for r in &s.rotations {
                    let (theta, rate, accel) = r.angle(t, tau);
                    let a = r.axis_p.into_inner();
                    let step = Rotation3::from_axis_angle(&r.axis_p, theta).into_inner();
                    let w_turned = step.transpose() * w;
                    w_dot = step.transpose() * w_dot - a.cross(&w_turned) * rate + a * accel;
                    w = w_turned + a * rate;
                    c *= step;
                }
                (c, w, w_dot)
            };
            let edges = s.rotations.iter().flat_map(|r| {
                [-1e-3, 0.0, 1e-3, 0.05, 4.0, 4.001]
                    .into_iter()
                    .flat_map(move |d| [r.start_s - d, r.end_s() + d, r.start_s + d])
            });
            let grid = (0..=2000).map(|k| k as f64 * total_s / 2000.0);
            for t in grid.chain(edges) {
                let (c, w, w_dot) = s.relative_to_site(t);
                let (c_ref, w_ref, w_dot_ref) = full(t);
                assert!((c - c_ref).norm() <= 1e-15, "tau {tau}, t {t}: C");
                assert!(
                    (w - w_ref).norm() <= 1e-15 * (1.0 + w_ref.norm()),
                    "tau {tau}, t {t}: ω"
                );
                assert!(
                    (w_dot - w_dot_ref).norm() <= 1e-15 * (1.0 + w_dot_ref.norm()),
                    "tau {tau}, t {t}: ω̇"
                );
            }
        }
    }

    /// The body rate is the attitude's: `[ω×] = Cᵀ Ċ`, by central differences of `C_P^I`
    /// (Earth rate included), during turns, at their smoothed edges and in dwells.
    #[test]
    fn xval_body_rate_is_the_derivative_of_the_attitude() {
        for tau in [0.0, 0.1] {
            let (s, _) = sequence(tau);
            let r = s.rotations[7];
            for t in [
                r.start_s + 0.05,
                r.start_s + 4.5,
                r.end_s() - 0.02,
                r.end_s() + 0.3,
                50.0,
            ] {
                let h = 1e-5;
                let (a, b) = (s.sample(t - h).c_p_to_i, s.sample(t + h).c_p_to_i);
                let c = s.sample(t);
                let w_num = c.c_p_to_i.transpose() * (b - a) / (2.0 * h);
                let w = skew(&c.omega_ip_p);
                assert!(
                    (w_num - w).norm() < 1e-8,
                    "tau {tau}, t {t}: {w_num} vs {w}"
                );
            }
        }
    }

    /// Overlapping turns about different axes (not in PSINS's sequence, but allowed): the rate
    /// composes through the later turns, against central differences of the attitude.
    #[test]
    fn xval_overlapping_turns_compose_their_rates() {
        let (s0, _) = sequence(0.05);
        let rotations = vec![
            BodyRotation {
                axis_p: Vector3::x_axis(),
                angle_rad: 1.2,
                start_s: 1.0,
                duration_s: 4.0,
            },
            BodyRotation {
                axis_p: Unit::new_normalize(Vector3::new(0.0, 1.0, 1.0)),
                angle_rad: -0.7,
                start_s: 2.0,
                duration_s: 2.5,
            },
            BodyRotation {
                axis_p: Vector3::z_axis(),
                angle_rad: 2.0,
                start_s: 3.0,
                duration_s: 3.0,
            },
        ];
        let s = BodySequence::new(
            s0.c_site_to_e,
            s0.settled[0],
            rotations,
            s0.smoothing_s,
            s0.earth,
        );
        for t in [2.5, 3.2, 4.1, 4.9] {
            let h = 1e-5;
            let (a, b) = (s.sample(t - h).c_p_to_i, s.sample(t + h).c_p_to_i);
            let c = s.sample(t);
            let w_num = c.c_p_to_i.transpose() * (b - a) / (2.0 * h);
            assert!((w_num - skew(&c.omega_ip_p)).norm() < 1e-8, "t {t}");
            // ω̇_IP^P by a fourth-order central difference of ω_IP^P (Earth rate included;
            // h = 5e-4 s: at these smoothed edges (τ = 0.05 s) h = 1e-3 s left 1.2e-9 of
            // truncation; it goes as h⁴, so 5e-4 leaves ~1e-10, and rounding ε|ω|/h ~ 1e-12).
            let h = 5e-4;
            let w_at = |dt: f64| s.sample(t + dt).omega_ip_p;
            let wd_num =
                (w_at(-2.0 * h) - 8.0 * w_at(-h) + 8.0 * w_at(h) - w_at(2.0 * h)) / (12.0 * h);
            assert!(
                (wd_num - c.omega_dot_ip_p).norm() < 1e-9,
                "t {t}: {wd_num} vs {}",
                c.omega_dot_ip_p
            );
        }
    }

    /// The smoothed ramp is the ramp convolved with `e^{−|u|/τ}/(2τ)`: against a numerical
    /// convolution, with its derivatives by differences.
    #[test]
    fn xval_smoothed_ramp_is_the_convolution() {
        let tau = 0.1;
        for s in [-0.3, -0.01, 0.0, 0.02, 0.25, 1.0] {
            // ∫ max(s − u, 0) k(u) du by the midpoint rule on ±3 s (the kernel's tail is e^-30).
            let n = 600_000;
            let du = 6.0 / n as f64;
            let num: f64 = (0..n)
                .map(|i| {
                    let u = -3.0 + (i as f64 + 0.5) * du;
                    (s - u).max(0.0) * (-(u.abs()) / tau).exp() / (2.0 * tau) * du
                })
                .sum();
            let (v, d1, d2) = smoothed_ramp(s, tau);
            assert!((v - num).abs() < 1e-9, "s {s}: {v} vs {num}");
            let h = 1e-6;
            let d1_num = (smoothed_ramp(s + h, tau).0 - smoothed_ramp(s - h, tau).0) / (2.0 * h);
            let d2_num = (smoothed_ramp(s + h, tau).1 - smoothed_ramp(s - h, tau).1) / (2.0 * h);
            assert!((d1 - d1_num).abs() < 1e-8, "s {s}");
            assert!((d2 - d2_num).abs() < 1e-4, "s {s}");
        }
    }

    /// Plain ramps break the rate at both ends of every turn; smoothed ones nowhere.
    #[test]
    fn prop_events_are_the_ramp_ends() {
        let (plain, total) = sequence(0.0);
        assert_eq!(plain.events(total).len(), 36);
        let (smooth, _) = sequence(0.1);
        assert!(smooth.events(total).is_empty());
    }
}
