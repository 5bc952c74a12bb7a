//! Whether a filter's result is consistent with its own model: the tests that tell data which
//! do not fit the scenario (another fixture, another calibration's motion, a time offset)
//! from a good calibration, and the χ² quantiles they and the Monte Carlo's NEES use.
//!
//! On recorded data ([`estimate_consistency`]), three tests, each with a stated false-alarm
//! rate for a consistent filter:
//! * **NIS.** With `z_k ~ N(0, S_k)`, `Σ_k z_kᵀ S_k⁻¹ z_k ~ χ²(3N)` over N fixes, so the mean
//!   NIS lies in `[q(0.005), q(0.995)] / N` with probability 0.99. Above it the residuals are
//!   larger than the model allows: a failure. Below it the data are quieter than the
//!   scenario's noise (noise-free simulated data, pessimistic `fix_sigma_m` or random walks):
//!   the result is conservative, not wrong, and it is reported but passes.
//! * **Residual.** The position residual RMS over the second half of the fixes against the
//!   RMS the filter expects there, `√(mean tr S / 3)`. For one fix `|z|² / tr S` exceeds 9
//!   with probability at most P(χ²(1) > 9) = 0.27 % (all of S in one direction; 6e-6 if
//!   S ∝ I), less for an average over fixes: a ratio above 3 is a failure.
//! * **Prior.** Each instrument estimate against its prior 1σ: beyond 5σ (probability 6e-7
//!   per state if the truth is drawn from the prior) the estimate is not believable.

use crate::model::instrument::ErrorModel;
use crate::sim::estimate::Estimate;
use serde::{Deserialize, Serialize};

/// The `p` quantile of χ²(k) by the Wilson–Hilferty approximation, for the two-sided
/// intervals used here (`z` the standard normal quantile of `p`). At the 99 % interval's
/// ends its relative error is below 7e-3 on the upper end for any k ≥ 3, and below 4e-3 on
/// both ends for k ≥ 30 (2e-4 for k ≥ 222: 74 fixes; 2e-5 for k ≥ 1200: 50 runs × 24 states).
pub fn chi2_quantile_wh(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Standard normal quantile of 0.995 (the two-sided 99 % interval).
pub const Z_995: f64 = 2.575_829_303_548_901;
/// Standard normal quantile of 0.9995 (the two-sided 99.9 % interval).
pub const Z_9995: f64 = 3.290_526_731_491_926;

/// The two-sided interval of the mean of `n` independent χ²(`dof`) values (`z` the normal
/// quantile of its upper end).
pub fn chi2_mean_interval(n: usize, dof: usize, z: f64) -> [f64; 2] {
    let n = n.max(1) as f64;
    let k = n * dof as f64;
    [chi2_quantile_wh(k, -z) / n, chi2_quantile_wh(k, z) / n]
}

/// The mean-NIS test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct NisTest {
    pub mean: f64,
    /// 3, the dimension of a fix.
    pub expected: f64,
    /// The mean's 99 % interval for a consistent filter.
    pub interval_99: [f64; 2],
    /// Whether the mean is below the interval (quieter data than the model; passes).
    pub below: bool,
    pub pass: bool,
}

/// The residual test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ResidualTest {
    /// RMS of the position residuals per axis over the second half of the fixes (m).
    pub rms_m: f64,
    /// The RMS the filter expects there, `√(mean tr S / 3)` (m).
    pub expected_rms_m: f64,
    /// The failure limit, 3 × `expected_rms_m` (m).
    pub limit_m: f64,
    pub pass: bool,
}

/// An estimate beyond the prior's limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BeyondPrior {
    pub name: String,
    pub unit: String,
    pub estimate: f64,
    pub prior_sigma: f64,
    /// `estimate / prior_sigma`.
    pub ratio: f64,
}

/// The prior test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PriorTest {
    /// The limit in prior 1σ (5).
    pub limit_sigma: f64,
    pub beyond: Vec<BeyondPrior>,
    pub pass: bool,
}

/// The consistency of an estimate on recorded data (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Consistency {
    pub nis: NisTest,
    pub residual: ResidualTest,
    pub prior: PriorTest,
}

/// Limit of the residual RMS in expected RMS.
pub const RESIDUAL_LIMIT: f64 = 3.0;
/// Limit of an estimate in prior 1σ.
pub const PRIOR_LIMIT_SIGMA: f64 = 5.0;

impl Consistency {
    /// Whether every test passes.
    pub fn consistent(&self) -> bool {
        self.nis.pass && self.residual.pass && self.prior.pass
    }

