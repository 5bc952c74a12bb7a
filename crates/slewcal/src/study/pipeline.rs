//! The truth simulator's data set of one calibration, and the estimate from recorded data, as
//! whole steps for the front ends (the command line's `simulate` and `estimate`, the Python
//! package): what they do between reading their inputs and writing their outputs. No
//! equations; the pieces are [`crate::sim::sensor`], [`crate::sim::static_intervals`],
//! [`crate::sim::estimate`] and [`crate::study::prepare`] (hence here, on the study's floor,
//! above `sim`). The `_with_progress` forms tell a callback after every unit of the long part
//! (a block of simulated samples, a measurement update of the estimate's filter) and stop at
//! its `Break` with [`StudyError::Cancelled`] ([`crate::progress`]).

use crate::filter::{FilterError, System};
use crate::progress::{go_on, ControlFlow};
use crate::scenario::Scenario;
use crate::sim::estimate::{estimate_passes_with_progress, Estimate, EstimateError};
use crate::sim::files::{
    draw_injected_errors, injected_errors_from_toml, EstimateReport, EstimateSource, FittedMission,
    InjectedErrorsError, Truth,
};
use crate::sim::recorded::RecordedData;
use crate::sim::sensor::{run_rng, simulate_with_progress, SimOptions};
use crate::sim::static_intervals::{detect_static, intervals_of, zupts_in, StaticInterval};
use crate::study::missions::run_missions;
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
    /// The scenario, the calibration or the mission; or the progress callback stopped the
    /// simulation ([`StudyError::Cancelled`]).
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
    simulate_calibration_with_progress(scenario, system, request, &go_on)
}

/// How many units [`simulate_calibration_with_progress`] reports: one per
/// [`crate::sim::sensor::SIMULATE_UNIT_SAMPLES`] IMU samples of the record, the last block
/// counted even when shorter ([`crate::sim::sensor::simulate_units`]).
pub fn simulate_units(scenario: &Scenario) -> u64 {
    crate::sim::sensor::simulate_units(scenario.calibration.duration_s, &scenario.sim_options())
}

/// [`simulate_calibration`], calling `on_unit` after every block of samples of the truth
/// simulation ([`simulate_units`] calls; the covariance run and a designed slew's design that
/// prepare the calibration are not told); a `Break` stops it there:
/// [`StudyError::Cancelled`].
pub fn simulate_calibration_with_progress(
    scenario: &Scenario,
    system: &System,
    request: &SimulateRequest<'_>,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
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
    let data = simulate_with_progress(
        system,
        prepared.profile.as_ref(),
        scenario.calibration.duration_s,
        &theta,
        &options,
        &mut rng,
        on_unit,
    )
    .map_err(|_| StudyError::Cancelled)?;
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
    /// The scenario, the calibration or the mission; or the progress callback stopped the
    /// estimate ([`StudyError::Cancelled`]).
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
    estimate_calibration_with_progress(scenario, system, data, calibration, mission, source, &go_on)
}

