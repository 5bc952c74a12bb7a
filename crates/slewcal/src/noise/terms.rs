//! The IEEE Std 952-1997 / 1293-1998 noise terms of an Allan deviation curve (Annex C of
//! both), each read two ways.
//!
//! The terms and their Allan variances (τ in s):
//!
//! | term | σ²(τ) | log-log slope of σ | read on its slope line at |
//! |---|---|---|---|
//! | quantization Q | `3Q²/τ²` | −1 | τ = √3 s |
//! | white noise N (ARW, VRW) | `N²/τ` | −½ | τ = 1 s |
//! | bias instability B | `(2 ln 2/π) B²` (flicker) | 0 | the flat minimum: `B = σ_min/0.664` |
//! | rate random walk K | `K²τ/3` | +½ | τ = 3 s |
//! | rate ramp R | `R²τ²/2` | +1 | τ = √2 s |
//!
//! * **Slope lines** ([`LineReading`]): the line of a term's slope through the points where the
//!   curve has that slope (its local log-log slope over ±0.2 decade within ±0.1 of the
//!   term's), read at the table's τ: `σ(τ)·g(τ)` (`g = τ/√3, √τ, 1/0.664, √(3/τ), √2/τ`)
//!   averaged over those points in log, weighted by their EDF, with the interval of the point
//!   of most EDF (the points share data, so their intervals do not shrink together). Where no
//!   point has the slope, the line that touches the curve from below (the least `σ·g`; for B
//!   that is the IEEE flat minimum rule). Since every term's σ lies below the total curve, the
//!   reading is an upper bound of the term, equal to it where the term alone makes the curve;
//!   where terms overlap it reads high.
//! * **Fit** of the whole curve: `σ²(τ) = Σ_j c_j φ_j(τ)` with `c_j = Q², N², B², K², R² ≥ 0`,
//!   weighted by the variance of each point's Allan variance, `2σ⁴/edf` (with σ² of the
//!   fitted model, iterated), by nonnegative least squares solved exactly over every subset
//!   of terms (the NNLS optimum is the unconstrained fit on its support); among the subsets
//!   whose coefficients are all positive the one of least `χ² + 2p` (Akaike; p the
//!   coefficients, plus the correlation time with B) is taken, so that a term the curve does
//!   not need is 0 rather than a fit of noise. The bias instability's φ is that of a
//!   first-order Gauss–Markov process of correlation time τ_c (the truth simulator's, and the
//!   bias model of navigation filters; IEEE Std 952-1997 Annex C, exponentially correlated (Markov) noise,
//!   `σ²(τ) = (2σ_b²τ_c/τ)[1 − (τ_c/2τ)(3 − 4e^{−τ/τ_c} + e^{−2τ/τ_c})]`), scaled so that its
//!   maximum, at τ = 1.8926 τ_c, is `(2 ln 2/π) B²`: B is what the flat-minimum rule reads on
//!   the process alone. τ_c is searched on the τ grid (10 per decade) and refined by golden
//!   section on log τ_c.
//! * **Uncertainty** of a fitted term: from the fit's covariance `(AᵀWA)⁻¹` on its support,
//!   `σ_c/(2√c)`; a term fitted as 0 gets `√σ_c` of the fit with it added. The points of an
//!   overlapping Allan deviation share data, which the weights ignore: the uncertainties are
//!   a lower bound.
//! * **Noise type** of each point for its EDF: that of the term that contributes most there
//!   (Q white phase, N white frequency, K and R random-walk frequency, B flicker frequency
//!   near its peak and, where its slope is beyond ±¼, random-walk or white frequency).
//!
//! **Which is reported**: the fit. The slope lines are biased high wherever another term adds
//! to the curve — at τ = 1 s beside quantization or a bias bump, at the flat minimum beside
//! the white noise and the random walk, which lift it by tens of percent — while the fit
//! separates the terms by their shapes over the whole curve. The slope lines stay in the
//! output as the IEEE reading and an upper bound.

