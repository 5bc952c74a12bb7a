//! The greedy optimal slew (thesis §5.1, eq. 5.9; MODEL.md "Optimal slew") against brute
//! force: at every decision of a short calibration, each candidate rate is flown through the
//! full covariance filter to the next fix, and the criterion is evaluated on the covariance
//! that results. The greedy pick must be the brute-force argmax, its scores the brute-force
//! scores, and the exact criterion's predicted drop the drop the update then produces.

use nalgebra::{DMatrix, DVector, Vector3};
use slewcal::design::{DesignedSlew, Greedy, SlewCriterion};
use slewcal::filter::{
    prior_covariance, run_calibration, run_decided_calibration, FilterConfig, FilterObserver,
};
use slewcal::maneuver::SwitchKind;
use slewcal::maneuver::{RateHistory, Reorientation};
use slewcal::scenario::Scenario;
use slewcal::study::run_missions;

struct AtFix(Vec<(f64, DMatrix<f64>, DMatrix<f64>)>);
impl FilterObserver for AtFix {
    fn on_update(
        &mut self,
        t: f64,
        _meas: &dyn slewcal::model::measurement::Measurement,
        prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.0.push((t, prior.clone(), post.clone()));
    }
}

fn check(criterion: SlewCriterion, reorient: Option<Reorientation>) {
    let scenario = Scenario::default();
    let system = scenario.system().unwrap();
    let (_, missions) = run_missions(&scenario, &system).unwrap();
    let cov = &missions[0].covectors[0];
    let lams = vec![cov.downrange_t0.clone(), cov.crossrange_t0.clone()];
    let c0 = system.fixture.c_site_to_i();
    let step = scenario.calibration.step_s;
    let levels = 3;
    let cands = DesignedSlew::candidate_grid(0.8, levels);
    let fixes = system.fixture.measurement_times(1.7);
    let p0 = prior_covariance(&system);
    let instrument = |l: &DVector<f64>| {
        let mut v = l.clone();
        v.rows_mut(0, 9).fill(0.0);
        v
    };
    let lams_i: Vec<DVector<f64>> = lams.iter().map(instrument).collect();

    // The greedy design over the short calibration.
    let mut greedy = DesignedSlew::new(
        c0,
        Greedy {
            criterion,
            covectors: lams.clone(),
            limit_rad_s: 0.8,
            levels,
        },
        reorient,
        step,
    );
    let cfg = FilterConfig {
        duration_s: *fixes.last().unwrap(),
        step_s: step,
        consider_attitude_e: None,
    };
    run_decided_calibration(
        &system,
        &mut greedy,
        &cfg,
        p0.clone(),
        &mut AtFix(Vec::new()),
    )
    .unwrap();
    let history = greedy.rate_history().to_vec();
    assert_eq!(history.len(), fixes.len() + 1);

    for (k, &t_next) in fixes.iter().enumerate() {
        // Brute force: replay the chosen history up to t_k, then each candidate to t_{k+1}.
        let mut brute = Vec::new();
        for c in &cands {
            let mut rates = history[..=k].to_vec();
            rates.push((t_next, *c));
            let replay = RateHistory::from_rows(c0, &rates, reorient).unwrap();
            let mut obs = AtFix(Vec::new());
            let cfg = FilterConfig {
                duration_s: t_next,
                step_s: step,
                consider_attitude_e: None,
            };
            run_calibration(&system, &replay, &cfg, p0.clone(), &mut obs).unwrap();
            let (_, prior, post) = obs.0.last().unwrap();
            let score = match criterion {
                SlewCriterion::Thesis => lams_i
                    .iter()
                    .map(|l| (prior.rows(0, 3) * l).norm_squared())
                    .sum::<f64>(),
                SlewCriterion::Exact => {
                    // The formula on the full P⁻ …
                    let s = prior.view((0, 0), (3, 3)).into_owned()
                        + DMatrix::identity(3, 3)
                            * system.fixture.measurements()[0].sigma().powi(2);
                    let s_inv = s.try_inverse().unwrap();
                    let formula: f64 = lams_i
                        .iter()
                        .map(|l| {
                            let hp = prior.rows(0, 3) * l;
                            hp.dot(&(&s_inv * &hp))
                        })
                        .sum();
                    // … equals the drop the Joseph update produced, up to the cancellation
                    // in λᵀP⁻λ − λᵀP⁺λ (roundoff of the total, not of the drop).
                    let total: f64 = lams_i.iter().map(|l| l.dot(&(prior * l))).sum();
                    let produced: f64 = lams_i
                        .iter()
                        .map(|l| l.dot(&(prior * l)) - l.dot(&(post * l)))
                        .sum();
                    assert!(
                        (produced - formula).abs() <= 1e-12 * total + 1e-9 * formula,
                        "drop {produced:e} vs formula {formula:e} (total {total:e})"
                    );
                    formula
                }
            };
            brute.push(score);
        }
        let best = brute.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let chosen = history[k + 1].1;
        let i = cands
            .iter()
            .position(|c| (c - chosen).norm() < 1e-12)
            .unwrap();
        assert!(
            (brute[i] - best).abs() <= 1e-9 * best.abs(),
            "{criterion:?} {reorient:?} decision {k}: greedy chose {chosen:?} scoring {:e}, brute-force best {best:e}",
            brute[i]
        );
        // The greedy's own score of its choice is the brute-force score of it.
        let predicted = greedy.scores()[k];
        assert!(
            (predicted - brute[i]).abs() <= 1e-9 * brute[i].abs(),
            "{criterion:?} {reorient:?} decision {k}: predicted {predicted:e}, produced {:e}",
            brute[i]
        );
    }
}

/// The improved slew's reorientations inside the short run: an ideal 90° x-jump inside the
/// second fix interval, and a flown turn across the second and third.
fn reorientations() -> [Option<Reorientation>; 3] {
    [
        None,
        Some(Reorientation {
            t_s: 0.6,
            rotation_p: Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
            kind: SwitchKind::Ideal,
            turn_s: 0.0,
        }),
        Some(Reorientation {
            t_s: 0.5,
            rotation_p: Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
            kind: SwitchKind::Flown,
            turn_s: 0.5,
        }),
    ]
}

#[test]
fn xval_greedy_thesis_criterion_equals_brute_force() {
    for r in reorientations() {
        check(SlewCriterion::Thesis, r);
    }
}

#[test]
fn xval_greedy_exact_criterion_equals_brute_force_and_its_drop() {
    for r in reorientations() {
        check(SlewCriterion::Exact, r);
    }
}
