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
//!   [`crate::notation`]: `hat`, `skew`, `tilde`);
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
//! * *λ.* The velocity part `λ(t₀)[3..6]` of the mission's downrange (or crossrange) covector
//!   at launch, normalized — MODEL.md: the optimal slews use the mission covectors; §3.3's
//!   problem is on Δv. The covector form is `optimal_slew.design_covector` (the form the optimal
//!   slews are designed with). Its coordinates are those of E at launch, whose axes are E's,
//!   the axes of the calibration's I (I = E at t = 0). The navigation part of a covector obeys
//!   `λ̇_n = −F_nnᵀ λ_n`, which does not involve the platform's attitude, so both missions give
//!   the same λ; the mission changes only how the covariance runs are judged.
//! * *u_F.* The thesis assumes F constant. On the centrifuge it is not: the arm's centripetal
//!   acceleration (`r_a ω_c²`, 67.6 m/s² by default) turns with the arm. `F` is taken as the
//!   mean over the calibration (`calibration.duration_s`) of the true specific force in I
//!   (`C_E^I(t) f^E(t)`, Gauss–Legendre, 3 points on steps ≤ `calibration.step_s`),
//!   `u_F = F/|F|`; the ratio `|mean f| / mean |f|` is reported so that the user sees how far
//!   from constant the force is (≈ 0.14 by default: the §3.3 model then describes only the
//!   mean, gravity-reaction, part of the force).
//! * *Covariance runs.* The scenario's baseball stitch (`C₀` from
//!   `baseball_stitch.initial_rpy_deg`) and the reoriented one, `C₀ ← R̆ C₀` (R̆ acts in I), are
//!   run through [`crate::filter::run_calibration`] on the scenario's system and judged by the
//!   mission's index `σ²_DR + σ²_CR` and 1σ misses, for every covector form the scenario lists.
//!   The reoriented stitch is also given as the scenario key `baseball_stitch.initial_rpy_deg`
//!   that reproduces it.

use crate::attitude::{shortest_rotation_vector, AttitudeProfile, BaseballStitch};
use crate::dynamics::System;
use crate::filter::{prior_covariance, run_calibration, CalibrationRecord, NoObserver};
use crate::instrument::ErrorModel;
use crate::mission::{gauss_legendre_unit, CovectorForm, MissCovectors};
use crate::notation::{hat, skew, tilde};
use crate::scenario::{Scenario, ScenarioError};
use crate::study::{run_missions, StudyError};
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

/// Why an orientation design failed.
#[derive(Debug, thiserror::Error)]
pub enum OrientError {
    /// The scenario is invalid, or its mission cannot be flown, or a calibration failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The mission name is not one of [`crate::scenario::MISSIONS`].
    #[error("unknown mission `{0}`; allowed: slewing, stabilized")]
    UnknownMission(String),
    /// λ or u_F is zero, so there is no direction to design for.
    #[error("{0}")]
    Degenerate(String),
}

