//! Orientation design of a feasible slew (thesis §3.3, eq. 3.12–3.16; MODEL.md "Orientation of
//! a feasible slew (§3.3)" and "Desensitization").
//!
//! **The problem.** A zero-mean slew `R̄(τ)` — here the scenario's baseball stitch
//! `R̄(τ) = C₀ R_z(ωτ) R_x(2ωτ)` (P → I, eq. 3.9), `(1/T)∫₀ᵀ R̄ dτ = 0` over `T = 2π/|ω|`
//! (eq. 3.11) — nulls the accelerometer bias in the velocity error over a period (eq. 3.2–3.3).
//! Turning the whole slew by a constant `R̆` in I, `R₀(τ) = R̆ R̄(τ)`, keeps it zero-mean
//! (eq. 3.12) but changes what the remaining accelerometer errors do. With a constant specific
//! force `F = |F| u_F` the velocity error after one period is `Δv = T R̆ M R̆ᵀ F` (eq. 3.4) with
//!
//! * `M = (1/T) ∫₀ᵀ R̄(τ) D R̄ᵀ(τ) dτ`, `D = diag(s_a) + [(ψ_a + φ)×] + ñ_a` (eq. 3.4; scale
//!   factor, misalignment plus attitude error, non-orthogonality, in the notation of
//!   [`crate::model::notation`]: `hat`, `skew`, `tilde`);
//! * `ΔP = E[Δv Δvᵀ] = T²|F|² E[(R̆ M R̆ᵀ u_F)(R̆ M R̆ᵀ u_F)ᵀ]` (eq. 3.5, 3.13);
//! * `vec(R̆ M R̆ᵀ u_F) = (u_Fᵀ R̆ ⊗ R̆) vec(M)` by `vec(ABC) = (Cᵀ ⊗ A) vec(B)` (appendix C,
//!   `vec` column by column), so `λᵀΔPλ = T²|F|² xᵀ W x` (eq. 3.14–3.16) with
//!   `x = (u_Fᵀ R̆ ⊗ R̆)ᵀ λ` and `W = E[vec(M) vec(M)ᵀ]`.
//!
//! `vec(M)` is linear in the twelve error states `θ = (s_a, ψ_a, φ, n_a)`, `vec(M) = K θ`, so
//! with their prior covariance `P_θ` (diagonal, from the scenario's priors)
//! `W = K P_θ Kᵀ` (9×9, symmetric positive semi-definite). [`k_matrix`] computes K column by
//! column, `K_j = vec((1/T)∫ R̄ D_j R̄ᵀ dτ)` for the unit error `θ = e_j`, by the trapezoidal
//! rule on [`PERIOD_POINTS`] equally spaced points of one period. The integrand is a
//! trigonometric polynomial in ωτ of degree ≤ 6 (R̄ has degree ≤ 3), which that rule
//! integrates *exactly* once it has more than six points, so K is exact to rounding.
//!
//! The cost minimized over `R̆` is `J(R̆) = xᵀ W x = E[(λᵀ R̆ M R̆ᵀ u_F)²]` (eq. 3.7, 3.16),
//! dimensionless; `T|F| √J` is the 1σ of `λᵀΔv` over one period (m/s), reported alongside.
//! As the thesis shows (after eq. 3.16), `|x| = |λ||u_F| = 1`: indeed
//! `x = (R̆ᵀu_F) ⊗ (R̆ᵀλ) = vec(b aᵀ)` with the unit vectors `a = R̆ᵀu_F`, `b = R̆ᵀλ`.
//! Hence `λ_min(W) ≤ J(R̆)` for every `R̆`, the thesis's lower bound. W depends on the slew's
//! shape only: not on ω (a period mean), and a different `C₀` only rotates it,
//! `W → (C ⊗ C) W (C ⊗ C)ᵀ`.
//!
//! **What the thesis leaves open, and what is chosen here.**
//!
//! * *Which M.* Eq. 3.13–3.16 drop the `1/T` of eq. 3.4's M but keep the `T²`; M here is
//!   eq. 3.4's (with `1/T`), so `ΔP = T²|F|² E[…]` has units (m/s)² as eq. 3.5 says.
//! * *The attitude error φ* is the thesis's body-frame `φ = R₀ᵀΦ`, taken "nominally constant"
//!   (after eq. 3.1): a random constant in P with the scenario's `prior.attitude_rad`.
//! * *The skew part drops out.* `R̄ [v×] R̄ᵀ = [(R̄ v)×]`, so for any constant v in P the
//!   period mean is `[((1/T)∫R̄ dτ · v)×] = 0`: on a zero-mean slew the misalignment ψ_a and a
//!   body-fixed φ contribute *nothing* to M (their columns of K vanish — a test), and M is
//!   symmetric. The stitch's average also removes two of the five traceless symmetric
//!   directions (and the x non-orthogonality entirely): W has rank 4 — the trace and three
//!   traceless directions — and `λ_min(W) = 0` (to rounding). The thesis's bound is true but
//!   trivial.
//! * *A bound that is not trivial* (reported as `bound_trace`): the component of x along
//!   `e_I = vec(I)/√3` is `tr(b aᵀ)/√3 = c/√3`, `c = λᵀu_F`, whatever R̆. So
//!   `J ≥ (c²/3) min{xᵀWx : e_Iᵀx = 1} = (c²/3) / (e_Iᵀ W⁺ e_I)` ([`trace_bound`]; 0 if `e_I`
//!   has a part in W's null space). With one prior per block, as the scenario has, `tr M =
//!   Σ s_a` is uncorrelated with M's traceless part, `e_I` is an eigenvector of W with
//!   eigenvalue `σ²_s`, and the bound is `σ²_s c²/3`: the isotropic part `(Σ s_a / 3) F` of
//!   the velocity error, which no orientation changes. It is not attained in general either.
//! * *The thesis's closing equation* `(R̆ ⊗ R̆) = (u_F ⊗ I) λ xᵀ` has no solution at all: its
//!   left side is orthogonal (rank 9), its right side has rank ≤ 1. What a minimizer needs is
//!   an eigenvector of λ_min of the form `vec(b aᵀ)` with unit a, b at angle `acos c`, which a
//!   W generally does not have (here the eigenvectors of λ_min = 0 span W's null space, and
//!   J = 0 would need four independent conditions `bᵀM_j a = 0` on a rotation's three
//!   degrees of freedom). So `R̆` is found by optimization over rotations, and both the bounds
//!   and the value reached are reported.
//! * *Optimization.* `R̆ = exp([r×]) R_start`, r ∈ ℝ³, minimized by Nelder–Mead
//!   ([`minimize_over_rotations`]: initial simplex 0.3 rad, then two restarts re-centred on the
//!   best point with a smaller simplex) from the deterministic starts of [`start_rotations`]:
//!   the identity, the other 23 rotations of the cube, and 24 quasi-random rotations (Halton
//!   sequence in bases 2, 3, 5 through Shoemake's uniform quaternion map). The minimizer is not
//!   unique: J depends on `R̆` only through `(a, b)`, and `(a, b) → (−a, −b)`
//!   (`R̆ → R̆ Q`, Q the half turn about `a × b`) leaves it unchanged. The first best start
//!   (in the order above) is reported, with the number of starts that reached the best value
//!   (within 1e-7 relative), a measure of how sure the global minimum is.
//! * *u_F.* The thesis assumes F constant. On the centrifuge it is not: the arm's centripetal
//!   acceleration (`r_a ω_c²`, 67.6 m/s² by default) turns with the arm. `F` is taken as the
//!   mean over the calibration (`calibration.duration_s`) of the true specific force in I
//!   (`C_E^I(t) f^E(t)`, Gauss–Legendre, 3 points on steps ≤ `calibration.step_s`),
//!   `u_F = F/|F|`; the ratio `|mean f| / mean |f|` is reported so that the user sees how far
//!   from constant the force is (≈ 0.14 by default: the §3.3 model then describes only the
//!   mean, gravity-reaction, part of the force).
use crate::filter::System;
use crate::maneuver::{AttitudeProfile, BaseballStitch};
use crate::model::instrument::ErrorModel;
use crate::model::notation::{hat, skew, tilde};
use crate::numerics::{gauss_legendre_unit, nelder_mead, NelderMeadOptions};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// 9-vectors (`vec` of a 3×3 matrix, column-major).
pub type Vector9 = SVector<f64, 9>;
/// 9×9 matrices (W).
pub type Matrix9 = SMatrix<f64, 9, 9>;
/// K: `vec(M) = K θ`, θ = (s_a, ψ_a, φ, n_a).
pub type KMatrix = SMatrix<f64, 9, 12>;

