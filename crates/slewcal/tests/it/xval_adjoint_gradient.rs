//! The adjoint gradient of the mission index (`design::adjoint::index_gradient`, issue 13)
//! against central differences of the index computed by the plain covariance run
//! (`design::objective::mission_index`, which shares none of the adjoint's code).
//!
//! **Tolerance.** A central difference of step h has truncation error `h² J'''/6` and
//! rounding error `~ε J / h`, with ε the relative rounding of one index (~1e-13: a few
//! hundred steps and 15 updates of a 33-state recursion). With h = 1e-5 rad/s on rates of
//! order 1 rad/s, where J''' is of the order of J per (rad/s)³ and the largest component of
//! the gradient is of the order of J per rad/s, the truncation is ~2e-11 and the rounding
//! ~1e-8 of that component. Every component must agree within 1e-6 of the largest (100× that
//! bound; the worst is printed). Two models: the thesis's 24 terms, and the extended model
//! whose lever arm reads ω̇ and whose K2 and time offset are not affine in the input.

use nalgebra::{Matrix3, Vector3};
use slewcal::design::adjoint::{index_gradient, index_weight};
use slewcal::design::objective::mission_index;
use slewcal::filter::{prior_covariance, FilterConfig};
use slewcal::maneuver::RateHistory;
use slewcal::mission::MissCovectors;
use slewcal::scenario::Scenario;
use slewcal::study::run_missions;

/// Deterministic values in [−1, 1) (ChaCha8, seeded).
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    move || 2.0 * rng.gen::<f64>() - 1.0
}

fn history(rows: &[(f64, Vector3<f64>)]) -> RateHistory {
    RateHistory::from_rows(Matrix3::identity(), rows, None).unwrap()
}

fn check(label: &str, scenario: &Scenario) {
    let system = scenario.system().unwrap();
    let (_, missions) = run_missions(scenario, &system).unwrap();
    let covectors: Vec<&MissCovectors> = missions.iter().flat_map(|m| &m.covectors).collect();
    // Six seconds: 15 fix intervals, a row at every fix (0.403 s), rates up to 1.5 rad/s.
    let config = FilterConfig {
        duration_s: 6.0,
        ..scenario.filter_config()
    };
    let dt = 2.0 * std::f64::consts::PI / (6.0 * 2.6);
    let mut draw = uniform(7);
    let rows: Vec<(f64, Vector3<f64>)> = (0..16)
        .map(|k| {
            let w = Vector3::new(draw(), draw(), draw()) * 1.5;
            (k as f64 * dt, w)
        })
        .collect();
    let lambda = index_weight(&system, &covectors, None);
    let p0 = prior_covariance(&system);
    let g = index_gradient(&system, &history(&rows), &config, &lambda, p0).unwrap();
    // The forward value is the plain run's index (summed over the covector sets).
    let index = |rows: &[(f64, Vector3<f64>)]| -> f64 {
        mission_index(&system, &history(rows), &config, &covectors)
            .unwrap()
            .iter()
            .sum()
    };
    let j0 = index(&rows);
    assert!(
        (g.index_m2 - j0).abs() < 1e-12 * j0,
        "{} vs {j0}",
        g.index_m2
    );
    let h = 1e-5;
    let largest = g
        .d_index_d_rows
        .iter()
        .map(|v| v.amax())
        .fold(0.0, f64::max);
    let mut worst = 0.0f64;
    for r in 0..rows.len() {
        for a in 0..3 {
            let mut plus = rows.clone();
            plus[r].1[a] += h;
            let mut minus = rows.clone();
            minus[r].1[a] -= h;
            let fd = (index(&plus) - index(&minus)) / (2.0 * h);
            let e = (fd - g.d_index_d_rows[r][a]).abs() / largest;
            worst = worst.max(e);
        }
    }
    println!(
        "{label}: index {j0:.6e} m², largest |∂J/∂ω| {largest:.3e} m²/(rad/s), worst |adjoint − central \
         difference| / largest = {worst:.2e}"
    );
    assert!(worst < 1e-6, "{label}: worst relative error {worst:e}");
}

#[test]
fn xval_adjoint_gradient_thesis_terms() {
    check("thesis terms", &Scenario::default());
}

