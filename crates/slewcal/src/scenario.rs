//! The scenario: every value of MODEL.md in one TOML file, with the unit in each key, the
//! thesis defaults built in, and validation that names the key, the value and the allowed
//! range.
//!
//! Parsing is strict: unknown keys, wrong types, NaN/inf and out-of-range values are errors
//! ([`ScenarioError`]), never a silent default. A partial file is completed from the defaults,
//! so a scenario need only hold what it changes. [`Scenario::commented_default`] renders the
//! default scenario with a comment on every key (`slewcal scenario`).

use crate::attitude::{AttitudeProfile, BaseballStitch, SixPosition, Stabilized, SwitchKind};
use crate::design::{DesignedSlew, Greedy, RateHistory, Reorientation, SlewCriterion};
use crate::dynamics::{ProcessNoise, System};
use crate::earth::{Earth, Geodetic, MU_M3_S2, OMEGA_E_RAD_S};
use crate::filter::FilterConfig;
use crate::fixture::Centrifuge;
use crate::instrument::{ErrorModel, PlatformFrame, ThesisPriors};
use crate::mission::{CovectorConfig, CovectorForm, FlightSpec, MissionPlatform};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// A scenario could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML did not parse or did not fit the schema (unknown key, wrong type).
    #[error("scenario key `{key}`: {message}")]
    Parse { key: String, message: String },
    /// A value outside its allowed range, or not finite.
    #[error("scenario key `{key}` = {value} is out of range; allowed: {allowed}")]
    Range {
        key: String,
        value: String,
        allowed: String,
    },
    /// Values that are each in range but do not fit together.
    #[error("scenario keys {}: {message}", keys.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", "))]
    Keys { keys: Vec<String>, message: String },
}

/// The Earth's constants (MODEL.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EarthSection {
    pub mu_m3_s2: f64,
    pub rate_rad_s: f64,
}

impl Default for EarthSection {
    fn default() -> Self {
        Self {
            mu_m3_s2: MU_M3_S2,
            rate_rad_s: OMEGA_E_RAD_S,
        }
    }
}

/// The calibration site (geodetic, WGS-84).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SiteSection {
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub height_m: f64,
}

impl Default for SiteSection {
    fn default() -> Self {
        Self {
            latitude_deg: 42.36,
            longitude_deg: -71.09,
            height_m: 0.0,
        }
    }
}

/// The centrifuge and its position fixes (thesis §2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CentrifugeSection {
    pub arm_length_m: f64,
    pub arm_rate_rad_s: f64,
    pub fixes_per_revolution: u32,
    pub fix_sigma_m: f64,
}

impl Default for CentrifugeSection {
    fn default() -> Self {
        Self {
            arm_length_m: 10.0,
            arm_rate_rad_s: 2.6,
            fixes_per_revolution: 6,
            fix_sigma_m: 1e-3,
        }
    }
}

/// Process noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseSection {
    pub vrw_m_s_sqrt_s: f64,
    pub arw_rad_sqrt_s: f64,
}

impl Default for NoiseSection {
    fn default() -> Self {
        Self {
            vrw_m_s_sqrt_s: 2e-5,
            arw_rad_sqrt_s: 0.0,
        }
    }
}

/// Initial 1σ of every block (thesis appendix B): the error model's own prior type.
pub type PriorSection = ThesisPriors;

/// Length and integration step of every calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationSection {
    pub duration_s: f64,
    pub step_s: f64,
}

impl Default for CalibrationSection {
    fn default() -> Self {
        Self {
            duration_s: 30.0,
            step_s: 0.01,
        }
    }
}

/// What `slewcal study` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudySection {
    pub calibrations: Vec<String>,
    /// Missions to judge the calibrations by: `slewing`, `stabilized`.
    pub missions: Vec<String>,
    /// Miss covector forms: `fixed_time`, `ground_impact`.
    pub covectors: Vec<CovectorForm>,
}

impl Default for StudySection {
    fn default() -> Self {
        Self {
            calibrations: vec![
                "six_position".into(),
                "baseball_stitch".into(),
                "optimal_slew".into(),
                "improved_optimal_slew".into(),
            ],
            missions: vec!["slewing".into(), "stabilized".into()],
            covectors: vec![CovectorForm::FixedTime, CovectorForm::GroundImpact],
        }
    }
}

/// The ballistic mission (thesis §2.4, MODEL.md "Mission and covector").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionSection {
    /// Launch from the calibration site (`[site]`); if false, from `launch_*`.
    pub launch_at_site: bool,
    pub launch_latitude_deg: f64,
    pub launch_longitude_deg: f64,
    pub launch_height_m: f64,
    pub azimuth_deg: f64,
    pub initial_speed_m_s: f64,
    pub thrust_g: f64,
    pub burnout_altitude_m: f64,
    pub impact_altitude_m: f64,
    pub range_m: f64,
    pub range_tolerance_m: f64,
    pub max_step_s: f64,
    pub max_flight_time_s: f64,
    pub slew_rate_rad_s: f64,
    pub covector_step_s: f64,
    pub covector_gauss_points: u32,
}

impl Default for MissionSection {
    fn default() -> Self {
        let site = SiteSection::default();
        Self {
            launch_at_site: true,
            launch_latitude_deg: site.latitude_deg,
            launch_longitude_deg: site.longitude_deg,
            launch_height_m: site.height_m,
            azimuth_deg: 90.0,
            initial_speed_m_s: 1.0,
            thrust_g: 8.0,
            burnout_altitude_m: 30_000.0,
            impact_altitude_m: 0.0,
            range_m: 650_000.0,
            range_tolerance_m: 0.1,
            max_step_s: 1.0,
            max_flight_time_s: 5000.0,
            slew_rate_rad_s: 0.8,
            covector_step_s: 0.3,
            covector_gauss_points: 3,
        }
    }
}

/// The six-position dwell (§6.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SixPositionSection {
    pub switches: SwitchKind,
    pub dwell_s: f64,
    pub turn_s: f64,
    /// Each slot's `C_P^L` as (roll, pitch, yaw) in degrees, `C = R_z(yaw) R_y(pitch) R_x(roll)`.
    pub orientations_rpy_deg: Vec<[f64; 3]>,
}

impl Default for SixPositionSection {
    fn default() -> Self {
        Self {
            switches: SwitchKind::Ideal,
            dwell_s: 5.0,
            turn_s: 1.0,
            orientations_rpy_deg: crate::attitude::SIX_POSITION_DEFAULT_RPY_DEG.to_vec(),
        }
    }
}

/// The baseball-stitch slew (eq. 3.9–3.11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaseballStitchSection {
    pub rate_rad_s: f64,
    /// `C_0` relative to the site's NED at t = 0, as (roll, pitch, yaw) in degrees.
    pub initial_rpy_deg: [f64; 3],
}

impl Default for BaseballStitchSection {
    fn default() -> Self {
        Self {
            rate_rad_s: 0.8,
            initial_rpy_deg: [0.0; 3],
        }
    }
}

