//! The floor of a maneuver class (issue 13, "The bound"; `slewcal::design::floor`): its null
//! space on the default centrifuge, the conditioning formula against independent computations,
//! and a long calibration approaching it from above. Every test prints its figures
//! (`cargo test --release -p slewcal --test it xval_floor -- --nocapture`).

use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use slewcal::analysis::InformationObserver;
use slewcal::design::floor::{
    conditioned_covariance, floor_index_m2, unobservable_subspace, Floor, ManeuverClass, NullSpace,
};
use slewcal::filter::{prior_covariance, run_calibration, FilterConfig, NoObserver, System};
use slewcal::maneuver::{RateHistory, Reorientation, SwitchKind};
use slewcal::mission::{CovectorForm, MissCovectors, MissionRun};
use slewcal::model::state::NAV_DIM;
use slewcal::scenario::Scenario;
use slewcal::study::run_missions;

struct Setup {
    scenario: Scenario,
    system: System,
    missions: Vec<MissionRun>,
}

impl Setup {
    fn new(scenario: Scenario) -> Self {
        let system = scenario.system().unwrap();
        let (_, missions) = run_missions(&scenario, &system).unwrap();
        Self {
            scenario,
            system,
            missions,
        }
    }

    /// Every mission's fixed_time covectors, in the scenario's order.
    fn covectors(&self) -> Vec<&MissCovectors> {
        self.missions
            .iter()
            .map(|m| {
                m.covectors
                    .iter()
                    .find(|c| c.form == CovectorForm::FixedTime)
                    .unwrap()
            })
            .collect()
    }

    fn names(&self) -> Vec<String> {
        self.system.model.layout().state_names()
    }

    /// The common rotation about platform axis μ (MODEL.md "Other analyses"): gyro and accel
    /// misalignment μ and the attitude error φ = C_P^E(0) μ (the platform starts in the site's
    /// axes): it only redefines the platform frame.
    fn common_rotation(&self, mu: Vector3<f64>) -> DVector<f64> {
        let names = self.names();
        let phi = self.system.fixture.c_site_to_i() * mu;
        let mut v = DVector::zeros(names.len());
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            for (name, val) in [
                (format!("gyro_misalignment_{axis}"), mu[k]),
                (format!("accel_misalignment_{axis}"), mu[k]),
                (format!("attitude_{axis}"), phi[k]),
            ] {
                v[names.iter().position(|s| *s == name).unwrap()] = val;
            }
        }
        v
    }

    /// The three common rotations as columns (physical units).
    fn common_rotations(&self) -> DMatrix<f64> {
        let cols: Vec<DVector<f64>> = [Vector3::x(), Vector3::y(), Vector3::z()]
            .into_iter()
            .map(|mu| self.common_rotation(mu))
            .collect();
        DMatrix::from_columns(&cols)
    }

    /// A seeded random slew within ±0.8 rad/s, a knot every second, from the site's axes.
    fn random_slew(
        &self,
        seed: u64,
        duration_s: f64,
        reorient: Option<Reorientation>,
    ) -> RateHistory {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut h = RateHistory::new(
            0.0,
            self.system.fixture.c_site_to_i(),
            Vector3::zeros(),
            reorient,
        );
        let n = duration_s.ceil() as usize;
        for k in 1..=n {
            h.ramp_to(
                (k as f64).min(duration_s),
                Vector3::from_fn(|_, _| rng.gen_range(-0.8..=0.8)),
            );
        }
        h.hold();
        h
    }
}