/// [`estimate_calibration`], calling `on_unit` after every measurement update of every
/// filter pass ([`crate::sim::estimate::estimate_units`] of `data` and `source.passes`; the
/// covariance run and a designed slew's design that prepare the calibration are not told); a
/// `Break` stops it there: [`StudyError::Cancelled`].
pub fn estimate_calibration_with_progress(
    scenario: &Scenario,
    system: &System,
    data: &RecordedData,
    calibration: Option<&str>,
    mission: Option<&str>,
    source: &EstimateSource,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<EstimateOutcome, EstimateRunError> {
    let name = calibration
        .map(str::to_string)
        .unwrap_or_else(|| scenario.study.calibrations[0].clone());
    let prepared = prepare_calibration_alone(scenario, system, &name, mission)?;
    let estimate = estimate_passes_with_progress(
        system,
        prepared.profile.as_ref(),
        data,
        None,
        crate::sim::estimate::EstimateOptions::passes(source.passes)
            .with_pass_prior(source.pass_prior)
            .with_covariance_step_s(scenario.calibration.step_s),
        on_unit,
    )
    .map_err(|e| match e {
        EstimateError::Filter(FilterError::Cancelled) => StudyError::Cancelled.into(),
        e => EstimateRunError::Estimate(e),
    })?;
    let mut report = EstimateReport::new(
        system,
        &name,
        &estimate,
        &prepared.record.final_sigma(),
        data,
        source,
    );
    report.missions = fitted_missions(scenario, system, &estimate, &prepared)?;
    Ok(EstimateOutcome {
        calibration: name,
        estimate,
        report,
    })
}

/// Why a hand-held estimate could not be made.
#[derive(Debug, thiserror::Error)]
pub enum HandheldEstimateError {
    /// The record: too few statics, all about one axis, no initial rest (the detector's
    /// refusals, [`crate::handheld::batch::detect_statics`]).
    #[error(transparent)]
    Record(#[from] crate::handheld::BatchError),
    #[error(transparent)]
    Filter(#[from] crate::handheld::filter::FilterRunError),
    #[error(transparent)]
    Run(#[from] EstimateRunError),
}

/// Estimate the instrument errors of a hand-held record (`[fixture] kind = "handheld"`) with the
/// filter ([`crate::handheld::filter`]): ZUPTs in the `given` static intervals (the first the
/// initial rest) or in those imu_tk's detector finds, at the scenario's ZUPT rate; at least
/// `source.passes` passes (and two). The report's "covariance analysis" 1σ is that of the
/// scenario's planned sequence (the calibration `handheld_sequence`), not of the record's
/// motion; `data`'s zero-velocity updates are replaced.
pub fn estimate_handheld(
    scenario: &Scenario,
    system: &System,
    data: &mut RecordedData,
    given: Option<&[StaticInterval]>,
    source: &EstimateSource,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<EstimateOutcome, HandheldEstimateError> {
    use crate::handheld::filter::{estimate, FilterOptions};
    use crate::handheld::suggest::{suggest_from_filter, worst_observed, FilterPiece};
    use crate::sim::files::{HandheldPass, HandheldStart, WorstObserved};
    let (statics, threshold_multiple) = match given {
        Some(g) => (g.to_vec(), None),
        None => {
            let site = crate::handheld::Site::of(&scenario.earth(), &scenario.site_geodetic());
            let d = crate::handheld::batch::detect_statics(
                &data.imu,
                &site,
                &scenario.handheld.detector(),
            )?;
            (
                d.statics.iter().map(|s| s.interval()).collect(),
                Some(d.threshold_multiple),
            )
        }
    };
    data.zupts = zupts_in(&statics, scenario.handheld.zupt_rate_hz, data.imu.span_s());
    let options = FilterOptions {
        min_passes: source.passes.max(2),
        estimate: crate::sim::estimate::EstimateOptions::passes(1)
            .with_pass_prior(source.pass_prior)
            .with_covariance_step_s(scenario.calibration.step_s),
        ..FilterOptions::default()
    };
    let fit = estimate(system, data, &statics, &options, on_unit)?;
    let name = scenario.study.calibrations[0].clone();
    let prepared =
        prepare_calibration_alone(scenario, system, &name, None).map_err(EstimateRunError::from)?;
    let source = EstimateSource {
        passes: fit.passes.len(),
        ..source.clone()
    };
    let mut report = EstimateReport::new(
        system,
        &name,
        &fit.estimate,
        &prepared.record.final_sigma(),
        data,
        &source,
    );
    let f = fit.alignment.f_mean_p;
    // The worst observed, ranked as the suggestion ranks them (handheld::suggest).
    let names: Vec<String> = report.states.iter().map(|s| s.name.clone()).collect();
    let sigma =
        nalgebra::DVector::from_iterator(names.len(), report.states.iter().map(|s| s.sigma));
    let prior_of = |n: &str| {
        let s = report.states.iter().find(|s| s.name == n)?;
        (s.prior_sigma > 0.0).then_some(s.prior_sigma)
    };
    let worst: Vec<WorstObserved> = worst_observed(&names, &sigma, &prior_of)
        .into_iter()
        .map(|(k, sigma, prior_sigma)| WorstObserved {
            name: names[k].clone(),
            sigma,
            prior_sigma,
            fraction_of_prior: sigma / prior_sigma,
        })
        .collect();
    let h = &scenario.handheld;
    let piece = FilterPiece {
        site: scenario.site_geodetic(),
        zupt_rate_hz: h.zupt_rate_hz,
        zupt_sigma_m_s: h.zupt_sigma_m_s,
        static_rate_limit_rad_s: h.static_rate_limit_rad_s,
        smoothing_s: h.smoothing_s,
        step_s: scenario.calibration.step_s,
    };
    let with_fixture = |fixture| {
        let mut s = scenario.system().ok()?;
        s.fixture = fixture;
        Some(s)
    };
    let suggestion = suggest_from_filter(system, &with_fixture, &fit, &statics, &piece);
    report.handheld = Some(HandheldStart {
        threshold_multiple,
        statics,
        rest_f_p_m_s2: [f.x, f.y, f.z],
        initial_heading_rad: fit.initial_heading_rad,
        initial_heading_sigma_rad: fit.initial_heading_sigma_rad,
        passes: fit
            .passes
            .iter()
            .map(|p| HandheldPass {
                max_increment_sigma: p
                    .max_increment_sigma
                    .is_finite()
                    .then_some(p.max_increment_sigma),
                start_heading_rad: p.start_heading_rad,
                heading_correction_rad: p.compass.heading_rad,
                heading_sigma_rad: p.compass.sigma_rad,
            })
            .collect(),
        converged: fit.converged,
        worst_observed: worst,
        suggestion,
    });
    Ok(EstimateOutcome {
        calibration: name,
        estimate: fit.estimate,
        report,
    })
}

/// What the fitted instrument covariance of `estimate` leaves of the miss of every mission of
/// the scenario (per covector form), beside the covariance analysis's (`prepared`) and the
/// prior's.
fn fitted_missions(
    scenario: &Scenario,
    system: &System,
    estimate: &Estimate,
    prepared: &PreparedCalibration,
) -> Result<Vec<FittedMission>, StudyError> {
    let (_, missions) = run_missions(scenario, system)?;
    let model = &system.model;
    let p0 = crate::filter::prior_covariance(system);
    Ok(missions
        .iter()
        .flat_map(|m| {
            m.covectors.iter().map(|c| FittedMission {
                mission: m.name.clone(),
                covector: c.form,
                fitted: c.statistics(model, &estimate.p_final),
                covariance_analysis: c.statistics(model, &prepared.record.p_final),
                uncalibrated: c.statistics(model, &p0),
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::estimate::estimate_units;
    use crate::sim::recorded::ImuReadReport;
    use std::sync::atomic::{AtomicU64, Ordering};

    const STITCH: SimulateRequest<'static> = SimulateRequest {
        calibration: "baseball_stitch",
        mission: None,
        seed: 7,
        zero_errors: false,
        errors_toml: None,
        noise: true,
    };

    fn source(passes: usize) -> EstimateSource {
        EstimateSource {
            imu_file: "imu.csv".into(),
            fixes_file: "fixes.csv".into(),
            static_source: String::new(),
            passes,
            pass_prior: crate::sim::estimate::PassPrior::Once,
            max_gap_s: 0.0,
            read: ImuReadReport {
                median_interval_s: 0.01,
                gaps_bridged: 0,
                longest_gap_s: 0.0,
                duplicates_dropped: 0,
                file_format: crate::sim::recorded::SLEWCAL_CSV,
            },
            time_offset_s: 0.0,
            gravity: Scenario::default().site_gravity(),
        }
    }

    /// A callback that counts its calls and asks to stop from call `stop_at` on.
    fn counter(calls: &AtomicU64, stop_at: u64) -> impl Fn() -> ControlFlow<()> + Sync + '_ {
        move || {
            if calls.fetch_add(1, Ordering::Relaxed) + 1 >= stop_at {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        }
    }

    /// Without a break the simulation tells every block of samples once and the estimate every
    /// update of every pass once, and both give what the calls without progress give.
    #[test]
    fn prop_the_progress_counts_every_unit_and_changes_nothing() {
        let scenario = Scenario::default();
        let system = scenario.system().unwrap();
        let calls = AtomicU64::new(0);
        let sim = simulate_calibration_with_progress(
            &scenario,
            &system,
            &STITCH,
            &counter(&calls, u64::MAX),
        )
        .unwrap();
        assert_eq!(calls.swap(0, Ordering::Relaxed), simulate_units(&scenario));
        // 3001 samples of the default 30 s at 100 Hz: 30 blocks of 100 and one of 1.
        assert_eq!(simulate_units(&scenario), 31);
        let plain = simulate_calibration(&scenario, &system, &STITCH).unwrap();
        assert!(plain.data == sim.data && plain.truth == sim.truth);

        let passes = 2;
        let told = estimate_calibration_with_progress(
            &scenario,
            &system,
            &sim.data,
            Some("baseball_stitch"),
            None,
            &source(passes),
            &counter(&calls, u64::MAX),
        )
        .unwrap();
        // The default stitch's 74 fixes, in each of the two passes.
        assert_eq!(estimate_units(&sim.data, passes), 2 * 74);
        assert_eq!(calls.into_inner(), estimate_units(&sim.data, passes));
        let plain = estimate_calibration(
            &scenario,
            &system,
            &sim.data,
            Some("baseball_stitch"),
            None,
            &source(passes),
        )
        .unwrap();
        assert_eq!(
            serde_json::to_string(&plain.report).unwrap(),
            serde_json::to_string(&told.report).unwrap()
        );
    }

    /// The estimate reports what its fitted covariance leaves of every mission and covector
    /// form: on data the model fits, close to the covariance analysis of the same calibration
    /// (the same linear filter, linearized about the estimate instead of the truth), far below
    /// the prior's, whose figure is the study's own `uncalibrated` result (computed there from
    /// the prior, not from the estimate).
    #[test]
    fn prop_the_estimate_reports_each_missions_fitted_miss() {
        let scenario = Scenario::default();
        let system = scenario.system().unwrap();
        let data = simulate_calibration(&scenario, &system, &STITCH)
            .unwrap()
            .data;
        let out = estimate_calibration(
            &scenario,
            &system,
            &data,
            Some("baseball_stitch"),
            None,
            &source(1),
        )
        .unwrap();
        let study = crate::study::run_missions_study(&scenario)
            .unwrap()
            .summary();
        assert_eq!(out.report.missions.len(), 4);
        for (m, s) in out.report.missions.iter().zip(&study.missions) {
            assert_eq!(
                (m.mission.as_str(), m.covector),
                (s.name.as_str(), s.covector)
            );
            let rel = |a: f64, b: f64| (a - b).abs() / b;
            assert!(
                rel(m.uncalibrated.index_m2, s.uncalibrated.miss.index_m2) < 1e-12,
                "{} {:?}",
                m.mission,
                m.covector
            );
            assert!(
                rel(m.fitted.index_m2, m.covariance_analysis.index_m2) < 0.05,
                "{} {:?}: fitted {} vs covariance {}",
                m.mission,
                m.covector,
                m.fitted.index_m2,
                m.covariance_analysis.index_m2
            );
            assert!(m.fitted.index_m2 < 0.5 * m.uncalibrated.index_m2);
        }
    }

    /// A `Break` stops the simulation at its block and the estimate at its update (in the
    /// first pass or in a later one): no callback after it, and the caller gets `Cancelled`.
    #[test]
    fn prop_a_break_stops_the_simulation_and_the_estimate_at_their_unit() {
        let scenario = Scenario::default();
        let system = scenario.system().unwrap();
        let calls = AtomicU64::new(0);
        let e =
            simulate_calibration_with_progress(&scenario, &system, &STITCH, &counter(&calls, 5))
                .err()
                .expect("stopped");
        assert!(
            matches!(e, SimulateError::Study(StudyError::Cancelled)),
            "{e}"
        );
        assert_eq!(calls.swap(0, Ordering::Relaxed), 5);

        let data = simulate_calibration(&scenario, &system, &STITCH)
            .unwrap()
            .data;
        // At the 5th update of the first pass, and at the 3rd of the second (74 + 3).
        for stop_at in [5, 77] {
            let e = estimate_calibration_with_progress(
                &scenario,
                &system,
                &data,
                Some("baseball_stitch"),
                None,
                &source(2),
                &counter(&calls, stop_at),
            )
            .err()
            .expect("stopped");
            assert!(
                matches!(e, EstimateRunError::Study(StudyError::Cancelled)),
                "{e}"
            );
            assert_eq!(calls.swap(0, Ordering::Relaxed), stop_at);
        }
    }
}
