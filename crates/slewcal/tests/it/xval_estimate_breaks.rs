//! The estimator on perfect data across every kind of break a profile has (the analytic
//! reference: perfect instruments and no noise must give zero error). With zero instrument
//! errors and no noise, `simulate` → `estimate` must leave every fix residual below 1e-6 m
//! (1e-3 of the 1 mm fix noise) and every instrument estimate below 1e-2 of its 1σ, in both
//! recorded forms, for:
//! * an ideal switch (the attitude, so f^P, jumps): the six-position dwell, the improved slew;
//! * a flown turn, whose start and end step the body rate: the six-position dwell's and the
//!   improved slew's `switches = "flown"` (this was wrong in the rate form: readings were
//!   interpolated across the step, leaving 0.175 m residuals and a mean NIS of 29 261);
//! * a ramp's kink at every decision point: the optimal slew;
//! * rows between fixes and a start off rest: a replayed rate file.

use nalgebra::{DVector, Vector3};
use slewcal::maneuver::SwitchKind;
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::estimate;
use slewcal::sim::recorded::ImuFormat;
use slewcal::sim::sensor::{run_rng, simulate, SimOptions};
use slewcal::study::prepare::prepare_calibration_alone;

/// The largest fix residual (m) and the largest |estimate| / 1σ over the instrument states.
fn zero_error_run(scenario: &Scenario, calibration: &str, format: ImuFormat) -> (f64, f64) {
    let system = scenario.system().unwrap();
    let prepared = prepare_calibration_alone(scenario, &system, calibration, None).unwrap();
    let zero = DVector::zeros(system.model.layout().dim());
    let opts = SimOptions {
        rate_hz: 100.0,
        format,
        noise: false,
        instrument: slewcal::sim::instrument_noise::InstrumentNoise::NONE,
    };
    let data = simulate(
        &system,
        prepared.profile.as_ref(),
        scenario.calibration.duration_s,
        &zero,
        &opts,
        &mut run_rng(1, 0),
    );
    let est = estimate(&system, prepared.profile.as_ref(), &data, None).unwrap();
    assert_eq!(est.innovations.len(), data.fixes.len());
    let worst_residual = est
        .innovations
        .iter()
        .map(|f| f.z.amax())
        .fold(0.0, f64::max);
    let worst_estimate = system
        .model
        .layout()
        .instrument_range()
        .map(|i| est.theta[i].abs() / est.p_final[(i, i)].sqrt())
        .fold(0.0, f64::max);
    (worst_residual, worst_estimate)
}

fn check(label: &str, scenario: &Scenario, calibration: &str) {
    for format in [ImuFormat::Rates, ImuFormat::Increments] {
        let (r, e) = zero_error_run(scenario, calibration, format);
        eprintln!("{label} {format:?}: worst residual {r:.2e} m, worst |estimate|/σ {e:.2e}");
        assert!(r < 1e-6, "{label} {format:?}: fix residual {r:e} m");
        assert!(e < 1e-2, "{label} {format:?}: an estimate of {e:e} σ");
    }
}

fn with_switches(switches: SwitchKind) -> Scenario {
    let mut s = Scenario::default();
    s.six_position.switches = switches;
    s.improved_optimal_slew.switches = switches;
    s.study.missions = vec!["slewing".into()];
    s
}

#[test]
fn xval_zero_error_six_position_ideal_and_flown() {
    check(
        "six_position ideal",
        &with_switches(SwitchKind::Ideal),
        "six_position",
    );
    check(
        "six_position flown",
        &with_switches(SwitchKind::Flown),
        "six_position",
    );
}

#[test]
fn xval_zero_error_improved_slew_ideal_and_flown() {
    for sw in [SwitchKind::Ideal, SwitchKind::Flown] {
        check(
            &format!("improved_optimal_slew {}", sw.as_str()),
            &with_switches(sw),
            "improved_optimal_slew",
        );
    }
}

#[test]
fn xval_zero_error_optimal_slew_kinks() {
    check(
        "optimal_slew",
        &with_switches(SwitchKind::Ideal),
        "optimal_slew",
    );
}

/// A hand-written rate file: rows every 0.15 s (between the fixes, 0.4028 s apart), starting
/// off rest, with a flown reorientation across rows.
#[test]
fn xval_zero_error_replayed_rate_file() {
    let mut s = with_switches(SwitchKind::Flown);
    s.improved_optimal_slew.reorient_at_s = 12.3;
    s.replay.reorient = true;
    let rows: Vec<(f64, Vector3<f64>)> = (0..=200)
        .map(|i| {
            let t = i as f64 * 0.15;
            let a = 0.37 * t;
            (t, Vector3::new(0.5 * a.cos(), -0.3 + 0.2 * a.sin(), 0.2))
        })
        .collect();
    s.replay_rates = Some(rows);
    check("replay", &s, "replay");
}
