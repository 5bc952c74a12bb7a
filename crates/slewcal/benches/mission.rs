//! Cost of the mission: the flight and the backward covector sweep, against one 30 s
//! calibration (issue target: the covector sweep over the whole flight costs less than one
//! 30 s calibration).
//!
//! Criterion measures each piece; afterwards a ratio report, timed in the same run with
//! interleaved rounds (median of batches), prints the sweep/calibration ratio.

use criterion::{black_box, criterion_group, Criterion};
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::mission::{fly, miss_covectors, solve_for_range, CovectorForm};
use slewcal::scenario::Scenario;
use std::time::Duration;

mod common;
use common::median_us;

const FORMS: [CovectorForm; 2] = [CovectorForm::FixedTime, CovectorForm::GroundImpact];

fn calibration(scenario: &Scenario) {
    let system = scenario.system().unwrap();
    let mut profile = scenario.profile("baseball_stitch", &system).unwrap();
    let rec = run_calibration(
        &system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut NoObserver,
    )
    .unwrap();
    black_box(rec);
}

fn benches(c: &mut Criterion) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let spec = scenario.flight_spec();
    let flight = solve_for_range(&system.earth, &spec, 650_000.0, 0.1).unwrap();
    let el = flight.elevation_deg;
    let mut g = c.benchmark_group("mission");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.bench_function("fly", |b| {
        b.iter(|| fly(&system.earth, black_box(&spec), el).unwrap())
    });
    g.bench_function("solve_for_range", |b| {
        b.iter(|| solve_for_range(&system.earth, black_box(&spec), 650_000.0, 0.1).unwrap())
    });
    for name in ["slewing", "stabilized"] {
        let platform = scenario.mission_platform(name).unwrap();
        g.bench_function(format!("covectors_{name}"), |b| {
            b.iter(|| {
                miss_covectors(
                    &system.model,
                    &flight,
                    &platform,
                    &FORMS,
                    &scenario.covector_config(),
                )
                .unwrap()
            })
        });
    }
    g.bench_function("calibration_30s", |b| b.iter(|| calibration(&scenario)));
    g.finish();
}

fn report() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let spec = scenario.flight_spec();
    let flight = solve_for_range(&system.earth, &spec, 650_000.0, 0.1).unwrap();
    let el = flight.elevation_deg;
    let slewing = scenario.mission_platform("slewing").unwrap();
    let mut ratios = Vec::new();
    let mut last = (0.0, 0.0, 0.0);
    for _ in 0..5 {
        let fly_us = median_us(
            || drop(black_box(fly(&system.earth, &spec, el).unwrap())),
            10,
        );
        let cov_us = median_us(
            || {
                black_box(
                    miss_covectors(
                        &system.model,
                        &flight,
                        &slewing,
                        &FORMS,
                        &scenario.covector_config(),
                    )
                    .unwrap(),
                );
            },
            5,
        );
        let cal_us = median_us(|| calibration(&scenario), 5);
        ratios.push(((fly_us + cov_us) / cal_us, cov_us / cal_us));
        last = (fly_us, cov_us, cal_us);
    }
    ratios.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (r_both, r_cov) = ratios[ratios.len() / 2];
    println!("\nmission cost report (median of 5 interleaved rounds)");
    println!("  flight (adaptive RK4, events)      {:>9.1} µs", last.0);
    println!(
        "  covector sweep (4 covectors)       {:>9.1} µs  (slewing mission, {} nodes)",
        last.1,
        flight.nodes.len()
    );
    println!(
        "  one 30 s calibration               {:>9.1} µs  (baseball_stitch)",
        last.2
    );
    println!(
        "  sweep / calibration = {r_cov:.3}  (target < 1: {})",
        if r_cov < 1.0 { "OK" } else { "MISSED" }
    );
    println!("  (flight + sweep) / calibration = {r_both:.3}");
}

criterion_group!(group, benches);

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    if quick {
        report();
        return;
    }
    group();
    Criterion::default().configure_from_args().final_summary();
    report();
}