impl From<ScenarioError> for OrientError {
    fn from(e: ScenarioError) -> Self {
        OrientError::Study(StudyError::Scenario(e))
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
            attitude_rad: model.nav_prior().attitude_rad,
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

/// Nelder–Mead on ℝ³ (reflection 1, expansion 2, contraction ½, shrink ½), from `x0` with an
/// initial simplex of edge `step`; stops when the simplex's values agree within
/// `1e-13 (|f| + 1e-300)` and its vertices within 1e-10, or after `max_evals` evaluations.
fn nelder_mead(
    f: &dyn Fn(&Vector3<f64>) -> f64,
    x0: Vector3<f64>,
    step: f64,
    max_evals: usize,
) -> (Vector3<f64>, f64) {
    let mut s: Vec<(Vector3<f64>, f64)> = (0..4)
        .map(|i| {
            let mut x = x0;
            if i > 0 {
                x[i - 1] += step;
            }
            (x, f(&x))
        })
        .collect();
    let mut evals = 4;
    while evals < max_evals {
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread_f = s[3].1 - s[0].1;
        let spread_x = (1..4).map(|i| (s[i].0 - s[0].0).amax()).fold(0.0, f64::max);
        if spread_f <= 1e-13 * (s[0].1.abs() + 1e-300) && spread_x <= 1e-10 {
            break;
        }
        let c = (s[0].0 + s[1].0 + s[2].0) / 3.0;
        let worst = s[3];
        let xr = c + (c - worst.0);
        let fr = f(&xr);
        evals += 1;
        if fr < s[0].1 {
            let xe = c + 2.0 * (c - worst.0);
            let fe = f(&xe);
            evals += 1;
            s[3] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < s[2].1 {
            s[3] = (xr, fr);
            continue;
        }
        let (xc, fc) = if fr < worst.1 {
            let xc = c + 0.5 * (xr - c);
            (xc, f(&xc))
        } else {
            let xc = c + 0.5 * (worst.0 - c);
            (xc, f(&xc))
        };
        evals += 1;
        if fc < fr.min(worst.1) {
            s[3] = (xc, fc);
            continue;
        }
        let best = s[0].0;
        for v in s.iter_mut().skip(1) {
            v.0 = best + 0.5 * (v.0 - best);
            v.1 = f(&v.0);
        }
        evals += 3;
    }
    s.sort_by(|a, b| a.1.total_cmp(&b.1));
    s[0]
}

/// A local minimum from one start.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalMinimum {
    pub start: Matrix3<f64>,
    pub rotation: Matrix3<f64>,
    pub value: f64,
}

/// Minimize `f` over SO(3) from every start: `R̆ = exp([r×]) R_start`, Nelder–Mead in r
/// (simplex 0.3 rad), then twice re-centred on the best rotation with simplices of 0.03 and
/// 0.003 rad. Returns one local minimum per start, in the order of `starts`.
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
                let (r, v) = nelder_mead(&g, Vector3::zeros(), step, 4000);
                if v <= value {
                    value = v;
                    r0 = Rotation3::new(r).into_inner() * r0;
                }
            }
            // Re-orthonormalize the product of rotations.
            let rotation = Rotation3::from_matrix(&r0).into_inner();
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
/// convention ([`rpy_deg_to_matrix`]).
pub fn matrix_to_rpy_deg(c: &Matrix3<f64>) -> [f64; 3] {
    let (r, p, y) = Rotation3::from_matrix_unchecked(*c).euler_angles();
    [r.to_degrees(), p.to_degrees(), y.to_degrees()]
}

fn to3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn deg3(v: &Vector3<f64>) -> [f64; 3] {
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
    let n = crate::filter::steps_in_span(duration_s, step_s);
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

/// One error state of D: its prior and the size of its column of K.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThetaColumn {
    pub name: String,
    pub prior_sigma: f64,
    /// `|K_j|`: the size of `vec(M)` per unit of the error; 0 (to rounding) for the
    /// misalignment and attitude columns on a zero-mean slew.
    pub k_column_norm: f64,
}

/// A constant orientation R̆ (acts in I) and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Orientation {
    /// `J(R̆)` (dimensionless).
    pub cost: f64,
    /// `T |F| √J`: 1σ of `λᵀΔv` after one period (m/s).
    pub sigma_delta_v_m_s: f64,
    /// R̆ as a 3×3 matrix, rows.
    pub matrix_i: [[f64; 3]; 3],
    /// R̆'s rotation vector in I (deg; angle in [0, 180°]).
    pub rotation_vector_i_deg: [f64; 3],
    /// Its angle (deg).
    pub angle_deg: f64,
    /// `(roll, pitch, yaw)` of R̆ in I (deg), `R̆ = R_z(yaw) R_y(pitch) R_x(roll)`.
    pub rpy_i_deg: [f64; 3],
    /// R̆'s rotation vector in the site's NED axes at t = 0, `C_L^Iᵀ R̆ C_L^I` (deg).
    pub rotation_vector_ned_deg: [f64; 3],
    /// The `baseball_stitch.initial_rpy_deg` that gives `C₀ = R̆ C₀` (deg).
    pub initial_rpy_deg: [f64; 3],
}

/// The miss one instrument covariance leaves, for one covector form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormMiss {
    pub covector: CovectorForm,
    pub index_m2: f64,
    pub sigma_downrange_m: f64,
    pub sigma_crossrange_m: f64,
    pub correlation: f64,
    pub cep_m: f64,
}

/// One covariance run of a stitch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StitchRun {
    /// `baseball_stitch` or `baseball_stitch_reoriented`.
    pub name: String,
    /// `C₀` (P → I), rows.
    pub c0_p_to_i: [[f64; 3]; 3],
    pub steps: usize,
    pub fixes: usize,
    /// The miss per covector form of the mission.
    pub miss: Vec<FormMiss>,
}

