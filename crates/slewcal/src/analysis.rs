//! Prior-free and information analyses of a calibration schedule (thesis §4.1–4.2,
//! eq. 4.8, 4.11, 4.15, 4.21; MODEL.md "Other analyses").
//!
//! The information the fixes carry about the state at t₀ is
//! `J = Σᵢ Φ(tᵢ,t₀)ᵀ Hᵀ R⁻¹ H Φ(tᵢ,t₀)` (the order of eq. 4.20 corrected, as MODEL.md says).
//! Without a prior its inverse is the least-squares covariance (eq. 4.8); where J is singular
//! the schedule leaves combinations of states unobservable whatever the prior.
//!
//! Numerically J spans some twenty decades (a 1 mm fix against a 4.8e-7 rad/s bias prior), so
//! it is never formed: the rows `R^{-½} H Φᵢ D` (D the diagonal of prior 1σ, which makes the
//! states dimensionless) are folded into an upper-triangular factor `Rᶠ` with `J' = DJD =
//! RᶠᵀRᶠ` by Householder QR, and the spectrum comes from the singular values of `Rᶠ`, which
//! keeps relative accuracy down to ~1e-16 of the largest. Normalized by the prior, an
//! eigenvalue μ of J' says how many times more the fixes tell about that direction than the
//! prior did: μ ≪ 1 is a weakly observed direction, μ = 0 an unobservable one.

use crate::filter::FilterObserver;
use crate::model::dynamics::NavTransition;
use crate::model::measurement::{Measurement, Observation};
use crate::model::state::{StateLayout, NAV_DIM};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Folds measurement rows into the triangular factor of the normalized information.
#[derive(Debug, Clone)]
pub struct InformationAccumulator {
    /// `D`, the prior 1σ of every state.
    scale: DVector<f64>,
    r: DMatrix<f64>,
    stacked: DMatrix<f64>,
    fixes: usize,
}

impl InformationAccumulator {
    /// For states whose prior 1σ are `prior_sigma` (the normalization D).
    pub fn new(prior_sigma: DVector<f64>) -> Self {
        let n = prior_sigma.len();
        Self {
            scale: prior_sigma,
            r: DMatrix::zeros(n, n),
            stacked: DMatrix::zeros(n + 3, n),
            fixes: 0,
        }
    }

    /// Add a fix whose measurement rows are `h_phi = H Φ(tᵢ, t₀)` (m × n) with noise 1σ
    /// `sigma` on each row.
    pub fn add_fix(&mut self, h_phi: &DMatrix<f64>, sigma: f64) {
        let n = self.scale.len();
        let m = h_phi.nrows();
        if self.stacked.nrows() != n + m {
            self.stacked = DMatrix::zeros(n + m, n);
        }
        self.stacked.rows_mut(0, n).copy_from(&self.r);
        for i in 0..m {
            for j in 0..n {
                self.stacked[(n + i, j)] = h_phi[(i, j)] * self.scale[j] / sigma;
            }
        }
        let qr = self.stacked.clone().qr();
        self.r.copy_from(&qr.r().rows(0, n));
        self.fixes += 1;
    }

    pub fn fixes(&self) -> usize {
        self.fixes
    }

    /// `D`, the prior 1σ the information is normalized by.
    pub fn prior_sigma(&self) -> &DVector<f64> {
        &self.scale
    }

    /// The upper-triangular factor `Rᶠ` of the normalized information, `J' = RᶠᵀRᶠ`: its
    /// singular values squared are the spectrum, to ~1e-16 of the largest (J' itself, formed,
    /// keeps it only to ~1e-16 of the largest eigenvalue).
    pub fn normalized_factor(&self) -> &DMatrix<f64> {
        &self.r
    }

    /// `J' = D J D = RᶠᵀRᶠ` (for inspection and tests).
    pub fn normalized_information(&self) -> DMatrix<f64> {
        self.r.transpose() * &self.r
    }

    /// The information `J` in physical units.
    pub fn information(&self) -> DMatrix<f64> {
        let d_inv = DMatrix::from_diagonal(&self.scale.map(|s| 1.0 / s));
        &d_inv * self.normalized_information() * &d_inv
    }