/// Points of the trapezoidal rule over one period; exact for the degree-6 integrand.
pub const PERIOD_POINTS: usize = 32;

/// The twelve error states of D, in the order of K's columns.
pub const THETA_NAMES: [&str; 12] = [
    "accel_scale_factor_x",
    "accel_scale_factor_y",
    "accel_scale_factor_z",
    "accel_misalignment_x",
    "accel_misalignment_y",
    "accel_misalignment_z",
    "attitude_body_x",
    "attitude_body_y",
    "attitude_body_z",
    "accel_nonorthogonality_x",
    "accel_nonorthogonality_y",
    "accel_nonorthogonality_z",
];

/// Which of the mission's covectors gives λ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Which {
    Downrange,
    Crossrange,
}

impl Which {
    pub fn as_str(self) -> &'static str {
        match self {
            Which::Downrange => "downrange",
            Which::Crossrange => "crossrange",
        }
    }
}

impl std::str::FromStr for Which {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "downrange" => Ok(Which::Downrange),
            "crossrange" => Ok(Which::Crossrange),
            _ => Err(format!(
                "unknown covector `{s}`; allowed: downrange, crossrange"
            )),
        }
    }
}

/// Prior 1σ of the error states in D.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DPriors {
    pub scale_factor: f64,
    /// 0 when the model has no accelerometer misalignment (`model.platform_frame =
    /// "accelerometer"`).
    pub misalignment_rad: f64,
    /// The body-frame attitude error φ (the navigation attitude prior).
    pub attitude_rad: f64,
    pub nonorthogonality_rad: f64,
}

