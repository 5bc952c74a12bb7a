//! The orientation design of thesis §3.3 (`slewcal::design::orient`) against independent references:
//! the direct matrix algebra of `λᵀ R̆ M R̆ᵀ u_F` without Kronecker products, a Monte Carlo
//! expectation over sampled error states, analytic facts of zero-mean slews, and a random
//! search over rotations.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use slewcal::design::orient::{
    cost, eigenvalues_ascending, k_matrix, kronecker_x, minimize_over_rotations, start_rotations,
    trace_bound, vec9, w_matrix, Which, PERIOD_POINTS,
};
use slewcal::maneuver::BaseballStitch;
use slewcal::model::notation::{hat, skew, tilde};
use slewcal::scenario::{rpy_deg_to_matrix, Scenario};
use slewcal::study::orient::orientation_design;
use slewcal::study::run_named_calibration;

/// Seeded random draws (ChaCha8) of the shapes the tests need.
struct Rng(rand_chacha::ChaCha8Rng);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(rand::SeedableRng::seed_from_u64(seed))
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        rand::Rng::gen(&mut self.0)
    }
    /// Standard normal.
    fn normal(&mut self) -> f64 {
        rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut self.0)
    }
    fn unit_vector(&mut self) -> Vector3<f64> {
        let v = Vector3::new(self.normal(), self.normal(), self.normal());
        v / v.norm()
    }
    /// A uniformly distributed rotation (normalized Gaussian quaternion).
    fn rotation(&mut self) -> Matrix3<f64> {
        let q =
            nalgebra::Quaternion::new(self.normal(), self.normal(), self.normal(), self.normal());
        UnitQuaternion::from_quaternion(q)
            .to_rotation_matrix()
            .into_inner()
    }
}

/// The stitch written out from eq. 3.9, not through `attitude::BaseballStitch`.
fn r_bar(c0: &Matrix3<f64>, w: f64, t: f64) -> Matrix3<f64> {
    let (sz, cz) = (w * t).sin_cos();
    let (sx, cx) = (2.0 * w * t).sin_cos();
    let rz = Matrix3::new(cz, -sz, 0.0, sz, cz, 0.0, 0.0, 0.0, 1.0);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, -sx, 0.0, sx, cx);
    c0 * rz * rx
}

/// `D(θ) = diag(s) + [(ψ + φ)×] + ñ` (eq. 3.4) for θ = (s, ψ, φ, n).
fn d_of(theta: &[f64; 12]) -> Matrix3<f64> {
    let v = |k: usize| Vector3::new(theta[3 * k], theta[3 * k + 1], theta[3 * k + 2]);
    hat(&v(0)) + skew(&(v(1) + v(2))) + tilde(&v(3))
}

/// `M(θ) = (1/T)∫ R̄ D(θ) R̄ᵀ dτ` by the midpoint rule on `n` points of one period.
fn m_of(c0: &Matrix3<f64>, w: f64, theta: &[f64; 12], n: usize) -> Matrix3<f64> {
    let t = std::f64::consts::TAU / w.abs();
    let d = d_of(theta);
    let mut m = Matrix3::zeros();
    for i in 0..n {
        let r = r_bar(c0, w, (i as f64 + 0.5) * t / n as f64);
        m += r * d * r.transpose();
    }
    m / n as f64
}

fn unit_theta(j: usize) -> [f64; 12] {
    let mut th = [0.0; 12];
    th[j] = 1.0;
    th
}

/// Distinct priors per block (so that no block can stand in for another).
const SIGMAS: [f64; 12] = [
    1e-5, 1e-5, 1e-5, 5e-5, 5e-5, 5e-5, 1e-3, 1e-3, 1e-3, 3e-5, 3e-5, 3e-5,
];

fn stitch(rng: &mut Rng) -> BaseballStitch {
    BaseballStitch {
        c0_p_to_i: rng.rotation(),
        rate_rad_s: 0.3 + 1.5 * rng.uniform(),
    }
}

