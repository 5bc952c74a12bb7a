//! Earth model and frames: WGS-84 geodetic ↔ ECEF, the local north-east-down (L) basis,
//! Earth rate, the gravitation of [`super::gravity`] (the WGS-84 normal field or the thesis's
//! point mass) with a site's surveyed correction, the specific force of a reference motion
//! and its inverse, the navigation equation's acceleration (MODEL.md "Frames and
//! conventions" and "Gravity", thesis eq. 2.1–2.3), and gravity near a point for a navigator
//! that stays near one ([`LocalGravity`]).
//!
//! Frames: I is inertial and equals E (ECEF) at t = 0 (of the calibration, or of the
//! mission's launch: [`crate::mission`]); E rotates at Ω_E about its z-axis, so
//! `C_E^I(t) = R_z(Ω_E t)`. Gravity, what a level accelerometer at rest reads reversed, is
//! the gravitation g(x) plus the centrifugal term: `g(x) − Ω×(Ω×x)`.

pub use super::gravity::GravityModel;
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

/// The Earth: gravitation and rotation. Values are settable so that a scenario can change
/// them ([`crate::scenario::Scenario::earth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Earth {
    pub mu_m3_s2: f64,
    pub omega_e_rad_s: f64,
    /// The gravitation's model.
    pub gravity: GravityModel,
    /// A constant added to the model's gravitation (m/s², E): the difference between a site's
    /// surveyed gravity and the model's there ([`Earth::surveyed_at`]); zero unless surveyed.
    /// It holds near the site (a fixture moves metres), not along a mission's flight.
    pub survey_correction_e: Vector3<f64>,
}

impl Default for Earth {
    /// WGS-84: normal gravity, μ and Ω_E of MODEL.md, no survey.
    fn default() -> Self {
        Self {
            mu_m3_s2: MU_M3_S2,
            omega_e_rad_s: OMEGA_E_RAD_S,
            gravity: GravityModel::Normal,
            survey_correction_e: Vector3::zeros(),
        }
    }
}

/// What a site's survey says of its gravity: its magnitude, and the deflection of its plumb line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GravitySurvey {
    /// The surveyed magnitude of gravity (m/s²); `None` keeps the model's.
    pub magnitude_m_s2: Option<f64>,
    /// The plumb line's deflection `[ξ, η]` (rad): north, east, as astronomic minus geodetic
    /// latitude and (longitude) × cos φ, so that the zenith tilts north by ξ and east by η.
    pub deflection_rad: [f64; 2],
}

impl Earth {
    /// The thesis's Earth: point-mass gravitation, μ and Ω_E of MODEL.md.
    pub fn point_mass() -> Self {
        Self {
            gravity: GravityModel::PointMass,
            ..Self::default()
        }
    }

    /// This Earth with its gravity at `site` set to the survey's: the model's magnitude there
    /// scaled to the surveyed one, its direction kept and then tilted by the deflection (with
    /// normal gravity: the deflection from the ellipsoid normal), as a constant correction of
    /// the gravitation.
    pub fn surveyed_at(self, site: &Geodetic, survey: &GravitySurvey) -> Self {
        let base = Self {
            survey_correction_e: Vector3::zeros(),
            ..self
        };
        let x = site.to_ecef();
        let model = base.gravity_at_rest_e(&x);
        let c = site.c_ned_to_ecef();
        let down = model.normalize();
        // Tilt the plumb line: the zenith north by ξ, east by η, in the site's NED basis.
        let [xi, eta] = survey.deflection_rad;
        let tilted = (down - xi.tan() * c.column(0) - eta.tan() * c.column(1)).normalize();
        let magnitude = survey.magnitude_m_s2.unwrap_or(model.norm());
        Self {
            survey_correction_e: magnitude * tilted - model,
            ..base
        }
    }