use super::adev::{edf, NoiseType};
use crate::numerics::golden_section_min;
pub use crate::sim::instrument_noise::{
    markov_shape, markov_sigma_for_bias_instability, FLICKER_FACTOR, MARKOV_PEAK, MARKOV_PEAK_TAU,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The five terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TermKind {
    Quantization,
    White,
    BiasInstability,
    RateRandomWalk,
    RateRamp,
}

/// The terms in the order of the table.
pub const TERMS: [TermKind; 5] = [
    TermKind::Quantization,
    TermKind::White,
    TermKind::BiasInstability,
    TermKind::RateRandomWalk,
    TermKind::RateRamp,
];

impl TermKind {
    /// The log-log slope of σ.
    pub fn slope(self) -> f64 {
        match self {
            TermKind::Quantization => -1.0,
            TermKind::White => -0.5,
            TermKind::BiasInstability => 0.0,
            TermKind::RateRandomWalk => 0.5,
            TermKind::RateRamp => 1.0,
        }
    }

    /// φ(τ): the Allan variance of the term of value 1 (B's of correlation time `tc_s`).
    pub fn basis(self, tau_s: f64, tc_s: f64) -> f64 {
        match self {
            TermKind::Quantization => 3.0 / (tau_s * tau_s),
            TermKind::White => 1.0 / tau_s,
            TermKind::BiasInstability => {
                FLICKER_FACTOR * FLICKER_FACTOR * markov_shape(tau_s / tc_s) / MARKOV_PEAK
            }
            TermKind::RateRandomWalk => tau_s / 3.0,
            TermKind::RateRamp => tau_s * tau_s / 2.0,
        }
    }

    /// g(τ): the term read from σ at τ on its slope line, `value = σ(τ) g(τ)`.
    pub fn line_factor(self, tau_s: f64) -> f64 {
        match self {
            TermKind::Quantization => tau_s / 3f64.sqrt(),
            TermKind::White => tau_s.sqrt(),
            TermKind::BiasInstability => 1.0 / FLICKER_FACTOR,
            TermKind::RateRandomWalk => (3.0 / tau_s).sqrt(),
            TermKind::RateRamp => 2f64.sqrt() / tau_s,
        }
    }

    /// The noise type of a point where this term dominates (module doc).
    fn noise_type(self, tau_s: f64, tc_s: f64) -> NoiseType {
        match self {
            TermKind::Quantization => NoiseType::WhitePhase,
            TermKind::White => NoiseType::WhiteFrequency,
            TermKind::RateRandomWalk | TermKind::RateRamp => NoiseType::RandomWalkFrequency,
            TermKind::BiasInstability => {
                let x = tau_s / tc_s;
                let slope = 0.5 * (markov_shape(1.01 * x) / markov_shape(x)).ln() / 1.01f64.ln();
                if slope > 0.25 {
                    NoiseType::RandomWalkFrequency
                } else if slope < -0.25 {
                    NoiseType::WhiteFrequency
                } else {
                    NoiseType::FlickerFrequency
                }
            }
        }
    }

    /// The term's name in the files.
    pub fn name(self) -> &'static str {
        match self {
            TermKind::Quantization => "quantization",
            TermKind::White => "white",
            TermKind::BiasInstability => "bias_instability",
            TermKind::RateRandomWalk => "rate_random_walk",
            TermKind::RateRamp => "rate_ramp",
        }
    }
}

/// A term read on its slope line (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LineReading {
    /// The value read.
    pub value: f64,
    /// The value read on the bounds of the point's confidence interval.
    pub lower: f64,
    pub upper: f64,
    /// The τ of the reading (s): the geometric mean of the points on the line, or the
    /// tangent's point.
    pub tau_s: f64,
    /// The curve's own log-log slope there (the term's slope where the term alone makes it).
    pub curve_slope: f64,
    /// The points on the line (0: none, the tangent from below).
    pub points: usize,
}

/// One term: the fitted value (reported) with its 1σ, and the slope-line reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Term {
    /// The fit's value (module doc: the reported one).
    pub value: f64,
    /// Its 1σ (a lower bound: module doc).
    pub sigma: f64,
    /// The slope-line reading.
    pub line: LineReading,
}

/// The terms of one channel and the fit that gave them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ChannelTerms {
    pub quantization: Term,
    pub white: Term,
    pub bias_instability: Term,
    pub rate_random_walk: Term,
    pub rate_ramp: Term,
    /// The fitted bias's correlation time τ_c (s); its Allan deviation peaks at 1.8926 τ_c.
    pub correlation_time_s: f64,
    /// Where the fitted bias instability peaks (s), 1.8926 τ_c.
    pub bias_instability_tau_s: f64,
    /// The fit's weighted χ² and its points.
    pub chi2: f64,
    pub points: usize,
    /// The noise type of each point (for its EDF), from the fit.
    pub noise_types: Vec<NoiseType>,
    /// The EDF of each point.
    pub edf: Vec<f64>,
}