/// The §3.3 orientation design of the scenario's baseball stitch for one mission covector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrientationDesign {
    pub mission: String,
    pub covector: Which,
    /// The form of the covector λ comes from (`optimal_slew.design_covector`).
    pub covector_form: CovectorForm,
    /// `|λ(t₀)[3..6]|` before normalization (m per m/s of launch velocity error, = s).
    pub lambda_velocity_norm_s: f64,
    /// λ, unit, in I.
    pub lambda_i: [f64; 3],
    pub specific_force: SpecificForce,
    /// `c = λᵀ u_F`, which no R̆ changes.
    pub lambda_dot_u_f: f64,
    pub rate_rad_s: f64,
    /// T = 2π/|ω| (s).
    pub period_s: f64,
    /// θ's states, priors and columns of K.
    pub theta: Vec<ThetaColumn>,
    /// W (9×9), rows.
    pub w: Vec<[f64; 9]>,
    /// W's eigenvalues, ascending.
    pub w_eigenvalues: Vec<f64>,
    /// W's rank: eigenvalues above `1e-12 λ_max` (4 for the baseball stitch, module doc).
    pub w_rank: usize,
    /// `λ_min(W)`, the thesis's lower bound of J.
    pub bound: f64,
    /// `(c²/3) / (e_Iᵀ W⁺ e_I)`, the trace bound (module doc; [`trace_bound`]).
    pub bound_trace: f64,
    /// R̆ = I, the stitch as the scenario has it.
    pub identity: Orientation,
    /// The best R̆ found.
    pub optimum: Orientation,
    pub starts: usize,
    /// Starts whose local minimum is within 1e-7 (relative) of the best.
    pub starts_at_best: usize,
    /// Largest local minimum over the starts (how different the local minima are).
    pub worst_local_minimum: f64,
    /// The mission's miss with the prior instrument covariance, per covector form.
    pub uncalibrated: Vec<FormMiss>,
    /// The original stitch, then the reoriented one.
    pub runs: Vec<StitchRun>,
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

fn misses(
    system: &System,
    covectors: &[MissCovectors],
    p: &nalgebra::DMatrix<f64>,
) -> Vec<FormMiss> {
    covectors
        .iter()
        .map(|c| {
            let s = c.statistics(&system.model, p);
            FormMiss {
                covector: c.form,
                index_m2: s.index_m2,
                sigma_downrange_m: s.sigma_downrange_m,
                sigma_crossrange_m: s.sigma_crossrange_m,
                correlation: s.correlation,
                cep_m: s.cep_m,
            }
        })
        .collect()
}

/// The §3.3 orientation design (module doc) of the scenario's baseball stitch for the
/// downrange or crossrange covector of `mission` (`slewing` or `stabilized`; it need not be
/// listed in `study.missions`), with the covariance runs of the original and the reoriented
/// stitch.
pub fn orientation_design(
    scenario: &Scenario,
    mission: &str,
    covector: Which,
) -> Result<OrientationDesign, OrientError> {
    orientation_design_with_progress(scenario, mission, covector, &|| {})
}