    /// The analysis of the accumulated information, for a layout and optional covectors
    /// (name, full state vector) and the covariance after calibration with the prior.
    pub fn analyse(
        &self,
        layout: &StateLayout,
        covectors: &[(String, DVector<f64>)],
        p_with_prior: &DMatrix<f64>,
    ) -> Observability {
        observability(&self.r, &self.scale, layout, covectors, p_with_prior)
    }
}

/// A filter observer that folds every measurement into an [`InformationAccumulator`]: it
/// composes the interval transitions into `Φ(tᵢ, t₀)` and adds the rows `H Φ(tᵢ, t₀)` of each
/// measurement, with its noise σ.
pub struct InformationObserver {
    acc: InformationAccumulator,
    cumulative: NavTransition,
    rows: DMatrix<f64>,
}

impl InformationObserver {
    /// For the prior 1σ `prior_sigma` (the normalization D).
    pub fn new(prior_sigma: DVector<f64>) -> Self {
        Self::continuing(InformationAccumulator::new(prior_sigma))
    }

    /// An observer that goes on folding into `acc` (its normalization D): the information of
    /// several runs flown from the same prior, each composing its own `Φ(tᵢ, t₀)` from its t₀,
    /// summed in one factor.
    pub fn continuing(acc: InformationAccumulator) -> Self {
        let n = acc.scale.len();
        Self {
            acc,
            cumulative: NavTransition::identity(n - NAV_DIM),
            rows: DMatrix::zeros(3, n),
        }
    }

    pub fn accumulator(&self) -> &InformationAccumulator {
        &self.acc
    }

    /// The accumulator, to continue with another run ([`InformationObserver::continuing`]).
    pub fn into_accumulator(self) -> InformationAccumulator {
        self.acc
    }
}

impl FilterObserver for InformationObserver {
    fn on_interval(&mut self, _t_end_s: f64, transition: &NavTransition) {
        self.cumulative.compose_after(transition);
    }

    fn on_update(
        &mut self,
        _t_s: f64,
        meas: &dyn Measurement,
        _prior: &DMatrix<f64>,
        _post: &DMatrix<f64>,
    ) {
        // H Φ(tᵢ, t₀) without forming the full Φ = [[T], [0, I]]: for a navigation block its
        // rows of T = [Φ_nn Φ_ni]; for a general H, H_n T + [0 H_i].
        match meas.observation() {
            Observation::NavBlock { row } => {
                self.rows
                    .copy_from(&self.cumulative.phi_nav.fixed_rows::<3>(row));
                self.acc.add_fix(&self.rows, meas.sigma());
            }
            Observation::Dense(h) => {
                let mut rows = h.columns(0, NAV_DIM) * &self.cumulative.phi_nav;
                let ni = h.ncols() - NAV_DIM;
                let mut inst = rows.columns_mut(NAV_DIM, ni);
                inst += h.columns(NAV_DIM, ni);
                self.acc.add_fix(&rows, meas.sigma());
            }
        }
    }
}

/// A combination of states, `Σ cᵢ·stateᵢ`, in physical units of each state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Combination {
    /// (state, coefficient); the largest |coefficient| is 1.
    pub terms: Vec<(String, f64)>,
    /// Normalized information along it (0 for an unobservable combination).
    pub normalized_information: f64,
}

impl std::fmt::Display for Combination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, (name, c)) in self.terms.iter().enumerate() {
            let (sign, mag) = if *c < 0.0 { ("−", -c) } else { ("+", *c) };
            if k == 0 {
                if *c < 0.0 {
                    write!(f, "−")?;
                }
            } else {
                write!(f, " {sign} ")?;
            }
            if (mag - 1.0).abs() < 5e-4 {
                write!(f, "{name}")?;
            } else {
                write!(f, "{}·{name}", format_coefficient(mag))?;
            }
        }
        Ok(())
    }
}

fn format_coefficient(c: f64) -> String {
    if (1e-3..1e4).contains(&c) {
        let s = format!("{c:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{c:.3e}")
    }
}

/// A pair of strongly correlated states after calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CorrelatedPair {
    pub a: String,
    pub b: String,
    pub correlation: f64,
}

