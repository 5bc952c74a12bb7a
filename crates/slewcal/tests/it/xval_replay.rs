//! The `replay` calibration follows its rate file row by row (issue: it used to read the file
//! only at t = 0 and at the fixes): linear between consecutive rows, from the first row's rate,
//! with every row an integration breakpoint.
//!
//! * Against a closed form: a rate history whose legs each keep one axis n, with the rate
//!   `s(t) n` piecewise linear in between rows that are not at fix times, and zero at the
//!   ends of each leg so the axis may change there. On a leg the attitude is
//!   `C(t) = C_start exp([n×] ∫ s dt)` with the integral the trapezoid sum of the rows, exact
//!   for a linear rate; this is independent of the profile's knots and Magnus series.
//! * Against an analytic profile: the baseball stitch's rate (eq. 3.10) sampled at 100 Hz and
//!   replayed flies nearly the stitch itself, so its covariance and mission index agree with
//!   the stitch's to the interpolation error of the sampling (a replay that ramps straight
//!   between fixes misses it by a per cent).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use slewcal::maneuver::AttitudeProfile;
use slewcal::maneuver::RateHistory;
use slewcal::scenario::Scenario;

/// One leg of the closed-form history: its axis, and `(t, s)` at each row, the signed rate
/// `s` (rad/s) about the axis.
type Leg = (Vector3<f64>, Vec<(f64, f64)>);

/// The legs of the closed-form history. The first row is not at rest, and rows lie between
/// the fixes (0.4028 s apart).
fn legs() -> Vec<Leg> {
    let first = Vector3::new(0.5, -0.3, 0.2);
    vec![
        (
            first.normalize(),
            vec![(0.0, first.norm()), (0.13, 0.9), (0.31, 0.2), (0.55, 0.0)],
        ),
        (
            Vector3::z(),
            vec![(0.55, 0.0), (0.8, 1.1), (1.25, -0.4), (1.5, 0.0)],
        ),
        (
            Vector3::new(0.0, 1.0, 1.0).normalize(),
            vec![(1.5, 0.0), (1.9, 0.7), (2.07, 0.1), (2.3, 0.0)],
        ),
    ]
}

/// The rows of the rate file for [`legs`].
fn rows() -> Vec<(f64, Vector3<f64>)> {
    let mut rows: Vec<(f64, Vector3<f64>)> = Vec::new();
    for (axis, pts) in legs() {
        for (t, s) in pts {
            if rows.last().is_some_and(|r| (r.0 - t).abs() < 1e-12) {
                continue;
            }
            rows.push((t, axis * s));
        }
    }
    rows
}

/// The closed-form attitude and rate at `t` from `c0`.
fn closed_form(c0: &Matrix3<f64>, t: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let mut c = *c0;
    for (axis, pts) in legs() {
        let mut angle = 0.0;
        let mut rate = pts[0].1;
        for w in pts.windows(2) {
            let ((ta, sa), (tb, sb)) = (w[0], w[1]);
            if t <= ta {
                break;
            }
            let te = t.min(tb);
            let se = sa + (sb - sa) * (te - ta) / (tb - ta);
            angle += 0.5 * (sa + se) * (te - ta);
            rate = se;
        }
        c *= Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner();
        if t < pts.last().unwrap().0 {
            return (c, axis * rate);
        }
    }
    (c, Vector3::zeros())
}

#[test]
fn xval_replay_follows_every_row_in_closed_form() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let c0 = system.fixture.c_site_to_i();
    let replay = RateHistory::from_rows(c0, &rows(), None).unwrap();
    for i in 0..=300 {
        let t = i as f64 * 0.01;
        let (c, w) = closed_form(&c0, t);
        let s = replay.sample(t);
        let dc = (s.c_p_to_i - c).abs().max();
        let dw = (s.omega_ip_p - w).norm();
        assert!(dc < 1e-12, "t = {t}: |ΔC| = {dc:e}");
        assert!(dw < 1e-12, "t = {t}: |Δω| = {dw:e}");
    }
    // Every row is a break of the profile (so a breakpoint of the filter's grid and a segment
    // end of the estimator's interpolation).
    let breaks = replay.rate_breaks(30.0);
    for (t, _) in rows().iter().skip(1) {
        assert!(breaks.iter().any(|b| b == t), "row at {t} s is not a break");
    }
}

/// A file whose first row is not at rest starts at that rate (it used to start at rest).
#[test]
fn xval_replay_starts_at_the_first_rows_rate() {
    let c0 = Matrix3::identity();
    let w0 = Vector3::new(0.5, -0.3, 0.2);
    let moving = RateHistory::from_rows(c0, &[(0.0, w0), (1.0, w0)], None).unwrap();
    let t = 0.7;
    let expect = Rotation3::new(w0 * t).into_inner();
    assert!((moving.sample(t).c_p_to_i - expect).abs().max() < 1e-14);
    assert_eq!(moving.sample(0.0).omega_ip_p, w0);
}

/// The stitch's rate sampled every `h` seconds over the calibration, as rate-file rows.
fn sampled_stitch(scenario: &Scenario, h: f64) -> Vec<(f64, Vector3<f64>)> {
    let system = scenario.system().unwrap();
    let stitch = scenario.baseball_stitch_profile(&system);
    let n = (scenario.calibration.duration_s / h).round() as usize;
    (0..=n)
        .map(|i| {
            let t = i as f64 * h;
            (t, stitch.sample(t).omega_ip_p)
        })
        .collect()
}

#[test]
fn xval_replay_of_the_sampled_stitch_flies_the_stitch() {
    let mut scenario = Scenario::default();
    scenario.study.calibrations = vec!["baseball_stitch".into(), "replay".into()];
    scenario.replay_rates = Some(sampled_stitch(&scenario, 0.01));
    let study = slewcal::study::run_study(&scenario).unwrap();
    let (stitch, replay) = (&study.calibrations[0], &study.calibrations[1]);
    // Linear interpolation of the rate between 100 Hz rows errs by at most |ω̈| h²/8 =
    // 4ω³h²/8 ≈ 2.6e-5 rad/s, and its integral over each row interval by ~|ω̈|h³/12: the
    // attitude stays within ~1e-5 rad of the stitch's, and the covariance with it.
    let (a, b) = (stitch.record.final_sigma(), replay.record.final_sigma());
    for i in 0..a.len() {
        let rel = (a[i] - b[i]).abs() / a[i];
        assert!(
            rel < 1e-3,
            "state {i}: stitch {:e}, replay {:e}",
            a[i],
            b[i]
        );
    }
    for (m, (hs, hr)) in stitch
        .index_history
        .iter()
        .zip(&replay.index_history)
        .enumerate()
    {
        let (is, ir) = (hs.last().unwrap(), hr.last().unwrap());
        let rel = (is - ir).abs() / is;
        assert!(
            rel < 1e-3,
            "mission {m}: stitch {is:e} m², replay {ir:e} m²"
        );
    }
}
