//! The rate table's covariance run (issue 12: PSINS's 19-position systematic calibration,
//! `examples/rate_table_19_position.toml`) against independent references:
//!
//! * the dense textbook filter ([`slewcal::filter::reference`]): its own grid, full n × n Φ
//!   by a third-order series, `Φ P Φᵀ + Q`, the Joseph update; it shares only F (checked by
//!   `xval_jacobian`), the kinematics and the fixture's schedule;
//! * without process noise, the information form `P_N = Φ (P₀⁻¹ + Σ Φₖᵀ Hᵀ R⁻¹ H Φₖ)⁻¹ Φᵀ`,
//!   summed by the reference run (no Riccati recursion at all);
//! * the sanity figures for PSINS's case: gyro bias 1σ near 0.03 °/h, accelerometer
//!   bias near 12 µg, gyro scale factor near 9 ppm, lever arms below 1 cm.

use nalgebra::DMatrix;
use slewcal::filter::reference::dense_reference_run;
use slewcal::filter::{prior_covariance, run_calibration, NoObserver};
use slewcal::scenario::Scenario;
use std::path::Path;

fn example() -> Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/rate_table_19_position.toml");
    Scenario::from_file(&path).expect("the example reads")
}

/// Largest `|σ_a/σ_b − 1|` over every state, and its index.
fn worst_ratio(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (f64, usize) {
    (0..a.nrows())
        .map(|i| (((a[(i, i)] / b[(i, i)]).sqrt() - 1.0).abs(), i))
        .fold((0.0, 0), |m, x| if x.0 > m.0 { x } else { m })
}

#[test]
fn xval_rate_table_structured_run_matches_dense_reference() {
    let scenario = example();
    scenario.validate().unwrap();
    let system = scenario.system().unwrap();
    assert_eq!(system.model.layout().dim(), 40);
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let config = scenario.filter_config();
    let p0 = prior_covariance(&system);
    let run = run_calibration(&system, &*profile, &config, p0.clone(), &mut NoObserver).unwrap();
    let reference = dense_reference_run(&system, &*profile, &config, p0, false).unwrap();
    assert_eq!(run.n_fixes, reference.updates);
    let (worst, i) = worst_ratio(&run.p_final, &reference.p_final);
    let names = system.model.layout().state_names();
    println!(
        "structured vs dense reference: worst |σ/σ_ref − 1| = {worst:.2e} ({}), {} updates, {} steps",
        names[i], reference.updates, reference.steps
    );
    // The two differ only by the series of Φ (second order in the structured step, third in
    // the reference) and rounding: (FΔ)³/6 at Δ = 0.02 s is below 1e-8 of the largest terms.
    assert!(worst < 1e-6, "{} differs by {worst:e}", names[i]);

    // The sanity figures for PSINS's case.
    let sigma = |name: &str| run.final_sigma()[system.model.layout().index_of(name).unwrap()];
    let shown = |name: &str| {
        let i = system.model.layout().index_of(name).unwrap();
        system.model.display_unit(i).show(run.final_sigma()[i])
    };
    for axis in ["x", "y", "z"] {
        let g = shown(&format!("gyro_bias_{axis}"));
        assert!((0.025..0.035).contains(&g), "gyro bias {axis}: {g} °/h");
        let a = shown(&format!("accel_bias_{axis}"));
        assert!((10.0..14.0).contains(&a), "accel bias {axis}: {a} µg");
        let k = shown(&format!("gyro_scale_matrix_{axis}{axis}"));
        assert!((8.0..10.0).contains(&k), "gyro scale {axis}: {k} ppm");
    }
    for s in ["x_x", "x_y", "x_z", "y_x", "y_y", "y_z"] {
        let r = sigma(&format!("accel_lever_arm_{s}"));
        assert!(r < 0.01, "lever arm {s}: {r} m");
    }
}

#[test]
fn xval_rate_table_without_noise_is_the_information_form() {
    let mut scenario = example();
    scenario.noise.vrw_m_s_sqrt_s = 0.0;
    scenario.noise.arw_rad_sqrt_s = 0.0;
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let config = scenario.filter_config();
    let p0 = prior_covariance(&system);
    let run = run_calibration(&system, &*profile, &config, p0.clone(), &mut NoObserver).unwrap();
    let reference = dense_reference_run(&system, &*profile, &config, p0.clone(), true).unwrap();
    let (phi, info) = reference.information.clone().unwrap();
    let p0_inv = p0.clone().cholesky().unwrap().inverse();
    let p_info = &phi * (p0_inv + &info).cholesky().unwrap().inverse() * phi.transpose();
    let (worst, i) = worst_ratio(&run.p_final, &p_info);
    let names = system.model.layout().state_names();
    // The information form inverts M = P₀⁻¹ + J; in the prior's units (D = diag σ₀) its
    // condition number κ(D M D) is ≈ 1e13 here (σ₀ from 1 mm to 1 m/s against ~4000 ZUPTs of
    // 1 mm/s), and without process noise the Riccati recursions carry rounding of the same
    // origin. The three runs agree to ~1e-5 in the worst state (measured: structured vs
    // information 1.2e-6, structured vs dense Riccati 1.6e-5); 1e-4 is 200 times below the
    // issue's 2 % and still catches any modelling difference (a dropped update moves the
    // figures by ≫ 1e-3).
    let d = DMatrix::from_diagonal(&p0.diagonal().map(f64::sqrt));
    let m = &d * (p0.clone().cholesky().unwrap().inverse() + &info) * &d;
    let eig = m.symmetric_eigenvalues();
    let kappa = eig.max() / eig.min();
    let (dense_worst, j) = worst_ratio(&run.p_final, &reference.p_final);
    let (info_dense, _) = worst_ratio(&reference.p_final, &p_info);
    println!(
        "without noise, worst |σ/σ' − 1|: structured vs information form {worst:.2e} ({}), \
         structured vs dense Riccati {dense_worst:.2e} ({}), dense vs information {info_dense:.2e}; κ = {kappa:.2e}",
        names[i], names[j]
    );
    let bound = 1e-4;
    assert!(
        dense_worst < bound,
        "dense reference differs by {dense_worst:e}"
    );
    assert!(
        info_dense < bound,
        "dense reference and information form differ by {info_dense:e}"
    );
    assert!(worst < bound, "{} differs by {worst:e}", names[i]);
}

/// PSINS's injected errors (`examples/psins_19_position_errors.toml`), simulated on the
/// nonlinear system with noise (increments, as PSINS records them), estimated from the record
/// and its static intervals: every injected value within 3σ, in one pass and in two.
#[test]
fn xval_rate_table_recovers_psins_injected_errors() {
    use slewcal::sim::estimate::{estimate_passes, EstimateOptions};
    use slewcal::sim::files::injected_errors_from_toml;
    use slewcal::sim::recorded::ImuFormat;
    use slewcal::sim::sensor::{run_rng, simulate};
    use slewcal::sim::static_intervals::{intervals_of, zupts_in};

    let mut scenario = example();
    scenario.sensor.format = ImuFormat::Increments;
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/psins_19_position_errors.toml"),
    )
    .unwrap();
    let theta = injected_errors_from_toml(&system.model, &text).unwrap();
    let mut rng = run_rng(19, 0);
    let mut data = simulate(
        &system,
        &*profile,
        scenario.calibration.duration_s,
        &theta,
        &scenario.sim_options(),
        &mut rng,
    );
    assert_eq!(data.zupts.len(), 3974);
    // As `estimate --static` reads them: the static intervals of the record, zero reference
    // velocity.
    let spec = scenario.zupt_spec().unwrap();
    let times: Vec<f64> = data.zupts.iter().map(|z| z.t_s).collect();
    data.zupts = zupts_in(
        &intervals_of(&times, spec.rate_hz),
        spec.rate_hz,
        data.imu.span_s(),
    );
    assert_eq!(data.zupts.len(), 3974);
    let names = system.model.layout().state_names();
    for passes in [1, 2] {
        let options =
            EstimateOptions::passes(passes).with_covariance_step_s(scenario.calibration.step_s);
        let est = estimate_passes(&system, &*profile, &data, None, options).unwrap();
        let mut worst = (0.0, 0);
        for i in system.model.layout().instrument_range() {
            let r = ((est.theta[i] - theta[i]) / est.p_final[(i, i)].sqrt()).abs();
            if r > worst.0 {
                worst = (r, i);
            }
        }
        println!(
            "{passes} pass(es): worst |θ̂ − θ|/σ = {:.2} ({})",
            worst.0, names[worst.1]
        );
        assert!(
            worst.0 < 3.0,
            "{passes} passes: {} off by {:.2}σ",
            names[worst.1],
            worst.0
        );
    }
}

