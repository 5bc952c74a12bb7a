//! Cross-validation of the analytic error-dynamics matrix F (`System::f_nn`,
//! `System::f_ni_into`) against a central-difference Jacobian of the *nonlinear* ECEF
//! navigation equations (thesis eq. 2.1–2.3, MODEL.md "Linearized error dynamics").
//!
//! The numerical side is written here from scratch and calls none of the library's F code:
//!
//! * nonlinear navigation: `x̂' = v̂`, `v̂' = Ĉ f̃^P + g(x̂) − 2Ω×v̂ − Ω×(Ω×x̂)`,
//!   `Ĉ' = Ĉ[ω̃×] − [Ω×]Ĉ`, with `g(x) = −μx/|x|³`, the readings `ω̃ = ω + δω(θ)`,
//!   `f̃ = f^P + δf(θ)` and the true inputs from the truth at t;
//! * the truth at t: position/velocity/acceleration from the fixture, `C = C_I^E(t) C_P^I(t)`
//!   with `C_I^E = R_z(−Ω t)` built here, `f^E = a + 2Ω×v + Ω×(Ω×x) − g(x)` built here,
//!   `f^P = Cᵀ f^E`, and `Ċ = C[ω×] − [Ω×]C`;
//! * the error-derivative map `e = (δx, δv, φ, θ) ↦ ė` at fixed t: `x̂ = x + δx`,
//!   `v̂ = v + δv`, `Ĉ = exp(−[φ×]) C`; `δẋ = v̂ − v`, `δv̇ = v̂' − a`, and for the attitude
//!   `R = Ĉ Cᵀ = exp(−[φ×])`, `Ṙ = Ĉ' Cᵀ + Ĉ Ċᵀ`, `φ(s) = −log(exp(s ṘRᵀ) R)`,
//!   `φ̇ = (φ(s) − φ(−s)) / 2s`; `θ̇ = 0`;
//! * the instrument error `δ = b + (diag(s) + [m×] + ñ) u` written out by hand (the primary
//!   check), with the rate-table terms (`δω += δK_g ω + G f`, `δf += δK_a f + K2 f² +
//!   row_a([ω̇×] + [ω×]²) r_a + τ ω × f`, ω̇ by a central difference of the profile's ω), and —
//!   as a second run — the library's `ErrorModel::reading_error`.
//!
//! Column j of the numerical Jacobian is `(ė(+ε_j e_j) − ė(−ε_j e_j)) / 2ε_j`, compared
//! entrywise with the 9 navigation rows of the analytic `F = [[F_nn, F_ni], [0, 0]]` (the
//! instrument rows are zero on both sides by construction and are not compared). Every
//! check also proves it has teeth: negating any non-zero block of the analytic F (e.g. the
//! `[f^E×]` block or a `−C S(ω)` block), flipping the sign of the `−[Ω×]²` term or dropping the
//! Coriolis factor 2 must violate the tolerance.
//!
//! Run with `-- --nocapture` to see the per-block error table.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use slewcal::filter::System;
use slewcal::maneuver::{AttitudeProfile, SwitchKind};
use slewcal::model::dynamics::Mat9xN;
use slewcal::model::gravity::GravityModel;
use slewcal::model::instrument::{SensorInput, Triad};
use slewcal::model::kinematics::Kinematics;
use slewcal::scenario::Scenario;

/// Navigation states (position, velocity, attitude); the rows that are compared.
const NAV: usize = 9;
const ROW_BLOCKS: [&str; 3] = ["position", "velocity", "attitude"];