/// The prior-free and information figures of a schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Observability {
    /// Eigenvalues of the prior-normalized information `DJD`, largest first (the
    /// observability spectrum).
    pub normalized_spectrum: Vec<f64>,
    /// Number of observed directions (normalized information above
    /// [`UNOBSERVABLE_INFORMATION`]).
    pub rank: usize,
    /// A readable basis of the unobservable combinations (directions of J with normalized
    /// information at most [`UNOBSERVABLE_INFORMATION`]).
    pub unobservable: Vec<Combination>,
    /// The weakest observed directions (smallest nonzero normalized information), weakest
    /// first, at most five.
    pub weakest: Vec<Combination>,
    /// `tr(J⁻¹)` (eq. 4.11, mixed units as the thesis writes it), where J is invertible.
    pub trace_p_prior_free: Option<f64>,
    /// `tr(D⁻¹ J⁻¹ D⁻¹)`: the prior-free variances in units of the prior variances.
    pub normalized_trace_p_prior_free: Option<f64>,
    /// `λᵀ J⁺ λ` (eq. 4.15, m²) per covector, where λ sees no unobservable combination.
    pub lambda_p_lambda_prior_free: Vec<(String, Option<f64>)>,
    /// The information index `tr(P_N⁻¹) = tr(P₀⁻¹ + J)` (eq. 4.21, mixed units).
    pub information_index: f64,
    /// `log det(P₀ P_N⁻¹) = Σ ln(1 + μ)`: the information the calibration adds to the prior,
    /// in nats (no process noise).
    pub log_det_information_gain: f64,
    /// Pairs with |correlation| > 0.9 after calibration with the prior, strongest first.
    pub correlated_pairs: Vec<CorrelatedPair>,
}

/// A direction whose prior-normalized information μ is at most this counts as unobservable:
/// the fixes add less than a millionth of what the prior knew about it. Exactly unobservable
/// combinations of the continuous model come out at μ ~ 1e-8 (the discretization of Φ leaks
/// a little), combinations separated only by the Earth's rotation during a short calibration
/// at ~1e-7; the weakest genuinely observed directions of the thesis schedules are ≳ 1e-2.
/// (Roundoff is far below: the QR factor keeps μ to ~1e-22.)
pub const UNOBSERVABLE_INFORMATION: f64 = 1e-6;

/// In a readable combination, coefficients below this fraction of the largest (in
/// prior-normalized units) are dropped.
pub const COEFFICIENT_CUTOFF: f64 = 1e-3;

fn observability(
    r: &DMatrix<f64>,
    scale: &DVector<f64>,
    layout: &StateLayout,
    covectors: &[(String, DVector<f64>)],
    p_with_prior: &DMatrix<f64>,
) -> Observability {
    let n = r.ncols();
    let svd = r.clone().svd(false, true);
    let v_t = svd.v_t.expect("requested V");
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let is_null = |k: usize| svd.singular_values[k].powi(2) <= UNOBSERVABLE_INFORMATION;
    let normalized_spectrum: Vec<f64> = order
        .iter()
        .map(|&k| svd.singular_values[k].powi(2))
        .collect();
    let null: Vec<usize> = order.iter().copied().filter(|&k| is_null(k)).collect();
    let rank = n - null.len();
    let names = layout.state_names();

    // Null space in normalized coordinates, columns.
    let z = DMatrix::from_fn(n, null.len(), |i, c| v_t[(null[c], i)]);
    let unobservable = readable_basis(&z, scale, &names)
        .into_iter()
        .map(|terms| Combination {
            terms,
            normalized_information: 0.0,
        })
        .collect();
    let weakest = order
        .iter()
        .rev()
        .filter(|&&k| !is_null(k))
        .take(5)
        .map(|&k| {
            let zk = DMatrix::from_fn(n, 1, |i, _| v_t[(k, i)]);
            Combination {
                terms: readable_basis(&zk, scale, &names).remove(0),
                normalized_information: svd.singular_values[k].powi(2),
            }
        })
        .collect();

    // Prior-free covariance where defined: J⁺ = D (RᶠᵀRᶠ)⁺ D via the SVD.
    let pinv_normalized = {
        let mut m = DMatrix::zeros(n, n);
        for &k in order.iter().filter(|&&k| !is_null(k)) {
            let v = v_t.row(k).transpose();
            m += &v * v.transpose() / svd.singular_values[k].powi(2);
        }
        m
    };
    let (trace_p, normalized_trace) = if null.is_empty() {
        let t: f64 = (0..n)
            .map(|i| pinv_normalized[(i, i)] * scale[i] * scale[i])
            .sum();
        (Some(t), Some(pinv_normalized.trace()))
    } else {
        (None, None)
    };
    let lambda_p_lambda_prior_free = covectors
        .iter()
        .map(|(name, lam)| {
            let dl = lam.component_mul(scale);
            let norm = dl.norm();
            let sees_null = z.ncols() > 0 && (z.transpose() * &dl).norm() > 1e-9 * norm;
            let v = (!sees_null && norm > 0.0).then(|| dl.dot(&(&pinv_normalized * &dl)));
            (name.clone(), v)
        })
        .collect();
    let j_normalized_diag: Vec<f64> = (0..n).map(|i| r.column(i).norm_squared()).collect();
    let information_index = (0..n)
        .map(|i| (1.0 + j_normalized_diag[i]) / (scale[i] * scale[i]))
        .sum();
    let log_det_information_gain = svd.singular_values.iter().map(|s| (s * s).ln_1p()).sum();
    Observability {
        normalized_spectrum,
        rank,
        unobservable,
        weakest,
        trace_p_prior_free: trace_p,
        normalized_trace_p_prior_free: normalized_trace,
        lambda_p_lambda_prior_free,
        information_index,
        log_det_information_gain,
        correlated_pairs: correlated_pairs(p_with_prior, &names, 0.9),
    }
}

