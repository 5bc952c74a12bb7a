//! The covariance filter of a calibration (MODEL.md "Centrifuge fixture" and "Linearized
//! error dynamics", thesis eq. 2.6–2.13).
//!
//! * **Grid.** Fix times and the profile's breaks ([`AttitudeProfile::rate_breaks`]: attitude
//!   events, and the rows of a rate history) are breakpoints; each span between breakpoints is
//!   cut into equal steps no longer than the configured step, so no step straddles a break.
//! * **Propagation.** Between two fixes the per-step transitions are composed on the
//!   navigation rows `T = [Φ_nn Φ_ni]` only — `T ← A T + [0 | B]`, `Q ← A Q Aᵀ + Q_k` — which
//!   is exact and costs a fraction of a covariance step; the covariance is then propagated
//!   once per interval with the structured product for `Φ = [[Φ_nn, Φ_ni], [0, I]]`
//!   (eq. 2.12) in one pass over P: `W = P Tᵀ` (n × 9, `= (T P)ᵀ`), then
//!   `P_nn ← T W + Q`, `P_in ← W[9.., :]` (`= (Φ_nn P_ni + Φ_ni P_ii)ᵀ`), `P_ni ← P_inᵀ`,
//!   `P_ii` unchanged.
//! * **Update.** Position fix `z = δx + ν`, `H = [I₃ 0]`, `R = σ_p² I` (eq. 2.8–2.10),
//!   Joseph form `P⁺ = (I − KH) P (I − KH)ᵀ + K R Kᵀ` written with H's structure as two
//!   rank-3 corrections, then symmetrized.
//!
//! The two products of the covariance step run on faer (`Par::Seq`) through views of the
//! nalgebra storage. Nothing allocates per step; per fix only the recorded 1σ vector and the
//! packing buffer of the update's nalgebra `gemm` are allocated.

use crate::attitude::{AttitudeProfile, DecisionContext};
use crate::dynamics::{Mat9, NavTransition, StepWorkspace, System};
use crate::state::{nav, NAV_DIM};
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, OMatrix, U3, U9};

/// Filter settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    /// Calibration length (s).
    pub duration_s: f64,
    /// Largest integration step (s).
    pub step_s: f64,
}

/// Why a covariance run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("innovation covariance is not positive definite at t = {t_s:.6} s")]
    InnovationNotPositiveDefinite { t_s: f64 },
    #[error("covariance became non-finite at t = {t_s:.6} s")]
    NonFinite { t_s: f64 },
    #[error("invalid filter configuration: {0}")]
    Config(String),
}

/// Hooks into a run, for analyses that need more than the recorded 1σ (`Send`, so that a run
/// can move to a pool thread; see [`AttitudeProfile::decides_in_parallel`]).
pub trait FilterObserver: Send {
    /// The transition of the interval that ends at the fix `t_end_s`, just before the
    /// covariance is propagated with it (for analyses that compose `Φ(tᵢ, t₀)`).
    fn on_interval(&mut self, _t_end_s: f64, _transition: &NavTransition) {}
    /// After the update at fix `t_s`, with the prior and posterior covariance.
    fn on_fix(&mut self, _t_s: f64, _p_prior: &DMatrix<f64>, _p_post: &DMatrix<f64>) {}
}

/// An observer that does nothing.
pub struct NoObserver;
impl FilterObserver for NoObserver {}

/// What a calibration run leaves.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRecord {
    /// t = 0 and the time of every fix.
    pub times_s: Vec<f64>,
    /// 1σ of every state at those times (after the update).
    pub sigma: Vec<DVector<f64>>,
    /// Covariance at t = 0.
    pub p_initial: DMatrix<f64>,
    /// Covariance at the end of the calibration (`duration_s`).
    pub p_final: DMatrix<f64>,
    pub duration_s: f64,
    pub n_steps: usize,
    pub n_fixes: usize,
}

impl CalibrationRecord {
    pub fn final_sigma(&self) -> DVector<f64> {
        self.p_final.diagonal().map(f64::sqrt)
    }
}

