//! Monte Carlo on the nonlinear system against the covariance analysis (`slewcal::sim::montecarlo`):
//! 50 runs of the baseball stitch with a fixed seed, each drawing a truth from the prior,
//! simulating the recorded data and estimating with the closed-loop filter.

use slewcal::scenario::Scenario;
use slewcal::sim::montecarlo::{MonteCarloConfig, MonteCarloReport};
use slewcal::study::montecarlo::run_montecarlo;
use std::sync::OnceLock;

/// The README's Monte Carlo: 50 runs of the baseball stitch, seed 2005, with the missions
/// (the CLI's `slewcal montecarlo --calibration baseball_stitch --runs 50 --seed 2005`), run
/// once for the consistency check and the pinned figures below.
fn baseball_stitch_seed_2005() -> &'static MonteCarloReport {
    static R: OnceLock<MonteCarloReport> = OnceLock::new();
    R.get_or_init(|| {
        let config = MonteCarloConfig {
            runs: 50,
            seed: 2005,
            missions: true,
            flight_step_s: 0.05,
            passes: 1,
            pass_prior: slewcal::sim::estimate::PassPrior::Once,
        };
        assert_eq!(
            config.flight_step_s,
            MonteCarloConfig::default().flight_step_s
        );
        run_montecarlo(
            &Scenario::default(),
            "baseball_stitch",
            None,
            &config,
            &slewcal::progress::go_on,
        )
        .unwrap()
    })
}