// ---------------------------------------------------------------------------------------
// Step sizes and tolerances.
//
// Step sizes ε_j (central difference, error = truncation O(ε²·third derivative) + roundoff
// O(η/ε), η the rounding error of one evaluation of the map):
// * position, 10 m (the prior 1σ): the only nonlinearity is g(x̂); its relative third-order
//   term is ~(ε/|x|)² ≈ (10 / 6.37e6)² ≈ 2.5e-12, and the map's rounding (~1e-14 m/s² on
//   terms of ~70 m/s²) over 2ε is ~1e-15 1/s² against G ~ 1.5e-6 1/s².
// * velocity, 0.1 m/s (the prior 1σ): the map is exactly linear in δv (δẋ = δv and the
//   Coriolis term), so there is no truncation error and a larger step only cuts roundoff.
// * attitude, 1e-4 rad (0.1σ): exp(−[φ×]) f^E and −J⁻¹(φ)(RΩ − Ω) have relative third-order
//   terms ≲ φ²/2 ≈ 5e-9, while roundoff of Ṙ (~1e-16·|ω|) over 2ε stays ≲ 1e-12 rad/s²
//   against entries Ω_E ≈ 7.3e-5 1/s. (1e-6 rad would push the roundoff to ~1e-6 relative.)
// * instrument states, their prior 1σ: with δx = δv = φ = 0 the map is exactly linear in θ
//   (Ĉ f̃ and Ĉ[ω̃×]Ĉᵀ are linear in the reading error, which is linear in θ), so truncation
//   vanishes identically and the largest sensible step minimizes roundoff (the gyro bias, 4.8e-7
//   rad/s, would otherwise sit only ~1e9 above the 1e-16·|ω| rounding of Ṙ).
// * the inner attitude difference uses s = 1 s: for φ = 0 (all non-attitude columns)
//   `−log(exp(s W))` is exactly linear in s, and for φ ≠ 0 the odd BCH terms beyond first
//   order are O(s³|W|³|φ|) ≈ 1e-28; |sW| ≤ 1e-3 rad stays far from the branch cut of log.
//
// Tolerance per entry (i, j):
//   |F_num − F_an| ≤ RTOL·|F_an| + ATOL·S(b(i), j) + ROUNDOFF·u·M(b(i)) / ε_j
// with S(b, j) the largest |F_an| of column j within row block b (position, velocity or
// attitude rows: the entries of one row block share a unit, so this scale is dimensionally
// consistent), u the unit roundoff, M(b) the magnitude of the terms summed by row block b of
// the map (|v| for δẋ; |f^E| + |g| + |a| + 2Ω|v| + Ω²|x| for δv̇; |ω| + Ω for φ̇) and ROUNDOFF
// a generous count of rounding operations. The expected truncation error is ≲ 1e-8 relative
// (see above), so RTOL = ATOL = 1e-6 leaves two orders of margin, while the smallest
// structurally meaningful entries (Ω² ≈ 5.3e-9 next to G ≈ 3e-6 in the same block,
// 2Ω ≈ 1.5e-4, Ω ≈ 7.3e-5) remain far above the tolerance — the mutation self-checks prove it.
// ---------------------------------------------------------------------------------------

const EPS_POSITION_M: f64 = 10.0;
const EPS_VELOCITY_M_S: f64 = 0.1;
const EPS_ATTITUDE_RAD: f64 = 1e-4;
const S_INNER_S: f64 = 1.0;
const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-6;
const ROUNDOFF: f64 = 64.0;

// ---------------------------------------------------------------------------------------
// Small helpers, written here rather than taken from slewcal::model::notation.
// ---------------------------------------------------------------------------------------

/// `[a×]`.
fn cross_matrix(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The vector of the antisymmetric part of `m` (inverse of [`cross_matrix`]).
fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
}

/// `ũ = [[0,u3,u2],[u3,0,u1],[u2,u1,0]]` (thesis eq. 2.17).
fn tilde(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, u.z, u.y, u.z, 0.0, u.x, u.y, u.x, 0.0)
}

/// Rotation vector of a rotation matrix. Through the unit quaternion, whose angle is
/// `2 atan2(|q_v|, |q_0|)` and stays accurate for tiny angles (the matrix `acos` of the trace
/// would not).
fn log_so3(m: &Matrix3<f64>) -> Vector3<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m)).scaled_axis()
}

/// `exp([r×])`.
fn exp_so3(r: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*r).into_inner()
}

// ---------------------------------------------------------------------------------------
// The truth at t, built independently of `System::kinematics`.
// ---------------------------------------------------------------------------------------

struct Truth {
    x: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
    /// `C = C_P^E`.
    c: Matrix3<f64>,
    /// `Ċ = C[ω×] − [Ω×]C`.
    c_dot: Matrix3<f64>,
    omega_p: Vector3<f64>,
    /// `ω̇_IP^P`, by a central difference of the profile's ω.
    omega_dot_p: Vector3<f64>,
    f_e: Vector3<f64>,
    f_p: Vector3<f64>,
    /// Ω_IE^E.
    big_omega: Vector3<f64>,
    mu: f64,
    gravity: GravityModel,
}

