//! The measurement update in Joseph form (thesis eq. 2.8–2.10; MODEL.md "Centrifuge
//! fixture"): `S = H P⁻ Hᵀ + R`, `K = P⁻ Hᵀ S⁻¹`, `P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ`, for
//! any [`Measurement`] (`R = σ² I_m`), then symmetrized.
//!
//! A measurement of one navigation block (`H = [0 … I₃ … 0]`, rows r..r+3) takes the
//! structured path: `K = P⁻[:, r] S⁻¹`, `A = P⁻ − K P⁻[r, :]`, `P⁺ = A − (A Hᵀ) Kᵀ + σ² K Kᵀ`
//! (the Joseph form expanded: two rank-3 corrections, no allocation). A general H takes the
//! dense formula.
//!
//! The [`Update`] keeps what the estimator needs besides the new P: `S`, `K`, and `P⁻ Hᵀ` with
//! the factor of S, so that the correction `δ̂ = K z = P⁻ Hᵀ (S⁻¹ z)` and the NIS `zᵀ S⁻¹ z`
//! are formed from the innovation z.

use crate::filter::FilterError;
use crate::model::measurement::{Measurement, Observation};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Matrix3, OMatrix, Vector3, U3};

/// Scratch space for [`update`].
pub struct UpdateWorkspace {
    k: OMatrix<f64, Dyn, U3>,
    kt: OMatrix<f64, U3, Dyn>,
    row: OMatrix<f64, U3, Dyn>,
    col: OMatrix<f64, Dyn, U3>,
    /// `P⁻ Hᵀ` of the last block update.
    p_ht: OMatrix<f64, Dyn, U3>,
}

impl UpdateWorkspace {
    pub fn new(n: usize) -> Self {
        Self {
            k: OMatrix::<f64, Dyn, U3>::zeros(n),
            kt: OMatrix::<f64, U3, Dyn>::zeros(n),
            row: OMatrix::<f64, U3, Dyn>::zeros(n),
            col: OMatrix::<f64, Dyn, U3>::zeros(n),
            p_ht: OMatrix::<f64, Dyn, U3>::zeros(n),
        }
    }
}

/// What an update leaves besides `P⁺` (see the module doc).
pub enum Update<'w> {
    /// A navigation-block measurement.
    Block {
        s: Matrix3<f64>,
        chol: Cholesky<f64, U3>,
        p_ht: &'w OMatrix<f64, Dyn, U3>,
        k: &'w OMatrix<f64, Dyn, U3>,
    },
    /// A general H.
    Dense {
        s: DMatrix<f64>,
        chol: Cholesky<f64, Dyn>,
        p_ht: DMatrix<f64>,
        k: DMatrix<f64>,
    },
}

impl Update<'_> {
    /// `S = H P⁻ Hᵀ + R` (m × m).
    pub fn innovation_cov(&self) -> DMatrix<f64> {
        match self {
            Update::Block { s, .. } => DMatrix::from_column_slice(3, 3, s.as_slice()),
            Update::Dense { s, .. } => s.clone(),
        }
    }

    /// The gain `K = P⁻ Hᵀ S⁻¹` (n × m).
    pub fn gain(&self) -> DMatrix<f64> {
        match self {
            Update::Block { k, .. } => DMatrix::from_column_slice(k.nrows(), 3, k.as_slice()),
            Update::Dense { k, .. } => k.clone(),
        }
    }

    /// `S⁻¹ z`.
    fn s_inv(&self, z: &DVector<f64>) -> DVector<f64> {
        match self {
            Update::Block { chol, .. } => {
                let v = chol.solve(&Vector3::new(z[0], z[1], z[2]));
                DVector::from_column_slice(v.as_slice())
            }
            Update::Dense { chol, .. } => chol.solve(z),
        }
    }

    /// The normalized innovation squared `zᵀ S⁻¹ z` (χ²(m) for a consistent filter).
    pub fn nis(&self, z: &DVector<f64>) -> f64 {
        z.dot(&self.s_inv(z))
    }

    /// The state correction `δ̂ = K z = P⁻ Hᵀ (S⁻¹ z)` (n).
    pub fn correction(&self, z: &DVector<f64>) -> DVector<f64> {
        match self {
            Update::Block { chol, p_ht, .. } => {
                let v = chol.solve(&Vector3::new(z[0], z[1], z[2]));
                *p_ht * v
            }
            Update::Dense { p_ht, .. } => p_ht * self.s_inv(z),
        }
    }
}