/// The inertially stabilized dwell (ω = 0 throughout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct StabilizedSection {
    /// `C_P^L` at t = 0 as (roll, pitch, yaw) in degrees.
    pub orientation_rpy_deg: [f64; 3],
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub study: StudySection,
    pub calibration: CalibrationSection,
    pub site: SiteSection,
    pub centrifuge: CentrifugeSection,
    pub noise: NoiseSection,
    pub prior: PriorSection,
    pub earth: EarthSection,
    pub six_position: SixPositionSection,
    pub baseball_stitch: BaseballStitchSection,
    pub stabilized: StabilizedSection,
    pub mission: MissionSection,
    pub model: ModelSection,
    pub optimal_slew: OptimalSlewSection,
    pub improved_optimal_slew: ImprovedOptimalSlewSection,
    pub replay: ReplaySection,
    pub sensor: SensorSection,
    /// The rate history of the `replay` calibration, loaded by the caller from
    /// `replay.file` (see [`crate::design::parse_rate_csv`]); not part of the file.
    #[serde(skip)]
    pub replay_rates: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
}

/// The greedy optimal slew (§5.1, §6.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimalSlewSection {
    /// `thesis` (eq. 5.9) or `exact` (one-step drop of the mission variance).
    pub criterion: SlewCriterion,
    pub rate_limit_rad_s: f64,
    /// Candidate rate levels per axis, evenly spread over ±`rate_limit_rad_s` (an odd count
    /// includes 0).
    pub levels: u32,
    /// Which covector form of the mission designs the slew.
    pub design_covector: CovectorForm,
}

impl Default for OptimalSlewSection {
    fn default() -> Self {
        Self {
            criterion: SlewCriterion::Thesis,
            rate_limit_rad_s: 0.8,
            levels: 5,
            design_covector: CovectorForm::FixedTime,
        }
    }
}

/// The improved optimal slew: the greedy slew with one reorientation (§6.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImprovedOptimalSlewSection {
    pub reorient_at_s: f64,
    /// Rotation vector of the reorientation in platform axes (deg): (90, 0, 0) is R_x(+90°).
    pub rotation_deg: [f64; 3],
    pub switches: SwitchKind,
    pub turn_s: f64,
}

impl Default for ImprovedOptimalSlewSection {
    fn default() -> Self {
        Self {
            reorient_at_s: 15.0,
            rotation_deg: [90.0, 0.0, 0.0],
            switches: SwitchKind::Ideal,
            turn_s: 1.0,
        }
    }
}

/// Replay of a designed rate history (`slew_<calibration>_<mission>.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ReplaySection {
    /// Path of the rate file, relative to the scenario file; needed by calibration `replay`.
    pub file: String,
    /// Apply the improved slew's reorientation (`[improved_optimal_slew]`) during the replay.
    pub reorient: bool,
}

/// The recorded IMU data of the truth simulator and the estimator (`slewcal simulate`,
/// `estimate`, `montecarlo`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSection {
    /// Sample rate of the IMU (Hz), independent of `calibration.step_s`.
    pub rate_hz: f64,
    /// What the simulator writes: `rates` (ω in rad/s, f in m/s²) or `increments` (Δθ in rad,
    /// Δv in m/s over each sample interval). The estimator reads either, by the header.
    pub format: crate::recorded::ImuFormat,
}

impl Default for SensorSection {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            format: crate::recorded::ImuFormat::Rates,
        }
    }
}

/// The error model's conventions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSection {
    /// `platform` (both triads misaligned from P, 33 states) or `accelerometer` (P is the
    /// accelerometer triad, no accelerometer misalignment, 30 states).
    pub platform_frame: PlatformFrame,
}

/// Mission names a scenario may list, with what each is.
pub const MISSIONS: &[(&str, &str)] = &[
    (
        "slewing",
        "baseball stitch during the flight (mission.slew_rate_rad_s)",
    ),
    (
        "stabilized",
        "inertially stabilized platform during the flight (ω = 0)",
    ),
];

/// Calibration names a scenario may list, with what each is.
pub const CALIBRATIONS: &[(&str, &str)] = &[
    (
        "six_position",
        "six-position dwell, inertially stabilized (§6.1)",
    ),
    ("baseball_stitch", "baseball-stitch slew (§3.2)"),
    (
        "optimal_slew",
        "greedy optimal slew designed for each mission (§5.1, §6.2)",
    ),
    (
        "improved_optimal_slew",
        "greedy optimal slew with a reorientation at 15 s (§6.2)",
    ),
    (
        "replay",
        "a designed rate history replayed from replay.file",
    ),
    (
        "stabilized",
        "inertially stabilized dwell in one orientation",
    ),
];

