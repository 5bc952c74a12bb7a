//! Observability truths of MODEL.md ("Other analyses") on the prior-free information of whole
//! calibrations: which combinations of states no schedule of that kind can observe.

use nalgebra::{DMatrix, DVector, Vector3};
use slewcal::analysis::{InformationObserver, Observability};
use slewcal::filter::{prior_covariance, run_calibration};
use slewcal::maneuver::SwitchKind;
use slewcal::scenario::PlatformFrame;
use slewcal::scenario::Scenario;

struct Run {
    obs: Observability,
    /// Null space in normalized coordinates (columns), from the analysis' combinations.
    scale: DVector<f64>,
    names: Vec<String>,
}

fn analyse(scenario: &Scenario, calibration: &str) -> Run {
    let system = scenario.system().unwrap();
    let mut profile = scenario.profile(calibration, &system).unwrap();
    let scale = system.model.prior_sigma();
    let mut info = InformationObserver::new(scale.clone());
    let rec = run_calibration(
        &system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(&system),
        &mut info,
    )
    .unwrap();
    let obs = info
        .accumulator()
        .analyse(system.model.layout(), &[], &rec.p_final);
    Run {
        obs,
        scale,
        names: system.model.layout().state_names(),
    }
}

impl Run {
    /// Orthonormal basis (normalized coordinates) of the span of the reported unobservable
    /// combinations.
    fn null_basis(&self) -> DMatrix<f64> {
        let n = self.names.len();
        let k = self.obs.unobservable.len();
        let mut z = DMatrix::zeros(n, k);
        for (c, comb) in self.obs.unobservable.iter().enumerate() {
            for (name, v) in &comb.terms {
                let i = self.names.iter().position(|s| s == name).unwrap();
                z[(i, c)] = v / self.scale[i];
            }
        }
        if k == 0 {
            return z;
        }
        z.qr().q().columns(0, k).into_owned()
    }

    /// The fraction of a physical direction `v` that lies in the null space.
    fn unobservable_fraction(&self, v: &DVector<f64>) -> f64 {
        let z = v.component_div(&self.scale);
        let q = self.null_basis();
        if q.ncols() == 0 {
            return 0.0;
        }
        (q.transpose() * &z).norm() / z.norm()
    }

    fn unit(&self, state: &str) -> DVector<f64> {
        let mut v = DVector::zeros(self.names.len());
        v[self.names.iter().position(|s| s == state).unwrap()] = 1.0;
        v
    }

    /// Common misalignment about platform axis μ: gyro and accelerometer misalignment μ and the
    /// attitude error φ = C_P^E(0) μ (MODEL.md: it only redefines the platform frame).
    fn common_misalignment(&self, scenario: &Scenario, mu: Vector3<f64>) -> DVector<f64> {
        let c0 = scenario.system().unwrap().fixture.c_site_to_i();
        let phi = c0 * mu;
        let mut v = DVector::zeros(self.names.len());
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let set = |v: &mut DVector<f64>, name: String, val: f64| {
                let i = self.names.iter().position(|s| *s == name).unwrap();
                v[i] = val;
            };
            set(&mut v, format!("gyro_misalignment_{axis}"), mu[k]);
            set(&mut v, format!("accel_misalignment_{axis}"), mu[k]);
            set(&mut v, format!("attitude_{axis}"), phi[k]);
        }
        v
    }
}

const RATE_GYRO: [&str; 3] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_nonorthogonality",
];

/// With ω = 0 throughout, the nine gyro rate-error states are unobservable, and they are
/// all of the null space's gyro part.
#[test]
fn xval_zero_rate_null_space_is_the_nine_gyro_rate_errors() {
    let scenario = Scenario::default();
    for cal in ["stabilized", "six_position"] {
        let run = analyse(&scenario, cal);
        for b in RATE_GYRO {
            for a in ["x", "y", "z"] {
                let f = run.unobservable_fraction(&run.unit(&format!("{b}_{a}")));
                assert!(f > 1.0 - 1e-9, "{cal}: {b}_{a} only {f} unobservable");
            }
        }
        // Gyro bias is observed (its unit vector is not in the null space).
        let f = run.unobservable_fraction(&run.unit("gyro_bias_x"));
        assert!(f < 1e-3, "{cal}: gyro bias unobservable ({f})");
        // The null space has no other gyro directions: its projection onto the gyro block is
        // exactly the span of the nine (the gyro biases are observed) ...
        for a in ["x", "y", "z"] {
            let f = run.unobservable_fraction(&run.unit(&format!("gyro_bias_{a}")));
            assert!(f < 1e-2, "{cal}: gyro_bias_{a} {f} unobservable");
        }
        // ... that is, the null basis restricted to the twelve gyro states has nine singular
        // values of 1 and the rest below 1e-2. (Not exactly zero: the stabilized platform's
        // near-null accelerometer combinations, μ ~ 1e-7, below the 1e-6 threshold, carry a
        // trace of gyro_bias_z, 1.7e-3 of a normalized unit.)
        let q = run.null_basis();
        let gyro: Vec<usize> = (0..run.names.len())
            .filter(|&i| run.names[i].starts_with("gyro_"))
            .collect();
        assert_eq!(gyro.len(), 12);
        let sv = q.select_rows(gyro.iter()).singular_values();
        let full = sv.iter().filter(|&&s| s > 1.0 - 1e-9).count();
        let rest = sv
            .iter()
            .filter(|&&s| s <= 1.0 - 1e-9)
            .fold(0.0, |m: f64, &s| m.max(s));
        assert_eq!(full, 9, "{cal}: gyro singular values {sv:?}");
        assert!(
            rest < 1e-2,
            "{cal}: a tenth gyro direction {rest:e} in the null space"
        );
    }
}