impl DPriors {
    /// The priors of an error model's accelerometer scale factor, misalignment and
    /// non-orthogonality blocks, and its attitude prior; a missing block has 1σ = 0.
    pub fn of_model(model: &ErrorModel) -> Self {
        let sigma = model.prior_sigma();
        let of = |block: &str| {
            model
                .layout()
                .block(block)
                .map(|b| sigma[b.range.start])
                .unwrap_or(0.0)
        };
        Self {
            scale_factor: of("accel_scale_factor"),
            misalignment_rad: of("accel_misalignment"),
            // The design takes one attitude prior for all axes: the RMS of the axes' (the
            // value itself for the thesis's isotropic prior).
            attitude_rad: {
                let a = model.nav_prior().attitude_rad;
                ((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) / 3.0).sqrt()
            },
            nonorthogonality_rad: of("accel_nonorthogonality"),
        }
    }

    /// 1σ of each state of θ, in the order of [`THETA_NAMES`].
    pub fn sigmas(&self) -> [f64; 12] {
        let mut s = [0.0; 12];
        for (k, v) in [
            self.scale_factor,
            self.misalignment_rad,
            self.attitude_rad,
            self.nonorthogonality_rad,
        ]
        .into_iter()
        .enumerate()
        {
            s[3 * k..3 * k + 3].fill(v);
        }
        s
    }
}

/// `D_j`, the D of the unit error `θ = e_j` (j in the order of [`THETA_NAMES`]).
pub fn d_basis(j: usize) -> Matrix3<f64> {
    let e = Vector3::ith(j % 3, 1.0);
    match j / 3 {
        0 => hat(&e),
        1 | 2 => skew(&e),
        3 => tilde(&e),
        _ => panic!("θ has 12 states"),
    }
}

/// `vec(A)`, column by column (appendix C).
pub fn vec9(a: &Matrix3<f64>) -> Vector9 {
    Vector9::from_column_slice(a.as_slice())
}

/// K of a slew: column j is `vec((1/T)∫₀ᵀ R̄ D_j R̄ᵀ dτ)`, by the trapezoidal rule on
/// `n_points` equally spaced points of one period (exact for `n_points > 6`, see the module
/// doc).
pub fn k_matrix(stitch: &BaseballStitch, n_points: usize) -> KMatrix {
    let t = stitch.period_s();
    let mut m = [Matrix3::zeros(); 12];
    for i in 0..n_points {
        let r = stitch.sample(t * i as f64 / n_points as f64).c_p_to_i;
        for (j, mj) in m.iter_mut().enumerate() {
            *mj += r * d_basis(j) * r.transpose();
        }
    }
    let mut k = KMatrix::zeros();
    for (j, mj) in m.iter().enumerate() {
        k.set_column(j, &vec9(&(mj / n_points as f64)));
    }
    k
}

