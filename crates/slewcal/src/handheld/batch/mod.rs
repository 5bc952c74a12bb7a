//! The batch fit of a hand-held record: imu_tk's two costs (Tedaldi, Pretto and Menegatti,
//! ICRA 2014, eq. 9–10 and 14–16; imu_tk's `MultiPosCalibration`), minimized by
//! Levenberg–Marquardt ([`levenberg_marquardt`], MINPACK's algorithm), with a Gauss–Newton
//! covariance. It is the independent check of the filter on the same record.
//!
//! **Model** (slewcal's, in its state names: the blocks `accel_scale_matrix` (lower triangle),
//! `accel_bias`, `gyro_scale_matrix` (full), `gyro_bias` of
//! [`crate::model::instrument::PSINS_TERMS`]): each triad reads `ũ = (I + δK) u + b`, so the
//! compensation is `u = (I + δK)⁻¹ (ũ − b)`, imu_tk's `T K (ũ − b)` with `T K = (I + δK)⁻¹`.
//! The accelerometer's δK is lower triangular (the platform frame is the accelerometer triad's:
//! x along its x axis, y in its x–y plane); imu_tk's T is upper triangular (z along the
//! accelerometer's z axis), a different choice of the same frame freedom
//! ([`super::imu_tk`] turns one into the other).
//!
//! **Accelerometer cost** (imu_tk's `MultiPosAccResidual`): over every sample k of every static
//! interval, `r_k = (|g| − |a_k|) / σ_f`, `a_k = (I + δK_a)⁻¹ (f̃_k − b_a)`, with |g| the site's
//! gravity magnitude (gravitation and centrifugal term, [`crate::model::earth::SiteGravity`])
//! and σ_f the spread of `|f̃|` in the initial rest. (The paper writes the cost with squared
//! norms, `|g|² − |a|²`; imu_tk's code and this one use the norms, which weighs every sample
//! alike. The Jacobian is analytic.) The threshold multiple whose fit leaves the least RMS of
//! `|a| − |g|` is kept ([`super::detect`]); each threshold's fit takes the first
//! `min_static_s` of samples of every static, as imu_tk's takes its first
//! `interval_n_samples`, so that every static weighs alike; the kept threshold's fit is then
//! redone on every sample of its statics.
//!
//! **Gyro cost** (imu_tk's `MultiPosGyroResidual`, with what imu_tk leaves out): `v_i` is the
//! unit specific force of static i, the mean of its calibrated accelerometer samples. The gyro
//! is integrated across each motion, from the last sample of static i to the first of static
//! i + 1, by imu_tk's quaternion RK4 on the compensated rate relative to the site,
//! `ω_nb = (I + δK_g)⁻¹ (ω̃ − b_g) − C_bⁿᵀ ω_ieⁿ`, giving the rotation `ΔC`; the residual is
//! `(ΔCᵀ v_i − v_{i+1}) / σ_i`. imu_tk ignores the Earth rate and takes the gyro bias from the
//! initial rest; here the bias is a parameter, every static adds the residual of its mean rate,
//! `(ω̄_i − (I + δK_g) C_iᵀ ω_ieⁿ − b_g) √n_i / σ_ω`, and the attitude `C_i = C_{b_i}ⁿ` that the
//! Earth rate needs is levelled from `v_i` (without Euler angles: a body axis may be vertical)
//! with the heading carried across the motions (the predicted attitude turned by the least
//! rotation that puts its down axis on `−v_{i+1}`) from a nuisance parameter, the initial
//! heading ψ₀ (Earth rate is 15 °/h, a MEMS bias is degrees per
//! second: what it changes is the bias of a good gyro). σ_i² = σ_{v,i}² + σ_{v,i+1}² + n h² σ_ω²,
//! the directions' noise and the angle random walk over the motion's n samples.
//!
//! **Covariance.** The two stages are solved one after the other, as imu_tk does. The
//! accelerometer's is `P_a = (J_aᵀ J_a)⁻¹` (residuals in units of their σ); the gyro's adds what
//! the accelerometer's uncertainty does to it through the directions: with `N_g = J_gᵀ J_g` and
//! `D = −N_g⁻¹ J_gᵀ ∂r_g/∂p_a`, `P_g = N_g⁻¹ + D P_a Dᵀ`, `P_ga = D P_a`. Both are scaled by
//! their stage's χ²/dof when it is above 1 (the noise read from the record is then too small
//! for the fit), never below.
//!
//! Files: `accel` the accelerometer cost and the Levenberg–Marquardt call, `gyro` the gyro
//! cost (the levelling, imu_tk's quaternion RK4, the statics' means), this one the fit, its
//! refusals and its covariance.