/// Grid segment ends: the sorted union of fix times, events and the end, with duplicates
/// (within 1e-9 s) removed. Each entry says whether a fix is taken there.
pub fn breakpoints(fix_times: &[f64], events: &[f64], duration_s: f64) -> Vec<(f64, bool)> {
    let mut all: Vec<(f64, bool)> = fix_times
        .iter()
        .filter(|t| **t > 0.0 && **t <= duration_s + 1e-9)
        .map(|t| (*t, true))
        .chain(
            events
                .iter()
                .filter(|t| **t > 0.0 && **t < duration_s)
                .map(|t| (*t, false)),
        )
        .chain(std::iter::once((duration_s, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, bool)> = Vec::with_capacity(all.len());
    for (t, fix) in all {
        match out.last_mut() {
            Some(last) if (t - last.0).abs() < 1e-9 => last.1 |= fix,
            _ => out.push((t, fix)),
        }
    }
    out
}

/// Number of equal steps, each at most `step_s`, that cover a span of `span_s`.
pub fn steps_in_span(span_s: f64, step_s: f64) -> usize {
    ((span_s / step_s) - 1e-9).ceil().max(1.0) as usize
}

/// Preallocated buffers of a run.
struct Workspace {
    step: NavTransition,
    interval: NavTransition,
    step_ws: StepWorkspace,
    prop: PropagateWorkspace,
    upd: UpdateWorkspace,
}

/// Scratch space for [`propagate_structured`].
pub struct PropagateWorkspace {
    /// `W = P Tᵀ`, n × 9.
    w: OMatrix<f64, Dyn, U9>,
    p_nn: Mat9,
}

impl PropagateWorkspace {
    pub fn new(n_instrument: usize) -> Self {
        Self {
            w: OMatrix::<f64, Dyn, U9>::zeros(NAV_DIM + n_instrument),
            p_nn: Mat9::zeros(),
        }
    }
}

/// `P ← Φ P Φᵀ + Q` for `Φ = [[Φ_nn, Φ_ni], [0, I]]`, using the structure (no allocation):
/// `W = P Tᵀ`, `P_nn ← T W + Q` (symmetrized), `P_in ← W[9.., :]`, `P_ni ← P_inᵀ` with
/// `T = [Φ_nn Φ_ni]`. P must be symmetric (`W` is `(T P)ᵀ` then); the result is exactly so.
pub fn propagate_structured(p: &mut DMatrix<f64>, tr: &NavTransition, ws: &mut PropagateWorkspace) {
    const N: usize = NAV_DIM;
    let n = p.nrows();
    assert!(
        p.ncols() == n && tr.phi_nav.ncols() == n && ws.w.nrows() == n,
        "P, the transition and the workspace must have the same state dimension"
    );
    let t = MatRef::from_column_major_slice(tr.phi_nav.as_slice(), N, n);
    {
        // W = P Tᵀ. The attitude rows of T are zero outside the attitude and gyro columns
        // (φ sees neither δx, δv nor the accelerometer errors); where such a zero margin is
        // found (≥ 8 columns), their three columns of W take only the non-zero range of P's
        // columns (−18% of the work for the thesis layout: 15 of 33 columns). One or two rows
        // beyond a multiple of 8 (n = 33: the last) are cheaper as `W[i, :] = T P[:, i]` (P is
        // symmetric) than in faer's masked edge kernel.
        let tail = if n % 8 <= 2 { n % 8 } else { 0 };
        let m = n - tail;
        for i in m..n {
            let mut row = [0.0; N];
            let p_i = &p.as_slice()[i * n..(i + 1) * n];
            for (t_c, x) in tr.phi_nav.as_slice().chunks_exact(N).zip(p_i) {
                for (r, t) in row.iter_mut().zip(t_c) {
                    *r += t * x;
                }
            }
            for (c, v) in row.iter().enumerate() {
                ws.w[(i, c)] = *v;
            }
        }
        let pv = MatRef::from_column_major_slice(p.as_slice(), n, n).subrows(0, m);
        let w = MatMut::from_column_major_slice_mut(ws.w.as_mut_slice(), n, N);
        let mut w = w.subrows_mut(0, m);
        let (lo, hi) = nonzero_column_range(tr.phi_nav.as_slice(), ATT);
        if hi - lo + 8 <= n {
            let (x, a) = (t.subrows(0, ATT), t.submatrix(ATT, lo, N - ATT, hi - lo));
            let w_x = w.rb_mut().subcols_mut(0, ATT);
            matmul(w_x, Accum::Replace, pv, x.transpose(), 1.0, Par::Seq);
            let mut w_a = w.rb_mut().subcols_mut(ATT, N - ATT);
            if hi > lo {
                matmul(
                    w_a,
                    Accum::Replace,
                    pv.subcols(lo, hi - lo),
                    a.transpose(),
                    1.0,
                    Par::Seq,
                );
            } else {
                w_a.fill(0.0);
            }
        } else {
            matmul(w, Accum::Replace, pv, t.transpose(), 1.0, Par::Seq);
        }
    }
    // P_nn = T W + Q: rows 0..8 (all nine columns) in one product and the corner (8, 8) as a
    // dot product; row 8 follows by symmetry. Eight rows are two AVX2 vectors: faer's
    // small-matrix kernel does 8×33×9 and the corner in about two thirds of the time of
    // 9×33×9 (measured).
    let w = ws.w.as_slice();
    ws.p_nn.copy_from(&tr.q_nn);
    {
        let top =
            MatMut::from_column_major_slice_with_stride_mut(ws.p_nn.as_mut_slice(), N - 1, N, N);
        let wv = MatRef::from_column_major_slice(w, n, N);
        matmul(top, Accum::Add, t.subrows(0, N - 1), wv, 1.0, Par::Seq);
    }
    let t_cols = tr.phi_nav.as_slice().chunks_exact(N);
    let w_last = &w[n * (N - 1)..n * N];
    ws.p_nn[(N - 1, N - 1)] += t_cols
        .zip(w_last)
        .map(|(t_c, b)| t_c[N - 1] * b)
        .sum::<f64>();

    let q = ws.p_nn.as_slice();
    let p_nn = |r: usize, c: usize| {
        if r == N - 1 || c == N - 1 {
            q[r.min(c) + N * (N - 1)]
        } else {
            0.5 * (q[r + N * c] + q[c + N * r])
        }
    };
    let (nav_cols, inst_cols) = p.as_mut_slice().split_at_mut(N * n);
    for (c, col) in nav_cols.chunks_exact_mut(n).enumerate() {
        for (r, v) in col[..N].iter_mut().enumerate() {
            *v = p_nn(r, c);
        }
        col[N..].copy_from_slice(&w[c * n + N..(c + 1) * n]);
    }
    for (r, w_r) in w.chunks_exact(n).enumerate() {
        for (col, v) in inst_cols.chunks_exact_mut(n).zip(&w_r[N..]) {
            col[r] = *v;
        }
    }
}

/// First attitude row of the navigation block.
const ATT: usize = nav::ATTITUDE_ROW;

/// `[lo, hi)`: the columns of the 9 × n column-major `t` whose rows `row..9` are not all zero
/// lie in this range (`lo == hi` if there are none).
fn nonzero_column_range(t: &[f64], row: usize) -> (usize, usize) {
    let nz = |c: &[f64]| c[row..].iter().any(|v| *v != 0.0);
    let mut cols = t.chunks_exact(NAV_DIM);
    let lo = cols.position(nz).unwrap_or(t.len() / NAV_DIM);
    let hi = t.chunks_exact(NAV_DIM).rposition(nz).map_or(lo, |c| c + 1);
    (lo, hi)
}

/// Reference dense propagation `Φ P Φᵀ + Q` with the full n×n Φ (allocates; for tests and
/// benchmarks).
pub fn propagate_dense(p: &DMatrix<f64>, phi: &DMatrix<f64>, q_nn: &Mat9) -> DMatrix<f64> {
    let mut out = phi * p * phi.transpose();
    let mut q = out.fixed_view_mut::<9, 9>(0, 0);
    q += q_nn;
    out
}

/// Scratch space for [`update_position_fix`].
pub struct UpdateWorkspace {
    k: OMatrix<f64, Dyn, U3>,
    kt: OMatrix<f64, U3, Dyn>,
    row: OMatrix<f64, U3, Dyn>,
    col: OMatrix<f64, Dyn, U3>,
}

impl UpdateWorkspace {
    pub fn new(n: usize) -> Self {
        Self {
            k: OMatrix::<f64, Dyn, U3>::zeros(n),
            kt: OMatrix::<f64, U3, Dyn>::zeros(n),
            row: OMatrix::<f64, U3, Dyn>::zeros(n),
            col: OMatrix::<f64, Dyn, U3>::zeros(n),
        }
    }
}

/// Joseph-form update for a 3-D position fix with `R = σ² I`, using `H = [I₃ 0]`:
/// `K = P Hᵀ S⁻¹`, `A = P − K (HP)`, `P⁺ = A − (A Hᵀ) Kᵀ + σ² K Kᵀ` — the Joseph form
/// `(I − KH) P (I − KH)ᵀ + K R Kᵀ` expanded. Returns `false` if S is not positive definite.
pub fn update_position_fix(p: &mut DMatrix<f64>, sigma_m: f64, ws: &mut UpdateWorkspace) -> bool {
    let pos = nav::POSITION_ROW;
    let r = sigma_m * sigma_m;
    let s: Matrix3<f64> = p.fixed_view::<3, 3>(pos, pos) + Matrix3::identity() * r;
    let Some(chol) = s.cholesky() else {
        return false;
    };
    let s_inv = chol.inverse();
    ws.col.copy_from(&p.fixed_columns::<3>(pos));
    ws.k.gemm(1.0, &ws.col, &s_inv, 0.0);
    ws.row.copy_from(&p.fixed_rows::<3>(pos));
    p.gemm(-1.0, &ws.k, &ws.row, 1.0);
    // col ← σ² K − A Hᵀ ; P ← P + col Kᵀ
    ws.col.copy_from(&p.fixed_columns::<3>(pos));
    ws.col.zip_apply(&ws.k, |c, k| *c = r * k - *c);
    ws.kt.tr_copy_from(&ws.k);
    p.gemm(1.0, &ws.col, &ws.kt, 1.0);
    symmetrize(p);
    true
}

/// `P ← (P + Pᵀ)/2` in place.
pub fn symmetrize(p: &mut DMatrix<f64>) {
    let n = p.nrows();
    for j in 0..n {
        for i in (j + 1)..n {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

/// Prior covariance `diag(σ₀²)` of the system's error model.
pub fn prior_covariance(system: &System) -> DMatrix<f64> {
    DMatrix::from_diagonal(&system.model.prior_sigma().map(|s| s * s))
}

/// Run the covariance filter of one calibration.
pub fn run_calibration(
    system: &System,
    profile: &mut dyn AttitudeProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    observer: &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError> {
    if profile.decides_in_parallel() {
        // On a pool thread (in place if the caller already is one).
        rayon::scope(|_| run_calibration_here(system, profile, config, p0, observer))
    } else {
        run_calibration_here(system, profile, config, p0, observer)
    }
}

fn run_calibration_here(
    system: &System,
    profile: &mut dyn AttitudeProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    observer: &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError> {
    let n = system.model.layout().dim();
    if p0.nrows() != n || p0.ncols() != n {
        return Err(FilterError::Config(format!(
            "prior covariance is {}×{}, the layout has {n} states",
            p0.nrows(),
            p0.ncols()
        )));
    }
    if !(config.step_s > 0.0 && config.duration_s > 0.0) {
        return Err(FilterError::Config(
            "duration and step must be positive".into(),
        ));
    }
    let ni = n - NAV_DIM;
    let mut ws = Workspace {
        step: NavTransition::identity(ni),
        interval: NavTransition::identity(ni),
        step_ws: StepWorkspace::new(ni),
        prop: PropagateWorkspace::new(ni),
        upd: UpdateWorkspace::new(n),
    };
    let fix_times = system.fixture.fix_times(config.duration_s);
    let events = profile.rate_breaks(config.duration_s);
    let grid = breakpoints(&fix_times, &events, config.duration_s);
    let sigma_m = system.fixture.fix_sigma_m();

    let mut p = p0.clone();
    let mut p_prior = p0.clone();
    let n_fix_total = grid.iter().filter(|g| g.1).count();
    let mut times_s = Vec::with_capacity(n_fix_total + 1);
    let mut sigma = Vec::with_capacity(n_fix_total + 1);
    times_s.push(0.0);
    sigma.push(p.diagonal().map(f64::sqrt));

    let first_fix = grid.iter().find(|g| g.1).map(|g| g.0);
    profile.decide(&DecisionContext {
        t_s: 0.0,
        next_t_s: first_fix,
        p: &p,
        system,
    });

    let mut t = 0.0;
    let mut n_steps = 0;
    let mut n_fixes = 0;
    let mut pending = false;
    for (gi, &(t_end, is_fix)) in grid.iter().enumerate() {
        let steps = steps_in_span(t_end - t, config.step_s);
        let h = (t_end - t) / steps as f64;
        for i in 0..steps {
            let tm = t + (i as f64 + 0.5) * h;
            let k = system.kinematics(profile, tm);
            system.step_transition(&k, h, &mut ws.step_ws, &mut ws.step);
            ws.interval.compose_after(&ws.step);
        }
        n_steps += steps;
        pending = true;
        t = t_end;
        if is_fix {
            observer.on_interval(t, &ws.interval);
            propagate_structured(&mut p, &ws.interval, &mut ws.prop);
            ws.interval.reset();
            pending = false;
            p_prior.copy_from(&p);
            if !update_position_fix(&mut p, sigma_m, &mut ws.upd) {
                return Err(FilterError::InnovationNotPositiveDefinite { t_s: t });
            }
            if !p.iter().all(|v| v.is_finite()) {
                return Err(FilterError::NonFinite { t_s: t });
            }
            n_fixes += 1;
            times_s.push(t);
            sigma.push(p.diagonal().map(f64::sqrt));
            observer.on_fix(t, &p_prior, &p);
            let next = grid[gi + 1..].iter().find(|g| g.1).map(|g| g.0);
            profile.decide(&DecisionContext {
                t_s: t,
                next_t_s: next,
                p: &p,
                system,
            });
        }
    }
    if pending {
        propagate_structured(&mut p, &ws.interval, &mut ws.prop);
    }
    Ok(CalibrationRecord {
        times_s,
        sigma,
        p_initial: p0,
        p_final: p,
        duration_s: config.duration_s,
        n_steps,
        n_fixes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_spd(n: usize, seed: u64) -> DMatrix<f64> {
        // A deterministic pseudo-random SPD matrix (LCG), scaled like a covariance.
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let a = DMatrix::from_fn(n, n, |_, _| next());
        &a * a.transpose() + DMatrix::identity(n, n) * 0.1
    }

    #[test]
    fn structured_propagation_equals_dense() {
        // 33 states (the thesis), 30 (platform frame = accelerometer triad) and two more
        // sizes, so that every remainder of the kernel's row blocks is exercised.
        for n in [30, 33, 34, 36, 37] {
            let ni = n - NAV_DIM;
            let p0 = random_spd(n, 7);
            let big = random_spd(n, 11);
            // A dense T, one whose attitude rows are zero outside columns 6..21 (as a real
            // interval's), and one whose attitude rows are zero.
            for att_cols in [0..n, 6..21, 0..0] {
                let mut tr = NavTransition::identity(ni);
                tr.phi_nav.copy_from(&big.rows(0, NAV_DIM));
                for c in (0..n).filter(|c| !att_cols.contains(c)) {
                    tr.phi_nav.view_mut((6, c), (3, 1)).fill(0.0);
                }
                tr.q_nn = random_spd(9, 3).fixed_view::<9, 9>(0, 0).into_owned();
                let dense = propagate_dense(&p0, &tr.dense_phi(), &tr.q_nn);
                let mut p = p0.clone();
                propagate_structured(&mut p, &tr, &mut PropagateWorkspace::new(ni));
                assert!(
                    (&p - &dense).norm() < 1e-12 * dense.norm(),
                    "n = {n}, attitude columns {att_cols:?}"
                );
                assert_eq!(p, p.transpose());
            }
        }
    }

    #[test]
    fn xval_joseph_update_equals_textbook_kalman_update() {
        let n = 33;
        let p0 = random_spd(n, 5);
        let sigma = 0.3;
        let mut h = DMatrix::zeros(3, n);
        h.view_mut((0, 0), (3, 3)).fill_with_identity();
        let r = DMatrix::identity(3, 3) * sigma * sigma;
        let s = &h * &p0 * h.transpose() + &r;
        let k = &p0 * h.transpose() * s.try_inverse().unwrap();
        let ikh = DMatrix::identity(n, n) - &k * &h;
        let joseph = &ikh * &p0 * ikh.transpose() + &k * &r * k.transpose();
        let mut p = p0.clone();
        assert!(update_position_fix(
            &mut p,
            sigma,
            &mut UpdateWorkspace::new(n)
        ));
        assert!((&p - &joseph).norm() < 1e-12 * joseph.norm());
        // ... and equals the information form (P⁻¹ + Hᵀ R⁻¹ H)⁻¹.
        let info = (p0.clone().try_inverse().unwrap() + h.transpose() * &h / (sigma * sigma))
            .try_inverse()
            .unwrap();
        assert!((&p - &info).norm() < 1e-9 * info.norm());
    }

    #[test]
    fn breakpoints_merge_fixes_and_events() {
        let g = breakpoints(&[0.4, 0.8, 1.2], &[0.8 + 1e-12, 1.0, 5.0], 1.1);
        assert_eq!(
            g,
            vec![(0.4, true), (0.8, true), (1.0, false), (1.1, false)]
        );
        assert_eq!(steps_in_span(0.4027, 0.01), 41);
        assert_eq!(steps_in_span(0.4, 0.01), 40);
    }
}
