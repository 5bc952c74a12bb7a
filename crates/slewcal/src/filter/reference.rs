//! The textbook Kalman filter of a calibration, written densely and plainly, as the reference
//! the structured run ([`super::run`]) is checked and benchmarked against: every step forms
//! the full n × n `F` (from [`System::f_nn`] and [`System::f_ni_into`], which `xval_jacobian`
//! checks against the nonlinear equations), `Φ = I + FΔ + (FΔ)²/2 + (FΔ)³/6` and
//! `P ← Φ P Φᵀ + Q Δ` with full matrices, and every measurement is the Joseph update
//! `P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ`, `K = P Hᵀ (H P Hᵀ + R)⁻¹`. Its grid is its own: the
//! multiples of the step, the scheduled measurements, the profile's breaks. It shares no
//! propagation or update code with [`super::run`]; it is many times slower.
//!
//! With `information = true` it also composes `Φ(t, 0)` and sums the information
//! `J = Σ_k Φ(t_k, 0)ᵀ Hᵀ R⁻¹ H Φ(t_k, 0)` of the measurements, so that without process noise
//! `P_N = Φ(t_N, 0) (P₀⁻¹ + J)⁻¹ Φ(t_N, 0)ᵀ` (the information form) can be compared too.

use super::{FilterConfig, FilterError, System};
use crate::maneuver::AttitudeProfile;
use crate::model::dynamics::Mat9xN;
use crate::model::state::{nav, NAV_DIM};
use nalgebra::DMatrix;

/// What the reference run leaves.
#[derive(Debug, Clone)]
pub struct ReferenceRun {
    /// The covariance at `duration_s`.
    pub p_final: DMatrix<f64>,
    /// Measurements applied.
    pub updates: usize,
    /// Steps taken.
    pub steps: usize,
    /// `Φ(duration_s, 0)` and `J`, when asked for.
    pub information: Option<(DMatrix<f64>, DMatrix<f64>)>,
}

/// Run the reference filter from `p0` (see the module doc).
pub fn dense_reference_run(
    system: &System,
    profile: &dyn AttitudeProfile,
    config: &FilterConfig,
    p0: DMatrix<f64>,
    information: bool,
) -> Result<ReferenceRun, FilterError> {
    let n = system.model.layout().dim();
    let schedule = system.fixture.schedule(config.duration_s);
    let measurements = system.fixture.measurements();
    // The grid: k·Δ, the measurement times and the profile's breaks, merged (times within
    // 1e-9 s of each other are one).
    let mut times: Vec<f64> = (0..)
        .map(|k| k as f64 * config.step_s)
        .take_while(|t| *t < config.duration_s)
        .chain(schedule.iter().map(|s| s.t_s))
        .chain(profile.rate_breaks(config.duration_s))
        .chain([config.duration_s])
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|b, a| (*b - *a).abs() <= 1e-9);
    let mut p = p0;
    let mut f = DMatrix::<f64>::zeros(n, n);
    let mut f_ni = Mat9xN::zeros(n - NAV_DIM);
    let mut phi_total = information.then(|| DMatrix::<f64>::identity(n, n));
    let mut info = information.then(|| DMatrix::<f64>::zeros(n, n));
    let qv = system.noise.vrw_m_s_sqrt_s.powi(2);
    let qa = system.noise.arw_rad_sqrt_s.powi(2);
    let mut next = 0;
    let mut updates = 0;
    let mut steps = 0;
    let apply = |p: &mut DMatrix<f64>,
                 info: &mut Option<DMatrix<f64>>,
                 phi_total: &Option<DMatrix<f64>>,
                 m: usize,
                 t: f64|
     -> Result<(), FilterError> {
        let meas = &measurements[m];
        let h = meas.observation().matrix(n);
        let r = meas.sigma().powi(2);
        let s = &h * &*p * h.transpose() + DMatrix::identity(h.nrows(), h.nrows()) * r;
        let s_inv = s
            .cholesky()
            .ok_or(FilterError::InnovationNotPositiveDefinite { t_s: t })?
            .inverse();
        let k = &*p * h.transpose() * s_inv;
        let i_kh = DMatrix::identity(n, n) - &k * &h;
        *p = &i_kh * &*p * i_kh.transpose() + &k * k.transpose() * r;
        if let (Some(j), Some(phi)) = (info.as_mut(), phi_total.as_ref()) {
            let hp = &h * phi;
            *j += hp.transpose() * hp / r;
        }
        Ok(())
    };
    for w in times.windows(2) {
        let (a, b) = (w[0], w[1]);
        while next < schedule.len() && schedule[next].t_s <= a + 1e-9 {
            apply(&mut p, &mut info, &phi_total, schedule[next].measurement, a)?;
            updates += 1;
            next += 1;
        }
        let dt = b - a;
        let k = system.kinematics(profile, 0.5 * (a + b));
        f.fill(0.0);
        f.view_mut((0, 0), (NAV_DIM, NAV_DIM))
            .copy_from(&system.f_nn(&k));
        system.f_ni_into(&k, &mut f_ni);
        f.view_mut((0, NAV_DIM), (NAV_DIM, n - NAV_DIM))
            .copy_from(&f_ni);
        let fd = &f * dt;
        let fd2 = &fd * &fd;
        let phi = DMatrix::identity(n, n) + &fd + &fd2 * 0.5 + &fd2 * &fd * (1.0 / 6.0);
        p = &phi * &p * phi.transpose();
        for i in nav::VELOCITY {
            p[(i, i)] += qv * dt;
        }
        for i in nav::ATTITUDE {
            p[(i, i)] += qa * dt;
        }
        if let Some(t) = phi_total.as_mut() {
            *t = &phi * &*t;
        }
        steps += 1;
        if !p.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite { t_s: b });
        }
    }
    let end = config.duration_s;
    while next < schedule.len() && schedule[next].t_s <= end + 1e-9 {
        apply(
            &mut p,
            &mut info,
            &phi_total,
            schedule[next].measurement,
            end,
        )?;
        updates += 1;
        next += 1;
    }
    Ok(ReferenceRun {
        p_final: p,
        updates,
        steps,
        information: phi_total.zip(info),
    })
}
