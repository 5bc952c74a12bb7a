//! With no process noise the Kalman filter's covariance must equal the information form
//! (MODEL.md "Other analyses", thesis eq. 4.17–4.20 in the corrected order):
//! `P(t_0 | fixes) = (P₀⁻¹ + Σᵢ Φᵢᵀ Hᵀ R⁻¹ H Φᵢ)⁻¹`, `Φᵢ = Φ(t_i, t_0)`, and the filter's
//! `P_N = Φ_N P(t_0 | fixes) Φ_Nᵀ` at the last fix.
//!
//! The reference is built independently of the filter's structured propagation, interval
//! composition and Joseph update: dense 33×33 products of the per-step Φ on the same grid, and
//! one Cholesky inverse of the (prior-normalized) information matrix. The same dense
//! information gives the information index `tr(P₀⁻¹ + J)` (eq. 4.21) the analysis reports.

use nalgebra::{DMatrix, DVector};
use slewcal::analysis::InformationObserver;
use slewcal::filter::grid::breakpoints;
use slewcal::filter::{prior_covariance, run_calibration, FilterObserver};
use slewcal::model::dynamics::{NavTransition, ProcessNoise, StepWorkspace};
use slewcal::numerics::steps_in_span;
use slewcal::scenario::Scenario;

struct LastFix(Option<(f64, DMatrix<f64>)>);
impl FilterObserver for LastFix {
    fn on_update(
        &mut self,
        t_s: f64,
        _meas: &dyn slewcal::model::measurement::Measurement,
        _prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.0 = Some((t_s, post.clone()));
    }
}

fn check(name: &str, switches: slewcal::maneuver::SwitchKind, duration_s: f64) {
    let mut scenario = Scenario::default();
    scenario.calibration.duration_s = duration_s;
    scenario.six_position.switches = switches;
    let mut system = scenario.system().unwrap();
    system.noise = ProcessNoise::NONE;
    let n = system.model.layout().dim();
    let ni = system.model.layout().instrument_dim();
    let cfg = scenario.filter_config();
    let p0 = prior_covariance(&system);

    let mut profile = scenario.profile(name, &system).unwrap();
    let mut last = LastFix(None);
    run_calibration(&system, profile.as_mut(), &cfg, p0.clone(), &mut last).unwrap();
    let (t_last, p_filter) = last.0.unwrap();
    // The analysis' information, accumulated from the filter's own interval transitions.
    let mut profile = scenario.profile(name, &system).unwrap();
    let mut info = InformationObserver::new(system.model.prior_sigma());
    run_calibration(&system, profile.as_mut(), &cfg, p0.clone(), &mut info).unwrap();

    // Reference: Φ(t_i, t_0) by dense products on the same grid.
    let profile = scenario.profile(name, &system).unwrap();
    let fixes = system.fixture.schedule(cfg.duration_s);
    let grid = breakpoints(&fixes, &profile.events(cfg.duration_s), cfg.duration_s);
    let sigma_p = system.fixture.measurements()[0].sigma();
    let d0 = DMatrix::from_diagonal(&p0.diagonal().map(f64::sqrt));
    let mut phi = DMatrix::<f64>::identity(n, n);
    let mut info_normalized = DMatrix::<f64>::identity(n, n); // D P₀⁻¹ D = I
    let mut step = NavTransition::identity(ni);
    let mut ws = StepWorkspace::new(ni);
    let mut t = 0.0;
    let mut phi_last = phi.clone();
    for bp in &grid {
        let (t_end, is_fix) = (bp.t_s, !bp.measurements.is_empty());
        let k = steps_in_span(t_end - t, cfg.step_s);
        let h = (t_end - t) / k as f64;
        for i in 0..k {
            let km = system.kinematics(profile.as_ref(), t + (i as f64 + 0.5) * h);
            system.step_transition(&km, h, &mut ws, &mut step);
            phi = step.dense_phi() * &phi;
        }
        t = t_end;
        if is_fix && t_end <= t_last + 1e-9 {
            // Rows of H Φᵢ D: the position rows of Φᵢ, scaled by the prior 1σ.
            let hphid = phi.rows(0, 3) * &d0;
            info_normalized += hphid.transpose() * &hphid / (sigma_p * sigma_p);
            phi_last = phi.clone();
        }
    }
    // The observer's D J D equals the dense reference (which also holds the prior's I).
    let j_obs = info.accumulator().normalized_information() + DMatrix::identity(n, n);
    let rel = (&j_obs - &info_normalized).norm() / info_normalized.norm();
    assert!(
        rel < 1e-10,
        "{name}: information observer differs by {rel:e}"
    );
    // The information index tr(P₀⁻¹ + J) (eq. 4.21) from the dense information, in physical
    // units: D⁻¹ (I + DJD) D⁻¹ on the diagonal.
    let dense_index: f64 = (0..n)
        .map(|i| info_normalized[(i, i)] / (d0[(i, i)] * d0[(i, i)]))
        .sum();
    let reported = info
        .accumulator()
        .analyse(system.model.layout(), &[], &p_filter)
        .information_index;
    assert!(
        (reported - dense_index).abs() <= 1e-9 * dense_index,
        "{name}: information index {reported:e}, dense tr(P₀⁻¹ + J) {dense_index:e}"
    );
    let p_t0 = &d0
        * info_normalized
            .cholesky()
            .expect("information is SPD")
            .inverse()
        * &d0;
    let p_info = &phi_last * p_t0 * phi_last.transpose();

    // Compare as correlation-normalized differences: |ΔP_ij| / (σ_i σ_j).
    let s: DVector<f64> = p_filter.diagonal().map(f64::sqrt);
    let mut worst = 0.0f64;
    let mut worst_diag = 0.0f64;
    for i in 0..n {
        worst_diag = worst_diag.max(((p_filter[(i, i)] - p_info[(i, i)]) / p_info[(i, i)]).abs());
        for j in 0..n {
            worst = worst.max((p_filter[(i, j)] - p_info[(i, j)]).abs() / (s[i] * s[j]));
        }
    }
    // The normalized information matrix spans ~10 decades (a 1 mm fix on a 10 m prior, 74
    // times), so its inverse in double precision is good to ~1e-16 × 1e10 relative in the
    // worst direction; observed: ≤ 3e-10. A wrong sign or a missing term anywhere in the
    // propagation or the update shows as an O(1) error.
    assert!(
        worst_diag < 1e-8,
        "{name}: diagonal relative error {worst_diag:e}"
    );
    assert!(
        worst < 1e-8,
        "{name}: normalized covariance error {worst:e}"
    );
    eprintln!(
        "{name} {switches:?}: max rel. diag err {worst_diag:.2e}, max normalized err {worst:.2e}"
    );
}

#[test]
fn xval_information_form_six_position_ideal() {
    check("six_position", slewcal::maneuver::SwitchKind::Ideal, 30.0);
}

#[test]
fn xval_information_form_six_position_flown() {
    check("six_position", slewcal::maneuver::SwitchKind::Flown, 12.0);
}

#[test]
fn xval_information_form_baseball_stitch() {
    check(
        "baseball_stitch",
        slewcal::maneuver::SwitchKind::Ideal,
        30.0,
    );
}
