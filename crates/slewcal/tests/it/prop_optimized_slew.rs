//! The optimized slew (`design::optimized`, issue 13): properties any correct design has.
//!
//! * it never ends worse than where it started, from any start;
//! * its knots keep the rate bound and the acceleration limit (after the repair);
//! * it is the same for a seed on one and on two threads;
//! * no flown slew beats the flown class's floor (`design::floor`), and the optimized one,
//!   designed on the default centrifuge for 30 s, comes within 1 % of it: the flown-only
//!   targets of the issue (half the baseball stitch's index) are below the floor;
//! * the jump-time search never ends worse than the jumps where they were laid, and leaves
//!   every jump at a knot between its neighbours.

use nalgebra::Vector3;
use slewcal::design::floor::{floor_index_m2, ManeuverClass};
use slewcal::design::optimized::{
    optimize_slew, DesignMission, OptimizeSettings, OptimizedDesign, SlewStart,
};
use slewcal::filter::FilterConfig;
use slewcal::mission::{CovectorForm, MissCovectors};
use slewcal::scenario::Scenario;
use slewcal::study::run_missions;

/// Knots at t = 0 and every fix of the default centrifuge (2π/(6 · 2.6) s apart) to `t_end`.
fn knots(t_end: f64) -> Vec<f64> {
    let dt = 2.0 * std::f64::consts::PI / (6.0 * 2.6);
    (0..)
        .map(|k| k as f64 * dt)
        .take_while(|t| *t < t_end + dt)
        .collect()
}

fn design(
    duration_s: f64,
    starts: &[SlewStart],
    random_starts: usize,
    max_iters: u64,
) -> (OptimizedDesign, OptimizeSettings, f64) {
    design_with(duration_s, starts, random_starts, max_iters, |_| {})
}

/// [`design`] with its settings changed by `change` first.
fn design_with(
    duration_s: f64,
    starts: &[SlewStart],
    random_starts: usize,
    max_iters: u64,
    change: impl Fn(&mut OptimizeSettings),
) -> (OptimizedDesign, OptimizeSettings, f64) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let config = FilterConfig {
        duration_s,
        ..scenario.filter_config()
    };
    let (_, missions) = run_missions(&scenario, &system).unwrap();
    let slewing: Vec<&MissCovectors> = missions[0]
        .covectors
        .iter()
        .filter(|c| c.form == CovectorForm::FixedTime)
        .collect();
    let settings = OptimizeSettings {
        rate_limit_rad_s: 1.6,
        accel_limit_rad_s2: 10.0,
        knot_times_s: knots(duration_s),
        reorient_times_s: Vec::new(),
        random_starts,
        seed: 5,
        max_iters,
        time_rounds: 0,
    };
    let mut settings = settings;
    change(&mut settings);
    let mission = DesignMission::of("slewing", slewing[0], 1.0);
    let d = optimize_slew(
        &system,
        &config,
        slewcal::filter::prior_covariance(&system),
        system.fixture.c_site_to_i(),
        &[mission],
        starts,
        &settings,
    )
    .unwrap();
    let floor = floor_index_m2(&system, &config, &slewing, &ManeuverClass::flown())
        .unwrap()
        .index_m2[0];
    (d, settings, floor)
}

#[test]
fn prop_optimized_slew_improves_keeps_its_bounds_and_is_thread_independent() {
    let constant = vec![Vector3::new(0.5, -0.3, 0.2); knots(8.0).len()];
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                design(
                    8.0,
                    &[SlewStart::rates("constant", constant.clone())],
                    2,
                    25,
                )
            })
    };
    let (one, settings, floor) = run(1);
    let (two, ..) = run(2);
    assert_eq!(one.knot_rates, two.knot_rates);
    assert_eq!(one.index_m2, two.index_m2);
    for s in &one.starts {
        assert!(
            s.final_objective <= s.initial_objective,
            "{}: {} → {}",
            s.label,
            s.initial_objective,
            s.final_objective
        );
    }
    let best = &one.starts[one.best];
    assert!((best.final_objective - one.index_m2[0].ln()).abs() < 1e-12);
    for (k, w) in one.knot_rates.iter().enumerate() {
        assert!(w.amax() <= settings.rate_limit_rad_s);
        if k > 0 {
            let dt = settings.knot_times_s[k] - settings.knot_times_s[k - 1];
            let dw = (w - one.knot_rates[k - 1]).amax();
            assert!(
                dw <= settings.accel_limit_rad_s2 * dt * (1.0 + 1e-12),
                "knot {k}: {dw}"
            );
        }
    }
    assert!(
        one.index_m2[0] >= floor,
        "{} below the floor {floor}",
        one.index_m2[0]
    );
}

#[test]
fn prop_optimized_flown_slew_reaches_the_floor_from_above() {
    let (d, _, floor) = design(30.0, &[], 1, 150);
    let index = d.index_m2[0];
    println!(
        "optimized flown slew, slewing mission, 30 s: {index:.1} m², floor {floor:.1} m² \
         ({} evaluations)",
        d.evaluations()
    );
    assert!(index >= floor, "{index} below the floor {floor}");
    assert!(
        index <= 1.01 * floor,
        "{index} more than 1 % above the floor {floor}"
    );
}

#[test]
fn prop_jump_time_search_never_worsens_and_keeps_jumps_on_knots() {
    let constant = vec![Vector3::new(0.5, -0.3, 0.2); knots(8.0).len()];
    let starts = [SlewStart::rates("constant", constant)];
    let laid = |rounds: usize| {
        design_with(8.0, &starts, 0, 20, |s| {
            s.reorient_times_s = vec![s.knot_times_s[10], s.knot_times_s[20]];
            s.time_rounds = rounds;
        })
    };
    let (fixed, ..) = laid(0);
    let (searched, settings, _) = laid(2);
    let objective = |d: &OptimizedDesign| d.index_m2[0].ln();
    assert!(
        objective(&searched) <= objective(&fixed) + 1e-12,
        "{} after the search, {} with the jumps where laid",
        searched.index_m2[0],
        fixed.index_m2[0]
    );
    assert!(fixed.time_rounds.is_empty());
    let knots = &settings.knot_times_s;
    let slots: Vec<usize> = searched
        .reorientations
        .iter()
        .map(|r| {
            knots
                .iter()
                .position(|k| (k - r.t_s).abs() < 1e-9)
                .expect("a jump at a knot")
        })
        .collect();
    assert_eq!(slots.len(), 2);
    assert!(0 < slots[0] && slots[0] < slots[1] && slots[1] < knots.len() - 1);
    // A round moves a jump at most 2 knots.
    let rounds = searched.time_rounds.len();
    for (slot, laid) in slots.iter().zip([10usize, 20]) {
        assert!(
            slot.abs_diff(laid) <= 2 * rounds.max(1),
            "{slot} from {laid}"
        );
    }
    println!(
        "jump-time search: {:.2} m² (jumps at knots {slots:?}, {} rounds) against {:.2} m² \
         at knots [10, 20]",
        searched.index_m2[0],
        searched.time_rounds.len(),
        fixed.index_m2[0]
    );
}
