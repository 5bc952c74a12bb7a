//! The scenario's general sections, each key declared once with its doc, default and range
//! ([`crate::section!`]): what a study runs, the calibration's length and step, the site, the
//! process noise, the Earth, the mission, the error model's terms and the sensor. The
//! fixture's sections are in [`super::fixture`], the calibrations' in
//! [`super::calibrations`], the prior in [`super::prior`].

use crate::mission::CovectorForm;
use crate::model::earth::{GravityModel, MU_M3_S2, OMEGA_E_RAD_S};
use crate::section;

section! {
    /// What `slewcal study` runs.
    pub struct StudySection = "study" {
        /// calibrations to run, in order, each at most once: {calibrations}
        pub calibrations: Vec<String> = vec![
            "six_position".into(),
            "baseball_stitch".into(),
            "optimal_slew".into(),
            "improved_optimal_slew".into(),
        ];
        /// missions to judge them by, each at most once: {missions}
        pub missions: Vec<String> = vec!["slewing".into(), "stabilized".into()];
        /// miss covector forms: fixed_time (miss at the nominal impact time), ground_impact
        /// (carried to the ground); at least one when missions are listed
        pub covectors: Vec<CovectorForm> = vec![CovectorForm::FixedTime, CovectorForm::GroundImpact];
    }
}

section! {
    /// Length and integration step of every calibration.
    pub struct CalibrationSection = "calibration" {
        /// length of each calibration (s)
        pub duration_s: f64 = 30.0, range above(0.0, 1e6),
            note "with at least one and at most 1e6 measurements of the fixture (for the centrifuge: duration_s ≥ the fix interval 2π/(centrifuge.fixes_per_revolution · centrifuge.arm_rate_rad_s))";
        /// largest integration step (s)
        pub step_s: f64 = 0.01, range closed(1e-5, 10.0), note "and ≤ the fixture's measurement interval";
    }
}

section! {
    /// The calibration site (geodetic, WGS-84).
    pub struct SiteSection = "site" {
        /// geodetic latitude of the calibration site (deg)
        pub latitude_deg: f64 = 42.36, range closed(-90.0, 90.0);
        /// longitude (deg)
        pub longitude_deg: f64 = -71.09, range closed(-180.0, 180.0);
        /// height above the WGS-84 ellipsoid (m)
        pub height_m: f64 = 0.0, range closed(-11_000.0, 1e5);
        /// surveyed magnitude of gravity at the site (m/s²; a lab's survey, e.g. to µGal): the
        /// model's magnitude there (earth.gravity) is scaled to it, its direction kept; not
        /// set: the model's
        pub gravity_m_s2: Option<f64> = None, range closed(9.0, 10.0),
            note "and within 0.1 % of the model's magnitude at the site";
        /// deflection of the plumb line from the ellipsoid normal [north ξ, east η] (arcsec; ξ
        /// = astronomic − geodetic latitude, η = (astronomic − geodetic longitude) · cos φ):
        /// the model's direction at the site is tilted by it
        pub vertical_deflection_arcsec: [f64; 2] = [0.0, 0.0], range each(-300.0, 300.0);
    }
}