/// `W = K P_θ Kᵀ`, `P_θ = diag(σ²)`.
pub fn w_matrix(k: &KMatrix, sigmas: &[f64; 12]) -> Matrix9 {
    let p = SVector::<f64, 12>::from_iterator(sigmas.iter().map(|s| s * s));
    let kp = k * SMatrix::<f64, 12, 12>::from_diagonal(&p);
    let w = kp * k.transpose();
    (w + w.transpose()) * 0.5
}

/// `x = (u_Fᵀ R̆ ⊗ R̆)ᵀ λ` (eq. 3.16).
pub fn kronecker_x(r: &Matrix3<f64>, u_f: &Vector3<f64>, lambda: &Vector3<f64>) -> Vector9 {
    let a = (u_f.transpose() * r).kronecker(r);
    a.transpose() * lambda
}

/// `J(R̆) = xᵀ W x` (eq. 3.16).
pub fn cost(w: &Matrix9, r: &Matrix3<f64>, u_f: &Vector3<f64>, lambda: &Vector3<f64>) -> f64 {
    let x = kronecker_x(r, u_f, lambda);
    x.dot(&(w * x))
}

/// Eigenvalues of W, ascending.
pub fn eigenvalues_ascending(w: &Matrix9) -> Vec<f64> {
    let mut e: Vec<f64> = w.symmetric_eigen().eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    e
}

/// The trace bound (module doc): every feasible x has the component `c/√3` along
/// `e_I = vec(I)/√3` (`c = λᵀu_F`), so `J ≥ (c²/3) min{xᵀWx : e_Iᵀx = 1}
/// = (c²/3) / (e_Iᵀ W⁺ e_I)`, and 0 when `e_I` has a part in W's null space (eigenvalues at
/// most `1e-12 λ_max` count as null).
pub fn trace_bound(w: &Matrix9, c: f64) -> f64 {
    let e = vec9(&Matrix3::identity()) / 3f64.sqrt();
    let eig = w.symmetric_eigen();
    let mu_max = eig.eigenvalues.amax();
    if mu_max <= 0.0 {
        return 0.0;
    }
    let (mut inv, mut null) = (0.0, 0.0);
    for (i, mu) in eig.eigenvalues.iter().enumerate() {
        let p = eig.eigenvectors.column(i).dot(&e).powi(2);
        if *mu > 1e-12 * mu_max {
            inv += p / mu;
        } else {
            null += p;
        }
    }
    if null > 1e-12 {
        0.0
    } else {
        c * c / 3.0 / inv
    }
}

/// Radical inverse of `i` in base `b` (Halton sequence).
fn radical_inverse(mut i: u64, b: u64) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// The deterministic starts of the search: identity, the other 23 rotations of the cube
/// (signed permutation matrices of determinant +1), and 24 quasi-random rotations (Halton in
/// bases 2, 3, 5, mapped to unit quaternions by Shoemake's uniform map).
pub fn start_rotations() -> Vec<Matrix3<f64>> {
    let mut out = vec![Matrix3::identity()];
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    for p in perms {
        for signs in 0..8u32 {
            let mut m = Matrix3::zeros();
            for (row, &c) in p.iter().enumerate() {
                m[(row, c)] = if signs >> row & 1 == 1 { -1.0 } else { 1.0 };
            }
            if m.determinant() > 0.0 && m != Matrix3::identity() {
                out.push(m);
            }
        }
    }
    for i in 1..=24u64 {
        let (u1, u2, u3) = (
            radical_inverse(i, 2),
            radical_inverse(i, 3),
            radical_inverse(i, 5),
        );
        let tau = std::f64::consts::TAU;
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let q = nalgebra::Quaternion::new(
            b * (tau * u3).cos(),
            a * (tau * u2).sin(),
            a * (tau * u2).cos(),
            b * (tau * u3).sin(),
        );
        out.push(
            UnitQuaternion::from_quaternion(q)
                .to_rotation_matrix()
                .into_inner(),
        );
    }
    out
}

/// A local minimum from one start.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalMinimum {
    pub start: Matrix3<f64>,
    pub rotation: Matrix3<f64>,
    pub value: f64,
}