/// Singular values of `Q_aᵀ Q_b` for orthonormal bases of the column spaces of `a` and `b`
/// (in prior-normalized coordinates): the cosines of the principal angles.
fn principal_cosines(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DVector<f64> {
    let qa = a.clone().qr().q().columns(0, a.ncols()).into_owned();
    let qb = b.clone().qr().q().columns(0, b.ncols()).into_owned();
    (qa.transpose() * qb).singular_values()
}

fn print_null_space(label: &str, ns: &NullSpace) {
    println!(
        "{label}: {} maneuvers, null space dim {}, threshold {:.3e}, largest null μ {:?}, \
         smallest observed μ {:?}",
        ns.maneuvers.len(),
        ns.dim(),
        ns.threshold,
        ns.largest_null_information,
        ns.smallest_observed_information
    );
    for c in &ns.combinations {
        println!("  {c}   (μ = {:.3e})", c.normalized_information);
    }
}

/// Flown motion only: what none of the rich set observes is exactly the three common
/// rotations of both triads, with a margin of decades on both sides of the threshold; with
/// ideal reorientations (about x, y, z) nothing is left.
#[test]
fn xval_flown_class_null_space_is_the_common_rotation() {
    let s = Setup::new(Scenario::default());
    let config = s.scenario.filter_config();
    let t = std::time::Instant::now();
    let ns = unobservable_subspace(&s.system, &config, &ManeuverClass::flown()).unwrap();
    let elapsed = t.elapsed();
    print_null_space("flown", &ns);
    println!("  ({elapsed:.2?})");
    assert_eq!(ns.dim(), 3);
    // The null space is the span of the common rotations: all principal cosines 1.
    let d_inv = DMatrix::from_diagonal(&ns.prior_sigma.map(|x| 1.0 / x));
    let common = &d_inv * s.common_rotations();
    let cos = principal_cosines(&ns.basis_normalized, &common);
    for c in cos.iter() {
        assert!(*c > 1.0 - 1e-6, "principal cosines {cos:?}");
    }
    // Each combination names gyro = accel misalignment on one axis, with the attitude.
    for c in &ns.combinations {
        let gyro: Vec<_> = c
            .terms
            .iter()
            .filter(|t| t.0.starts_with("gyro_misalignment"))
            .collect();
        assert_eq!(gyro.len(), 1, "{c}");
        let axis = &gyro[0].0["gyro_misalignment_".len()..];
        let accel = c
            .terms
            .iter()
            .find(|t| t.0 == format!("accel_misalignment_{axis}"))
            .unwrap_or_else(|| panic!("{c}"));
        assert!(
            (accel.1 - gyro[0].1).abs() < 1e-3,
            "{c}: {} {}",
            accel.1,
            gyro[0].1
        );
        assert!(c.terms.iter().all(|t| t.0.starts_with("gyro_misalignment")
            || t.0.starts_with("accel_misalignment")
            || t.0.starts_with("attitude")));
    }
    // Margins: null μ two decades below the threshold, observed μ three above.
    assert!(ns.largest_null_information.unwrap() < 1e-2 * ns.threshold);
    assert!(ns.smallest_observed_information.unwrap() > 1e3 * ns.threshold);

    let ns1 =
        unobservable_subspace(&s.system, &config, &ManeuverClass::with_reorientations(1)).unwrap();
    print_null_space("≥1 ideal reorientation", &ns1);
    assert_eq!(ns1.dim(), 0, "with ideal reorientations about x, y and z");
    assert!(ns1.smallest_observed_information.unwrap() > 1e3 * ns1.threshold);
}

/// One ideal jump about a platform axis breaks the common rotation about the other two axes
/// only: a maneuver with a single jump about x leaves the common rotation about x. (So the
/// union floor of a class with one reorientation is a bound below what any single maneuver of
/// it reaches; this test prints the single-axis floors.)
#[test]
fn xval_one_jump_leaves_the_common_rotation_about_its_axis() {
    let s = Setup::new(Scenario::default());
    let config = s.scenario.filter_config();
    let scale = s.system.model.prior_sigma();
    let p0 = prior_covariance(&s.system);
    let covectors = s.covectors();
    let flown = unobservable_subspace(&s.system, &config, &ManeuverClass::flown()).unwrap();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let e = Vector3::ith(k, 1.0);
        // Six random slews, each with a 90° ideal jump about `axis` at 15 s.
        let mut acc = slewcal::analysis::InformationAccumulator::new(scale.clone());
        for seed in 0..6 {
            let r = Reorientation {
                t_s: 15.0,
                rotation_p: e * std::f64::consts::FRAC_PI_2,
                kind: SwitchKind::Ideal,
                turn_s: 0.0,
            };
            let h = s.random_slew(100 + seed, config.duration_s, Some(r));
            let mut obs = InformationObserver::continuing(acc);
            run_calibration(&s.system, &h, &config, p0.clone(), &mut obs).unwrap();
            acc = obs.into_accumulator();
        }
        let svd = acc.normalized_factor().clone().svd(false, true);
        let mut mu: Vec<(f64, usize)> = svd
            .singular_values
            .iter()
            .enumerate()
            .map(|(i, s)| (s * s, i))
            .collect();
        mu.sort_by(|a, b| a.0.total_cmp(&b.0));
        println!(
            "jump about {axis}: smallest μ {:.3e}, {:.3e}",
            mu[0].0, mu[1].0
        );
        assert!(mu[0].0 < 1e-3 && mu[1].0 > 1.0, "{:?}", &mu[..3]);
        let v_t = svd.v_t.unwrap();
        let z = DMatrix::from_fn(scale.len(), 1, |i, _| v_t[(mu[0].1, i)]);
        let common = DMatrix::from_column_slice(
            scale.len(),
            1,
            s.common_rotation(e).component_div(&scale).as_slice(),
        );
        let cos = principal_cosines(&z, &common)[0];
        assert!(cos > 1.0 - 1e-6, "jump about {axis}: cosine {cos}");
        // Its floor: the prior conditioned to that direction alone.
        let p = conditioned_covariance(&p0, &scale, &z).unwrap();
        let f: Vec<f64> = covectors
            .iter()
            .map(|c| c.index_m2(&s.system.model, &p))
            .collect();
        println!("  single-jump floor about {axis}: {f:?} m² (slewing, stabilized)");
    }
    // The flown floor is the sum of the three (the common rotations are independent under
    // the diagonal prior) up to their cross terms; print it for comparison.
    let ff = floor_index_m2(&s.system, &config, &covectors, &ManeuverClass::flown()).unwrap();
    println!(
        "  flown floor: {:?} m²; {} null directions",
        ff.index_m2,
        flown.dim()
    );
}

