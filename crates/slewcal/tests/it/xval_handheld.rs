//! The hand-held batch fit (issue 25) against the truth of simulated records: the truth
//! simulator ([`slewcal::sim::sensor::simulate`], exact kinematics, the Earth's rate and
//! gravity) flies a random hand-held sequence with the MEMS errors and noise, and the
//! fit of imu_tk's two costs must find the injected errors within the 1σ it claims. The
//! `.calib` files are checked against imu_tk's own layout (its `save` through Eigen's
//! `operator<<`, its `load`) and a third-party reader of them.

use nalgebra::{Matrix3, Unit, Vector3};
use rayon::prelude::*;
use slewcal::filter::System;
use slewcal::fixture::HandMove;
use slewcal::handheld::batch::{fit, residuals_of, BatchError, ACCEL_STATES, GYRO_STATES};
use slewcal::handheld::imu_tk::{format_calib, from_compensation, parse_calib};
use slewcal::handheld::sequence::{random_sequence, HandheldSequence, SequenceOptions};
use slewcal::handheld::{mems_model, mems_noise, DetectorOptions, Site};
use slewcal::maneuver::BodyRotation;
use slewcal::model::earth::{Earth, Geodetic};
use slewcal::sim::instrument_noise::InstrumentNoise;
use slewcal::sim::recorded::{ImuFormat, ImuRecord};
use slewcal::sim::sensor::{draw_truth, run_rng, simulate, SimOptions};

const DEG: f64 = std::f64::consts::PI / 180.0;

pub(crate) fn site() -> Geodetic {
    Geodetic::from_degrees(45.4, 11.9, 20.0)
}

pub(crate) struct Record {
    pub(crate) imu: ImuRecord,
    /// The instrument states' truth, by name.
    pub(crate) truth: Vec<(String, f64)>,
    pub(crate) sequence: HandheldSequence,
}

impl Record {
    pub(crate) fn truth_of(&self, name: &str) -> f64 {
        self.truth.iter().find(|(n, _)| n == name).unwrap().1
    }
}

pub(crate) fn record_of(sequence: HandheldSequence, seed: u64, rate_hz: f64) -> Record {
    record_with_noise(sequence, seed, rate_hz, 1.0)
}

/// [`record_of`] with the sensors' white noise `noise_scale` times the (the same draws
/// of the errors and the noise, scaled).
pub(crate) fn record_with_noise(
    sequence: HandheldSequence,
    seed: u64,
    rate_hz: f64,
    noise_scale: f64,
) -> Record {
    let earth = Earth::default();
    let model = mems_model();
    let mut rng = run_rng(seed, 1);
    let theta = draw_truth(&model, &mut rng);
    let names = model.layout().state_names();
    let system = System {
        earth,
        fixture: Box::new(sequence.fixture(&site(), earth, 10.0, 1e-3, 20.0 * DEG / 3600.0)),
        model,
        noise: {
            let n = mems_noise();
            slewcal::model::dynamics::ProcessNoise {
                arw_rad_sqrt_s: n.arw_rad_sqrt_s * noise_scale,
                vrw_m_s_sqrt_s: n.vrw_m_s_sqrt_s * noise_scale,
            }
        },
    };
    let profile = sequence.profile(&site(), earth);
    let opts = SimOptions {
        rate_hz,
        format: ImuFormat::Rates,
        noise: true,
        instrument: InstrumentNoise::NONE,
    };
    let data = simulate(
        &system,
        &profile,
        sequence.duration_s,
        &theta,
        &opts,
        &mut rng,
    );
    let truth = names
        .iter()
        .zip(theta.iter())
        .skip(9)
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
    Record {
        imu: data.imu,
        truth,
        sequence,
    }
}

pub(crate) fn random_record(seed: u64) -> Record {
    let sequence = random_sequence(&SequenceOptions::default(), &mut run_rng(seed, 0));
    record_of(sequence, seed, 100.0)
}

pub(crate) fn batch_site() -> Site {
    Site::of(&Earth::default(), &site())
}

/// (estimate − truth)/σ of every instrument state of the fit.
fn normalized_errors(r: &Record) -> Vec<(&'static str, f64)> {
    let f = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    assert!(f.converged(), "{:?} {:?}", f.accel, f.gyro);
    eprintln!(
        "chi2 {:.2} {:.2} statics {}",
        f.accel.chi2_per_dof,
        f.gyro.chi2_per_dof,
        f.statics.len()
    );
    let sigma = f.sigma();
    f.names
        .iter()
        .enumerate()
        .filter(|(_, n)| **n != "initial_heading")
        .map(|(k, n)| (*n, (f.value[k] - r.truth_of(n)) / sigma[k]))
        .collect()
}