impl ChannelTerms {
    /// The terms in [`TERMS`] order.
    pub fn terms(&self) -> [&Term; 5] {
        [
            &self.quantization,
            &self.white,
            &self.bias_instability,
            &self.rate_random_walk,
            &self.rate_ramp,
        ]
    }

    /// The fitted curve's Allan deviation at `tau_s`, and that of each term alone.
    pub fn fitted_adev(&self, tau_s: f64) -> (f64, [f64; 5]) {
        let mut each = [0.0; 5];
        for (e, (k, t)) in each.iter_mut().zip(TERMS.iter().zip(self.terms())) {
            *e = t.value * t.value * k.basis(tau_s, self.correlation_time_s);
        }
        (each.iter().sum::<f64>().sqrt(), each.map(f64::sqrt))
    }
}

/// A weighted least-squares solution on a support: coefficients (in the unscaled basis),
/// their covariance's diagonal and χ².
struct Solution {
    support: Vec<usize>,
    c: Vec<f64>,
    var: Vec<f64>,
    chi2: f64,
}

/// The weighted LS fit of `y` by the columns `support` of `a` (rows already weighted), via
/// the SVD of the column-scaled matrix.
fn solve(a: &DMatrix<f64>, y: &DVector<f64>, support: &[usize]) -> Option<Solution> {
    let rows = a.nrows();
    let mut m = DMatrix::zeros(rows, support.len());
    let mut scale = vec![0.0; support.len()];
    for (j, &col) in support.iter().enumerate() {
        let norm = a.column(col).norm();
        if norm == 0.0 || !norm.is_finite() {
            return None;
        }
        scale[j] = norm;
        m.set_column(j, &(a.column(col) / norm));
    }
    let svd = m.clone().svd(true, true);
    let smax = svd.singular_values.max();
    if svd.singular_values.min() <= 1e-12 * smax {
        return None;
    }
    let x = svd.solve(y, 0.0).ok()?;
    let r = &m * &x - y;
    let v_t = svd.v_t.as_ref()?;
    let var: Vec<f64> = (0..support.len())
        .map(|j| {
            (0..support.len())
                .map(|k| (v_t[(k, j)] / svd.singular_values[k]).powi(2))
                .sum::<f64>()
                / (scale[j] * scale[j])
        })
        .collect();
    Some(Solution {
        support: support.to_vec(),
        c: x.iter().zip(&scale).map(|(x, s)| x / s).collect(),
        var,
        chi2: r.norm_squared(),
    })
}

/// The fit at correlation time `tc_s`: the best nonnegative subset by χ² + 2p (module doc),
/// with its criterion.
fn fit_at(taus: &[f64], avar: &[f64], sd: &[f64], tc_s: f64) -> Option<(f64, Solution)> {
    let rows = taus.len();
    let a = DMatrix::from_fn(rows, 5, |i, j| TERMS[j].basis(taus[i], tc_s) / sd[i]);
    let y = DVector::from_fn(rows, |i, _| avar[i] / sd[i]);
    let mut best: Option<(f64, Solution)> = None;
    for mask in 1u32..32 {
        let support: Vec<usize> = (0..5).filter(|j| mask >> j & 1 == 1).collect();
        if support.len() >= rows {
            continue;
        }
        let Some(s) = solve(&a, &y, &support) else {
            continue;
        };
        if s.c.iter().any(|c| *c <= 0.0) {
            continue;
        }
        let p = support.len() + usize::from(support.contains(&2));
        let crit = s.chi2 + 2.0 * p as f64;
        if best.as_ref().is_none_or(|(b, _)| crit < *b) {
            best = Some((crit, s));
        }
    }
    best
}