impl Truth {
    fn new(sys: &System, profile: &dyn AttitudeProfile, t: f64) -> Self {
        let fx = sys.fixture.sample(t);
        let att = profile.sample(t);
        // Fourth-order central difference, h = 1e-3 s: truncation h⁴ |ω⁽⁵⁾| / 30 ≈ 1e-12
        // rad/s² for the stitch, rounding ε |ω| / h ≈ 1e-13.
        let h = 1e-3;
        let w_at = |dt: f64| profile.sample(t + dt).omega_ip_p;
        let omega_dot_p =
            (w_at(-2.0 * h) - 8.0 * w_at(-h) + 8.0 * w_at(h) - w_at(2.0 * h)) / (12.0 * h);
        let w_e = sys.earth.omega_e_rad_s;
        let mu = sys.earth.mu_m3_s2;
        let gravity = sys.earth.gravity;
        let big_omega = Vector3::new(0.0, 0.0, w_e);
        // C_I^E = R_z(−Ω_E t): I = E at t = 0, E turns eastward about z.
        let c_i_to_e = Rotation3::from_axis_angle(&Vector3::z_axis(), -w_e * t).into_inner();
        let c = c_i_to_e * att.c_p_to_i;
        let c_dot = c * cross_matrix(&att.omega_ip_p) - cross_matrix(&big_omega) * c;
        let f_e =
            fx.a_e + 2.0 * big_omega.cross(&fx.v_e) + big_omega.cross(&big_omega.cross(&fx.x_e))
                - gravitation(gravity, mu, &fx.x_e);
        Self {
            x: fx.x_e,
            v: fx.v_e,
            a: fx.a_e,
            c,
            c_dot,
            omega_p: att.omega_ip_p,
            omega_dot_p,
            f_e,
            f_p: c.transpose() * f_e,
            big_omega,
            mu,
            gravity,
        }
    }

    fn input(&self) -> SensorInput {
        SensorInput {
            omega_ip_p: self.omega_p,
            f_p: self.f_p,
            omega_dot_ip_p: self.omega_dot_p,
        }
    }

    /// Magnitudes of the terms each row block of the map sums: the scale of its rounding.
    fn term_magnitudes(&self) -> [f64; 3] {
        let w = self.big_omega.norm();
        [
            self.v.norm(),
            self.f_e.norm()
                + gravitation(self.gravity, self.mu, &self.x).norm()
                + self.a.norm()
                + 2.0 * w * self.v.norm()
                + w * w * self.x.norm(),
            self.omega_p.norm() + w,
        ]
    }
}

/// `g(x) = −μ x/|x|³`.
fn point_mass_gravity(mu: f64, x: &Vector3<f64>) -> Vector3<f64> {
    let r = x.norm();
    -mu / (r * r * r) * x
}

/// The gravitation of the system's model: the point mass written out above, or the WGS-84
/// normal field, whose own checks are against Somigliana's closed form, the free-air series
/// and a central difference of its gradient (`slewcal::model::gravity`). The numerical
/// Jacobian differentiates it here, so G in F is checked either way.
fn gravitation(model: GravityModel, mu: f64, x: &Vector3<f64>) -> Vector3<f64> {
    match model {
        GravityModel::PointMass => point_mass_gravity(mu, x),
        GravityModel::Normal => GravityModel::Normal.gravitation_e(mu, x),
    }
}

// ---------------------------------------------------------------------------------------
// The instrument error model.
// ---------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reading {
    /// `δ = b + (diag(s) + [m×] + ñ) u`, written out here.
    HandWritten,
    /// `ErrorModel::reading_error`.
    Library,
}

const KNOWN_BLOCKS: [&str; 14] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_bias",
    "gyro_nonorthogonality",
    "accel_misalignment",
    "accel_scale_factor",
    "accel_bias",
    "accel_nonorthogonality",
    "gyro_scale_matrix",
    "gyro_g_sensitivity",
    "accel_scale_matrix",
    "accel_quadratic",
    "accel_lever_arm",
    "gyro_accel_time_offset",
];

