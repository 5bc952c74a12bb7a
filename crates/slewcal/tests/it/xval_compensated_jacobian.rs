//! The estimator's instrument columns of F (`System::f_ni_into` with the compensation's
//! `Kinematics::input_error_map`, `sim::estimate` module doc) against a central-difference
//! Jacobian of the compensation itself.
//!
//! The numerical side: the true inputs u of a profile at t; readings `ũ = u + δ(u, θ̂ + ε)`
//! (the library's `ErrorModel::reading_error`, itself checked against a hand-written error in
//! `xval_jacobian`); the compensated input û solving `û + δ(û, θ̂) = ũ`, by a fixed-point
//! iteration written here (to convergence, not the library's `compensate`); and column j is
//! `(û(+h e_j) − û(−h e_j)) / 2h`, mapped into the navigation rows as the error dynamics have
//! it, `φ̇ = −C δω`, `δv̇ = C δf`. The analytic side is the library's F_ni at the kinematics of
//! û with the map of `Compensation::new(model, θ̂)`.
//!
//! Both models are checked at errors far from zero (where the map matters): the thesis's 24
//! terms with gyro errors of 10× its priors on the baseball stitch (one constant map), and
//! PSINS's extended model on the rate table's 19 positions at 3× its priors (a map that varies
//! with the input). Each check has teeth: the F of the first-order model, without the map,
//! misses by more than 100× the tolerance.

use nalgebra::{DMatrix, DVector, Vector3};
use slewcal::filter::System;
use slewcal::model::dynamics::Mat9xN;
use slewcal::model::instrument::{SensorInput, Triad};
use slewcal::model::state::NAV_DIM;
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::Compensation;
use std::path::Path;

/// Deterministic values in [−1, 1) (ChaCha8, seeded).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    move || 2.0 * rng.gen::<f64>() - 1.0
}

/// The readings of true inputs `u` for instrument errors `theta`.
fn read(sys: &System, u: &SensorInput, theta: &DVector<f64>) -> SensorInput {
    SensorInput {
        omega_ip_p: u.omega_ip_p + sys.model.reading_error(Triad::Gyro, u, theta),
        f_p: u.f_p + sys.model.reading_error(Triad::Accel, u, theta),
        omega_dot_ip_p: u.omega_dot_ip_p,
    }
}

/// `û` with `û + δ(û, θ̂) = ũ`, by fixed-point iteration until it stops moving.
fn compensated(sys: &System, raw: &SensorInput, theta_hat: &DVector<f64>) -> SensorInput {
    let mut u = *raw;
    for _ in 0..100 {
        let next = SensorInput {
            omega_ip_p: raw.omega_ip_p - sys.model.reading_error(Triad::Gyro, &u, theta_hat),
            f_p: raw.f_p - sys.model.reading_error(Triad::Accel, &u, theta_hat),
            omega_dot_ip_p: raw.omega_dot_ip_p,
        };
        let moved = (next.omega_ip_p - u.omega_ip_p).norm() + (next.f_p - u.f_p).norm();
        u = next;
        if moved == 0.0 {
            break;
        }
    }
    u
}

/// The largest entrywise difference of two 9 × n_i blocks, relative to each column's largest
/// entry, or to 1e-6 of the largest entry of any column where that is more: the numerical
/// side's rounding (û to ~1e-15 of |f|, over 2h) is of that order in columns that nearly
/// vanish at an instant (a lever arm across the axis of rotation).
fn worst_relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let floor = 1e-6 * a.amax().max(b.amax());
    (0..a.ncols())
        .map(|j| {
            let scale = a.column(j).amax().max(b.column(j).amax()).max(floor);
            (a.column(j) - b.column(j)).amax() / scale
        })
        .fold(0.0, f64::max)
}