/// The common misalignment is unobservable for the baseball stitch and the flown
/// six-position dwell, observable for the ideal one (its known jumps act as an attitude
/// reference), and with the platform frame defined by the accelerometers it disappears.
#[test]
fn xval_common_misalignment_needs_an_ideal_jump() {
    let mut flown = Scenario::default();
    flown.six_position.switches = SwitchKind::Flown;
    let ideal = Scenario::default();
    for (scenario, cal, unobservable) in [
        (&ideal, "baseball_stitch", true),
        (&flown, "six_position", true),
        (&ideal, "six_position", false),
    ] {
        let run = analyse(scenario, cal);
        for mu in [Vector3::x(), Vector3::y(), Vector3::z()] {
            let f = run.unobservable_fraction(&run.common_misalignment(scenario, mu));
            if unobservable {
                assert!(
                    f > 1.0 - 1e-6,
                    "{cal}: common misalignment {mu:?} only {f} unobservable"
                );
            } else {
                // The ideal jumps observe the accelerometer misalignment and attitude parts;
                // the gyro misalignment part stays unobservable at ω = 0 (it is in the null
                // space's nine gyro rate errors). So the unobservable fraction is exactly that
                // part's share of the prior-normalized direction (1/σ_gm over
                // √(1/σ²_gm + 1/σ²_am + 1/σ²_φ), 0.0994 with the thesis's priors).
                let v = run.common_misalignment(scenario, mu);
                let z = v.component_div(&run.scale);
                let gyro: f64 = (0..z.len())
                    .filter(|&i| run.names[i].starts_with("gyro_misalignment"))
                    .map(|i| z[i] * z[i])
                    .sum();
                let share = gyro.sqrt() / z.norm();
                assert!(
                    (f - share).abs() <= 1e-6 * share,
                    "{cal} (ideal): common misalignment {mu:?} {f} unobservable, its gyro \
                     misalignment part {share}"
                );
                // Without its gyro part the common misalignment is observed.
                let mut rest = v.clone();
                for i in 0..rest.len() {
                    if run.names[i].starts_with("gyro_misalignment") {
                        rest[i] = 0.0;
                    }
                }
                let f_rest = run.unobservable_fraction(&rest);
                assert!(
                    f_rest < 1e-6,
                    "{cal} (ideal): {f_rest} of accel/attitude part unobservable"
                );
            }
        }
    }
    // Accelerometer-defined platform frame: no accelerometer misalignment states, and no
    // unobservable combination involving attitude or gyro misalignment remains.
    let mut acc = Scenario::default();
    acc.model.platform_frame = PlatformFrame::Accelerometer;
    let base = analyse(&ideal, "baseball_stitch");
    let run = analyse(&acc, "baseball_stitch");
    assert_eq!(run.names.len(), 30);
    for comb in &run.obs.unobservable {
        for (name, _) in &comb.terms {
            assert!(
                !name.starts_with("attitude") && !name.starts_with("gyro_misalignment"),
                "accelerometer frame still leaves {comb}"
            );
        }
    }
    assert_eq!(run.obs.unobservable.len() + 3, base.obs.unobservable.len());
}

/// The baseball stitch turns about its x axis at the constant 2ω = 1.6 rad/s, so gyro bias x
/// and scale factor x are inseparable: `gyro_bias_x − 1.6·…` — the null space contains
/// b_x = 1.6 (rad/s per unit s_x) · … i.e. the direction (b_x, s_x) = (1, −1/1.6).
#[test]
fn xval_constant_rate_axis_bias_and_scale_factor_are_inseparable() {
    let scenario = Scenario::default();
    let run = analyse(&scenario, "baseball_stitch");
    let mut v = run.unit("gyro_bias_x");
    let i = run
        .names
        .iter()
        .position(|s| s == "gyro_scale_factor_x")
        .unwrap();
    v[i] = -1.0 / (2.0 * scenario.baseball_stitch.rate_rad_s);
    let f = run.unobservable_fraction(&v);
    assert!(f > 1.0 - 1e-6, "only {f} unobservable");
    let text: Vec<String> = run.obs.unobservable.iter().map(|c| c.to_string()).collect();
    assert!(
        text.iter()
            .any(|t| t.contains("gyro_bias_x") && t.contains("0.625·gyro_scale_factor_x")),
        "{text:?}"
    );
}