/// The Monte Carlo on the rate table: each run draws a truth from the prior, simulates the
/// 982 s record (noisy ZUPTs, so that the filter's R is the truth's) and estimates; the mean
/// NEES of the 31 instrument states must lie in its χ² 99.9 % interval.
#[test]
fn xval_rate_table_montecarlo_is_consistent() {
    use slewcal::sim::montecarlo::MonteCarloConfig;
    use slewcal::study::montecarlo::run_montecarlo;
    let config = MonteCarloConfig {
        runs: 12,
        seed: 12,
        missions: false,
        passes: 1,
        pass_prior: slewcal::sim::estimate::PassPrior::Once,
        ..MonteCarloConfig::default()
    };
    let r = run_montecarlo(
        &example(),
        "table_sequence",
        None,
        &config,
        &slewcal::progress::go_on,
    )
    .unwrap();
    let [lo, hi] = r.nees.interval_999;
    println!(
        "rate table Monte Carlo: NEES mean {:.2} (dof {}), 99.9% [{lo:.2}, {hi:.2}], NIS {:.3}",
        r.nees.instrument_mean, r.nees.dof, r.nis_mean
    );
    assert_eq!(r.nees.dof, 31);
    assert!(r.nees.instrument_mean > lo && r.nees.instrument_mean < hi);
    assert!((r.nis_mean - 3.0).abs() < 0.2, "NIS {}", r.nis_mean);
}

