//! Calibration from recorded data: strapdown navigation in ECEF from the recorded readings and
//! a closed-loop error-state Kalman filter on the residuals of the recorded references —
//! position fixes and zero-velocity updates (issue 12, the rate table) — with the linearized
//! model of the covariance analysis (MODEL.md "Linearized error dynamics", thesis eq. 2.1–2.15,
//! 2.6–2.10; the same F, Φ, Q and Joseph update as [`crate::filter`]).
//!
//! **Readings between samples.** Each channel is reconstructed by local Lagrange interpolation
//! over [`STENCIL`] neighbouring samples: rates directly, increments through their running sum
//! (the interpolated integral passes through every recorded sum, so each increment is kept
//! exactly and the rate is its derivative). Stencils never cross a break of the scenario's
//! profile (an ideal switch, where the attitude and so f^P jump; the start and end of a flown
//! turn, where the body rate steps; a ramp's end, where the rate has a kink): each side is
//! interpolated, or extrapolated up to the break, from its own samples. Where a reading jumps
//! (a switch, a rate step) a rate row at the break holds the value after it and serves only
//! the side after it; at a kink it serves both sides.
//!
//! **Strapdown.** The grid is the sample intervals, cut at fix times and the profile's breaks,
//! walked step by step and never stored (memory stays that of the record). On
//! each step `[a, b]` the compensated rate is integrated over its four quarters by 2-point
//! Gauss–Legendre; each half step turns the attitude by the two-sample coning rotation vector
//! `θ = α₁ + α₂ + ⅔ α₁×α₂` and the Earth rate, `q ← exp(−Ω_E h/2) ⊗ q ⊗ exp(θ)` — exact for a
//! constant rate. Position and velocity take one classical RK4 step
//! ([`crate::numerics::rk4_step`]) of `ẋ = v, v̇ = C f + g(x) − 2Ω_E×v − Ω_E×(Ω_E×x)`
//! ([`crate::model::earth::Earth::nav_acceleration_e`]) with C and f at a, the midpoint and b.
//! At an `ideal` switch the navigation applies the known jump `Ĉ ← Ĉ C_P^I(t⁻)ᵀ C_P^I(t⁺)`
//! (φ, in E, is unchanged), as the covariance analysis assumes.
//!
//! **Filter.** Error state `[δx, δv, φ, ε]` with `δx = x̂ − x`, `Ĉ = (I − [φ×]) C` and
//! `ε = θ − θ̂` the instrument errors left after compensation; readings are compensated by
//! inverting `ũ = u + δ(u, θ̂)` (exactly, `u = (I + E)⁻¹(ũ − b)`, for the thesis's terms, which
//! are affine in the input; by fixed-point iteration for any other). Φ and Q of every step come from
//! [`System::step_transition`] at the estimated midpoint kinematics, composed over a fix
//! interval and applied to P with the structured product. The instrument columns of F are
//! those of the compensated input: `û − u = (I + J)⁻¹ S(u) ε` with `J = ∂δ/∂u` at θ̂
//! ([`Compensation::input_error_map`], carried in [`crate::model::kinematics::Kinematics`]);
//! the covariance analysis's `S(u) ε` is its value at θ̂ = 0. The factor matters where θ̂ is
//! large: without it a common rotation of both triads, which the data never see, leaks by
//! `J μ` into the best-observed directions (gyro priors ten times the thesis's, 50 runs of
//! seed 1: mean NEES 48.2 without the factor after one pass, 29.7 with it). At a fix,
//! `z = x̂ − x_fix` (at a zero-velocity update `z = v̂ − v_ref`), `K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹`,
//! Joseph update, then the closed-loop reset: `x̂ ← x̂ − δx̂`, `v̂ ← v̂ − δv̂`,
//! `Ĉ ← exp([φ̂×]) Ĉ`, `θ̂ ← θ̂ + ε̂`. The predicted 1σ is the filter's own P.
//!
//! **Rests.** Where the caller knows the platform at rest ([`RestReading`], the hand-held
//! filter's statics), the covariance steps inside a rest evaluate the instrument columns
//! `S(u)` (and their `(I + J)⁻¹`) at the rest's mean reading, compensated, not at the step's
//! mean: a term's error is its coefficient times the *true* input, constant at rest, and the
//! step's mean holds the sensor's white noise, which times a scale error of percent the
//! filter would take for information about it. `f_E` in `[f_E×]φ` stays the step's (the
//! navigation's error there is exactly that of the reading it integrates).
//!
//! **Passes.** With `passes = N > 1` ([`estimate_passes`], [`EstimateOptions`]) the record is run N
//! times, so that errors too large for one linearization converge (as PSINS iterates its
//! systematic calibration). The first pass is the closed-loop filter above. Every later pass is
//! an iterated filter about the previous pass's θ̂ₖ₋₁: the readings are compensated with θ̂ₖ₋₁
//! throughout (the linearization point stays), and the filter carries the instrument estimate
//! `ε̂ = θ − θ̂ₖ₋₁` as a mean, predicting the navigation error it causes over each interval,
//! `δx̂⁻ = Φ_ni ε̂` (the navigation is reset at every update, so nothing else carries over);
//! at an update the innovation is `z − H δx̂⁻`. The pass runs with its prior re-centred on
//! θ̂ₖ₋₁ (`ε̂₀ = 0`), so that the navigation is never moved by the prior's mean alone. What
//! happens to the prior's mean then is [`PassPrior`]:
//!
//! * `once` (the default): the prior's pull is shifted back at the end. In the linear model
//!   every state's estimate moves with the prior mean by `Cov(x, θ | data) P₀,θθ⁻¹`, so
//!   `θ̂ₖ = θ̂ₖ₋₁ + ε̂ − P_θθ P₀,θθ⁻¹ θ̂ₖ₋₁` (and the navigation likewise): the estimate of the
//!   prior N(0, P₀) counted once, the Bayesian (MAP) estimate, which keeps the prior's pull on
//!   what the data observe weakly. (Keeping the prior at its own centre instead, `ε̂₀ = −θ̂ₖ₋₁`,
//!   moves the navigation by `Φ_ni ε̂₀` at the first updates, as far as one pass did, and
//!   leaves the same nonlinearity: NEES 26.3 instead of 24.8 in the case above after three
//!   passes.)
//! * `each`: no shift. Each pass restarts from N(θ̂ₖ₋₁, P₀), as PSINS's `sysclbt` passes do, so
//!   the passes converge to where the data alone put the estimate (the prior only damps each
//!   step): on a noise-free record, to the injected errors, however weakly a direction is
//!   observed. On PSINS's noise-free 19-position record three passes leave every state within
//!   0.15 of PSINS's own residual, where `once` leaves the gyro biases 16–24 % of their prior
//!   from the truth (`xval_psins_accuracy`).
//!
//! Where the heading is a consider state ([`EstimateOptions::consider_heading`]) an iterated
//! pass carries the mean of the attitude error along its axis, propagated with the
//! interval's `Φ_nn` into the next prediction, instead of applying it to the navigation, so
//! that the navigation's heading stays that of the linearization point θ̂ₖ₋₁ rather than
//! following ε̂ (a Schmidt consider state's mean moves with the dynamics, never with an
//! update); it is applied to the final state.
//!
//! The last pass's P is the estimate's. With `each`, P is the posterior of a prior the data
//! have moved, so it is slightly optimistic for weakly observed states (P₀ counted at every
//! pass): the Monte Carlo tests show how much.
//!
//! **Progress.** [`estimate_passes_with_progress`] tells its callback after every measurement
//! update (a position fix or a zero-velocity update) of every pass, [`estimate_units`] of them,
//! and stops at a `Break` ([`FilterError::Cancelled`]; [`crate::progress`]).
//!
//! **Angular acceleration.** Where the model has a term that reads ω̇ (the accelerometers' size
//! effect), the readings' ω̇ is the derivative of the interpolated gyro rate.
//!
//! Files: `readings` the interpolated readings, `strapdown` compensation and one strapdown
//! step, `grid` the integration grid (the profile's breaks and the walk over the samples,
//! fixes and breaks), `window` the covariance steps, this one the passes and the filter
//! ([`estimate`], [`navigate_recorded`]).