/// The comment of every key, `section.key` → text (units included). A numeric key's text
/// holds its range as [`Bound::text`] words it (a test checks), and any range that depends on
/// other keys after it.
pub const KEY_DOCS: &[(&str, &str)] = &[
    (
        "study.calibrations",
        "calibrations to run, in order, each at most once: six_position, baseball_stitch, optimal_slew, improved_optimal_slew, replay, stabilized",
    ),
    ("study.missions", "missions to judge them by, each at most once: slewing, stabilized"),
    ("study.covectors", "miss covector forms: fixed_time (miss at the nominal impact time), ground_impact (carried to the ground); at least one when missions are listed"),
    (
        "calibration.duration_s",
        "length of each calibration (s), 0 < duration_s ≤ 1e6, with at least one and at most 1e6 position fixes (duration_s ≥ the fix interval 2π/(centrifuge.fixes_per_revolution · centrifuge.arm_rate_rad_s))",
    ),
    (
        "calibration.step_s",
        "largest integration step (s), 1e-5 ≤ step_s ≤ 10, and ≤ the fix interval",
    ),
    (
        "site.latitude_deg",
        "geodetic latitude of the centrifuge (deg), −90 ≤ latitude_deg ≤ 90",
    ),
    ("site.longitude_deg", "longitude (deg), −180 ≤ longitude_deg ≤ 180"),
    (
        "site.height_m",
        "height above the WGS-84 ellipsoid (m), −11000 ≤ height_m ≤ 1e5",
    ),
    ("centrifuge.arm_length_m", "arm radius r_a (m), 0.01 ≤ arm_length_m ≤ 100"),
    ("centrifuge.arm_rate_rad_s", "arm rate ω_c (rad/s), 0 < arm_rate_rad_s ≤ 10"),
    (
        "centrifuge.fixes_per_revolution",
        "position fixes per arm revolution, an integer 1 ≤ fixes_per_revolution ≤ 1000",
    ),
    (
        "centrifuge.fix_sigma_m",
        "1σ of each axis of a position fix (m), 1e-6 ≤ fix_sigma_m ≤ 100",
    ),
    (
        "noise.vrw_m_s_sqrt_s",
        "velocity random walk q_v (m/s/√s), 0 ≤ vrw_m_s_sqrt_s ≤ 1",
    ),
    (
        "noise.arw_rad_sqrt_s",
        "angle random walk q_a (rad/√s), 0 ≤ arw_rad_sqrt_s ≤ 0.1",
    ),
    ("prior.position_m", "initial 1σ of position (m), 1e-6 ≤ position_m ≤ 1000"),
    ("prior.velocity_m_s", "initial 1σ of velocity (m/s), 1e-6 ≤ velocity_m_s ≤ 100"),
    ("prior.attitude_rad", "initial 1σ of attitude (rad), 1e-9 ≤ attitude_rad ≤ 1"),
    (
        "prior.gyro_misalignment_rad",
        "initial 1σ of gyro misalignment (rad), 1e-9 ≤ gyro_misalignment_rad ≤ 0.1",
    ),
    (
        "prior.gyro_scale_factor",
        "initial 1σ of gyro scale factor (dimensionless), 1e-9 ≤ gyro_scale_factor ≤ 0.1",
    ),
    (
        "prior.gyro_bias_rad_s",
        "initial 1σ of gyro bias (rad/s), 1e-12 ≤ gyro_bias_rad_s ≤ 0.1",
    ),
    (
        "prior.gyro_nonorthogonality_rad",
        "initial 1σ of gyro non-orthogonality (rad), 1e-9 ≤ gyro_nonorthogonality_rad ≤ 0.1",
    ),
    (
        "prior.accel_misalignment_rad",
        "initial 1σ of accelerometer misalignment (rad), 1e-9 ≤ accel_misalignment_rad ≤ 0.1",
    ),
    (
        "prior.accel_scale_factor",
        "initial 1σ of accelerometer scale factor (dimensionless), 1e-9 ≤ accel_scale_factor ≤ 0.1",
    ),
    (
        "prior.accel_bias_m_s2",
        "initial 1σ of accelerometer bias (m/s²), 1e-9 ≤ accel_bias_m_s2 ≤ 10",
    ),
    (
        "prior.accel_nonorthogonality_rad",
        "initial 1σ of accelerometer non-orthogonality (rad), 1e-9 ≤ accel_nonorthogonality_rad ≤ 0.1",
    ),
    (
        "earth.mu_m3_s2",
        "gravitational parameter μ of the point-mass Earth (m³/s²), 1e12 ≤ mu_m3_s2 ≤ 1e16",
    ),
    ("earth.rate_rad_s", "Earth rate Ω_E (rad/s), 0 ≤ rate_rad_s ≤ 0.001"),
    (
        "six_position.switches",
        "\"ideal\" (known instantaneous jump, the thesis) or \"flown\" (gyro-sensed turn)",
    ),
    ("six_position.dwell_s", "time in each orientation (s), 0.01 ≤ dwell_s ≤ 1e6"),
    (
        "six_position.turn_s",
        "length of a flown turn at the start of a slot (s), 0.01 ≤ turn_s ≤ 1e6, and turn_s < dwell_s",
    ),
    (
        "six_position.orientations_rpy_deg",
        "each slot's C_P^L as [roll, pitch, yaw] (deg), C = Rz(yaw) Ry(pitch) Rx(roll); 1…1000 slots, −360 ≤ each value ≤ 360",
    ),
    (
        "baseball_stitch.rate_rad_s",
        "stitch rate ω (rad/s): C = C0 Rz(ωt) Rx(2ωt), 0 < |rate_rad_s| ≤ 20",
    ),
    (
        "baseball_stitch.initial_rpy_deg",
        "C0 relative to the site's NED at t = 0, [roll, pitch, yaw] (deg), −360 ≤ each value ≤ 360",
    ),
    (
        "stabilized.orientation_rpy_deg",
        "fixed C_P^L of the stabilized dwell, [roll, pitch, yaw] (deg), −360 ≤ each value ≤ 360",
    ),
    ("mission.launch_at_site", "launch from the calibration site [site]; false: from the launch_* keys"),
    ("mission.launch_latitude_deg", "geodetic latitude of the launch (deg), −90 ≤ launch_latitude_deg ≤ 90, used if launch_at_site = false"),
    ("mission.launch_longitude_deg", "longitude of the launch (deg), −180 ≤ launch_longitude_deg ≤ 180, used if launch_at_site = false"),
    ("mission.launch_height_m", "launch height above the ellipsoid (m), −11000 ≤ launch_height_m ≤ 1e5, used if launch_at_site = false"),
    ("mission.azimuth_deg", "launch azimuth from geodetic north (deg), −360 ≤ azimuth_deg ≤ 360"),
    ("mission.initial_speed_m_s", "speed at launch (m/s), 0 < initial_speed_m_s ≤ 10000"),
    ("mission.thrust_g", "specific force of the boost along the ECEF velocity (g = 9.80665 m/s²), 1 < thrust_g ≤ 100"),
    ("mission.burnout_altitude_m", "geodetic altitude where the thrust stops (m), −11000 ≤ burnout_altitude_m ≤ 1e6, and above the launch height"),
    ("mission.impact_altitude_m", "geodetic altitude of impact (m), −11000 ≤ impact_altitude_m ≤ 1e5, and at most the launch height"),
    ("mission.range_m", "requested WGS-84 geodesic ground range (m), 0 < range_m ≤ 2e7; the launch elevation is solved for it"),
    ("mission.range_tolerance_m", "accuracy of the range solve (m), 0 < range_tolerance_m ≤ 1"),
    ("mission.max_step_s", "largest step of the adaptive RK4 flight integration (s), 0.001 ≤ max_step_s ≤ 10"),
    ("mission.max_flight_time_s", "give up on a flight after this time (s), 0 < max_flight_time_s ≤ 1e6"),
    ("mission.slew_rate_rad_s", "baseball-stitch rate of the slewing mission (rad/s), 0 < |slew_rate_rad_s| ≤ 20"),
    ("mission.covector_step_s", "step of the backward covector sweep (s), 0.001 ≤ covector_step_s ≤ 1"),
    ("mission.covector_gauss_points", "Gauss–Legendre points per covector step, an integer 2 ≤ covector_gauss_points ≤ 16"),
    (
        "model.platform_frame",
        "\"platform\" (both triads misaligned from P: 33 states, the thesis) or \"accelerometer\" (P is the accelerometer triad: no accel misalignment, 30 states)",
    ),
    ("optimal_slew.criterion", "\"thesis\" (eq. 5.9, Σ_k |H P⁻ λ_k|²) or \"exact\" (the one-step drop of Σ_k λ_kᵀ P λ_k)"),
    ("optimal_slew.rate_limit_rad_s", "bound of each body-rate axis (rad/s), 0 < rate_limit_rad_s ≤ 20"),
    ("optimal_slew.levels", "candidate rate levels per axis, evenly spread over ±rate_limit_rad_s (an odd count includes 0; 1 is 0 alone), an integer 1 ≤ levels ≤ 15"),
    ("optimal_slew.design_covector", "covector form the slew is designed with: fixed_time or ground_impact, one listed in study.covectors"),
    ("improved_optimal_slew.reorient_at_s", "time of the reorientation (s), 0 < reorient_at_s ≤ 1e6, and reorient_at_s < calibration.duration_s"),
    ("improved_optimal_slew.rotation_deg", "rotation vector of the reorientation in platform axes (deg), [90, 0, 0] = Rx(+90°), −360 ≤ each value ≤ 360"),
    ("improved_optimal_slew.switches", "\"ideal\" (known jump) or \"flown\" (gyro-sensed turn over turn_s)"),
    ("improved_optimal_slew.turn_s", "length of a flown reorientation (s), 0.01 ≤ turn_s ≤ 1000"),
    ("replay.file", "rate file (time_s, omega_x_rad_s, omega_y_rad_s, omega_z_rad_s) for calibration replay, relative to the scenario"),
    ("replay.reorient", "apply [improved_optimal_slew]'s reorientation in the replay (true for an improved slew's file)"),
    ("sensor.rate_hz", "IMU sample rate of the truth simulator (Hz), settable apart from calibration.step_s; 1 ≤ rate_hz ≤ 1e5, and the sample interval ≤ the fix interval"),
    ("sensor.format", "what `simulate` writes: \"rates\" (gyro rad/s, accel m/s²) or \"increments\" (Δθ rad, Δv m/s per sample); `estimate` reads either"),
];

