//! Every measurement kind through the engines, with no engine knowing it: a fixture written
//! here (a static site, like a rate table) offers position fixes, zero-velocity updates and
//! attitude fixes, and the covariance filter and the information analysis run on it as on the
//! centrifuge. Independent truth, as in `xval_information_form`: with no process noise the
//! filter's covariance at the last update equals the information form
//! `Φ_N (P₀⁻¹ + Σᵢ Φᵢᵀ Hᵢᵀ Hᵢ Φᵢ / σᵢ²)⁻¹ Φ_Nᵀ`, built from dense products of the per-step Φ
//! and each kind's own dense H, and the analysis's information equals that sum.

use nalgebra::{DMatrix, Matrix3, Vector3};
use slewcal::analysis::InformationObserver;
use slewcal::filter::grid::breakpoints;
use slewcal::filter::{prior_covariance, run_calibration, FilterObserver, System};
use slewcal::fixture::{Fixture, Scheduled};
use slewcal::model::dynamics::{NavTransition, ProcessNoise, StepWorkspace};
use slewcal::model::earth::Geodetic;
use slewcal::model::kinematics::MotionSample;
use slewcal::model::measurement::{AttitudeFix, Measurement, PositionFix, ZeroVelocity};
use slewcal::numerics::steps_in_span;
use slewcal::scenario::Scenario;

/// The IMU at rest at a site, with three kinds of reference taken in turn every 0.25 s.
struct StaticSite {
    x_e: Vector3<f64>,
    c_site_to_e: Matrix3<f64>,
    measurements: Vec<Box<dyn Measurement>>,
}

impl Fixture for StaticSite {
    fn sample(&self, _t_s: f64) -> MotionSample {
        MotionSample {
            x_e: self.x_e,
            v_e: Vector3::zeros(),
            a_e: Vector3::zeros(),
        }
    }
    fn c_site_to_e(&self) -> Matrix3<f64> {
        self.c_site_to_e
    }
    fn measurements(&self) -> &[Box<dyn Measurement>] {
        &self.measurements
    }
    fn schedule(&self, duration_s: f64) -> Vec<Scheduled> {
        (1..)
            .map(|k| Scheduled {
                t_s: 0.25 * k as f64,
                measurement: k % 3,
            })
            .take_while(|s| s.t_s <= duration_s + 1e-9)
            .collect()
    }
}

struct Last(Option<DMatrix<f64>>, usize);
impl FilterObserver for Last {
    fn on_update(
        &mut self,
        _t_s: f64,
        _meas: &dyn Measurement,
        _prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.0 = Some(post.clone());
        self.1 += 1;
    }
}

#[test]
fn xval_position_velocity_and_attitude_fixes_against_the_information_form() {
    let mut scenario = Scenario::default();
    scenario.calibration.duration_s = 6.0;
    let thesis = scenario.system().unwrap();
    let site = Geodetic::from_degrees(34.0, 0.0, 0.0);
    let system = System {
        earth: thesis.earth,
        fixture: Box::new(StaticSite {
            x_e: site.to_ecef(),
            c_site_to_e: site.c_ned_to_ecef(),
            measurements: vec![
                Box::new(PositionFix { sigma_m: 1e-3 }),
                Box::new(ZeroVelocity { sigma_m_s: 1e-3 }),
                Box::new(AttitudeFix { sigma_rad: 1e-4 }),
            ],
        }),
        model: thesis.model,
        noise: ProcessNoise::NONE,
    };
    let n = system.model.layout().dim();
    let ni = n - 9;
    let cfg = scenario.filter_config();
    let p0 = prior_covariance(&system);
    let profile = scenario.baseball_stitch_profile(&system);

    let mut last = Last(None, 0);
    run_calibration(&system, &profile, &cfg, p0.clone(), &mut last).unwrap();
    let p_filter = last.0.unwrap();
    assert_eq!(last.1, 24, "every scheduled measurement is taken");
    let mut info = InformationObserver::new(system.model.prior_sigma());
    run_calibration(&system, &profile, &cfg, p0.clone(), &mut info).unwrap();

    // Reference: dense Φ(tᵢ, t₀) on the same grid, each kind's dense H.
    let schedule = system.fixture.schedule(cfg.duration_s);
    let grid = breakpoints(
        &schedule,
        &slewcal::maneuver::AttitudeProfile::events(&profile, cfg.duration_s),
        cfg.duration_s,
    );
    let d0 = DMatrix::from_diagonal(&p0.diagonal().map(f64::sqrt));
    let mut phi = DMatrix::<f64>::identity(n, n);
    let mut j_norm = DMatrix::<f64>::identity(n, n);
    let mut step = NavTransition::identity(ni);
    let mut ws = StepWorkspace::new(ni);
    let mut t = 0.0;
    for bp in &grid {
        let k = steps_in_span(bp.t_s - t, cfg.step_s);
        let h = (bp.t_s - t) / k as f64;
        for i in 0..k {
            let km = system.kinematics(&profile, t + (i as f64 + 0.5) * h);
            system.step_transition(&km, h, &mut ws, &mut step);
            phi = step.dense_phi() * &phi;
        }
        t = bp.t_s;
        for &m in &bp.measurements {
            let meas = system.fixture.measurements()[m].as_ref();
            let hphid = meas.observation().matrix(n) * &phi * &d0;
            j_norm += hphid.transpose() * &hphid / meas.sigma().powi(2);
        }
    }
    let j_obs = info.accumulator().normalized_information() + DMatrix::identity(n, n);
    let rel = (&j_obs - &j_norm).norm() / j_norm.norm();
    assert!(rel < 1e-10, "information differs by {rel:e}");
    let p_t0 = &d0 * j_norm.cholesky().expect("SPD").inverse() * &d0;
    let p_info = &phi * p_t0 * phi.transpose();
    let s = p_filter.diagonal().map(f64::sqrt);
    let mut worst = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            worst = worst.max((p_filter[(i, j)] - p_info[(i, j)]).abs() / (s[i] * s[j]));
        }
    }
    // As in xval_information_form: the information spans ~10 decades, so its inverse is good
    // to ~1e-16 × 1e10 in the worst direction; a wrong H or σ of any kind is an O(1) error.
    assert!(worst < 1e-8, "normalized covariance error {worst:e}");
}
