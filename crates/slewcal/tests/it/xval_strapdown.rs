//! Strapdown navigation from recorded readings against the true centrifuge motion (MODEL.md
//! "Centrifuge fixture"; `slewcal::sim::estimate`): with zero instrument errors and zero noise, the
//! navigation of a simulated 30 s, 100 Hz record follows the true position to far below the
//! 1 mm fix noise over the whole run, without any fix — in both recorded forms (rates and
//! increments), for a smooth slew and for the dwell's ideal (known) jumps.

use nalgebra::DVector;
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::navigate_recorded;
use slewcal::sim::recorded::ImuFormat;
use slewcal::sim::sensor::{run_rng, simulate, SimOptions};

fn worst_position_error(calibration: &str, format: ImuFormat) -> f64 {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let missions = if Scenario::is_designed(calibration) {
        slewcal::study::run_missions(&scenario, &system).unwrap().1
    } else {
        Vec::new()
    };
    let profile = slewcal::study::prepare::prepare_calibration(
        &scenario,
        &system,
        calibration,
        None,
        &missions,
    )
    .unwrap()
    .profile;
    let n = system.model.layout().dim();
    let zero = DVector::zeros(n);
    let opts = SimOptions {
        rate_hz: 100.0,
        format,
        noise: false,
        instrument: slewcal::sim::instrument_noise::InstrumentNoise::NONE,
    };
    let data = simulate(
        &system,
        profile.as_ref(),
        30.0,
        &zero,
        &opts,
        &mut run_rng(1, 0),
    );
    let start = system.reference_state(profile.as_ref(), 0.0);
    let states = navigate_recorded(&system, profile.as_ref(), &data.imu, &zero, start);
    assert_eq!(states.len(), data.imu.times_s.len());
    states
        .iter()
        .map(|(t, s)| (s.x_e - system.fixture.sample(*t).x_e).norm())
        .fold(0.0, f64::max)
}

/// The fix noise is 1 mm; the navigation error must stay below 1e-2 of it for 30 s with no fix.
const TOLERANCE_M: f64 = 1e-5;

/// Both recorded forms of `calibration` stay within the tolerance.
fn check(calibration: &str) {
    for format in [ImuFormat::Rates, ImuFormat::Increments] {
        let e = worst_position_error(calibration, format);
        eprintln!("{calibration} {format:?}: worst position error {e:.3e} m over 30 s");
        assert!(e < TOLERANCE_M, "{calibration} {format:?}: {e:e} m");
    }
}

#[test]
fn xval_strapdown_follows_the_centrifuge_baseball_stitch() {
    check("baseball_stitch");
}

#[test]
fn xval_strapdown_follows_the_centrifuge_six_position_ideal_jumps() {
    check("six_position");
}

/// A designed slew, replayed: its rate ramps between decision points (kinks off the sample
/// grid) and it turns 90° ideally at 15 s.
#[test]
fn xval_strapdown_follows_the_centrifuge_improved_optimal_slew() {
    check("improved_optimal_slew");
}