use crate::filter::update::symmetrize;
use crate::filter::{CovarianceLoop, FilterError, NoObserver, System};
use crate::maneuver::AttitudeProfile;
use crate::model::earth::LocalGravity;
use crate::model::kinematics::NavState;
use crate::model::measurement::{Measurement, PositionFix, ZeroVelocity};
use crate::model::state::{nav, NAV_DIM};
use crate::progress::{go_on, ControlFlow};
use crate::sim::recorded::{ImuRecord, RecordedData};
use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

mod grid;
mod readings;
mod strapdown;
mod window;
use grid::{jump_quaternion, profile_breaks, readings_of, Break, GridStep, GridWalk, Mark};
use window::CovarianceWindow;

pub use readings::{Readings, STENCIL};
pub use strapdown::{compensate, displaced, strapdown_step, Compensation, StepPoint, StepResult};
pub use window::RestReading;

/// Why an estimate failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error(transparent)]
    Filter(#[from] FilterError),
    #[error("{0}")]
    Data(String),
}

/// Strapdown navigation alone (no filter), compensating with `theta`, from `start` at the
/// first sample time; returns the state at every sample time. The record must have at least
/// two samples (as every parsed record has).
pub fn navigate_recorded(
    system: &System,
    profile: &dyn AttitudeProfile,
    imu: &ImuRecord,
    theta: &DVector<f64>,
    start: NavState,
) -> Vec<(f64, NavState)> {
    let (t0, t1) = imu.span_s();
    let breaks = profile_breaks(profile, t0, t1);
    let readings = readings_of(imu, &breaks);
    let mut s = start;
    let mut out = vec![(imu.times_s[0], s)];
    let mut walk = GridWalk::new(&readings, &breaks, &[]);
    let comp = Compensation::new(&system.model, theta);
    let mut marks = Vec::new();
    let mut gravity = LocalGravity::default();
    while let Some(step) = walk.step(&mut marks) {
        s = strapdown_step(
            system,
            &readings,
            &comp,
            &mut gravity,
            &s,
            step.a,
            step.b,
            step.at,
        )
        .next;
        for mark in &marks {
            if let Mark::Jump(d) = mark {
                s.q_p_to_e *= jump_quaternion(d);
            }
        }
        if step.at_sample {
            out.push((step.b, s));
        }
    }
    out
}