    /// Ω_IE^E, the Earth rate vector in E (and in I: it is the common z-axis).
    pub fn omega_ie_e(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.omega_e_rad_s)
    }

    /// The gravitation g(x) (m/s²): the model's, plus the survey's correction.
    pub fn gravity_e(&self, x_e: &Vector3<f64>) -> Vector3<f64> {
        self.gravity.gravitation_e(self.mu_m3_s2, x_e) + self.survey_correction_e
    }

    /// The gravitation's gradient `G = ∂g/∂x` (1/s²; the survey's correction is constant).
    pub fn gravity_gradient_e(&self, x_e: &Vector3<f64>) -> Matrix3<f64> {
        self.gravity
            .gravitation_and_gradient_e(self.mu_m3_s2, x_e)
            .1
    }

    /// Gravity at rest on the Earth at `x_e`: gravitation plus the centrifugal term,
    /// `g(x) − Ω×(Ω×x)` (m/s², E), what a static accelerometer reads reversed.
    pub fn gravity_at_rest_e(&self, x_e: &Vector3<f64>) -> Vector3<f64> {
        let w = self.omega_ie_e();
        self.gravity_e(x_e) - w.cross(&w.cross(x_e))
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

    /// [`Earth::nav_acceleration_e`] with its gravity from `local` ([`LocalGravity`]).
    pub fn nav_acceleration_near_e(
        &self,
        local: &mut LocalGravity,
        x_e: &Vector3<f64>,
        v_e: &Vector3<f64>,
        f_e: &Vector3<f64>,
    ) -> Vector3<f64> {
        let w = self.omega_ie_e();
        local.gravity_e(self, x_e) - 2.0 * w.cross(v_e) - w.cross(&w.cross(x_e)) + f_e
    }
}

/// Gravity near a point, for a navigator that stays within centimetres of one (a fixture's
/// strapdown, four evaluations per step): `g(x) = g(c) + G(c)(x − c)` about a centre c where
/// the field and its gradient were summed, used within [`LocalGravity::RADIUS_M`] of c. A
/// point beyond it gets the field itself, and becomes the centre when the next point is
/// within the radius of it too (so a navigator that moves metres, on a centrifuge arm, pays
/// no gradients). The error is `½ |∂G| |x − c|²`, with `|∂G| ≈ 9μ/|x|⁴ ≈ 2.2e-12 /(m s²)` at
/// the surface: at most 1.1e-16 m/s², 1e-17 of g, below the rounding of g.
#[derive(Debug, Clone, Copy, Default)]
pub struct LocalGravity {
    /// `(c, g(c), G(c))`, gravitation with the survey's correction (E).
    centre: Option<(Vector3<f64>, Vector3<f64>, Matrix3<f64>)>,
    /// The last point that got the field itself.
    last_far: Option<Vector3<f64>>,
}

impl LocalGravity {
    /// How far from its centre the linear field is used (m).
    pub const RADIUS_M: f64 = 0.01;

    /// [`Earth::gravity_e`] at `x_e` (see the type's doc).
    pub fn gravity_e(&mut self, earth: &Earth, x_e: &Vector3<f64>) -> Vector3<f64> {
        let near = |c: &Vector3<f64>| (x_e - c).norm() <= Self::RADIUS_M;
        match (self.centre, self.last_far) {
            (Some((c, g, gradient)), _) if near(&c) => g + gradient * (x_e - c),
            (_, Some(p)) if near(&p) => {
                let (g, gradient) = earth
                    .gravity
                    .gravitation_and_gradient_e(earth.mu_m3_s2, x_e);
                let g = g + earth.survey_correction_e;
                self.centre = Some((*x_e, g, gradient));
                g
            }
            _ => {
                self.last_far = Some(*x_e);
                earth.gravity_e(x_e)
            }
        }
    }
}

/// A scenario's gravity at its site set beside WGS-84 normal gravity there (what
/// `summary.json`, `estimate.json` and `calibration.json` record, and the study's header shows).
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct SiteGravity {
    /// The gravitation's model (`earth.gravity`).
    pub model: GravityModel,
    /// Whether a survey (`site.gravity_m_s2`, `site.vertical_deflection_arcsec`) sets it at
    /// the site.
    pub surveyed: bool,
    /// The magnitude of gravity (gravitation and centrifugal term) at the site (m/s²).
    pub magnitude_m_s2: f64,
    /// WGS-84 normal gravity at the site (m/s²).
    pub normal_magnitude_m_s2: f64,
    /// `(magnitude − normal)/normal` (ppm): what a static accelerometer's scale factor absorbs
    /// when the model's gravity is not the site's.
    pub magnitude_vs_normal_ppm: f64,
    /// How far the zenith of this gravity is from normal gravity's, [north, east] (arcsec).
    pub tilt_vs_normal_arcsec: [f64; 2],
}

