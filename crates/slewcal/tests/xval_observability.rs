//! Observability facts of MODEL.md and thesis §6.1 that any correct implementation shows.

use slewcal::scenario::Scenario;
use slewcal::study::run_named_calibration;

const RATE_DEPENDENT_GYRO: [&str; 3] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_nonorthogonality",
];

fn rate_dependent_gyro_states(scenario: &Scenario) -> Vec<(String, usize)> {
    let system = scenario.system();
    let layout = system.model.layout();
    RATE_DEPENDENT_GYRO
        .iter()
        .flat_map(|b| ["x", "y", "z"].map(|a| format!("{b}_{a}")))
        .map(|s| {
            let i = layout.index_of(&s).unwrap();
            (s, i)
        })
        .collect()
}

/// With ω = 0 throughout, the gyro errors that multiply ω never enter the dynamics, so their
/// 1σ must stay *exactly* at the prior (thesis §6.1, Figures 6-1, 6-2, 6-4).
#[test]
fn xval_zero_rate_leaves_rate_dependent_gyro_errors_at_prior() {
    let scenario = Scenario::default();
    let system = scenario.system();
    for name in ["stabilized", "six_position"] {
        let run = run_named_calibration(&scenario, &system, name).unwrap();
        let s0 = &run.record.sigma[0];
        let sf = run.record.final_sigma();
        for (state, i) in rate_dependent_gyro_states(&scenario) {
            assert_eq!(sf[i], s0[i], "{name}: {state} moved");
            for s in &run.record.sigma {
                assert_eq!(s[i], s0[i], "{name}: {state} moved during the run");
            }
        }
        // ... while the accelerometer errors are observed (thesis §6.1).
        let i = system.model.layout().index_of("accel_bias_z").unwrap();
        assert!(sf[i] < 0.5 * s0[i], "{name}: accel_bias_z not observed");
    }
}

/// The baseball stitch excites all three body rates, so it reduces every one of the nine.
#[test]
fn xval_baseball_stitch_reduces_every_rate_dependent_gyro_error() {
    let scenario = Scenario::default();
    let system = scenario.system();
    let run = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let s0 = &run.record.sigma[0];
    let sf = run.record.final_sigma();
    for (state, i) in rate_dependent_gyro_states(&scenario) {
        // Thesis §6.1: improvements of 0.08 to 0.8 in log10; require at least 0.05.
        let improvement = (s0[i] / sf[i]).log10();
        assert!(
            improvement > 0.05,
            "{state}: log10 improvement {improvement}"
        );
    }
}

/// Thesis §6.1: the slew cannot improve accelerometer misalignment (it is a common rotation
/// with attitude, MODEL.md), while the ideal six-position dwell, whose known jumps act as an
/// attitude reference, does.
#[test]
fn xval_accel_misalignment_needs_the_ideal_dwell() {
    let scenario = Scenario::default();
    let system = scenario.system();
    let i = system
        .model
        .layout()
        .index_of("accel_misalignment_x")
        .unwrap();
    let bb = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let dwell = run_named_calibration(&scenario, &system, "six_position").unwrap();
    let prior = bb.record.sigma[0][i];
    let impr_bb = (prior / bb.record.final_sigma()[i]).log10();
    let impr_dwell = (prior / dwell.record.final_sigma()[i]).log10();
    assert!(
        impr_bb < 0.01,
        "baseball improved accel misalignment by {impr_bb}"
    );
    assert!(
        impr_dwell > 0.5,
        "dwell improved accel misalignment by only {impr_dwell}"
    );
}