/// Update `p` with `meas` at time `t_s` (for the error) in Joseph form; `p` is left
/// symmetric. An innovation covariance that is not positive definite, or a covariance that is
/// not finite afterwards, is an error.
pub fn update<'w>(
    p: &mut DMatrix<f64>,
    meas: &dyn Measurement,
    t_s: f64,
    ws: &'w mut UpdateWorkspace,
) -> Result<Update<'w>, FilterError> {
    update_considering(p, meas, t_s, ws, None)
}

/// [`update`] with the attitude error along the unit axis `consider` (E) a Schmidt consider
/// state: the gain's attitude rows are projected off it, `K_φ ← (I − a aᵀ) K_φ`, so the update
/// never corrects the attitude about that axis, and the Joseph form (valid for any gain) keeps
/// `P⁺` the covariance of that suboptimal update. The correction [`Update::correction`] is
/// the projected gain's.
pub fn update_considering<'w>(
    p: &mut DMatrix<f64>,
    meas: &dyn Measurement,
    t_s: f64,
    ws: &'w mut UpdateWorkspace,
    consider: Option<&Vector3<f64>>,
) -> Result<Update<'w>, FilterError> {
    use crate::model::state::nav::ATTITUDE_ROW;
    // Project the attitude rows of a gain-like matrix off the consider axis.
    macro_rules! project {
        ($m:expr) => {
            if let Some(a) = consider {
                let mut att = $m.fixed_rows_mut::<3>(ATTITUDE_ROW);
                for mut col in att.column_iter_mut() {
                    let v = Vector3::new(col[0], col[1], col[2]);
                    col -= a * a.dot(&v);
                }
            }
        };
    }
    let r = meas.sigma() * meas.sigma();
    let out = match meas.observation() {
        Observation::NavBlock { row } => {
            let s: Matrix3<f64> = p.fixed_view::<3, 3>(row, row) + Matrix3::identity() * r;
            let chol = s
                .cholesky()
                .ok_or(FilterError::InnovationNotPositiveDefinite { t_s })?;
            let s_inv = chol.inverse();
            ws.col.copy_from(&p.fixed_columns::<3>(row));
            ws.p_ht.copy_from(&ws.col);
            ws.k.gemm(1.0, &ws.col, &s_inv, 0.0);
            project!(ws.k);
            project!(ws.p_ht);
            ws.row.copy_from(&p.fixed_rows::<3>(row));
            p.gemm(-1.0, &ws.k, &ws.row, 1.0);
            // col ← σ² K − A Hᵀ ; P ← P + col Kᵀ
            ws.col.copy_from(&p.fixed_columns::<3>(row));
            ws.col.zip_apply(&ws.k, |c, k| *c = r * k - *c);
            ws.kt.tr_copy_from(&ws.k);
            p.gemm(1.0, &ws.col, &ws.kt, 1.0);
            symmetrize(p);
            Update::Block {
                s,
                chol,
                p_ht: &ws.p_ht,
                k: &ws.k,
            }
        }
        Observation::Dense(h) => {
            let n = p.nrows();
            let m = h.nrows();
            let p_ht = &*p * h.transpose();
            let s = &h * &p_ht + DMatrix::identity(m, m) * r;
            let chol = s
                .clone()
                .cholesky()
                .ok_or(FilterError::InnovationNotPositiveDefinite { t_s })?;
            let mut k = &p_ht * chol.inverse();
            let mut p_ht = p_ht;
            project!(k);
            project!(p_ht);
            let ikh = DMatrix::identity(n, n) - &k * &h;
            *p = &ikh * &*p * ikh.transpose() + &k * k.transpose() * r;
            symmetrize(p);
            Update::Dense { s, chol, p_ht, k }
        }
    };
    // A fold without early exit, so that the check vectorizes.
    if p.as_slice()
        .iter()
        .fold(false, |bad, v| bad | !v.is_finite())
    {
        return Err(FilterError::NonFinite { t_s });
    }
    Ok(out)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::propagate::tests::random_spd;
    use crate::model::measurement::{AttitudeFix, PositionFix, ZeroVelocity};

    /// A measurement with a general H (the dense path), σ = 0.3.
    #[derive(Debug)]
    struct General(DMatrix<f64>);
    impl Measurement for General {
        fn kind(&self) -> &'static str {
            "general"
        }
        fn unit(&self) -> &'static str {
            "m"
        }
        fn observation(&self) -> Observation {
            Observation::Dense(self.0.clone())
        }
        fn sigma(&self) -> f64 {
            0.3
        }
        fn residual(
            &self,
            _: &crate::model::kinematics::NavState,
            y: &DVector<f64>,
        ) -> DVector<f64> {
            y.clone()
        }
        fn ideal_value(&self, _: &crate::model::kinematics::NavState) -> DVector<f64> {
            DVector::zeros(self.0.nrows())
        }
    }

    /// The textbook Kalman update `(I − KH) P (I − KH)ᵀ + K R Kᵀ` with the dense H of the
    /// measurement, against which every path is checked.
    fn textbook(p0: &DMatrix<f64>, h: &DMatrix<f64>, sigma: f64) -> DMatrix<f64> {
        let n = p0.nrows();
        let r = DMatrix::identity(h.nrows(), h.nrows()) * sigma * sigma;
        let s = h * p0 * h.transpose() + &r;
        let k = p0 * h.transpose() * s.try_inverse().unwrap();
        let ikh = DMatrix::identity(n, n) - &k * h;
        &ikh * p0 * ikh.transpose() + &k * &r * k.transpose()
    }

    /// Every navigation block's structured update, and a general H, equal the textbook update
    /// and the information form `(P⁻¹ + Hᵀ R⁻¹ H)⁻¹`; the gain and the correction are K and Kz.
    #[test]
    fn xval_joseph_update_equals_textbook_kalman_update() {
        let n = 33;
        let p0 = random_spd(n, 5);
        let sigma = 0.3;
        let blocks: Vec<Box<dyn Measurement>> = vec![
            Box::new(PositionFix { sigma_m: sigma }),
            Box::new(ZeroVelocity { sigma_m_s: sigma }),
            Box::new(AttitudeFix { sigma_rad: sigma }),
        ];
        let general = General(random_spd(n, 9).rows(0, 2).into_owned());
        let mut all = blocks;
        all.push(Box::new(general));
        for m in &all {
            let h = m.observation().matrix(n);
            let want = textbook(&p0, &h, sigma);
            let mut p = p0.clone();
            let mut ws = UpdateWorkspace::new(n);
            let u = update(&mut p, m.as_ref(), 0.0, &mut ws).unwrap();
            let z = DVector::from_fn(h.nrows(), |i, _| 0.1 * (i as f64 + 1.0));
            let k_want = &p0 * h.transpose() * u.innovation_cov().try_inverse().unwrap();
            assert!(
                (u.gain() - &k_want).norm() < 1e-12 * k_want.norm(),
                "{}",
                m.kind()
            );
            assert!(
                (u.correction(&z) - &k_want * &z).norm() < 1e-12,
                "{}",
                m.kind()
            );
            let s = h.clone() * &p0 * h.transpose()
                + DMatrix::identity(h.nrows(), h.nrows()) * sigma * sigma;
            assert!((u.innovation_cov() - &s).norm() < 1e-12 * s.norm());
            let nis = z.dot(&(s.clone().try_inverse().unwrap() * &z));
            assert!((u.nis(&z) - nis).abs() < 1e-12 * nis);
            assert!((&p - &want).norm() < 1e-12 * want.norm(), "{}", m.kind());
            let info = (p0.clone().try_inverse().unwrap() + h.transpose() * &h / (sigma * sigma))
                .try_inverse()
                .unwrap();
            assert!((&p - &info).norm() < 1e-9 * info.norm(), "{}", m.kind());
            assert_eq!(p, p.transpose());
        }
    }

    #[test]
    fn a_singular_innovation_is_an_error_naming_the_time() {
        let mut p = DMatrix::zeros(12, 12);
        let mut ws = UpdateWorkspace::new(12);
        let e = update(&mut p, &PositionFix { sigma_m: 0.0 }, 2.5, &mut ws);
        assert!(matches!(
            e,
            Err(FilterError::InnovationNotPositiveDefinite { t_s }) if t_s == 2.5
        ));
    }

    /// The Schmidt update about a consider axis: for a ZUPT (the structured path) and a
    /// general H (the dense path), `P⁺` is the textbook Joseph form `(I − K'H) P (I − K'H)ᵀ +
    /// K' R K'ᵀ` of the projected gain `K'` (attitude rows `(I − a aᵀ) K`), the correction is
    /// `K' z` and has no attitude component along the axis, and the attitude variance along it
    /// is never reduced below what the unprojected update leaves.
    #[test]
    fn xval_schmidt_update_is_joseph_with_the_projected_gain() {
        use crate::model::state::nav::ATTITUDE_ROW;
        let n = 33;
        let p0 = random_spd(n, 7);
        let sigma = 0.3;
        let a = Vector3::new(0.3, -0.5, 0.8).normalize();
        let general = random_spd(n, 11).rows(0, 2).into_owned();
        let all: Vec<Box<dyn Measurement>> = vec![
            Box::new(ZeroVelocity { sigma_m_s: sigma }),
            Box::new(General(general)),
        ];
        for m in &all {
            let h = m.observation().matrix(n);
            let r = DMatrix::identity(h.nrows(), h.nrows()) * sigma * sigma;
            let s = &h * &p0 * h.transpose() + &r;
            let mut k = &p0 * h.transpose() * s.try_inverse().unwrap();
            for mut col in k.column_iter_mut() {
                let v = Vector3::new(
                    col[ATTITUDE_ROW],
                    col[ATTITUDE_ROW + 1],
                    col[ATTITUDE_ROW + 2],
                );
                let w = v - a * a.dot(&v);
                for i in 0..3 {
                    col[ATTITUDE_ROW + i] = w[i];
                }
            }
            let ikh = DMatrix::identity(n, n) - &k * &h;
            let want = &ikh * &p0 * ikh.transpose() + &k * &r * k.transpose();
            let mut p = p0.clone();
            let mut ws = UpdateWorkspace::new(n);
            let u = update_considering(&mut p, m.as_ref(), 0.0, &mut ws, Some(&a)).unwrap();
            let z = DVector::from_fn(h.nrows(), |i, _| 0.1 * (i as f64 + 1.0));
            let d = u.correction(&z);
            assert!((&d - &k * &z).norm() < 1e-12 * d.norm(), "{}", m.kind());
            let d_att = Vector3::new(d[ATTITUDE_ROW], d[ATTITUDE_ROW + 1], d[ATTITUDE_ROW + 2]);
            assert!(a.dot(&d_att).abs() < 1e-14, "{}", m.kind());
            assert!(
                (&p - &want).norm() < 1e-12 * want.norm(),
                "{}: {}",
                m.kind(),
                (&p - &want).norm()
            );
            let mut p_opt = p0.clone();
            update(&mut p_opt, m.as_ref(), 0.0, &mut UpdateWorkspace::new(n)).unwrap();
            let along = |p: &DMatrix<f64>| {
                let b = p.fixed_view::<3, 3>(ATTITUDE_ROW, ATTITUDE_ROW);
                a.dot(&(b * a))
            };
            assert!(along(&p) >= along(&p_opt) - 1e-15, "{}", m.kind());
        }
    }
}