section! {
    /// The IMU's noise: the white noise of the navigation states (MODEL.md "Linearized error
    /// dynamics"), which the filter's Q carries, and the correlated noise and quantization
    /// the truth simulator adds (IEEE Std 952 terms; what `slewcal allan` measures).
    pub struct NoiseSection = "noise" {
        /// velocity random walk q_v (m/s/√s)
        pub vrw_m_s_sqrt_s: f64 = 2e-5, range closed(0.0, 1.0);
        /// angle random walk q_a (rad/√s)
        pub arw_rad_sqrt_s: f64 = 0.0, range closed(0.0, 0.1);
        /// gyro bias instability B (rad/s): a first-order Gauss–Markov bias on each gyro, its
        /// σ_b = 0.664 B/0.6174 so that its Allan deviation peaks at 0.664 B (at 1.89 τ_c);
        /// simulated only, not in the filter's Q: the filter's instrument errors are random
        /// constants (Φ = I on them, no Q), and a Markov bias would need its own states
        pub gyro_bias_instability_rad_s: f64 = 0.0, range closed(0.0, 0.1);
        /// correlation time τ_c of the gyro bias instability (s)
        pub gyro_bias_correlation_time_s: f64 = 100.0, range above(0.0, 1e6);
        /// accelerometer bias instability B (m/s²), as the gyro's; simulated only, not in the
        /// filter's Q, for the same reason
        pub accel_bias_instability_m_s2: f64 = 0.0, range closed(0.0, 1.0);
        /// correlation time τ_c of the accelerometer bias instability (s)
        pub accel_bias_correlation_time_s: f64 = 100.0, range above(0.0, 1e6);
        /// gyro rate random walk K (rad/s/√s): the gyro bias a random walk of K² per s;
        /// simulated only, not in the filter's Q: the filter's instrument errors are random
        /// constants (P's instrument block is never propagated with noise)
        pub gyro_rate_random_walk_rad_s_sqrt_s: f64 = 0.0, range closed(0.0, 1e-2);
        /// accelerometer random walk K (m/s²/√s), as the gyro's; simulated only, not in the
        /// filter's Q, for the same reason
        pub accel_random_walk_m_s2_sqrt_s: f64 = 0.0, range closed(0.0, 1.0);
        /// LSB of the gyro's angle count (rad; 0: not quantized): the simulated increments
        /// are those of a counter of LSBs (the rounded running angle less what was output, so
        /// that the rounding does not accumulate; rates: the count's increment over the
        /// sample interval), IEEE quantization Q = LSB/√12; not in the filter's Q, which
        /// has no measurement noise on the readings
        pub gyro_quantization_rad: f64 = 0.0, range closed(0.0, 1e-2);
        /// LSB of the accelerometer's velocity count (m/s; 0: not quantized), as the gyro's
        pub accel_quantization_m_s: f64 = 0.0, range closed(0.0, 1.0);
    }
}

section! {
    /// The Earth's constants and gravity (MODEL.md "Gravity").
    pub struct EarthSection = "earth" {
        /// gravitation: "normal" (the WGS-84 normal gravity field, what real records agree
        /// with) or "point_mass" (μ/r², the thesis's; at 34° N 114 ppm below normal gravity,
        /// its plumb line 5.2′ off the ellipsoid normal)
        pub gravity: GravityModel = GravityModel::Normal;
        /// gravitational parameter μ = GM of the Earth (m³/s²), of either model
        pub mu_m3_s2: f64 = MU_M3_S2, range closed(1e12, 1e16);
        /// Earth rate Ω_E (rad/s)
        pub rate_rad_s: f64 = OMEGA_E_RAD_S, range closed(0.0, 1e-3);
    }
}

section! {
    /// The ballistic mission (thesis §2.4, MODEL.md "Mission and covector").
    pub struct MissionSection = "mission" {
        /// launch from the calibration site [site]; false: from the launch_* keys
        pub launch_at_site: bool = true;
        /// geodetic latitude of the launch (deg)
        pub launch_latitude_deg: f64 = 42.36, range closed(-90.0, 90.0),
            note "used if launch_at_site = false";
        /// longitude of the launch (deg)
        pub launch_longitude_deg: f64 = -71.09, range closed(-180.0, 180.0),
            note "used if launch_at_site = false";
        /// launch height above the ellipsoid (m)
        pub launch_height_m: f64 = 0.0, range closed(-11_000.0, 1e5),
            note "used if launch_at_site = false";
        /// launch azimuth from geodetic north (deg)
        pub azimuth_deg: f64 = 90.0, range closed(-360.0, 360.0);
        /// speed at launch (m/s)
        pub initial_speed_m_s: f64 = 1.0, range above(0.0, 1e4);
        /// specific force of the boost along the ECEF velocity (g = 9.80665 m/s²)
        pub thrust_g: f64 = 8.0, range above(1.0, 100.0);
        /// geodetic altitude where the thrust stops (m)
        pub burnout_altitude_m: f64 = 30_000.0, range closed(-11_000.0, 1e6),
            note "and above the launch height";
        /// geodetic altitude of impact (m)
        pub impact_altitude_m: f64 = 0.0, range closed(-11_000.0, 1e5),
            note "and at most the launch height";
        /// requested WGS-84 geodesic ground range (m)
        pub range_m: f64 = 650_000.0, range above(0.0, 2e7),
            note "the launch elevation is solved for it";
        /// accuracy of the range solve (m)
        pub range_tolerance_m: f64 = 0.1, range above(0.0, 1.0);
        /// largest step of the adaptive RK4 flight integration (s)
        pub max_step_s: f64 = 1.0, range closed(1e-3, 10.0);
        /// give up on a flight after this time (s)
        pub max_flight_time_s: f64 = 5000.0, range above(0.0, 1e6);
        /// baseball-stitch rate of the slewing mission (rad/s)
        pub slew_rate_rad_s: f64 = 0.8, range abs_above(0.0, 20.0);
        /// step of the backward covector sweep (s)
        pub covector_step_s: f64 = 0.3, range closed(1e-3, 1.0);
        /// Gauss–Legendre points per covector step, an integer
        pub covector_gauss_points: u32 = 3, range closed(2.0, 16.0);
    }
}

