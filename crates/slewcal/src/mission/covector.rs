//! The miss covectors of a flight (thesis §2.4, eq. 2.22–2.31; MODEL.md "Mission and
//! covector").
//!
//! At impact, `u_UP` is the geodetic normal, `u_DR` the normalized horizontal part of the ECEF
//! impact velocity and `u_CR = u_UP × u_DR` ([`MissAxes`]). The fixed-time miss is
//! `u_kᵀ δx(t_f)` (eq. 2.22–2.23), so `λ_k(t_f) = [u_k; 0]` (eq. 2.28–2.29); the ground-impact
//! miss moves a position error along the velocity back to the surface,
//! `δx − v (u_UPᵀδx)/(u_UPᵀv)`, so its position covector is `u_k − u_UP (u_kᵀv)/(u_UPᵀv)`
//! ([`CovectorForm`]). Both are propagated backwards by `λ(t) = Φᵀ(t_f, t) λ(t_f)` (eq. 2.31)
//! with the error model of [`crate::model::dynamics`], written for the block structure
//! `Φ = [[Φ_nn, Φ_ni], [0, I]]` ([`propagate_covectors`]):
//!
//! * `λ_n(t) = Φ_nnᵀ(t_f, t) λ_n(t_f)`, i.e. `λ̇_n = −F_nnᵀ λ_n` integrated backwards by
//!   classical RK4 ([`crate::numerics::rk4_step`]) at a fixed step of at most
//!   [`CovectorConfig::step_s`] on each span between
//!   launch, burnout, impact and the platform profile's events (F_nn depends on the trajectory
//!   only, not on the attitude);
//! * `λ_i(t_0) = λ_i(t_f) + ∫ F_niᵀ(t) λ_n(t) dt`, by Gauss–Legendre quadrature
//!   ([`CovectorConfig::gauss_points`] points) on each step, `λ_n` between the RK4 nodes by
//!   cubic Hermite interpolation (λ̇_n is known at the nodes).
//!
//! The instrument part `λ_i(t_0)` is the sensitivity of each miss to each instrument error (m
//! per unit of the error); [`super::statistics`] turns it into misses. The platform follows a
//! [`MissionPlatform`]: stabilized, or the baseball stitch from the launch site's NED.

use super::flight::{hermite_basis, thrust_vector, Flight};
use super::MissionError;
use crate::maneuver::{AttitudeProfile, BaseballStitch, Stabilized};
use crate::model::earth::{ecef_to_geodetic, Earth, Geodetic};
use crate::model::instrument::{ErrorModel, Triad};
use crate::model::kinematics::Kinematics;
use crate::model::state::{nav, NAV_DIM};
use crate::numerics::{rk4_step, Rk4Stage};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

/// The impact frame and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissAxes {
    pub u_up: Vector3<f64>,
    pub u_dr: Vector3<f64>,
    pub u_cr: Vector3<f64>,
    pub v_impact_e: Vector3<f64>,
}

/// Which miss is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CovectorForm {
    /// Position error at the nominal impact time, projected (eq. 2.22–2.23).
    FixedTime,
    /// Position error carried along the velocity back to the ground.
    GroundImpact,
}

impl CovectorForm {
    pub fn as_str(self) -> &'static str {
        match self {
            CovectorForm::FixedTime => "fixed_time",
            CovectorForm::GroundImpact => "ground_impact",
        }
    }
}

impl MissAxes {
    /// Position covectors at t_f of the downrange and crossrange miss.
    pub fn position_covectors(&self, form: CovectorForm) -> [Vector3<f64>; 2] {
        let to_ground = |u: Vector3<f64>| match form {
            CovectorForm::FixedTime => u,
            CovectorForm::GroundImpact => {
                u - self.u_up * (u.dot(&self.v_impact_e) / self.u_up.dot(&self.v_impact_e))
            }
        };
        [to_ground(self.u_dr), to_ground(self.u_cr)]
    }
}

impl Flight {
    /// The impact frame: up (geodetic normal), downrange, crossrange.
    pub fn miss_axes(&self) -> MissAxes {
        let imp = self.impact();
        let g = ecef_to_geodetic(&imp.x_e);
        let u_up = -g.c_ned_to_ecef().column(2).into_owned();
        let horiz = imp.v_e - u_up * imp.v_e.dot(&u_up);
        let u_dr = horiz.normalize();
        MissAxes {
            u_up,
            u_dr,
            u_cr: u_up.cross(&u_dr),
            v_impact_e: imp.v_e,
        }
    }
}

