//! The six-position dwell as a start of the optimized slew (`design::optimized::dwell_start`)
//! against the six-position dwell run as its own calibration: two independent paths to the
//! same covariance.
//!
//! The calibration runs `maneuver::SixPosition` (an attitude held in each slot, ideal switches
//! at the slot boundaries) through the filter; the start is a `RateHistory` of the dwell's
//! rates at the knots (zero) with five ideal jumps whose rotations are read off the dwell's
//! attitudes, evaluated on the optimizer's tape. With the slots a whole number of fix
//! intervals long, the jumps fall on knots at the dwell's own switch times, so the two must
//! agree to rounding. (A start whose 180° turns were lost, as `Rotation3::from_matrix` loses
//! them, leaves the attitude unchanged at those jumps and misses by orders of magnitude.)

use slewcal::design::optimized::{dwell_start, optimize_slew, DesignMission, OptimizeSettings};
use slewcal::mission::CovectorForm;
use slewcal::scenario::calibrations::{CalibrationKind, SixPositionKind};
use slewcal::scenario::Scenario;
use slewcal::study::{run_missions, run_study};

#[test]
fn xval_six_position_start_is_the_six_position_dwell() {
    // The default centrifuge's fix interval; slots of 12 fixes, six of them.
    let fix_s = 2.0 * std::f64::consts::PI / (6.0 * 2.6);
    let dwell_s = 12.0 * fix_s;
    let mut s = Scenario::default();
    s.six_position.dwell_s = dwell_s;
    s.calibration.duration_s = 6.0 * dwell_s;
    s.study.calibrations = vec!["six_position".into()];
    s.study.missions = vec!["stabilized".into()];
    s.study.covectors = vec![CovectorForm::FixedTime];

    // The dwell as its own calibration.
    let study = run_study(&s).unwrap();
    let run = study
        .calibrations
        .iter()
        .find(|r| r.name == "six_position")
        .unwrap();
    let dwell_index_m2 = *run.index_history[0].last().unwrap();

    // The dwell as a start, evaluated once on the optimizer's tape.
    let system = s.system().unwrap();
    let config = s.filter_config();
    let knots: Vec<f64> = (0..=72).map(|k| k as f64 * fix_s).collect();
    let jumps: Vec<f64> = (1..6).map(|j| knots[12 * j]).collect();
    let profile = SixPositionKind.profile(&s, &system).unwrap();
    let start = dwell_start(
        "six_position",
        profile.as_ref(),
        &knots,
        &jumps,
        config.duration_s,
    );
    let first_turn_rad = start.rotations.as_ref().unwrap()[0].norm();
    let (_, missions) = run_missions(&s, &system).unwrap();
    let mission = DesignMission::of("stabilized", &missions[0].covectors[0], 1.0);
    let settings = OptimizeSettings {
        rate_limit_rad_s: 1.6,
        accel_limit_rad_s2: 10.0,
        knot_times_s: knots,
        reorient_times_s: jumps,
        random_starts: 0,
        seed: 1,
        max_iters: 1,
        time_rounds: 0,
    };
    let d = optimize_slew(
        &system,
        &config,
        slewcal::filter::prior_covariance(&system),
        system.fixture.c_site_to_i(),
        &[mission],
        &[start],
        &settings,
    )
    .unwrap();
    let start_index_m2 = d.starts[0].initial_objective.exp();
    let rel = (start_index_m2 - dwell_index_m2).abs() / dwell_index_m2;
    assert!(
        rel < 1e-8,
        "dwell {dwell_index_m2} m², start {start_index_m2} m² (relative {rel:e})"
    );
    // The first jump is the dwell's 180° roll.
    assert!((first_turn_rad - std::f64::consts::PI).abs() < 1e-9);
}