/// Check the columns at `times` of `profile` with θ̂ = `scale` × prior σ × U(−1, 1).
fn check(label: &str, scenario: &Scenario, profile: &str, times: &[f64], scale: &[(&str, f64)]) {
    let sys = scenario.system().unwrap();
    let profile = scenario.profile(profile, &sys).unwrap();
    let model = &sys.model;
    let n = model.layout().dim();
    let ni = n - NAV_DIM;
    let names = model.layout().state_names();
    let sigma = model.prior_sigma();
    let mut draw = uniform(12);
    let theta_hat = DVector::from_fn(n, |i, _| {
        if i < NAV_DIM {
            return 0.0;
        }
        let k = scale
            .iter()
            .find(|(prefix, _)| names[i].starts_with(prefix))
            .map_or(1.0, |(_, k)| *k);
        k * sigma[i] * draw()
    });
    let comp = Compensation::new(model, &theta_hat);
    let (mut worst, mut worst_first_order) = (0.0f64, f64::MAX);
    for &t in times {
        let truth = sys.kinematics(profile.as_ref(), t);
        let u = truth.input;
        let raw0 = read(&sys, &u, &theta_hat);
        let u_hat = compensated(&sys, &raw0, &theta_hat);
        // The numerical columns: û as a function of the errors left, ε = θ − θ̂.
        let mut numerical = DMatrix::zeros(NAV_DIM, ni);
        for j in 0..ni {
            // û is affine in ε up to terms of (J ε)², so a wide step loses nothing to
            // truncation and keeps the rounding of û small against the difference.
            let h = 30.0 * sigma[NAV_DIM + j];
            let at = |s: f64| {
                let mut theta = theta_hat.clone();
                theta[NAV_DIM + j] += s * h;
                compensated(&sys, &read(&sys, &u, &theta), &theta_hat)
            };
            let (p, m) = (at(1.0), at(-1.0));
            let d_omega = (p.omega_ip_p - m.omega_ip_p) / (2.0 * h);
            let d_f = (p.f_p - m.f_p) / (2.0 * h);
            let c = truth.c_p_to_e;
            let phi_dot: Vector3<f64> = -(c * d_omega);
            let v_dot: Vector3<f64> = c * d_f;
            numerical.fixed_view_mut::<3, 1>(3, j).copy_from(&v_dot);
            numerical.fixed_view_mut::<3, 1>(6, j).copy_from(&phi_dot);
        }
        let mut k = truth;
        k.input = u_hat;
        let analytic = |map| {
            let mut kk = k;
            kk.input_error_map = map;
            let mut out = Mat9xN::zeros(ni);
            sys.f_ni_into(&kk, &mut out);
            DMatrix::from_column_slice(NAV_DIM, ni, out.as_slice())
        };
        let with_map = analytic(comp.input_error_map(&u_hat));
        let first_order = analytic(None);
        worst = worst.max(worst_relative(&with_map, &numerical));
        worst_first_order = worst_first_order.min(worst_relative(&first_order, &numerical));
    }
    println!(
        "{label}: worst column error with the map {worst:.2e}, without it (best instant) \
         {worst_first_order:.2e}"
    );
    let tolerance = 1e-6;
    assert!(
        worst < tolerance,
        "{label}: F_ni with the map off by {worst:e}"
    );
    assert!(
        worst_first_order > 100.0 * tolerance,
        "{label}: the check has no teeth (first-order F off by only {worst_first_order:e})"
    );
}

#[test]
fn xval_compensated_columns_thesis_terms_large_gyro_errors() {
    let scenario = Scenario::default();
    check(
        "thesis terms, gyro errors 10× the priors, baseball stitch",
        &scenario,
        "baseball_stitch",
        &[3.3, 11.7, 24.1],
        &[("gyro_", 10.0)],
    );
}

#[test]
fn xval_compensated_columns_psins_terms_rate_table() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/rate_table_19_position.toml");
    let scenario = Scenario::from_file(&path).unwrap();
    // In the first turn's ramp (ω̇ ≠ 0), inside two turns, and in a dwell.
    check(
        "PSINS terms at 3× the priors, rate table",
        &scenario,
        "table_sequence",
        &[70.4, 74.5, 172.0, 230.0],
        &[("", 3.0)],
    );
}
