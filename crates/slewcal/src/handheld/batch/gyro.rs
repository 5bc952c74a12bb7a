//! The gyro stage of the batch fit (the module doc of [`super`]): the statics' means, their
//! levelling (no Euler angles), imu_tk's quaternion RK4 across each motion, the residuals and
//! their finite-difference Jacobians.

use super::{Data, HandheldCalibration, Site};
use crate::handheld::detect::Static;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{
    DMatrix, DVector, Dyn, Matrix3, Owned, Quaternion, Rotation3, UnitQuaternion, Vector3,
};

/// `C_bⁿ` of a body whose unit specific force is `v` (NED: f at rest points up, −D), with
/// heading parameter ψ: a levelled frame whose north is the body axis least aligned with `v`
/// projected on the horizontal, turned by ψ about down. (No Euler angles: a static with a body
/// axis vertical is no gimbal lock.) The axis `k` is the caller's, chosen once from the raw
/// readings, so that a change of the parameters never switches it.
pub(in crate::handheld) fn level(v: &Vector3<f64>, psi: f64, k: usize) -> Matrix3<f64> {
    let d_b = -v.normalize();
    let mut e = Vector3::zeros();
    e[k] = 1.0;
    let n_b = (e - d_b * d_b.dot(&e)).normalize();
    let e_b = d_b.cross(&n_b);
    let c_bn = Matrix3::from_rows(&[n_b.transpose(), e_b.transpose(), d_b.transpose()]);
    Rotation3::from_axis_angle(&Vector3::z_axis(), psi).into_inner() * c_bn
}

/// `c_pred` (a predicted `C_bⁿ`) levelled on the measured up direction `v`: turned in the body
/// by the smallest rotation that takes its down axis to `−v`, so that its heading is kept.
pub(in crate::handheld) fn relevel(c_pred: &Matrix3<f64>, v: &Vector3<f64>) -> Matrix3<f64> {
    let d_pred = c_pred.transpose() * Vector3::z();
    let d_b = -v.normalize();
    c_pred * rotation_between(&d_pred, &d_b).transpose()
}

/// The smallest rotation taking unit `a` to unit `b` (`atan2` of the cross and dot products,
/// which stays finite where the two are parallel to rounding; antiparallel: a half turn about
/// an axis normal to `a`).
pub(in crate::handheld) fn rotation_between(a: &Vector3<f64>, b: &Vector3<f64>) -> Matrix3<f64> {
    let c = a.cross(b);
    let (s, cos) = (c.norm(), a.dot(b));
    if s > 1e-15 {
        Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(c / s), s.atan2(cos)).into_inner()
    } else if cos > 0.0 {
        Matrix3::identity()
    } else {
        let t = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(a.cross(&t)),
            std::f64::consts::PI,
        )
        .into_inner()
    }
}

/// imu_tk's quaternion RK4 step (`quatIntegrationStepRK4`) of `q̇ = ½ q ⊗ (0, ω)` with the
/// rate linear from `w0` to `w1` over `dt`.
pub(in crate::handheld) fn rk4_step(
    q: &Quaternion<f64>,
    w0: &Vector3<f64>,
    w1: &Vector3<f64>,
    dt: f64,
) -> Quaternion<f64> {
    let d = |q: &Quaternion<f64>, w: &Vector3<f64>| q * Quaternion::from_imag(*w) * 0.5;
    let wm = (w0 + w1) * 0.5;
    let k1 = d(q, w0);
    let k2 = d(&(q + k1 * (0.5 * dt)), &wm);
    let k3 = d(&(q + k2 * (0.5 * dt)), &wm);
    let k4 = d(&(q + k3 * dt), w1);
    let r = q + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
    r / r.norm()
}

/// The statics with their raw mean readings, computed once: the calibrated mean specific force
/// of a static is `M_a (f̄ − b_a)` (the compensation is affine), so no parameter change needs
/// the samples again.
pub(in crate::handheld) struct StaticSet {
    pub(in crate::handheld) list: Vec<Static>,
    /// Mean raw specific force and gyro rate of each static, and its samples.
    f: Vec<Vector3<f64>>,
    w: Vec<Vector3<f64>>,
    n: Vec<f64>,
}

