//! Cost of the optimized slew (issue 13): one objective-and-gradient evaluation (a covariance
//! run kept on tape and its adjoint, `design::adjoint`) against one plain 30 s covariance
//! run, and whole designs on the default centrifuge (the calibration `optimized_slew`: the
//! greedy start, the baseball stitch, the six-position dwell and two random starts, 150 L-BFGS
//! iterations each, and the jump-time search where there are reorientations) for every class
//! of the table (target ≤ 60 s each on two cores), with their evaluation counts and
//! the time per evaluation.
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
    // The classes: (mission, joint, reorientations).
    let classes = [
        ("slewing", false, 0),
        ("stabilized", false, 0),
        ("slewing", false, 1),
        ("stabilized", false, 5),
        ("joint", true, 0),
        ("joint", true, 5),
    ];
    for (mission, joint, reorientations) in classes {
        let t = Instant::now();
        let outcome = design_slew(
            &s.scenario,
            &DesignRequest {
                mission: (!joint).then(|| mission.into()),
                joint,
                reorientations,
                seed: None,
                random_starts: None,
            },
            None,
        )
        .unwrap();
        let total = t.elapsed().as_secs_f64();
        let d = outcome.design.design.as_ref().unwrap();
        let show = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" / ")
        };
        println!(
            "  design for {mission}, {reorientations} reorientations: {} m² (floor {}), {} \
             starts, {} evaluations; the design command with its comparisons {total:.1} s \
             (target ≤ 60 s: {}); {:.1} ms per evaluation",
            show(&d.summary.index_m2),
            show(&d.floor_index_m2),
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
