//! The filter on a hand-held record (issue 25 §1): the estimator of recorded data
//! ([`crate::sim::estimate`], the closed-loop error-state Kalman filter and its iterated
//! passes) with nothing known of the motion in advance. The record defines it: the navigation
//! runs on the gyros alone and takes zero-velocity updates in the statics (the detector's,
//! [`super::batch::detect_statics`], or given).
//!
//! **Start.** A gravity-only alignment of the initial rest: the mean specific force read there,
//! `f̄` (through the nominal compensation θ̂ = 0), gives the down axis in P, `d = −f̄/|f̄|`; the
//! start attitude `C_P^S` is the levelled frame of [`super::batch`]'s gyro cost (north the
//! body axis least aligned with `d`, projected on the horizontal; no Euler angles) turned by a
//! heading ψ about down. The heading is a nuisance that the filter carries with the wide
//! prior of the scenario (`attitude_prior_frame = "site"`, e.g. 1 rad about down); the
//! position is the site, free between statics (the hand moves the IMU by centimetres: only
//! ZUPTs, no fixes). The start profile is [`Stabilized`], `C_P^I = C_E^I(t₀) C_S^E C_P^S`,
//! with no breaks (the motion is smooth at the sample rate, and unknown).
//!
//! **The start's prior** ([`Alignment::start_prior`]). A start levelled on gravity is tilted
//! by exactly the accelerometer errors that the levelling read through: its level error is
//! `φ₀ = A ε + w`, with `A` the turn of the levelled start per unit of instrument error
//! (central differences of the levelling) and `w` the noise of the rest's mean (its samples'
//! spread over `√n |f̄|`, at least 1e-5 rad). So P₀'s level block is `A P₀,θθ Aᵀ + σ_w²` and
//! its level–instrument block `A P₀,θθ`, not the scenario's independent level prior (which
//! would let the filter trade tilt against accelerometer error in the rest). Every pass
//! starts levelled on the rest's gravity compensated with the θ̂ it is linearized about.
//!
//! **Rests in F.** The ZUPTs' statics are passed to the estimator as
//! [`RestReading`]s: there F's instrument columns read the static's mean input, not each
//! covariance step's (module doc of [`crate::sim::estimate`]). With the prior of raw counts
//! (5 % scale factors) the readings' white noise times a scale error otherwise reads as
//! information: 50 records filtered about their truth, NEES 3373 over 1050 without, 976.8
//! with (`xval_handheld_filter_model_about_the_truth_under_a_wide_prior_is_consistent`).
//!
//! **Heading.** With a MEMS bias of degrees per second the heading is seen only through the
//! Earth rate, 15 °/h, and a start heading a radian off leaves a term of
//! `(1 − cos δψ) |ω_ie,h|` the linear filter cannot explain (a few 1e-5 rad/s, several σ of the
//! gyro biases). Worse, the filter linearized about its own navigation finds heading
//! information where there is none: on the record with the Earth rate switched off in
//! the filter's model, its heading 1σ at the end fell from the prior's 1 rad to 0.012 rad
//! (measured before the consider state below, and before the covariance steps read their mean
//! inputs, which removed one source of it),
//! where the covariance analysis of the true motion keeps 0.52 rad (the EKF's spurious
//! information in an unobservable direction, as Huang, Mourikis and Roumeliotis analyse for
//! SLAM, IJRR 2010). Its source is F's `[f̂_e×]` (thesis eq. 2.7) at the navigated specific
//! force, whose horizontal part holds the navigation's own errors and noise. Left to update its heading,
//! the filter moves it on that information: on one record (seed 118) filtered about its truth
//! from its true start, 0.73 rad by the end with a 1σ of 6 mrad, and the Earth rate projected
//! through the wrong heading then pulls the gyro biases by several σ (50 records: NEES 1461
//! over 1050). So in every pass the heading is a **Schmidt consider state**
//! ([`crate::sim::estimate::EstimateOptions::consider_heading`]): P carries it and its
//! correlations, the updates never correct it (the gain's attitude rows projected off the
//! site's down, the Joseph form keeping P that update's covariance), and the gyro terms' 1σ
//! keep the heading's uncertainty (the same records: 982.5; 937.4 with the start's prior and
//! the rests below). The heading is not left to the
//! filter: after each pass a
//! **multi-position gyrocompass** on that pass's calibrated gyros finds it. Every static
//! i reads the mean compensated rate `ω̄_i = δb + C_iᵀ Ω_E`, and the record navigated with the
//! pass's θ̂ and no updates from the pass's start gives `Ĉ_i` with the start's heading error ψ
//! in it, `C_i = E_i R(ψ) E_iᵀ Ĉ_i` (`E_i = C_I^E(t_i) C_I^E(t₀)ᵀ`, R(ψ) about the site's
//! down), so `ω̄_i = δb + Ĉ_iᵀ E_i R(ψ)ᵀ Ω_E`: for each ψ the residual bias δb is the weighted
//! mean, and ψ minimizes the weighted squares (a scan of the circle by 1°, then golden
//! section; σ_ψ from the curvature with the rest's gyro noise). The statics turn the body, so
//! the body-fixed δb and the Earth-fixed Ω_E separate: it is the batch fit's Earth-rate
//! information, read with the filter's own calibration and attitudes.
//!
//! **What was tried before the consider state** (kept for the next reader): the covariance
//! step does not matter once its inputs are the step's mean (one step per sample interval
//! gives the same NEES; [`crate::sim::estimate`]'s window); neither do the start's heading,
//! the turns' sharpness (0.1 s smoothing) nor rates against increments. Taking the heading out
//! of `[f̂_e×]` — at rest only, in every step, or by replacing its sum over each ZUPT-to-ZUPT
//! interval with the true `f_rest (b − a) + Δv` — kept the heading's 1σ honest but made the
//! estimates diverge (NEES 1.8e4 to 1e9): it changes Φ, which the navigation does not follow;
//! the consider state changes only the gain.
//!
//! **Passes.** From raw counts (nominal scales and offsets, errors of percent and hundredths of
//! a rad/s) one linearization is not enough. The first pass is the closed-loop filter from
//! θ̂ = 0; every later pass is the iterated filter about the previous θ̂
//! ([`estimate_pass_from`]), from the start turned by the last gyrocompass and re-levelled
//! with that θ̂. In an iterated pass the heading's mean is carried, not applied to the
//! navigation ([`crate::sim::estimate`], "Passes"): with a vertical gyro bias prior of
//! 0.05 rad/s the estimate wanders along that bias in the initial rest, where it is weakly
//! observed, and a navigation turned by it ends with a heading far from linear (the same 50
//! records about their truth: NEES 1617 over 1050 when applied). The passes stop when a pass
//! moved no state by more than `tolerance_sigma` of its 1σ and the gyrocompass moved the start
//! by less than `tolerance_sigma` of its σ_ψ, after `min_passes`, or at `max_passes` (then not
//! converged). The prior stays N(0, P₀) about each new start. From raw counts with the prior
//! widened to hold them (scales up to 3 % and offsets up to 40 counts off per axis, a prior of
//! 0.05 rad/s, 0.05 m/s² and 5 %) 50 records converge in 4–6 passes, NEES 997.3 over 1050,
//! every state within 3.6σ (`xval_handheld_filter_in_raw_counts_is_consistent_over_50_records`).