mod accel;
mod gyro;

pub(super) use accel::AccelProblem;
use accel::{accel_rms, first_samples, solve, static_samples};
pub(super) use gyro::{
    gyro_residuals, gyro_step, level as level_frame, relevel, StaticSet, ACCEL_STEP,
};
use gyro::{gyro_wrt_accel, GyroProblem};

use super::detect::{detect, rates_of, DetectError, DetectorOptions, Static, VarianceSeries};
use crate::sim::recorded::ImuRecord;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The accelerometer stage's states, in the order of its parameters.
pub const ACCEL_STATES: [&str; 9] = [
    "accel_scale_matrix_xx",
    "accel_scale_matrix_yx",
    "accel_scale_matrix_zx",
    "accel_scale_matrix_yy",
    "accel_scale_matrix_zy",
    "accel_scale_matrix_zz",
    "accel_bias_x",
    "accel_bias_y",
    "accel_bias_z",
];

/// The gyro stage's states (the scale matrix column-major), then the nuisance heading.
pub const GYRO_STATES: [&str; 13] = [
    "gyro_scale_matrix_xx",
    "gyro_scale_matrix_yx",
    "gyro_scale_matrix_zx",
    "gyro_scale_matrix_xy",
    "gyro_scale_matrix_yy",
    "gyro_scale_matrix_zy",
    "gyro_scale_matrix_xz",
    "gyro_scale_matrix_yz",
    "gyro_scale_matrix_zz",
    "gyro_bias_x",
    "gyro_bias_y",
    "gyro_bias_z",
    INITIAL_HEADING,
];

/// The nuisance parameter of the gyro stage: the heading of the first static (rad).
pub const INITIAL_HEADING: &str = "initial_heading";

/// The fewest statics a fit takes (9 accelerometer parameters, one magnitude per static).
pub const MIN_STATICS: usize = 9;

/// The least spread of the statics' gravity directions: the smallest eigenvalue of
/// `mean(v vᵀ)`. Below it the directions lie in a plane (the IMU was turned about one axis).
pub const MIN_DIRECTION_SPREAD: f64 = 0.01;

/// A calibration of the hand-held model: both triads' scale matrices and biases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandheldCalibration {
    /// δK_a (lower triangular).
    pub k_a: Matrix3<f64>,
    /// b_a (m/s²).
    pub b_a: Vector3<f64>,
    /// δK_g.
    pub k_g: Matrix3<f64>,
    /// b_g (rad/s).
    pub b_g: Vector3<f64>,
}

impl Default for HandheldCalibration {
    fn default() -> Self {
        Self {
            k_a: Matrix3::zeros(),
            b_a: Vector3::zeros(),
            k_g: Matrix3::zeros(),
            b_g: Vector3::zeros(),
        }
    }
}

pub(super) const LOWER: [(usize, usize); 6] = [(0, 0), (1, 0), (2, 0), (1, 1), (2, 1), (2, 2)];

impl HandheldCalibration {
    /// From the accelerometer stage's 9 and the gyro stage's first 12 parameters.
    pub fn from_params(p_a: &[f64], p_g: &[f64]) -> Self {
        let mut k_a = Matrix3::zeros();
        for (k, &(i, j)) in LOWER.iter().enumerate() {
            k_a[(i, j)] = p_a[k];
        }
        Self {
            k_a,
            b_a: Vector3::new(p_a[6], p_a[7], p_a[8]),
            k_g: Matrix3::from_column_slice(&p_g[..9]),
            b_g: Vector3::new(p_g[9], p_g[10], p_g[11]),
        }
    }

