//! PSINS's own accuracy on its noise-free 19-position record (issue 23, item 3) as the
//! reference: PSINS's demo `test_system_calibration_19pos.m`, run under Octave on its own
//! noise-free simulation, leaves after its passes residuals of at most
//!
//! | states | PSINS's residual |
//! |---|---|
//! | gyro scale factors / misalignments | 0.35 ppm / 0.35″ |
//! | gyro biases | 0.002 °/h |
//! | accelerometer scale factors / misalignments | 0.4 ppm / 0.4″ |
//! | accelerometer biases | 0.5 µg |
//! | K2 | 0.6 µg/g² |
//! | lever arms | 0.05 cm |
//! | time offset | 1 µs |
//!
//! Here the same protocol (`examples/rate_table_19_position.toml`) is simulated without noise
//! on the nonlinear system, with PSINS's injected errors in slewcal's signs
//! (`examples/psins_19_position_errors.toml`) and WGS-84 normal gravity in both the truth and
//! the estimator, and estimated in three passes that restart from the last pass's estimate
//! (`PassPrior::Each`, as PSINS's passes do), once with the record's static intervals
//! (`estimate --static`) and once with the detector. Every instrument state must come within
//! PSINS's residual of the injected value. PSINS's units: g0 = 9.7803267714 m/s² (glv.g0).

use slewcal::scenario::Scenario;
use slewcal::sim::estimate::{estimate_passes, EstimateOptions, PassPrior};
use slewcal::sim::files::injected_errors_from_toml;
use slewcal::sim::recorded::ImuFormat;
use slewcal::sim::sensor::{run_rng, simulate, SimOptions};
use slewcal::sim::static_intervals::intervals_of;
use slewcal::study::pipeline::{add_zero_velocity_updates, ZuptSource};
use std::path::Path;

const G0_M_S2: f64 = 9.7803267714;
const ARCSEC_RAD: f64 = std::f64::consts::PI / (180.0 * 3600.0);
const DEG_PER_H_RAD_S: f64 = std::f64::consts::PI / (180.0 * 3600.0);

/// PSINS's residual for the state named `name` (SI, as the state), from the table above.
fn psins_bound(name: &str) -> f64 {
    let diagonal = |n: &str| {
        let axes = n.rsplit('_').next().unwrap().as_bytes();
        axes.len() == 2 && axes[0] == axes[1]
    };
    match name {
        n if n.starts_with("gyro_scale_matrix_") && diagonal(n) => 0.35e-6,
        n if n.starts_with("gyro_scale_matrix_") => 0.35 * ARCSEC_RAD,
        n if n.starts_with("gyro_bias_") => 0.002 * DEG_PER_H_RAD_S,
        n if n.starts_with("accel_scale_matrix_") && diagonal(n) => 0.4e-6,
        n if n.starts_with("accel_scale_matrix_") => 0.4 * ARCSEC_RAD,
        n if n.starts_with("accel_bias_") => 0.5e-6 * G0_M_S2,
        // µg/g²: (m/s²)/(m/s²)² = s²/m.
        n if n.starts_with("accel_quadratic_") => 0.6e-6 * G0_M_S2 / (G0_M_S2 * G0_M_S2),
        n if n.starts_with("accel_lever_arm_") => 0.05e-2,
        "gyro_accel_time_offset" => 1e-6,
        other => panic!("no PSINS residual for state {other}"),
    }
}

/// Simulate PSINS's record without noise, find its references (`given` static intervals or
/// the detector), estimate in three restarting passes; the largest `|θ̂ − θ| / bound`.
fn worst_against_psins(static_given: bool) -> (f64, String) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/rate_table_19_position.toml");
    let mut scenario = Scenario::from_file(&path).unwrap();
    // As PSINS records them: angle and velocity increments.
    scenario.sensor.format = ImuFormat::Increments;
    assert_eq!(
        scenario.earth.gravity,
        slewcal::model::gravity::GravityModel::Normal,
        "the truth and the estimator fly normal gravity"
    );
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/psins_19_position_errors.toml"),
    )
    .unwrap();
    let theta = injected_errors_from_toml(&system.model, &text).unwrap();
    let options = SimOptions {
        noise: false,
        ..scenario.sim_options()
    };
    let mut data = simulate(
        &system,
        &*profile,
        scenario.calibration.duration_s,
        &theta,
        &options,
        &mut run_rng(23, 0),
    );
    let spec = scenario.zupt_spec().unwrap();
    // The static intervals `simulate` writes (static.csv): those of the profile.
    let times: Vec<f64> = data.zupts.iter().map(|z| z.t_s).collect();
    let intervals = intervals_of(&times, spec.rate_hz);
    data.zupts.clear();
    let source = add_zero_velocity_updates(
        &scenario,
        &mut data,
        static_given.then_some(intervals.as_slice()),
    )
    .unwrap();
    assert_eq!(
        source,
        if static_given {
            ZuptSource::Given
        } else {
            ZuptSource::Detector
        }
    );
    let est = estimate_passes(
        &system,
        &*profile,
        &data,
        None,
        EstimateOptions::passes(3)
            .with_pass_prior(PassPrior::Each)
            .with_covariance_step_s(scenario.calibration.step_s),
    )
    .unwrap();
    let names = system.model.layout().state_names();
    let mut worst = (0.0, String::new());
    println!(
        "{:<28} {:>12} {:>12} {:>8}",
        "state", "|θ̂ − θ|", "PSINS bound", "ratio"
    );
    for i in system.model.layout().instrument_range() {
        let bound = psins_bound(&names[i]);
        let error = (est.theta[i] - theta[i]).abs();
        println!(
            "{:<28} {error:>12.3e} {bound:>12.3e} {:>8.3}",
            names[i],
            error / bound
        );
        if error / bound > worst.0 {
            worst = (error / bound, names[i].clone());
        }
    }
    worst
}

#[test]
fn xval_psins_accuracy_with_static_intervals() {
    let (ratio, state) = worst_against_psins(true);
    println!("--static: worst {state} at {ratio:.3} of PSINS's residual");
    assert!(ratio <= 1.0, "{state} is {ratio:.2}× PSINS's residual");
}

#[test]
fn xval_psins_accuracy_with_the_detector() {
    let (ratio, state) = worst_against_psins(false);
    println!("detector: worst {state} at {ratio:.3} of PSINS's residual");
    assert!(ratio <= 1.0, "{state} is {ratio:.2}× PSINS's residual");
}
