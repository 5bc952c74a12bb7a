//! Earth model and frames: WGS-84 geodetic ↔ ECEF, the local north-east-down (L) basis,
//! Earth rate, point-mass gravity and its gradient, the specific force of a reference motion
//! and its inverse, the navigation equation's acceleration (MODEL.md "Frames and
//! conventions", thesis eq. 2.1–2.3).
//!
//! Frames: I is inertial and equals E (ECEF) at t = 0 (of the calibration, or of the
//! mission's launch: [`crate::mission`]); E rotates at Ω_E about its z-axis, so
//! `C_E^I(t) = R_z(Ω_E t)`. Gravity is the point mass `g(x) = −μ x/|x|³` of MODEL.md, whose
//! gradient is `G = ∂g/∂x = −(μ/|x|³)(I − 3 u uᵀ)`, `u = x/|x|`.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// WGS-84 semi-major axis (m).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Earth's gravitational parameter μ (m³/s²), MODEL.md.
pub const MU_M3_S2: f64 = 3.986_004_418e14;
/// Earth rate Ω_E (rad/s), MODEL.md.
pub const OMEGA_E_RAD_S: f64 = 7.292_115e-5;
/// Standard gravity (m/s²), the unit of the mission's thrust.
pub const G0_M_S2: f64 = 9.806_65;

/// First eccentricity squared of WGS-84.
pub fn wgs84_e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// A geodetic position on WGS-84.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    pub latitude_rad: f64,
    pub longitude_rad: f64,
    pub height_m: f64,
}

impl Geodetic {
    pub fn from_degrees(latitude_deg: f64, longitude_deg: f64, height_m: f64) -> Self {
        Self {
            latitude_rad: latitude_deg.to_radians(),
            longitude_rad: longitude_deg.to_radians(),
            height_m,
        }
    }

    /// ECEF position (m).
    pub fn to_ecef(&self) -> Vector3<f64> {
        geodetic_to_ecef(self)
    }

    /// `C_L^E`: columns are the north, east and down unit vectors in E.
    pub fn c_ned_to_ecef(&self) -> Matrix3<f64> {
        c_ned_to_ecef(self.latitude_rad, self.longitude_rad)
    }
}

/// Prime-vertical radius of curvature N(φ).
fn prime_vertical_radius_m(latitude_rad: f64) -> f64 {
    let s = latitude_rad.sin();
    WGS84_A_M / (1.0 - wgs84_e2() * s * s).sqrt()
}

/// WGS-84 geodetic → ECEF (closed form).
pub fn geodetic_to_ecef(g: &Geodetic) -> Vector3<f64> {
    let n = prime_vertical_radius_m(g.latitude_rad);
    let (sl, cl) = g.latitude_rad.sin_cos();
    let (so, co) = g.longitude_rad.sin_cos();
    Vector3::new(
        (n + g.height_m) * cl * co,
        (n + g.height_m) * cl * so,
        (n * (1.0 - wgs84_e2()) + g.height_m) * sl,
    )
}

/// ECEF → WGS-84 geodetic, by fixed-point iteration on the latitude written so that it stays
/// well-conditioned at the poles (`h = p cos φ + z sin φ − a²/N`). Converges to < 1e-14 rad
/// in a handful of iterations anywhere from the Earth's centre region outwards to orbit.
pub fn ecef_to_geodetic(x_e: &Vector3<f64>) -> Geodetic {
    let e2 = wgs84_e2();
    let p = x_e.x.hypot(x_e.y);
    let longitude_rad = x_e.y.atan2(x_e.x);
    let mut lat = x_e.z.atan2(p * (1.0 - e2));
    for _ in 0..20 {
        let n = prime_vertical_radius_m(lat);
        let next = (x_e.z + e2 * n * lat.sin()).atan2(p);
        let done = (next - lat).abs() < 1e-15;
        lat = next;
        if done {
            break;
        }
    }
    let n = prime_vertical_radius_m(lat);
    let (sl, cl) = lat.sin_cos();
    let height_m = p * cl + x_e.z * sl - WGS84_A_M * WGS84_A_M / n;
    Geodetic {
        latitude_rad: lat,
        longitude_rad,
        height_m,
    }
}

/// `C_L^E` at a geodetic latitude/longitude: columns u_N, u_E, u_D in ECEF.
pub fn c_ned_to_ecef(latitude_rad: f64, longitude_rad: f64) -> Matrix3<f64> {
    let (sl, cl) = latitude_rad.sin_cos();
    let (so, co) = longitude_rad.sin_cos();
    let u_n = Vector3::new(-sl * co, -sl * so, cl);
    let u_e = Vector3::new(-so, co, 0.0);
    let u_d = Vector3::new(-cl * co, -cl * so, -sl);
    Matrix3::from_columns(&[u_n, u_e, u_d])
}

/// The Earth: gravity and rotation. Values are settable so that a scenario can change them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Earth {
    pub mu_m3_s2: f64,
    pub omega_e_rad_s: f64,
}

impl Default for Earth {
    fn default() -> Self {
        Self {
            mu_m3_s2: MU_M3_S2,
            omega_e_rad_s: OMEGA_E_RAD_S,
        }
    }
}

