//! The estimator on a simulated record (`slewcal::sim::sensor` → `slewcal::sim::estimate`): it recovers
//! injected instrument errors within 3σ of its own covariance, and that covariance agrees with
//! the covariance-only calibration (`filter::run_calibration`) on the same linear model.

use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::estimate;
use slewcal::sim::sensor::{draw_truth, run_rng, simulate};

fn check(calibration: &str, seed: u64) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let profile = scenario.profile(calibration, &system).unwrap();
    let mut rng = run_rng(seed, 0);
    let truth = draw_truth(&system.model, &mut rng);
    let data = simulate(
        &system,
        profile.as_ref(),
        30.0,
        &truth,
        &scenario.sim_options(),
        &mut rng,
    );
    let est = estimate(
        &system,
        profile.as_ref(),
        &data,
        Some(&truth.as_slice()[..9]),
    )
    .unwrap();
    let cov = run_calibration(
        &system,
        scenario.profile(calibration, &system).unwrap().as_mut(),
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut NoObserver,
    )
    .unwrap();
    let names = system.model.layout().state_names();
    let sigma = est.p_final.diagonal().map(f64::sqrt);
    let sigma_cov = cov.final_sigma();
    // The bound is 3σ per state. For a consistent filter and 24 states a random seed
    // breaks it about 6 % of the time (24 × 0.27 %); the seeds here are fixed, so the test is
    // deterministic, and the joint check below is the one with a stated false-alarm rate.
    let (mut worst, mut lo, mut hi) = (0.0f64, f64::MAX, 0.0f64);
    for i in system.model.layout().instrument_range() {
        let z = (truth[i] - est.theta[i]) / sigma[i];
        worst = worst.max(z.abs());
        let ratio = sigma[i] / sigma_cov[i];
        lo = lo.min(ratio);
        hi = hi.max(ratio);
        assert!(
            z.abs() <= 3.0,
            "{calibration}: {} true {:.4e} estimated {:.4e} σ {:.3e} ({z:.2}σ)",
            names[i],
            truth[i],
            est.theta[i],
            sigma[i]
        );
    }
    // Jointly: the NEES εᵀ P_ii⁻¹ ε of the instrument states is below the χ²(24) 99.9 %
    // quantile, 51.18 (0.1 % false alarms per seed).
    let r = system.model.layout().instrument_range();
    let eps =
        nalgebra::DVector::from_fn(r.len(), |k, _| truth[r.start + k] - est.theta[r.start + k]);
    let p_ii = est
        .p_final
        .view((r.start, r.start), (r.len(), r.len()))
        .into_owned();
    let nees = eps.dot(&(p_ii.cholesky().expect("P_ii positive definite").solve(&eps)));
    assert_eq!(r.len(), 24);
    assert!(
        nees < 51.18,
        "{calibration}: NEES {nees:.2} of 24 instrument states"
    );
    // Same linear model, kinematics from the estimated instead of the true trajectory.
    assert!(lo > 0.98 && hi < 1.02, "σ_EKF/σ_covariance in [{lo}, {hi}]");
    // The residuals are consistent with their predicted covariance S: the mean of zᵀS⁻¹z over
    // N = 74 fixes has mean 3 and standard deviation √(6/N) ≈ 0.28 if the filter is right.
    assert!(
        (est.nis_mean - 3.0).abs() < 4.0 * (6.0 / est.n_fixes as f64).sqrt(),
        "NIS {}",
        est.nis_mean
    );
    eprintln!(
        "{calibration}: worst |θ − θ̂|/σ = {worst:.2}, σ_EKF/σ_cov ∈ [{lo:.4}, {hi:.4}], residual RMS {:.3e} m, NIS mean {:.2} (3 expected), {} fixes",
        est.residual_rms_m, est.nis_mean, est.n_fixes
    );
}

#[test]
fn xval_estimate_recovers_injected_errors_baseball_stitch() {
    check("baseball_stitch", 2026);
}

#[test]
fn xval_estimate_recovers_injected_errors_six_position() {
    check("six_position", 8);
}
