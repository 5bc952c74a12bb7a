//! Cost of PSINS's 19-position systematic calibration (`examples/rate_table_19_position.toml`:
//! 982 s, 40 states, 49 100 steps of 0.02 s, 3974 ZUPTs), on one core:
//!
//! * the covariance run, reported as a ratio to the dense textbook filter
//!   ([`slewcal::filter::reference`]) measured in the same run (issue 12's target ≤ 0.3 s,
//!   issue 23's ≤ 0.09 s; PSINS under Octave takes about 46 s per filter pass on this machine
//!   kind);
//! * the estimate from the 98 200-sample noise-free record of PSINS's errors
//!   (`examples/psins_19_position_errors.toml`, increments, the record's static intervals),
//!   one pass and three passes (`--pass-prior each`), reported as ratios to the covariance
//!   run measured in the same run (issue 23's targets: one pass ≤ 0.3 s, three ≤ 1 s).
//!
//! Criterion measures them; afterwards a report timed in interleaved rounds (median of
//! batches; each ratio is the median of the per-round ratios) prints the absolute times and
//! the ratios. Under `cargo test --benches` only the report runs, once, as a smoke test whose
//! numbers mean nothing.

use criterion::{black_box, criterion_group, Criterion};
use slewcal::filter::reference::dense_reference_run;
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::{estimate_passes, EstimateOptions, PassPrior};
use slewcal::sim::files::injected_errors_from_toml;
use slewcal::sim::recorded::{ImuFormat, RecordedData};
use slewcal::sim::sensor::{run_rng, simulate, SimOptions};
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

/// PSINS's noise-free record (as `xval_psins_accuracy` makes it), with the ZUPTs of its
/// static intervals.
fn record(scenario: &Scenario) -> RecordedData {
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let errors =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/psins_19_position_errors.toml");
    let text = std::fs::read_to_string(errors).expect("the errors read");
    let theta = injected_errors_from_toml(&system.model, &text).unwrap();
    let options = SimOptions {
        noise: false,
        ..scenario.sim_options()
    };
    simulate(
        &system,
        &*profile,
        scenario.calibration.duration_s,
        &theta,
        &options,
        &mut run_rng(23, 0),
    )
}

fn estimate(scenario: &Scenario, data: &RecordedData, passes: usize) {
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let options = EstimateOptions::passes(passes)
        .with_pass_prior(PassPrior::Each)
        .with_covariance_step_s(scenario.calibration.step_s);
    black_box(estimate_passes(&system, &*profile, data, None, options).unwrap());
}

/// The example as PSINS records it: angle and velocity increments.
fn increments() -> Scenario {
    let mut scenario = example();
    scenario.sensor.format = ImuFormat::Increments;
    scenario
}

fn benches(c: &mut Criterion) {
    let scenario = example();
    let inc = increments();
    let data = record(&inc);
    let mut g = c.benchmark_group("rate_table_19_position");
    g.measurement_time(Duration::from_secs(10)).sample_size(10);
    g.bench_function("structured", |b| b.iter(|| structured(&scenario)));
    g.bench_function("dense_reference", |b| b.iter(|| dense(&scenario)));
    g.bench_function("estimate_1_pass", |b| b.iter(|| estimate(&inc, &data, 1)));
    g.bench_function("estimate_3_passes", |b| b.iter(|| estimate(&inc, &data, 3)));
    g.finish();
}

fn report(rounds: usize) {
    let scenario = example();
    let inc = increments();
    let data = record(&inc);
    let (mut dense_ratios, mut one_ratios, mut three_ratios) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = [0.0; 4];
    for _ in 0..rounds {
        let s = median_us(|| structured(&scenario), 1);
        let d = median_us(|| dense(&scenario), 1);
        let e1 = median_us(|| estimate(&inc, &data, 1), 1);
        let e3 = median_us(|| estimate(&inc, &data, 3), 1);
        dense_ratios.push(d / s);
        one_ratios.push(e1 / s);
        three_ratios.push(e3 / s);
        last = [s, d, e1, e3];
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let verdict = |ok: bool| if ok { "OK" } else { "MISSED" };
    let [s, d, e1, e3] = last.map(|us| us * 1e-6);
    println!("\nrate table, PSINS's 19-position case (982 s, 40 states, 49 100 steps, 3974 ZUPTs)");
    println!(
        "  structured covariance run   {s:>9.3} s   target ≤ 0.09 s: {}",
        verdict(s <= 0.09)
    );
    println!("  dense textbook filter       {d:>9.3} s");
    println!(
        "  estimate, 1 pass            {e1:>9.3} s   target ≤ 0.3 s: {}",
        verdict(e1 <= 0.3)
    );
    println!(
        "  estimate, 3 passes (each)   {e3:>9.3} s   target ≤ 1 s: {}",
        verdict(e3 <= 1.0)
    );
    println!(
        "  dense / structured = {:.1}; estimate / covariance run: 1 pass {:.2}, 3 passes {:.2} \
         (medians of {rounds} interleaved rounds)",
        median(dense_ratios),
        median(one_ratios),
        median(three_ratios)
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