/// How the platform moves during the flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum MissionPlatform {
    /// ω = 0: axes fixed in I (the launch site's NED at launch).
    Stabilized,
    /// The baseball stitch at this rate, starting from the launch site's NED.
    Slewing { rate_rad_s: f64 },
}

impl MissionPlatform {
    /// The flight's attitude profile, in the mission's launch-inertial frame I (E at launch,
    /// not the calibration fixture's I): the platform starts aligned with the launch site's NED.
    pub fn profile(&self, launch: &Geodetic) -> Box<dyn AttitudeProfile> {
        let c_launch_ned_to_i = launch.c_ned_to_ecef();
        match *self {
            MissionPlatform::Stabilized => Box::new(Stabilized {
                c_p_to_i: c_launch_ned_to_i,
            }),
            MissionPlatform::Slewing { rate_rad_s } => Box::new(BaseballStitch {
                c0_p_to_i: c_launch_ned_to_i,
                rate_rad_s,
            }),
        }
    }
}

/// Settings of the covector sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CovectorConfig {
    /// Longest RK4 step of the backward `λ_n` sweep (each span between events is cut into
    /// equal steps), and the quadrature interval (s).
    pub step_s: f64,
    /// Gauss–Legendre points per step for `∫ F_niᵀ λ_n dt`, 1 …
    /// [`crate::numerics::MAX_GAUSS_POINTS`] ([`propagate_covectors`] refuses others).
    pub gauss_points: usize,
}

impl Default for CovectorConfig {
    fn default() -> Self {
        Self {
            step_s: 0.3,
            gauss_points: 3,
        }
    }
}

type Vector9 = nalgebra::SVector<f64, NAV_DIM>;

/// The blocks of `F_nn` that its transpose needs: `G − [Ω×]²` (symmetric), Ω and f^E.
struct AdjointBlocks {
    g_minus_w2: nalgebra::Matrix3<f64>,
    omega: Vector3<f64>,
    f_e: Vector3<f64>,
}

impl AdjointBlocks {
    fn new(earth: &Earth, x_e: &Vector3<f64>, f_e: &Vector3<f64>) -> Self {
        let w = crate::model::notation::skew(&earth.omega_ie_e());
        Self {
            g_minus_w2: earth.gravity_gradient_e(x_e) - w * w,
            omega: earth.omega_ie_e(),
            f_e: *f_e,
        }
    }

    /// `F_nnᵀ λ` from the blocks of [`f_nn`]: with `W = [Ω×]` (Wᵀ = −W, [f×]ᵀ = −[f×]),
    /// `(Fᵀλ)_x = (G − W²) λ_v`, `(Fᵀλ)_v = λ_x + 2 Ω×λ_v`, `(Fᵀλ)_φ = −f×λ_v + Ω×λ_φ`.
    #[inline]
    fn f_nn_transpose_times(&self, l: &Vector9) -> Vector9 {
        let lx = l.fixed_rows::<3>(nav::POSITION_ROW);
        let lv: Vector3<f64> = l.fixed_rows::<3>(nav::VELOCITY_ROW).into_owned();
        let lp: Vector3<f64> = l.fixed_rows::<3>(nav::ATTITUDE_ROW).into_owned();
        let mut out = Vector9::zeros();
        out.fixed_rows_mut::<3>(nav::POSITION_ROW)
            .copy_from(&(self.g_minus_w2 * lv));
        out.fixed_rows_mut::<3>(nav::VELOCITY_ROW)
            .copy_from(&(lx + 2.0 * self.omega.cross(&lv)));
        out.fixed_rows_mut::<3>(nav::ATTITUDE_ROW)
            .copy_from(&(self.omega.cross(&lp) - self.f_e.cross(&lv)));
        out
    }
}