#[test]
fn xval_x_is_a_unit_vector_and_vec_of_b_a_transpose() {
    let mut rng = Rng::new(1);
    for _ in 0..200 {
        let (r, u_f, lam) = (rng.rotation(), rng.unit_vector(), rng.unit_vector());
        let x = kronecker_x(&r, &u_f, &lam);
        assert!((x.norm() - 1.0).abs() < 1e-14, "|x| = {}", x.norm());
        // x = vec(b aᵀ), a = R̆ᵀu_F, b = R̆ᵀλ.
        let (a, b) = (r.transpose() * u_f, r.transpose() * lam);
        assert!((x - vec9(&(b * a.transpose()))).norm() < 1e-14);
    }
}

#[test]
fn xval_kronecker_cost_equals_direct_matrix_algebra() {
    // J = Σ_j σ_j² (λᵀ R̆ M_j R̆ᵀ u_F)², M_j by an independent quadrature of eq. 3.9.
    let mut rng = Rng::new(2);
    for _ in 0..5 {
        let s = stitch(&mut rng);
        let w = w_matrix(&k_matrix(&s, PERIOD_POINTS), &SIGMAS);
        let m: Vec<Matrix3<f64>> = (0..12)
            .map(|j| m_of(&s.c0_p_to_i, s.rate_rad_s, &unit_theta(j), 1000))
            .collect();
        for _ in 0..20 {
            let (r, u_f, lam) = (rng.rotation(), rng.unit_vector(), rng.unit_vector());
            let direct: f64 = (0..12)
                .map(|j| {
                    let v = lam.dot(&(r * m[j] * r.transpose() * u_f));
                    SIGMAS[j] * SIGMAS[j] * v * v
                })
                .sum();
            let kron = cost(&w, &r, &u_f, &lam);
            assert!(
                (kron - direct).abs() <= 1e-10 * direct + 1e-30,
                "Kronecker {kron:e} vs direct {direct:e}"
            );
        }
    }
}

#[test]
fn xval_cost_matches_monte_carlo_expectation() {
    // J = E[(λᵀ R̆ M R̆ᵀ u_F)²] over θ ~ N(0, P_θ), each sample's M by its own quadrature.
    let mut rng = Rng::new(3);
    let s = stitch(&mut rng);
    let w = w_matrix(&k_matrix(&s, PERIOD_POINTS), &SIGMAS);
    let (r, u_f, lam) = (rng.rotation(), rng.unit_vector(), rng.unit_vector());
    let n = 20_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let mut th = [0.0; 12];
        for (t, sg) in th.iter_mut().zip(SIGMAS) {
            *t = sg * rng.normal();
        }
        let m = m_of(&s.c0_p_to_i, s.rate_rad_s, &th, 16);
        sum += lam.dot(&(r * m * r.transpose() * u_f)).powi(2);
    }
    let mc = sum / n as f64;
    let j = cost(&w, &r, &u_f, &lam);
    // The mean of a squared Gaussian has relative 1σ √(2/n) = 1 %.
    assert!((mc - j).abs() <= 0.05 * j, "Monte Carlo {mc:e} vs J {j:e}");
}

#[test]
fn w_is_symmetric_positive_semidefinite() {
    let mut rng = Rng::new(4);
    for _ in 0..10 {
        let w = w_matrix(&k_matrix(&stitch(&mut rng), PERIOD_POINTS), &SIGMAS);
        assert!((w - w.transpose()).norm() <= 1e-15 * w.norm());
        let e = eigenvalues_ascending(&w);
        assert!(e[0] >= -1e-12 * e[8], "eigenvalues {e:?}");
        for _ in 0..20 {
            let x = nalgebra::SVector::<f64, 9>::from_fn(|_, _| rng.normal());
            assert!(x.dot(&(w * x)) >= -1e-12 * e[8] * x.norm_squared());
        }
    }
}

