//! What an instrument covariance leaves of a mission's miss (thesis §6.2; MODEL.md "Mission
//! and covector").
//!
//! With the instrument part `λ_i(t_0)` of the downrange and crossrange covectors
//! ([`instrument_part`]) and a calibrated instrument covariance `P_ii`, the 2×2 miss covariance
//! is `Λᵀ P_ii Λ`, `Λ = [λ_DR,i λ_CR,i]` ([`MissCovectors::miss_covariance`]); its trace is the
//! mission index of Figures 6-9 and 6-10, `Σ_k λ_{k,i}ᵀ P_ii λ_{k,i}`, its diagonal the 1σ
//! misses, and [`cep_m`] its exact circular error probable. [`budget_m2`] splits one miss's
//! variance by error block.

use super::covector::MissCovectors;
use crate::model::instrument::ErrorModel;
use crate::numerics::{find_root, RootError, RootTolerance};
use nalgebra::{DMatrix, DVector, Matrix2};
use std::convert::Infallible;

/// The miss that an instrument covariance leaves (serialized flat into the miss entries of
/// `summary.json` and of the orientation design, in this field order).
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct MissStatistics {
    /// `λ_DRᵀ P_ii λ_DR + λ_CRᵀ P_ii λ_CR` (m²), the index of Figures 6-9 and 6-10.
    pub index_m2: f64,
    pub sigma_downrange_m: f64,
    pub sigma_crossrange_m: f64,
    /// Downrange/crossrange correlation coefficient.
    pub correlation: f64,
    /// Exact circular error probable of the 2×2 miss covariance (m).
    pub cep_m: f64,
}

/// The instrument part of a covector.
pub fn instrument_part(model: &ErrorModel, lam: &DVector<f64>) -> DVector<f64> {
    let r = model.layout().instrument_range();
    lam.rows(r.start, r.len()).into_owned()
}

impl MissCovectors {
    /// The 2×2 downrange/crossrange miss covariance `Λᵀ P_ii Λ` of the instrument errors in
    /// `p` (a full covariance; only its instrument block is used).
    pub fn miss_covariance(&self, model: &ErrorModel, p: &DMatrix<f64>) -> Matrix2<f64> {
        let r = model.layout().instrument_range();
        let pii = p.view((r.start, r.start), (r.len(), r.len()));
        let a = instrument_part(model, &self.downrange_t0);
        let b = instrument_part(model, &self.crossrange_t0);
        let pa = pii * &a;
        let pb = pii * &b;
        Matrix2::new(a.dot(&pa), a.dot(&pb), b.dot(&pa), b.dot(&pb))
    }

    pub fn statistics(&self, model: &ErrorModel, p: &DMatrix<f64>) -> MissStatistics {
        let m = self.miss_covariance(model, p);
        let (sd, sc) = (m[(0, 0)].sqrt(), m[(1, 1)].sqrt());
        MissStatistics {
            index_m2: m[(0, 0)] + m[(1, 1)],
            sigma_downrange_m: sd,
            sigma_crossrange_m: sc,
            correlation: if sd > 0.0 && sc > 0.0 {
                m[(0, 1)] / (sd * sc)
            } else {
                0.0
            },
            cep_m: cep_m(&m),
        }
    }

    /// The mission index `Σ_k λ_kᵀ P_ii λ_k` (m²) only.
    pub fn index_m2(&self, model: &ErrorModel, p: &DMatrix<f64>) -> f64 {
        let m = self.miss_covariance(model, p);
        m[(0, 0)] + m[(1, 1)]
    }
}

/// Probability that a zero-mean 2-D Gaussian with principal standard deviations `s1 ≥ s2`
/// lands within radius `r`. With `x = s1 ρ cos ψ`, `y = s2 ρ sin ψ` the density is the
/// standard normal in (ρ, ψ), and the circle is `ρ ≤ r/√(s1² cos²ψ + s2² sin²ψ)`, so
/// `P(r) = 1/(2π) ∫₀^{2π} (1 − exp(−r² / (2 (s1² cos²ψ + s2² sin²ψ)))) dψ`,
/// a smooth periodic integrand (even as s2 → 0), integrated by the midpoint rule on 720 points
/// (for a periodic integrand as accurate as the trapezoidal rule: exponentially).
pub fn probability_within(s1: f64, s2: f64, r: f64) -> f64 {
    let n = 720;
    let mut sum = 0.0;
    for i in 0..n {
        let psi = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
        let d = (s1 * psi.cos()).powi(2) + (s2 * psi.sin()).powi(2);
        sum += -(-0.5 * r * r / d).exp_m1();
    }
    sum / n as f64
}