/// One recorded reference as the filter met it, before its update.
#[derive(Debug, Clone, PartialEq)]
pub struct FixInnovation {
    pub t_s: f64,
    /// The measurement's kind (`position_fix`, `zero_velocity`).
    pub kind: &'static str,
    /// The innovation `z = x̂ − x_fix` (m, ECEF), or `v̂ − v_ref` (m/s) for a ZUPT.
    pub z: DVector<f64>,
    /// Its covariance `S = H P⁻ Hᵀ + R` (m², or (m/s)²).
    pub innovation_cov: DMatrix<f64>,
    /// `zᵀ S⁻¹ z`, χ²(3) if the filter is consistent.
    pub nis: f64,
}

/// What the estimator leaves.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Estimated instrument errors θ̂ (full layout; the navigation part is zero).
    pub theta: DVector<f64>,
    /// The filter's covariance at the end of the record.
    pub p_final: DMatrix<f64>,
    /// The covariance at every fix after the update (only its diagonal is kept): 1σ.
    pub sigma_at_fixes: Vec<DVector<f64>>,
    /// The navigation state at the end of the record.
    pub nav_final: NavState,
    pub t_end_s: f64,
    pub n_steps: usize,
    pub n_fixes: usize,
    /// RMS of the residuals of the most numerous reference (`residual_kind`: the position
    /// fixes on a centrifuge, `x̂ − x_fix`, m; the ZUPTs on a rate table, `v̂`, m/s) before each
    /// update, per axis, over the second half of them (once the initial navigation error is
    /// gone).
    pub residual_rms_m: f64,
    /// The measurement kind of `residual_rms_m`, and its unit.
    pub residual_kind: &'static str,
    pub residual_unit: &'static str,
    /// Mean normalized innovation squared `zᵀ S⁻¹ z` (3 expected).
    pub nis_mean: f64,
    /// Every fix's innovation, in order.
    pub innovations: Vec<FixInnovation>,
}

/// What the later passes of an iterated estimate do with the prior's mean (module doc).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PassPrior {
    /// The prior N(0, P₀) counted once: the passes converge to the Bayesian (MAP) estimate.
    #[default]
    Once,
    /// Each pass restarts from N(θ̂ₖ₋₁, P₀) (PSINS's `sysclbt`): the passes converge to the
    /// data's own fit.
    Each,
}

impl PassPrior {
    /// Its name (`once`, `each`).
    pub fn as_str(&self) -> &'static str {
        match self {
            PassPrior::Once => "once",
            PassPrior::Each => "each",
        }
    }
}