    /// One sentence per failed test, naming it and its figures.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.nis.pass {
            out.push(format!(
                "NIS: mean {} is above its 99 % interval [{}, {}] (3 expected)",
                sig(self.nis.mean),
                sig(self.nis.interval_99[0]),
                sig(self.nis.interval_99[1])
            ));
        }
        if !self.residual.pass {
            out.push(format!(
                "residual: position residuals {} m RMS, more than {} × the {} m the filter expects",
                sig(self.residual.rms_m),
                RESIDUAL_LIMIT,
                sig(self.residual.expected_rms_m)
            ));
        }
        if !self.prior.pass {
            // The five farthest, then a count of the rest.
            let mut far: Vec<&BeyondPrior> = self.prior.beyond.iter().collect();
            far.sort_by(|a, b| b.ratio.abs().total_cmp(&a.ratio.abs()));
            let mut names: Vec<String> = far
                .iter()
                .take(5)
                .map(|b| format!("{} ({}σ)", b.name, sig(b.ratio)))
                .collect();
            if far.len() > 5 {
                names.push(format!("and {} more", far.len() - 5));
            }
            out.push(format!(
                "prior: {} estimate(s) beyond {}σ of the prior: {}",
                self.prior.beyond.len(),
                self.prior.limit_sigma,
                names.join(", ")
            ));
        }
        out
    }
}

/// Four significant digits, without float noise: fixed point from 0.01 to 1e5, else
/// scientific.
fn sig(x: f64) -> String {
    let a = x.abs();
    if (1e-2..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The consistency tests of an estimate made with `model`.
pub fn estimate_consistency(est: &Estimate, model: &ErrorModel) -> Consistency {
    let n = est.innovations.len();
    let interval_99 = chi2_mean_interval(n, 3, Z_995);
    let nis = NisTest {
        mean: est.nis_mean,
        expected: 3.0,
        interval_99,
        below: est.nis_mean < interval_99[0],
        pass: n == 0 || est.nis_mean <= interval_99[1],
    };
    // The residual test is over the kind of est.residual_rms_m, the most numerous reference.
    let of_kind: Vec<_> = est
        .innovations
        .iter()
        .filter(|f| f.kind == est.residual_kind)
        .collect();
    let late = &of_kind[of_kind.len() / 2..];
    let expected_rms_m = (late
        .iter()
        .map(|f| f.innovation_cov.trace() / 3.0)
        .sum::<f64>()
        / late.len().max(1) as f64)
        .sqrt();
    let residual = ResidualTest {
        rms_m: est.residual_rms_m,
        expected_rms_m,
        limit_m: RESIDUAL_LIMIT * expected_rms_m,
        pass: est.residual_rms_m <= RESIDUAL_LIMIT * expected_rms_m,
    };
    let layout = model.layout();
    let prior_sigma = model.prior_sigma();
    let beyond: Vec<BeyondPrior> = layout
        .instrument_range()
        .filter_map(|i| {
            let ratio = est.theta[i] / prior_sigma[i];
            (ratio.abs() > PRIOR_LIMIT_SIGMA || !ratio.is_finite()).then(|| {
                let (name, unit) = layout.state(i).expect("in layout");
                BeyondPrior {
                    name,
                    unit: unit.to_string(),
                    estimate: est.theta[i],
                    prior_sigma: prior_sigma[i],
                    ratio,
                }
            })
        })
        .collect();
    let prior = PriorTest {
        limit_sigma: PRIOR_LIMIT_SIGMA,
        pass: beyond.is_empty(),
        beyond,
    };
    Consistency {
        nis,
        residual,
        prior,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson–Hilferty against tabulated χ² quantiles: k = 3, 30 and 100 from Abramowitz &
    /// Stegun, Table 26.8; k = 222 (74 fixes × 3) and 1200 (50 runs × 24 states) from
    /// `scipy.stats.chi2.ppf` (SciPy 1.17).
    #[test]
    fn xval_chi2_quantiles_against_the_table() {
        // (k, p = 0.995 quantile, p = 0.005 quantile, the documented relative bound); k = 3
        // checks the upper end only.
        for (k, hi, lo, tol) in [
            (3.0, 12.838, f64::NAN, 7e-3),
            (30.0, 53.672, 13.787, 4e-3),
            (100.0, 140.169, 67.328, 4e-3),
            (222.0, 280.024, 171.482, 2e-4),
            (1200.0, 1329.943, 1077.569, 2e-5),
        ] {
            let (q_hi, q_lo) = (chi2_quantile_wh(k, Z_995), chi2_quantile_wh(k, -Z_995));
            assert!((q_hi - hi).abs() / hi < tol, "k = {k}: {q_hi} vs {hi}");
            if lo.is_finite() {
                assert!((q_lo - lo).abs() / lo < tol, "k = {k}: {q_lo} vs {lo}");
            }
        }
    }
}