/// `δ = b + (diag(s) + [m×] + ñ) u` for the triad's blocks of `theta`, plus the rate-table
/// terms (absent blocks are 0).
fn hand_reading_error(
    sys: &System,
    triad: Triad,
    input: &SensorInput,
    theta: &DVector<f64>,
) -> Vector3<f64> {
    let layout = sys.model.layout();
    for b in layout.instrument_blocks() {
        let known = KNOWN_BLOCKS.contains(&b.name.as_str());
        assert!(
            known,
            "block {} is not in the hand-written model; extend hand_reading_error",
            b.name
        );
    }
    let block = |kind: &str| -> Vector3<f64> {
        layout
            .block(&format!("{}_{kind}", triad.prefix()))
            .map(|b| theta.fixed_rows::<3>(b.range.start).into_owned())
            .unwrap_or_else(Vector3::zeros)
    };
    let (m, s, b, n) = (
        block("misalignment"),
        block("scale_factor"),
        block("bias"),
        block("nonorthogonality"),
    );
    let u = match triad {
        Triad::Gyro => input.omega_ip_p,
        Triad::Accel => input.f_p,
    };
    let e = Matrix3::from_diagonal(&s) + cross_matrix(&m) + tilde(&n);
    // A state by its name (the names are the interface), 0 where the model lacks it.
    let state = |name: String| layout.index_of(&name).map_or(0.0, |i| theta[i]);
    let xyz = ["x", "y", "z"];
    let matrix =
        |block: &str| Matrix3::from_fn(|i, j| state(format!("{block}_{}{}", xyz[i], xyz[j])));
    let (w, f, wd) = (input.omega_ip_p, input.f_p, input.omega_dot_ip_p);
    let extra = match triad {
        Triad::Gyro => matrix("gyro_scale_matrix") * w + matrix("gyro_g_sensitivity") * f,
        Triad::Accel => {
            // The lower triangle only: the upper entries have no states (state() gives 0).
            let k_a = matrix("accel_scale_matrix");
            let k2 = Vector3::from_fn(|i, _| state(format!("accel_quadratic_{}", xyz[i])));
            let a = cross_matrix(&wd) + cross_matrix(&w) * cross_matrix(&w);
            let r = |acc: &str| {
                Vector3::from_fn(|c, _| state(format!("accel_lever_arm_{acc}_{}", xyz[c])))
            };
            let size = Vector3::new(
                a.row(0).dot(&r("x").transpose()),
                a.row(1).dot(&r("y").transpose()),
                0.0,
            );
            k_a * f
                + k2.component_mul(&f.component_mul(&f))
                + size
                + state("gyro_accel_time_offset".into()) * w.cross(&f)
        }
    };
    b + e * u + extra
}

fn reading_error(
    sys: &System,
    how: Reading,
    triad: Triad,
    input: &SensorInput,
    theta: &DVector<f64>,
) -> Vector3<f64> {
    match how {
        Reading::HandWritten => hand_reading_error(sys, triad, input, theta),
        Reading::Library => sys.model.reading_error(triad, input, theta),
    }
}

// ---------------------------------------------------------------------------------------
// The nonlinear error-derivative map and its numerical Jacobian.
// ---------------------------------------------------------------------------------------

/// `v̂'` of the nonlinear ECEF mechanization for a computed state and readings.
fn nav_acceleration(
    tr: &Truth,
    x_hat: &Vector3<f64>,
    v_hat: &Vector3<f64>,
    c_hat: &Matrix3<f64>,
    f_read_p: &Vector3<f64>,
) -> Vector3<f64> {
    let w = &tr.big_omega;
    c_hat * f_read_p + gravitation(tr.gravity, tr.mu, x_hat)
        - 2.0 * w.cross(v_hat)
        - w.cross(&w.cross(x_hat))
}

/// `ė` for the error `e` (full state vector) at the truth `tr`; returns the 9 navigation
/// rates (`θ̇ = 0`).
fn error_rate(sys: &System, tr: &Truth, how: Reading, e: &DVector<f64>) -> [f64; NAV] {
    let dx = e.fixed_rows::<3>(0).into_owned();
    let dv = e.fixed_rows::<3>(3).into_owned();
    let phi = e.fixed_rows::<3>(6).into_owned();
    let x_hat = tr.x + dx;
    let v_hat = tr.v + dv;
    let c_hat = exp_so3(&(-phi)) * tr.c;

    let input = tr.input();
    let omega_read = tr.omega_p + reading_error(sys, how, Triad::Gyro, &input, e);
    let f_read = tr.f_p + reading_error(sys, how, Triad::Accel, &input, e);

    let pos_rate = v_hat - tr.v;
    let vel_rate = nav_acceleration(tr, &x_hat, &v_hat, &c_hat, &f_read) - tr.a;

    let c_hat_dot = c_hat * cross_matrix(&omega_read) - cross_matrix(&tr.big_omega) * c_hat;
    let r = c_hat * tr.c.transpose();
    let r_dot = c_hat_dot * tr.c.transpose() + c_hat * tr.c_dot.transpose();
    let a = r_dot * r.transpose();
    // ṘRᵀ is skew for a rotation R(t); its symmetric part is rounding only.
    let sym = (a + a.transpose()).norm();
    assert!(sym < 1e-12, "ṘRᵀ not skew: |sym| = {sym:e}");
    let w = vee(&a);
    let phi_at = |s: f64| -log_so3(&(exp_so3(&(s * w)) * r));
    let att_rate = (phi_at(S_INNER_S) - phi_at(-S_INNER_S)) / (2.0 * S_INNER_S);

    let mut out = [0.0; NAV];
    for i in 0..3 {
        out[i] = pos_rate[i];
        out[3 + i] = vel_rate[i];
        out[6 + i] = att_rate[i];
    }
    out
}

