//! Cost of the optimized slew (issue 13): one objective-and-gradient evaluation (a covariance
//! run kept on tape and its adjoint, `design::adjoint`) against one plain 30 s covariance
//! run, and one whole design on the default centrifuge (the calibration `optimized_slew`:
//! the greedy start, the baseball stitch and two random starts, 150 L-BFGS iterations each;
//! target ≤ 60 s on two cores), with its evaluation count and the time per evaluation.
//!
//! Criterion measures the two single runs; the ratio report afterwards times them in
//! interleaved rounds (median of batches) and the design once, in the same run.

use criterion::{black_box, criterion_group, Criterion};
use nalgebra::Vector3;
use slewcal::design::adjoint::{index_gradient, index_weight};
use slewcal::design::objective::mission_index;
use slewcal::filter::prior_covariance;
use slewcal::maneuver::RateHistory;
use slewcal::mission::{CovectorForm, MissCovectors};
use slewcal::scenario::Scenario;
use slewcal::study::design::{design_slew, DesignRequest};
use slewcal::study::run_missions;
use std::time::{Duration, Instant};

mod common;
use common::median_us;

struct Setup {
    scenario: Scenario,
    system: slewcal::filter::System,
    covectors: Vec<MissCovectors>,
    history: RateHistory,
}

fn setup() -> Setup {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let (_, missions) = run_missions(&scenario, &system).unwrap();
    let covectors = missions[0]
        .covectors
        .iter()
        .filter(|c| c.form == CovectorForm::FixedTime)
        .cloned()
        .collect();
    // The baseball stitch's rates at every fix, as knots (the motion a design evaluates).
    let stitch = scenario.profile("baseball_stitch", &system).unwrap();
    let dt = 2.0 * std::f64::consts::PI / (6.0 * 2.6);
    let rows: Vec<(f64, Vector3<f64>)> = (0..76)
        .map(|k| {
            let t = k as f64 * dt;
            (t, stitch.sample(t).omega_ip_p)
        })
        .collect();
    let history = RateHistory::from_rows(system.fixture.c_site_to_i(), &rows, None).unwrap();
    Setup {
        scenario,
        system,
        covectors,
        history,
    }
}

fn plain(s: &Setup) {
    let cov: Vec<&MissCovectors> = s.covectors.iter().collect();
    black_box(mission_index(&s.system, &s.history, &s.scenario.filter_config(), &cov).unwrap());
}

fn gradient(s: &Setup) {
    let cov: Vec<&MissCovectors> = s.covectors.iter().collect();
    let lambda = index_weight(&s.system, &cov, None);
    black_box(
        index_gradient(
            &s.system,
            &s.history,
            &s.scenario.filter_config(),
            &lambda,
            prior_covariance(&s.system),
        )
        .unwrap(),
    );
}

fn benches(c: &mut Criterion) {
    let s = setup();
    let mut g = c.benchmark_group("optimized");
    g.measurement_time(Duration::from_secs(4)).sample_size(10);
    g.bench_function("calibration_30s", |b| b.iter(|| plain(&s)));
    g.bench_function("index_and_gradient_30s", |b| b.iter(|| gradient(&s)));
    g.finish();
}

fn report() {
    let s = setup();
    println!("\noptimized slew cost report (median of interleaved rounds)");
    println!("  threads: {}", rayon::current_num_threads());
    let mut ratios = Vec::new();
    let mut last = (0.0, 0.0);
    for _ in 0..3 {
        let p = median_us(|| plain(&s), 5) / 1e3;
        let g = median_us(|| gradient(&s), 5) / 1e3;
        ratios.push(g / p);
        last = (p, g);
    }
    ratios.sort_by(f64::total_cmp);
    println!(
        "  one evaluation (index and gradient) {:.1} ms, plain calibration {:.2} ms, ratio {:.2}",
        last.1, last.0, ratios[1]
    );
    for mission in ["slewing", "stabilized"] {
        let t = Instant::now();
        let outcome = design_slew(
            &s.scenario,
            &DesignRequest {
                mission: Some(mission.into()),
                joint: false,
                reorientations: 0,
                seed: None,
                random_starts: None,
            },
            None,
        )
        .unwrap();
        let total = t.elapsed().as_secs_f64();
        let d = outcome.design.design.as_ref().unwrap();
        println!(
            "  design for {mission}: {:.1} m² (floor {:.1}), {} starts, {} evaluations; the \
             design command with its comparisons {total:.1} s (target ≤ 60 s: {}); {:.1} ms \
             per evaluation",
            d.summary.index_m2[0],
            d.floor_index_m2[0],
            d.summary.starts,
            d.summary.evaluations,
            if total <= 60.0 { "OK" } else { "MISSED" },
            1e3 * total / d.summary.evaluations as f64,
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
