//! The covariance filter allocates nothing per step: doubling the length of a calibration
//! adds allocations only in proportion to the extra fixes (the recorded 1σ vectors, gemm
//! packing buffers of the once-per-fix propagation and update), never to the extra steps.

use crate::alloc_count::Counting;
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::scenario::Scenario;

fn allocations(name: &str, duration_s: f64) -> (usize, usize, usize) {
    let mut scenario = Scenario::default();
    scenario.calibration.duration_s = duration_s;
    let system = scenario.system().unwrap();
    let mut profile = scenario.profile(name, &system).unwrap();
    let p0 = prior_covariance(&system);
    let cfg = scenario.filter_config();
    let counting = Counting::start();
    let rec = run_calibration(&system, profile.as_mut(), &cfg, p0, &mut NoObserver).unwrap();
    (counting.allocations(), rec.n_steps, rec.n_fixes)
}

#[test]
fn prop_allocations_scale_with_fixes_not_steps() {
    for name in ["baseball_stitch", "six_position"] {
        let (a1, s1, f1) = allocations(name, 10.0);
        let (a2, s2, f2) = allocations(name, 20.0);
        let extra_steps = s2 - s1;
        let extra_fixes = f2 - f1;
        let extra_allocs = a2.saturating_sub(a1);
        assert!(extra_steps > 900);
        // Per fix: the recorded 1σ vector and the packing buffers of the few general matrix
        // products of one interval propagation and update; nothing per step.
        assert!(
            extra_allocs <= 12 * extra_fixes + 8 && extra_allocs < extra_steps / 2,
            "{name}: {extra_allocs} more allocations for {extra_steps} more steps, {extra_fixes} more fixes"
        );
    }
}