/// The step of each state.
fn steps(sys: &System) -> Vec<f64> {
    let sigma = sys.model.prior_sigma();
    (0..sigma.len())
        .map(|j| match j {
            0..=2 => EPS_POSITION_M,
            3..=5 => EPS_VELOCITY_M_S,
            6..=8 => EPS_ATTITUDE_RAD,
            _ => sigma[j],
        })
        .collect()
}

/// The 9 × n central-difference Jacobian of the nonlinear map at e = 0.
fn numerical_jacobian(sys: &System, tr: &Truth, how: Reading, eps: &[f64]) -> DMatrix<f64> {
    let n = eps.len();
    let mut jac = DMatrix::zeros(NAV, n);
    let mut e = DVector::zeros(n);
    for j in 0..n {
        e[j] = eps[j];
        let plus = error_rate(sys, tr, how, &e);
        e[j] = -eps[j];
        let minus = error_rate(sys, tr, how, &e);
        e[j] = 0.0;
        for i in 0..NAV {
            jac[(i, j)] = (plus[i] - minus[i]) / (2.0 * eps[j]);
        }
    }
    jac
}

/// The library's F, navigation rows: `[F_nn, F_ni]` (9 × n).
fn analytic_f(sys: &System, k: &Kinematics) -> DMatrix<f64> {
    let n = sys.model.layout().dim();
    let mut f = DMatrix::zeros(NAV, n);
    f.fixed_view_mut::<9, 9>(0, 0).copy_from(&sys.f_nn(k));
    let mut f_ni = Mat9xN::zeros(n - NAV);
    sys.f_ni_into(k, &mut f_ni);
    f.view_mut((0, NAV), (NAV, n - NAV)).copy_from(&f_ni);
    f
}

// ---------------------------------------------------------------------------------------
// Comparison.
// ---------------------------------------------------------------------------------------

/// Column blocks: (name, first column, last column + 1).
fn column_blocks(sys: &System) -> Vec<(String, usize, usize)> {
    sys.model
        .layout()
        .blocks()
        .iter()
        .map(|b| (b.name.clone(), b.range.start, b.range.end))
        .collect()
}

/// Entries where `f_num` and `f_an` disagree beyond the tolerance: (row, col, |Δ|, tol).
fn violations(
    f_an: &DMatrix<f64>,
    f_num: &DMatrix<f64>,
    eps: &[f64],
    magnitudes: &[f64; 3],
) -> Vec<(usize, usize, f64, f64)> {
    let mut out = Vec::new();
    for j in 0..f_an.ncols() {
        for (rb, mag) in magnitudes.iter().enumerate() {
            let rows = 3 * rb..3 * rb + 3;
            let scale = rows.clone().map(|i| f_an[(i, j)].abs()).fold(0.0, f64::max);
            let floor = ROUNDOFF * f64::EPSILON * mag / eps[j];
            for i in rows {
                let d = (f_num[(i, j)] - f_an[(i, j)]).abs();
                let tol = RTOL * f_an[(i, j)].abs() + ATOL * scale + floor;
                if d.is_nan() || d > tol {
                    out.push((i, j, d, tol));
                }
            }
        }
    }
    out
}

/// Per (row block, column block): the largest |Δ| relative to the block's largest |F_an|,
/// or, for a block that is zero in F, the largest |F_num| (absolute).
#[derive(Default)]
struct BlockStats {
    /// (row block, column block name, worst relative |Δ| of a non-zero block,
    /// worst |F_num| of a block that is zero in F).
    cells: Vec<(usize, String, f64, f64)>,
}

impl BlockStats {
    fn add(&mut self, sys: &System, f_an: &DMatrix<f64>, f_num: &DMatrix<f64>) {
        for rb in 0..3 {
            for (name, c0, c1) in column_blocks(sys) {
                let an = f_an.view((3 * rb, c0), (3, c1 - c0));
                let num = f_num.view((3 * rb, c0), (3, c1 - c0));
                let scale = an.amax();
                let (rel, abs) = if scale > 0.0 {
                    ((num - an).amax() / scale, 0.0)
                } else {
                    (0.0, num.amax())
                };
                match self.cells.iter_mut().find(|c| c.0 == rb && c.1 == name) {
                    Some(c) => {
                        c.2 = c.2.max(rel);
                        c.3 = c.3.max(abs);
                    }
                    None => self.cells.push((rb, name, rel, abs)),
                }
            }
        }
    }

