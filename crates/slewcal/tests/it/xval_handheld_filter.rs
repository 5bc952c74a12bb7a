//! The hand-held filter (issue 25 §1, [`slewcal::handheld::filter`]) against the truth of
//! simulated records (the truth simulator flies a random hand-held sequence with the issue's
//! MEMS errors and noise, as in [`super::xval_handheld`]), and beside the batch fit of the same
//! records: the filter never sees the planned sequence, only the record (its start levelled on
//! the initial rest, its heading found by its gyrocompass).

use super::xval_handheld::{
    assert_suggestion_held, batch_site, random_record, record_of, y_starved_sequence, Record,
};
use rayon::prelude::*;
use slewcal::filter::System;
use slewcal::handheld::batch::{detect_statics, fit, residuals_of, ACCEL_STATES, GYRO_STATES};
use slewcal::handheld::filter::{estimate, FilterFit, FilterOptions};
use slewcal::handheld::{DetectorOptions, HandheldCalibration};
use slewcal::progress::go_on;
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::EstimateOptions;
use slewcal::sim::recorded::RecordedData;
use slewcal::sim::static_intervals::{zupts_in, StaticInterval};

/// The example's scenario: the MEMS prior, noise and site, the wide heading prior.
fn system() -> System {
    Scenario::from_toml_str(include_str!("../../../../examples/handheld.toml"))
        .unwrap()
        .system()
        .unwrap()
}