impl StaticSet {
    pub(in crate::handheld) fn new(data: &Data, statics: &[Static]) -> Self {
        let mean = |x: &[Vector3<f64>], s: &Static| {
            x[s.start_index..=s.end_index].iter().sum::<Vector3<f64>>() / s.samples() as f64
        };
        Self {
            list: statics.to_vec(),
            f: statics.iter().map(|s| mean(&data.f, s)).collect(),
            w: statics.iter().map(|s| mean(&data.w, s)).collect(),
            n: statics.iter().map(|s| s.samples() as f64).collect(),
        }
    }

    /// Each static's unit specific force through calibration `c` (its up direction).
    pub(in crate::handheld) fn up(&self, c: &HandheldCalibration) -> Vec<Vector3<f64>> {
        let m = c.m_a();
        self.f
            .iter()
            .map(|f| (m * (f - c.b_a)).normalize())
            .collect()
    }
}

/// The gyro residuals (module doc) for gyro parameters `q` (13) and accelerometer parameters
/// `p_a` (9); with `angles`, also the angle of each motion's direction residual.
pub(in crate::handheld) fn gyro_residuals(
    data: &Data,
    set: &StaticSet,
    site: &Site,
    p_a: &[f64],
    q: &[f64],
    mut angles: Option<&mut Vec<f64>>,
) -> DVector<f64> {
    let c = HandheldCalibration::from_params(p_a, q);
    let statics = &set.list;
    let up = set.up(&c);
    let m_g = c.m_g();
    let k_g = Matrix3::identity() + c.k_g;
    let n_s = statics.len();
    let mut out = DVector::zeros(3 * n_s + 3 * (n_s - 1));
    let sigma_w2 = data.sigma_w.norm_squared() / 3.0;
    let sigma_v = |i: usize| data.sigma_f / (site.gravity_m_s2 * set.n[i].sqrt());
    // The levelling's reference axis, from the first static's raw readings.
    let k_ref = set.f[0].iamin();
    let mut c_bn = level(&up[0], q[12], k_ref);
    for i in 0..n_s {
        // The static's mean rate against the Earth rate it reads.
        let predicted = k_g * (c_bn.transpose() * site.omega_ie_n) + c.b_g;
        let r = (set.w[i] - predicted).component_div(&data.sigma_w) * set.n[i].sqrt();
        out.fixed_rows_mut::<3>(3 * i).copy_from(&r);
        if i + 1 == n_s {
            break;
        }
        // The motion to the next static.
        let (a, b) = (statics[i].end_index, statics[i + 1].start_index);
        let mut dq = Quaternion::identity();
        let rate = |k: usize, c_now: &Matrix3<f64>| {
            m_g * (data.w[k] - c.b_g) - c_now.transpose() * site.omega_ie_n
        };
        for k in a..b {
            let c_now = c_bn
                * UnitQuaternion::new_unchecked(dq)
                    .to_rotation_matrix()
                    .into_inner();
            let dt = data.times_s[k + 1] - data.times_s[k];
            dq = rk4_step(&dq, &rate(k, &c_now), &rate(k + 1, &c_now), dt);
        }
        let delta = UnitQuaternion::new_unchecked(dq)
            .to_rotation_matrix()
            .into_inner();
        let v_hat = delta.transpose() * up[i];
        let n_motion = (b - a) as f64;
        let sigma =
            (sigma_v(i).powi(2) + sigma_v(i + 1).powi(2) + n_motion * data.dt.powi(2) * sigma_w2)
                .sqrt();
        let d = v_hat - up[i + 1];
        out.fixed_rows_mut::<3>(3 * n_s + 3 * i)
            .copy_from(&(d / sigma));
        if let Some(angles) = angles.as_deref_mut() {
            angles.push(v_hat.cross(&up[i + 1]).norm().atan2(v_hat.dot(&up[i + 1])));
        }
        c_bn = relevel(&(c_bn * delta), &up[i + 1]);
    }
    out
}