impl SiteGravity {
    /// `earth`'s gravity at `site`, beside WGS-84 normal gravity of the same μ and rate.
    pub fn of(earth: &Earth, site: &Geodetic) -> Self {
        let x = site.to_ecef();
        let normal = Earth {
            gravity: GravityModel::Normal,
            survey_correction_e: Vector3::zeros(),
            ..*earth
        };
        let (g, g_n) = (earth.gravity_at_rest_e(&x), normal.gravity_at_rest_e(&x));
        let c = site.c_ned_to_ecef();
        let (d, d_n) = (c.transpose() * g, c.transpose() * g_n);
        // The zenith tilts north by ξ where the plumb line (down) leans south: −d_N / d_D.
        let zenith = |d: &Vector3<f64>| [(-d.x).atan2(d.z), (-d.y).atan2(d.z)];
        let (z, z_n) = (zenith(&d), zenith(&d_n));
        let arcsec = 180.0 * 3600.0 / std::f64::consts::PI;
        Self {
            model: earth.gravity,
            surveyed: earth.survey_correction_e != Vector3::zeros(),
            magnitude_m_s2: g.norm(),
            normal_magnitude_m_s2: g_n.norm(),
            magnitude_vs_normal_ppm: (g.norm() - g_n.norm()) / g_n.norm() * 1e6,
            tilt_vs_normal_arcsec: [(z[0] - z_n[0]) * arcsec, (z[1] - z_n[1]) * arcsec],
        }
    }

    /// One line: the model, the magnitude, and how far it is from normal gravity (where it is).
    pub fn describe(&self) -> String {
        let what = match self.model {
            GravityModel::Normal => "normal (WGS-84)",
            GravityModel::PointMass => "point_mass (the thesis's μ/r²)",
        };
        let surveyed = if self.surveyed { ", surveyed" } else { "" };
        let [n, e] = self.tilt_vs_normal_arcsec;
        let mut line = format!(
            "{what}{surveyed}: {:.6} m/s² at the site",
            self.magnitude_m_s2
        );
        if self.magnitude_vs_normal_ppm.abs() >= 0.05 || n.hypot(e) >= 0.05 {
            line.push_str(&format!(
                ", {:+.1} ppm and {:.1}″ (north {:+.1}″, east {:+.1}″) from normal gravity",
                self.magnitude_vs_normal_ppm,
                n.hypot(e),
                n,
                e
            ));
        }
        line
    }
}

#[cfg(test)]
mod tests {
    /// The local linear field equals the field to 1e-15 of g within its radius (both models,
    /// a surveyed site), and re-centres beyond it.
    #[test]
    fn prop_local_gravity_is_the_field_within_its_radius() {
        use super::*;
        let site = Geodetic::from_degrees(34.0, 108.9, 450.0).to_ecef();
        for gravity in [GravityModel::Normal, GravityModel::PointMass] {
            let earth = Earth {
                gravity,
                survey_correction_e: Vector3::new(1e-5, -2e-5, 3e-5),
                ..Earth::default()
            };
            let mut local = LocalGravity::default();
            // The first point gets the field; the second, near it, becomes the centre.
            assert_eq!(local.gravity_e(&earth, &site), earth.gravity_e(&site));
            let g0 = local.gravity_e(&earth, &site);
            assert!((g0 - earth.gravity_e(&site)).norm() <= 1e-15 * g0.norm());
            for k in 0..200 {
                let u = Vector3::new(
                    (k as f64).sin(),
                    (1.3 * k as f64).cos(),
                    (0.7 * k as f64).sin(),
                );
                let x = site + u.normalize() * (LocalGravity::RADIUS_M * (k as f64 / 200.0));
                let want = earth.gravity_e(&x);
                let got = local.gravity_e(&earth, &x);
                assert!(
                    (got - want).norm() <= 1e-15 * want.norm(),
                    "{gravity:?} {k}: {}",
                    (got - want).norm()
                );
            }
            // Beyond the radius it sums the field there, exactly.
            let far = site + Vector3::new(0.0, 0.0, 2.0 * LocalGravity::RADIUS_M);
            assert_eq!(local.gravity_e(&earth, &far), earth.gravity_e(&far));
            // A navigator moving metres between points always gets the field itself.
            for k in 0..20 {
                let x = site + Vector3::new(0.3 * k as f64, 0.0, 0.0);
                assert_eq!(local.gravity_e(&earth, &x), earth.gravity_e(&x));
            }
        }
    }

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
