//! The Earth's gravitation and its gradient `G = ∂g/∂x` (MODEL.md "Gravity" and "Linearized
//! error dynamics"): the thesis's point mass and the WGS-84 normal field, chosen by the
//! scenario key `earth.gravity` ([`GravityModel`]).
//!
//! Both are the attraction alone, in ECEF (m/s² at an ECEF position in m). The centrifugal part
//! of gravity, `−Ω×(Ω×x)`, is the navigation equation's ([`super::earth::Earth`]).
//!
//! * `point_mass` (the thesis): `g = −μ x/|x|³`, `G = −(μ/|x|³)(I − 3 u uᵀ)`, `u = x/|x|`.
//! * `normal`: the gradient of the potential of the WGS-84 normal ellipsoid,
//!   `W = μ/r [1 − Σ Jₙ (a/r)ⁿ Pₙ(z/r)]`, n = 2, 4, …, 12. J₂ is WGS-84's (NIMA TR8350.2,
//!   1.08262982131e-3); the higher ones follow from it in closed form (Heiskanen & Moritz 1967,
//!   eq. 2-92): `J₂ₖ = (−1)^(k+1) 3e²ᵏ/((2k+1)(2k+3)) (1 − k + 5k J₂/e²)`, which gives TR8350.2's
//!   J₄ = −2.37091222e-6, J₆ = 6.08347e-9 and J₈ = −1.427e-11. The series converges outside the
//!   sphere through the foci (radius 521 km), so everywhere a fixture or a mission reaches;
//!   cut after J₁₂, its error is below 1e-15 relative at the surface. With the centrifugal term
//!   it reproduces Somigliana's normal gravity on the ellipsoid to ~1e-11 (the `xval_` tests
//!   below check it against the closed form).
//!
//! The normal field with its gradient is remembered for the last point asked on each thread
//! (a fixture's reference position is the same at every step of a covariance run); the memo
//! returns the bits it stored.
//!
//! With `W(r, s)`, `s = z/r`, `e = x/r`, `m = ∇s = (k − s e)/r` (k the polar axis):
//! `g = W_r e + W_s m` and
//! `G = W_rr e eᵀ + W_rs (e mᵀ + m eᵀ) + W_ss m mᵀ + W_r (I − e eᵀ)/r
//!      − W_s [(e mᵀ + m eᵀ)/r + s (I − e eᵀ)/r²]`.

use nalgebra::{Matrix3, Vector3};

/// WGS-84 second-degree zonal coefficient J₂ of the normal field (NIMA TR8350.2).
pub const WGS84_J2: f64 = 1.082_629_821_31e-3;

/// The even zonal degrees the normal field sums (J₂ … J₁₂).
const DEGREES: usize = 12;

/// Which gravitation the Earth has (scenario key `earth.gravity`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum GravityModel {
    /// The WGS-84 normal gravity field (zonal series to J₁₂): what a record of the real Earth
    /// agrees with.
    #[default]
    Normal,
    /// The thesis's point mass `−μ x/|x|³`: at 34° N its gravity is 114 ppm below normal
    /// gravity and its plumb line 5.2′ off the ellipsoid normal.
    PointMass,
}

impl GravityModel {
    /// Its name in the scenario file.
    pub fn name(&self) -> &'static str {
        match self {
            GravityModel::Normal => "normal",
            GravityModel::PointMass => "point_mass",
        }
    }

    /// The potential W at `x_e` (m²/s², positive: `μ/r` for the point mass), whose gradient is
    /// the gravitation.
    pub fn potential_m2_s2(&self, mu_m3_s2: f64, x_e: &Vector3<f64>) -> f64 {
        match self {
            GravityModel::PointMass => mu_m3_s2 / x_e.norm(),
            GravityModel::Normal => NormalField::new(mu_m3_s2).potential(x_e),
        }
    }

    /// The gravitation at `x_e` (m/s²), for an Earth of gravitational parameter `mu_m3_s2`.
    pub fn gravitation_e(&self, mu_m3_s2: f64, x_e: &Vector3<f64>) -> Vector3<f64> {
        match self {
            GravityModel::PointMass => {
                let r = x_e.norm();
                -mu_m3_s2 / (r * r * r) * x_e
            }
            GravityModel::Normal => NormalField::new(mu_m3_s2).at(x_e, false).0,
        }
    }

    /// The gravitation and its gradient `G = ∂g/∂x` (1/s²) at `x_e`.
    pub fn gravitation_and_gradient_e(
        &self,
        mu_m3_s2: f64,
        x_e: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        match self {
            GravityModel::PointMass => {
                let r = x_e.norm();
                let u = x_e / r;
                let k = mu_m3_s2 / (r * r * r);
                (
                    -k * x_e,
                    -k * (Matrix3::identity() - 3.0 * u * u.transpose()),
                )
            }
            GravityModel::Normal => normal_with_gradient_memo(mu_m3_s2, x_e),
        }
    }
}

