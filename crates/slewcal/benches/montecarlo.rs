//! Cost of one Monte Carlo run (`cargo bench -p slewcal --features bench --bench montecarlo`): simulate the
//! recorded data of a 30 s baseball stitch at 100 Hz and estimate it with the closed-loop
//! filter, against one covariance-only 30 s calibration (issue target: one run ≤ 10×), and
//! the scaling of N runs across threads (target: they scale across both cores).
//!
//! Criterion measures the pieces; afterwards a ratio report, timed in the same run with
//! interleaved rounds (median of batches), prints run/calibration and the 1- vs 2-thread
//! speed-up of a Monte Carlo of 32 runs (without the mission flights, which are reported
//! apart). Under `-- --test` the report is a quick smoke run whose numbers mean nothing.

use criterion::{black_box, criterion_group, Criterion};
use slewcal::filter::System;
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::maneuver::AttitudeProfile;
use slewcal::scenario::Scenario;
use slewcal::sim::estimate::estimate;
use slewcal::sim::montecarlo::MonteCarloConfig;
use slewcal::sim::sensor::{draw_truth, run_rng, simulate};
use slewcal::study::montecarlo::run_montecarlo;
use std::time::Duration;

mod common;
use common::median_us;

fn calibration(scenario: &Scenario, system: &System) {
    let mut profile = scenario.profile("baseball_stitch", system).unwrap();
    let rec = run_calibration(
        system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(system),
        &mut NoObserver,
    )
    .unwrap();
    black_box(rec);
}

/// Draw a truth from stream `k` and simulate its record.
fn simulate_run(
    scenario: &Scenario,
    system: &System,
    profile: &dyn AttitudeProfile,
    k: u64,
) -> (nalgebra::DVector<f64>, slewcal::sim::recorded::RecordedData) {
    let mut rng = run_rng(1, k);
    let truth = draw_truth(&system.model, &mut rng);
    let data = simulate(
        system,
        profile,
        scenario.calibration.duration_s,
        &truth,
        &scenario.sim_options(),
        &mut rng,
    );
    (truth, data)
}

/// One Monte Carlo run: draw, simulate, estimate.
fn one_run(scenario: &Scenario, system: &System, profile: &dyn AttitudeProfile, k: u64) {
    let (truth, data) = simulate_run(scenario, system, profile, k);
    black_box(estimate(system, profile, &data, Some(&truth.as_slice()[..9])).unwrap());
}

fn simulate_only(scenario: &Scenario, system: &System, profile: &dyn AttitudeProfile) {
    black_box(simulate_run(scenario, system, profile, 0));
}

fn montecarlo(scenario: &Scenario, pool: &rayon::ThreadPool, runs: usize, missions: bool) {
    let config = MonteCarloConfig {
        runs,
        seed: 3,
        missions,
        ..MonteCarloConfig::default()
    };
    pool.install(|| {
        black_box(
            run_montecarlo(
                scenario,
                "baseball_stitch",
                None,
                &config,
                &slewcal::progress::go_on,
            )
            .unwrap(),
        )
    });
}

/// A pool of `threads` threads, built once (outside the timings).
fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn benches(c: &mut Criterion) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let profile = scenario.profile("baseball_stitch", &system).unwrap();
    let mut g = c.benchmark_group("montecarlo");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.bench_function("calibration_30s", |b| {
        b.iter(|| calibration(&scenario, &system))
    });
    g.bench_function("simulate_30s_100hz", |b| {
        b.iter(|| simulate_only(&scenario, &system, profile.as_ref()))
    });
    g.bench_function("run_simulate_estimate", |b| {
        b.iter(|| one_run(&scenario, &system, profile.as_ref(), 0))
    });
    g.finish();
}

fn report(quick: bool) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let profile = scenario.profile("baseball_stitch", &system).unwrap();
    let (rounds, reps, runs) = if quick { (1, 1, 2) } else { (5, 5, 32) };
    let (pool1, pool2) = (pool(1), pool(2));
    // Per round: calibration, simulate, run, 1 thread, 2 threads, flights; then ratios.
    let mut rows: Vec<[f64; 6]> = Vec::new();
    let mut ratios = Vec::new();
    let mut scaling = Vec::new();
    for _ in 0..rounds {
        let cal = median_us(|| calibration(&scenario, &system), reps);
        let sim = median_us(|| simulate_only(&scenario, &system, profile.as_ref()), reps);
        let run = median_us(|| one_run(&scenario, &system, profile.as_ref(), 0), reps);
        let one = median_us(|| montecarlo(&scenario, &pool1, runs, false), 1);
        let two = median_us(|| montecarlo(&scenario, &pool2, runs, false), 1);
        let miss = median_us(|| montecarlo(&scenario, &pool1, runs, true), 1) - one;
        ratios.push(run / cal);
        scaling.push(one / two);
        rows.push([cal, sim, run, one, two, miss]);
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let r = median(ratios);
    let s = median(scaling);
    let [cal, sim, run, one, two, miss]: [f64; 6] =
        std::array::from_fn(|k| median(rows.iter().map(|row| row[k]).collect()));
    println!("\nmontecarlo cost report (median of {rounds} interleaved rounds)");
    println!("  one 30 s covariance calibration          {cal:>10.1} µs  (baseball_stitch)");
    println!("  simulate 30 s at 100 Hz                  {sim:>10.1} µs");
    println!("  one run: simulate + estimate             {run:>10.1} µs");
    println!(
        "  run / calibration = {r:.2}  (target ≤ 10: {})",
        if r <= 10.0 { "OK" } else { "MISSED" }
    );
    println!(
        "  {runs} runs (with its covariance run): 1 thread {:.1} ms, 2 threads {:.1} ms, speed-up {s:.2} on {} cores",
        one / 1e3,
        two / 1e3,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!(
        "  mission flights (2 missions, nonlinear, 0.05 s; with their once-per-Monte-Carlo setup) add {:.1} ms per run on 1 thread",
        miss / 1e3 / runs as f64
    );
}

criterion_group!(group, benches);

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    if quick {
        report(true);
        return;
    }
    group();
    Criterion::default().configure_from_args().final_summary();
    report(false);
}
