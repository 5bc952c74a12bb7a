//! The position-fix update under ill-conditioning: fixes of 1e-6 m (the smallest
//! `centrifuge.fix_sigma_m` a scenario accepts) against a 10 m position prior (the first update
//! shrinks the position variance by 14 decades), ten per arm revolution over 30 s, the
//! covariance's smallest eigenvalue (in correlation form) tracked.
//!
//! Independent truth: for a fix `z = δx + ν` with `R = σ² I`, the updated position block is
//! `(P⁻_xx⁻¹ + R⁻¹)⁻¹ = R (P⁻_xx + R)⁻¹ P⁻_xx` (the information form of one update), computed
//! here from the 3 × 3 prior block alone, without cancellation.
//!
//! The Joseph form holds it to ~1e-14 σ². The short form `P − K H P` forms the first
//! update's position variance, 1e-12 m², as the difference of two numbers of 100 m² and keeps
//! their roundoff, 2.3e-2 σ² here (about 2 σ² with fixes of 1e-7 m). With the default 1 mm
//! fixes the two forms agree within the regress pins' 1e-6: every other test of the crate
//! passes with the short form.

use nalgebra::{DMatrix, Matrix3};
use slewcal::filter::{prior_covariance, run_calibration, FilterObserver};
use slewcal::scenario::Scenario;

const SIGMA_M: f64 = 1e-6;
const POS: usize = slewcal::model::state::nav::POSITION_ROW;

struct Check {
    fixes: usize,
    /// Largest error of the updated position block against the information form, relative
    /// to σ².
    worst_position: f64,
    /// Smallest eigenvalue of the updated covariance in correlation form.
    min_correlation_eigenvalue: f64,
    not_positive_definite: usize,
}

impl FilterObserver for Check {
    fn on_update(
        &mut self,
        _t_s: f64,
        _meas: &dyn slewcal::model::measurement::Measurement,
        prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.fixes += 1;
        let r = SIGMA_M * SIGMA_M;
        let p_xx: Matrix3<f64> = prior.fixed_view::<3, 3>(POS, POS).into_owned();
        let s = (p_xx + Matrix3::identity() * r)
            .cholesky()
            .expect("S is SPD");
        let want = s.solve(&p_xx) * r;
        let want = 0.5 * (want + want.transpose());
        let got: Matrix3<f64> = post.fixed_view::<3, 3>(POS, POS).into_owned();
        self.worst_position = self.worst_position.max((got - want).amax() / r);
        let d = DMatrix::from_diagonal(&post.diagonal().map(|v| 1.0 / v.abs().sqrt()));
        let c = &d * post * &d;
        let e = c.symmetric_eigenvalues().min();
        self.min_correlation_eigenvalue = self.min_correlation_eigenvalue.min(e);
        if post.clone().cholesky().is_none() || post.diagonal().iter().any(|v| *v <= 0.0) {
            self.not_positive_definite += 1;
        }
    }
}

#[test]
fn xval_position_update_is_exact_and_positive_definite_under_ill_conditioning() {
    let mut scenario = Scenario::default();
    scenario.centrifuge.fix_sigma_m = SIGMA_M;
    scenario.centrifuge.fixes_per_revolution = 10;
    scenario.validate().unwrap();
    let system = scenario.system().unwrap();
    let mut check = Check {
        fixes: 0,
        worst_position: 0.0,
        min_correlation_eigenvalue: f64::INFINITY,
        not_positive_definite: 0,
    };
    let mut profile = scenario.profile("baseball_stitch", &system).unwrap();
    let rec = run_calibration(
        &system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut check,
    )
    .unwrap();
    eprintln!(
        "{} fixes of {SIGMA_M} m: position block within {:.2e} σ² of the information form, \
         smallest correlation eigenvalue {:.3e}",
        check.fixes, check.worst_position, check.min_correlation_eigenvalue
    );
    assert!(check.fixes > 100, "{} fixes", check.fixes);
    assert_eq!(
        check.not_positive_definite, 0,
        "updates that lost definiteness"
    );
    assert!(check.min_correlation_eigenvalue > 0.0);
    assert!(
        check.worst_position < 1e-6,
        "position block off by {:e} σ²",
        check.worst_position
    );
    assert!(rec.p_final.clone().cholesky().is_some());
}