#[test]
fn xval_handheld_batch_fit_finds_the_injected_errors_within_3_sigma() {
    let r = random_record(1);
    let f = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    // The detector finds every dwell, one static each, inside the dwell.
    assert_eq!(f.statics.len(), 36, "{:?}", f.trials);
    let rotations = &r.sequence.rotations;
    for (k, s) in f.statics.iter().enumerate() {
        let after = if k == 0 {
            0.0
        } else {
            rotations[k - 1].start_s + rotations[k - 1].duration_s
        };
        let before = rotations.get(k).map_or(f64::INFINITY, |r| r.start_s);
        assert!(
            s.start_s >= after && s.end_s <= before,
            "static {k}: {s:?}, dwell {after}..{before}"
        );
    }
    let sigma = f.sigma();
    for (k, name) in f.names.iter().enumerate() {
        if *name == "initial_heading" {
            continue;
        }
        let e = (f.value[k] - r.truth_of(name)) / sigma[k];
        assert!(
            e.abs() < 3.0,
            "{name}: {} vs truth {} (σ {}): {e:.2}σ",
            f.value[k],
            r.truth_of(name),
            sigma[k]
        );
    }
    // The fit explains the record by its own noise.
    assert!(
        f.accel.chi2_per_dof < 1.2 && f.gyro.chi2_per_dof < 1.5,
        "{:?} {:?}",
        f.accel,
        f.gyro
    );
    // imu_tk's residuals of the fit are no worse than those of the truth.
    let truth_cal = {
        let p_a: Vec<f64> = ACCEL_STATES.iter().map(|n| r.truth_of(n)).collect();
        let p_g: Vec<f64> = GYRO_STATES[..12].iter().map(|n| r.truth_of(n)).collect();
        slewcal::handheld::HandheldCalibration::from_params(&p_a, &p_g)
    };
    let heading = f.value[21];
    let (a_truth, g_truth) = residuals_of(&r.imu, &f.statics, &batch_site(), &truth_cal, heading);
    assert!(
        f.accel_rms_m_s2 <= a_truth * 1.0001,
        "{} vs {a_truth}",
        f.accel_rms_m_s2
    );
    assert!(
        f.gyro_rms_rad <= g_truth * 1.05,
        "{} vs {g_truth}",
        f.gyro_rms_rad
    );
}