    fn print(&self, label: &str) {
        let mut text = format!(
            "xval_jacobian [{label}]: max |F_num − F_an| / max |F_an| per non-zero block\n"
        );
        for (rb, name, rel, abs) in &self.cells {
            if *rel > 0.0 {
                text += &format!("  {:>8} rows × {name:<24} {rel:.2e}\n", ROW_BLOCKS[*rb]);
            }
            if *abs > 0.0 {
                text += &format!(
                    "  {:>8} rows × {name:<24} zero in F, max |F_num| {abs:.2e}\n",
                    ROW_BLOCKS[*rb]
                );
            }
        }
        print!("{text}");
    }
}

/// Mutations of the analytic F that a working check must reject.
fn mutations(sys: &System, f_an: &DMatrix<f64>) -> Vec<(String, DMatrix<f64>)> {
    let mut out = Vec::new();
    // Negate every non-zero (row block × column block).
    for (rb, row_name) in ROW_BLOCKS.iter().enumerate() {
        for (name, c0, c1) in column_blocks(sys) {
            let r0 = 3 * rb;
            let block = f_an.view((r0, c0), (3, c1 - c0));
            if block.amax() > 0.0 {
                let mut m = f_an.clone();
                m.view_mut((r0, c0), (3, c1 - c0)).neg_mut();
                out.push((format!("−({row_name} rows × {name})"), m));
            }
        }
    }
    let w = cross_matrix(&sys.earth.omega_ie_e());
    // G + [Ω×]² instead of G − [Ω×]².
    let mut m = f_an.clone();
    let mut b = m.fixed_view_mut::<3, 3>(3, 0);
    b += 2.0 * w * w;
    out.push(("sign of −[Ω×]² in δv̇/δx".into(), m));
    // −[Ω×] instead of −2[Ω×] (Coriolis factor dropped).
    let mut m = f_an.clone();
    let mut b = m.fixed_view_mut::<3, 3>(3, 3);
    b += w;
    out.push(("Coriolis factor 2 dropped in δv̇/δv".into(), m));
    out
}

// ---------------------------------------------------------------------------------------
// The checks.
// ---------------------------------------------------------------------------------------

/// A deterministic, non-degenerate instrument error vector of about 1σ.
fn sample_theta(sys: &System) -> DVector<f64> {
    let sigma = sys.model.prior_sigma();
    DVector::from_iterator(
        sigma.len(),
        (0..sigma.len()).map(|i| {
            if i < NAV {
                0.0
            } else {
                sigma[i] * (1.7 * i as f64 + 0.3).sin()
            }
        }),
    )
}

fn assert_not_at_event(profile: &dyn AttitudeProfile, t: f64, duration_s: f64) {
    for ev in profile.events(duration_s) {
        assert!(
            (t - ev).abs() > 1e-3,
            "t = {t} is at an attitude event {ev}"
        );
    }
}

/// The library's kinematics agree with the truth built here.
fn assert_kinematics_match(k: &Kinematics, tr: &Truth, label: &str) {
    let checks = [
        ("x_e", (k.x_e - tr.x).norm(), 1e-9),
        ("v_e", (k.v_e - tr.v).norm(), 1e-12),
        ("c_p_to_e", (k.c_p_to_e - tr.c).norm(), 1e-13),
        ("f_e", (k.f_e - tr.f_e).norm(), 1e-11),
        ("f_p", (k.input.f_p - tr.f_p).norm(), 1e-11),
        (
            "omega_ip_p",
            (k.input.omega_ip_p - tr.omega_p).norm(),
            1e-15,
        ),
    ];
    for (what, d, tol) in checks {
        assert!(
            d <= tol,
            "{label} t={}: kinematics {what} off by {d:e}",
            k.t_s
        );
    }
}

/// Check F against the numerical Jacobian of one profile at the given times, under the
/// scenario's gravity and under the other model.
fn check_profile(label: &str, scenario: &Scenario, name: &str, times: &[f64]) {
    for gravity in [GravityModel::Normal, GravityModel::PointMass] {
        let mut scenario = scenario.clone();
        scenario.earth.gravity = gravity;
        check_profile_in(
            &format!("{label}, {}", gravity.name()),
            &scenario,
            name,
            times,
        );
    }
}

