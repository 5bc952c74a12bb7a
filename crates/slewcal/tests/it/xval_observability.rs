//! Observability facts of MODEL.md and thesis §6.1 that any correct implementation shows.

use slewcal::scenario::Scenario;
use slewcal::study::run_named_calibration;

const RATE_DEPENDENT_GYRO: [&str; 3] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_nonorthogonality",
];

fn rate_dependent_gyro_states(scenario: &Scenario) -> Vec<(String, usize)> {
    let system = scenario.system().unwrap();
    let layout = system.model.layout();
    RATE_DEPENDENT_GYRO
        .iter()
        .flat_map(|b| ["x", "y", "z"].map(|a| format!("{b}_{a}")))
        .map(|s| {
            let i = layout.index_of(&s).unwrap();
            (s, i)
        })
        .collect()
}

/// With ω = 0 throughout, the gyro errors that multiply ω never enter the dynamics, so their
/// 1σ must stay *exactly* at the prior (thesis §6.1, Figures 6-1, 6-2, 6-4).
#[test]
fn xval_zero_rate_leaves_rate_dependent_gyro_errors_at_prior() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    for name in ["stabilized", "six_position"] {
        let run = run_named_calibration(&scenario, &system, name).unwrap();
        let s0 = &run.record.sigma[0];
        let sf = run.record.final_sigma();
        for (state, i) in rate_dependent_gyro_states(&scenario) {
            assert_eq!(sf[i], s0[i], "{name}: {state} moved");
            for s in &run.record.sigma {
                assert_eq!(s[i], s0[i], "{name}: {state} moved during the run");
            }
        }
        // ... while the accelerometer errors are observed (thesis §6.1).
        let i = system.model.layout().index_of("accel_bias_z").unwrap();
        assert!(sf[i] < 0.5 * s0[i], "{name}: accel_bias_z not observed");
    }
}

/// The relative slack below [`common_misalignment_limit`]: a prior-normalized information μ
/// along z lowers the bound by the factor 1/√(1 + μ); the analysis counts μ ≤ 1e-6 as
/// unobservable, and along this analytic z the stitch leaves μ ≈ 1.2e-6 (its σ is 6e-7 below
/// the limit).
const LEAK: f64 = 1e-5;

/// The limit the unobservable common misalignment about platform axis `k` sets (MODEL.md: a
/// common rotation of both triads, with the matching attitude error, only redefines the
/// platform frame). Along the null direction z = (gyro misalignment e_k, accelerometer
/// misalignment e_k, attitude C_P^E(0) e_k) the fixes add nothing, so whatever they tell about
/// the other directions, the final covariance is at least the prior conditioned on everything
/// but z: `z zᵀ / (zᵀ P₀⁻¹ z)`, and process noise only adds to it. For each of the three
/// misalignment states (gyro and accelerometer, axis k) that gives the same smallest 1σ,
/// `1 / √(1/σ²_gm + 1/σ²_am + |C e_k|²/σ²_φ)` with |C e_k| = 1.
///
/// "Nothing" is to within the leak of the discretized model and of the Earth's rotation during
/// the calibration, a little information along z, for which the tests allow [`LEAK`].
fn common_misalignment_limit(scenario: &Scenario) -> f64 {
    let p = |key: &str| scenario.prior.0[key].states(3)[0];
    (p("gyro_misalignment_rad").powi(-2)
        + p("accel_misalignment_rad").powi(-2)
        + p("attitude_rad").powi(-2))
    .powf(-0.5)
}