#[test]
fn xval_adjoint_gradient_extended_terms() {
    let text = "[study]\ncalibrations = [\"baseball_stitch\"]\n[model]\nterms = [\"gyro_bias\", \"accel_bias\", \"gyro_scale_matrix\", \
                \"accel_scale_matrix\", \"accel_quadratic\", \"accel_lever_arm\", \
                \"gyro_accel_time_offset\", \"gyro_g_sensitivity\"]\n";
    check("extended terms", &Scenario::from_toml_str(text).unwrap());
}

/// Two ideal reorientations (known jumps, the design variables of a reorienting class): the
/// gradient with respect to the rows and to each jump's rotation vector against central
/// differences (steps 1e-5 rad/s and 1e-6 rad; the same tolerance).
#[test]
fn xval_adjoint_gradient_with_ideal_reorientations() {
    use slewcal::maneuver::{Reorientation, SwitchKind};
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let (_, missions) = run_missions(&scenario, &system).unwrap();
    let covectors: Vec<&MissCovectors> = missions.iter().flat_map(|m| &m.covectors).collect();
    let config = FilterConfig {
        duration_s: 6.0,
        ..scenario.filter_config()
    };
    let dt = 2.0 * std::f64::consts::PI / (6.0 * 2.6);
    let mut draw = uniform(11);
    let rows: Vec<(f64, Vector3<f64>)> = (0..16)
        .map(|k| (k as f64 * dt, Vector3::new(draw(), draw(), draw())))
        .collect();
    let jumps = vec![
        (3.0 * dt, Vector3::new(1.2, -0.4, 0.3)),
        (9.0 * dt + 0.1, Vector3::new(-0.2, 0.9, -1.1)),
    ];
    let history = |rows: &[(f64, Vector3<f64>)], jumps: &[(f64, Vector3<f64>)]| {
        let reorients = jumps
            .iter()
            .map(|(t, r)| Reorientation {
                t_s: *t,
                rotation_p: *r,
                kind: SwitchKind::Ideal,
                turn_s: 1.0,
            })
            .collect();
        let mut h =
            RateHistory::with_reorientations(0.0, Matrix3::identity(), rows[0].1, reorients);
        for &(t, w) in &rows[1..] {
            h.ramp_to(t, w);
        }
        h.hold();
        h
    };
    let lambda = index_weight(&system, &covectors, None);
    let g = index_gradient(
        &system,
        &history(&rows, &jumps),
        &config,
        &lambda,
        prior_covariance(&system),
    )
    .unwrap();
    let index = |rows: &[(f64, Vector3<f64>)], jumps: &[(f64, Vector3<f64>)]| -> f64 {
        mission_index(&system, &history(rows, jumps), &config, &covectors)
            .unwrap()
            .iter()
            .sum()
    };
    assert!((g.index_m2 - index(&rows, &jumps)).abs() < 1e-12 * g.index_m2);
    let largest_rows = g
        .d_index_d_rows
        .iter()
        .map(|v| v.amax())
        .fold(0.0, f64::max);
    let mut worst_rows = 0.0f64;
    for r in 0..rows.len() {
        for a in 0..3 {
            let h = 1e-5;
            let (mut p, mut m) = (rows.clone(), rows.clone());
            p[r].1[a] += h;
            m[r].1[a] -= h;
            let fd = (index(&p, &jumps) - index(&m, &jumps)) / (2.0 * h);
            worst_rows = worst_rows.max((fd - g.d_index_d_rows[r][a]).abs() / largest_rows);
        }
    }
    let largest_jumps = g
        .d_index_d_reorientations
        .iter()
        .map(|v| v.amax())
        .fold(0.0, f64::max);
    let mut worst_jumps = 0.0f64;
    for k in 0..jumps.len() {
        for a in 0..3 {
            let h = 1e-6;
            let (mut p, mut m) = (jumps.clone(), jumps.clone());
            p[k].1[a] += h;
            m[k].1[a] -= h;
            let fd = (index(&rows, &p) - index(&rows, &m)) / (2.0 * h);
            worst_jumps =
                worst_jumps.max((fd - g.d_index_d_reorientations[k][a]).abs() / largest_jumps);
        }
    }
    println!(
        "two ideal jumps: index {:.6e} m², worst rows {worst_rows:.2e}, worst jump rotations \
         {worst_jumps:.2e} (largest ∂J/∂r {largest_jumps:.3e} m²/rad)",
        g.index_m2
    );
    assert!(worst_rows < 1e-6, "rows: {worst_rows:e}");
    assert!(worst_jumps < 1e-6, "jump rotations: {worst_jumps:e}");
}