/// NEES of the instrument states inside the χ² 99.9% interval; per-state RMS error within the
/// sampling tolerance of its predicted 1σ; the missions' sample miss against the prediction.
#[test]
fn xval_montecarlo_baseball_stitch_is_consistent() {
    let r = baseball_stitch_seed_2005();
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

/// The figures the README quotes for this Monte Carlo (section "Recorded data, estimation and
/// Monte Carlo": mean NEES, the RMS/σ range, mean NIS, the missions' σ and sample miss), to
/// 1e-6 relative, with every state's sample RMS and predicted 1σ.
///
/// Recorded on the embedded default with WGS-84 normal gravity, at the commit that gives each
/// covariance step of the estimator (`calibration.step_s`, issue 23) the mean of its sample
/// intervals' inputs (issue 25; `slewcal montecarlo --calibration baseball_stitch --runs 50
/// --seed 2005 --json`; the earlier records, mean NEES 25.2411 with one sample at the step's
/// midpoint and 25.2334 stepped at every sample interval under normal gravity, 25.2406 and
/// 25.2808 under point mass, are named in the file), in
/// `tests/fixtures/montecarlo_baseball_stitch_seed_2005.json`. They are the program's own
/// output; what checks them independently is the consistency test above (NEES in its χ²
/// interval, every RMS/σ within its sampling band). The predicted mission σ are also the
/// study's for the baseball stitch (pinned in `regress_default_study`); the README rounds all
/// of them.
#[test]
fn regress_montecarlo_baseball_stitch_seed_2005() {
    let pinned: serde_json::Value = serde_json::from_str(include_str!(
        "../fixtures/montecarlo_baseball_stitch_seed_2005.json"
    ))
    .unwrap();
    let r = baseball_stitch_seed_2005();
    assert_eq!(pinned["runs"], r.runs);
    assert_eq!(pinned["seed"], r.seed);
    assert_eq!(pinned["calibration"], r.calibration.as_str());
    let mut failures = Vec::new();
    let mut checked = 0;
    let mut pin = |what: String, got: f64, want: &serde_json::Value| {
        let want = want.as_f64().unwrap();
        checked += 1;
        if (got - want).abs() > 1e-6 * want.abs() {
            failures.push(format!("{what}: {got:.12e}, pinned {want:.12e}"));
        }
    };
    pin(
        "mean NEES".into(),
        r.nees.instrument_mean,
        &pinned["nees_instrument_mean"],
    );
    pin("mean NIS".into(), r.nis_mean, &pinned["nis_mean"]);
    let states = pinned["states"].as_array().unwrap();
    assert_eq!(states.len(), r.states.len());
    for (p, s) in states.iter().zip(&r.states) {
        assert_eq!(p["name"], s.name.as_str());
        for (k, v) in [
            ("predicted_sigma", s.predicted_sigma),
            ("sample_rms", s.sample_rms),
            ("ratio", s.ratio),
        ] {
            pin(format!("{} {k}", s.name), v, &p[k]);
        }
    }
    let missions = pinned["missions"].as_array().unwrap();
    assert_eq!(missions.len(), r.missions.len());
    for (p, m) in missions.iter().zip(&r.missions) {
        assert_eq!(p["mission"], m.mission.as_str());
        assert_eq!(p["covector"], m.covector.as_str());
        for (k, v) in [
            ("predicted_sigma_downrange_m", m.predicted_sigma_downrange_m),
            ("sample_rms_downrange_m", m.sample_rms_downrange_m),
            (
                "predicted_sigma_crossrange_m",
                m.predicted_sigma_crossrange_m,
            ),
            ("sample_rms_crossrange_m", m.sample_rms_crossrange_m),
        ] {
            pin(
                format!("{} {}: {k}", m.mission, m.covector.as_str()),
                v,
                &p[k],
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(checked, 2 + 24 * 3 + 4 * 4);
    // The README quotes these figures rounded: its sentence, whitespace aside, is this one.
    let (lo, hi) = r.states.iter().fold((f64::MAX, 0.0f64), |(a, b), s| {
        (a.min(s.ratio), b.max(s.ratio))
    });
    let slewing = &r.missions[0];
    assert_eq!(
        (slewing.mission.as_str(), slewing.covector.as_str()),
        ("slewing", "fixed_time")
    );
    let sentence = format!(
        "For 50 runs of the baseball stitch (seed 2005, the test `xval_montecarlo`): mean NEES \
         {:.1} for {} states (99.9% interval [{:.1}, {:.1}]), RMS/σ between {lo:.2} and {hi:.2} \
         over the instrument states, mean NIS {:.3}; slewing mission σ DR {:.1} m / sample \
         {:.1} m, σ CR {:.1} m / sample {:.1} m.",
        r.nees.instrument_mean,
        r.nees.dof,
        r.nees.interval_999[0],
        r.nees.interval_999[1],
        r.nis_mean,
        slewing.predicted_sigma_downrange_m,
        slewing.sample_rms_downrange_m,
        slewing.predicted_sigma_crossrange_m,
        slewing.sample_rms_crossrange_m,
    );
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let words = |t: &str| t.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        words(&readme).contains(&words(&sentence)),
        "README's Monte Carlo figures differ from the program's; they should read:\n{sentence}"
    );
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
        passes: 1,
        pass_prior: slewcal::sim::estimate::PassPrior::Once,
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                run_montecarlo(
                    &scenario,
                    "baseball_stitch",
                    None,
                    &config,
                    &slewcal::progress::go_on,
                )
                .unwrap()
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
    scenario.sensor.format = slewcal::sim::recorded::ImuFormat::Increments;
    let config = MonteCarloConfig {
        runs: 30,
        seed: 6,
        missions: false,
        flight_step_s: 0.05,
        passes: 1,
        pass_prior: slewcal::sim::estimate::PassPrior::Once,
    };
    let r = run_montecarlo(
        &scenario,
        "improved_optimal_slew",
        None,
        &config,
        &slewcal::progress::go_on,
    )
    .unwrap();
    let [lo, hi] = r.nees.interval_999;
    eprintln!(
        "improved_optimal_slew (increments): NEES mean {:.3}, 99.9% [{lo:.3}, {hi:.3}]",
        r.nees.instrument_mean
    );
    assert_eq!(r.mission.as_deref(), Some("slewing"));
    assert!(r.nees.instrument_mean > lo && r.nees.instrument_mean < hi);
}