/// The baseball stitch excites all three body rates, so it observes every one of the nine
/// rate-dependent gyro errors; only the common misalignment limits the gyro misalignment.
///
/// * Gyro misalignment (thesis §6.1; the README: "gyro misalignment under the stitch stops at
///   ≈ 5e-5 rad, the prior of the accelerometer misalignment"): never below the limit of
///   [`common_misalignment_limit`] (a physical bound), and within 2.5 % of it.
/// * Scale factor and non-orthogonality, which nothing unobservable holds back: improved at
///   least tenfold (Δ ≥ 1 decade; the README's Δ table shows 1.16 to 2.01).
#[test]
fn xval_baseball_stitch_observes_every_rate_dependent_gyro_error() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let run = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let s0 = &run.record.sigma[0];
    let sf = run.record.final_sigma();
    let limit = common_misalignment_limit(&scenario);
    for (state, i) in rate_dependent_gyro_states(&scenario) {
        if state.starts_with("gyro_misalignment") {
            assert!(
                sf[i] >= limit * (1.0 - LEAK) && sf[i] <= 1.025 * limit,
                "{state}: 1σ {:.9e}, the common-misalignment limit {limit:.9e}",
                sf[i]
            );
        } else {
            let improvement = (s0[i] / sf[i]).log10();
            assert!(
                improvement >= 1.0,
                "{state}: log10 improvement {improvement}"
            );
        }
    }
}

/// The stitch turns about its x axis at the constant 2ω, so gyro bias x and scale factor x
/// are inseparable along (b_x, s_x) = (1, −1/(2ω)) (MODEL.md). Conditioned on everything else,
/// b_x keeps `1/√(1/σ_b² + (2ω)⁻²/σ_s²)`, which with a bias prior of 4.8e-7 rad/s against
/// 2e-4 of scale factor is the prior to 1.1e-6: the stitch cannot improve it.
#[test]
fn xval_baseball_stitch_cannot_observe_gyro_bias_x() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let run = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let i = system.model.layout().index_of("gyro_bias_x").unwrap();
    let (sb, ss) = (
        scenario.prior.0["gyro_bias_rad_s"].states(3)[0],
        scenario.prior.0["gyro_scale_factor"].states(3)[0],
    );
    let c = 1.0 / (2.0 * scenario.baseball_stitch.rate_rad_s);
    let limit = (sb.powi(-2) + (c / ss).powi(2)).powf(-0.5);
    let sf = run.record.final_sigma()[i];
    assert!(limit > sb * (1.0 - 2e-6));
    assert!(
        sf >= limit * (1.0 - 1e-9) && sf <= sb * (1.0 + 1e-12),
        "gyro_bias_x: 1σ {sf:e}, limit {limit:e}, prior {sb:e}"
    );
}

/// Thesis §6.1: the slew cannot improve accelerometer misalignment (it is a common rotation
/// with attitude, MODEL.md): it stays within 2.5 % of [`common_misalignment_limit`], a mere
/// 0.6 % below its prior. The ideal six-position dwell, whose known jumps act as an attitude
/// reference, observes it (the README: the dwell "observes the accelerometer errors best"):
/// at least tenfold (its Δ table shows 1.09 to 1.26 decades).
#[test]
fn xval_accel_misalignment_needs_the_ideal_dwell() {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let bb = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let dwell = run_named_calibration(&scenario, &system, "six_position").unwrap();
    let limit = common_misalignment_limit(&scenario);
    for axis in ["x", "y", "z"] {
        let i = system
            .model
            .layout()
            .index_of(&format!("accel_misalignment_{axis}"))
            .unwrap();
        let prior = bb.record.sigma[0][i];
        let sigma_bb = bb.record.final_sigma()[i];
        assert!(
            sigma_bb >= limit * (1.0 - LEAK) && sigma_bb <= 1.025 * limit,
            "stitch: accel_misalignment_{axis} 1σ {sigma_bb:.9e}, limit {limit:.9e}"
        );
        assert!(limit > 0.99 * prior);
        let impr_dwell = (prior / dwell.record.final_sigma()[i]).log10();
        assert!(
            impr_dwell >= 1.0,
            "dwell improved accel_misalignment_{axis} by only {impr_dwell}"
        );
    }
}