fn check_profile_in(label: &str, scenario: &Scenario, name: &str, times: &[f64]) {
    let sys = scenario.system().unwrap();
    let profile = scenario.profile(name, &sys).expect("known profile");
    let duration = scenario.calibration.duration_s;
    let eps = steps(&sys);
    assert_eq!(eps.len(), sys.model.layout().dim());
    let mut stats = BlockStats::default();
    for &t in times {
        assert_not_at_event(&*profile, t, duration);
        let tr = Truth::new(&sys, &*profile, t);
        let k = sys.kinematics(&*profile, t);
        assert_kinematics_match(&k, &tr, label);
        let mags = tr.term_magnitudes();

        // The error model written here agrees with the library's at an arbitrary θ.
        let theta = sample_theta(&sys);
        for triad in [Triad::Gyro, Triad::Accel] {
            let hand = hand_reading_error(&sys, triad, &tr.input(), &theta);
            let lib = sys.model.reading_error(triad, &tr.input(), &theta);
            assert!(
                (hand - lib).norm() <= 1e-12 * hand.norm().max(1e-300) + 1e-300,
                "{label} t={t} {triad:?}: reading error hand {hand} vs library {lib}"
            );
        }

        // At e = 0 the error rate vanishes (to rounding).
        let zero = DVector::zeros(eps.len());
        let g0 = error_rate(&sys, &tr, Reading::HandWritten, &zero);
        for (i, rate) in g0.iter().enumerate() {
            assert!(
                rate.abs() <= ROUNDOFF * f64::EPSILON * mags[i / 3],
                "{label} t={t}: ė(0)[{i}] = {rate:e}"
            );
        }

        let f_an = analytic_f(&sys, &k);
        let mut f_hand = None;
        for how in [Reading::HandWritten, Reading::Library] {
            let f_num = numerical_jacobian(&sys, &tr, how, &eps);
            let bad = violations(&f_an, &f_num, &eps, &mags);
            if !bad.is_empty() {
                let names = sys.model.layout().state_names();
                let list: Vec<String> = bad
                    .iter()
                    .take(12)
                    .map(|&(i, j, d, tol)| {
                        format!(
                            "  d({})/d({}): analytic {:.9e} numerical {:.9e} |Δ| {:.2e} > tol {:.2e}",
                            names[i],
                            names[j],
                            f_an[(i, j)],
                            f_num[(i, j)],
                            d,
                            tol
                        )
                    })
                    .collect();
                panic!(
                    "{label} t={t} ({how:?} reading error): {} entries of F disagree with the \
                     numerical Jacobian:\n{}",
                    bad.len(),
                    list.join("\n")
                );
            }
            stats.add(&sys, &f_an, &f_num);
            if how == Reading::HandWritten {
                f_hand = Some(f_num);
            }
        }

        // The check has teeth: each mutation of F must be rejected.
        let f_num = f_hand.expect("computed above");
        for (what, m) in mutations(&sys, &f_an) {
            assert!(
                !violations(&m, &f_num, &eps, &mags).is_empty(),
                "{label} t={t}: the check does not detect the mutation {what}"
            );
        }
    }
    stats.print(label);
}

const TIMES: [f64; 7] = [0.13, 2.71, 5.5, 7.9, 10.3, 16.4, 28.3];

/// The rate-table terms (PSINS's systematic calibration and the gyro g-sensitivity) on the
/// baseball stitch, whose rate turns (ω̇ ≠ 0) under a large specific force.
#[test]
fn xval_f_matches_numerical_jacobian_extended_model() {
    let mut scenario = Scenario::default();
    scenario.model.terms = slewcal::model::instrument::PSINS_TERMS
        .iter()
        .chain(&["gyro_g_sensitivity", "gyro_misalignment"])
        .map(|s| s.to_string())
        .collect();
    let sys = scenario.system().unwrap();
    assert_eq!(sys.model.layout().dim(), 9 + 31 + 9 + 3);
    let profile = scenario.profile("baseball_stitch", &sys).unwrap();
    for t in TIMES {
        assert!(profile.sample(t).omega_dot_ip_p.norm() > 1e-3, "t {t}");
    }
    check_profile(
        "extended model, stitch",
        &scenario,
        "baseball_stitch",
        &TIMES,
    );
}

#[test]
fn xval_f_matches_numerical_jacobian_stabilized() {
    check_profile("stabilized", &Scenario::default(), "stabilized", &TIMES);
}

#[test]
fn xval_f_matches_numerical_jacobian_six_position_ideal() {
    let mut scenario = Scenario::default();
    scenario.six_position.switches = SwitchKind::Ideal;
    check_profile("six_position ideal", &scenario, "six_position", &TIMES);
}

