//! Cost of designing one greedy optimal slew (125 candidate rates, 74 decisions over the 30 s
//! calibration) against one plain 30 s calibration (issue target: at most 10×).
//!
//! Criterion measures both; the ratio report afterwards times them in interleaved rounds
//! (median of batches) in the same run. The design includes running the filter, since the
//! decisions are taken as the filter runs.

use criterion::{black_box, criterion_group, Criterion};
use slewcal::design::{DesignedSlew, SlewCriterion};
use slewcal::filter::{prior_covariance, run_calibration, run_decided_calibration, NoObserver};
use slewcal::mission::MissCovectors;
use slewcal::scenario::Scenario;
use slewcal::study::run_missions;
use std::time::Duration;

mod common;
use common::median_us;

fn plain(scenario: &Scenario) {
    let system = scenario.system().unwrap();
    let mut profile = scenario.profile("baseball_stitch", &system).unwrap();
    black_box(
        run_calibration(
            &system,
            profile.as_mut(),
            &scenario.filter_config(),
            prior_covariance(&system),
            &mut NoObserver,
        )
        .unwrap(),
    );
}

fn design(scenario: &Scenario, cov: &MissCovectors) -> DesignedSlew {
    let system = scenario.system().unwrap();
    let mut slew = scenario
        .designed_profile(
            "optimal_slew",
            &system,
            vec![cov.downrange_t0.clone(), cov.crossrange_t0.clone()],
        )
        .unwrap();
    run_decided_calibration(
        &system,
        &mut slew,
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut NoObserver,
    )
    .unwrap();
    slew
}

fn setup(criterion: SlewCriterion) -> (Scenario, MissCovectors) {
    let mut scenario = Scenario::default();
    scenario.optimal_slew.criterion = criterion;
    let (_, missions) = run_missions(&scenario, &scenario.system().unwrap()).unwrap();
    (scenario, missions[0].covectors[0].clone())
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.measurement_time(Duration::from_secs(4)).sample_size(10);
    let (scenario, cov) = setup(SlewCriterion::Thesis);
    g.bench_function("calibration_30s", |b| b.iter(|| plain(&scenario)));
    g.bench_function("greedy_slew_thesis", |b| b.iter(|| design(&scenario, &cov)));
    let (scenario_x, cov_x) = setup(SlewCriterion::Exact);
    g.bench_function("greedy_slew_exact", |b| {
        b.iter(|| design(&scenario_x, &cov_x))
    });
    g.finish();
}

fn median_ms(f: impl FnMut(), reps: usize) -> f64 {
    median_us(f, reps) / 1e3
}

fn report() {
    println!("\ngreedy design cost report (median of interleaved rounds)");
    println!("  threads: {}", rayon::current_num_threads());
    for criterion in [SlewCriterion::Thesis, SlewCriterion::Exact] {
        let (scenario, cov) = setup(criterion);
        let mut ratios = Vec::new();
        let mut last = (0.0, 0.0);
        for _ in 0..3 {
            let p = median_ms(|| plain(&scenario), 5);
            let d = median_ms(|| drop(design(&scenario, &cov)), 1);
            ratios.push(d / p);
            last = (p, d);
        }
        ratios.sort_by(f64::total_cmp);
        let r = ratios[1];
        println!(
            "  {criterion:?}: design {:.1} ms, plain calibration {:.2} ms, ratio {r:.2} (target ≤ 10: {})",
            last.1,
            last.0,
            if r <= 10.0 { "OK" } else { "MISSED" }
        );
    }
}

criterion_group!(group, benches);

fn main() {
    if std::env::args().any(|a| a == "--test") {
        report();
        return;
    }
    group();
    Criterion::default().configure_from_args().final_summary();
    report();
}