use super::detect::rates_of;
use crate::filter::System;
use crate::maneuver::Stabilized;
use crate::model::instrument::SensorInput;
use crate::model::state::{nav, NAV_DIM};
use crate::progress::ControlFlow;
use crate::sim::estimate::{compensate, Compensation};
use crate::sim::estimate::{
    estimate_pass_from, navigate_recorded, Estimate, EstimateError, EstimateOptions, PassStart,
    RestReading,
};
use crate::sim::recorded::RecordedData;
use crate::sim::static_intervals::StaticInterval;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// How the hand-held filter passes over its record (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterOptions {
    /// At least this many passes (≥ 1).
    pub min_passes: usize,
    /// At most this many passes (≥ `min_passes`).
    pub max_passes: usize,
    /// The passes have converged when the last moved no state by more than this fraction of
    /// its 1σ.
    pub tolerance_sigma: f64,
    /// The start's heading about down from the levelled frame (rad): the nuisance's first
    /// guess.
    pub initial_heading_rad: f64,
    /// The pass prior and the covariance's step (`passes` is not read).
    pub estimate: EstimateOptions,
}

impl Default for FilterOptions {
    fn default() -> Self {
        Self {
            min_passes: 2,
            max_passes: 8,
            tolerance_sigma: 0.01,
            initial_heading_rad: 0.0,
            estimate: EstimateOptions::passes(1),
        }
    }
}

