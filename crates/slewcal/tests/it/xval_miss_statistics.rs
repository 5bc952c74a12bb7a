//! The miss statistics of `summary.json` (`slewcal::study::MissionResult`: the index, σ_DR,
//! σ_CR, their correlation, the CEP and the error budget) against a dense computation from the
//! same covariance and covectors, done here element by element: `m_kl = Σ_ij λ_k,i P_ij λ_l,j`
//! over the instrument states (§6.2), each block's variance over its three states, the
//! correlation coefficient `m₀₁/√(m₀₀ m₁₁)`, and the CEP's defining probability ½ by sampling
//! the 2-D Gaussian.
//!
//! The study runs the six-position dwell and the baseball stitch (the designed slews' results
//! are computed by the same code), judged by both missions and both covector forms.

use nalgebra::{DMatrix, DVector};
use slewcal::scenario::Scenario;
use slewcal::study::{run_study, MissionResult};

const BLOCKS: [&str; 8] = [
    "gyro_misalignment",
    "gyro_scale_factor",
    "gyro_bias",
    "gyro_nonorthogonality",
    "accel_misalignment",
    "accel_scale_factor",
    "accel_bias",
    "accel_nonorthogonality",
];

/// `aᵀ P b` over the states in `states`, element by element.
fn quadratic(a: &DVector<f64>, p: &DMatrix<f64>, b: &DVector<f64>, states: &[usize]) -> f64 {
    let mut sum = 0.0;
    for &i in states {
        for &j in states {
            sum += a[i] * p[(i, j)] * b[j];
        }
    }
    sum
}

/// Pairs of independent standard normals from a seeded ChaCha8 stream.
struct Normal(rand_chacha::ChaCha8Rng);

impl Normal {
    fn new(seed: u64) -> Normal {
        Normal(rand::SeedableRng::seed_from_u64(seed))
    }
    fn pair(&mut self) -> (f64, f64) {
        use rand_distr::{Distribution, StandardNormal};
        (
            StandardNormal.sample(&mut self.0),
            StandardNormal.sample(&mut self.0),
        )
    }
}

/// The fraction of samples of the zero-mean 2-D Gaussian with covariance `m` within `radius`.
fn fraction_within(m: [[f64; 2]; 2], radius: f64, samples: usize, rng: &mut Normal) -> f64 {
    // m = L Lᵀ, L lower triangular.
    let l00 = m[0][0].sqrt();
    let l10 = m[1][0] / l00;
    let l11 = (m[1][1] - l10 * l10).max(0.0).sqrt();
    let inside = (0..samples)
        .filter(|_| {
            let (a, b) = rng.pair();
            let (x, y) = (l00 * a, l10 * a + l11 * b);
            x * x + y * y <= radius * radius
        })
        .count();
    inside as f64 / samples as f64
}

#[test]
fn xval_miss_statistics_equal_the_dense_miss_covariance() {
    let mut scenario = Scenario::default();
    scenario.study.calibrations = vec!["six_position".into(), "baseball_stitch".into()];
    let study = run_study(&scenario).unwrap();
    let summary = study.summary();
    let names = study.layout.state_names();
    let instrument: Vec<usize> = (0..names.len())
        .filter(|&i| names[i].starts_with("gyro_") || names[i].starts_with("accel_"))
        .collect();
    assert_eq!(instrument.len(), 24);
    let block_states = |b: &str| -> Vec<usize> {
        ["x", "y", "z"]
            .iter()
            .map(|a| {
                let s = format!("{b}_{a}");
                names.iter().position(|n| *n == s).unwrap()
            })
            .collect()
    };
    let p0 = &study.calibrations[0].record.p_initial;
    let mut rng = Normal::new(2005);
    let mut compared = 0;
    let mut largest_correlation = 0.0f64;
    for (entry, (mission, covectors)) in summary.missions.iter().zip(study.mission_covectors()) {
        assert_eq!(entry.name, mission.name);
        assert_eq!(entry.covector, covectors.form);
        let lam = [&covectors.downrange_t0, &covectors.crossrange_t0];
        let rows: Vec<(&MissionResult, &DMatrix<f64>)> = std::iter::once((&entry.uncalibrated, p0))
            .chain(entry.results.iter().map(|r| {
                let run = study
                    .calibrations
                    .iter()
                    .find(|c| c.name == r.calibration)
                    .unwrap();
                (r, &run.record.p_final)
            }))
            .collect();
        for (r, p) in rows {
            let what = format!(
                "{} {} {}",
                entry.name,
                entry.covector.as_str(),
                r.calibration
            );
            let m = [0, 1].map(|k| [0, 1].map(|l| quadratic(lam[k], p, lam[l], &instrument)));
            let index = m[0][0] + m[1][1];
            assert!(
                (r.miss.index_m2 - index).abs() <= 1e-12 * index,
                "{what}: index {} vs dense {index}",
                r.miss.index_m2
            );
            for (got, var, axis) in [
                (r.miss.sigma_downrange_m, m[0][0], "downrange"),
                (r.miss.sigma_crossrange_m, m[1][1], "crossrange"),
            ] {
                assert!(
                    (got - var.sqrt()).abs() <= 1e-12 * var.sqrt(),
                    "{what}: σ {axis} {got} vs dense {}",
                    var.sqrt()
                );
            }
            let rho = m[0][1] / (m[0][0] * m[1][1]).sqrt();
            assert!(rho.abs() <= 1.0);
            assert!(
                r.miss.correlation.abs() <= 1.0 && (r.miss.correlation - rho).abs() <= 1e-12,
                "{what}: correlation {} vs dense m₀₁/√(m₀₀ m₁₁) = {rho}",
                r.miss.correlation
            );
            largest_correlation = largest_correlation.max(rho.abs());
            // Budget: each block alone, and what the correlations between blocks add.
            for (k, (axis, budget)) in [
                ("downrange", &r.budget_m2.downrange),
                ("crossrange", &r.budget_m2.crossrange),
            ]
            .into_iter()
            .enumerate()
            {
                assert_eq!(budget.len(), BLOCKS.len() + 1, "{what} {axis}");
                let mut blocks_sum = 0.0;
                for b in BLOCKS {
                    let v = quadratic(lam[k], p, lam[k], &block_states(b));
                    blocks_sum += v;
                    assert!(
                        (budget[b] - v).abs() <= 1e-12 * m[k][k],
                        "{what} {axis} {b}: {} vs dense {v}",
                        budget[b]
                    );
                }
                let rest = m[k][k] - blocks_sum;
                assert!(
                    (budget["correlation"] - rest).abs() <= 1e-10 * m[k][k],
                    "{what} {axis} correlation: {} vs dense {rest}",
                    budget["correlation"]
                );
            }
            // CEP: half of the 2-D miss distribution falls within it. 400 000 samples give the
            // fraction to 1σ = 0.0008; 0.004 is 5σ (about 0.6 % of the CEP).
            let f = fraction_within(m, r.miss.cep_m, 400_000, &mut rng);
            assert!(
                (f - 0.5).abs() < 0.004,
                "{what}: {f} of the misses within the CEP"
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 4 * 3);
    // The check of the correlation means something: some misses are correlated.
    assert!(largest_correlation > 0.1, "{largest_correlation}");
}