/// How an estimate runs: its passes over the record, what the later ones do with the prior
/// (module doc), and the covariance's step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    /// Passes over the record, at least one (0 counts as 1).
    pub passes: usize,
    pub pass_prior: PassPrior,
    /// The longest step of the covariance propagation (s): consecutive sample intervals are
    /// joined into one step of Φ and Q, evaluated at its midpoint, up to this length, never
    /// across a measurement or a break of the profile. The scenario's `calibration.step_s`
    /// makes it the covariance analysis's step; 0: one step per sample interval. (The
    /// navigation is integrated sample interval by sample interval either way.)
    pub covariance_step_s: f64,
    /// Whether the attitude error about the site's down (the heading) is a Schmidt consider
    /// state: carried in P, never corrected by an update
    /// ([`crate::filter::update::update_considering`]). For a record whose heading the
    /// references do not observe (ZUPTs alone), where the filter linearized about its own
    /// navigation would otherwise move its heading on information that is not there. An
    /// iterated pass then carries the heading's mean rather than turning the navigation
    /// (module doc, "Passes").
    pub consider_heading: bool,
}

impl EstimateOptions {
    /// `passes` passes with the prior counted once, one covariance step per sample interval.
    pub fn passes(passes: usize) -> Self {
        Self {
            passes,
            pass_prior: PassPrior::Once,
            covariance_step_s: 0.0,
            consider_heading: false,
        }
    }

    /// With the later passes' prior `pass_prior`.
    pub fn with_pass_prior(self, pass_prior: PassPrior) -> Self {
        Self { pass_prior, ..self }
    }

    /// With the heading a consider state ([`EstimateOptions::consider_heading`]).
    pub fn with_heading_considered(self) -> Self {
        Self {
            consider_heading: true,
            ..self
        }
    }

    /// With covariance steps of up to `covariance_step_s`.
    pub fn with_covariance_step_s(self, covariance_step_s: f64) -> Self {
        Self {
            covariance_step_s,
            ..self
        }
    }
}

/// Estimate the instrument errors from recorded data in one pass (see [`estimate_passes`]).
pub fn estimate(
    system: &System,
    profile: &dyn AttitudeProfile,
    data: &RecordedData,
    initial_error: Option<&[f64]>,
) -> Result<Estimate, EstimateError> {
    estimate_passes(
        system,
        profile,
        data,
        initial_error,
        EstimateOptions::passes(1),
    )
}

/// Estimate the instrument errors from recorded data, in `options.passes` passes (at least
/// one; see the module doc). The navigation of every pass starts at the nominal state of the
/// scenario (fixture and `profile`) at the first sample time, displaced by `initial_error`
/// (δx, δv, φ; nine values) when given, with the prior covariance of the system's model.
pub fn estimate_passes(
    system: &System,
    profile: &dyn AttitudeProfile,
    data: &RecordedData,
    initial_error: Option<&[f64]>,
    options: EstimateOptions,
) -> Result<Estimate, EstimateError> {
    estimate_passes_with_progress(system, profile, data, initial_error, options, &go_on)
}

/// How many units [`estimate_passes_with_progress`] reports for `data` in `passes` passes:
/// one per measurement update (every position fix and every zero-velocity update) of every
/// pass.
pub fn estimate_units(data: &RecordedData, passes: usize) -> u64 {
    (passes.max(1) * (data.fixes.len() + data.zupts.len())) as u64
}