    /// The accelerometer compensation `(I + δK_a)⁻¹`.
    pub fn m_a(&self) -> Matrix3<f64> {
        inverse(&(Matrix3::identity() + self.k_a))
    }

    /// The gyro compensation `(I + δK_g)⁻¹`.
    pub fn m_g(&self) -> Matrix3<f64> {
        inverse(&(Matrix3::identity() + self.k_g))
    }
}

fn inverse(m: &Matrix3<f64>) -> Matrix3<f64> {
    m.try_inverse()
        .unwrap_or_else(|| Matrix3::from_element(f64::NAN))
}

/// What the fit needs of the site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// |g| at the site: the specific force at rest (m/s²).
    pub gravity_m_s2: f64,
    /// The Earth rate in the site's NED frame, `Ω (cos L, 0, −sin L)` (rad/s).
    pub omega_ie_n: Vector3<f64>,
}

/// One threshold multiple the detector tried.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ThresholdTrial {
    pub multiple: u32,
    /// The threshold on the window variance norm ((m/s²)²).
    pub threshold: f64,
    /// Statics of at least `min_static_s`.
    pub statics: usize,
    /// The RMS of `|a| − |g|` over the statics' samples after the accelerometer fit (m/s²);
    /// `None` with fewer than [`MIN_STATICS`] statics.
    pub accel_rms_m_s2: Option<f64>,
}

/// Why a record cannot be fitted (the CLI's exit 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    #[error(transparent)]
    Detect(#[from] DetectError),
    #[error(
        "no initial rest: the first {rest_s} s of the record are not static ({first}, at \
         threshold multiple {multiple}); allowed: a record that starts with \
         handheld.initial_rest_s = {rest_s} s at rest"
    )]
    NoInitialRest {
        rest_s: f64,
        multiple: u32,
        first: String,
    },
    #[error(
        "{found} static intervals found (at the best of threshold multiples {min}..={max}: \
         {tried}); allowed: at least {MIN_STATICS} statics of handheld.min_static_s"
    )]
    TooFewStatics {
        found: usize,
        min: u32,
        max: u32,
        tried: String,
    },
    #[error(
        "all {statics} statics are about one axis: their gravity directions lie in a plane \
         (smallest eigenvalue of mean(v vᵀ) = {spread:.2e}, normal ≈ [{:.2}, {:.2}, {:.2}]); \
         allowed: ≥ {MIN_DIRECTION_SPREAD} — add orientations with gravity out of that plane",
        normal[0], normal[1], normal[2]
    )]
    OneAxis {
        statics: usize,
        spread: f64,
        normal: [f64; 3],
    },
}

/// A stage's end.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct StageReport {
    /// Whether Levenberg–Marquardt converged (its ftol/xtol/gtol tests).
    pub converged: bool,
    /// MINPACK's reason for stopping.
    pub termination: String,
    pub evaluations: usize,
    /// χ² per degree of freedom of the residuals in units of their σ (≈ 1 when the record's
    /// own noise explains them).
    pub chi2_per_dof: f64,
    pub residuals: usize,
}

/// The batch fit of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchFit {
    pub calibration: HandheldCalibration,
    /// [`ACCEL_STATES`] then [`GYRO_STATES`] (22).
    pub names: Vec<&'static str>,
    pub value: DVector<f64>,
    /// Their covariance (module doc).
    pub covariance: DMatrix<f64>,
    /// The statics of the kept threshold.
    pub statics: Vec<Static>,
    pub threshold_multiple: u32,
    pub trials: Vec<ThresholdTrial>,
    /// imu_tk's two residuals: RMS of `|a| − |g|` over the static samples (m/s²), and RMS of
    /// the angle between the predicted and the measured gravity direction after each motion
    /// (rad).
    pub accel_rms_m_s2: f64,
    pub gyro_rms_rad: f64,
    pub accel: StageReport,
    pub gyro: StageReport,
    /// The noise read from the initial rest: per-axis 1σ of a gyro sample (rad/s), 1σ of
    /// `|f̃|` of a sample (m/s²), and the sample interval (s).
    pub sigma_gyro_rad_s: [f64; 3],
    pub sigma_accel_m_s2: f64,
    pub dt_s: f64,
    /// Each static's up direction in the calibrated body frame.
    pub static_up: Vec<(Static, Vector3<f64>)>,
    /// The stages' information, whose two-stage covariance is `covariance`.
    pub information: StageInformation,
}

