//! The hand-held batch fit's and filter's speed (issue 25, item 6) on a 20-minute record at
//! 100 Hz with 36 statics: the truth simulator flies a random hand-held sequence (dwells of 29–33 s after a
//! 55 s rest, rotations of 1–2 s at up to 200 °/s, ±5 cm of translation) with the MEMS
//! errors and noise (0.5 °/s and 1 mg biases, 1 % scale factors, 1° misalignments, ARW
//! 0.3 °/√h, VRW 0.1 m/s/√h), and `handheld::fit` (the detector at nine thresholds, the
//! accelerometer fit at each, the gyro fit, both covariances) runs on it five times; then the
//! filter (`handheld::filter::estimate`: the same detector, ZUPTs at 10 Hz in its statics, the
//! passes with their gyrocompass, covariance steps of 0.1 s as the example's) in the example
//! scenario's model (its wide heading prior), five times.
//!
//! Targets: the batch fit ≤ 1 s, the filter ≤ 2 s, on 2 cores. Printed: the median time, the ratio of the target to
//! it, and the record's length over it (how much faster than the record lasts).
//! Run: `cargo bench -p slewcal --bench handheld` (`-- --test`: one fit, a smoke run).

use slewcal::filter::System;
use slewcal::handheld::sequence::{random_sequence, SequenceOptions};
use slewcal::handheld::{fit, mems_model, mems_noise, DetectorOptions, Site};
use slewcal::model::earth::{Earth, Geodetic};
use slewcal::sim::instrument_noise::InstrumentNoise;
use slewcal::sim::recorded::ImuFormat;
use slewcal::sim::sensor::{draw_truth, run_rng, simulate, SimOptions};
use std::time::Instant;

const DEG: f64 = std::f64::consts::PI / 180.0;

fn main() {
    let smoke = std::env::args().any(|a| a == "--test");
    let model = mems_model();
    let site = Geodetic::from_degrees(45.4, 11.9, 20.0);
    let earth = Earth::default();
    let opts = SequenceOptions {
        dwell_s: (29.0, 33.0),
        ..SequenceOptions::default()
    };
    let sequence = random_sequence(&opts, &mut run_rng(7, 0));
    let mut rng = run_rng(7, 1);
    let theta = draw_truth(&model, &mut rng);
    let system = System {
        earth,
        fixture: Box::new(sequence.fixture(&site, earth, 10.0, 1e-3, 20.0 * DEG / 3600.0)),
        model,
        noise: mems_noise(),
    };
    let profile = sequence.profile(&site, earth);
    let sim = SimOptions {
        rate_hz: 100.0,
        format: ImuFormat::Rates,
        noise: true,
        instrument: InstrumentNoise::NONE,
    };
    let imu = simulate(
        &system,
        &profile,
        sequence.duration_s,
        &theta,
        &sim,
        &mut rng,
    )
    .imu;
    let batch_site = Site::of(&earth, &site);
    let runs = if smoke { 1 } else { 5 };
    let mut times = Vec::new();
    let mut statics = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let f = fit(&imu, &batch_site, &DetectorOptions::default()).expect("the record fits");
        times.push(t.elapsed().as_secs_f64());
        assert!(f.converged());
        statics = f.statics.len();
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "hand-held record: {:.0} s at 100 Hz ({} samples), {statics} statics found",
        sequence.duration_s,
        imu.times_s.len()
    );
    println!(
        "batch fit: median {median:.3} s of {runs} (all: {times:.3?}); target 1 s: {:.2}× inside \
         it; {:.0}× faster than the record lasts",
        1.0 / median,
        sequence.duration_s / median
    );

    // The filter, in the example scenario's model (the wide heading prior; its fixture gives
    // the site and the ZUPTs' σ).
    let scenario =
        slewcal::scenario::Scenario::from_toml_str(include_str!("../../../examples/handheld.toml"))
            .expect("the example parses");
    let filter_system = scenario.system().expect("the example builds");
    let options = slewcal::handheld::filter::FilterOptions {
        estimate: slewcal::sim::estimate::EstimateOptions::passes(1).with_covariance_step_s(0.1),
        ..Default::default()
    };
    let mut times = Vec::new();
    let mut passes = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let detected = slewcal::handheld::batch::detect_statics(
            &imu,
            &batch_site,
            &DetectorOptions::default(),
        )
        .expect("the record has its statics");
        let intervals: Vec<_> = detected.statics.iter().map(|s| s.interval()).collect();
        let data = slewcal::sim::recorded::RecordedData {
            zupts: slewcal::sim::static_intervals::zupts_in(&intervals, 10.0, imu.span_s()),
            imu: imu.clone(),
            fixes: Vec::new(),
        };
        let f = slewcal::handheld::filter::estimate(
            &filter_system,
            &data,
            &intervals,
            &options,
            &slewcal::progress::go_on,
        )
        .expect("the filter runs");
        times.push(t.elapsed().as_secs_f64());
        passes = f.passes.len();
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "filter: median {median:.3} s of {runs} ({passes} passes; all: {times:.3?}); target 2 s: \
         {:.2}× inside it; {:.0}× faster than the record lasts",
        2.0 / median,
        sequence.duration_s / median
    );
}