/// The same Monte Carlo estimated as PSINS does (issue 23): three passes, each restarting from
/// the prior about the last estimate (`--pass-prior each`). Counting P₀ at every pass makes P
/// slightly optimistic for weakly observed states in principle; on PSINS's 19 positions every
/// state is observed far beyond its prior, and the mean NEES of the 31 instrument states stays
/// in its χ² 99 % interval (31.06 in [25.46, 37.17] when recorded, 12 runs of seed 12; the
/// test profile takes about 15 s).
#[test]
fn xval_rate_table_montecarlo_three_passes_each_is_consistent() {
    use slewcal::sim::estimate::PassPrior;
    use slewcal::sim::montecarlo::MonteCarloConfig;
    use slewcal::study::montecarlo::run_montecarlo;
    let config = MonteCarloConfig {
        runs: 12,
        seed: 12,
        missions: false,
        passes: 3,
        pass_prior: PassPrior::Each,
        ..MonteCarloConfig::default()
    };
    let r = run_montecarlo(
        &example(),
        "table_sequence",
        None,
        &config,
        &slewcal::progress::go_on,
    )
    .unwrap();
    let [lo, hi] = r.nees.interval_99;
    println!(
        "rate table Monte Carlo, 3 passes each: NEES mean {:.2} (dof {}), 99% [{lo:.2}, {hi:.2}], \
         NIS {:.3}",
        r.nees.instrument_mean, r.nees.dof, r.nis_mean
    );
    assert_eq!(r.nees.dof, 31);
    assert!(r.nees.instrument_mean > lo && r.nees.instrument_mean < hi);
    assert!((r.nis_mean - 3.0).abs() < 0.2, "NIS {}", r.nis_mean);
}