pub use crate::attitude::rpy_deg_to_matrix;

/// The static allowed range of a numeric scenario key: what [`Scenario::validate`] checks
/// and what the key's doc in [`KEY_DOCS`] says ([`Bound::text`], word for word). The bounds
/// are physically generous and keep the arithmetic finite (no square of a prior, noise or σ
/// overflows or underflows); ranges that depend on other keys are checked besides (and said
/// in the docs too).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// `section.key`.
    pub key: &'static str,
    pub min: f64,
    pub max: f64,
    /// `min < v` rather than `min ≤ v`.
    pub min_open: bool,
    /// The range applies to `|v|`.
    pub abs: bool,
    /// The key is a list (of lists) of numbers, and the range applies to each of them.
    pub each: bool,
}

const fn closed(key: &'static str, min: f64, max: f64) -> Bound {
    Bound {
        key,
        min,
        max,
        min_open: false,
        abs: false,
        each: false,
    }
}

const fn above(key: &'static str, min: f64, max: f64) -> Bound {
    Bound {
        min_open: true,
        ..closed(key, min, max)
    }
}

const fn abs_above(key: &'static str, min: f64, max: f64) -> Bound {
    Bound {
        abs: true,
        ..above(key, min, max)
    }
}

const fn each(key: &'static str, min: f64, max: f64) -> Bound {
    Bound {
        each: true,
        ..closed(key, min, max)
    }
}

/// Every numeric key's static range (a test checks that no numeric key is missing).
pub const BOUNDS: &[Bound] = &[
    above("calibration.duration_s", 0.0, 1e6),
    closed("calibration.step_s", 1e-5, 10.0),
    closed("site.latitude_deg", -90.0, 90.0),
    closed("site.longitude_deg", -180.0, 180.0),
    closed("site.height_m", -11_000.0, 1e5),
    closed("centrifuge.arm_length_m", 0.01, 100.0),
    above("centrifuge.arm_rate_rad_s", 0.0, 10.0),
    closed("centrifuge.fixes_per_revolution", 1.0, 1000.0),
    closed("centrifuge.fix_sigma_m", 1e-6, 100.0),
    closed("noise.vrw_m_s_sqrt_s", 0.0, 1.0),
    closed("noise.arw_rad_sqrt_s", 0.0, 0.1),
    closed("prior.position_m", 1e-6, 1000.0),
    closed("prior.velocity_m_s", 1e-6, 100.0),
    closed("prior.attitude_rad", 1e-9, 1.0),
    closed("prior.gyro_misalignment_rad", 1e-9, 0.1),
    closed("prior.gyro_scale_factor", 1e-9, 0.1),
    closed("prior.gyro_bias_rad_s", 1e-12, 0.1),
    closed("prior.gyro_nonorthogonality_rad", 1e-9, 0.1),
    closed("prior.accel_misalignment_rad", 1e-9, 0.1),
    closed("prior.accel_scale_factor", 1e-9, 0.1),
    closed("prior.accel_bias_m_s2", 1e-9, 10.0),
    closed("prior.accel_nonorthogonality_rad", 1e-9, 0.1),
    closed("earth.mu_m3_s2", 1e12, 1e16),
    closed("earth.rate_rad_s", 0.0, 1e-3),
    closed("six_position.dwell_s", 0.01, 1e6),
    closed("six_position.turn_s", 0.01, 1e6),
    each("six_position.orientations_rpy_deg", -360.0, 360.0),
    abs_above("baseball_stitch.rate_rad_s", 0.0, 20.0),
    each("baseball_stitch.initial_rpy_deg", -360.0, 360.0),
    each("stabilized.orientation_rpy_deg", -360.0, 360.0),
    closed("mission.launch_latitude_deg", -90.0, 90.0),
    closed("mission.launch_longitude_deg", -180.0, 180.0),
    closed("mission.launch_height_m", -11_000.0, 1e5),
    closed("mission.azimuth_deg", -360.0, 360.0),
    above("mission.initial_speed_m_s", 0.0, 1e4),
    above("mission.thrust_g", 1.0, 100.0),
    closed("mission.burnout_altitude_m", -11_000.0, 1e6),
    closed("mission.impact_altitude_m", -11_000.0, 1e5),
    above("mission.range_m", 0.0, 2e7),
    above("mission.range_tolerance_m", 0.0, 1.0),
    closed("mission.max_step_s", 1e-3, 10.0),
    above("mission.max_flight_time_s", 0.0, 1e6),
    abs_above("mission.slew_rate_rad_s", 0.0, 20.0),
    closed("mission.covector_step_s", 1e-3, 1.0),
    closed("mission.covector_gauss_points", 2.0, 16.0),
    above("optimal_slew.rate_limit_rad_s", 0.0, 20.0),
    closed("optimal_slew.levels", 1.0, 15.0),
    above("improved_optimal_slew.reorient_at_s", 0.0, 1e6),
    each("improved_optimal_slew.rotation_deg", -360.0, 360.0),
    closed("improved_optimal_slew.turn_s", 0.01, 1000.0),
    closed("sensor.rate_hz", 1.0, 1e5),
];

/// At most this many position fixes per calibration (the covariance history keeps every one).
pub const MAX_FIXES: f64 = 1e6;

/// A number as the bounds are written: plain from 0.001 to 99999, otherwise `1e-6`, `1e6`; a
/// negative sign as `−`.
fn bound_number(x: f64) -> String {
    let a = x.abs();
    let s = if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{a:e}")
    } else {
        format!("{a}")
    };
    if x < 0.0 {
        format!("−{s}")
    } else {
        s
    }
}

