//! The hand-held filter (issue 25 §1, [`slewcal::handheld::filter`]) against the truth of
//! simulated records (the truth simulator flies a random hand-held sequence with the issue's
//! MEMS errors and noise, as in [`super::xval_handheld`]), and beside the batch fit of the same
//! records: the filter never sees the planned sequence, only the record (its start levelled on
//! the initial rest, its heading found by its gyrocompass).

use super::xval_handheld::{
    assert_suggestion_held, batch_site, random_record, record_of, y_starved_sequence, Record,
};
use nalgebra::{DVector, Vector3};
use rand::Rng;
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
    normalized_to(system, f, &|n| r.truth_of(n))
}

/// (estimate − `truth`)/σ of every instrument state.
fn normalized_to(
    system: &System,
    f: &FilterFit,
    truth: &dyn Fn(&str) -> f64,
) -> Vec<(String, f64)> {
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
                (e.theta[i] - truth(n)) / e.p_final[(i, i)].sqrt(),
            )
        })
        .collect()
}

/// The record's true instrument errors (the full layout, its navigation part zero) and its
/// true start: what a pass filtered about the truth runs from.
fn truth_and_start(system: &System, r: &Record) -> (DVector<f64>, slewcal::maneuver::Stabilized) {
    use slewcal::maneuver::AttitudeProfile;
    let names = system.model.layout().state_names();
    let mut theta = DVector::zeros(names.len());
    for (i, n) in names.iter().enumerate().skip(9) {
        theta[i] = r.truth_of(n);
    }
    let truth = r
        .sequence
        .profile(&super::xval_handheld::site(), system.earth);
    let start = slewcal::maneuver::Stabilized {
        c_p_to_i: truth.sample(r.imu.span_s().0).c_p_to_i,
    };
    (theta, start)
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
/// the 21 instrument states of each, summed, inside the 99 % interval of χ²(1050) (937.4
/// measured, the gyro scale terms' mean z² 0.64–1.05: a little conservative; 982.5 before the
/// start's prior and the rests of `handheld::filter`, 1461 while the filter updated its heading
/// on information that is not there, and 1401 before the covariance steps read their mean
/// inputs); beside it,
/// how far the two methods are apart on each record, `|f − b| / max(σ_f, σ_b)` (printed: the
/// issue's 0.2σ does not hold, see the closing note; the two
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
                worst = worst.max((f.estimate.theta[i] - b.value[k]).abs() / sb[k].max(sf));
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
         the largest per record in the larger 1σ: median {:.2}, max {:.2}",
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
/// the larger of their two 1σ, and whether the passes converged.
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
/// predicted (1.4 % measured).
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
    let text = include_str!("../../../../examples/handheld.toml").replace(
        "attitude_rad = [0.03, 0.03, 1.0]",
        "attitude_rad = [0.001, 0.001, 0.001]",
    );
    let system = Scenario::from_toml_str(&text).unwrap().system().unwrap();
    let r = random_record(133);
    let names = system.model.layout().state_names();
    let (theta, start) = truth_and_start(&system, &r);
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

/// How a record's triads count (issue 25 §1, "raw counts"): axis i of a triad of nominal
/// scale `s` (per count) counts `o + Δo_i + ũ_i / (c_i s)`, rounded to an integer, and is read
/// back through the nominal `s (count − o)` ([`slewcal::sim::samples::CountsScale`]), so
/// that the reading is `ũ_i / c_i + s Δo_i` with a quantization of `s`.
struct Counts {
    /// rad/s per count, and the true scales over it per axis.
    gyro_scale: f64,
    gyro_c: Vector3<f64>,
    /// The true offsets less the nominal one per axis (counts).
    gyro_offset_error: Vector3<f64>,
    accel_scale: f64,
    accel_c: Vector3<f64>,
    accel_offset_error: Vector3<f64>,
}

impl Counts {
    /// Scales 3 % and offsets 40 counts off at most, per axis, at 1e-3 rad/s and 1e-3 m/s²
    /// per count (an MPU-6050's ±2000 °/s range counts 1.06e-3 rad/s).
    fn draw(seed: u64) -> Self {
        let mut rng = slewcal::sim::sensor::run_rng(seed, 7);
        let mut v = |half: f64| Vector3::from_fn(|_, _| rng.gen_range(-half..half));
        Self {
            gyro_scale: 1e-3,
            gyro_c: Vector3::repeat(1.0) + v(0.03),
            gyro_offset_error: v(40.0),
            accel_scale: 1e-3,
            accel_c: Vector3::repeat(1.0) + v(0.03),
            accel_offset_error: v(40.0),
        }
    }

    /// The record as read from its counts (the nominal offset 32768 cancels).
    fn read(&self, r: &Record) -> Record {
        let triad = |u: &Vector3<f64>, s: f64, c: &Vector3<f64>, o: &Vector3<f64>| {
            Vector3::from_fn(|i, _| s * (o[i] + u[i] / (c[i] * s)).round())
        };
        let mut imu = r.imu.clone();
        for w in &mut imu.gyro {
            *w = triad(w, self.gyro_scale, &self.gyro_c, &self.gyro_offset_error);
        }
        for f in &mut imu.accel {
            *f = triad(f, self.accel_scale, &self.accel_c, &self.accel_offset_error);
        }
        Record {
            imu,
            truth: r
                .truth
                .iter()
                .map(|(n, v)| (n.clone(), self.seen(n, *v)))
                .collect(),
            sequence: r.sequence.clone(),
        }
    }

    /// The true value of state `name` seen through the counts: the reading
    /// `D ((I + δK) u + b) + s Δo` with `D = diag(1/c_i)` is the model's with
    /// `I + δK' = D (I + δK)` (row i divided by c_i, so the lower triangle stays) and
    /// `b' = D b + s Δo`.
    fn seen(&self, name: &str, value: f64) -> f64 {
        let (s, c, o) = if name.starts_with("gyro") {
            (self.gyro_scale, &self.gyro_c, &self.gyro_offset_error)
        } else {
            (self.accel_scale, &self.accel_c, &self.accel_offset_error)
        };
        let axis = |ch: char| (ch as usize) - ('x' as usize);
        let tail: Vec<char> = name.rsplit('_').next().unwrap().chars().collect();
        let row = axis(tail[0]);
        if name.contains("bias") {
            value / c[row] + s * o[row]
        } else if tail[0] == tail[1] {
            (1.0 + value) / c[row] - 1.0
        } else {
            value / c[row]
        }
    }
}

/// The example's scenario with its prior widened to hold the errors of raw counts (0.05 rad/s
/// and 0.05 m/s² biases, 5 % scale factors).
fn system_for_counts() -> System {
    let float = toml::Value::Float;
    let array = |v: &[f64]| toml::Value::Array(v.iter().map(|x| float(*x)).collect());
    let m = 0.017453;
    Scenario::from_toml_str(include_str!("../../../../examples/handheld.toml"))
        .unwrap()
        .with_keys(&[
            ("prior.gyro_bias_rad_s".into(), float(0.05)),
            ("prior.accel_bias_m_s2".into(), float(0.05)),
            (
                "prior.gyro_scale_matrix".into(),
                array(&[0.05, m, m, m, 0.05, m, m, m, 0.05]),
            ),
            (
                "prior.accel_scale_matrix".into(),
                array(&[0.05, m, m, 0.05, m, 0.05]),
            ),
        ])
        .unwrap()
        .system()
        .unwrap()
}

/// The check in raw counts: 50 records (seeds 100–149), each counted with its own
/// scales (up to 3 % off per axis) and offsets (up to 40 counts, 0.04 rad/s and 0.04 m/s²),
/// read through the nominal conversion and filtered from θ̂ = 0 under the widened prior.
/// Every record's passes converge, every state of every record is within 4σ of the truth seen
/// through its counts (1050 normal draws: |z| > 4 has a chance of 7e-2), and the NEES over the
/// 1050 states is inside the 99 % interval of χ²(1050). The counts' quantization (1e-3 rad/s,
/// a σ of 2.9e-4 rad/s per sample beside the ARW's 8.7e-4) is not in the scenario's noise.
#[test]
fn xval_handheld_filter_in_raw_counts_is_consistent_over_50_records() {
    let system = system_for_counts();
    // Per record: each state's normalized error, whether it converged, its passes.
    type CountsOutcome = (Vec<(String, f64)>, bool, usize);
    let out: Vec<CountsOutcome> = (100..150u64)
        .into_par_iter()
        .map(|seed| {
            let r = Counts::draw(seed).read(&random_record(seed));
            let f = filter_of(&system, &r, 0.0);
            (normalized(&system, &f, &r), f.converged, f.passes.len())
        })
        .collect();
    let nees: f64 = out.iter().flat_map(|o| &o.0).map(|(_, z)| z * z).sum();
    let worst = out
        .iter()
        .flat_map(|o| &o.0)
        .map(|(_, z)| z.abs())
        .fold(0.0, f64::max);
    let passes: Vec<usize> = out.iter().map(|o| o.2).collect();
    let per: Vec<(u64, f64)> = out
        .iter()
        .enumerate()
        .map(|(k, o)| (100 + k as u64, o.0.iter().map(|(_, z)| z * z).sum()))
        .collect();
    eprintln!("NEES per record: {per:.1?}");
    eprintln!(
        "raw counts: NEES {nees:.1} over 1050; largest |z| {worst:.2}; passes {:?}",
        passes
    );
    for (k, (n, _)) in out[0].0.iter().enumerate() {
        let m: f64 = out.iter().map(|o| o.0[k].1 * o.0[k].1).sum::<f64>() / 50.0;
        eprintln!("  {n}: mean z² {m:.2}");
    }
    assert_eq!(out.iter().filter(|o| o.1).count(), 50, "{passes:?}");
    assert!(worst < 4.0, "largest |z| {worst}");
    assert!((935.7..=1171.8).contains(&nees), "NEES {nees}");
}

/// The filter's model alone under the prior of raw counts ([`system_for_counts`]): 50 records
/// (seeds 100–149) in physical units, each filtered in one iterated pass about its truth from
/// its true start, so that neither the start, nor the linearization point, nor the gyrocompass
/// plays a part. The NEES over the 1050 states is inside the 99 % interval of χ²(1050) (976.8
/// measured). It was 3035.5 before the two changes it pins: F's instrument columns read each
/// static's mean input (`sim::estimate::RestReading`; without it 3373.0: the readings' white
/// noise times a scale-factor error of 5 % read as information), and the iterated pass carries
/// its heading mean instead of turning the navigation by it (without it 1617.2: the heading
/// followed ε̂'s wander along the vertical gyro bias in the initial rest).
#[test]
fn xval_handheld_filter_model_about_the_truth_under_a_wide_prior_is_consistent() {
    use slewcal::handheld::filter::rest_readings;
    let system = system_for_counts();
    let names = system.model.layout().state_names();
    let p0 = slewcal::filter::prior_covariance(&system);
    let nees: Vec<f64> = (100..150u64)
        .into_par_iter()
        .map(|seed| {
            let r = random_record(seed);
            let (theta, start) = truth_and_start(&system, &r);
            let (data, statics) = data_of(&r);
            let e = slewcal::sim::estimate::estimate_pass_from(
                &system,
                &start,
                &data,
                Some(&theta),
                slewcal::sim::estimate::PassStart {
                    p0: &p0,
                    rests: &rest_readings(&data, &statics),
                },
                EstimateOptions::passes(1)
                    .with_covariance_step_s(0.1)
                    .with_heading_considered(),
                &go_on,
            )
            .unwrap();
            (9..names.len())
                .map(|i| (e.theta[i] - theta[i]).powi(2) / e.p_final[(i, i)])
                .sum()
        })
        .collect();
    let total: f64 = nees.iter().sum();
    eprintln!("about the truth, the prior of raw counts: NEES {total:.1} over 1050");
    assert!((935.7..=1171.8).contains(&total), "NEES {total}");
}

/// The "filter and batch fit agree within 0.2σ", read where it can hold: without the
/// noise. On the record (seed 1) the two differ by up to 2.8σ, as two estimators of
/// different information must (imu_tk's accelerometer cost reads only the magnitude of
/// gravity, its gyro cost only the gravity direction after each turn; the filter reads every
/// ZUPT's velocity): that difference is noise. The same record with its sensors' white noise
/// 1000 times smaller (so that the detector's thresholds and the batch fit's weights stay
/// defined) leaves only what the two methods make of the same motion. There both are within
/// 0.2σ of the truth on every term and within 0.2σ of each other, σ the filter's 1σ at the
/// issue's noise (the scenario's, which the filter's P is computed with).
#[test]
fn xval_handheld_filter_and_batch_fit_agree_on_a_record_without_noise() {
    use slewcal::handheld::sequence::{random_sequence, SequenceOptions};
    use slewcal::sim::sensor::run_rng;
    let system = system();
    let sequence = random_sequence(&SequenceOptions::default(), &mut run_rng(1, 0));
    let r = super::xval_handheld::record_with_noise(sequence, 1, 100.0, 1e-3);
    let f = filter_of(&system, &r, 0.0);
    assert!(f.converged, "{:?}", f.passes);
    let b = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    assert!(b.converged());
    let names = system.model.layout().state_names();
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for (k, n) in b.names.iter().enumerate().take(21) {
        let i = names.iter().position(|m| m == n).unwrap();
        let sf = f.estimate.p_final[(i, i)].sqrt();
        let t = r.truth_of(n);
        let (zf, zb, zfb) = (
            (f.estimate.theta[i] - t) / sf,
            (b.value[k] - t) / sf,
            (f.estimate.theta[i] - b.value[k]) / sf,
        );
        eprintln!(
            "{n}: filter − truth {zf:+.3}σ, batch − truth {zb:+.3}σ, filter − batch {zfb:+.3}σ"
        );
        worst = (
            worst.0.max(zf.abs()),
            worst.1.max(zb.abs()),
            worst.2.max(zfb.abs()),
        );
    }
    eprintln!(
        "largest: filter − truth {:.3}σ, batch − truth {:.3}σ, filter − batch {:.3}σ",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 < 0.2 && worst.1 < 0.2 && worst.2 < 0.2, "{worst:?}");
}