/// What a six-position sequence on the table leaves unobservable that PSINS's 19 positions
/// observe (`examples/rate_table_6_position.toml`, the same model and priors): the weakest
/// observed direction of the information (normalized by the prior, μ = how many times the
/// prior's information the ZUPTs add) is a lever-arm combination in both; in 19 positions it
/// still gets μ ≈ 3.5e4, in six ≈ 1e-3, i.e. it stays at its prior. Only the three position
/// states (a ZUPT sees velocity alone) are unobservable in both.
#[test]
fn prop_six_positions_leave_the_lever_arms_at_their_prior() {
    use slewcal::study::run_calibration_judged;
    let weakest = |file: &str| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples")
            .join(file);
        let scenario = Scenario::from_file(&path).unwrap();
        let system = scenario.system().unwrap();
        let run = run_calibration_judged(&scenario, &system, "table_sequence", None).unwrap();
        let o = run.observability;
        assert_eq!(o.rank, 37, "{file}: only position unobservable");
        let mu = o.normalized_spectrum[o.rank - 1];
        let lead = o.weakest[0].terms[0].0.clone();
        (mu, lead)
    };
    let (mu19, lead19) = weakest("rate_table_19_position.toml");
    let (mu6, lead6) = weakest("rate_table_6_position.toml");
    println!(
        "weakest observed μ: 19 positions {mu19:.3e} ({lead19}), 6 positions {mu6:.3e} ({lead6})"
    );
    assert!(mu19 > 1e4, "{mu19}");
    assert!(mu6 < 1e-2, "{mu6}");
    assert!(lead6.starts_with("accel_lever_arm"), "{lead6}");
}

/// The size effect needs both of its parts: with the tangential term `[ω̇×] r` dropped (a
/// lever-arm term that reads only the centripetal `[ω×]² r`), the lever arms' 1σ of PSINS's
/// case are wrong by up to 16× (the figure for PSINS; measured here 16.7×).
#[test]
fn prop_lever_arms_need_the_angular_acceleration() {
    use nalgebra::Vector3;
    use slewcal::model::instrument::{term, ErrorModel, ErrorTerm, PriorDecl, SensorInput, Triad};
    #[derive(Debug)]
    struct CentripetalOnly(Box<dyn ErrorTerm>);
    impl ErrorTerm for CentripetalOnly {
        fn triad(&self) -> Triad {
            self.0.triad()
        }
        fn kind(&self) -> &'static str {
            self.0.kind()
        }
        fn unit(&self) -> &'static str {
            self.0.unit()
        }
        fn suffixes(&self) -> &'static [&'static str] {
            self.0.suffixes()
        }
        fn jacobian_into(&self, input: &SensorInput, out: &mut [Vector3<f64>]) {
            let mut u = *input;
            u.omega_dot_ip_p = Vector3::zeros();
            self.0.jacobian_into(&u, out)
        }
        fn prior(&self) -> PriorDecl {
            self.0.prior()
        }
    }
    let scenario = example();
    let system = scenario.system().unwrap();
    let profile = scenario.profile("table_sequence", &system).unwrap();
    let config = scenario.filter_config();
    let full = run_calibration(
        &system,
        &*profile,
        &config,
        prior_covariance(&system),
        &mut NoObserver,
    )
    .unwrap()
    .final_sigma();
    let mut dropped = scenario.system().unwrap();
    let terms = system
        .model
        .terms()
        .iter()
        .map(|b| {
            let t = term(&b.term.block_name()).unwrap();
            let t: Box<dyn ErrorTerm> = if b.term.reads_angular_acceleration() {
                Box::new(CentripetalOnly(t))
            } else {
                t
            };
            (t, b.prior_sigma.clone())
        })
        .collect();
    dropped.model = ErrorModel::new(system.model.nav_prior(), terms).unwrap();
    let without = run_calibration(
        &dropped,
        &*profile,
        &config,
        prior_covariance(&dropped),
        &mut NoObserver,
    )
    .unwrap()
    .final_sigma();
    let lever = system
        .model
        .layout()
        .block("accel_lever_arm")
        .unwrap()
        .range
        .clone();
    let worst = lever
        .map(|i| (without[i] / full[i]).max(full[i] / without[i]))
        .fold(1.0, f64::max);
    println!("lever-arm 1σ without ω̇ differ by up to {worst:.1}×");
    assert!(worst > 10.0, "{worst}");
}