/// [`estimate_passes`], calling `on_unit` after every measurement update of every pass
/// ([`estimate_units`] calls); a `Break` stops the estimate at that update
/// ([`FilterError::Cancelled`]).
pub fn estimate_passes_with_progress(
    system: &System,
    profile: &dyn AttitudeProfile,
    data: &RecordedData,
    initial_error: Option<&[f64]>,
    options: EstimateOptions,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Estimate, EstimateError> {
    let mut record = prepare(system, profile, data, initial_error)?;
    record.covariance_step_s = options.covariance_step_s;
    record.consider_heading = options.consider_heading;
    let mut e = one_pass(system, &record, None, options.pass_prior, on_unit)?;
    for _ in 1..options.passes.max(1) {
        e = one_pass(system, &record, Some(&e.theta), options.pass_prior, on_unit)?;
    }
    Ok(e)
}

/// One later pass of [`estimate_passes`] on its own: the iterated filter about the
/// linearization point `about` (a previous pass's θ̂), from the nominal start of `profile`, its
/// prior's mean treated as `options.pass_prior` says (`options.passes` is not read).
pub fn estimate_pass_about(
    system: &System,
    profile: &dyn AttitudeProfile,
    data: &RecordedData,
    about: &DVector<f64>,
    options: EstimateOptions,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Estimate, EstimateError> {
    let p0 = crate::filter::prior_covariance(system);
    estimate_pass_from(
        system,
        profile,
        data,
        Some(about),
        PassStart {
            p0: &p0,
            rests: &[],
        },
        options,
        on_unit,
    )
}

/// What a caller of [`estimate_pass_from`] knows beyond the model: the prior of its start and
/// where the platform is at rest.
#[derive(Debug, Clone, Copy)]
pub struct PassStart<'a> {
    /// P₀ of the whole state (navigation and instrument, n × n), its instrument block the
    /// model's prior. A start derived from the readings, whose error is correlated with the
    /// instrument errors, says so here: the hand-held filter's, levelled on the initial
    /// rest's specific force and so tilted by the accelerometer errors there (the `handheld`
    /// module). The shift of a `once` prior (module doc) stays exact when the navigation's
    /// prior depends on the instrument errors by a linear regression, `φ₀ = A ε + w` with `w`
    /// independent of `ε`.
    pub p0: &'a DMatrix<f64>,
    /// The rests (module doc, "Rests"); empty: none known.
    pub rests: &'a [RestReading],
}

/// One pass from the nominal start of `profile` with what `start` gives: the closed-loop
/// filter from θ̂ = 0 when `about` is `None`, else the iterated filter about `about` (as
/// [`estimate_pass_about`]). The hand-held filter, which re-levels and re-heads its start
/// from every pass, runs its passes through this.
pub fn estimate_pass_from(
    system: &System,
    profile: &dyn AttitudeProfile,
    data: &RecordedData,
    about: Option<&DVector<f64>>,
    start: PassStart<'_>,
    options: EstimateOptions,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Estimate, EstimateError> {
    let p0 = start.p0;
    let mut record = prepare(system, profile, data, None)?;
    record.rests = start.rests.to_vec();
    let model_p0 = crate::filter::prior_covariance(system);
    let n = model_p0.nrows();
    if p0.shape() != (n, n) || p0.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::Data(format!(
            "the prior covariance is {}×{} (finite entries needed), the state has {n} entries",
            p0.nrows(),
            p0.ncols()
        )));
    }
    let ni = n - NAV_DIM;
    if p0.view((NAV_DIM, NAV_DIM), (ni, ni)) != model_p0.view((NAV_DIM, NAV_DIM), (ni, ni)) {
        return Err(EstimateError::Data(
            "the prior covariance's instrument block differs from the model's prior".into(),
        ));
    }
    record.prior = p0.clone();
    record.covariance_step_s = options.covariance_step_s;
    record.consider_heading = options.consider_heading;
    one_pass(system, &record, about, options.pass_prior, on_unit)
}

/// `P[·, θ] P₀,θθ⁻¹ m_θ`: how far the estimate of every state moved because the prior's
/// mean of the instrument errors was `m` rather than 0 (the linear model's exact dependence).
fn prior_shift(
    p0: &DMatrix<f64>,
    p: &DMatrix<f64>,
    m: &DVector<f64>,
) -> Result<DVector<f64>, EstimateError> {
    let n = p.nrows();
    let ni = n - NAV_DIM;
    let p0_ii = p0.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
    let m_i = m.rows(NAV_DIM, ni).into_owned();
    // Scaled by its diagonal for conditioning (validated priors are positive).
    let d = DVector::from_fn(ni, |i, _| p0_ii[(i, i)].sqrt());
    let scaled = DMatrix::from_fn(ni, ni, |i, j| p0_ii[(i, j)] / (d[i] * d[j]));
    let c = scaled.cholesky().ok_or_else(|| {
        EstimateError::Data("the instrument prior P₀ is not positive definite".into())
    })?;
    let y = c.solve(&m_i.component_div(&d)).component_div(&d);
    Ok(p.columns(NAV_DIM, ni) * y)
}

/// A recorded reference: when, which measurement, what it recorded.
struct Observed<'m> {
    t_s: f64,
    meas: &'m dyn Measurement,
    y: DVector<f64>,
}

/// The fixture's measurement of a kind, for the references of that kind the data hold.
fn fixture_measurement<'s>(
    system: &'s System,
    kind: &str,
    what: &str,
) -> Result<&'s dyn Measurement, EstimateError> {
    system
        .fixture
        .measurements()
        .iter()
        .find(|m| m.kind() == kind)
        .map(|m| m.as_ref())
        .ok_or_else(|| {
            EstimateError::Data(format!(
                "the data hold {what}, but the fixture offers no {kind} measurement to use them"
            ))
        })
}

/// Keeps the composed transition of the interval that ends at a measurement.
struct LastInterval(Option<crate::model::dynamics::NavTransition>);