/// `out[:, c] += w · F_niᵀ λ_n[c]` at `k` for every covector c: `S_jᵀ (Cᵀ λ_v)` for
/// accelerometer terms, `−S_jᵀ (Cᵀ λ_φ)` for gyro terms (the transpose of `F_ni`).
fn add_instrument_rate(
    model: &ErrorModel,
    k: &Kinematics,
    lam: &[Vector9],
    w: f64,
    out: &mut DMatrix<f64>,
) {
    let ct = k.c_p_to_e.transpose();
    let mut mu_v = [Vector3::zeros(); SWEEP_COLUMNS];
    let mut mu_phi = [Vector3::zeros(); SWEEP_COLUMNS];
    for (c, l) in lam.iter().enumerate() {
        mu_v[c] = ct * l.fixed_rows::<3>(nav::VELOCITY_ROW) * w;
        mu_phi[c] = -(ct * l.fixed_rows::<3>(nav::ATTITUDE_ROW)) * w;
    }
    for t in model.terms() {
        let mu = match t.term.triad() {
            Triad::Accel => &mu_v,
            Triad::Gyro => &mu_phi,
        };
        for (c, m) in mu.iter().enumerate().take(lam.len()) {
            if t.term.dim() == 3 {
                let mut acc = Vector3::zeros();
                t.term.add_transpose_product(m, &k.input, &mut acc);
                let mut dst = out.fixed_view_mut::<3, 1>(t.range.start, c);
                dst += acc;
            } else {
                let mut column = out.column_mut(c);
                let dst = &mut column.as_mut_slice()[t.range.clone()];
                t.term.add_transpose_product_into(m, &k.input, dst);
            }
        }
    }
}

/// Covectors swept together (the width of [`add_instrument_rate`]'s stack buffers); more are
/// swept in batches of this many.
const SWEEP_COLUMNS: usize = 8;

/// Propagate covectors given at t_f (full state vectors, one per column) back to launch:
/// returns `λ(t_0) = Φᵀ(t_f, t_0) λ(t_f)` column by column. An error when
/// `config.gauss_points` is outside 1 … [`crate::numerics::MAX_GAUSS_POINTS`].
pub fn propagate_covectors(
    model: &ErrorModel,
    flight: &Flight,
    profile: &dyn AttitudeProfile,
    lambda_tf: &DMatrix<f64>,
    config: &CovectorConfig,
) -> Result<DMatrix<f64>, MissionError> {
    let max = crate::numerics::MAX_GAUSS_POINTS;
    if !(1..=max).contains(&config.gauss_points) {
        return Err(MissionError::CovectorGaussPoints {
            points: config.gauss_points,
            max,
        });
    }
    if lambda_tf.ncols() <= SWEEP_COLUMNS {
        return Ok(sweep(model, flight, profile, lambda_tf, config));
    }
    let mut out = lambda_tf.clone();
    for start in (0..lambda_tf.ncols()).step_by(SWEEP_COLUMNS) {
        let n = SWEEP_COLUMNS.min(lambda_tf.ncols() - start);
        let batch = lambda_tf.columns(start, n).into_owned();
        out.columns_mut(start, n)
            .copy_from(&sweep(model, flight, profile, &batch, config));
    }
    Ok(out)
}

/// [`propagate_covectors`] for at most [`SWEEP_COLUMNS`] columns and a valid rule.
fn sweep(
    model: &ErrorModel,
    flight: &Flight,
    profile: &dyn AttitudeProfile,
    lambda_tf: &DMatrix<f64>,
    config: &CovectorConfig,
) -> DMatrix<f64> {
    let earth = &flight.earth;
    let t_f = flight.flight_time_s();
    let mut ends: Vec<f64> = vec![0.0, flight.burnout().t_s, t_f];
    ends.extend(profile.events(t_f));
    ends.sort_by(f64::total_cmp);
    ends.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let gl = crate::numerics::gauss_legendre_unit(config.gauss_points);

    let mut lam: Vec<Vector9> = (0..lambda_tf.ncols())
        .map(|c| lambda_tf.fixed_view::<NAV_DIM, 1>(0, c).into_owned())
        .collect();
    let mut out = lambda_tf.clone();
    // In reversed time s = t_b − t the adjoint is dλ/ds = F_nnᵀ λ, by blocks.
    let rate = |f: &AdjointBlocks, l: &Vector9| f.f_nn_transpose_times(l);
    let f_at = |t: f64| {
        let (x, v, thrust) = flight.interpolate(t);
        AdjointBlocks::new(earth, &x, &thrust_vector(thrust, &v))
    };
    let mut la = lam.clone();
    let mut da = lam.clone();
    let mut db = lam.clone();
    let mut lt = lam.clone();
    for seg in ends.windows(2).rev() {
        let (t0, t1) = (seg[0], seg[1]);
        let steps = crate::numerics::steps_in_span(t1 - t0, config.step_s);
        let h = (t1 - t0) / steps as f64;
        // Evaluate a segment's ends from inside it (the thrust switches off at burnout).
        let eps = 1e-9 * h;
        let mut f_b = f_at(t1 - eps);
        for i in (0..steps).rev() {
            let ta = t0 + i as f64 * h;
            let f_m = f_at(ta + 0.5 * h);
            let f_a = f_at(ta + eps);
            for c in 0..lam.len() {
                let lb = lam[c];
                let mut k1 = lb;
                la[c] = rk4_step(&lb, h, |stage, l| {
                    let k = match stage {
                        Rk4Stage::Start => rate(&f_b, l),
                        Rk4Stage::FirstMid | Rk4Stage::SecondMid => rate(&f_m, l),
                        Rk4Stage::End => rate(&f_a, l),
                    };
                    if stage == Rk4Stage::Start {
                        k1 = k;
                    }
                    k
                });
                // Time derivatives λ̇ = −dλ/ds at both ends, for the Hermite interpolant.
                db[c] = -k1;
                da[c] = -rate(&f_a, &la[c]);
            }
            // ∫ F_niᵀ λ_n over [ta, ta + h].
            for &(s, w) in &gl {
                let (h00, h10, h01, h11) = hermite_basis(s);
                for c in 0..lam.len() {
                    lt[c] = la[c] * h00 + da[c] * (h10 * h) + lam[c] * h01 + db[c] * (h11 * h);
                }
                let k = flight.kinematics(profile, ta + s * h);
                add_instrument_rate(model, &k, &lt, w * h, &mut out);
            }
            lam.copy_from_slice(&la);
            f_b = f_a;
        }
    }
    for (c, l) in lam.iter().enumerate() {
        out.fixed_view_mut::<NAV_DIM, 1>(0, c).copy_from(l);
    }
    out
}