/// Minimize `f` over SO(3) from every start: `R̆ = exp([r×]) R_start`, Nelder–Mead in r
/// ([`crate::numerics::nelder_mead`], simplex 0.3 rad), then twice re-centred on the best
/// rotation with simplices of 0.03 and 0.003 rad; each search stops when its simplex's values
/// agree within 1e-13 (relative) and its vertices within 1e-10 rad, or after 4000 evaluations.
/// Returns one local minimum per start, in the order of `starts`.
pub fn minimize_over_rotations(
    f: &dyn Fn(&Matrix3<f64>) -> f64,
    starts: &[Matrix3<f64>],
) -> Vec<LocalMinimum> {
    minimize_over_rotations_with_progress(f, starts, &|| {})
}

/// [`minimize_over_rotations`], calling `on_start` after each start's search (progress).
pub fn minimize_over_rotations_with_progress(
    f: &dyn Fn(&Matrix3<f64>) -> f64,
    starts: &[Matrix3<f64>],
    on_start: &(dyn Fn() + Sync),
) -> Vec<LocalMinimum> {
    starts
        .iter()
        .map(|start| {
            let mut r0 = *start;
            let mut value = f(&r0);
            for step in [0.3, 0.03, 0.003] {
                let g = |r: &Vector3<f64>| f(&(Rotation3::new(*r).into_inner() * r0));
                let opts = NelderMeadOptions {
                    step,
                    f_rel_tol: 1e-13,
                    x_tol: 1e-10,
                    max_evals: 4000,
                };
                let (r, v) = nelder_mead(&g, Vector3::zeros(), &opts);
                if v <= value {
                    value = v;
                    r0 = Rotation3::new(r).into_inner() * r0;
                }
            }
            // Re-orthonormalize the product of rotations (a half turn included).
            let rotation = crate::maneuver::nearest_rotation(&r0);
            on_start();
            LocalMinimum {
                start: *start,
                rotation,
                value: f(&rotation),
            }
        })
        .collect()
}

/// `(roll, pitch, yaw)` in degrees of `C = R_z(yaw) R_y(pitch) R_x(roll)`, the scenario's
/// convention ([`crate::maneuver::rpy_deg_to_matrix`]).
pub fn matrix_to_rpy_deg(c: &Matrix3<f64>) -> [f64; 3] {
    let (r, p, y) = Rotation3::from_matrix_unchecked(*c).euler_angles();
    [r.to_degrees(), p.to_degrees(), y.to_degrees()]
}

pub(crate) fn to3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn deg3(v: &Vector3<f64>) -> [f64; 3] {
    to3(&v.map(f64::to_degrees))
}

/// The mean specific force of the calibration, in I.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecificForce {
    /// Length of the average (s): `calibration.duration_s`.
    pub duration_s: f64,
    /// `F = mean of C_E^I(t) f^E(t)` (m/s²).
    pub mean_i_m_s2: [f64; 3],
    /// `|F|` (m/s²).
    pub mean_norm_m_s2: f64,
    /// Mean of `|f(t)|` (m/s²).
    pub mean_magnitude_m_s2: f64,
    /// `|F| / mean |f|`: 1 for a constant force, ≪ 1 when it turns (the centrifuge).
    pub constancy_ratio: f64,
    /// `u_F = F/|F|`.
    pub direction_i: [f64; 3],
}

/// The mean over `[0, duration_s]` of the true specific force in I, by 3-point Gauss–Legendre
/// on equal steps no longer than `step_s`.
pub fn mean_specific_force(
    system: &System,
    profile: &dyn AttitudeProfile,
    duration_s: f64,
    step_s: f64,
) -> SpecificForce {
    let n = crate::numerics::steps_in_span(duration_s, step_s);
    let h = duration_s / n as f64;
    let gl = gauss_legendre_unit(3);
    let mut sum = Vector3::zeros();
    let mut mag = 0.0;
    for i in 0..n {
        for &(x, w) in &gl {
            let t = (i as f64 + x) * h;
            let f_i = system.earth.c_e_to_i(t) * system.kinematics(profile, t).f_e;
            sum += w * f_i;
            mag += w * f_i.norm();
        }
    }
    let mean = sum / n as f64;
    let mean_mag = mag / n as f64;
    let norm = mean.norm();
    SpecificForce {
        duration_s,
        mean_i_m_s2: to3(&mean),
        mean_norm_m_s2: norm,
        mean_magnitude_m_s2: mean_mag,
        constancy_ratio: norm / mean_mag,
        direction_i: to3(&(mean / norm)),
    }
}