impl BatchFit {
    pub fn converged(&self) -> bool {
        self.accel.converged && self.gyro.converged
    }

    /// The unit specific force of a static in the calibrated body frame (its up direction),
    /// or `None` for a static outside the fit's record.
    pub fn up_in_body(&self, s: &Static) -> Option<Vector3<f64>> {
        self.static_up.iter().find(|(t, _)| t == s).map(|(_, v)| *v)
    }

    /// The 1σ of every parameter.
    pub fn sigma(&self) -> DVector<f64> {
        self.covariance.diagonal().map(|v| v.max(0.0).sqrt())
    }
}

/// The record's readings as rates, with the noise read from its initial rest: the samples of
/// the first static interval (which ends before the first motion begins, where the first
/// `initial_rest_s` of the record may already hold its start).
pub(super) struct Data {
    pub(super) times_s: Vec<f64>,
    pub(super) w: Vec<Vector3<f64>>,
    pub(super) f: Vec<Vector3<f64>>,
    pub(super) dt: f64,
    /// Per-axis 1σ of a gyro sample (rad/s).
    pub(super) sigma_w: Vector3<f64>,
    /// 1σ of `|f̃|` of a sample (m/s²).
    pub(super) sigma_f: f64,
}

impl Data {
    fn new(imu: &ImuRecord, rest: &Static) -> Self {
        let (w, f) = rates_of(imu);
        let n = imu.times_s.len();
        let dt = (imu.times_s[n - 1] - imu.times_s[0]) / (n - 1) as f64;
        let rest = rest.start_index..rest.end_index + 1;
        let r = rest.len();
        let mean_w: Vector3<f64> = w[rest.clone()].iter().sum::<Vector3<f64>>() / r as f64;
        let sigma_w = (w[rest.clone()]
            .iter()
            .map(|x| (x - mean_w).component_mul(&(x - mean_w)))
            .sum::<Vector3<f64>>()
            / (r as f64 - 1.0))
            .map(f64::sqrt);
        let norms: Vec<f64> = f[rest].iter().map(|x| x.norm()).collect();
        let mean_f = norms.iter().sum::<f64>() / r as f64;
        let sigma_f =
            (norms.iter().map(|x| (x - mean_f).powi(2)).sum::<f64>() / (r as f64 - 1.0)).sqrt();
        Self {
            times_s: imu.times_s.clone(),
            w,
            f,
            dt,
            // A noise-free record still needs weights: floor them far below any sensor's.
            sigma_w: sigma_w.map(|s| s.max(1e-9)),
            sigma_f: sigma_f.max(1e-9),
        }
    }
}

fn inverse_normal(j: &DMatrix<f64>) -> DMatrix<f64> {
    let n = j.transpose() * j;
    let dim = n.nrows();
    n.clone()
        .cholesky()
        .map(|c| c.inverse())
        .unwrap_or_else(|| {
            n.pseudo_inverse(1e-300)
                .unwrap_or_else(|_| DMatrix::from_element(dim, dim, f64::NAN))
        })
}