impl Bound {
    /// The range as the error and the key's doc say it, e.g. `1e-6 ≤ position_m ≤ 1000`,
    /// `0 < |rate_rad_s| ≤ 20`, `−360 ≤ each value ≤ 360`.
    pub fn text(&self) -> String {
        let name = if self.each {
            "each value"
        } else {
            self.key.rsplit('.').next().unwrap_or(self.key)
        };
        let name = if self.abs {
            format!("|{name}|")
        } else {
            name.to_string()
        };
        format!(
            "{} {} {name} ≤ {}",
            bound_number(self.min),
            if self.min_open { "<" } else { "≤" },
            bound_number(self.max)
        )
    }

    /// Whether `v` is in range (NaN and infinities never are).
    pub fn contains(&self, v: f64) -> bool {
        let x = if self.abs { v.abs() } else { v };
        v.is_finite()
            && (if self.min_open {
                x > self.min
            } else {
                x >= self.min
            })
            && x <= self.max
    }
}

/// Every number of a TOML value with its key: the value itself, or each element of a (nested)
/// list as `key[i]`.
fn numbers_of(v: &toml::Value, key: String, out: &mut Vec<(String, f64)>) {
    match v {
        toml::Value::Float(x) => out.push((key, *x)),
        toml::Value::Integer(i) => out.push((key, *i as f64)),
        toml::Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                numbers_of(e, format!("{key}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// A value for a message: at most 10 significant digits, exponent form when very large or
/// small (see [`crate::recorded::short_number`]).
fn show(x: f64) -> String {
    crate::recorded::short_number(x)
}

struct Check<'a> {
    key: &'a str,
}

impl Check<'_> {
    fn err(&self, value: impl ToString, allowed: &str) -> ScenarioError {
        ScenarioError::Range {
            key: self.key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}

/// ` (line L, column C)` of a TOML error, where it has a position.
fn line_col(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return String::new();
    };
    let before = &text[..span.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!(" (line {line}, column {col})")
}

impl Scenario {
    /// Parse and validate a scenario from TOML text; missing keys take the defaults.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            ScenarioError::Parse {
                key: if key == "." {
                    "(top level)".into()
                } else {
                    key
                },
                message: format!(
                    "{}{}",
                    inner.message().trim().replace('\n', "; "),
                    line_col(text, &inner)
                ),
            }
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// The scenario as TOML (no comments).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Check every value against its allowed range: the static ranges of [`BOUNDS`], then the
    /// ranges that depend on other keys.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let value = toml::Value::try_from(self).expect("a scenario always serializes");
        for b in BOUNDS {
            let (section, key) = b.key.split_once('.').expect("section.key");
            let Some(v) = value.get(section).and_then(|s| s.get(key)) else {
                continue;
            };
            let mut nums = Vec::new();
            numbers_of(v, b.key.to_string(), &mut nums);
            for (k, x) in nums {
                if !b.contains(x) {
                    return Err(Check { key: &k }.err(show(x), &b.text()));
                }
            }
        }
        self.validate_dependent()?;
        self.validate_mission()?;
        self.validate_slews()?;
        let names: Vec<&str> = CALIBRATIONS.iter().map(|c| c.0).collect();
        if self.study.calibrations.is_empty() {
            return Err(Check {
                key: "study.calibrations",
            }
            .err("[]", &format!("a non-empty list of {}", names.join(", "))));
        }
        for (i, cal) in self.study.calibrations.iter().enumerate() {
            let key = format!("study.calibrations[{i}]");
            if !names.contains(&cal.as_str()) {
                return Err(Check { key: &key }.err(
                    format!("\"{cal}\""),
                    &format!("one of {}", names.join(", ")),
                ));
            }
            if self.study.calibrations[..i].contains(cal) {
                return Err(
                    Check { key: &key }.err(format!("\"{cal}\""), "each calibration at most once")
                );
            }
        }
        Ok(())
    }

    /// The calibration's ranges that depend on other keys: the step, the fixes, the sensor
    /// interval, the six-position turns and slots.
    fn validate_dependent(&self) -> Result<(), ScenarioError> {
        let c = &self.calibration;
        let f = &self.centrifuge;
        let fix_interval_s =
            std::f64::consts::TAU / (f.fixes_per_revolution as f64 * f.arm_rate_rad_s);
        let interval_text = format!(
            "the fix interval 2π/(centrifuge.fixes_per_revolution · centrifuge.arm_rate_rad_s) \
             = 2π/({} · {} rad/s) = {} s",
            f.fixes_per_revolution,
            show(f.arm_rate_rad_s),
            show(fix_interval_s)
        );
        // The fixture's fixes are at k·interval, k ≥ 1, up to duration_s + 1e-9.
        if fix_interval_s > c.duration_s + 1e-9 {
            return Err(ScenarioError::Keys {
                keys: vec![
                    "calibration.duration_s".into(),
                    "centrifuge.arm_rate_rad_s".into(),
                    "centrifuge.fixes_per_revolution".into(),
                ],
                message: format!(
                    "no position fix within the calibration: {interval_text} is longer than \
                     calibration.duration_s = {} s; allowed: a fix interval ≤ duration_s \
                     (at least one fix)",
                    show(c.duration_s)
                ),
            });
        }
        let fixes = (c.duration_s / fix_interval_s).floor();
        if fixes > MAX_FIXES {
            return Err(ScenarioError::Keys {
                keys: vec![
                    "calibration.duration_s".into(),
                    "centrifuge.arm_rate_rad_s".into(),
                    "centrifuge.fixes_per_revolution".into(),
                ],
                message: format!(
                    "{} position fixes (calibration.duration_s = {} s over {interval_text}); \
                     allowed: at most {MAX_FIXES:e}",
                    show(fixes),
                    show(c.duration_s)
                ),
            });
        }
        if c.step_s > fix_interval_s {
            return Err(Check {
                key: "calibration.step_s",
            }
            .err(show(c.step_s), &format!("step_s ≤ {interval_text}")));
        }
        if 1.0 / self.sensor.rate_hz > fix_interval_s {
            return Err(Check {
                key: "sensor.rate_hz",
            }
            .err(
                show(self.sensor.rate_hz),
                &format!("a sample interval 1/rate_hz ≤ {interval_text}"),
            ));
        }
        let sp = &self.six_position;
        if sp.turn_s >= sp.dwell_s {
            return Err(Check {
                key: "six_position.turn_s",
            }
            .err(
                show(sp.turn_s),
                &format!("turn_s < dwell_s = {} s", show(sp.dwell_s)),
            ));
        }
        if sp.orientations_rpy_deg.is_empty() || sp.orientations_rpy_deg.len() > 1000 {
            return Err(Check {
                key: "six_position.orientations_rpy_deg",
            }
            .err(
                format!("a list of {}", sp.orientations_rpy_deg.len()),
                "1…1000 [roll, pitch, yaw] triples",
            ));
        }
        Ok(())
    }

    fn validate_mission(&self) -> Result<(), ScenarioError> {
        let m = &self.mission;
        let ck = |key: &'static str| Check { key };
        let launch_h = self.launch_site().height_m;
        if m.impact_altitude_m > launch_h {
            return Err(ck("mission.impact_altitude_m").err(
                show(m.impact_altitude_m),
                &format!("impact_altitude_m ≤ the launch height {} m", show(launch_h)),
            ));
        }
        if m.burnout_altitude_m <= launch_h {
            return Err(ck("mission.burnout_altitude_m").err(
                show(m.burnout_altitude_m),
                &format!(
                    "burnout_altitude_m > the launch height {} m",
                    show(launch_h)
                ),
            ));
        }
        let names: Vec<&str> = MISSIONS.iter().map(|c| c.0).collect();
        for (i, name) in self.study.missions.iter().enumerate() {
            let key = format!("study.missions[{i}]");
            if !names.contains(&name.as_str()) {
                return Err(Check { key: &key }.err(
                    format!("\"{name}\""),
                    &format!("one of {}", names.join(", ")),
                ));
            }
            if self.study.missions[..i].contains(name) {
                return Err(
                    Check { key: &key }.err(format!("\"{name}\""), "each mission at most once")
                );
            }
        }
        for (i, form) in self.study.covectors.iter().enumerate() {
            if self.study.covectors[..i].contains(form) {
                return Err(Check {
                    key: &format!("study.covectors[{i}]"),
                }
                .err(form.as_str(), "each form at most once"));
            }
        }
        if !self.study.missions.is_empty() && self.study.covectors.is_empty() {
            return Err(ck("study.covectors").err(
                "[]",
                "at least one of fixed_time, ground_impact when missions are listed",
            ));
        }
        Ok(())
    }

    fn validate_slews(&self) -> Result<(), ScenarioError> {
        let o = &self.optimal_slew;
        let r = &self.improved_optimal_slew;
        if r.reorient_at_s >= self.calibration.duration_s {
            return Err(Check {
                key: "improved_optimal_slew.reorient_at_s",
            }
            .err(
                show(r.reorient_at_s),
                &format!(
                    "reorient_at_s < calibration.duration_s = {} s",
                    show(self.calibration.duration_s)
                ),
            ));
        }
        for (i, cal) in self.study.calibrations.iter().enumerate() {
            let key = format!("study.calibrations[{i}]");
            if Self::is_designed(cal) && self.study.missions.is_empty() {
                return Err(Check { key: &key }.err(
                    format!("\"{cal}\""),
                    "a designed slew needs at least one mission in study.missions",
                ));
            }
            if Self::is_designed(cal) && !self.study.covectors.contains(&o.design_covector) {
                return Err(Check {
                    key: "optimal_slew.design_covector",
                }
                .err(
                    o.design_covector.as_str(),
                    "one of the forms listed in study.covectors",
                ));
            }
            if cal == "replay" && self.replay.file.is_empty() && self.replay_rates.is_none() {
                return Err(Check { key: "replay.file" }.err(
                    "\"\"",
                    "the path of a rate file when study.calibrations lists replay",
                ));
            }
        }
        Ok(())
    }

    /// The launch site of the mission.
    pub fn launch_site(&self) -> Geodetic {
        let m = &self.mission;
        if m.launch_at_site {
            let s = &self.site;
            Geodetic::from_degrees(s.latitude_deg, s.longitude_deg, s.height_m)
        } else {
            Geodetic::from_degrees(
                m.launch_latitude_deg,
                m.launch_longitude_deg,
                m.launch_height_m,
            )
        }
    }

    /// The vehicle and launch of the mission.
    pub fn flight_spec(&self) -> FlightSpec {
        let m = &self.mission;
        FlightSpec {
            launch: self.launch_site(),
            azimuth_deg: m.azimuth_deg,
            initial_speed_m_s: m.initial_speed_m_s,
            thrust_g: m.thrust_g,
            burnout_altitude_m: m.burnout_altitude_m,
            impact_altitude_m: m.impact_altitude_m,
            step_s: m.max_step_s,
            max_time_s: m.max_flight_time_s,
        }
    }

    /// The platform of a named mission.
    pub fn mission_platform(&self, name: &str) -> Option<MissionPlatform> {
        match name {
            "slewing" => Some(MissionPlatform::Slewing {
                rate_rad_s: self.mission.slew_rate_rad_s,
            }),
            "stabilized" => Some(MissionPlatform::Stabilized),
            _ => None,
        }
    }

    pub fn covector_config(&self) -> CovectorConfig {
        CovectorConfig {
            step_s: self.mission.covector_step_s,
            gauss_points: self.mission.covector_gauss_points as usize,
        }
    }

    /// The default scenario as TOML with a comment on every key.
    pub fn commented_default() -> String {
        Self::default().commented()
    }

    /// The scenario reference as a Markdown table: key, default, meaning (for the README).
    pub fn reference_markdown() -> String {
        let value = toml::Value::try_from(Self::default()).expect("a scenario always serializes");
        let mut out = String::from("| key | default | meaning |\n|---|---|---|\n");
        for (section, body) in value.as_table().expect("scenario is a table") {
            for (key, v) in body.as_table().expect("sections are tables") {
                let full = format!("{section}.{key}");
                let doc = KEY_DOCS
                    .iter()
                    .find(|(k, _)| *k == full)
                    .map(|(_, d)| d.replace('|', "\\|"))
                    .unwrap_or_else(|| "(undocumented)".into());
                out.push_str(&format!("| `{full}` | `{v}` | {doc} |\n"));
            }
        }
        out
    }

    /// This scenario as TOML with a comment on every key.
    pub fn commented(&self) -> String {
        let value = toml::Value::try_from(self).expect("a scenario always serializes");
        let mut out = String::from(
            "# slewcal scenario. Every key is optional; a missing key takes the value shown here\n\
             # (the thesis defaults, Becker 2005 and MODEL.md). Units are in the key names.\n",
        );
        let table = value.as_table().expect("scenario is a table");
        for (section, body) in table {
            out.push_str(&format!("\n[{section}]\n"));
            for (key, v) in body.as_table().expect("sections are tables") {
                let doc = KEY_DOCS
                    .iter()
                    .find(|(k, _)| *k == format!("{section}.{key}"))
                    .map(|(_, d)| *d)
                    .unwrap_or("(undocumented)");
                out.push_str(&format!("# {doc}\n{key} = {v}\n"));
            }
        }
        out
    }

    /// The physical system: Earth, centrifuge, error model, process noise.
    pub fn system(&self) -> System {
        let s = &self.site;
        let f = &self.centrifuge;
        let site = Geodetic::from_degrees(s.latitude_deg, s.longitude_deg, s.height_m);
        System {
            earth: Earth {
                mu_m3_s2: self.earth.mu_m3_s2,
                omega_e_rad_s: self.earth.rate_rad_s,
            },
            fixture: Box::new(Centrifuge::new(
                site,
                f.arm_length_m,
                f.arm_rate_rad_s,
                f.fixes_per_revolution,
                f.fix_sigma_m,
            )),
            model: ErrorModel::thesis_in_frame(&self.prior, self.model.platform_frame),
            noise: ProcessNoise {
                vrw_m_s_sqrt_s: self.noise.vrw_m_s_sqrt_s,
                arw_rad_sqrt_s: self.noise.arw_rad_sqrt_s,
            },
        }
    }

    pub fn filter_config(&self) -> FilterConfig {
        FilterConfig {
            duration_s: self.calibration.duration_s,
            step_s: self.calibration.step_s,
        }
    }

    /// The attitude profile of a named calibration, on `system`'s fixture. Since I = E at
    /// t = 0, the site's NED frame in I at t = 0 is `C_L^E`.
    pub fn profile(&self, name: &str, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        let c_l_to_i = system.fixture.c_ned_to_ecef();
        match name {
            "six_position" => {
                let sp = &self.six_position;
                let o: Vec<Matrix3<f64>> = sp
                    .orientations_rpy_deg
                    .iter()
                    .map(rpy_deg_to_matrix)
                    .collect();
                Some(Box::new(SixPosition::new(
                    &c_l_to_i,
                    &o,
                    sp.dwell_s,
                    sp.switches,
                    sp.turn_s,
                )))
            }
            "baseball_stitch" => Some(Box::new(self.baseball_stitch_profile(system))),
            "stabilized" => Some(Box::new(Stabilized {
                c_p_to_i: c_l_to_i * rpy_deg_to_matrix(&self.stabilized.orientation_rpy_deg),
            })),
            "replay" => {
                let rates = self.replay_rates.as_ref()?;
                let reorient = self.replay.reorient.then(|| self.reorientation());
                Some(Box::new(RateHistory::from_rows(c_l_to_i, rates, reorient)?))
            }
            _ => None,
        }
    }

    /// Whether a calibration is designed for a mission (one run per mission).
    pub fn is_designed(name: &str) -> bool {
        matches!(name, "optimal_slew" | "improved_optimal_slew")
    }

    /// The improved slew's reorientation.
    pub fn reorientation(&self) -> Reorientation {
        let r = &self.improved_optimal_slew;
        Reorientation {
            t_s: r.reorient_at_s,
            rotation_p: nalgebra::Vector3::from(r.rotation_deg.map(f64::to_radians)),
            kind: r.switches,
            turn_s: r.turn_s,
        }
    }

    /// The scenario's baseball stitch: `C₀ = C_L^I · rpy(baseball_stitch.initial_rpy_deg)`.
    pub fn baseball_stitch_profile(&self, system: &System) -> BaseballStitch {
        BaseballStitch {
            c0_p_to_i: system.fixture.c_ned_to_ecef()
                * rpy_deg_to_matrix(&self.baseball_stitch.initial_rpy_deg),
            rate_rad_s: self.baseball_stitch.rate_rad_s,
        }
    }

    /// The profile of a designed calibration, greedy against `covectors` (the mission's
    /// downrange and crossrange covectors, full state vectors).
    pub fn designed_profile(
        &self,
        name: &str,
        system: &System,
        covectors: Vec<nalgebra::DVector<f64>>,
    ) -> Option<DesignedSlew> {
        let o = &self.optimal_slew;
        let reorient = match name {
            "optimal_slew" => None,
            "improved_optimal_slew" => Some(self.reorientation()),
            _ => return None,
        };
        Some(DesignedSlew::new(
            system.fixture.c_ned_to_ecef(),
            Greedy {
                criterion: o.criterion,
                covectors,
                limit_rad_s: o.rate_limit_rad_s,
                levels: o.levels as usize,
            },
            reorient,
            self.calibration.step_s,
        ))
    }

    /// The switch kind a calibration uses, where it has switches.
    pub fn switches(&self, name: &str) -> Option<SwitchKind> {
        match name {
            "six_position" => Some(self.six_position.switches),
            "improved_optimal_slew" => Some(self.improved_optimal_slew.switches),
            "replay" if self.replay.reorient => Some(self.improved_optimal_slew.switches),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_commented_toml() {
        let text = Scenario::commented_default();
        assert!(!text.contains("(undocumented)"), "{text}");
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), Scenario::default());
        assert_eq!(Scenario::from_toml_str("").unwrap(), Scenario::default());
    }

    #[test]
    fn every_key_is_documented_once() {
        let value = toml::Value::try_from(Scenario::default()).unwrap();
        let mut keys = Vec::new();
        for (s, body) in value.as_table().unwrap() {
            for k in body.as_table().unwrap().keys() {
                keys.push(format!("{s}.{k}"));
            }
        }
        let docs: Vec<&str> = KEY_DOCS.iter().map(|d| d.0).collect();
        assert_eq!(keys.len(), docs.len());
        for k in &keys {
            assert!(docs.contains(&k.as_str()), "{k} has no doc");
        }
    }

    fn err(text: &str) -> ScenarioError {
        Scenario::from_toml_str(text).unwrap_err()
    }

    /// Every key whose value holds numbers, with whether they are integers.
    fn numeric_keys() -> Vec<(String, bool)> {
        let value = toml::Value::try_from(Scenario::default()).unwrap();
        let mut keys = Vec::new();
        for (s, body) in value.as_table().unwrap() {
            for (k, v) in body.as_table().unwrap() {
                let mut nums = Vec::new();
                numbers_of(v, String::new(), &mut nums);
                if !nums.is_empty() {
                    let int = matches!(v, toml::Value::Integer(_));
                    keys.push((format!("{s}.{k}"), int));
                }
            }
        }
        keys
    }

    #[test]
    fn every_numeric_key_has_one_bound_and_its_doc_states_it() {
        let keys = numeric_keys();
        for (k, _) in &keys {
            let bounds: Vec<&Bound> = BOUNDS.iter().filter(|b| b.key == k).collect();
            assert_eq!(bounds.len(), 1, "{k}: {} bounds", bounds.len());
            let doc = KEY_DOCS.iter().find(|d| d.0 == k).unwrap().1;
            let text = bounds[0].text();
            assert!(
                doc.contains(&text),
                "{k}: the doc `{doc}` does not say `{text}`"
            );
        }
        for b in BOUNDS {
            assert!(
                keys.iter().any(|(k, _)| k == b.key),
                "{} is not a numeric key",
                b.key
            );
            assert!(
                b.min < b.max && b.min.is_finite() && b.max.is_finite(),
                "{}",
                b.key
            );
        }
        assert_eq!(
            Bound::text(&BOUNDS[0]),
            "0 < duration_s ≤ 1e6",
            "the form the docs use"
        );
    }

    #[test]
    fn list_docs_name_every_allowed_name() {
        let doc = |k: &str| KEY_DOCS.iter().find(|d| d.0 == k).unwrap().1;
        for (name, _) in CALIBRATIONS {
            assert!(doc("study.calibrations").contains(name), "{name}");
        }
        for (name, _) in MISSIONS {
            assert!(doc("study.missions").contains(name), "{name}");
        }
    }

    /// The default with one number replaced (the first of a list), validated.
    fn with_value(key: &str, int: bool, x: f64) -> Result<(), ScenarioError> {
        let mut value = toml::Value::try_from(Scenario::default()).unwrap();
        let (s, k) = key.split_once('.').unwrap();
        let mut slot = value.get_mut(s).unwrap().get_mut(k).unwrap();
        while let toml::Value::Array(a) = slot {
            slot = &mut a[0];
        }
        *slot = if int {
            toml::Value::Integer(x as i64)
        } else {
            toml::Value::Float(x)
        };
        let scenario: Scenario = value.try_into().unwrap();
        scenario.validate()
    }

    /// Just outside either end of every bound (and NaN, ±∞, ±1e300) is an error naming the
    /// key and the range; at both ends the bound itself holds (another, dependent check may
    /// still refuse the value, with a different range).
    #[test]
    fn every_bound_refuses_outside_and_holds_at_its_ends() {
        for (key, int) in numeric_keys() {
            let b = BOUNDS.iter().find(|b| b.key == key).unwrap();
            let step = |x: f64| {
                if int {
                    1.0
                } else {
                    (x.abs() * 1e-6).max(1e-300)
                }
            };
            let mut outside = vec![b.max + step(b.max), 1e300, -1e300];
            if !int {
                outside.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
            }
            outside.push(if b.min_open {
                b.min
            } else {
                b.min - step(b.min)
            });
            if b.abs {
                outside.push(-b.max - step(b.max));
            }
            let mut inside = vec![b.max];
            inside.push(if b.min_open {
                b.min + step(b.min)
            } else {
                b.min
            });
            if b.abs {
                inside.push(-b.max);
            }
            let text = b.text();
            for x in outside {
                if int && (x < 0.0 || x > u32::MAX as f64) {
                    continue; // not a u32: a parse error, tested apart
                }
                match with_value(&key, int, x) {
                    Err(ScenarioError::Range {
                        key: k, allowed, ..
                    }) => {
                        assert!(k.starts_with(&key), "{key} = {x}: named `{k}`");
                        assert_eq!(allowed, text, "{key} = {x}");
                    }
                    other => panic!("{key} = {x}: {other:?}"),
                }
            }
            for x in inside {
                if let Err(ScenarioError::Range {
                    key: k, allowed, ..
                }) = with_value(&key, int, x)
                {
                    assert!(
                        !(k.starts_with(&key) && allowed == text),
                        "{key} = {x} is inside its bound `{text}`"
                    );
                }
            }
        }
    }

    /// The cases: huge priors, noise and σ name the key and the range.
    #[test]
    fn huge_priors_noise_and_sigma_name_the_key_and_range() {
        for key in [
            "prior.position_m",
            "prior.accel_bias_m_s2",
            "prior.gyro_bias_rad_s",
            "noise.vrw_m_s_sqrt_s",
            "noise.arw_rad_sqrt_s",
            "centrifuge.fix_sigma_m",
        ] {
            let (s, k) = key.split_once('.').unwrap();
            let e = err(&format!("[{s}]\n{k} = 1e300\n"));
            let text = e.to_string();
            assert!(
                text.contains(&format!("`{key}` = 1e300 is out of range; allowed: "))
                    && text.contains(" ≤ "),
                "{text}"
            );
        }
    }

    #[test]
    fn a_scenario_without_fixes_names_the_keys_that_empty_it() {
        let e = err("[centrifuge]\narm_rate_rad_s = 0.01\n");
        let text = e.to_string();
        for k in [
            "calibration.duration_s",
            "centrifuge.arm_rate_rad_s",
            "centrifuge.fixes_per_revolution",
        ] {
            assert!(text.contains(k), "{text}");
        }
        assert!(text.contains("no position fix"), "{text}");
        // One fix exactly at the end is a fix.
        let interval = std::f64::consts::TAU / (6.0 * 2.6);
        Scenario::from_toml_str(&format!(
            "[calibration]\nduration_s = {interval}\nstep_s = 0.01\n[improved_optimal_slew]\nreorient_at_s = 0.2\n"
        ))
        .unwrap();
    }

    #[test]
    fn dependent_ranges_are_strict_where_the_docs_say_so() {
        // turn_s < dwell_s, not ≤.
        let e = err("[six_position]\nturn_s = 5.0\n");
        assert!(e.to_string().contains("turn_s < dwell_s"), "{e}");
        Scenario::from_toml_str("[six_position]\nturn_s = 4.99\n").unwrap();
        // reorient_at_s < duration_s.
        let e = err("[improved_optimal_slew]\nreorient_at_s = 30.0\n");
        assert!(
            e.to_string()
                .contains("improved_optimal_slew.reorient_at_s"),
            "{e}"
        );
        // Even levels are accepted, as the doc says.
        Scenario::from_toml_str("[optimal_slew]\nlevels = 4\n").unwrap();
    }

    #[test]
    fn bad_values_name_their_key() {
        let e = err("[centrifuge]\narm_rate_rad_s = 0.0\n");
        assert!(
            matches!(&e, ScenarioError::Range { key, .. } if key == "centrifuge.arm_rate_rad_s"),
            "{e}"
        );
        let e = err("[centrifuge]\nfix_sigma_m = -1.0\n");
        assert!(e.to_string().contains("centrifuge.fix_sigma_m"), "{e}");
        let e = err("[prior]\ngyro_bias_rad_s = nan\n");
        assert!(e.to_string().contains("prior.gyro_bias_rad_s"), "{e}");
        let e = err("[noise]\nvrw_m_s_sqrt_s = inf\n");
        assert!(e.to_string().contains("noise.vrw_m_s_sqrt_s"), "{e}");
        let e = err("[calibration]\nstep_s = 0.5\n");
        assert!(
            e.to_string().contains("calibration.step_s") && e.to_string().contains("fix interval"),
            "{e}"
        );
        let e = err("[centrifuge]\narm_lenght_m = 3.0\n");
        assert!(
            matches!(&e, ScenarioError::Parse { key, message } if key.contains("centrifuge") && message.contains("arm_lenght_m")),
            "{e}"
        );
        let e = err("[centrifuge]\narm_length_m = \"ten\"\n");
        assert!(e.to_string().contains("centrifuge.arm_length_m"), "{e}");
        let e = err("[study]\ncalibrations = [\"six_position\", \"spin\"]\n");
        assert!(e.to_string().contains("study.calibrations[1]"), "{e}");
        let e = err("[six_position]\nswitches = \"magic\"\n");
        assert!(e.to_string().contains("six_position.switches"), "{e}");
        let e = err("[surprise]\nx = 1\n");
        assert!(e.to_string().contains("surprise"), "{e}");
    }
}