/// The indices of the samples at times `times_s` (increasing) inside `interval`.
fn samples_in(times_s: &[f64], interval: &StaticInterval) -> std::ops::Range<usize> {
    let a = times_s.partition_point(|t| *t < interval.start_s - 1e-9);
    let b = times_s.partition_point(|t| *t <= interval.end_s + 1e-9);
    a..b.max(a)
}

/// The statics of `data` with the mean raw reading over each one's samples (statics of fewer
/// than two samples left out): where F's instrument columns read the static's mean input
/// ([`RestReading`]).
pub fn rest_readings(data: &RecordedData, statics: &[StaticInterval]) -> Vec<RestReading> {
    let (w, f) = rates_of(&data.imu);
    statics
        .iter()
        .filter_map(|s| {
            let range = samples_in(&data.imu.times_s, s);
            let n = range.len();
            (n >= 2).then(|| RestReading {
                start_s: s.start_s,
                end_s: s.end_s,
                raw_mean: SensorInput {
                    omega_ip_p: mean_in(&w, range.clone()),
                    f_p: mean_in(&f, range),
                    omega_dot_ip_p: Vector3::zeros(),
                },
            })
        })
        .collect()
}

/// The mean of `v` over the indices `range` (non-empty).
fn mean_in(v: &[Vector3<f64>], range: std::ops::Range<usize>) -> Vector3<f64> {
    let n = range.len() as f64;
    v[range].iter().sum::<Vector3<f64>>() / n
}

/// The gravity-only alignment of the initial rest (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The mean specific force read in the initial rest, through the nominal compensation
    /// (P, m/s²).
    pub f_mean_p: Vector3<f64>,
    /// The mean rate read there (P, rad/s): compensated with `f_mean_p` by each pass's θ̂.
    pub omega_mean_p: Vector3<f64>,
    /// The 1σ of the level that the noise of the rest's mean leaves (rad): the spread of
    /// its specific-force samples over `√n |f̄|`, at least [`Alignment::LEVEL_FLOOR_RAD`].
    pub level_sigma_rad: f64,
    /// The body axis whose horizontal projection is the levelled frame's north.
    pub north_axis: usize,
}

impl Alignment {
    /// The alignment of the samples of `data` inside `rest` (the initial rest; at least one
    /// sample).
    pub fn of(data: &RecordedData, rest: &StaticInterval) -> Option<Self> {
        let (w, f) = rates_of(&data.imu);
        let range = samples_in(&data.imu.times_s, rest);
        if range.is_empty() {
            return None;
        }
        let n = range.len() as f64;
        let f_mean_p = mean_in(&f, range.clone());
        if f_mean_p.norm().is_nan() || f_mean_p.norm() <= 0.0 {
            return None;
        }
        // Per axis, the samples' variance about the mean (the rest is still).
        let spread = if range.len() > 1 {
            (f[range.clone()]
                .iter()
                .map(|f| (*f - f_mean_p).norm_squared())
                .sum::<f64>()
                / (3.0 * (n - 1.0)))
                .sqrt()
        } else {
            0.0
        };
        Some(Self {
            f_mean_p,
            omega_mean_p: mean_in(&w, range),
            level_sigma_rad: (spread / (n.sqrt() * f_mean_p.norm())).max(Self::LEVEL_FLOOR_RAD),
            north_axis: f_mean_p.iamin(),
        })
    }

    /// The least level 1σ of the start (rad; 2 arc-seconds): what a rest of perfect
    /// readings still leaves to vibration and the model's unmodelled terms.
    pub const LEVEL_FLOOR_RAD: f64 = 1e-5;