/// A sparse, readable basis of the column space of `z` (normalized coordinates): Gauss–Jordan
/// elimination with the largest remaining entry as pivot, so each vector has a 1 on its own
/// pivot state and 0 on the others'; then in physical units (`x = D z`), scaled so that its
/// largest coefficient is ±1 (positive on the pivot), entries below 1e-9 of the largest
/// (in normalized units) below [`COEFFICIENT_CUTOFF`] dropped.
pub fn readable_basis(
    z: &DMatrix<f64>,
    scale: &DVector<f64>,
    names: &[String],
) -> Vec<Vec<(String, f64)>> {
    let k = z.ncols();
    let n = z.nrows();
    let mut a = z.transpose(); // k × n, rows span the space
    let mut pivots = Vec::with_capacity(k);
    for row in 0..k {
        // Largest entry among the remaining rows and non-pivot columns.
        let mut best = (row, 0, 0.0f64);
        for r in row..k {
            for c in 0..n {
                if !pivots.contains(&c) && a[(r, c)].abs() > best.2 {
                    best = (r, c, a[(r, c)].abs());
                }
            }
        }
        let (pr, pc, _) = best;
        a.swap_rows(row, pr);
        let p = a[(row, pc)];
        let pivot_row = a.row(row) / p;
        a.set_row(row, &pivot_row);
        for r in 0..k {
            if r != row {
                let f = a[(r, pc)];
                let upd = a.row(r) - &pivot_row * f;
                a.set_row(r, &upd);
            }
        }
        pivots.push(pc);
    }
    (0..k)
        .map(|row| {
            let norm_max = a.row(row).amax();
            let phys: Vec<(usize, f64)> = (0..n)
                .filter(|&c| a[(row, c)].abs() > COEFFICIENT_CUTOFF * norm_max)
                .map(|c| (c, a[(row, c)] * scale[c]))
                .collect();
            let big = phys.iter().map(|t| t.1.abs()).fold(0.0, f64::max);
            let sign = if a[(row, pivots[row])] < 0.0 {
                -1.0
            } else {
                1.0
            };
            let mut terms: Vec<(String, f64)> = phys
                .into_iter()
                .map(|(c, v)| (names[c].clone(), sign * v / big))
                .collect();
            // Largest coefficient first.
            terms.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
            if terms[0].1 < 0.0 {
                for t in &mut terms {
                    t.1 = -t.1;
                }
            }
            terms
        })
        .collect()
}