/// [`orientation_design`], calling `on_start` after the search from each of the
/// [`start_rotations`] (progress; the library never prints).
pub fn orientation_design_with_progress(
    scenario: &Scenario,
    mission: &str,
    covector: Which,
    on_start: &(dyn Fn() + Sync),
) -> Result<OrientationDesign, OrientError> {
    scenario.validate()?;
    if scenario.mission_platform(mission).is_none() {
        return Err(OrientError::UnknownMission(mission.to_string()));
    }
    let form = scenario.optimal_slew.design_covector;
    let mut sc = scenario.clone();
    sc.study.missions = vec![mission.to_string()];
    if !sc.study.covectors.contains(&form) {
        sc.study.covectors.push(form);
    }
    let system = sc.system();
    let (_, missions) = run_missions(&sc, &system)?;
    let mission_run = &missions[0];
    let cov = mission_run
        .covectors
        .iter()
        .find(|c| c.form == form)
        .expect("the form was added");
    let full = match covector {
        Which::Downrange => &cov.downrange_t0,
        Which::Crossrange => &cov.crossrange_t0,
    };
    let lam_v = Vector3::new(full[3], full[4], full[5]);
    let lam_norm = lam_v.norm();
    if !(lam_norm > 0.0 && lam_norm.is_finite()) {
        return Err(OrientError::Degenerate(format!(
            "the {} covector of mission `{mission}` has no velocity part",
            covector.as_str()
        )));
    }
    let lambda = lam_v / lam_norm;

    let stitch = sc.baseball_stitch_profile(&system);
    let force = mean_specific_force(
        &system,
        &stitch,
        sc.calibration.duration_s,
        sc.calibration.step_s,
    );
    if !(force.mean_norm_m_s2 > 0.0 && force.mean_norm_m_s2.is_finite()) {
        return Err(OrientError::Degenerate(
            "the mean specific force of the calibration is zero".into(),
        ));
    }
    let u_f = Vector3::from(force.direction_i);
    let c = lambda.dot(&u_f);

    let priors = DPriors::of_model(&system.model);
    let sigmas = priors.sigmas();
    let k = k_matrix(&stitch, PERIOD_POINTS);
    let w = w_matrix(&k, &sigmas);
    let eig = eigenvalues_ascending(&w);
    let bound = eig[0];
    let bound_trace = trace_bound(&w, c);

    let t = stitch.period_s();
    let c_l_to_i = system.fixture.c_ned_to_ecef();
    let describe = |r: &Matrix3<f64>| {
        let j = cost(&w, r, &u_f, &lambda);
        let rv = shortest_rotation_vector(r);
        Orientation {
            cost: j,
            sigma_delta_v_m_s: t * force.mean_norm_m_s2 * j.max(0.0).sqrt(),
            matrix_i: rows(r),
            rotation_vector_i_deg: deg3(&rv),
            angle_deg: rv.norm().to_degrees(),
            rpy_i_deg: matrix_to_rpy_deg(r),
            rotation_vector_ned_deg: deg3(&shortest_rotation_vector(
                &(c_l_to_i.transpose() * r * c_l_to_i),
            )),
            initial_rpy_deg: matrix_to_rpy_deg(&(c_l_to_i.transpose() * r * stitch.c0_p_to_i)),
        }
    };

    // Minimize J / λ_max(W), O(1) for the search's tolerances.
    let scale = eig[8].max(f64::MIN_POSITIVE);
    let f = |r: &Matrix3<f64>| cost(&w, r, &u_f, &lambda) / scale;
    let starts = start_rotations();
    let minima = minimize_over_rotations_with_progress(&f, &starts, on_start);
    let best = minima
        .iter()
        .min_by(|a, b| a.value.total_cmp(&b.value))
        .expect("at least one start");
    let tol = 1e-7 * best.value.abs().max(1e-300);
    let starts_at_best = minima
        .iter()
        .filter(|m| m.value - best.value <= tol)
        .count();
    let worst_local_minimum = minima.iter().map(|m| m.value).fold(f64::MIN, f64::max) * scale;
    let identity = describe(&Matrix3::identity());
    let optimum = describe(&best.rotation);

    let reoriented = BaseballStitch {
        c0_p_to_i: best.rotation * stitch.c0_p_to_i,
        rate_rad_s: stitch.rate_rad_s,
    };
    let config = sc.filter_config();
    let run = |mut s: BaseballStitch| -> Result<CalibrationRecord, StudyError> {
        run_calibration(
            &system,
            &mut s,
            &config,
            prior_covariance(&system),
            &mut NoObserver,
        )
        .map_err(|source| StudyError::Filter {
            name: "baseball_stitch".into(),
            source,
        })
    };
    let (r0, r1) = rayon::join(|| run(stitch.clone()), || run(reoriented.clone()));
    let runs = [
        ("baseball_stitch", &stitch, r0?),
        ("baseball_stitch_reoriented", &reoriented, r1?),
    ]
    .into_iter()
    .map(|(name, s, rec)| StitchRun {
        name: name.into(),
        c0_p_to_i: rows(&s.c0_p_to_i),
        steps: rec.n_steps,
        fixes: rec.n_fixes,
        miss: misses(&system, &mission_run.covectors, &rec.p_final),
    })
    .collect();

    let theta = THETA_NAMES
        .iter()
        .enumerate()
        .map(|(j, name)| ThetaColumn {
            name: name.to_string(),
            prior_sigma: sigmas[j],
            k_column_norm: k.column(j).norm(),
        })
        .collect();

    Ok(OrientationDesign {
        mission: mission.to_string(),
        covector,
        covector_form: form,
        lambda_velocity_norm_s: lam_norm,
        lambda_i: to3(&lambda),
        specific_force: force,
        lambda_dot_u_f: c,
        rate_rad_s: stitch.rate_rad_s,
        period_s: t,
        theta,
        w: (0..9)
            .map(|i| {
                let mut r = [0.0; 9];
                for (j, v) in r.iter_mut().enumerate() {
                    *v = w[(i, j)];
                }
                r
            })
            .collect(),
        w_rank: eig.iter().filter(|e| **e > 1e-12 * eig[8]).count(),
        w_eigenvalues: eig,
        bound,
        bound_trace,
        identity,
        optimum,
        starts: starts.len(),
        starts_at_best,
        worst_local_minimum,
        uncalibrated: misses(&system, &mission_run.covectors, &prior_covariance(&system)),
        runs,
    })
}