/// The statics trimmed to where the gyros have settled: a hand that puts the IMU down lets it
/// turn on slowly (tenths of a degree per second) for a while, which the accelerometer's
/// variance cannot see but the motion's integration must include. From each end of a static
/// the samples whose centred `2h + 1`-sample gyro mean (within the static) is farther than
/// `max(4 σ_ω/√(2h+1), 3 Ω_E)` from the initial rest's mean are moved to the motions (the
/// Earth rate's projection changes with the orientation by at most 2 Ω_E). Statics left
/// shorter than `min_samples` are dropped.
fn settled(data: &Data, statics: &[Static], h: usize, min_samples: usize) -> Vec<Static> {
    let rest = &statics[0];
    let n_rest = rest.samples() as f64;
    let w0: Vector3<f64> = data.w[rest.start_index..=rest.end_index]
        .iter()
        .sum::<Vector3<f64>>()
        / n_rest;
    let mut sums = Vec::with_capacity(data.w.len() + 1);
    let mut acc = Vector3::zeros();
    sums.push(acc);
    for w in &data.w {
        acc += w - w0;
        sums.push(acc);
    }
    let sigma_w = data.sigma_w.max();
    let limit =
        (4.0 * sigma_w / ((2 * h + 1) as f64).sqrt()).max(3.0 * crate::model::earth::OMEGA_E_RAD_S);
    let off = |k: usize, s: &Static| {
        let (a, b) = (
            k.saturating_sub(h).max(s.start_index),
            (k + h).min(s.end_index),
        );
        ((sums[b + 1] - sums[a]) / (b + 1 - a) as f64).norm() > limit
    };
    statics
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let (mut a, mut b) = (s.start_index, s.end_index);
            // The initial rest keeps its start (it has no motion before it).
            while i > 0 && a < b && off(a, s) {
                a += 1;
            }
            while b > a && off(b, s) {
                b -= 1;
            }
            (b + 1 - a >= min_samples).then(|| Static {
                start_index: a,
                end_index: b,
                start_s: data.times_s[a],
                end_s: data.times_s[b],
            })
        })
        .collect()
}

/// The smallest eigenvalue of `mean(v vᵀ)` and its eigenvector.
fn direction_spread(v: &[Vector3<f64>]) -> (f64, Vector3<f64>) {
    let s = v.iter().map(|v| v * v.transpose()).sum::<Matrix3<f64>>() / v.len() as f64;
    let e = s.symmetric_eigen();
    let k = e.eigenvalues.imin();
    (e.eigenvalues[k], e.eigenvectors.column(k).into_owned())
}

/// The threshold multiple kept so far: its accelerometer RMS, multiple, statics, parameters
/// and stage report.
type BestThreshold = (f64, u32, Vec<Static>, DVector<f64>, StageReport);

/// The information of the two stages (residuals in units of their σ, each stage's divided by
/// its χ²/dof scale): the accelerometer stage's `A = J_aᵀ J_a` (9 × 9), the gyro stage's
/// `G = J_gᵀ J_g` (13 × 13) and `H = J_gᵀ ∂r_g/∂p_a` (13 × 9). Their two-stage covariance is
/// the fit's (module doc): `P_a = A⁻¹`, `D = −G⁻¹ H`, `P_g = G⁻¹ + D P_a Dᵀ`, `P_ga = D P_a`.
#[derive(Debug, Clone, PartialEq)]
pub struct StageInformation {
    pub accel: DMatrix<f64>,
    pub gyro: DMatrix<f64>,
    pub gyro_accel: DMatrix<f64>,
}

impl StageInformation {
    /// The two-stage covariance (22 × 22), or `None` where a stage's information is singular.
    pub fn covariance(&self) -> Option<DMatrix<f64>> {
        let p_aa = self.accel.clone().cholesky()?.inverse();
        let g_inv = self.gyro.clone().cholesky()?.inverse();
        let d = -(&g_inv * &self.gyro_accel);
        let p_gg = &g_inv + &d * &p_aa * d.transpose();
        let p_ga = &d * &p_aa;
        let mut c = DMatrix::zeros(22, 22);
        c.view_mut((0, 0), (9, 9)).copy_from(&p_aa);
        c.view_mut((9, 9), (13, 13)).copy_from(&p_gg);
        c.view_mut((9, 0), (13, 9)).copy_from(&p_ga);
        c.view_mut((0, 9), (9, 13)).copy_from(&p_ga.transpose());
        Some(c)
    }

    /// With another's added (the information of more residuals).
    pub fn plus(&self, other: &StageInformation) -> StageInformation {
        StageInformation {
            accel: &self.accel + &other.accel,
            gyro: &self.gyro + &other.gyro,
            gyro_accel: &self.gyro_accel + &other.gyro_accel,
        }
    }
}