/// Exact CEP of a 2×2 covariance: the radius with `P(r) = ½` of [`probability_within`], by
/// [`find_root`] to full precision in the bracket `[0, 1.2 (s1 + s2)]` (P there exceeds ½). A
/// degenerate ellipse (s2 = 0) gives the 1-D median `0.6744897… s1`.
pub fn cep_m(cov: &Matrix2<f64>) -> f64 {
    let e = cov.symmetric_eigenvalues();
    let s1 = e.max().max(0.0).sqrt();
    let s2 = e.min().max(0.0).sqrt();
    if s1 == 0.0 {
        return 0.0;
    }
    if s2 == 0.0 {
        // A line: the 1-D median of |x|.
        return 0.674_489_750_196_081_7 * s1;
    }
    let excess = |r: f64| Ok::<f64, Infallible>(probability_within(s1, s2, r) - 0.5);
    let hi = 1.2 * s1 + 1.2 * s2;
    let Ok(f_hi) = excess(hi);
    let full = RootTolerance { x: 0.0, f: 0.0 };
    match find_root(excess, (0.0, -0.5), (hi, f_hi), full) {
        Ok(root) => root.x,
        Err(RootError::NotBracketed { .. }) => unreachable!("P(1.2 (s1 + s2)) > ½"),
        Err(RootError::Function(never)) => match never {},
    }
}

/// Contribution of each instrument-error block to the variance of one miss (m²): block `b`
/// alone gives `λ_bᵀ P_bb λ_b`; what the correlations between blocks add (negative when the
/// calibration has learnt how errors offset each other) is the entry `correlation`, so the
/// entries sum to `λ_iᵀ P_ii λ_i`.
pub fn budget_m2(
    model: &ErrorModel,
    lam: &DVector<f64>,
    p: &DMatrix<f64>,
) -> indexmap::IndexMap<String, f64> {
    let r = model.layout().instrument_range();
    let li = lam.rows(r.start, r.len());
    let total = li.dot(&(p.view((r.start, r.start), (r.len(), r.len())) * li));
    let mut out = indexmap::IndexMap::new();
    let mut sum = 0.0;
    for b in model.layout().instrument_blocks() {
        let n = b.range.len();
        let lb = lam.rows(b.range.start, n);
        let pb = p.view((b.range.start, b.range.start), (n, n));
        let v = lb.dot(&(pb * lb));
        sum += v;
        out.insert(b.name.clone(), v);
    }
    // Below roundoff of the sum, the remainder is zero (an uncorrelated covariance).
    let rest = total - sum;
    let rest = if rest.abs() <= 1e-12 * total.abs() {
        0.0
    } else {
        rest
    };
    out.insert("correlation".to_string(), rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xval_cep_circular_and_degenerate_cases() {
        // Circular: CEP = σ √(2 ln 2).
        let c = cep_m(&Matrix2::new(4.0, 0.0, 0.0, 4.0));
        assert!(
            (c - 2.0 * (2.0f64 * 2.0f64.ln()).sqrt()).abs() < 1e-9,
            "{c}"
        );
        // Very elongated: tends to the 1-D median 0.6745 σ₁.
        let c = cep_m(&Matrix2::new(1.0, 0.0, 0.0, 1e-6));
        assert!((c - 0.674_489_75).abs() < 2e-3, "{c}");
        // Rotation invariance, and the 0.59(σ₁+σ₂) rule within its known ~3 % for σ₂/σ₁ = 0.5.
        let r = nalgebra::Rotation2::new(0.7).into_inner();
        let d = Matrix2::new(4.0, 0.0, 0.0, 1.0);
        let c1 = cep_m(&d);
        let c2 = cep_m(&(r * d * r.transpose()));
        assert!((c1 - c2).abs() < 1e-9);
        assert!((c1 / (0.59 * 3.0) - 1.0).abs() < 0.03, "{c1}");
    }
}