/// The downrange and crossrange covectors of one form, at t_0 and t_f.
#[derive(Debug, Clone, PartialEq)]
pub struct MissCovectors {
    pub form: CovectorForm,
    /// `λ_DR(t_0)`, `λ_CR(t_0)` (full state vectors).
    pub downrange_t0: DVector<f64>,
    pub crossrange_t0: DVector<f64>,
    pub downrange_tf: DVector<f64>,
    pub crossrange_tf: DVector<f64>,
}

/// Covectors of every requested form for a flight and platform.
pub fn miss_covectors(
    model: &ErrorModel,
    flight: &Flight,
    platform: &MissionPlatform,
    forms: &[CovectorForm],
    config: &CovectorConfig,
) -> Result<Vec<MissCovectors>, MissionError> {
    let n = model.layout().dim();
    let axes = flight.miss_axes();
    let mut lam_tf = DMatrix::zeros(n, 2 * forms.len());
    for (j, form) in forms.iter().enumerate() {
        let [dr, cr] = axes.position_covectors(*form);
        lam_tf.fixed_view_mut::<3, 1>(0, 2 * j).copy_from(&dr);
        lam_tf.fixed_view_mut::<3, 1>(0, 2 * j + 1).copy_from(&cr);
    }
    let profile = platform.profile(&flight.spec.launch);
    let lam_t0 = propagate_covectors(model, flight, profile.as_ref(), &lam_tf, config)?;
    Ok(forms
        .iter()
        .enumerate()
        .map(|(j, form)| MissCovectors {
            form: *form,
            downrange_t0: lam_t0.column(2 * j).into_owned(),
            crossrange_t0: lam_t0.column(2 * j + 1).into_owned(),
            downrange_tf: lam_tf.column(2 * j).into_owned(),
            crossrange_tf: lam_tf.column(2 * j + 1).into_owned(),
        })
        .collect())
}

/// A mission's flight and covectors.
#[derive(Debug, Clone)]
pub struct MissionRun {
    pub name: String,
    pub platform: MissionPlatform,
    /// One per covector form of the scenario, in its order.
    pub covectors: Vec<MissCovectors>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::f_nn;

    /// The block formula of the adjoint equals the transpose of the full F_nn.
    #[test]
    fn adjoint_blocks_equal_the_transpose_of_f_nn() {
        let earth = Earth::default();
        let x = Geodetic::from_degrees(40.0, -60.0, 120_000.0).to_ecef();
        let f = Vector3::new(30.0, -50.0, 12.0);
        let l = Vector9::from_fn(|i, _| (i as f64 * 0.7).sin() + 0.1 * i as f64);
        let want = f_nn(&earth, &x, &f).tr_mul(&l);
        let got = AdjointBlocks::new(&earth, &x, &f).f_nn_transpose_times(&l);
        assert!(
            (want - got).norm() <= 1e-14 * want.norm(),
            "{want} vs {got}"
        );
    }
}