    /// The rest's mean specific force compensated with `theta` (P, m/s²).
    fn f_compensated(&self, system: &System, theta: &DVector<f64>) -> Vector3<f64> {
        Compensation::new(&system.model, theta)
            .apply(&SensorInput {
                omega_ip_p: self.omega_mean_p,
                f_p: self.f_mean_p,
                omega_dot_ip_p: Vector3::zeros(),
            })
            .f_p
    }

    /// `c_guess` levelled on the rest's specific force compensated with `theta`: turned in
    /// the body by the smallest rotation that takes its down to that gravity's, its heading
    /// kept.
    pub fn level_with(
        &self,
        system: &System,
        theta: &DVector<f64>,
        c_guess: &Matrix3<f64>,
    ) -> Matrix3<f64> {
        super::batch::relevel(c_guess, &self.f_compensated(system, theta))
    }

    /// The prior P₀ of a start `c_p_to_s` levelled with `theta` ([`Alignment::level_with`]):
    /// the model's, but for the attitude. Its level error is that of the compensated
    /// gravity: `φ₀ = A ε + w`, with `A = ∂φ/∂θ` the turn of the levelled start per unit of
    /// instrument error (central differences, in E, off the site's down), so that the
    /// attitude block is `A P₀,θθ Aᵀ + σ_l² (I − d dᵀ) + σ_ψ² d dᵀ` and the cross block
    /// `A P₀,θθ` (σ_l [`Alignment::level_sigma_rad`], σ_ψ the scenario's heading prior, the
    /// variance of its attitude prior about the site's down d).
    pub fn start_prior(
        &self,
        system: &System,
        theta: &DVector<f64>,
        c_p_to_s: &Matrix3<f64>,
    ) -> DMatrix<f64> {
        let mut p = crate::filter::prior_covariance(system);
        let n = p.nrows();
        let ni = n - NAV_DIM;
        let c_s_to_e = system.fixture.c_site_to_e();
        let down_e = c_s_to_e * Vector3::z();
        let horizontal = Matrix3::identity() - down_e * down_e.transpose();
        let mut a = nalgebra::Matrix3xX::<f64>::zeros(ni);
        for j in 0..ni {
            let h = 1e-4 * p[(NAV_DIM + j, NAV_DIM + j)].sqrt();
            let turned = |sign: f64| {
                let mut t = theta.clone();
                t[NAV_DIM + j] += sign * h;
                // The small turn's rotation vector, the axial vector of R's skew part (to
                // O(|φ|³), which a turn of 1e-4 σ makes rounding).
                let r = self.level_with(system, &t, c_p_to_s) * c_p_to_s.transpose();
                let phi_s = Vector3::new(
                    r[(2, 1)] - r[(1, 2)],
                    r[(0, 2)] - r[(2, 0)],
                    r[(1, 0)] - r[(0, 1)],
                ) / 2.0;
                c_s_to_e * phi_s
            };
            a.set_column(j, &(horizontal * (turned(1.0) - turned(-1.0)) / (2.0 * h)));
        }
        let p_ii = p.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
        let cross = &a * &p_ii;
        let heading_var = (down_e.transpose()
            * p.fixed_view::<3, 3>(nav::ATTITUDE_ROW, nav::ATTITUDE_ROW)
            * down_e)[(0, 0)];
        let att = &cross * a.transpose()
            + horizontal * self.level_sigma_rad.powi(2)
            + down_e * down_e.transpose() * heading_var;
        p.fixed_view_mut::<3, 3>(nav::ATTITUDE_ROW, nav::ATTITUDE_ROW)
            .copy_from(&att);
        p.view_mut((nav::ATTITUDE_ROW, NAV_DIM), (3, ni))
            .copy_from(&cross);
        p.view_mut((NAV_DIM, nav::ATTITUDE_ROW), (ni, 3))
            .copy_from(&cross.transpose());
        p
    }

    /// `C_P^S` at heading `psi_rad` (module doc).
    pub fn c_p_to_s(&self, psi_rad: f64) -> Matrix3<f64> {
        super::batch::level_frame(&self.f_mean_p, psi_rad, self.north_axis)
    }

