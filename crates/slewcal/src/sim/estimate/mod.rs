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

use crate::filter::{FilterError, System};
use crate::maneuver::AttitudeProfile;
use crate::model::earth::LocalGravity;
use crate::model::kinematics::NavState;
use crate::progress::{go_on, ControlFlow};
use crate::sim::recorded::{ImuRecord, RecordedData};
use nalgebra::{DMatrix, DVector};

mod grid;
mod pass;
mod readings;
mod strapdown;
mod window;
use grid::{jump_quaternion, profile_breaks, readings_of, GridWalk, Mark};
use pass::{one_pass, prepare};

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
    let record = prepare(system, profile, data, initial_error, &options, None)?;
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
    /// The rests (module doc, "Rests"), disjoint; empty: none known.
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
    let record = prepare(system, profile, data, None, &options, Some(start))?;
    one_pass(system, &record, about, options.pass_prior, on_unit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::instrument::{ErrorModel, SensorInput};
    use nalgebra::Vector3;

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