/// 50 records (the Monte Carlo): the normalized errors of the 21 states are standard
/// normal when the fit's 1σ is honest. Their NEES summed over all records is χ² with 1050
/// degrees of freedom: its 99 % interval is [935.7, 1171.8] (Wilson–Hilferty).
#[test]
fn xval_handheld_batch_covariance_is_consistent_over_50_records() {
    let errors: Vec<Vec<(&'static str, f64)>> = (100..150)
        .into_par_iter()
        .map(|seed| normalized_errors(&random_record(seed)))
        .collect();
    let nees: f64 = errors.iter().flatten().map(|(_, e)| e * e).sum();
    let dof = errors.iter().map(|e| e.len()).sum::<usize>() as f64;
    assert_eq!(dof, 1050.0);
    eprintln!("NEES {nees:.1} over {dof} degrees of freedom");
    let (lo, hi) = (935.7, 1171.8);
    let worst = errors
        .iter()
        .flatten()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .unwrap();
    assert!(
        (lo..=hi).contains(&nees),
        "NEES {nees} over {dof} dof; worst {worst:?}"
    );
}

/// A hand-held sequence of these rotations from `c0`, the hand never translating, lasting
/// `duration_s`.
pub(crate) fn still(
    c0: Matrix3<f64>,
    rotations: Vec<BodyRotation>,
    duration_s: f64,
) -> HandheldSequence {
    let moves = rotations
        .iter()
        .map(|r| HandMove {
            start_s: r.start_s,
            duration_s: r.duration_s,
            from_m: Vector3::zeros(),
            to_m: Vector3::zeros(),
        })
        .collect();
    HandheldSequence {
        c0_p_to_site: c0,
        rotations,
        moves,
        duration_s,
        smoothing_s: 0.02,
    }
}

/// A sequence of `n` orientations turning about the body axes `axes` in turn.
fn turns(n: usize, axes: &[Vector3<f64>], angle_rad: f64) -> HandheldSequence {
    let mut t = 55.0;
    let mut rotations = Vec::new();
    for k in 1..n {
        rotations.push(BodyRotation {
            axis_p: Unit::new_normalize(axes[k % axes.len()]),
            angle_rad,
            start_s: t,
            duration_s: 1.5,
        });
        t += 1.5 + 3.0;
    }
    still(Matrix3::identity(), rotations, t)
}

#[test]
fn bad_hand_held_records_are_refused_with_the_reason() {
    let opts = DetectorOptions::default();
    // Six orientations: too few statics.
    let few = record_of(
        turns(6, &[Vector3::x(), Vector3::y()], 100.0 * DEG),
        3,
        100.0,
    );
    let e = fit(&few.imu, &batch_site(), &opts).unwrap_err();
    assert!(
        matches!(e, BatchError::TooFewStatics { found: 6, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("at least 9 statics"), "{e}");
    // Twelve orientations, every turn about the body x axis: gravity stays in the y–z plane.
    let one = record_of(turns(12, &[Vector3::x()], 70.0 * DEG), 4, 100.0);
    let e = fit(&one.imu, &batch_site(), &opts).unwrap_err();
    let BatchError::OneAxis { normal, .. } = e.clone() else {
        panic!("{e}")
    };
    assert!(normal[0].abs() > 0.99, "{normal:?} {e}");
    // The record starts with a 20 s rest where 50 s are asked for.
    let mut short = turns(12, &[Vector3::x(), Vector3::y(), Vector3::z()], 100.0 * DEG);
    for r in &mut short.rotations {
        r.start_s -= 30.0;
    }
    for m in &mut short.moves {
        m.start_s -= 30.0;
    }
    short.duration_s -= 30.0;
    let rec = record_of(short, 5, 100.0);
    let e = fit(&rec.imu, &batch_site(), &opts).unwrap_err();
    assert!(matches!(e, BatchError::NoInitialRest { .. }), "{e}");
}

/// imu_tk's `save` of an accelerometer triad (Eigen's `operator<<` at the stream's default
/// six digits: every coefficient right-aligned to the widest), written out by hand, read by
/// [`parse_calib`]; and slewcal's own file read as imu_tk's `load` reads (21 numbers, matrices
/// row-major) and as a third-party loader reads it (lines 0–2, 4–6 and 8–10).
#[test]
fn xval_imu_tk_calib_layout_reads_back() {
    let imu_tk_text = "         1 -0.0023417  0.0051113\n\
                       \x20        0          1 -0.0011826\n\
                       \x20        0          0          1\n\
                       \n\
                       \x200.998213        0        0\n\
                       \x20       0  1.00412        0\n\
                       \x20       0        0 0.995117\n\
                       \n\
                       \x20 0.0341174\n\
                       -0.00893051\n\
                       \x20  0.127005\n\
                       \n";
    let t = parse_calib(imu_tk_text).unwrap();
    assert_eq!(t.misalignment[(0, 1)], -0.0023417);
    assert_eq!(t.misalignment[(1, 2)], -0.0011826);
    assert_eq!(t.misalignment[(2, 0)], 0.0);
    assert_eq!(t.scale[(1, 1)], 1.00412);
    assert_eq!(t.bias, Vector3::new(0.0341174, -0.00893051, 0.127005));

    // slewcal's files of a compensation.
    let k_a = Matrix3::new(0.01, 0.0, 0.0, 0.004, -0.008, 0.0, -0.006, 0.003, 0.012);
    let m_a = (Matrix3::identity() + k_a).try_inverse().unwrap();
    let m_g = (Matrix3::identity()
        + Matrix3::new(
            0.02, 0.01, -0.015, -0.012, 0.005, 0.007, 0.011, -0.004, -0.01,
        ))
    .try_inverse()
    .unwrap();
    let c = from_compensation(
        &m_a,
        &Vector3::new(0.1, -0.2, 0.3),
        &m_g,
        &Vector3::new(1e-3, 2e-3, -3e-3),
    );
    for triad in [c.accel, c.gyro] {
        let text = format_calib(&triad);
        // imu_tk's load: 21 numbers in order.
        let numbers: Vec<f64> = text
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(numbers.len(), 21);
        assert_eq!(&numbers[..9], triad.misalignment.transpose().as_slice());
        assert_eq!(&numbers[9..18], triad.scale.transpose().as_slice());
        assert_eq!(&numbers[18..], triad.bias.as_slice());
        // The line-based reader: blank lines 3 and 7, a bias number per line.
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 12, "{text}");
        assert!(lines[3].is_empty() && lines[7].is_empty() && lines[11].is_empty());
        let row =
            |l: &str| -> Vec<f64> { l.split_whitespace().map(|s| s.parse().unwrap()).collect() };
        for i in 0..3 {
            assert_eq!(
                row(lines[i]),
                (0..3)
                    .map(|j| triad.misalignment[(i, j)])
                    .collect::<Vec<_>>()
            );
            assert_eq!(
                row(lines[4 + i]),
                (0..3).map(|j| triad.scale[(i, j)]).collect::<Vec<_>>()
            );
            assert_eq!(row(lines[8 + i]), vec![triad.bias[i]]);
        }
        // Eigen's alignment: every cell of a matrix as wide as the widest, so every row of it
        // is as long.
        for block in [&lines[0..3], &lines[4..7], &lines[8..11]] {
            assert!(block.iter().all(|l| l.len() == block[0].len()), "{text}");
        }
        assert_eq!(parse_calib(&text).unwrap(), triad);
    }
}

/// A suggestion held on the record it was appended to: the worst state's 1σ `after` below
/// `shrink` of its 1σ before, and within `factor` of the prediction either way.
pub(crate) fn assert_suggestion_held(
    w: &slewcal::handheld::suggest::WorstState,
    after: f64,
    shrink: f64,
    factor: f64,
) {
    assert!(
        after < shrink * w.sigma
            && after / w.sigma_with_suggestion < factor
            && w.sigma_with_suggestion / after < factor,
        "{}: σ before {:.3e}, predicted {:.3e}, after {after:.3e}",
        w.name,
        w.sigma,
        w.sigma_with_suggestion
    );
}

/// The sequence of the suggestion tests: after one quarter turn about the body y axis, 14 turns
/// about z (50°) and x (±25°) only, 3 s dwells; `extra` (body axis, angle) appends one more
/// turn at the suggestion's rate and a 3 s dwell.
pub(crate) fn y_starved_sequence(extra: Option<(Vector3<f64>, f64)>) -> HandheldSequence {
    use slewcal::handheld::suggest::CANDIDATE_RATE_DEG_S;
    let rot = |axis: Vector3<f64>, rad: f64, start_s: f64, duration_s: f64| BodyRotation {
        axis_p: Unit::new_normalize(axis),
        angle_rad: rad,
        start_s,
        duration_s,
    };
    let mut t = 55.0;
    let mut rotations = vec![rot(Vector3::y(), 90.0 * DEG, t, 1.5)];
    t += 4.5;
    for k in 0..14 {
        let (axis, deg) = if k % 3 == 2 {
            (Vector3::x(), if k % 2 == 0 { 25.0 } else { -25.0 })
        } else {
            (Vector3::z(), 50.0)
        };
        rotations.push(rot(axis, deg * DEG, t, 1.5));
        t += 4.5;
    }
    if let Some((axis, angle)) = extra {
        let d = angle.to_degrees() / CANDIDATE_RATE_DEG_S;
        rotations.push(rot(axis, angle, t, d));
        t += d + 3.0;
    }
    still(Matrix3::identity(), rotations, t)
}

/// A record turned about the body z and x axes only (after one quarter turn about y) leaves
/// the gyro's y-input column (`gyro_scale_matrix_{x,y,z}y`) barely observed (each above 20 % of
/// its prior): those are the worst
/// states; the suggested orientation is reached by a turn with a body-y component, and
/// appending that turn to the record and fitting again brings their 1σ to what the suggestion
/// predicted, within a factor of 2.
#[test]
fn xval_handheld_suggestion_adds_what_the_record_lacks() {
    use slewcal::handheld::suggest::suggest;
    let r = record_of(y_starved_sequence(None), 11, 100.0);
    let f = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    let model = mems_model();
    let names = model.layout().state_names();
    let prior = model.prior_sigma();
    let prior_of = |n: &str| names.iter().position(|m| m == n).map(|i| prior[i]);
    let s = suggest(&f, &batch_site(), &prior_of).unwrap();
    for w in &s.worst {
        assert!(
            w.name.starts_with("gyro_scale_matrix_") && w.name.ends_with('y'),
            "{:?}",
            s.worst
        );
        assert!(w.fraction_of_prior > 0.2, "{w:?}");
    }
    // The turn from the last static to the suggestion, as the suggestion makes it.
    let up_last = f.up_in_body(f.statics.last().unwrap()).unwrap();
    let up = Vector3::from(s.suggested.up_in_body);
    let cross = up.cross(&up_last);
    let (axis, angle) = (cross.normalize(), cross.norm().atan2(up_last.dot(&up)));
    assert!(axis.y.abs() > 0.3, "{:?}: turn about {axis}", s.suggested);
    let r2 = record_of(y_starved_sequence(Some((axis, angle))), 11, 100.0);
    let f2 = fit(&r2.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    assert_eq!(f2.statics.len(), f.statics.len() + 1);
    let sigma2 = f2.sigma();
    for w in &s.worst {
        let k = f2.names.iter().position(|n| *n == w.name).unwrap();
        assert_suggestion_held(w, sigma2[k], 0.1, 2.0);
    }
}

/// `slewcal design` on the example scenario predicts the batch fit's 1σ in its information
/// form; flying the designed orientations (the shortest turn to each at the design's 100 °/s,
/// dwells of 3 s as the design's statics) in the truth simulator and fitting the record gives
/// every state's 1σ within a factor of 1.5 of the prediction. (Here the design puts body axes
/// exactly vertical: before the levelling had no Euler angles, its gimbal lock at pitch ±90°
/// gave `gyro_scale_matrix_zz` a 1σ four times too small.)
#[test]
fn xval_handheld_design_predicts_the_fit_of_its_record() {
    use slewcal::handheld::suggest::CANDIDATE_RATE_DEG_S;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/handheld.toml");
    let scenario = slewcal::scenario::Scenario::from_file(std::path::Path::new(path)).unwrap();
    let design = slewcal::study::handheld_design::design_handheld(&scenario).unwrap();
    let ups: Vec<Vector3<f64>> = design
        .orientations
        .iter()
        .map(|o| Vector3::from(o.up_in_body))
        .collect();
    let mut t = 55.0;
    let mut rotations = Vec::new();
    for pair in ups.windows(2) {
        let (last, up) = (pair[0], pair[1]);
        let cross = up.cross(&last);
        let axis = if cross.norm() > 1e-9 {
            cross
        } else {
            last.cross(&if last.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            })
        };
        let angle = cross.norm().atan2(last.dot(&up));
        let duration_s = angle.to_degrees() / CANDIDATE_RATE_DEG_S;
        rotations.push(BodyRotation {
            axis_p: Unit::new_normalize(axis),
            angle_rad: angle,
            start_s: t,
            duration_s,
        });
        t += duration_s + design.static_samples as f64 / 100.0;
    }
    let sequence = still(scenario.handheld.sequence().c0_p_to_site, rotations, t);
    // The designed sequence starts where the plan does: the first static's up is the design's.
    let up0 = sequence.c0_p_to_site.transpose() * Vector3::new(0.0, 0.0, -1.0);
    assert!((up0 - ups[0]).norm() < 1e-12);
    let r = record_of(sequence, 21, 100.0);
    let f = fit(&r.imu, &batch_site(), &DetectorOptions::default()).unwrap();
    assert_eq!(f.statics.len(), ups.len());
    for (k, st) in f.statics.iter().enumerate() {
        let v = f.up_in_body(st).unwrap();
        assert!(
            (v - ups[k]).norm() < 0.01,
            "static {k}: up {v} where the design has {}",
            ups[k]
        );
    }
    let sigma = f.sigma();
    for s in &design.states {
        let k = f.names.iter().position(|n| *n == s.name).unwrap();
        let ratio = sigma[k] / s.designed_sigma;
        // Never more than 1.5× worse than promised (the record's statics are shorter than the
        // design's by the detector's half windows: about 1.2×).
        assert!(
            ratio < 1.5,
            "{}: fitted {:.3e}, designed {:.3e}",
            s.name,
            sigma[k],
            s.designed_sigma
        );
        assert!(
            ratio > 1.0 / 1.5,
            "{}: fitted {:.3e}, designed {:.3e}",
            s.name,
            sigma[k],
            s.designed_sigma
        );
    }
}
