//! The miss covectors against the nonlinear truth (thesis eq. 2.31; MODEL.md "Mission and
//! covector"): for each instrument-error state, fly the mission navigating with an IMU that has
//! a small error of that kind only, and compare the navigated position error at the nominal
//! impact time (projected on downrange and crossrange, and carried to the ground) with
//! `λ(t₀)ᵀ δ`.
//!
//! The reference is `mission::navigated_impact`, the nonlinear strapdown navigator of
//! `slewcal::truth` (RK4 on position, velocity and the attitude quaternion, 0.02 s) fed with
//! the true flight's readings plus the error,
//! differenced at `±δ` so that second-order effects and common integration errors cancel.

use nalgebra::DVector;
use slewcal::earth::Earth;
use slewcal::instrument::{ErrorModel, ThesisPriors};
use slewcal::mission::{
    fly, miss_covectors, navigated_impact, CovectorConfig, CovectorForm, FlightSpec,
    MissionPlatform,
};

fn default_spec() -> FlightSpec {
    FlightSpec {
        launch: slewcal::earth::Geodetic::from_degrees(42.36, -71.09, 0.0),
        azimuth_deg: 90.0,
        initial_speed_m_s: 1.0,
        thrust_g: 8.0,
        burnout_altitude_m: 30_000.0,
        impact_altitude_m: 0.0,
        step_s: 1.0,
        max_time_s: 5000.0,
    }
}

fn check_platform(platform: MissionPlatform) {
    let earth = Earth::default();
    let priors = ThesisPriors::default();
    let model = ErrorModel::thesis(&priors);
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let forms = [CovectorForm::FixedTime, CovectorForm::GroundImpact];
    let cov = miss_covectors(
        &model,
        &flight,
        &platform,
        &forms,
        &CovectorConfig::default(),
    );
    let axes = flight.miss_axes();
    let sigma0 = model.prior_sigma();
    let n = model.layout().dim();
    let names = model.layout().state_names();

    for (f, form) in forms.iter().enumerate() {
        // Scale of the problem: the largest miss per prior 1σ of any instrument state.
        let scale = model
            .layout()
            .instrument_range()
            .map(|j| {
                (cov[f].downrange_t0[j]
                    .abs()
                    .max(cov[f].crossrange_t0[j].abs()))
                    * sigma0[j]
            })
            .fold(0.0, f64::max);
        let mut worst = 0.0f64;
        for j in model.layout().instrument_range() {
            // Small enough for the miss to be linear, large enough to stand above roundoff.
            let delta = 1e-2 * sigma0[j];
            let mut theta = DVector::zeros(n);
            theta[j] = delta;
            let plus = navigated_impact(&earth, &model, &flight, &platform, &theta, 0.02);
            let minus = navigated_impact(&earth, &model, &flight, &platform, &(-theta), 0.02);
            let dx = (plus - minus) / (2.0 * delta);
            let dx = match form {
                CovectorForm::FixedTime => dx,
                CovectorForm::GroundImpact => {
                    dx - axes.v_impact_e * (axes.u_up.dot(&dx) / axes.u_up.dot(&axes.v_impact_e))
                }
            };
            for (k, (u, lam)) in [
                (axes.u_dr, &cov[f].downrange_t0),
                (axes.u_cr, &cov[f].crossrange_t0),
            ]
            .into_iter()
            .enumerate()
            {
                let numerical = u.dot(&dx) * sigma0[j];
                let analytic = lam[j] * sigma0[j];
                let err = (numerical - analytic).abs();
                // 1e-3 of the term itself, or 1e-6 of the mission's largest term for the
                // (near-)zero ones.
                let tol = 1e-3 * analytic.abs().max(1e-3 * scale);
                worst = worst.max(err / analytic.abs().max(1e-3 * scale));
                assert!(
                    err <= tol,
                    "{platform:?} {form:?} {} {}: numerical {numerical:.6e} m/σ vs λ {analytic:.6e} m/σ",
                    names[j],
                    ["downrange", "crossrange"][k]
                );
            }
        }
        eprintln!(
            "{platform:?} {form:?}: worst relative error {worst:.2e} (scale {scale:.3e} m per σ)"
        );
    }
}

#[test]
fn xval_covector_matches_nonlinear_navigation_stabilized() {
    check_platform(MissionPlatform::Stabilized);
}

#[test]
fn xval_covector_matches_nonlinear_navigation_slewing() {
    check_platform(MissionPlatform::Slewing { rate_rad_s: 0.8 });
}

/// The default covector sweep (coarse RK4 steps with Gauss–Legendre quadrature) is converged:
/// a ten times finer sweep changes no miss sensitivity by more than 1e-4 of the mission's
/// largest term (per prior 1σ).
#[test]
fn prop_covector_sweep_is_converged() {
    let earth = Earth::default();
    let model = ErrorModel::thesis(&ThesisPriors::default());
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let sigma0 = model.prior_sigma();
    let coarse_cfg = CovectorConfig::default();
    let fine_cfg = CovectorConfig {
        step_s: coarse_cfg.step_s / 10.0,
        gauss_points: 8,
    };
    for platform in [
        MissionPlatform::Stabilized,
        MissionPlatform::Slewing { rate_rad_s: 0.8 },
    ] {
        let forms = [CovectorForm::FixedTime, CovectorForm::GroundImpact];
        let coarse = miss_covectors(&model, &flight, &platform, &forms, &coarse_cfg);
        let fine = miss_covectors(&model, &flight, &platform, &forms, &fine_cfg);
        for (c, f) in coarse.iter().zip(&fine) {
            for (lc, lf) in [
                (&c.downrange_t0, &f.downrange_t0),
                (&c.crossrange_t0, &f.crossrange_t0),
            ] {
                let scale = model
                    .layout()
                    .instrument_range()
                    .map(|j| (lf[j] * sigma0[j]).abs())
                    .fold(0.0, f64::max);
                for j in model.layout().instrument_range() {
                    let d = ((lc[j] - lf[j]) * sigma0[j]).abs();
                    assert!(
                        d <= 1e-4 * scale,
                        "{platform:?} {:?} state {j}: {d:e} of {scale:e}",
                        c.form
                    );
                }
            }
        }
    }
}