fn instrument_block(p: &DMatrix<f64>) -> DMatrix<f64> {
    let n = p.nrows() - NAV_DIM;
    p.view((NAV_DIM, NAV_DIM), (n, n)).into_owned()
}

/// The conditioning formula `N (Nᵀ P₀⁻¹ N)⁻¹ Nᵀ` against (a) the other form
/// `P₀ − P₀Oᵀ(OP₀Oᵀ)⁻¹OP₀`, (b) a Kalman update (Joseph form, in physical units) with an
/// exact measurement (σ = 1e-9 of the prior 1σ along it) of every observable combination,
/// (c) the same formula on the common rotations written by hand from MODEL.md.
#[test]
fn xval_conditioning_formula_against_an_exact_measurement() {
    let s = Setup::new(Scenario::default());
    let config = s.scenario.filter_config();
    let covectors = s.covectors();
    let floor: Floor =
        floor_index_m2(&s.system, &config, &covectors, &ManeuverClass::flown()).unwrap();
    let p0 = prior_covariance(&s.system);
    let d_inv = DMatrix::from_diagonal(&floor.null_space.prior_sigma.map(|x| 1.0 / x));
    let n = p0.nrows();
    let k = floor.null_space.dim();
    // O: the orthogonal complement of Z (normalized), as rows in physical units, O x = Vᵀ z.
    let full_q = {
        // Complete Z to an orthonormal basis: Householder Q of [Z | I].
        let mut m = DMatrix::zeros(n, k + n);
        m.columns_mut(0, k)
            .copy_from(&floor.null_space.basis_normalized);
        m.columns_mut(k, n).copy_from(&DMatrix::identity(n, n));
        m.qr().q()
    };
    let v_obs = full_q.columns(k, n - k).into_owned();
    assert!((floor.null_space.basis_normalized.transpose() * &v_obs).amax() < 1e-12);
    let o = v_obs.transpose() * &d_inv;

    // (a) The other form.
    let opo = &o * &p0 * o.transpose();
    let p_a = &p0 - &p0 * o.transpose() * opo.clone().cholesky().unwrap().solve(&(&o * &p0));
    // (b) A Kalman update with R = (1e-9)² (O P₀ Oᵀ), Joseph form.
    let sigma_rel = 1e-9;
    let r = &opo * (sigma_rel * sigma_rel);
    let s_inn = &o * &p0 * o.transpose() + &r;
    let gain = (&p0 * o.transpose()) * s_inn.cholesky().unwrap().inverse();
    let i_kh = DMatrix::identity(n, n) - &gain * &o;
    let p_b = &i_kh * &p0 * i_kh.transpose() + &gain * &r * gain.transpose();
    // (c) By hand: N = the common rotations.
    let nn = s.common_rotations();
    let m = nn.transpose() * p0.clone().cholesky().unwrap().solve(&nn);
    let p_c = &nn * m.cholesky().unwrap().solve(&nn.transpose());

    // Compared in normalized units over the instrument block (what the index sees), and as
    // indices. (a) and (b) differ from the library's by roundoff and σ² = 1e-18; (c) by the
    // tilt of the numerical null space from the exact common rotations (cosines ≥ 1 − 1e-6,
    // so angles ≤ 1.4e-3 rad, which move a variance by at most ~3e-3 relative).
    let rel = |p: &DMatrix<f64>| {
        let x = instrument_block(&(&d_inv * (p - &floor.p_conditioned) * &d_inv));
        let y = instrument_block(&(&d_inv * &floor.p_conditioned * &d_inv));
        x.amax() / y.amax()
    };
    let (ea, eb, ec) = (rel(&p_a), rel(&p_b), rel(&p_c));
    println!("conditioning: relative differences (a) {ea:.2e} (b) {eb:.2e} (c) {ec:.2e}");
    assert!(ea < 1e-9 && eb < 1e-9, "{ea:e} {eb:e}");
    assert!(ec < 3e-3, "{ec:e}");
    for (c, f) in covectors.iter().zip(&floor.index_m2) {
        for (label, p, tol) in [
            ("(a)", &p_a, 1e-9),
            ("(b)", &p_b, 1e-9),
            ("(c)", &p_c, 3e-3),
        ] {
            let i = c.index_m2(&s.system.model, p);
            assert!((i - f).abs() <= tol * f, "{label}: {i} vs floor {f}");
        }
    }
}