/// The normal field and its gradient at `x_e`, remembered for the last point asked on this
/// thread: a fixture's reference position is the same at every step of a covariance run, so
/// the series is summed once (the memo returns the bits it stored, so results are unchanged).
fn normal_with_gradient_memo(mu_m3_s2: f64, x_e: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    type Memo = Option<(f64, Vector3<f64>, Vector3<f64>, Matrix3<f64>)>;
    thread_local! {
        static LAST: std::cell::Cell<Memo> = const { std::cell::Cell::new(None) };
    }
    LAST.with(|last| match last.get() {
        Some((mu, x, g, gradient)) if mu == mu_m3_s2 && x == *x_e => (g, gradient),
        _ => {
            let (g, gradient) = NormalField::new(mu_m3_s2).at(x_e, true);
            last.set(Some((mu_m3_s2, *x_e, g, gradient)));
            (g, gradient)
        }
    })
}

/// The WGS-84 normal field's zonal coefficients `A₀ = μ`, `Aₙ = −μ Jₙ aⁿ` (odd ones zero).
struct NormalField {
    a: [f64; DEGREES + 1],
}

/// The even zonal coefficients J₂, J₄, … of the WGS-84 normal ellipsoid (module doc).
pub fn wgs84_normal_zonal(k: usize) -> f64 {
    let e2 = super::earth::wgs84_e2();
    if k == 1 {
        return WGS84_J2;
    }
    let kf = k as f64;
    let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
    sign * 3.0 * e2.powi(k as i32) / ((2.0 * kf + 1.0) * (2.0 * kf + 3.0))
        * (1.0 - kf + 5.0 * kf * WGS84_J2 / e2)
}

/// `Jₙ aⁿ` of the normal field's zonal degrees (odd ones zero), computed once.
fn zonal_scaled() -> &'static [f64; DEGREES + 1] {
    static Z: std::sync::OnceLock<[f64; DEGREES + 1]> = std::sync::OnceLock::new();
    Z.get_or_init(|| {
        let mut z = [0.0; DEGREES + 1];
        let r_ref = super::earth::WGS84_A_M;
        for k in 1..=DEGREES / 2 {
            z[2 * k] = wgs84_normal_zonal(k) * r_ref.powi(2 * k as i32);
        }
        z
    })
}

impl NormalField {
    fn new(mu_m3_s2: f64) -> Self {
        let z = zonal_scaled();
        let mut a = [0.0; DEGREES + 1];
        a[0] = mu_m3_s2;
        for n in (2..=DEGREES).step_by(2) {
            a[n] = -mu_m3_s2 * z[n];
        }
        Self { a }
    }

    /// `W(x) = Σ Aₙ r^−(n+1) Pₙ(z/r)`.
    fn potential(&self, x: &Vector3<f64>) -> f64 {
        let r = x.norm();
        let s = x.z / r;
        let (mut p_prev, mut p) = (1.0, s);
        let mut w = self.a[0] / r;
        for n in 1..DEGREES {
            let nf = n as f64;
            let next = ((2.0 * nf + 1.0) * s * p - nf * p_prev) / (nf + 1.0);
            (p_prev, p) = (p, next);
            if (n + 1) % 2 == 0 {
                w += self.a[n + 1] * r.powi(-(n as i32 + 2)) * p;
            }
        }
        w
    }

