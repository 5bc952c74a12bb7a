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
//! keep the heading's uncertainty (the same records: 982.5). The heading is not left to the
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
//! ([`estimate_pass_about`]), from the start turned by the last gyrocompass. The passes stop
//! when a pass moved no state by more than `tolerance_sigma` of its 1σ and the gyrocompass
//! moved the start by less than `tolerance_sigma` of its σ_ψ, after `min_passes`, or at
//! `max_passes` (then not converged). The prior stays N(0, P₀) about each new start. Open:
//! from the raw counts of the CLI's test (scales 2 % and 3 % off, a 0.04 rad/s gyro offset,
//! with the prior widened to hold them) the passes do not converge: their largest increments
//! fall to 0.6–0.7σ and stay there, and after 8 passes the fit is flagged, mean NIS 10.4.

use super::detect::rates_of;
use crate::filter::System;
use crate::maneuver::Stabilized;
use crate::model::instrument::SensorInput;
use crate::progress::ControlFlow;
use crate::sim::estimate::compensate;
use crate::sim::estimate::{
    estimate_pass_about, estimate_passes_with_progress, navigate_recorded, Estimate, EstimateError,
    EstimateOptions,
};
use crate::sim::recorded::RecordedData;
use crate::sim::static_intervals::StaticInterval;
use nalgebra::{Matrix3, Rotation3, Vector3};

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

/// The gravity-only alignment of the initial rest (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The mean specific force read in the initial rest, through the nominal compensation
    /// (P, m/s²).
    pub f_mean_p: Vector3<f64>,
    /// The body axis whose horizontal projection is the levelled frame's north.
    pub north_axis: usize,
}

impl Alignment {
    /// The alignment of the samples of `data` inside `rest` (the initial rest; at least one
    /// sample).
    pub fn of(data: &RecordedData, rest: &StaticInterval) -> Option<Self> {
        let (_, f) = rates_of(&data.imu);
        let inside: Vec<&Vector3<f64>> = f[samples_in(&data.imu.times_s, rest)].iter().collect();
        if inside.is_empty() {
            return None;
        }
        let f_mean_p = inside.iter().copied().sum::<Vector3<f64>>() / inside.len() as f64;
        if f_mean_p.norm().is_nan() || f_mean_p.norm() <= 0.0 {
            return None;
        }
        Some(Self {
            f_mean_p,
            north_axis: f_mean_p.iamin(),
        })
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
        let idx: Vec<usize> = samples_in(&imu.times_s, s).collect();
        if idx.len() < 2 {
            continue;
        }
        let n = idx.len() as f64;
        let w_mean = idx.iter().map(|&i| w[i]).sum::<Vector3<f64>>() / n;
        let f_mean = idx.iter().map(|&i| f[i]).sum::<Vector3<f64>>() / n;
        if k == 0 {
            spread = idx
                .iter()
                .map(|&i| (w[i] - w_mean).norm_squared())
                .sum::<f64>()
                / 3.0;
            spread_n = idx.len() - 1;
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
        let mid = idx[idx.len() / 2];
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
    let mut c_start = alignment.c_p_to_s(options.initial_heading_rad);
    let mut profile = start_profile(system, &c_start, t0);
    let mut e = estimate_passes_with_progress(
        system,
        &profile,
        data,
        None,
        EstimateOptions {
            passes: 1,
            ..pass_options
        },
        on_unit,
    )?;
    let mut passes = Vec::new();
    let mut increment = f64::INFINITY;
    loop {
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
        profile = start_profile(system, &c_start, t0);
        let next = estimate_pass_about(system, &profile, data, &e.theta, pass_options, on_unit)?;
        increment = max_increment(&next, &e);
        e = next;
    }
}