impl crate::filter::FilterObserver for LastInterval {
    fn on_interval(&mut self, _t_end_s: f64, t: &crate::model::dynamics::NavTransition) {
        match &mut self.0 {
            Some(kept) => kept.phi_nav.copy_from(&t.phi_nav),
            None => self.0 = Some(t.clone()),
        }
    }
}

/// What every pass over one record shares: the references in time order, the profile's breaks,
/// the readings, the start of the navigation and the reference the residual statistic is of.
struct Record<'a> {
    observed: Vec<Observed<'a>>,
    times: Vec<f64>,
    breaks: Vec<Break>,
    readings: Readings<'a>,
    start: NavState,
    t_end_s: f64,
    /// The most numerous reference (the residual statistic's).
    primary: &'a dyn Measurement,
    /// The longest covariance step ([`EstimateOptions::covariance_step_s`]) and whether the
    /// heading is a consider state ([`EstimateOptions::consider_heading`]); set by the caller.
    covariance_step_s: f64,
    consider_heading: bool,
    /// P₀ of every pass: the model's prior, or the caller's ([`estimate_pass_from`]).
    prior: DMatrix<f64>,
    /// Where the platform is known at rest ([`RestReading`]; the caller's).
    rests: Vec<RestReading>,
}

/// Check a record against the fixture and lay it out for the passes.
fn prepare<'a>(
    system: &'a System,
    profile: &dyn AttitudeProfile,
    data: &'a RecordedData,
    initial_error: Option<&[f64]>,
) -> Result<Record<'a>, EstimateError> {
    let imu = &data.imu;
    if imu.times_s.len() < 4
        || imu.gyro.len() != imu.times_s.len()
        || imu.accel.len() != imu.times_s.len()
    {
        return Err(EstimateError::Data(format!(
            "{} IMU samples ({} gyro, {} accel rows); at least 4 complete ones are needed",
            imu.times_s.len(),
            imu.gyro.len(),
            imu.accel.len()
        )));
    }
    let (t0, t1) = imu.span_s();
    let outside = |t: f64| t <= t0 + 1e-9 || t > t1 + 1e-9;
    if let Some(f) = data.fixes.iter().find(|f| outside(f.t_s)) {
        return Err(EstimateError::Data(format!(
            "fix at {} s is outside the IMU's time span ({t0} s, {t1} s]",
            f.t_s
        )));
    }
    if let Some(z) = data.zupts.iter().find(|z| outside(z.t_s)) {
        return Err(EstimateError::Data(format!(
            "zero-velocity update at {} s is outside the IMU's time span ({t0} s, {t1} s]",
            z.t_s
        )));
    }
    let mut observed: Vec<Observed<'_>> = Vec::with_capacity(data.fixes.len() + data.zupts.len());
    let mut fix_meas = None;
    if !data.fixes.is_empty() {
        let m = fixture_measurement(system, PositionFix::KIND, "position fixes")?;
        fix_meas = Some(m);
        observed.extend(data.fixes.iter().map(|f| Observed {
            t_s: f.t_s,
            meas: m,
            y: DVector::from_column_slice(f.x_e.as_slice()),
        }));
    }
    let mut zupt_meas = None;
    if !data.zupts.is_empty() {
        let m = fixture_measurement(system, ZeroVelocity::KIND, "zero-velocity updates")?;
        zupt_meas = Some(m);
        observed.extend(data.zupts.iter().map(|z| Observed {
            t_s: z.t_s,
            meas: m,
            y: DVector::from_column_slice(z.v_e.as_slice()),
        }));
    }
    let primary = match (fix_meas, zupt_meas) {
        (Some(_), Some(z)) if data.zupts.len() > data.fixes.len() => z,
        (Some(f), _) => f,
        (None, Some(z)) => z,
        (None, None) => {
            return Err(EstimateError::Data(
                "no reference to estimate from: the data hold no position fix and no \
                 zero-velocity update"
                    .into(),
            ))
        }
    };
    // In time order; at equal times a fix before a ZUPT (the order they were added in).
    observed.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let times: Vec<f64> = observed.iter().map(|o| o.t_s).collect();
    let breaks = profile_breaks(profile, t0, t1);
    let readings = readings_of(imu, &breaks)
        .with_angular_acceleration(system.model.reads_angular_acceleration());
    let nominal = system.reference_state(profile, t0);
    let start = match initial_error {
        Some(e) => displaced(&nominal, e),
        None => nominal,
    };
    Ok(Record {
        observed,
        times,
        breaks,
        readings,
        start,
        t_end_s: t1,
        primary,
        covariance_step_s: 0.0,
        consider_heading: false,
        prior: crate::filter::prior_covariance(system),
        rests: Vec::new(),
    })
}