#[test]
fn xval_zero_mean_slew_averages_skew_terms_away() {
    // R̄[v×]R̄ᵀ = [(R̄v)×] and the period mean of R̄ is zero (eq. 3.11), so misalignment and a
    // body-fixed attitude error leave no trace in M; scale factor and non-orthogonality do. The
    // trace of M is Σ s_a, so vec(I)/√3 is an eigenvector of W with eigenvalue σ_s², and
    // the stitch's l = 2 average has rank 3 (m + 2k = 0 for (m, k) = (0, 0), (±2, ∓1)), so W
    // has rank 4.
    let mut rng = Rng::new(5);
    for _ in 0..10 {
        let s = stitch(&mut rng);
        let k = k_matrix(&s, PERIOD_POINTS);
        for j in 3..9 {
            assert!(
                k.column(j).norm() < 1e-14,
                "column {j}: {}",
                k.column(j).norm()
            );
        }
        for j in [0, 1, 2, 10, 11] {
            assert!(k.column(j).norm() > 0.1, "column {j}");
        }
        // Non-orthogonality about the x-axis (the axis of the 2ω turn) averages out too.
        assert!(k.column(9).norm() < 1e-14);
        let w = w_matrix(&k, &SIGMAS);
        let e_i = vec9(&Matrix3::identity()) / 3f64.sqrt();
        assert!((w * e_i - SIGMAS[0].powi(2) * e_i).norm() < 1e-12 * w.norm());
        let eig = eigenvalues_ascending(&w);
        let rank = eig.iter().filter(|e| **e > 1e-12 * eig[8]).count();
        assert_eq!(rank, 4, "{eig:?}");
        // Hence the thesis's bound λ_min(W) is zero, and the trace bound is σ_s² c²/3.
        assert!(eig[0].abs() < 1e-12 * eig[8]);
        let c = 0.3;
        let tb = trace_bound(&w, c);
        assert!((tb - SIGMAS[0].powi(2) * c * c / 3.0).abs() < 1e-9 * tb);
    }
}

#[test]
fn xval_k_is_exact_for_a_few_points() {
    // The integrand has degree 6 in ωτ: 7 trapezoid points are already exact.
    let mut rng = Rng::new(6);
    let s = stitch(&mut rng);
    assert!((k_matrix(&s, 7) - k_matrix(&s, 64)).norm() < 1e-14);
    let m_fine = m_of(&s.c0_p_to_i, s.rate_rad_s, &unit_theta(11), 997);
    assert!((k_matrix(&s, PERIOD_POINTS).column(11) - vec9(&m_fine)).norm() < 1e-14);
}

#[test]
fn minimum_does_not_depend_on_c0_or_rate() {
    // W(C₀) = (C ⊗ C) W(I) (C ⊗ C)ᵀ and W does not depend on ω, so min over R̆ of J is the
    // same for every stitch; the search must find the same value from its fixed starts.
    let mut rng = Rng::new(8);
    let (u_f, lam) = (rng.unit_vector(), rng.unit_vector());
    let best = |s: &BaseballStitch| {
        let w = w_matrix(&k_matrix(s, PERIOD_POINTS), &SIGMAS);
        let scale = eigenvalues_ascending(&w)[8];
        let f = |r: &Matrix3<f64>| cost(&w, r, &u_f, &lam) / scale;
        let m = minimize_over_rotations(&f, &start_rotations());
        m.iter().map(|m| m.value).fold(f64::INFINITY, f64::min) * scale
    };
    let reference = best(&BaseballStitch {
        c0_p_to_i: Matrix3::identity(),
        rate_rad_s: 0.8,
    });
    for _ in 0..3 {
        let b = best(&stitch(&mut rng));
        assert!(
            (b - reference).abs() <= 1e-8 * reference,
            "{b:e} vs {reference:e}"
        );
    }
}