impl Earth {
    /// Ω_IE^E, the Earth rate vector in E (and in I: it is the common z-axis).
    pub fn omega_ie_e(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.omega_e_rad_s)
    }

    /// Point-mass gravitation `g(x) = −μ x/|x|³` (m/s²).
    pub fn gravity_e(&self, x_e: &Vector3<f64>) -> Vector3<f64> {
        let r = x_e.norm();
        -self.mu_m3_s2 / (r * r * r) * x_e
    }

    /// Gravity gradient `G = −(μ/|x|³)(I − 3 u uᵀ)` (1/s²).
    pub fn gravity_gradient_e(&self, x_e: &Vector3<f64>) -> Matrix3<f64> {
        let r = x_e.norm();
        let u = x_e / r;
        -self.mu_m3_s2 / (r * r * r) * (Matrix3::identity() - 3.0 * u * u.transpose())
    }

    /// `C_E^I(t) = R_z(Ω_E t)`: maps E-frame vectors to I at time t.
    pub fn c_e_to_i(&self, t_s: f64) -> Matrix3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.omega_e_rad_s * t_s).into_inner()
    }

    /// `C_I^E(t) = R_z(−Ω_E t)`.
    pub fn c_i_to_e(&self, t_s: f64) -> Matrix3<f64> {
        self.c_e_to_i(t_s).transpose()
    }

    /// True specific force in E of a point moving with ECEF position, velocity and
    /// acceleration `x, v, a`: `f = a + 2Ω×v + Ω×(Ω×x) − g(x)` (MODEL.md, centrifuge).
    pub fn specific_force_e(
        &self,
        x_e: &Vector3<f64>,
        v_e: &Vector3<f64>,
        a_e: &Vector3<f64>,
    ) -> Vector3<f64> {
        let w = self.omega_ie_e();
        a_e + 2.0 * w.cross(v_e) + w.cross(&w.cross(x_e)) - self.gravity_e(x_e)
    }

    /// The navigation equation's acceleration in E of a point with ECEF position, velocity
    /// and specific force `x, v, f` (thesis eq. 2.1–2.3; MODEL.md "Frames and conventions"):
    /// `v̇ = f + g(x) − 2Ω×v − Ω×(Ω×x)`, the inverse of [`Earth::specific_force_e`]. The one
    /// copy used by the truth navigator, the estimator's strapdown and the mission's flight.
    pub fn nav_acceleration_e(
        &self,
        x_e: &Vector3<f64>,
        v_e: &Vector3<f64>,
        f_e: &Vector3<f64>,
    ) -> Vector3<f64> {
        let w = self.omega_ie_e();
        self.gravity_e(x_e) - 2.0 * w.cross(v_e) - w.cross(&w.cross(x_e)) + f_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xval_geodetic_to_ecef_known_points() {
        // On the equator at the prime meridian, x = a; at the pole, z = b = a(1 − f).
        let x = geodetic_to_ecef(&Geodetic::from_degrees(0.0, 0.0, 0.0));
        assert!((x - Vector3::new(WGS84_A_M, 0.0, 0.0)).norm() < 1e-9);
        let x = geodetic_to_ecef(&Geodetic::from_degrees(90.0, 0.0, 0.0));
        assert!((x.z - WGS84_A_M * (1.0 - WGS84_F)).abs() < 1e-6);
        assert!(x.xy().norm() < 1e-6);
        // Height adds along the geodetic normal (= −u_D).
        let g = Geodetic::from_degrees(42.36, -71.09, 0.0);
        let up = -g.c_ned_to_ecef().column(2).into_owned();
        let lifted = Geodetic {
            height_m: 1000.0,
            ..g
        };
        assert!((lifted.to_ecef() - g.to_ecef() - 1000.0 * up).norm() < 1e-6);
    }

    #[test]
    fn geodetic_ecef_round_trip() {
        for &(lat, lon, h) in &[
            (42.36, -71.09, 0.0),
            (0.0, 0.0, 0.0),
            (-33.9, 151.2, 1234.5),
            (89.999, 10.0, 30_000.0),
            (-90.0, 0.0, -100.0),
            (60.0, 179.9, 400_000.0),
        ] {
            let g = Geodetic::from_degrees(lat, lon, h);
            let back = ecef_to_geodetic(&g.to_ecef());
            assert!((back.latitude_rad - g.latitude_rad).abs() < 1e-12, "{lat}");
            assert!(
                (back.height_m - g.height_m).abs() < 1e-6,
                "{lat} {h} {}",
                back.height_m
            );
            if lat.abs() < 90.0 {
                assert!((back.longitude_rad - g.longitude_rad).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn ned_basis_is_right_handed_orthonormal() {
        let c = c_ned_to_ecef(0.7, -1.2);
        assert!((c.transpose() * c - Matrix3::identity()).norm() < 1e-15);
        assert!((c.determinant() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn xval_gravity_gradient_against_central_difference() {
        let earth = Earth::default();
        let x = Geodetic::from_degrees(42.36, -71.09, 0.0).to_ecef();
        let g = earth.gravity_gradient_e(&x);
        let h = 10.0;
        for j in 0..3 {
            let mut dx = Vector3::zeros();
            dx[j] = h;
            let num = (earth.gravity_e(&(x + dx)) - earth.gravity_e(&(x - dx))) / (2.0 * h);
            assert!((num - g.column(j)).norm() < 1e-6 * g.norm() + 1e-15);
        }
        // Surface gravity of the point mass ~ 9.8 m/s².
        assert!((earth.gravity_e(&x).norm() - 9.8).abs() < 0.05);
    }

    #[test]
    fn earth_rotation_is_about_z() {
        let earth = Earth::default();
        let t = 1000.0;
        let c = earth.c_e_to_i(t);
        assert!((c * Vector3::z() - Vector3::z()).norm() < 1e-15);
        let angle = (c * Vector3::x()).y.atan2((c * Vector3::x()).x);
        assert!((angle - OMEGA_E_RAD_S * t).abs() < 1e-15);
    }
}