    /// The heading of `c_p_to_s` about down from the levelled frame (rad, in (−π, π]): the
    /// batch fit's `initial_heading` convention.
    pub fn heading_of(&self, c_p_to_s: &Matrix3<f64>) -> f64 {
        let r = c_p_to_s * self.c_p_to_s(0.0).transpose();
        r[(1, 0)].atan2(r[(0, 0)])
    }
}

/// One pass of the hand-held filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassStep {
    /// The largest change of a state's estimate from the pass before, in its 1σ (∞ for the
    /// first pass).
    pub max_increment_sigma: f64,
    /// The start's heading in this pass (rad; [`Alignment::heading_of`]).
    pub start_heading_rad: f64,
    /// The gyrocompass on this pass's calibration: the next pass's start is turned by its
    /// heading.
    pub compass: Gyrocompass,
}

/// The hand-held filter's estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterFit {
    /// The last pass's estimate.
    pub estimate: Estimate,
    pub alignment: Alignment,
    /// `C_P^S` the last pass started from.
    pub start_c_p_to_s: Matrix3<f64>,
    /// The start heading corrected by the last pass (rad; [`Alignment::heading_of`]): the
    /// filter's initial heading, comparable to the batch fit's.
    pub initial_heading_rad: f64,
    /// Its 1σ (the last gyrocompass's).
    pub initial_heading_sigma_rad: f64,
    pub passes: Vec<PassStep>,
    /// Whether the last pass moved no state by more than the tolerance.
    pub converged: bool,
}

/// The start profile at `t0_s` of a start attitude `c_p_to_s` (module doc).
fn start_profile(system: &System, c_p_to_s: &Matrix3<f64>, t0_s: f64) -> Stabilized {
    Stabilized {
        c_p_to_i: system.earth.c_i_to_e(t0_s).transpose() * system.fixture.c_site_to_e() * c_p_to_s,
    }
}

/// What a gyrocompass found (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gyrocompass {
    /// The start's heading error ψ (rad, in (−π, π]): the start is turned by it about down.
    pub heading_rad: f64,
    /// Its 1σ from the cost's curvature (rad).
    pub sigma_rad: f64,
    /// The residual gyro bias δb at ψ (rad/s, P).
    pub residual_bias_rad_s: Vector3<f64>,
    /// The RMS of the statics' mean-rate residuals at ψ (rad/s).
    pub rms_rad_s: f64,
}