/// One pass of the filter over the record: closed loop (`about = None`), or iterated about the
/// linearization point `about` with the prior's mean treated as `prior` says (see the module
/// doc); `on_unit` after every update.
fn one_pass(
    system: &System,
    record: &Record<'_>,
    about: Option<&DVector<f64>>,
    prior: PassPrior,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Estimate, EstimateError> {
    let model = &system.model;
    let n = model.layout().dim();
    let (observed, readings) = (&record.observed, &record.readings);
    let mut s = record.start;
    // The compensation θ̂, and in an iterated pass the mean ε̂ = θ − θ̂ₖ₋₁ (full layout; its
    // navigation part stays zero), starting at zero: the prior is re-centred on θ̂ₖ₋₁ and its
    // pull is shifted back at the end.
    let mut theta = about.cloned().unwrap_or_else(|| DVector::zeros(n));
    let mut eps = about.map(|_| DVector::zeros(n));
    let mut last_interval = LastInterval(None);
    let mut run = CovarianceLoop::new(record.prior.clone());
    if record.consider_heading {
        run.consider_attitude_e = Some(system.fixture.c_site_to_e() * Vector3::z());
    }
    let mut sigma_at_fixes = Vec::with_capacity(observed.len());
    let mut n_steps = 0;
    let mut innovations = Vec::with_capacity(observed.len());
    let mut walk = GridWalk::new(readings, &record.breaks, &record.times);
    let mut marks = Vec::new();
    let mut comp = Compensation::new(model, &theta);
    let mut window = CovarianceWindow::new(record.covariance_step_s);
    let mut gravity = LocalGravity::default();
    // The consider axis (E), where the heading is a consider state, and in an iterated pass
    // the mean of the attitude error along it that the pass carries instead of applying.
    let consider_axis = run.consider_attitude_e;
    let mut heading_mean = Vector3::zeros();
    while let Some(GridStep { a, b, at, .. }) = walk.step(&mut marks) {
        let step = strapdown_step(system, readings, &comp, &mut gravity, &s, a, b, at);
        s = step.next;
        window.push(a, b, &step);
        if !marks.is_empty() || window.full() {
            window.flush(system, &comp, &record.rests, &mut run);
        }
        n_steps += 1;
        for mark in &marks {
            match *mark {
                Mark::Jump(d) => s.q_p_to_e *= jump_quaternion(d),
                Mark::Fix(k) => {
                    let o = &observed[k];
                    let mut z = o.meas.residual(&s, &o.y);
                    let u = match eps.as_ref() {
                        None => run.measure(o.meas, b, &mut NoObserver)?,
                        Some(_) => run.measure(o.meas, b, &mut last_interval)?,
                    };
                    // An iterated pass predicts the navigation error of its mean ε̂ over the
                    // interval, δx̂⁻ = Φ_ni ε̂ (+ Φ_nn of the carried heading mean, below), and
                    // updates with z − H δx̂⁻.
                    let predicted = match (eps.as_ref(), last_interval.0.as_ref()) {
                        (Some(e), Some(t)) => {
                            let mut nav_pred = t.phi_ni() * e.rows(NAV_DIM, n - NAV_DIM);
                            if consider_axis.is_some() {
                                nav_pred +=
                                    t.phi_nav.fixed_view::<NAV_DIM, 3>(0, nav::ATTITUDE_ROW)
                                        * heading_mean;
                            }
                            z -= o.meas.observation().of_navigation(&nav_pred);
                            Some(nav_pred)
                        }
                        _ => None,
                    };
                    innovations.push(FixInnovation {
                        t_s: b,
                        kind: o.meas.kind(),
                        nis: u.nis(&z),
                        innovation_cov: u.innovation_cov(),
                        z: z.clone(),
                    });
                    // δ̂ = K z = P⁻ Hᵀ S⁻¹ z (plus, iterated, the predicted δx̂⁻).
                    let mut delta = u.correction(&z);
                    if let Some(p) = &predicted {
                        let mut nav_part = delta.rows_mut(0, NAV_DIM);
                        nav_part += p;
                    }
                    // Iterated, with the heading a consider state: the attitude error's mean
                    // along the axis (the update never moves it, K's rows there are zero) is
                    // carried, not applied, so that the navigation's heading stays that of
                    // the linearization point θ̂ₖ₋₁. Applied, it would follow ε̂, which in a
                    // rest wanders along the weakly observed vertical gyro bias (with a prior
                    // of 0.05 rad/s, by 1e-2 rad/s for a minute: a heading off by a large
                    // angle, where the Earth rate's projection is no longer linear in it).
                    if let (Some(d), Some(_)) = (consider_axis, eps.as_ref()) {
                        let mut att = delta.fixed_rows_mut::<3>(nav::ATTITUDE_ROW);
                        heading_mean = d * d.dot(&att);
                        att -= heading_mean;
                    }
                    let v3 = |i: usize| Vector3::new(delta[i], delta[i + 1], delta[i + 2]);
                    s.x_e -= v3(nav::POSITION_ROW);
                    s.v_e -= v3(nav::VELOCITY_ROW);
                    s.q_p_to_e =
                        UnitQuaternion::from_scaled_axis(v3(nav::ATTITUDE_ROW)) * s.q_p_to_e;
                    match eps.as_mut() {
                        // Closed loop: the instrument estimate feeds the compensation.
                        None => {
                            for i in NAV_DIM..n {
                                theta[i] += delta[i];
                            }
                            comp = Compensation::new(model, &theta);
                        }
                        // Iterated: the mean moves, the compensation stays.
                        Some(e) => {
                            for i in NAV_DIM..n {
                                e[i] += delta[i];
                            }
                        }
                    }
                    sigma_at_fixes.push(run.p.diagonal().map(f64::sqrt));
                    if on_unit().is_break() {
                        return Err(FilterError::Cancelled.into());
                    }
                }
            }
        }
    }
    window.flush(system, &comp, &record.rests, &mut run);
    // The carried heading mean, applied at the end (it is the estimate's).
    s.q_p_to_e = UnitQuaternion::from_scaled_axis(heading_mean) * s.q_p_to_e;
    let mut p = run.finish();
    symmetrize(&mut p);
    if let Some(e) = &eps {
        theta += e;
    }
    if let (Some(m), PassPrior::Once) = (about, prior) {
        // The pass ran with the prior N(θ̂ₖ₋₁, P₀) in θ; the prior is N(0, P₀). In the linear
        // model the estimate of every state moves with the prior's mean by
        // `Cov(x, θ | data) P₀,θθ⁻¹`, exactly (θ is constant, and the navigation's prior
        // depends on θ at most through a regression `A ε + w`, which the physics keeps when the
        // mean moves), so shift by `−P[·, θ] P₀,θθ⁻¹ θ̂ₖ₋₁`.
        let shift = prior_shift(&record.prior, &p, m)?;
        for i in NAV_DIM..n {
            theta[i] -= shift[i];
        }
        // The navigation's error estimate moves by the same −shift; reset, x̂ ← x̂ − δx̂.
        s = displaced(&s, &shift.as_slice()[..NAV_DIM]);
    }
    let n_fixes = observed.len();
    // The residual statistic of the most numerous reference.
    let (residual_kind, residual_unit) = (record.primary.kind(), record.primary.unit());
    let of_kind: Vec<&FixInnovation> = innovations
        .iter()
        .filter(|f| f.kind == residual_kind)
        .collect();
    let late = &of_kind[of_kind.len() / 2..];
    Ok(Estimate {
        theta,
        p_final: p,
        sigma_at_fixes,
        nav_final: s,
        t_end_s: record.t_end_s,
        n_steps,
        n_fixes,
        residual_rms_m: (late.iter().map(|f| f.z.norm_squared() / 3.0).sum::<f64>()
            / late.len().max(1) as f64)
            .sqrt(),
        residual_kind,
        residual_unit,
        nis_mean: innovations.iter().map(|f| f.nis).sum::<f64>() / n_fixes.max(1) as f64,
        innovations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::instrument::{ErrorModel, SensorInput};

    /// The exact affine inverse equals the fixed-point inverse, and both undo the error.
    #[test]
    fn affine_compensation_inverts_the_reading_error() {
        let model = ErrorModel::thesis();
        let n = model.layout().dim();
        let theta = DVector::from_fn(n, |i, _| 1e-3 * ((i as f64 * 0.7).sin()));
        let u = SensorInput::new(Vector3::new(1.6, -0.3, 0.8), Vector3::new(-67.0, 1.5, -9.8));
        let raw = crate::sim::sensor::erroneous(&model, &u, &theta);
        let exact = Compensation::new(&model, &theta).apply(&raw);
        let iterated = compensate(&model, &raw, &theta);
        assert!((exact.omega_ip_p - u.omega_ip_p).norm() < 1e-14);
        assert!((exact.f_p - u.f_p).norm() < 1e-12);
        assert!((iterated.f_p - u.f_p).norm() < 1e-7);
    }
}