#[test]
fn xval_f_matches_numerical_jacobian_six_position_flown() {
    let mut scenario = Scenario::default();
    scenario.six_position.switches = SwitchKind::Flown;
    // 5.5, 10.3, 15.7, 20.2 and 25.9 s lie inside the five turns (the first 1 s of slots 1–5).
    let times = [0.13, 2.71, 5.5, 7.9, 10.3, 15.7, 16.4, 20.2, 25.9, 28.3];
    let sys = scenario.system().unwrap();
    let profile = scenario.profile("six_position", &sys).unwrap();
    for t in [5.5, 10.3, 15.7, 20.2, 25.9] {
        assert!(
            profile.sample(t).omega_ip_p.norm() > 0.5,
            "t = {t} should be inside a flown turn"
        );
    }
    check_profile("six_position flown", &scenario, "six_position", &times);
}

#[test]
fn xval_f_matches_numerical_jacobian_baseball_stitch() {
    check_profile(
        "baseball_stitch",
        &Scenario::default(),
        "baseball_stitch",
        &TIMES,
    );
}

/// At e = 0 the nonlinear `v̂'` equals the fixture's acceleration: the specific force the
/// library feeds the accelerometers is `f^P = Cᵀ(a + 2Ω×v + Ω×(Ω×x) − g)`. Also checks the
/// truth attitude kinematics `Ċ = C[ω×] − [Ω×]C` against a time difference of the library's C.
#[test]
fn xval_specific_force_consistency() {
    let mut flown = Scenario::default();
    flown.six_position.switches = SwitchKind::Flown;
    let cases = [
        (Scenario::default(), "stabilized"),
        (Scenario::default(), "six_position"),
        (flown, "six_position"),
        (Scenario::default(), "baseball_stitch"),
    ];
    let point_mass = |mut s: Scenario| {
        s.earth.gravity = GravityModel::PointMass;
        s
    };
    let cases: Vec<(Scenario, &str)> = cases
        .iter()
        .flat_map(|(s, n)| [(s.clone(), *n), (point_mass(s.clone()), *n)])
        .collect();
    for (scenario, name) in &cases {
        let sys = scenario.system().unwrap();
        let profile = scenario.profile(name, &sys).unwrap();
        let w = sys.earth.omega_ie_e();
        for &t in &[0.13, 2.71, 5.5, 7.9, 10.3, 15.7, 16.4, 28.3] {
            assert_not_at_event(&*profile, t, scenario.calibration.duration_s);
            let k = sys.kinematics(&*profile, t);
            let fx = sys.fixture.sample(t);

            // v̂' of the nonlinear mechanization with the library's f^P and C, error-free.
            let g = gravitation(sys.earth.gravity, sys.earth.mu_m3_s2, &k.x_e);
            let v_dot =
                k.c_p_to_e * k.input.f_p + g - 2.0 * w.cross(&k.v_e) - w.cross(&w.cross(&k.x_e));
            let scale = fx.a_e.norm() + g.norm() + k.f_e.norm();
            assert!(
                (v_dot - fx.a_e).norm() <= 1e-13 * scale,
                "{name} t={t}: v̂' = {v_dot} vs a = {}",
                fx.a_e
            );
            // The library's gravity and frame rotation are the ones used here (the point
            // mass is written out above).
            assert!((sys.earth.gravity_e(&k.x_e) - g).norm() <= 1e-14 * g.norm());
            let c_i_to_e =
                Rotation3::from_axis_angle(&Vector3::z_axis(), -sys.earth.omega_e_rad_s * t);
            assert!((sys.earth.c_i_to_e(t) - c_i_to_e.into_inner()).norm() <= 1e-15);
            // Centripetal 10 m × (2.6 rad/s)² = 67.6 m/s² horizontally and ~9.8 m/s² of
            // gravity reaction upward: |f| ≈ 68.3 m/s².
            let f = k.f_e.norm();
            assert!((68.0..68.6).contains(&f), "{name} t={t}: |f^E| = {f}");
            // f^E points up-ish: its component along the local down axis is ≈ −9.8 m/s².
            let down = sys.fixture.c_site_to_i().column(2).into_owned();
            let f_down = k.f_e.dot(&down);
            assert!(
                (-10.0..-9.6).contains(&f_down),
                "{name} t={t}: f_D = {f_down}"
            );

            // Ċ = C[ω×] − [Ω×]C against a central difference of the library's C(t).
            let h = 1e-5;
            let c_num = (sys.kinematics(&*profile, t + h).c_p_to_e
                - sys.kinematics(&*profile, t - h).c_p_to_e)
                / (2.0 * h);
            let c_dot =
                k.c_p_to_e * cross_matrix(&k.input.omega_ip_p) - cross_matrix(&w) * k.c_p_to_e;
            assert!(
                (c_num - c_dot).norm() <= 1e-8,
                "{name} t={t}: Ċ off by {:e}",
                (c_num - c_dot).norm()
            );
        }
    }
}