/// Fit a hand-held record (module doc): detect the statics at every threshold multiple, fit
/// the accelerometers at each and keep the best, then fit the gyros.
pub fn fit(imu: &ImuRecord, site: &Site, opts: &DetectorOptions) -> Result<BatchFit, BatchError> {
    let Detected {
        statics,
        rest,
        threshold_multiple,
        trials,
        accel_trial: p_a,
    } = detect_statics(imu, site, opts)?;
    let data = Data::new(imu, &rest);

    // The accelerometer stage on every sample of the kept statics, from the trial's fit, and
    // its covariance.
    let set = StaticSet::new(&data, &statics);
    let samples = static_samples(&data.f, &statics);
    let (a_problem, mut accel) = solve(AccelProblem {
        samples: &samples,
        g: site.gravity_m_s2,
        weight: 1.0 / data.sigma_f,
        p: p_a,
    });
    let p_a = a_problem.p.clone();
    let accel_rms_m_s2 = accel_rms(&a_problem.calibration(), &samples, site.gravity_m_s2);
    let j_a = a_problem.jacobian().expect("analytic");
    let r_a = a_problem.residuals().expect("analytic");
    let dof_a = (samples.len() as f64 - 9.0).max(1.0);
    accel.chi2_per_dof = r_a.norm_squared() / dof_a;
    accel.residuals = samples.len();
    let p_aa = inverse_normal(&j_a) * accel.chi2_per_dof.max(1.0);

    // The gyro stage.
    let g_problem = GyroProblem {
        data: &data,
        set: &set,
        site,
        p_a: p_a.as_slice(),
        q: DVector::zeros(13),
    };
    let (mut g_problem, mut gyro) = solve(g_problem);
    // The heading wrapped to (−π, π] (the costs are periodic in it).
    let psi = g_problem.q[12];
    g_problem.q[12] = psi.sin().atan2(psi.cos());
    let q = g_problem.q.clone();
    let mut angles = Vec::new();
    let r_g = gyro_residuals(
        &data,
        &set,
        site,
        p_a.as_slice(),
        q.as_slice(),
        Some(&mut angles),
    );
    // Each direction residual carries two degrees of freedom (it is nearly tangent).
    let m_g = 3 * statics.len() + 2 * (statics.len() - 1);
    let dof_g = (m_g as f64 - 13.0).max(1.0);
    gyro.chi2_per_dof = r_g.norm_squared() / dof_g;
    gyro.residuals = m_g;
    let j_g = g_problem.jacobian().expect("differences");
    let j_ga = gyro_wrt_accel(&data, &set, site, p_a.as_slice(), q.as_slice());
    // The information of both stages, each divided by its χ²/dof scale (module doc).
    let scale_a = accel.chi2_per_dof.max(1.0);
    let scale_g = gyro.chi2_per_dof.max(1.0);
    let information = StageInformation {
        accel: j_a.transpose() * &j_a / scale_a,
        gyro: j_g.transpose() * &j_g / scale_g,
        gyro_accel: j_g.transpose() * &j_ga / scale_g,
    };
    // A singular stage (a direction the record does not observe): its pseudo-inverse.
    let covariance = information.covariance().unwrap_or_else(|| {
        let mut c = DMatrix::zeros(22, 22);
        let n_g_inv = inverse_normal(&j_g) * scale_g;
        let d = -(&n_g_inv / scale_g * j_g.transpose() * &j_ga);
        c.view_mut((0, 0), (9, 9)).copy_from(&p_aa);
        c.view_mut((9, 9), (13, 13))
            .copy_from(&(&n_g_inv + &d * &p_aa * d.transpose()));
        let p_ga = &d * &p_aa;
        c.view_mut((9, 0), (13, 9)).copy_from(&p_ga);
        c.view_mut((0, 9), (9, 13)).copy_from(&p_ga.transpose());
        c
    });

    let final_cal = HandheldCalibration::from_params(p_a.as_slice(), q.as_slice());
    let static_up = statics.iter().copied().zip(set.up(&final_cal)).collect();
    let gyro_rms_rad =
        (angles.iter().map(|a| a * a).sum::<f64>() / angles.len().max(1) as f64).sqrt();
    let mut value = DVector::zeros(22);
    value.rows_mut(0, 9).copy_from(&p_a);
    value.rows_mut(9, 13).copy_from(&q);
    Ok(BatchFit {
        calibration: HandheldCalibration::from_params(p_a.as_slice(), q.as_slice()),
        names: ACCEL_STATES
            .iter()
            .chain(GYRO_STATES.iter())
            .copied()
            .collect(),
        value,
        covariance,
        statics,
        threshold_multiple,
        trials,
        accel_rms_m_s2,
        gyro_rms_rad,
        accel,
        gyro,
        sigma_gyro_rad_s: [data.sigma_w.x, data.sigma_w.y, data.sigma_w.z],
        sigma_accel_m_s2: data.sigma_f,
        dt_s: data.dt,
        static_up,
        information,
    })
}