fn index_of(
    s: &Setup,
    profile: &dyn slewcal::maneuver::AttitudeProfile,
    config: &FilterConfig,
) -> (Vec<f64>, DMatrix<f64>) {
    let rec = run_calibration(
        &s.system,
        profile,
        config,
        prior_covariance(&s.system),
        &mut NoObserver,
    )
    .unwrap();
    let idx = s
        .covectors()
        .iter()
        .map(|c| c.index_m2(&s.system.model, &rec.p_final))
        .collect();
    (idx, rec.p_final)
}

/// A very long calibration of the flown class approaches the floor from above: a seeded random
/// slew flown for 600 s leaves every mission's index at or above the floor and within 2 % of
/// it, while the default 30 s (the random slew, the baseball stitch) is well above. Its
/// instrument covariance is above the conditioned one (`P_N,ii − P_cond,ii ⪰ 0`). Process
/// noise is off for the long run: the velocity random walk (2e-5 m/s/√s) lets the velocity
/// error wander between fixes, which slows the convergence of the instrument errors, not its
/// limit; without it 600 s is enough to show the limit (with it, the run is also printed).
#[test]
fn xval_long_calibration_approaches_the_floor_from_above() {
    let mut quiet = Scenario::default();
    quiet.noise.vrw_m_s_sqrt_s = 0.0;
    let s = Setup::new(quiet);
    let noisy = Setup::new(Scenario::default());
    let config = s.scenario.filter_config();
    let floor =
        floor_index_m2(&s.system, &config, &s.covectors(), &ManeuverClass::flown()).unwrap();
    let names: Vec<&str> = s.missions.iter().map(|m| m.name.as_str()).collect();
    println!("flown floor {names:?}: {:?} m²", floor.index_m2);
    // The exact floor of the continuous model: the prior conditioned to the common rotations
    // written by hand (the library's null basis is tilted from them by the discrete leak).
    let exact = {
        let nn = s.common_rotations();
        let p0 = prior_covariance(&s.system);
        let m = nn.transpose() * p0.clone().cholesky().unwrap().solve(&nn);
        let p = &nn * m.cholesky().unwrap().solve(&nn.transpose());
        s.covectors()
            .iter()
            .map(|c| c.index_m2(&s.system.model, &p))
            .collect::<Vec<f64>>()
    };
    println!("exact floor (common rotations by hand): {exact:?} m²");
    let d_inv = DMatrix::from_diagonal(&floor.null_space.prior_sigma.map(|x| 1.0 / x));
    // 2.5 ms steps: the second-order step transition leaks information into the common
    // rotation, ∝ Δt⁴ and growing steeply with the length (module doc of `design::floor`); at
    // the default 10 ms a 600 s run "observes" it (μ ~ 50..310) and goes below the floor.
    let long = FilterConfig {
        duration_s: 600.0,
        step_s: 0.00125,
        consider_attitude_e: None,
    };
    let t = std::time::Instant::now();
    let slew_long = s.random_slew(2005, long.duration_s, None);
    let (i_long, p_long) = index_of(&s, &slew_long, &long);
    let elapsed = t.elapsed();
    let (i_long_noisy, _) = index_of(&noisy, &slew_long, &long);
    let slew_30 = s.random_slew(2005, config.duration_s, None);
    let (i_30, p_30) = index_of(&s, &slew_30, &config);
    let stitch = noisy.scenario.baseball_stitch_profile(&noisy.system);
    let (i_stitch, _) = index_of(&noisy, &stitch, &config);
    println!("random slew 600 s, no process noise ({elapsed:.2?}): {i_long:?} m²");
    println!("random slew 600 s, default process noise: {i_long_noisy:?} m²");
    println!("random slew 30 s, no process noise: {i_30:?} m²");
    println!("baseball stitch 30 s (default scenario): {i_stitch:?} m²");
    // Tolerances. Below: the floor is exact for the continuous model; the library's is that of
    // its numerical null basis, tilted from the exact common rotations by the discrete leak
    // (measured ~1e-6 relative at the rich set's 2.5 ms), and the long run's own leak at
    // 1.25 ms lowers it by ~2e-6 (∝ Δt⁴: 3.5e-5 at 2.5 ms, 1e-2 at 10 ms): 1e-5 covers both.
    // Above: the 600 s run has closed all but 1e-3 of it.
    for (m, name) in names.iter().enumerate() {
        let (f, e) = (floor.index_m2[m], exact[m]);
        assert!((f - e).abs() <= 1e-5 * e, "{name}: floor {f} vs exact {e}");
        for (label, i) in [
            ("no process noise", i_long[m]),
            ("process noise", i_long_noisy[m]),
        ] {
            assert!(
                i >= f * (1.0 - 1e-5),
                "{name}, {label}: 600 s {i} below the floor {f}"
            );
            assert!(
                i <= f * (1.0 + 1e-3),
                "{name}, {label}: 600 s {i} not within 1e-3 of {f}"
            );
        }
        // The 30 s runs are well above: more than 4 % over the floor.
        assert!(
            i_30[m] > 1.04 * f && i_stitch[m] > 1.04 * f,
            "{name}: {} {}",
            i_30[m],
            i_stitch[m]
        );
    }
    for (label, p) in [("600 s", &p_long), ("30 s", &p_30)] {
        let diff = instrument_block(&(&d_inv * (p - &floor.p_conditioned) * &d_inv));
        let ev = diff.symmetric_eigenvalues().min();
        println!("{label}: smallest eigenvalue of D⁻¹(P_N − P_cond)D⁻¹ (instrument) {ev:.3e}");
        // P_cond is a projector of eigenvalue 1 (normalized) along the common rotations; the
        // null basis' tilt (~3e-5 in P, test above) and the run's leak move it by ≲ 1e-4.
        assert!(ev > -1e-4, "{label}: {ev:e}");
    }
}