/// The best fit over the correlation time: a scan of the τ grid at 10 per decade, then golden
/// section on log τ_c within a tenth of a decade of the best.
fn fit_curve(taus: &[f64], avar: &[f64], sd: &[f64]) -> Option<(f64, Solution)> {
    let (lo, hi) = (taus[0].log10(), taus[taus.len() - 1].log10());
    let steps = ((hi - lo) * 10.0).ceil().max(1.0) as usize;
    let mut best: Option<(f64, f64, Solution)> = None;
    for k in 0..=steps {
        let l = lo + (hi - lo) * k as f64 / steps as f64;
        if let Some((crit, s)) = fit_at(taus, avar, sd, 10f64.powf(l)) {
            if best.as_ref().is_none_or(|(b, _, _)| crit < *b) {
                best = Some((crit, l, s));
            }
        }
    }
    let (crit, l, s) = best?;
    if !s.support.contains(&2) {
        return Some((10f64.powf(l), s));
    }
    // On u = log10 τ_c + 100, away from 0 for the relative tolerance (1e-4 decades).
    let f =
        |u: f64| fit_at(taus, avar, sd, 10f64.powf(u - 100.0)).map_or(f64::INFINITY, |(c, _)| c);
    let (u, _) = golden_section_min(f, (l + 99.9, l + 100.1), l + 100.0, 1e-6);
    let x = u - 100.0;
    match fit_at(taus, avar, sd, 10f64.powf(x)).map(|r| (x, r)) {
        Some((x, (c2, s2))) if c2 <= crit => Some((10f64.powf(x), s2)),
        _ => Some((10f64.powf(l), s)),
    }
}

/// The slope-line reading of `kind` from the curve (module doc).
fn line_reading(
    kind: TermKind,
    taus: &[f64],
    adev: &[f64],
    ci: &[[f64; 2]],
    edfs: &[f64],
) -> LineReading {
    let n = taus.len();
    let slope_at = |k: usize, reach: usize| {
        let (a, b) = (
            k.saturating_sub(reach),
            (k + reach).min(n.saturating_sub(1)),
        );
        if b > a && adev[a] > 0.0 && adev[b] > 0.0 {
            (adev[b] / adev[a]).ln() / (taus[b] / taus[a]).ln()
        } else {
            f64::NAN
        }
    };
    let on_line: Vec<usize> = (0..n)
        .filter(|&k| adev[k] > 0.0 && (slope_at(k, LINE_REACH) - kind.slope()).abs() <= LINE_SLOPE)
        .collect();
    if let Some(&best) = on_line
        .iter()
        .max_by(|&&a, &&b| edfs[a].total_cmp(&edfs[b]))
    {
        // The EDF-weighted mean of ln(σ g) over the points on the line (var ln σ ≈ 1/(2 edf)).
        let w: f64 = on_line.iter().map(|&k| edfs[k]).sum();
        let mean =
            |f: &dyn Fn(usize) -> f64| on_line.iter().map(|&k| edfs[k] * f(k)).sum::<f64>() / w;
        let value = mean(&|k| (adev[k] * kind.line_factor(taus[k])).ln()).exp();
        return LineReading {
            value,
            lower: value * ci[best][0] / adev[best],
            upper: value * ci[best][1] / adev[best],
            tau_s: mean(&|k| taus[k].ln()).exp(),
            curve_slope: mean(&|k| slope_at(k, LINE_REACH)),
            points: on_line.len(),
        };
    }
    let k = (0..n).filter(|&k| adev[k] > 0.0).min_by(|&a, &b| {
        (adev[a] * kind.line_factor(taus[a])).total_cmp(&(adev[b] * kind.line_factor(taus[b])))
    });
    let Some(k) = k else {
        return LineReading {
            value: 0.0,
            lower: 0.0,
            upper: 0.0,
            tau_s: taus.first().copied().unwrap_or(0.0),
            curve_slope: 0.0,
            points: 0,
        };
    };
    let g = kind.line_factor(taus[k]);
    let curve_slope = slope_at(k, 1);
    LineReading {
        value: adev[k] * g,
        lower: ci[k][0] * g,
        upper: ci[k][1] * g,
        tau_s: taus[k],
        curve_slope: if curve_slope.is_finite() {
            curve_slope
        } else {
            0.0
        },
        points: 0,
    }
}

/// Grid points either side of a point over which the curve's local slope is taken (0.2
/// decade each way).
const LINE_REACH: usize = 2;
/// How far from a term's slope the local slope of a point on its line may be.
const LINE_SLOPE: f64 = 0.1;