/// The multi-position gyrocompass of the module doc: the statics' mean rates compensated with
/// `theta`, their attitudes navigated from `profile`'s start with `theta` and no updates.
pub fn gyrocompass(
    system: &System,
    profile: &Stabilized,
    data: &RecordedData,
    statics: &[StaticInterval],
    theta: &nalgebra::DVector<f64>,
) -> Option<Gyrocompass> {
    let imu = &data.imu;
    let (t0, _) = imu.span_s();
    let (w, f) = rates_of(imu);
    let free = navigate_recorded(
        system,
        profile,
        imu,
        theta,
        system.reference_state(profile, t0),
    );
    let omega_e = system.earth.omega_ie_e();
    let down_e = system.fixture.c_site_to_e() * Vector3::z();
    // Per static: the weight n_i, ω̄_i and Ĉ_iᵀ E_i (so that p_i(ψ) = that · R(ψ)ᵀ Ω_E).
    let mut rows: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = Vec::new();
    let mut spread = 0.0;
    let mut spread_n = 0usize;
    for (k, s) in statics.iter().enumerate() {
        let range = samples_in(&imu.times_s, s);
        if range.len() < 2 {
            continue;
        }
        let n = range.len() as f64;
        let (w_mean, f_mean) = (mean_in(&w, range.clone()), mean_in(&f, range.clone()));
        if k == 0 {
            spread = w[range.clone()]
                .iter()
                .map(|wi| (wi - w_mean).norm_squared())
                .sum::<f64>()
                / 3.0;
            spread_n = range.len() - 1;
        }
        let u = compensate(
            &system.model,
            &SensorInput {
                omega_ip_p: w_mean,
                f_p: f_mean,
                omega_dot_ip_p: Vector3::zeros(),
            },
            theta,
        );
        let mid = range.start + range.len() / 2;
        let c_i = free[mid].1.q_p_to_e.to_rotation_matrix().into_inner();
        let e_i = system.earth.c_i_to_e(free[mid].0) * system.earth.c_i_to_e(t0).transpose();
        rows.push((n, u.omega_ip_p, c_i.transpose() * e_i));
    }
    if rows.len() < 3 || spread_n == 0 {
        return None;
    }
    let sigma_w2 = spread / spread_n as f64;
    let total: f64 = rows.iter().map(|r| r.0).sum();
    let fit = |psi: f64| -> (f64, Vector3<f64>) {
        let r_t = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(down_e), psi)
            .into_inner()
            .transpose();
        let p: Vec<Vector3<f64>> = rows.iter().map(|(_, _, a)| a * r_t * omega_e).collect();
        let db = rows
            .iter()
            .zip(&p)
            .map(|((n, w, _), p)| (w - p) * *n)
            .sum::<Vector3<f64>>()
            / total;
        let cost = rows
            .iter()
            .zip(&p)
            .map(|((n, w, _), p)| n * (w - p - db).norm_squared())
            .sum::<f64>();
        (cost, db)
    };
    let deg = std::f64::consts::PI / 180.0;
    let coarse = (-180..180)
        .map(|k| k as f64 * deg)
        .min_by(|a, b| fit(*a).0.total_cmp(&fit(*b).0))?;
    let (psi, _) = crate::numerics::golden_section_min(
        |p| fit(p).0,
        (coarse - deg, coarse + deg),
        coarse,
        1e-10,
    );
    let (cost, db) = fit(psi);
    let h = 1e-3;
    let curvature = (fit(psi + h).0 - 2.0 * cost + fit(psi - h).0) / (h * h) / sigma_w2;
    Some(Gyrocompass {
        heading_rad: psi.sin().atan2(psi.cos()),
        sigma_rad: if curvature > 0.0 {
            (2.0 / curvature).sqrt()
        } else {
            f64::INFINITY
        },
        residual_bias_rad_s: db,
        rms_rad_s: (cost / total).sqrt(),
    })
}

/// The largest `|a − b| / σ` over the states (σ from `e`'s covariance).
fn max_increment(a: &Estimate, b: &Estimate) -> f64 {
    (0..a.theta.len())
        .filter_map(|i| {
            let s = a.p_final[(i, i)].sqrt();
            (s > 0.0).then(|| (a.theta[i] - b.theta[i]).abs() / s)
        })
        .fold(0.0, f64::max)
}

/// Why the hand-held filter could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterRunError {
    #[error(transparent)]
    Estimate(#[from] EstimateError),
    #[error(
        "the initial rest ({start_s} s to {end_s} s) holds no sample with a specific force: \
         no gravity to level the start on"
    )]
    NoAlignment { start_s: f64, end_s: f64 },
    #[error("fewer than 3 static intervals with samples: no heading to find")]
    NoStatics,
}

