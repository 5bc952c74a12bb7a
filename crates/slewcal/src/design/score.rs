//! The greedy scores of one decision (thesis eq. 5.9 and the exact drop of the mission index,
//! see [`super`]) from what every candidate shares ([`ScoreBasis`]) and a candidate's observed
//! rows of `Φ_ni` ([`ObsRows`]).

use super::basis::ObsRows;
use super::SlewCriterion;
use crate::model::dynamics::Mat9;
use crate::model::state::NAV_DIM;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// What the scores of one decision share: with `T_obs = [Φ_nn[obs] Φ_ni[obs]]`,
/// `H P⁻ λ = u + Φ_ni[obs] w` (`u = Φ_nn[obs] P_ni λ_i`, `w = P_ii λ_i`; Q λ = 0 since Q
/// lives on the navigation states) and `H P⁻ Hᵀ = A + B Φ_ni[obs]ᵀ + (B Φ_ni[obs]ᵀ)ᵀ +
/// Φ_ni[obs] P_ii Φ_ni[obs]ᵀ + Q_obs` (`A = Φ_nn[obs] P_nn Φ_nn[obs]ᵀ`, `B = Φ_nn[obs] P_ni`).
pub(super) struct ScoreBasis {
    pub(super) u: Vec<Vector3<f64>>,
    pub(super) w: Vec<DVector<f64>>,
    pub(super) a_plus_q_r: Matrix3<f64>,
    /// The rows of B, contiguous.
    pub(super) b_rows: [Vec<f64>; 3],
    pub(super) p_ii: DMatrix<f64>,
}

impl ScoreBasis {
    pub(super) fn new(
        p: &DMatrix<f64>,
        phi_nn: &Mat9,
        q_nn: &Mat9,
        lam_i: &[DVector<f64>],
        row: usize,
        sigma: f64,
    ) -> Self {
        let n = p.nrows();
        let ni = n - NAV_DIM;
        let f_obs = DMatrix::from_fn(3, NAV_DIM, |i, j| phi_nn[(row + i, j)]);
        let p_nn = p.view((0, 0), (NAV_DIM, NAV_DIM));
        let p_ni = p.view((0, NAV_DIM), (NAV_DIM, ni));
        let p_ii = p.view((NAV_DIM, NAV_DIM), (ni, ni)).into_owned();
        let b = &f_obs * p_ni;
        let a = &f_obs * p_nn * f_obs.transpose();
        let q_obs = q_nn.fixed_view::<3, 3>(row, row);
        let a_plus_q_r = Matrix3::from_fn(|i, j| a[(i, j)] + q_obs[(i, j)])
            + Matrix3::identity() * sigma * sigma;
        let u = lam_i
            .iter()
            .map(|l| {
                let v = &b * l;
                Vector3::new(v[0], v[1], v[2])
            })
            .collect();
        let w = lam_i.iter().map(|l| &p_ii * l).collect();
        Self {
            u,
            w,
            a_plus_q_r,
            b_rows: std::array::from_fn(|i| b.row(i).iter().copied().collect()),
            p_ii,
        }
    }

    /// The criterion for one candidate's `Φ_ni[obs]` (a few hundred multiply-adds).
    pub(super) fn score(&self, criterion: SlewCriterion, phi: &ObsRows) -> f64 {
        fn dot(a: &[f64], b: &[f64]) -> f64 {
            a.iter().zip(b).map(|(x, y)| x * y).sum()
        }
        let rows: [&[f64]; 3] = std::array::from_fn(|i| phi.row(i));
        let hp: Vec<Vector3<f64>> = self
            .u
            .iter()
            .zip(&self.w)
            .map(|(u, w)| {
                let w = w.as_slice();
                u + Vector3::new(dot(rows[0], w), dot(rows[1], w), dot(rows[2], w))
            })
            .collect();
        match criterion {
            SlewCriterion::Thesis => hp.iter().map(|v| v.norm_squared()).sum(),
            SlewCriterion::Exact => {
                let y = rows_times_symmetric(rows, self.p_ii.as_slice());
                let b_rows = &self.b_rows;
                let s = self.a_plus_q_r
                    + Matrix3::from_fn(|i, j| {
                        dot(&b_rows[i], rows[j]) + dot(&b_rows[j], rows[i]) + dot(&y[i], rows[j])
                    });
                let s_inv = s.try_inverse().unwrap_or_else(Matrix3::zeros);
                hp.iter().map(|v| v.dot(&(s_inv * v))).sum()
            }
        }
    }
}

crate::numerics::simd::avx2_dispatch! {
    /// `Y = R P` for the three rows `R` and a symmetric `P` (column-major, n × n): row i of Y
    /// is `Σ_d R[i, d] P[d, :]` (P's rows are its contiguous columns), as axpys; compiled for
    /// AVX2 where the CPU has it (no FMA: the same result either way).
    pub(super) fn rows_times_symmetric(rows: [&[f64]; 3], p: &[f64]) -> [Vec<f64>; 3]
        => rows_times_symmetric_body
}

#[inline(always)]
pub(super) fn rows_times_symmetric_body(rows: [&[f64]; 3], p: &[f64]) -> [Vec<f64>; 3] {
    // Plain loops (no closures), so that all of it is compiled with the caller's features.
    let n = rows[0].len();
    let mut y = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for (yi, r) in y.iter_mut().zip(rows) {
        for (col, &x) in p.chunks_exact(n).zip(r) {
            for (acc, pv) in yi.iter_mut().zip(col) {
                *acc += x * pv;
            }
        }
    }
    y
}