/// The record with ZUPTs at 10 Hz in the detector's statics.
fn data_of(r: &Record) -> (RecordedData, Vec<StaticInterval>) {
    let d = detect_statics(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    let intervals: Vec<_> = d.statics.iter().map(|s| s.interval()).collect();
    let zupts = zupts_in(&intervals, 10.0, r.imu.span_s());
    let data = RecordedData {
        imu: r.imu.clone(),
        fixes: vec![],
        zupts,
    };
    (data, intervals)
}

fn filter_of(system: &System, r: &Record, heading_rad: f64) -> FilterFit {
    let (data, statics) = data_of(r);
    estimate(
        system,
        &data,
        &statics,
        &FilterOptions {
            initial_heading_rad: heading_rad,
            estimate: EstimateOptions::passes(1).with_covariance_step_s(0.1),
            ..FilterOptions::default()
        },
        &go_on,
    )
    .unwrap()
}

/// (estimate − truth)/σ of every instrument state.
fn normalized(system: &System, f: &FilterFit, r: &Record) -> Vec<(String, f64)> {
    let e = &f.estimate;
    system
        .model
        .layout()
        .state_names()
        .iter()
        .enumerate()
        .skip(9)
        .map(|(i, n)| {
            (
                n.clone(),
                (e.theta[i] - r.truth_of(n)) / e.p_final[(i, i)].sqrt(),
            )
        })
        .collect()
}

/// The record: every state within 3σ of the truth; from three start headings the
/// passes converge to the same estimate, the gyrocompass's heading agrees with the batch
/// fit's nuisance heading within their combined 1σ twice over, and imu_tk's residuals of the
/// filter's calibration are no worse than those of the true calibration.
#[test]
fn xval_handheld_filter_finds_the_injected_errors_from_any_start_heading() {
    let system = system();
    let r = random_record(1);
    let fits: Vec<FilterFit> = [0.0, 1.5, 3.0]
        .iter()
        .map(|&h| filter_of(&system, &r, h))
        .collect();
    for f in &fits {
        assert!(f.converged, "{:?}", f.passes);
        for (n, z) in normalized(&system, f, &r) {
            assert!(z.abs() < 3.0, "{n}: {z:.2}σ");
        }
        let diff = &f.estimate.theta - &fits[0].estimate.theta;
        for i in 9..diff.len() {
            let s = f.estimate.p_final[(i, i)].sqrt();
            assert!(
                diff[i].abs() < 0.05 * s,
                "state {i}: {} σ apart",
                diff[i] / s
            );
        }
    }
    let b = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    let (hb, sb) = (b.value[21], b.sigma()[21]);
    let (hf, sf) = (
        fits[0].initial_heading_rad,
        fits[0].initial_heading_sigma_rad,
    );
    eprintln!("heading: filter {hf:.3} ± {sf:.3}, batch {hb:.3} ± {sb:.3}");
    let d = (hf - hb).sin().atan2((hf - hb).cos());
    assert!(d.abs() < 2.0 * sf.hypot(sb), "{hf} vs {hb}");
    // imu_tk's two residuals (the batch fit's costs, which it minimizes) of the filter's
    // calibration: no worse than those of the true calibration, beside the batch fit's.
    let names = system.model.layout().state_names();
    let value = |n: &str| fits[0].estimate.theta[names.iter().position(|m| m == n).unwrap()];
    let calibration = |v: &dyn Fn(&str) -> f64| {
        let p_a: Vec<f64> = ACCEL_STATES.iter().map(|n| v(n)).collect();
        let p_g: Vec<f64> = GYRO_STATES[..12].iter().map(|n| v(n)).collect();
        HandheldCalibration::from_params(&p_a, &p_g)
    };
    let site = batch_site();
    let (fa, fg) = residuals_of(&r.imu, &b.statics, &site, &calibration(&value), hf);
    let truth = |n: &str| r.truth_of(n);
    let (ta, tg) = residuals_of(&r.imu, &b.statics, &site, &calibration(&truth), hb);
    eprintln!(
        "imu_tk's residuals, |a| − |g| RMS (m/s²) and gyro angle RMS (rad): filter {fa:.4e}, \
         {fg:.4e}; batch {:.4e}, {:.4e}; true calibration {ta:.4e}, {tg:.4e}",
        b.accel_rms_m_s2, b.gyro_rms_rad
    );
    assert!(fa <= ta && fg <= tg, "filter {fa} {fg}, truth {ta} {tg}");
}

/// 50 records (seeds 100–149, those of the batch fit's Monte Carlo): the filter's NEES over
/// the 21 instrument states of each, summed, inside the 99 % interval of χ²(1050) (982.5
/// measured; 1461 while the filter updated its heading on information that is not there, see
/// `handheld::filter`, and 1401 before the covariance steps read their mean inputs); beside it,
/// how far the two methods are apart on each record in the σ of their difference
/// `√|σ_b² − σ_f²|` (printed: the 0.2σ does not hold, see the closing note; the two
/// read different information, imu_tk's accelerometer cost only the magnitude of gravity).
#[test]
fn xval_handheld_filter_covariance_is_consistent_over_50_records() {
    let system = system();
    let out: Vec<RecordOutcome> = (100..150u64)
        .into_par_iter()
        .map(|seed| {
            let r = random_record(seed);
            let f = filter_of(&system, &r, 0.0);
            let b = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
            let names = system.model.layout().state_names();
            let sb = b.sigma();
            let mut worst: f64 = 0.0;
            for (k, n) in b.names.iter().enumerate().take(21) {
                let i = names.iter().position(|m| m == n).unwrap();
                let sf = f.estimate.p_final[(i, i)].sqrt();
                let sd = (sb[k] * sb[k] - sf * sf).abs().sqrt();
                worst = worst.max((f.estimate.theta[i] - b.value[k]).abs() / sd);
            }
            (normalized(&system, &f, &r), worst, f.converged)
        })
        .collect();
    let nees: f64 = out.iter().flat_map(|o| &o.0).map(|(_, z)| z * z).sum();
    let mut per: Vec<(u64, f64)> = out
        .iter()
        .enumerate()
        .map(|(k, o)| (100 + k as u64, o.0.iter().map(|(_, z)| z * z).sum()))
        .collect();
    per.sort_by(|a, b| b.1.total_cmp(&a.1));
    eprintln!(
        "the largest NEES (seed, NEES over 21 states): {:?}",
        &per[..10]
    );
    let dof = out.iter().map(|o| o.0.len()).sum::<usize>() as f64;
    assert_eq!(dof, 1050.0);
    let converged = out.iter().filter(|o| o.2).count();
    let apart: Vec<f64> = out.iter().map(|o| o.1).collect();
    eprintln!(
        "filter NEES {nees:.1} over {dof} dof; {converged} of 50 converged; filter − batch, \
         the largest per record in σ of the difference: median {:.2}, max {:.2}",
        median(&apart),
        apart.iter().cloned().fold(0.0, f64::max)
    );
    for (k, (n, _)) in out[0].0.iter().enumerate() {
        let m: f64 = out.iter().map(|o| o.0[k].1 * o.0[k].1).sum::<f64>() / 50.0;
        eprintln!("  {n}: mean z² {m:.2}");
    }
    assert_eq!(converged, 50);
    assert!((935.7..=1171.8).contains(&nees), "NEES {nees}");
}

/// Per record: each state's (estimate − truth)/σ, the largest filter − batch difference in
/// the σ of the difference, and whether the passes converged.
type RecordOutcome = (Vec<(String, f64)>, f64, bool);

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The filter's suggestion (`handheld::suggest::suggest_from_filter`) on the record of the
/// batch fit's suggestion test: after a quarter turn about the body y axis that puts body x up,
/// turns about z and x only, so every later static reads `+g` on x and nothing on y and z. Its
/// worst observed are the three accelerometer biases (the batch fit's are the gyro's y-input
/// column: it reads each rotation from the gravity of the static before it, and so loses the
/// part of the one y turn's error about the vertical, which the filter carries across the turns
/// and sees as tilt later). The suggested orientation puts body x down (a reading of the
/// opposite sign on x), and appending the turn to it (the truth simulator flies it) and
/// running the filter again brings the three biases' 1σ to within 10 % of what the suggestion
/// predicted (1.5 % measured).
#[test]
fn xval_handheld_filter_suggestion_adds_what_the_record_lacks() {
    use slewcal::handheld::suggest::{suggest_from_filter, FilterPiece};
    let system = system();
    let scenario =
        Scenario::from_toml_str(include_str!("../../../../examples/handheld.toml")).unwrap();
    let h = &scenario.handheld;
    let piece = FilterPiece {
        site: scenario.site_geodetic(),
        zupt_rate_hz: 10.0,
        zupt_sigma_m_s: h.zupt_sigma_m_s,
        static_rate_limit_rad_s: h.static_rate_limit_rad_s,
        smoothing_s: 0.02,
        step_s: 0.1,
    };
    let with_fixture = |fixture| {
        let mut s = scenario.system().ok()?;
        s.fixture = fixture;
        Some(s)
    };
    let r = record_of(y_starved_sequence(None), 11, 100.0);
    let f = filter_of(&system, &r, 0.0);
    assert!(f.converged, "{:?}", f.passes);
    let (_, statics) = data_of(&r);
    let s = suggest_from_filter(&system, &with_fixture, &f, &statics, &piece).unwrap();
    let mut worst: Vec<&str> = s.worst.iter().map(|w| w.name.as_str()).collect();
    worst.sort_unstable();
    assert_eq!(
        worst,
        ["accel_bias_x", "accel_bias_y", "accel_bias_z"],
        "{:?}",
        s.worst
    );
    assert!(s.suggested.up_in_body[0] < -0.5, "{:?}", s.suggested);
    // The turn from the attitude at the record's end to the suggestion, as the suggestion
    // makes it (the end's up from the filter's navigation).
    let c_p_to_s = piece.site.c_ned_to_ecef().transpose()
        * f.estimate
            .nav_final
            .q_p_to_e
            .to_rotation_matrix()
            .into_inner();
    let up_last = c_p_to_s.transpose() * nalgebra::Vector3::new(0.0, 0.0, -1.0);
    let up = nalgebra::Vector3::from(s.suggested.up_in_body);
    let cross = up.cross(&up_last);
    let (axis, angle) = (cross.normalize(), cross.norm().atan2(up_last.dot(&up)));
    let r2 = record_of(y_starved_sequence(Some((axis, angle))), 11, 100.0);
    let f2 = filter_of(&system, &r2, 0.0);
    assert_eq!(data_of(&r2).1.len(), statics.len() + 1);
    let names = system.model.layout().state_names();
    for w in &s.worst {
        let k = names.iter().position(|n| *n == w.name).unwrap();
        let after = f2.estimate.p_final[(k, k)].sqrt();
        eprintln!(
            "{}: σ before {:.3e}, predicted {:.3e}, after {after:.3e}",
            w.name, w.sigma, w.sigma_with_suggestion
        );
        assert_suggestion_held(w, after, 1.0, 1.1);
    }
}

/// The covariance steps of 0.1 s that the estimator gathers from the sample intervals
/// (`sim::estimate::window`) against the exact discretization, one step per sample interval,
/// on a MEMS hand-held record (seed 133, filtered about its truth from its true start, with a
/// level and heading prior of 1 mrad, so that nothing but the covariance differs): every
/// instrument state's 1σ within 2 % and the NEES of both below 42.8 (χ²(21), 99.9 %). With the
/// step's kinematics read at one sample of its midpoint — the gyro's white noise there,
/// 9e-4 rad/s, ten times the Earth rate, standing for the rate of the whole step — the gyro
/// terms looked observed at rest: NEES 1155.3, against 21.0 with one step per sample and 20.5
/// with the step's mean inputs.
#[test]
fn xval_covariance_steps_of_a_mems_record_agree_with_one_step_per_sample() {
    use slewcal::maneuver::AttitudeProfile;
    let text = include_str!("../../../../examples/handheld.toml").replace(
        "attitude_rad = [0.03, 0.03, 1.0]",
        "attitude_rad = [0.001, 0.001, 0.001]",
    );
    let system = Scenario::from_toml_str(&text).unwrap().system().unwrap();
    let r = random_record(133);
    let names = system.model.layout().state_names();
    let mut theta = nalgebra::DVector::zeros(names.len());
    for (i, n) in names.iter().enumerate().skip(9) {
        theta[i] = r.truth_of(n);
    }
    let truth = r
        .sequence
        .profile(&super::xval_handheld::site(), system.earth);
    let t0 = r.imu.span_s().0;
    let start = slewcal::maneuver::Stabilized {
        c_p_to_i: truth.sample(t0).c_p_to_i,
    };
    let (data, _) = data_of(&r);
    let run = |step_s: f64| {
        slewcal::sim::estimate::estimate_pass_about(
            &system,
            &start,
            &data,
            &theta,
            EstimateOptions::passes(1).with_covariance_step_s(step_s),
            &go_on,
        )
        .unwrap()
    };
    let (windowed, exact) = (run(0.1), run(0.0));
    let nees = |e: &slewcal::sim::estimate::Estimate| -> f64 {
        (9..names.len())
            .map(|i| (e.theta[i] - theta[i]).powi(2) / e.p_final[(i, i)])
            .sum()
    };
    eprintln!(
        "NEES: 0.1 s steps {:.1}, one step per sample {:.1}",
        nees(&windowed),
        nees(&exact)
    );
    for (i, name) in names.iter().enumerate().skip(9) {
        let (a, b) = (
            windowed.p_final[(i, i)].sqrt(),
            exact.p_final[(i, i)].sqrt(),
        );
        assert!((a / b - 1.0).abs() < 0.02, "{name}: {a:.4e} vs {b:.4e}");
    }
    assert!(nees(&windowed) < 42.8 && nees(&exact) < 42.8);
}