/// The terms of one channel's curve: Allan deviations `adev` at `taus` (s) of averaging
/// factors `ms` of a phase of `n_phase` points, with the confidence interval of each point
/// from its EDF (`interval(σ, edf)`). Returns the terms and each point's interval.
pub fn channel_terms(
    taus: &[f64],
    ms: &[usize],
    n_phase: usize,
    adev: &[f64],
    interval: impl Fn(f64, f64) -> [f64; 2],
) -> (ChannelTerms, Vec<[f64; 2]>) {
    let avar: Vec<f64> = adev.iter().map(|s| s * s).collect();
    // The points the fit can weigh: a positive, finite variance.
    let keep: Vec<usize> = (0..taus.len())
        .filter(|&k| avar[k] > 0.0 && avar[k].is_finite())
        .collect();
    let mut types = vec![NoiseType::WhiteFrequency; taus.len()];
    let edf_of = |types: &[NoiseType]| -> Vec<f64> {
        ms.iter()
            .zip(types)
            .map(|(m, t)| edf(n_phase, *m, *t))
            .collect()
    };
    let mut edfs = edf_of(&types);
    let mut model: Vec<f64> = avar.clone();
    let mut result: Option<(f64, Solution)> = None;
    let (kt, ka): (Vec<f64>, Vec<f64>) = keep.iter().map(|&k| (taus[k], avar[k])).unzip();
    if keep.len() >= 3 {
        for iteration in 0..4 {
            let sd: Vec<f64> = keep
                .iter()
                .map(|&k| model[k].max(1e-300) * (2.0 / edfs[k]).sqrt())
                .collect();
            let Some((tc, s)) = fit_curve(&kt, &ka, &sd) else {
                break;
            };
            let coef = |j: usize| {
                s.support
                    .iter()
                    .position(|&x| x == j)
                    .map_or(0.0, |p| s.c[p])
            };
            for (k, tau) in taus.iter().enumerate() {
                let parts: Vec<f64> = (0..5).map(|j| coef(j) * TERMS[j].basis(*tau, tc)).collect();
                model[k] = parts.iter().sum();
                let dominant = (0..5)
                    .max_by(|&a, &b| parts[a].total_cmp(&parts[b]))
                    .expect("five terms");
                types[k] = TERMS[dominant].noise_type(*tau, tc);
            }
            result = Some((tc, s));
            if iteration == 0 {
                edfs = edf_of(&types);
            }
        }
    }
    let ci: Vec<[f64; 2]> = adev
        .iter()
        .zip(&edfs)
        .map(|(s, e)| interval(*s, *e))
        .collect();
    let (tc, value, sigma, chi2) = match &result {
        Some((tc, s)) => {
            let mut value = [0.0; 5];
            let mut sigma = [0.0; 5];
            for (p, &j) in s.support.iter().enumerate() {
                value[j] = s.c[p].sqrt();
                sigma[j] = s.var[p].sqrt() / (2.0 * value[j]);
            }
            // A term fitted as 0: √σ_c of the fit with it added.
            let sd: Vec<f64> = keep
                .iter()
                .map(|&k| model[k].max(1e-300) * (2.0 / edfs[k]).sqrt())
                .collect();
            let a = DMatrix::from_fn(kt.len(), 5, |i, j| TERMS[j].basis(kt[i], *tc) / sd[i]);
            let y = DVector::from_fn(kt.len(), |i, _| ka[i] / sd[i]);
            for j in (0..5).filter(|j| !s.support.contains(j)) {
                let mut sup = s.support.clone();
                sup.push(j);
                if let Some(t) = solve(&a, &y, &sup) {
                    sigma[j] = t.var[sup.len() - 1].sqrt().sqrt();
                }
            }
            (*tc, value, sigma, s.chi2)
        }
        None => (taus.last().copied().unwrap_or(1.0), [0.0; 5], [0.0; 5], 0.0),
    };
    let term = |j: usize| Term {
        value: value[j],
        sigma: sigma[j],
        line: line_reading(TERMS[j], taus, adev, &ci, &edfs),
    };
    (
        ChannelTerms {
            quantization: term(0),
            white: term(1),
            bias_instability: term(2),
            rate_random_walk: term(3),
            rate_ramp: term(4),
            correlation_time_s: tc,
            bias_instability_tau_s: MARKOV_PEAK_TAU * tc,
            chi2,
            points: keep.len(),
            noise_types: types,
            edf: edfs,
        },
        ci,
    )
}
