//! A one-hour calibration (360,000 steps of 0.01 s): the covariance stays symmetric and
//! positive definite throughout.

use nalgebra::DMatrix;
use slewcal::filter::{prior_covariance, run_calibration, FilterObserver};
use slewcal::scenario::Scenario;

struct Checker {
    fixes: usize,
    worst_asymmetry: f64,
    checked: usize,
    min_normalized_eigenvalue: f64,
}

impl FilterObserver for Checker {
    fn on_update(
        &mut self,
        _t_s: f64,
        _meas: &dyn slewcal::model::measurement::Measurement,
        prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.fixes += 1;
        for p in [prior, post] {
            let asym = (p - p.transpose()).amax();
            self.worst_asymmetry = self.worst_asymmetry.max(asym);
        }
        if self.fixes.is_multiple_of(100) {
            // PD in correlation form (the raw P spans ~20 decades).
            let d = DMatrix::from_diagonal(&post.diagonal().map(|v| 1.0 / v.sqrt()));
            let c = &d * post * &d;
            let e = c.symmetric_eigenvalues().min();
            assert!(
                post.clone().cholesky().is_some(),
                "P not PD at fix {}",
                self.fixes
            );
            self.min_normalized_eigenvalue = self.min_normalized_eigenvalue.min(e);
            self.checked += 1;
        }
    }
}

#[test]
fn prop_one_hour_calibration_keeps_p_symmetric_positive_definite() {
    let mut scenario = Scenario::default();
    scenario.calibration.duration_s = 3600.0;
    let system = scenario.system().unwrap();
    let mut profile = scenario.profile("baseball_stitch", &system).unwrap();
    let mut checker = Checker {
        fixes: 0,
        worst_asymmetry: 0.0,
        checked: 0,
        min_normalized_eigenvalue: f64::INFINITY,
    };
    let rec = run_calibration(
        &system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut checker,
    )
    .unwrap();
    assert!(rec.n_steps >= 360_000, "{} steps", rec.n_steps);
    assert_eq!(checker.worst_asymmetry, 0.0);
    assert!(checker.checked > 80);
    assert!(checker.min_normalized_eigenvalue > 0.0);
    assert!(rec.p_final.clone().cholesky().is_some());
    assert!(rec.p_final.iter().all(|v| v.is_finite()));
    eprintln!(
        "1 h: {} steps, {} fixes, min eigenvalue of the correlation matrix {:.3e}",
        rec.n_steps, rec.n_fixes, checker.min_normalized_eigenvalue
    );
}