/// The statics of a hand-held record as both methods take them (the batch fit and the filter,
/// [`super::filter`]): imu_tk's detector at every threshold multiple, the one whose
/// accelerometer fit leaves the least RMS kept; the first static the initial rest; every static
/// trimmed to where the gyros have settled; refused with the reason when there are too few,
/// no initial rest or all about one axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Detected {
    /// The kept statics, trimmed; the first is the initial rest.
    pub statics: Vec<Static>,
    /// The initial rest as detected (before the trimming): the noise and the gyro's mean at
    /// rest are read from it.
    pub rest: Static,
    pub threshold_multiple: u32,
    /// Every threshold tried.
    pub trials: Vec<ThresholdTrial>,
    /// The kept threshold's accelerometer fit on the first `min_static_s` of every static
    /// ([`ACCEL_STATES`]; where the batch fit starts).
    pub accel_trial: DVector<f64>,
}

/// Detect the statics of `imu` ([`Detected`]).
pub fn detect_statics(
    imu: &ImuRecord,
    site: &Site,
    opts: &DetectorOptions,
) -> Result<Detected, BatchError> {
    let n = imu.times_s.len();
    let dt = if n > 1 {
        (imu.times_s[n - 1] - imu.times_s[0]) / (n - 1) as f64
    } else {
        1.0
    };
    let (_, f_rates) = rates_of(imu);
    let series = VarianceSeries::new(&imu.times_s, &f_rates, opts)?;
    let min_samples = ((opts.min_static_s / dt).round() as usize).max(2);

    // The initial rest sets the thresholds: it must be as quiet as the record's quietest
    // windows (its variance no more than the strictest multiple of their tenth percentile)
    // and static by the strictest threshold throughout.
    let mut sorted = series.norm.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[sorted.len() / 10];
    if series.initial > opts.multiple_min as f64 * floor {
        return Err(BatchError::NoInitialRest {
            rest_s: opts.initial_rest_s,
            multiple: opts.multiple_min,
            first: format!(
                "their variance is {:.1} times that of the record's quietest windows",
                series.initial / floor
            ),
        });
    }
    let rest_end = series
        .initial_samples
        .saturating_sub(2 * series.half_window + 1);
    if let Some((k, &peak)) = series.norm[..rest_end.max(1).min(series.norm.len())]
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
    {
        if peak >= opts.multiple_min as f64 * series.initial {
            let t = imu.times_s[k + series.half_window] - imu.times_s[0];
            return Err(BatchError::NoInitialRest {
                rest_s: opts.initial_rest_s,
                multiple: opts.multiple_min,
                first: format!(
                    "the rest moves at {t:.2} s, its window variance {:.1} times the rest's",
                    peak / series.initial
                ),
            });
        }
    }
    let mut trials = Vec::new();
    let mut best: Option<BestThreshold> = None;
    for multiple in opts.multiple_min..=opts.multiple_max {
        let threshold = multiple as f64 * series.initial;
        let statics = detect(&imu.times_s, &series, threshold, min_samples);
        let mut trial = ThresholdTrial {
            multiple,
            threshold,
            statics: statics.len(),
            accel_rms_m_s2: None,
        };
        if statics.len() >= MIN_STATICS {
            let samples = first_samples(&f_rates, &statics, min_samples);
            // The weight does not move the minimum; the covariance below weighs by the noise.
            let problem = AccelProblem {
                samples: &samples,
                g: site.gravity_m_s2,
                weight: 1.0,
                p: DVector::zeros(9),
            };
            let (problem, stage) = solve(problem);
            let rms = accel_rms(&problem.calibration(), &samples, site.gravity_m_s2);
            trial.accel_rms_m_s2 = Some(rms);
            if best.as_ref().is_none_or(|b| rms < b.0) {
                best = Some((rms, multiple, statics, problem.p.clone(), stage));
            }
        }
        trials.push(trial);
    }
    let Some((_, threshold_multiple, statics, accel_trial, _)) = best else {
        let tried = trials
            .iter()
            .map(|t| format!("{}× → {}", t.multiple, t.statics))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(BatchError::TooFewStatics {
            found: trials.iter().map(|t| t.statics).max().unwrap_or(0),
            min: opts.multiple_min,
            max: opts.multiple_max,
            tried,
        });
    };
    // The first static must be the initial rest.
    let first = statics[0];
    let t0 = imu.times_s[0];
    if first.start_index > series.half_window + 1 || first.end_s - t0 < 0.9 * opts.initial_rest_s {
        return Err(BatchError::NoInitialRest {
            rest_s: opts.initial_rest_s,
            multiple: threshold_multiple,
            first: format!(
                "the first static interval is {:.2} s to {:.2} s",
                first.start_s - t0,
                first.end_s - t0
            ),
        });
    }
    let data = Data::new(imu, &first);
    let statics = settled(&data, &statics, series.half_window, min_samples);
    if statics.len() < MIN_STATICS {
        return Err(BatchError::TooFewStatics {
            found: statics.len(),
            min: threshold_multiple,
            max: threshold_multiple,
            tried: "after trimming the statics to where the gyros have settled".into(),
        });
    }
    // The directions as read (the fit of a record turned about one axis leaves that axis's
    // scale free, so its calibrated directions mean nothing).
    let raw = HandheldCalibration::default();
    let (spread, normal) = direction_spread(&StaticSet::new(&data, &statics).up(&raw));
    if spread < MIN_DIRECTION_SPREAD {
        return Err(BatchError::OneAxis {
            statics: statics.len(),
            spread,
            normal: [normal.x, normal.y, normal.z],
        });
    }
    Ok(Detected {
        statics,
        rest: first,
        threshold_multiple,
        trials,
        accel_trial,
    })
}