/// The hand-held filter (module doc) on `data`, whose zero-velocity updates are set, in its
/// statics (`statics[0]` the initial rest); `on_unit` after every update of every pass.
pub fn estimate(
    system: &System,
    data: &RecordedData,
    statics: &[StaticInterval],
    options: &FilterOptions,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<FilterFit, FilterRunError> {
    let rest = statics.first().ok_or(FilterRunError::NoStatics)?;
    let alignment = Alignment::of(data, rest).ok_or(FilterRunError::NoAlignment {
        start_s: rest.start_s,
        end_s: rest.end_s,
    })?;
    let t0 = data.imu.span_s().0;
    // The heading a consider state in every pass (module doc, "Heading").
    let pass_options = options.estimate.with_heading_considered();
    let zero = DVector::zeros(system.model.layout().dim());
    let rests = rest_readings(data, statics);
    let mut c_start = alignment.c_p_to_s(options.initial_heading_rad);
    let mut previous: Option<Estimate> = None;
    let mut passes = Vec::new();
    loop {
        // About the last pass's θ̂ (the first: closed loop from θ̂ = 0), from the start
        // re-levelled on the rest's gravity compensated with it (heading kept).
        let about = previous.as_ref().map(|p| &p.theta);
        let theta = about.unwrap_or(&zero);
        c_start = alignment.level_with(system, theta, &c_start);
        let profile = start_profile(system, &c_start, t0);
        let p0 = alignment.start_prior(system, theta, &c_start);
        let start = PassStart {
            p0: &p0,
            rests: &rests,
        };
        let e = estimate_pass_from(system, &profile, data, about, start, pass_options, on_unit)?;
        let increment = previous
            .as_ref()
            .map_or(f64::INFINITY, |p| max_increment(&e, p));
        let compass = gyrocompass(system, &profile, data, statics, &e.theta)
            .ok_or(FilterRunError::NoStatics)?;
        passes.push(PassStep {
            max_increment_sigma: increment,
            start_heading_rad: alignment.heading_of(&c_start),
            compass,
        });
        let used = c_start;
        c_start = Rotation3::from_axis_angle(&Vector3::z_axis(), compass.heading_rad).into_inner()
            * c_start;
        let done = passes.len() >= options.min_passes.max(1)
            && increment <= options.tolerance_sigma
            && compass.heading_rad.abs() <= options.tolerance_sigma * compass.sigma_rad;
        if done || passes.len() >= options.max_passes.max(1) {
            return Ok(FilterFit {
                initial_heading_rad: alignment.heading_of(&c_start),
                initial_heading_sigma_rad: compass.sigma_rad,
                estimate: e,
                alignment,
                start_c_p_to_s: used,
                passes,
                converged: done,
            });
        }
        previous = Some(e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The start prior's level–instrument block against the levelling's first-order turn,
    /// written out: compensating an accelerometer bias `h e_j` moves the rest's specific force
    /// `f̂` by `−h e_j`, the body's down `d = −f̂/|f̂|` by `h (I − d dᵀ) e_j / |f̂|`, and
    /// re-levelling turns the body by `ρ = d × δd`, i.e. the start by `φ_S = −C ρ` (`C_P^S`),
    /// in E `φ_E = −C_S^E C (d × e_j) h / |f̂|`; a scale entry `K_ij` moves `f̂` by
    /// `−h f_j e_i`, so its column is `f_j` times bias i's; the gyro terms do not tilt it.
    /// With P₀,θθ diagonal, column j of `A` is the block's column over `P₀,jj`.
    #[test]
    fn xval_start_prior_tilts_the_start_as_the_levelling_does() {
        let text = include_str!("../../../../examples/handheld.toml");
        let system = crate::scenario::Scenario::from_toml_str(text)
            .unwrap()
            .system()
            .unwrap();
        let f_mean_p = Vector3::new(1.2, -2.0, -9.5);
        let alignment = Alignment {
            f_mean_p,
            omega_mean_p: Vector3::new(3e-5, -4e-5, 5e-5),
            level_sigma_rad: 2e-5,
            north_axis: f_mean_p.iamin(),
        };
        let c = alignment.c_p_to_s(0.3);
        let layout = system.model.layout();
        let theta = DVector::zeros(layout.dim());
        let p = alignment.start_prior(&system, &theta, &c);
        let column = |name: &str| {
            let j = layout.index_of(name).unwrap();
            Vector3::from_fn(|r, _| p[(nav::ATTITUDE_ROW + r, j)] / p[(j, j)])
        };
        let d = -f_mean_p.normalize();
        let bias = |i: usize| {
            -system.fixture.c_site_to_e() * c * d.cross(&Vector3::ith(i, 1.0)) / f_mean_p.norm()
        };
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            let got = column(&format!("accel_bias_{axis}"));
            assert!(
                (got - bias(i)).norm() < 1e-7 * bias(i).norm().max(1e-3),
                "{axis}: {got} vs {}",
                bias(i)
            );
            assert!(column(&format!("gyro_bias_{axis}")).norm() < 1e-12);
        }
        // K_zx (row z, column x): f_x times bias z's column.
        let want = bias(2) * f_mean_p.x;
        let got = column("accel_scale_matrix_zx");
        assert!((got - want).norm() < 1e-6 * want.norm(), "{got} vs {want}");
    }
}