#[test]
fn xval_default_design_respects_the_bounds_and_beats_identity_and_random_search() {
    let scenario = Scenario::default();
    let d = orientation_design(&scenario, "slewing", Which::Downrange).unwrap();
    let o = &d.optimum;
    assert!(
        o.cost >= d.bound - 1e-12 * d.w_eigenvalues[8],
        "{} < {}",
        o.cost,
        d.bound
    );
    assert!(
        o.cost >= d.bound_trace * (1.0 - 1e-9),
        "{} < {}",
        o.cost,
        d.bound_trace
    );
    assert!(d.bound_trace > 0.0);
    assert_eq!(d.w_rank, 4);

    // The reported cost is J of the reported matrix, recomputed from the reported W, λ, u_F.
    let w = nalgebra::SMatrix::<f64, 9, 9>::from_fn(|i, j| d.w[i][j]);
    let lam = Vector3::from(d.lambda_i);
    let u_f = Vector3::from(d.specific_force.direction_i);
    let r = Matrix3::from_fn(|i, j| o.matrix_i[i][j]);
    assert!((cost(&w, &r, &u_f, &lam) - o.cost).abs() <= 1e-12 * o.cost);
    assert!((cost(&w, &Matrix3::identity(), &u_f, &lam) - d.identity.cost).abs() < 1e-24);
    assert!((d.lambda_dot_u_f - lam.dot(&u_f)).abs() < 1e-15);

    // A brute-force search finds the same minimum, and no random rotation does better.
    brute_force_agrees(&w, &u_f, &lam, o.cost);
    let mut rng = Rng::new(7);
    for _ in 0..5000 {
        let j = cost(&w, &rng.rotation(), &u_f, &lam);
        assert!(
            j >= o.cost * (1.0 - 1e-9),
            "random {j:e} < optimum {:e}",
            o.cost
        );
    }

    // The reported representations of R̆ agree.
    let rv = Vector3::from(o.rotation_vector_i_deg).map(f64::to_radians);
    assert!((Rotation3::new(rv).into_inner() - r).norm() < 1e-12);
    assert!((rpy_deg_to_matrix(&o.rpy_i_deg) - r).norm() < 1e-12);
    // The scenario key reproduces the reoriented stitch's C₀ = R̆ C₀.
    let system = scenario.system().unwrap();
    let c_l_to_i = system.fixture.c_site_to_i();
    let c0_new = Matrix3::from_fn(|i, j| d.runs[1].c0_p_to_i[i][j]);
    assert!((c_l_to_i * rpy_deg_to_matrix(&o.initial_rpy_deg) - c0_new).norm() < 1e-12);
    assert!((r * Matrix3::from_fn(|i, j| d.runs[0].c0_p_to_i[i][j]) - c0_new).norm() < 1e-12);

    // The original stitch's run is the study's `baseball_stitch` calibration.
    let study_run = run_named_calibration(&scenario, &system, "baseball_stitch").unwrap();
    let (_, missions) = slewcal::study::run_missions(&scenario, &system).unwrap();
    let slewing = missions.iter().find(|m| m.name == "slewing").unwrap();
    for (k, c) in slewing.covectors.iter().enumerate() {
        let s = c.statistics(&system.model, &study_run.record.p_final);
        let got = &d.runs[0].miss[k];
        assert_eq!(got.covector, c.form);
        assert!((got.miss.index_m2 - s.index_m2).abs() <= 1e-12 * s.index_m2);
    }
    // λ is the normalized velocity part of the downrange covector at launch.
    let fixed = &slewing.covectors[0];
    let lv = fixed.downrange_t0.rows(3, 3).into_owned();
    assert!((Vector3::new(lv[0], lv[1], lv[2]) / lv.norm() - lam).norm() < 1e-12);
}

#[test]
fn xval_crossrange_stabilized_design_respects_the_bounds_and_is_the_brute_force_minimum() {
    let d = orientation_design(&Scenario::default(), "stabilized", Which::Crossrange).unwrap();
    assert_eq!(d.mission, "stabilized");
    assert!(d.optimum.cost >= d.bound_trace * (1.0 - 1e-9));
    assert!(d.optimum.cost >= d.bound - 1e-12 * d.w_eigenvalues[8]);
    assert!(d.specific_force.constancy_ratio > 0.0 && d.specific_force.constancy_ratio < 1.0);
    let w = nalgebra::SMatrix::<f64, 9, 9>::from_fn(|i, j| d.w[i][j]);
    let lam = Vector3::from(d.lambda_i);
    let u_f = Vector3::from(d.specific_force.direction_i);
    let r = Matrix3::from_fn(|i, j| d.optimum.matrix_i[i][j]);
    assert!((cost(&w, &r, &u_f, &lam) - d.optimum.cost).abs() <= 1e-12 * d.optimum.cost);
    brute_force_agrees(&w, &u_f, &lam, d.optimum.cost);
}