/// imu_tk's two residuals of any calibration `c` on a record's statics (the batch fit's, or
/// the filter's): the RMS of `|a| − |g|` (m/s²) and of the direction angle after each motion
/// (rad), the motions integrated from the initial heading `psi0_rad`; `statics[0]` is the
/// initial rest.
pub fn residuals_of(
    imu: &ImuRecord,
    statics: &[Static],
    site: &Site,
    c: &HandheldCalibration,
    psi0_rad: f64,
) -> (f64, f64) {
    let data = Data::new(imu, &statics[0]);
    let samples = static_samples(&data.f, statics);
    let accel = accel_rms(c, &samples, site.gravity_m_s2);
    let mut p_a = [0.0; 9];
    for (k, &(i, j)) in LOWER.iter().enumerate() {
        p_a[k] = c.k_a[(i, j)];
    }
    p_a[6..].copy_from_slice(c.b_a.as_slice());
    let mut q = [0.0; 13];
    q[..9].copy_from_slice(c.k_g.as_slice());
    q[9..12].copy_from_slice(c.b_g.as_slice());
    q[12] = psi0_rad;
    let mut angles = Vec::new();
    gyro_residuals(
        &data,
        &StaticSet::new(&data, statics),
        site,
        &p_a,
        &q,
        Some(&mut angles),
    );
    let gyro = (angles.iter().map(|a| a * a).sum::<f64>() / angles.len().max(1) as f64).sqrt();
    (accel, gyro)
}

#[cfg(test)]
mod spread_tests {
    use super::*;

    #[test]
    fn directions_in_a_plane_have_its_normal() {
        let v: Vec<Vector3<f64>> = (0..12)
            .map(|k| {
                let a = (70.0 * k as f64).to_radians();
                Vector3::new(0.0, -a.sin(), -a.cos())
            })
            .collect();
        let (spread, normal) = direction_spread(&v);
        assert!(
            spread < 1e-12 && normal.x.abs() > 0.999,
            "{spread} {normal}"
        );
    }
}
