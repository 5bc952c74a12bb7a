//! Propagation of the covariance over an interval (MODEL.md "Linearized error dynamics",
//! eq. 2.12): the structured product for `Φ = [[Φ_nn, Φ_ni], [0, I]]` in one pass over P, and
//! the dense reference.
//!
//! With the interval's navigation rows `T = [Φ_nn Φ_ni]` (composed step by step, see
//! [`NavTransition::compose_after`]): `W = P Tᵀ` (n × 9, `= (T P)ᵀ`), then `P_nn ← T W + Q`,
//! `P_in ← W[9.., :]` (`= (Φ_nn P_ni + Φ_ni P_ii)ᵀ`), `P_ni ← P_inᵀ`, `P_ii` unchanged. The
//! two products run on faer (`Par::Seq`) through views of the nalgebra storage; nothing
//! allocates.

use crate::model::dynamics::{Mat9, NavTransition};
use crate::model::state::{nav, NAV_DIM};
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::{DMatrix, Dyn, OMatrix, U9};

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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A pseudo-random SPD matrix (ChaCha), scaled like a covariance.
    pub(crate) fn random_spd(n: usize, seed: u64) -> DMatrix<f64> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
        let a = DMatrix::from_fn(n, n, |_, _| rng.gen_range(-0.5..0.5));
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
}