/// Central-difference steps of the gyro parameters: scale matrix, bias (rad/s), heading (rad).
pub(in crate::handheld) fn gyro_step(k: usize) -> f64 {
    match k {
        0..=8 => 1e-6,
        9..=11 => 1e-7,
        _ => 1e-5,
    }
}

/// The central-difference step of the accelerometer parameters (scale matrix; bias, m/s²).
pub(in crate::handheld) const ACCEL_STEP: f64 = 1e-6;

pub(in crate::handheld) struct GyroProblem<'a> {
    pub(in crate::handheld) data: &'a Data,
    pub(in crate::handheld) set: &'a StaticSet,
    pub(in crate::handheld) site: &'a Site,
    pub(in crate::handheld) p_a: &'a [f64],
    pub(in crate::handheld) q: DVector<f64>,
}

impl GyroProblem<'_> {
    fn residuals_at(&self, q: &[f64]) -> DVector<f64> {
        gyro_residuals(self.data, self.set, self.site, self.p_a, q, None)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for GyroProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.q.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.q.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.residuals_at(self.q.as_slice()))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let q0 = self.q.as_slice().to_vec();
        let columns: Vec<DVector<f64>> = (0..q0.len())
            .map(|k| {
                let h = gyro_step(k);
                let (mut qp, mut qm) = (q0.clone(), q0.clone());
                qp[k] += h;
                qm[k] -= h;
                (self.residuals_at(&qp) - self.residuals_at(&qm)) / (2.0 * h)
            })
            .collect();
        Some(DMatrix::from_columns(&columns))
    }
}

/// `∂r_g/∂p_a` by central differences.
pub(in crate::handheld) fn gyro_wrt_accel(
    data: &Data,
    set: &StaticSet,
    site: &Site,
    p_a: &[f64],
    q: &[f64],
) -> DMatrix<f64> {
    let columns: Vec<DVector<f64>> = (0..p_a.len())
        .map(|k| {
            let h = ACCEL_STEP;
            let (mut pp, mut pm) = (p_a.to_vec(), p_a.to_vec());
            pp[k] += h;
            pm[k] -= h;
            (gyro_residuals(data, set, site, &pp, q, None)
                - gyro_residuals(data, set, site, &pm, q, None))
                / (2.0 * h)
        })
        .collect();
    DMatrix::from_columns(&columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levelling_puts_the_specific_force_up_with_a_body_axis_vertical_too() {
        let down = Vector3::new(0.0, 0.0, -1.0);
        for v in [
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.6, 0.0, -0.8),
            Vector3::new(0.1, 0.7, 0.5).normalize(),
        ] {
            let c = level(&v, 0.3, v.iamin());
            assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-12);
            assert!((c.determinant() - 1.0).abs() < 1e-12);
            // f at rest in NED is (0, 0, −g): in the body, −C_bⁿᵀ e_D.
            assert!((c.transpose() * down - v).norm() < 1e-12, "{v}");
            // ψ turns it about down.
            let turned = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5).into_inner() * c;
            assert!((level(&v, 0.8, v.iamin()) - turned).norm() < 1e-12);
            // Relevelling a slightly tilted prediction puts v up and keeps the heading.
            let tilt = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.01).into_inner();
            let r = relevel(&(tilt * c), &v);
            assert!((r.transpose() * down - v).norm() < 1e-12);
            assert!((r - c).norm() < 1e-3, "{}", (r - c).norm());
        }
        // Parallel to rounding, and antiparallel.
        let a = Vector3::new(0.0, 0.6, 0.8);
        let b = (a + Vector3::new(1e-17, 0.0, 0.0)).normalize();
        assert!(rotation_between(&a, &b).iter().all(|x| x.is_finite()));
        assert!((rotation_between(&a, &-a) * a + a).norm() < 1e-12);
    }

    #[test]
    fn rk4_turns_a_constant_rate_by_its_angle() {
        let w = Vector3::new(0.3, -1.2, 2.0);
        let mut q = Quaternion::identity();
        for _ in 0..100 {
            q = rk4_step(&q, &w, &w, 0.01);
        }
        let exact = UnitQuaternion::from_scaled_axis(w * 1.0);
        assert!(UnitQuaternion::new_unchecked(q).angle_to(&exact) < 1e-9);
    }
}