section! {
    /// The error model: its terms and its platform-frame convention.
    pub struct ModelSection = "model" {
        /// the instrument error terms, in order, each at most once: {terms} (with
        /// platform_frame = "accelerometer", accel_misalignment is left out: that triad is P)
        pub terms: Vec<String> = crate::model::instrument::THESIS_TERMS
            .iter()
            .map(|t| t.to_string())
            .collect();
        /// "platform" (both triads misaligned from P: 33 states, the thesis) or
        /// "accelerometer" (P is the accelerometer triad: no accel misalignment, 30 states)
        pub platform_frame: PlatformFrame = PlatformFrame::Platform;
        /// the axes of prior.attitude_rad: "earth" (ECEF x, y, z, the thesis) or "site" (the
        /// site's north, east, down: level, level, heading)
        pub attitude_prior_frame: AttitudePriorFrame = AttitudePriorFrame::Earth;
    }
}

/// The axes in which `prior.attitude_rad` gives its three 1σ.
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
pub enum AttitudePriorFrame {
    /// ECEF x, y, z.
    #[default]
    Earth,
    /// The site's north, east, down.
    Site,
}

section! {
    /// The recorded IMU data of the truth simulator and the estimator (`slewcal simulate`,
    /// `estimate`, `montecarlo`).
    pub struct SensorSection = "sensor" {
        /// IMU sample rate of the truth simulator (Hz), settable apart from calibration.step_s
        pub rate_hz: f64 = 100.0, range closed(1.0, 1e5),
            note "and the sample interval ≤ the fixture's measurement interval";
        /// what `simulate` writes: "rates" (gyro rad/s, accel m/s²) or "increments" (Δθ rad,
        /// Δv m/s per sample); `estimate` reads either
        pub format: crate::sim::recorded::ImuFormat = crate::sim::recorded::ImuFormat::Rates;
        /// whether the IMU file `estimate` reads holds raw counts, each reading then
        /// scale × (count − offset) with the four keys below (imu_tk's files always hold
        /// counts; `--counts` gives them on the command line)
        pub counts: bool = false;
        /// nominal gyro scale of a raw count (rad/s per count)
        pub gyro_scale_rad_s: f64 = 1.0, range abs_above(0.0, 1e6);
        /// gyro reading of zero rate (counts)
        pub gyro_offset_counts: f64 = 0.0, range closed(-1e12, 1e12);
        /// nominal accelerometer scale of a raw count (m/s² per count)
        pub accel_scale_m_s2: f64 = 1.0, range abs_above(0.0, 1e6);
        /// accelerometer reading of zero specific force (counts)
        pub accel_offset_counts: f64 = 0.0, range closed(-1e12, 1e12);
    }
}

impl SensorSection {
    /// The nominal scale and offset of raw counts these keys give.
    pub fn counts_scale(
        &self,
    ) -> Result<crate::sim::recorded::CountsScale, crate::sim::recorded::OptionError> {
        crate::sim::recorded::CountsScale::new(
            self.gyro_scale_rad_s,
            self.gyro_offset_counts,
            self.accel_scale_m_s2,
            self.accel_offset_counts,
        )
    }
}

/// Which axes define the platform frame P (`model.platform_frame`): the model's.
pub use crate::model::instrument::PlatformFrame;