/// The floors of the default scenario, both classes (printed for the issue), and bad input
/// is an error, not a panic.
#[test]
fn prop_floor_values_and_errors() {
    let s = Setup::new(Scenario::default());
    let config = s.scenario.filter_config();
    let covectors = s.covectors();
    for class in [
        ManeuverClass::flown(),
        ManeuverClass::with_reorientations(1),
    ] {
        let t = std::time::Instant::now();
        let f = floor_index_m2(&s.system, &config, &covectors, &class).unwrap();
        println!(
            "floor, {} reorientation(s), fixed_time: slewing {:.4e} m², stabilized {:.4e} m² \
             ({} maneuvers, {:.2?})",
            class.reorientations,
            f.index_m2[0],
            f.index_m2[1],
            f.null_space.maneuvers.len(),
            t.elapsed()
        );
        assert!(f.index_m2.iter().all(|x| x.is_finite() && *x >= 0.0));
        if class.reorientations == 0 {
            assert!(f.index_m2.iter().all(|x| *x > 0.0));
        } else {
            assert!(f.index_m2.iter().all(|x| *x == 0.0));
        }
    }
    let mut bad = ManeuverClass::flown();
    bad.rate_limit_rad_s = f64::NAN;
    assert!(floor_index_m2(&s.system, &config, &covectors, &bad).is_err());
    bad = ManeuverClass::flown();
    bad.random_histories = 0;
    assert!(floor_index_m2(&s.system, &config, &covectors, &bad).is_err());
    let zero = FilterConfig {
        duration_s: 0.0,
        ..config
    };
    assert!(floor_index_m2(&s.system, &zero, &covectors, &ManeuverClass::flown()).is_err());
    let p0 = prior_covariance(&s.system);
    let sigma = s.system.model.prior_sigma();
    let wrong = DMatrix::zeros(3, 1);
    assert!(conditioned_covariance(&p0, &sigma, &wrong).is_err());
}
