//! Monte Carlo on the nonlinear system against the covariance analysis (`slewcal::montecarlo`):
//! 50 runs of the baseball stitch with a fixed seed, each drawing a truth from the prior,
//! simulating the recorded data and estimating with the closed-loop filter.

use slewcal::montecarlo::{run_montecarlo, MonteCarloConfig};
use slewcal::scenario::Scenario;

/// NEES of the instrument states inside the χ² 99.9% interval; per-state RMS error within the
/// sampling tolerance of its predicted 1σ; the missions' sample miss against the prediction.
#[test]
fn xval_montecarlo_baseball_stitch_is_consistent() {
    let scenario = Scenario::default();
    let config = MonteCarloConfig {
        runs: 50,
        seed: 2005,
        missions: true,
        flight_step_s: 0.05,
    };
    let r = run_montecarlo(&scenario, "baseball_stitch", None, &config, &|| {}).unwrap();
    let [lo, hi] = r.nees.interval_999;
    eprintln!(
        "NEES mean {:.3} (dof {}), 99% [{:.3}, {:.3}], 99.9% [{lo:.3}, {hi:.3}]; NIS mean {:.3}; σ_filter/σ_cov ∈ {:?}",
        r.nees.instrument_mean, r.nees.dof, r.nees.interval_99[0], r.nees.interval_99[1], r.nis_mean,
        r.filter_vs_covariance_sigma
    );
    assert!(
        r.nees.instrument_mean > lo && r.nees.instrument_mean < hi,
        "NEES mean {} outside [{lo}, {hi}]",
        r.nees.instrument_mean
    );
    // With N = 50 Gaussian errors, (RMS/σ)² ~ χ²(N)/N, so RMS/σ has mean ≈ 1 and standard
    // deviation ≈ 1/√(2N) = 0.1. Over 24 states a band of ±4 of those, [0.6, 1.4], is missed
    // by a consistent filter with probability ≈ 24 · 6e-5 ≈ 0.2% (the χ² tails are not quite
    // symmetric; the lower one is the tighter and is inside 0.6).
    let (mut rmin, mut rmax) = (f64::MAX, 0.0f64);
    for s in &r.states {
        rmin = rmin.min(s.ratio);
        rmax = rmax.max(s.ratio);
        assert!(
            (0.6..=1.4).contains(&s.ratio),
            "{}: sample RMS {:.3e} vs predicted σ {:.3e} (ratio {:.3})",
            s.name,
            s.sample_rms,
            s.predicted_sigma,
            s.ratio
        );
    }
    eprintln!("RMS/σ ∈ [{rmin:.3}, {rmax:.3}]");
    // The filter's covariance is the covariance analysis's, from the estimated trajectory.
    let [a, b] = r.filter_vs_covariance_sigma;
    assert!(a > 0.98 && b < 1.02, "{a} {b}");
    // The mission miss: the same sampling tolerance, and the nonlinear flight agrees with the
    // linear covector prediction λᵀε per run.
    assert!(!r.missions.is_empty());
    for m in &r.missions {
        eprintln!(
            "{} {:?}: DR rms {:.3} m vs σ {:.3} m, CR rms {:.3} m vs σ {:.3} m, max |nonlinear − λᵀε| {:.2e} m",
            m.mission,
            m.covector,
            m.sample_rms_downrange_m,
            m.predicted_sigma_downrange_m,
            m.sample_rms_crossrange_m,
            m.predicted_sigma_crossrange_m,
            m.max_linear_difference_m
        );
        for (rms, sigma) in [
            (m.sample_rms_downrange_m, m.predicted_sigma_downrange_m),
            (m.sample_rms_crossrange_m, m.predicted_sigma_crossrange_m),
        ] {
            assert!((0.6..=1.4).contains(&(rms / sigma)), "{m:?}");
        }
        assert!(
            m.max_linear_difference_m
                < 1e-2
                    * m.predicted_sigma_downrange_m
                        .min(m.predicted_sigma_crossrange_m),
            "{m:?}"
        );
    }
}

/// The same seed gives the same output with one and with two threads.
#[test]
fn prop_montecarlo_is_the_same_on_one_and_two_threads() {
    let scenario = Scenario::default();
    let config = MonteCarloConfig {
        runs: 4,
        seed: 99,
        missions: true,
        flight_step_s: 0.05,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                run_montecarlo(&scenario, "baseball_stitch", None, &config, &|| {}).unwrap()
            })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two);
    assert_eq!(one.runs, 4);
}

/// A designed slew (the improved optimal slew for the slewing mission, replayed from its rate
/// history: ramped rates with kinks at every fix off the sample grid, an ideal 90° turn at
/// 15 s), recorded as increments: its NEES is in the χ² 99.9% interval too.
#[test]
fn xval_montecarlo_improved_optimal_slew_increments_is_consistent() {
    let mut scenario = Scenario::default();
    scenario.sensor.format = slewcal::recorded::ImuFormat::Increments;
    let config = MonteCarloConfig {
        runs: 30,
        seed: 6,
        missions: false,
        flight_step_s: 0.05,
    };
    let r = run_montecarlo(&scenario, "improved_optimal_slew", None, &config, &|| {}).unwrap();
    let [lo, hi] = r.nees.interval_999;
    eprintln!(
        "improved_optimal_slew (increments): NEES mean {:.3}, 99.9% [{lo:.3}, {hi:.3}]",
        r.nees.instrument_mean
    );
    assert_eq!(r.mission.as_deref(), Some("slewing"));
    assert!(r.nees.instrument_mean > lo && r.nees.instrument_mean < hi);
}