/// Pairs of states whose correlation in `p` exceeds `threshold` in magnitude, strongest first.
pub fn correlated_pairs(p: &DMatrix<f64>, names: &[String], threshold: f64) -> Vec<CorrelatedPair> {
    let n = p.nrows();
    let mut out = Vec::new();
    for i in 0..n {
        for j in (i + 1)..n {
            let d = (p[(i, i)] * p[(j, j)]).sqrt();
            if d > 0.0 {
                let c = p[(i, j)] / d;
                if c.abs() > threshold {
                    out.push(CorrelatedPair {
                        a: names[i].clone(),
                        b: names[j].clone(),
                        correlation: c,
                    });
                }
            }
        }
    }
    out.sort_by(|x, y| y.correlation.abs().total_cmp(&x.correlation.abs()));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout2() -> StateLayout {
        StateLayout::new([("gyro_bias", "rad/s"), ("gyro_scale_factor", "1")])
    }

    /// A gyro seen only through `b_x + 1.6 s_x` (a constant rate of 1.6 rad/s about x, the
    /// baseball stitch's 2ω) leaves `gyro_bias_x − 0.625·gyro_scale_factor_x` unobservable
    /// (MODEL.md): changing b by 1 and s by −1/1.6 changes no reading.
    #[test]
    fn xval_constant_rate_bias_scale_factor_null_space_is_named() {
        let l = layout2();
        let n = l.dim();
        let mut scale = DVector::from_element(n, 1.0);
        let ib = l.index_of("gyro_bias_x").unwrap();
        let is = l.index_of("gyro_scale_factor_x").unwrap();
        scale[ib] = 4.8e-7;
        scale[is] = 2e-4;
        let mut acc = InformationAccumulator::new(scale.clone());
        // Every state measured directly except the pair, which is seen only as b + 1.6 s.
        for i in 0..n {
            if i == ib || i == is {
                continue;
            }
            let mut h = DMatrix::zeros(1, n);
            h[(0, i)] = 1.0;
            acc.add_fix(&h, 1e-3 * scale[i]);
        }
        let mut h = DMatrix::zeros(1, n);
        h[(0, ib)] = 1.0;
        h[(0, is)] = 1.6;
        acc.add_fix(&h, 1e-9);
        let p = DMatrix::identity(n, n);
        let o = acc.analyse(&l, &[], &p);
        assert_eq!(o.rank, n - 1);
        assert_eq!(o.unobservable.len(), 1);
        let c = &o.unobservable[0];
        // b = −1.6 s along the null direction: gyro_bias_x − 0.625·gyro_scale_factor_x.
        assert_eq!(c.terms.len(), 2, "{c}");
        assert_eq!(c.terms[0].0, "gyro_bias_x");
        assert!((c.terms[0].1 - 1.0).abs() < 1e-12);
        assert_eq!(c.terms[1].0, "gyro_scale_factor_x");
        assert!((c.terms[1].1 + 0.625).abs() < 1e-9, "{c}");
        assert_eq!(c.to_string(), "gyro_bias_x − 0.625·gyro_scale_factor_x");
        assert!(o.trace_p_prior_free.is_none());
    }

    #[test]
    fn xval_accumulated_factor_equals_the_information_sum() {
        let l = layout2();
        let n = l.dim();
        let scale = DVector::from_fn(n, |i, _| 1.0 + i as f64);
        let mut acc = InformationAccumulator::new(scale.clone());
        let mut j = DMatrix::zeros(n, n);
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12345);
        let mut next = move || rng.gen::<f64>() - 0.5;
        for _ in 0..20 {
            let h = DMatrix::from_fn(3, n, |_, _| next());
            acc.add_fix(&h, 0.5);
            j += h.transpose() * &h / 0.25;
        }
        let got = acc.information();
        assert!((&got - &j).norm() < 1e-10 * j.norm());
        let o = acc.analyse(&l, &[], &DMatrix::identity(n, n));
        assert_eq!(o.rank, n);
        // Prior-free covariance = J⁻¹.
        let inv = j.clone().try_inverse().unwrap();
        assert!((o.trace_p_prior_free.unwrap() - inv.trace()).abs() < 1e-9 * inv.trace());
        // Information gain = log det(I + DJD).
        let d = DMatrix::from_diagonal(&scale);
        let gain = (DMatrix::identity(n, n) + &d * &j * &d).determinant().ln();
        assert!((o.log_det_information_gain - gain).abs() < 1e-9 * gain.abs());
    }

    #[test]
    fn correlated_pairs_are_found_and_sorted() {
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let p = DMatrix::from_row_slice(3, 3, &[1.0, 0.95, 0.0, 0.95, 1.0, -0.99, 0.0, -0.99, 1.0]);
        let pairs = correlated_pairs(&p, &names, 0.9);
        assert_eq!(pairs.len(), 2);
        assert_eq!((pairs[0].a.as_str(), pairs[0].b.as_str()), ("b", "c"));
        assert!(pairs[0].correlation < -0.98);
    }
}
