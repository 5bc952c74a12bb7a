//! The truth simulator's data set of one calibration, and the estimate from recorded data, as
//! whole steps for the front ends (the command line's `simulate` and `estimate`, the Python
//! package): what they do between reading their inputs and writing their outputs. No
//! equations; the pieces are [`crate::sim::sensor`], [`crate::sim::static_intervals`],
//! [`crate::sim::estimate`] and [`crate::study::prepare`] (hence here, on the study's floor,
//! above `sim`).

use crate::filter::System;
use crate::scenario::Scenario;
use crate::sim::estimate::{estimate_passes, Estimate, EstimateError};
use crate::sim::files::{
    draw_injected_errors, injected_errors_from_toml, EstimateReport, EstimateSource,
    InjectedErrorsError, Truth,
};
use crate::sim::recorded::RecordedData;
use crate::sim::sensor::{run_rng, simulate, SimOptions};
use crate::sim::static_intervals::{detect_static, intervals_of, zupts_in, StaticInterval};
use crate::study::prepare::{prepare_calibration_alone, PreparedCalibration};
use crate::study::StudyError;

/// What to simulate.
#[derive(Debug, Clone, Copy)]
pub struct SimulateRequest<'a> {
    pub calibration: &'a str,
    /// The mission a designed slew is designed for (default the first listed).
    pub mission: Option<&'a str>,
    pub seed: u64,
    /// Inject no instrument errors (all zero).
    pub zero_errors: bool,
    /// The injected instrument errors as a TOML table `state = value` (states not named are
    /// zero). The prior's draw is made all the same, so the noise is the seed's either way.
    pub errors_toml: Option<&'a str>,
    /// Add the sensor noise (the scenario's noise model).
    pub noise: bool,
}

/// A simulated data set.
pub struct Simulation {
    /// The calibration's profile (a designed slew designed), and its covariance analysis.
    pub prepared: PreparedCalibration,
    /// The IMU record, the fixes and the zero-velocity updates.
    pub data: RecordedData,
    /// The static intervals of the zero-velocity updates (a rate table's), in time order.
    pub static_intervals: Vec<StaticInterval>,
    /// How the record was simulated.
    pub options: SimOptions,
    /// The injected errors (what `truth.json` holds).
    pub truth: Truth,
}

/// Why a simulation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The scenario, the calibration or the mission.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// [`SimulateRequest::errors_toml`].
    #[error(transparent)]
    Errors(#[from] InjectedErrorsError),
}

/// Simulate calibration `request.calibration` of `scenario` (on its `system`) for
/// `calibration.duration_s`, from run stream (seed, 0).
pub fn simulate_calibration(
    scenario: &Scenario,
    system: &System,
    request: &SimulateRequest<'_>,
) -> Result<Simulation, SimulateError> {
    let prepared =
        prepare_calibration_alone(scenario, system, request.calibration, request.mission)?;
    let mut rng = run_rng(request.seed, 0);
    // The draw is made even when the errors are given, so the noise stream is the same.
    let mut theta = draw_injected_errors(&system.model, &mut rng, request.zero_errors);
    if let Some(text) = request.errors_toml {
        theta = injected_errors_from_toml(&system.model, text)?;
    }
    let mut options = scenario.sim_options();
    options.noise = request.noise;
    let data = simulate(
        system,
        prepared.profile.as_ref(),
        scenario.calibration.duration_s,
        &theta,
        &options,
        &mut rng,
    );
    let static_intervals = match (data.zupts.is_empty(), scenario.zupt_spec()) {
        (false, Some(spec)) => {
            let times: Vec<f64> = data.zupts.iter().map(|z| z.t_s).collect();
            intervals_of(&times, spec.rate_hz)
        }
        _ => Vec::new(),
    };
    let truth = Truth::new(
        system.model.layout(),
        request.calibration,
        prepared.mission.clone(),
        request.seed,
        &options,
        &theta,
    );
    Ok(Simulation {
        prepared,
        data,
        static_intervals,
        options,
        truth,
    })
}

/// Where the zero-velocity updates of a recorded data set came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZuptSource {
    /// The fixture has none.
    None,
    /// The static intervals given.
    Given,
    /// The intervals the static detector found in the IMU record.
    Detector,
}

/// Why recorded data have no references the estimator can use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReferencesError {
    #[error(
        "static intervals need a fixture with zero-velocity updates (fixture.kind = \"rate_table\")"
    )]
    StaticWithoutZupts,
    #[error("no fixes, and no zero-velocity updates (a rate table's static intervals)")]
    NoReferences,
}

/// The zero-velocity updates of `data` on a fixture that has them: in the `given` static
/// intervals, or in those the detector finds. Recorded data with neither fixes nor
/// zero-velocity updates, or static intervals given on a fixture without zero-velocity
/// updates, are a [`ReferencesError`].
pub fn add_zero_velocity_updates(
    scenario: &Scenario,
    data: &mut RecordedData,
    given: Option<&[StaticInterval]>,
) -> Result<ZuptSource, ReferencesError> {
    let source = match (scenario.zupt_spec(), given) {
        (None, Some(_)) => return Err(ReferencesError::StaticWithoutZupts),
        (None, None) => ZuptSource::None,
        (Some(spec), given) => {
            let (intervals, source) = match given {
                Some(intervals) => (intervals.to_vec(), ZuptSource::Given),
                None => (
                    detect_static(
                        &data.imu,
                        spec.detector_window_s,
                        spec.detector_rate_limit_rad_s,
                    ),
                    ZuptSource::Detector,
                ),
            };
            data.zupts = zupts_in(&intervals, spec.rate_hz, data.imu.span_s());
            source
        }
    };
    if data.fixes.is_empty() && data.zupts.is_empty() {
        return Err(ReferencesError::NoReferences);
    }
    Ok(source)
}

/// An estimate of one calibration from recorded data.
pub struct EstimateOutcome {
    /// The calibration the platform flew.
    pub calibration: String,
    pub estimate: Estimate,
    /// What `estimate.json` holds.
    pub report: EstimateReport,
}

/// Why an estimate could not be made.
#[derive(Debug, thiserror::Error)]
pub enum EstimateRunError {
    /// The scenario, the calibration or the mission.
    #[error(transparent)]
    Study(#[from] StudyError),
    #[error(transparent)]
    Estimate(#[from] EstimateError),
}

/// Estimate the instrument errors from `data` (its references added,
/// [`add_zero_velocity_updates`]) recorded flying `calibration` (default the scenario's first;
/// a designed slew designed for `mission`), with `passes` passes over the record; the report
/// sets it beside the covariance analysis of the same calibration and says how the data were
/// read (`source`).
pub fn estimate_calibration(
    scenario: &Scenario,
    system: &System,
    data: &RecordedData,
    calibration: Option<&str>,
    mission: Option<&str>,
    source: &EstimateSource,
) -> Result<EstimateOutcome, EstimateRunError> {
    let name = calibration
        .map(str::to_string)
        .unwrap_or_else(|| scenario.study.calibrations[0].clone());
    let prepared = prepare_calibration_alone(scenario, system, &name, mission)?;
    let estimate = estimate_passes(system, prepared.profile.as_ref(), data, None, source.passes)?;
    let report = EstimateReport::new(
        system,
        &name,
        &estimate,
        &prepared.record.final_sigma(),
        data,
        source,
    );
    Ok(EstimateOutcome {
        calibration: name,
        estimate,
        report,
    })
}