    /// The gravitation at `x`, and (if `gradient`) its gradient (else zero).
    fn at(&self, x: &Vector3<f64>, gradient: bool) -> (Vector3<f64>, Matrix3<f64>) {
        let r = x.norm();
        let e = x / r;
        let s = e.z;
        // Legendre polynomials and their first two derivatives at s, by recursion.
        let mut p = [0.0; DEGREES + 1];
        let mut dp = [0.0; DEGREES + 1];
        let mut ddp = [0.0; DEGREES + 1];
        p[0] = 1.0;
        p[1] = s;
        dp[1] = 1.0;
        for n in 1..DEGREES {
            let nf = n as f64;
            p[n + 1] = ((2.0 * nf + 1.0) * s * p[n] - nf * p[n - 1]) / (nf + 1.0);
            dp[n + 1] = dp[n - 1] + (2.0 * nf + 1.0) * p[n];
            ddp[n + 1] = ddp[n - 1] + (2.0 * nf + 1.0) * dp[n];
        }
        // W and its partial derivatives in r and s, summed from the highest degree down.
        let (mut w_r, mut w_s, mut w_rr, mut w_rs, mut w_ss) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let inv_r = 1.0 / r;
        let inv_r2 = inv_r * inv_r;
        // r^−(n+1) for the even n, from the top degree down.
        let mut inv_r_pow = [0.0; DEGREES / 2 + 1];
        inv_r_pow[0] = inv_r;
        for k in 1..inv_r_pow.len() {
            inv_r_pow[k] = inv_r_pow[k - 1] * inv_r2;
        }
        for n in (0..DEGREES / 2 + 1).rev().map(|k| 2 * k) {
            let nf = n as f64;
            // Aₙ r^−(n+1)
            let c = self.a[n] * inv_r_pow[n / 2];
            w_r -= (nf + 1.0) * c * inv_r * p[n];
            w_s += c * dp[n];
            if gradient {
                w_rr += (nf + 1.0) * (nf + 2.0) * c * inv_r * inv_r * p[n];
                w_rs -= (nf + 1.0) * c * inv_r * dp[n];
                w_ss += c * ddp[n];
            }
        }
        let m = (Vector3::z() - s * e) * inv_r;
        let g = w_r * e + w_s * m;
        if !gradient {
            return (g, Matrix3::zeros());
        }
        let eet = e * e.transpose();
        let sym = e * m.transpose() + m * e.transpose();
        let proj = Matrix3::identity() - eet;
        let big_g = w_rr * eet + w_rs * sym + w_ss * m * m.transpose() + w_r * inv_r * proj
            - w_s * (sym * inv_r + s * inv_r * inv_r * proj);
        (g, big_g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::earth::{Geodetic, MU_M3_S2, OMEGA_E_RAD_S};

    /// Somigliana's closed form of normal gravity on the ellipsoid, with WGS-84's published
    /// constants (NIMA TR8350.2 Table 3.4 and eq. 4-1), written out here: nothing of the
    /// zonal series is shared.
    fn somigliana(latitude_rad: f64) -> f64 {
        let gamma_e = 9.780_325_335_9;
        let k = 0.001_931_852_652_41;
        let e2 = 6.694_379_990_14e-3;
        let s2 = latitude_rad.sin().powi(2);
        gamma_e * (1.0 + k * s2) / (1.0 - e2 * s2).sqrt()
    }

    /// Normal gravity (gravitation plus the centrifugal term) at `x_e`.
    fn gravity_e(x_e: &Vector3<f64>) -> Vector3<f64> {
        let w = Vector3::new(0.0, 0.0, OMEGA_E_RAD_S);
        GravityModel::Normal.gravitation_e(MU_M3_S2, x_e) - w.cross(&w.cross(x_e))
    }

    #[test]
    fn xval_zonal_coefficients_match_tr8350() {
        // NIMA TR8350.2 Table 3.4 (the derived even zonals of the normal field).
        let published = [(2, -2.370_912_22e-6), (3, 6.083_47e-9), (4, -1.427e-11)];
        for (k, j) in published {
            let got = wgs84_normal_zonal(k);
            assert!(
                ((got - j) / j).abs() < 1e-3,
                "J{}: {got:e}, published {j:e}",
                2 * k
            );
        }
    }

    #[test]
    fn xval_normal_gravity_matches_somigliana_on_the_ellipsoid() {
        for lat in (0..=90).step_by(15) {
            let site = Geodetic::from_degrees(lat as f64, 37.0, 0.0);
            let x = site.to_ecef();
            let g = gravity_e(&x);
            let want = somigliana(site.latitude_rad);
            let rel = (g.norm() - want).abs() / want;
            assert!(rel < 1e-7, "{lat}°: {} vs {want} ({rel:e})", g.norm());
            // Along the ellipsoid normal (u_D), within 0.1″.
            let down = site.c_ned_to_ecef().column(2).into_owned();
            let tilt = g.normalize().cross(&down).norm();
            assert!(
                tilt < 0.1 / 206_264.806,
                "{lat}°: {:.3}″ off the normal",
                tilt * 206_264.806
            );
        }
    }

    /// The closed-form free-air series of normal gravity above the ellipsoid (NIMA TR8350.2
    /// eq. 4-3): γ_h = γ [1 − 2/a (1 + f + m − 2f sin²φ) h + 3h²/a²], m = ω²a²b/GM.
    #[test]
    fn xval_normal_gravity_matches_the_free_air_series_aloft() {
        let (a, f) = (6_378_137.0, 1.0 / 298.257_223_563);
        let b = a * (1.0 - f);
        let m = OMEGA_E_RAD_S * OMEGA_E_RAD_S * a * a * b / MU_M3_S2;
        for lat in [0.0, 34.0, 42.36, 60.0, 90.0] {
            for h in [1_000.0, 10_000.0, 30_000.0] {
                let site = Geodetic::from_degrees(lat, -71.0, h);
                let s2 = site.latitude_rad.sin().powi(2);
                let want = somigliana(site.latitude_rad)
                    * (1.0 - 2.0 / a * (1.0 + f + m - 2.0 * f * s2) * h + 3.0 * h * h / (a * a));
                let got = gravity_e(&site.to_ecef()).norm();
                let rel = (got - want).abs() / want;
                assert!(rel < 1e-6, "{lat}° {h} m: {got} vs {want} ({rel:e})");
            }
        }
    }

    /// The gravitation is the gradient of the potential: against a central difference of W.
    #[test]
    fn xval_gravitation_is_the_potentials_gradient() {
        for model in [GravityModel::Normal, GravityModel::PointMass] {
            for lat in [0.0, 34.0, 80.0] {
                let x = Geodetic::from_degrees(lat, 20.0, 2_000.0).to_ecef();
                let g = model.gravitation_e(MU_M3_S2, &x);
                let h = 1.0;
                for j in 0..3 {
                    let mut dx = Vector3::zeros();
                    dx[j] = h;
                    let num = (model.potential_m2_s2(MU_M3_S2, &(x + dx))
                        - model.potential_m2_s2(MU_M3_S2, &(x - dx)))
                        / (2.0 * h);
                    assert!((num - g[j]).abs() < 1e-7 * g.norm(), "{model:?} {lat}° {j}");
                }
            }
        }
    }

    #[test]
    fn xval_gradients_against_central_differences() {
        for model in [GravityModel::Normal, GravityModel::PointMass] {
            for (lat, h) in [(0.0, 0.0), (34.0, 0.0), (42.36, 30_000.0), (89.9, 500.0)] {
                let x = Geodetic::from_degrees(lat, -71.09, h).to_ecef();
                let (g, big_g) = model.gravitation_and_gradient_e(MU_M3_S2, &x);
                assert!((g - model.gravitation_e(MU_M3_S2, &x)).norm() < 1e-15 * g.norm());
                let step = 5.0;
                for j in 0..3 {
                    let mut dx = Vector3::zeros();
                    dx[j] = step;
                    let num = (model.gravitation_e(MU_M3_S2, &(x + dx))
                        - model.gravitation_e(MU_M3_S2, &(x - dx)))
                        / (2.0 * step);
                    let err = (num - big_g.column(j)).norm();
                    assert!(
                        err < 1e-9 * big_g.norm(),
                        "{model:?} {lat}° column {j}: {err:e} of {:e}",
                        big_g.norm()
                    );
                }
                // A gradient of a potential is symmetric, and its trace is zero (Laplace).
                assert!((big_g - big_g.transpose()).norm() < 1e-12 * big_g.norm());
                assert!(big_g.trace().abs() < 1e-12 * big_g.norm());
            }
        }
    }

    /// At 34° N the point mass (with the centrifugal term) is 114 ppm below normal gravity
    /// and tilted 5.2′ from it, the error the issue measured on PSINS's record.
    #[test]
    fn point_mass_misses_normal_gravity_by_114_ppm_at_34_degrees() {
        let x = Geodetic::from_degrees(34.0, 0.0, 0.0).to_ecef();
        let w = Vector3::new(0.0, 0.0, OMEGA_E_RAD_S);
        let pm = GravityModel::PointMass.gravitation_e(MU_M3_S2, &x) - w.cross(&w.cross(&x));
        let normal = gravity_e(&x);
        let ppm = (normal.norm() - pm.norm()) / normal.norm() * 1e6;
        assert!((ppm - 114.0).abs() < 1.0, "{ppm} ppm");
        let arcmin = pm.normalize().cross(&normal.normalize()).norm() * 206_264.806 / 60.0;
        assert!((arcmin - 5.2).abs() < 0.1, "{arcmin}′");
    }
}