/// A rotation from a rotation vector (Rodrigues), written out.
fn rodrigues(r: &Vector3<f64>) -> Matrix3<f64> {
    let a = r.norm();
    if a == 0.0 {
        return Matrix3::identity();
    }
    let k = skew(&(r / a));
    Matrix3::identity() + k * a.sin() + k * k * (1.0 - a.cos())
}

/// Brute force, independent of `orient`'s multi-start Nelder–Mead: J on a 10° grid of
/// roll, pitch, yaw over all of SO(3) (36 × 19 × 36 rotations), then a compass search
/// (±step on each axis of a left rotation vector, the step halved down to 1e-9 rad when no
/// move improves) from the 30 best grid points. Its minimum must equal `optimum` to 1e-6,
/// and no rotation it visits may be below it.
fn brute_force_agrees(
    w: &nalgebra::SMatrix<f64, 9, 9>,
    u_f: &Vector3<f64>,
    lam: &Vector3<f64>,
    optimum: f64,
) {
    let j = |r: &Matrix3<f64>| cost(w, r, u_f, lam);
    let mut grid = Vec::new();
    for a in 0..36 {
        for b in 0..19 {
            for c in 0..36 {
                let rpy = [
                    -180.0 + 10.0 * a as f64,
                    -90.0 + 10.0 * b as f64,
                    -180.0 + 10.0 * c as f64,
                ];
                let r = rpy_deg_to_matrix(&rpy);
                grid.push((j(&r), r));
            }
        }
    }
    grid.sort_by(|x, y| x.0.total_cmp(&y.0));
    assert!(
        grid[0].0 >= optimum * (1.0 - 1e-9),
        "grid {:e} below the optimum {optimum:e}",
        grid[0].0
    );
    let mut best = f64::INFINITY;
    for &(mut value, mut r) in grid.iter().take(30) {
        let mut step = 0.05;
        while step > 1e-9 {
            let mut moved = false;
            for axis in 0..3 {
                for sign in [-1.0, 1.0] {
                    let mut v = Vector3::zeros();
                    v[axis] = sign * step;
                    let candidate = rodrigues(&v) * r;
                    let jc = j(&candidate);
                    if jc < value {
                        (value, r, moved) = (jc, candidate, true);
                    }
                }
            }
            if !moved {
                step *= 0.5;
            }
        }
        assert!(
            value >= optimum * (1.0 - 1e-9),
            "brute force {value:e} below the optimum {optimum:e}"
        );
        best = best.min(value);
    }
    assert!(
        (best - optimum).abs() <= 1e-6 * optimum,
        "brute force {best:e}, optimum {optimum:e}"
    );
}

/// An analytic case of the multi-start search: `‖R − R_t‖²_F = 6 − 2 tr(R_tᵀR)` has its only
/// minimum, 0, at R_t (its other critical points are the maximum set at 180° from R_t), so
/// the search must reach R_t from every one of its starts.
#[test]
fn xval_rotation_search_reaches_the_analytic_minimum_from_every_start() {
    let mut rng = Rng::new(9);
    for _ in 0..3 {
        let target = rng.rotation();
        let f = |r: &Matrix3<f64>| (r - target).norm_squared();
        let starts = start_rotations();
        let minima = minimize_over_rotations(&f, &starts);
        assert_eq!(minima.len(), starts.len());
        for m in &minima {
            let d = (m.rotation - target).norm();
            assert!(d < 1e-6, "from {}: ended {d:e} from the minimum", m.start);
        }
    }
}

#[test]
fn unknown_mission_is_an_error() {
    let e = orientation_design(&Scenario::default(), "orbital", Which::Downrange).unwrap_err();
    assert!(e.to_string().contains("orbital"), "{e}");
}
