//! The miss covectors against the nonlinear truth (thesis eq. 2.31; MODEL.md "Mission and
//! covector"): for each instrument-error state, fly the mission navigating with an IMU that has
//! a small error of that kind only, and compare the navigated position error at the nominal
//! impact time (projected on downrange and crossrange, and carried to the ground) with
//! `λ(t₀)ᵀ δ`.
//!
//! The reference is `mission::navigated_impact`, the nonlinear strapdown navigator of
//! `slewcal::sim::truth` (RK4 on position, velocity and the attitude quaternion, 0.02 s) fed with
//! the true flight's readings plus the error,
//! differenced at `±δ` so that second-order effects and common integration errors cancel.

use nalgebra::{DVector, Vector3};
use slewcal::mission::{
    fly, miss_covectors, CovectorConfig, CovectorForm, FlightSpec, MissionPlatform,
};
use slewcal::model::earth::Earth;
use slewcal::model::instrument::ErrorModel;
use slewcal::sim::impact::navigated_impact;

fn default_spec() -> FlightSpec {
    FlightSpec {
        launch: slewcal::model::earth::Geodetic::from_degrees(42.36, -71.09, 0.0),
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
    let model = ErrorModel::thesis();
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let forms = [CovectorForm::FixedTime, CovectorForm::GroundImpact];
    let cov = miss_covectors(
        &model,
        &flight,
        &platform,
        &forms,
        &CovectorConfig::default(),
    )
    .unwrap();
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
    let model = ErrorModel::thesis();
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
        let coarse = miss_covectors(&model, &flight, &platform, &forms, &coarse_cfg).unwrap();
        let fine = miss_covectors(&model, &flight, &platform, &forms, &fine_cfg).unwrap();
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

/// The local north, east and up unit vectors in E at a geodetic latitude and longitude,
/// written out here (not through `slewcal::model::earth`).
fn local_axes(latitude_rad: f64, longitude_rad: f64) -> [Vector3<f64>; 3] {
    let (sl, cl) = latitude_rad.sin_cos();
    let (so, co) = longitude_rad.sin_cos();
    [
        Vector3::new(-sl * co, -sl * so, cl),
        Vector3::new(-so, co, 0.0),
        Vector3::new(cl * co, cl * so, sl),
    ]
}

/// The impact frame: up is the geodetic normal at the impact (from its latitude and
/// longitude), downrange the unit horizontal part of the impact velocity, crossrange
/// up × downrange; the three are orthonormal and right-handed, downrange and crossrange
/// horizontal, and downrange points along the flight.
#[test]
fn xval_miss_axes_are_orthonormal_and_horizontal() {
    let earth = Earth::default();
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let axes = flight.miss_axes();
    let g = slewcal::model::earth::ecef_to_geodetic(&flight.impact().x_e);
    let [north, east, up] = local_axes(g.latitude_rad, g.longitude_rad);
    let v = flight.impact().v_e;
    assert!((axes.u_up - up).norm() < 1e-12, "up {:?}", axes.u_up);
    for (name, u) in [("up", axes.u_up), ("dr", axes.u_dr), ("cr", axes.u_cr)] {
        assert!((u.norm() - 1.0).abs() < 1e-12, "|u_{name}| = {}", u.norm());
    }
    assert!(axes.u_dr.dot(&up).abs() < 1e-12, "downrange not horizontal");
    assert!(
        axes.u_cr.dot(&up).abs() < 1e-12,
        "crossrange not horizontal"
    );
    assert!(axes.u_dr.dot(&axes.u_cr).abs() < 1e-12);
    assert!(
        (axes.u_dr.cross(&axes.u_cr) - up).norm() < 1e-12,
        "not right-handed"
    );
    // Downrange is the azimuth of the velocity, crossrange 90° to its left.
    let azimuth = v.dot(&east).atan2(v.dot(&north));
    let (s, c) = azimuth.sin_cos();
    assert!((axes.u_dr - (north * c + east * s)).norm() < 1e-12);
    assert!((axes.u_cr - (north * s - east * c)).norm() < 1e-12);
    assert!(axes.u_dr.dot(&v) > 0.0);
    // The impact is steep (a lofted flight): the full velocity is far from horizontal, so a
    // downrange axis along it would differ from this one by a large angle.
    assert!(v.normalize().dot(&axes.u_dr) < 0.9);
}

/// Downrange and crossrange miss measured on the ellipsoid, independently of the code's miss
/// axes: fly the mission navigating with an IMU that has a small combination of every
/// instrument error, take the geodesic from the nominal impact point to the navigated one
/// (WGS-84, Karney's inverse in geographiclib), and split its length along the flight's
/// azimuth at impact (that of the velocity's horizontal part) and across it (to the left).
/// The navigated point is, for the fixed-time miss, the footprint of the navigated position
/// at the nominal impact time; for the ground-impact miss, where that position carried along
/// the impact velocity meets the ellipsoid. The misses of ±θ are differenced, so that
/// second-order effects and common integration errors cancel, and compared with λ(t₀)ᵀθ.
#[test]
fn xval_miss_along_and_across_the_geodesic_matches_the_covectors() {
    use geographiclib_rs::{Geodesic, InverseGeodesic};
    let earth = Earth::default();
    let model = ErrorModel::thesis();
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let sigma0 = model.prior_sigma();
    let n = model.layout().dim();
    let v = flight.impact().v_e;
    let g0 = slewcal::model::earth::ecef_to_geodetic(&flight.impact().x_e);
    let [north, east, up] = local_axes(g0.latitude_rad, g0.longitude_rad);
    let flight_azimuth_deg = v.dot(&east).atan2(v.dot(&north)).to_degrees();
    let geodesic = Geodesic::wgs84();
    // (downrange, crossrange) of a point near the impact: along and across the geodesic.
    let miss = |x: &Vector3<f64>| {
        let g = slewcal::model::earth::ecef_to_geodetic(x);
        let (s12, azi1, _, _): (f64, f64, f64, f64) = geodesic.inverse(
            g0.latitude_rad.to_degrees(),
            g0.longitude_rad.to_degrees(),
            g.latitude_rad.to_degrees(),
            g.longitude_rad.to_degrees(),
        );
        let a = (azi1 - flight_azimuth_deg).to_radians();
        (s12 * a.cos(), -s12 * a.sin())
    };
    // Carry a point along the impact velocity to the ellipsoid (geodetic height 0).
    let to_ground = |x: &Vector3<f64>| {
        let mut tau = 0.0;
        for _ in 0..20 {
            let h = slewcal::model::earth::ecef_to_geodetic(&(x + v * tau)).height_m;
            tau -= h / v.dot(&up);
        }
        let p = x + v * tau;
        assert!(slewcal::model::earth::ecef_to_geodetic(&p).height_m.abs() < 1e-6);
        p
    };
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0x5eed);
    let mut uniform = move || rand::Rng::gen_range(&mut rng, -1.0..1.0);
    let forms = [CovectorForm::FixedTime, CovectorForm::GroundImpact];
    for platform in [
        MissionPlatform::Stabilized,
        MissionPlatform::Slewing { rate_rad_s: 0.8 },
    ] {
        let cov = miss_covectors(
            &model,
            &flight,
            &platform,
            &forms,
            &CovectorConfig::default(),
        )
        .unwrap();
        for _ in 0..3 {
            // Every instrument error at up to 1e-2 of its prior 1σ: a miss of metres.
            let mut theta = DVector::zeros(n);
            for j in model.layout().instrument_range() {
                theta[j] = 1e-2 * sigma0[j] * uniform();
            }
            let plus = navigated_impact(&earth, &model, &flight, &platform, &theta, 0.02);
            let minus = navigated_impact(&earth, &model, &flight, &platform, &(-&theta), 0.02);
            for (c, form) in cov.iter().zip(forms) {
                let (p, m) = match form {
                    CovectorForm::FixedTime => (miss(&plus), miss(&minus)),
                    CovectorForm::GroundImpact => {
                        (miss(&to_ground(&plus)), miss(&to_ground(&minus)))
                    }
                };
                let measured = [0.5 * (p.0 - m.0), 0.5 * (p.1 - m.1)];
                let predicted = [c.downrange_t0.dot(&theta), c.crossrange_t0.dot(&theta)];
                let scale = predicted[0].abs().max(predicted[1].abs());
                for k in 0..2 {
                    assert!(
                        (measured[k] - predicted[k]).abs() <= 1e-3 * scale,
                        "{platform:?} {form:?} {}: geodesic {:.6} m, λᵀθ {:.6} m",
                        ["downrange", "crossrange"][k],
                        measured[k],
                        predicted[k]
                    );
                }
            }
        }
    }
}

/// More covectors than one sweep carries (8) are swept in batches, each column exactly as if
/// alone; a quadrature rule outside 1 … MAX_GAUSS_POINTS is an error, not a panic.
#[test]
fn prop_covector_batches_and_bad_rule() {
    use nalgebra::DMatrix;
    use slewcal::mission::{propagate_covectors, MissionError};
    let earth = Earth::default();
    let model = ErrorModel::thesis();
    let flight = fly(&earth, &default_spec(), 75.0).unwrap();
    let platform = MissionPlatform::Slewing { rate_rad_s: 0.8 };
    let profile = platform.profile(&flight.spec.launch);
    let n = model.layout().dim();
    // 11 columns: unit covectors on the first 9 navigation rows, and two mixed ones.
    let lam_tf = DMatrix::from_fn(n, 11, |r, c| match c {
        0..=8 => f64::from(u8::from(r == c)),
        _ => (r as f64 * 0.37 + c as f64).sin() * f64::from(u8::from(r < 9)),
    });
    let config = CovectorConfig {
        step_s: 5.0,
        ..CovectorConfig::default()
    };
    let all = propagate_covectors(&model, &flight, profile.as_ref(), &lam_tf, &config).unwrap();
    for c in 0..11 {
        let one = lam_tf.columns(c, 1).into_owned();
        let alone = propagate_covectors(&model, &flight, profile.as_ref(), &one, &config).unwrap();
        assert_eq!(all.column(c), alone.column(0), "column {c}");
    }
    let bad = CovectorConfig {
        gauss_points: slewcal::numerics::MAX_GAUSS_POINTS + 1,
        ..config
    };
    assert!(matches!(
        propagate_covectors(&model, &flight, profile.as_ref(), &lam_tf, &bad),
        Err(MissionError::CovectorGaussPoints { .. })
    ));
}

/// The covector sweep of terms of other sizes against the thesis's three-state terms, which
/// describe some of the same errors through other code (specialized transpose products): the
/// diagonal of a scale matrix is the scale factor, `δK_ii = s_i`, and a misalignment is its
/// antisymmetric part, `[m×] = δK`, so `λ(m_z) = λ(K_yx) − λ(K_xy)` (and cyclically).
#[test]
fn xval_matrix_terms_sweep_as_the_thesis_terms_they_contain() {
    let mut scenario = slewcal::scenario::Scenario::default();
    scenario.model.terms = [
        "gyro_scale_factor",
        "gyro_misalignment",
        "gyro_scale_matrix",
        "accel_scale_factor",
        "accel_scale_matrix",
        "gyro_bias",
        "accel_bias",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let summary = slewcal::study::run_missions_study(&scenario)
        .unwrap()
        .summary();
    assert!(!summary.missions.is_empty());
    // Not vacuous: the compared sensitivities are far from zero.
    let m0 = &summary.missions[0].sensitivity.downrange;
    assert!(m0["gyro_scale_factor_x"].abs() > 1.0 && m0["gyro_misalignment_y"].abs() > 1.0);
    for m in &summary.missions {
        for lam in [&m.sensitivity.downrange, &m.sensitivity.crossrange] {
            let close = |a: f64, b: f64, what: &str| {
                let scale = a.abs().max(b.abs()).max(1e-30);
                assert!(
                    (a - b).abs() <= 1e-9 * scale,
                    "{} {what}: {a} vs {b}",
                    m.name
                );
            };
            for (i, x) in ["x", "y", "z"].iter().enumerate() {
                close(
                    lam[&format!("gyro_scale_matrix_{x}{x}")],
                    lam[&format!("gyro_scale_factor_{x}")],
                    "gyro diagonal",
                );
                close(
                    lam[&format!("accel_scale_matrix_{x}{x}")],
                    lam[&format!("accel_scale_factor_{x}")],
                    "accel diagonal",
                );
                let (j, k) = (["y", "z", "x"][i], ["z", "x", "y"][i]);
                close(
                    lam[&format!("gyro_scale_matrix_{k}{j}")]
                        - lam[&format!("gyro_scale_matrix_{j}{k}")],
                    lam[&format!("gyro_misalignment_{x}")],
                    "misalignment",
                );
            }
        }
    }
}
