//! Cost of PSINS's 19-position systematic calibration (`examples/rate_table_19_position.toml`:
//! 982 s, 40 states, 49 100 steps of 0.02 s, 3974 ZUPTs), issue 12's speed target: the whole
//! covariance run in ≤ 0.3 s on one core (PSINS under Octave takes about 46 s per filter pass
//! on this machine kind), reported as a ratio to the dense textbook filter
//! ([`slewcal::filter::reference`]) measured in the same run.
//!
//! Criterion measures both; afterwards a report timed in interleaved rounds (median of
//! batches; the ratio is the median of the per-round ratios) prints the absolute times and
//! `dense / structured`. Under `cargo test --benches` only the report runs, once, as a smoke
//! test whose numbers mean nothing.

use criterion::{black_box, criterion_group, Criterion};
use slewcal::filter::reference::dense_reference_run;
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::scenario::Scenario;
use std::path::Path;
use std::time::Duration;

mod common;
use common::median_us;

fn example() -> Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/rate_table_19_position.toml");
    Scenario::from_file(&path).expect("the example reads")
}

fn structured(scenario: &Scenario) {
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let rec = run_calibration(
        &system,
        &*profile,
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut NoObserver,
    )
    .unwrap();
    black_box(rec);
}

fn dense(scenario: &Scenario) {
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let run = dense_reference_run(
        &system,
        &*profile,
        &scenario.filter_config(),
        prior_covariance(&system),
        false,
    )
    .unwrap();
    black_box(run);
}

fn benches(c: &mut Criterion) {
    let scenario = example();
    let mut g = c.benchmark_group("rate_table_19_position");
    g.measurement_time(Duration::from_secs(10)).sample_size(10);
    g.bench_function("structured", |b| b.iter(|| structured(&scenario)));
    g.bench_function("dense_reference", |b| b.iter(|| dense(&scenario)));
    g.finish();
}

fn report(rounds: usize) {
    let scenario = example();
    let mut ratios = Vec::new();
    let mut last = (0.0, 0.0);
    for _ in 0..rounds {
        let s = median_us(|| structured(&scenario), 1);
        let d = median_us(|| dense(&scenario), 1);
        ratios.push(d / s);
        last = (s, d);
    }
    ratios.sort_by(f64::total_cmp);
    let ratio = ratios[ratios.len() / 2];
    println!("\nrate table, PSINS's 19-position case (982 s, 40 states, 49 100 steps, 3974 ZUPTs)");
    println!("  structured covariance run   {:>9.3} s", last.0 * 1e-6);
    println!("  dense textbook filter       {:>9.3} s", last.1 * 1e-6);
    println!(
        "  dense / structured = {ratio:.1} (median of {rounds} interleaved rounds); target: the \
         structured run ≤ 0.3 s: {}",
        if last.0 <= 0.3e6 { "OK" } else { "MISSED" }
    );
}

criterion_group!(group, benches);

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    if quick {
        report(1);
        return;
    }
    group();
    Criterion::default().configure_from_args().final_summary();
    report(5);
}
