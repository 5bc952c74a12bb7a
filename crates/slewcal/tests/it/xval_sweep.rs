//! A sweep of `calibration.duration_s` (`slewcal::study::sweep`) against the single runs it
//! stands for: each point's mission index, σ_DR, σ_CR, CEP and final 1σ are those of a study
//! run on its own from the scenario's TOML text with that one key written in by hand (not
//! through the sweep's overrides), exactly (bit for bit), and the points' order and values do
//! not depend on the thread count.

use slewcal::scenario::Scenario;
use slewcal::study::sweep::{run_sweep, Axis, Job, JobOptions, Outcome, SweepGrid, SweepPlan};

/// A small study: one calibration, one mission, one covector form.
const BASE: &str = "[study]\ncalibrations = [\"baseball_stitch\"]\nmissions = [\"slewing\"]\n\
                    covectors = [\"fixed_time\"]\n";

const DURATIONS: [f64; 3] = [20.0, 30.0, 45.0];

fn plan() -> SweepPlan {
    let base = Scenario::from_toml_str(BASE).unwrap();
    let axis = Axis::from_spec("calibration.duration_s", "20,30,45").unwrap();
    let grid = SweepGrid::cartesian(vec![axis]).unwrap();
    SweepPlan::new(&base, grid, Job::Study, JobOptions::default()).unwrap()
}

fn outcomes(plan: &SweepPlan, threads: usize) -> Vec<Outcome> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let todo: Vec<usize> = (0..plan.scenarios.len()).collect();
    let mut done =
        pool.install(|| run_sweep(plan, &todo, &|_, _| std::ops::ControlFlow::Continue(())));
    done.sort_by_key(|(i, _)| *i);
    assert_eq!(done.iter().map(|(i, _)| *i).collect::<Vec<_>>(), todo);
    done.into_iter().map(|(_, o)| o).collect()
}

#[test]
fn xval_a_duration_sweep_reproduces_each_single_run_exactly() {
    let plan = plan();
    let got = outcomes(&plan, 2);
    let mut table = plan.table();
    for (p, o) in table.points.iter_mut().zip(got.clone()) {
        p.outcome = o;
    }
    assert!(table.failed().is_empty(), "{:?}", table.points);
    for (i, d) in DURATIONS.iter().enumerate() {
        // The reference: the scenario's text with the key written in, run on its own.
        let text = format!("{BASE}\n[calibration]\nduration_s = {d:?}\n");
        let single = slewcal::study::run_study(&Scenario::from_toml_str(&text).unwrap())
            .unwrap()
            .summary();
        let c = &single.calibrations[0];
        assert_eq!(c.duration_s, *d);
        let m = &single.missions[0];
        let r = m.results.iter().find(|r| r.calibration == c.name).unwrap();
        let p = format!("{}/{}/{}", c.name, m.name, m.covector.as_str());
        let pairs = [
            ("index_m2", r.miss.index_m2),
            ("sigma_dr_m", r.miss.sigma_downrange_m),
            ("sigma_cr_m", r.miss.sigma_crossrange_m),
            ("cep_m", r.miss.cep_m),
        ];
        for (name, want) in pairs {
            let v = table.value(i, &format!("{p}/{name}")).unwrap();
            assert_eq!(
                v.to_bits(),
                want.to_bits(),
                "point {i} {name}: {v} vs {want}"
            );
        }
        for (state, want) in &c.final_sigma {
            let v = table
                .value(i, &format!("{}/final_sigma/{state}", c.file_stem()))
                .unwrap();
            assert_eq!(v.to_bits(), want.to_bits(), "point {i} final 1σ of {state}");
        }
    }
    // The index falls as the calibration lengthens (the sweep is not of one repeated point).
    let idx = |i| {
        table
            .value(i, "baseball_stitch/slewing/fixed_time/index_m2")
            .unwrap()
    };
    assert!(
        idx(0) > idx(1) && idx(1) > idx(2),
        "{} {} {}",
        idx(0),
        idx(1),
        idx(2)
    );
    // One thread gives the same table as two.
    assert_eq!(outcomes(&plan, 1), got);
}
