//! What the engines run on, built from a scenario: the physical system ([`Scenario::system`]:
//! Earth, fixture, error model of MODEL.md with its priors, process noise), the filter's grid,
//! the simulator's sampling, the mission's launch and flight, and the calibrations' profiles,
//! designers and switches through the catalogue ([`super::calibrations`]).

use super::{
    calibration, calibrations, fixture_kind, mission_kind, PlatformFrame, Scenario, ScenarioError,
};
use crate::design::{DesignedSlew, Designer};
use crate::filter::{FilterConfig, System};
use crate::maneuver::{AttitudeProfile, BaseballStitch, SwitchKind};
use crate::mission::{CovectorConfig, FlightSpec, MissionPlatform};
use crate::model::dynamics::ProcessNoise;
use crate::model::earth::{Earth, Geodetic, GravitySurvey, SiteGravity};
use crate::model::instrument::{term, ErrorModel, NavPrior};
use crate::scenario::sections::AttitudePriorFrame;

impl Scenario {
    /// The terms of the model, in order: `model.terms`, less `accel_misalignment` when the
    /// accelerometer triad is the platform frame.
    pub fn model_terms(&self) -> Vec<String> {
        self.model
            .terms
            .iter()
            .filter(|t| {
                !(self.model.platform_frame == PlatformFrame::Accelerometer
                    && t.as_str() == "accel_misalignment")
            })
            .cloned()
            .collect()
    }

    /// The error model: `model.terms` (see [`Scenario::model_terms`]) with the priors of
    /// `[prior]`.
    pub fn error_model(&self) -> Result<ErrorModel, ScenarioError> {
        let nav: Vec<[f64; 3]> = NavPrior::DECLS
            .iter()
            .map(|d| {
                let v = self.prior.sigma(d, 3);
                [v[0], v[1], v[2]]
            })
            .collect();
        let nav_prior = NavPrior {
            position_m: nav[0],
            velocity_m_s: nav[1],
            attitude_rad: nav[2],
            attitude_axes_e: match self.model.attitude_prior_frame {
                AttitudePriorFrame::Earth => None,
                AttitudePriorFrame::Site => Some(self.site_geodetic().c_ned_to_ecef()),
            },
        };
        let mut terms = Vec::new();
        for (i, name) in self.model_terms().iter().enumerate() {
            let t = term(name).ok_or_else(|| {
                ScenarioError::range(
                    format!("model.terms[{i}]"),
                    format!("\"{name}\""),
                    "a catalogued term",
                )
            })?;
            let sigma = self.prior.sigma(&t.prior(), t.dim());
            terms.push((t, sigma));
        }
        ErrorModel::new(nav_prior, terms).map_err(|e| ScenarioError::Parse {
            key: "model.terms".into(),
            message: e.to_string(),
        })
    }

    /// The calibration site.
    pub fn site_geodetic(&self) -> Geodetic {
        let s = &self.site;
        Geodetic::from_degrees(s.latitude_deg, s.longitude_deg, s.height_m)
    }

    /// The Earth of `[earth]`: its gravity model, μ and rate, without the site's survey (what
    /// the mission flies: the survey holds at the site, not along the flight).
    pub fn earth_model(&self) -> Earth {
        Earth {
            mu_m3_s2: self.earth.mu_m3_s2,
            omega_e_rad_s: self.earth.rate_rad_s,
            gravity: self.earth.gravity,
            survey_correction_e: nalgebra::Vector3::zeros(),
        }
    }

    /// What `[site]` says of the site's gravity: `site.gravity_m_s2` and
    /// `site.vertical_deflection_arcsec`.
    pub fn gravity_survey(&self) -> GravitySurvey {
        let [xi, eta] = self.site.vertical_deflection_arcsec;
        let arcsec = std::f64::consts::PI / (180.0 * 3600.0);
        GravitySurvey {
            magnitude_m_s2: self.site.gravity_m_s2,
            deflection_rad: [xi * arcsec, eta * arcsec],
        }
    }

    /// The Earth of the calibration: [`Scenario::earth_model`] with its gravity at the site
    /// set to the survey's ([`Earth::surveyed_at`]; unchanged where nothing is surveyed).
    pub fn earth(&self) -> Earth {
        let survey = self.gravity_survey();
        if survey == GravitySurvey::default() {
            return self.earth_model();
        }
        self.earth_model()
            .surveyed_at(&self.site_geodetic(), &survey)
    }

    /// The calibration's gravity at the site, beside WGS-84 normal gravity.
    pub fn site_gravity(&self) -> SiteGravity {
        SiteGravity::of(&self.earth(), &self.site_geodetic())
    }

    /// The physical system: Earth, fixture, error model, process noise. An invalid fixture
    /// kind or error model is an error (the rest of an unvalidated scenario is used as is).
    pub fn system(&self) -> Result<System, ScenarioError> {
        let kind = fixture_kind(&self.fixture.kind).ok_or_else(|| {
            ScenarioError::range(
                "fixture.kind",
                format!("\"{}\"", self.fixture.kind),
                "a catalogued fixture",
            )
        })?;
        Ok(System {
            earth: self.earth(),
            fixture: kind.build(self),
            model: self.error_model()?,
            noise: ProcessNoise {
                vrw_m_s_sqrt_s: self.noise.vrw_m_s_sqrt_s,
                arw_rad_sqrt_s: self.noise.arw_rad_sqrt_s,
            },
        })
    }

    /// How an estimate from recorded data on the scenario's fixture makes zero-velocity
    /// updates ([`super::fixture::FixtureKind::zupt_spec`]).
    pub fn zupt_spec(&self) -> Option<crate::sim::static_intervals::ZuptSpec> {
        fixture_kind(&self.fixture.kind)?.zupt_spec(self)
    }

    pub fn filter_config(&self) -> FilterConfig {
        FilterConfig {
            duration_s: self.calibration.duration_s,
            step_s: self.calibration.step_s,
            consider_attitude_e: None,
        }
    }

    /// How the truth simulator samples (`[sensor]`), with noise.
    pub fn sim_options(&self) -> crate::sim::sensor::SimOptions {
        crate::sim::sensor::SimOptions {
            rate_hz: self.sensor.rate_hz,
            format: self.sensor.format,
            noise: true,
            instrument: self.instrument_noise(),
        }
    }

    /// The readings' correlated noise and quantization (`[noise]`), for the truth simulator.
    pub fn instrument_noise(&self) -> crate::sim::instrument_noise::InstrumentNoise {
        use crate::sim::instrument_noise::{InstrumentNoise, TriadNoise};
        let n = &self.noise;
        InstrumentNoise {
            gyro: TriadNoise {
                bias_instability: n.gyro_bias_instability_rad_s,
                correlation_time_s: n.gyro_bias_correlation_time_s,
                random_walk: n.gyro_rate_random_walk_rad_s_sqrt_s,
                lsb: n.gyro_quantization_rad,
            },
            accel: TriadNoise {
                bias_instability: n.accel_bias_instability_m_s2,
                correlation_time_s: n.accel_bias_correlation_time_s,
                random_walk: n.accel_random_walk_m_s2_sqrt_s,
                lsb: n.accel_quantization_m_s,
            },
        }
    }

    /// The launch site of the mission.
    pub fn launch_site(&self) -> Geodetic {
        let m = &self.mission;
        if m.launch_at_site {
            self.site_geodetic()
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
        mission_kind(name).map(|m| m.platform(self))
    }

    pub fn covector_config(&self) -> CovectorConfig {
        CovectorConfig {
            step_s: self.mission.covector_step_s,
            gauss_points: self.mission.covector_gauss_points as usize,
        }
    }

    /// The attitude profile of a named calibration fixed in advance, on `system`'s fixture
    /// (`None` for an unknown name, a designed slew or a replay without rates).
    pub fn profile(&self, name: &str, system: &System) -> Option<Box<dyn AttitudeProfile>> {
        calibration(name)?.profile(self, system)
    }

    /// Whether a calibration is designed for a mission (one run per mission).
    pub fn is_designed(name: &str) -> bool {
        calibration(name).is_some_and(|c| c.designed())
    }

    /// Whether a designed calibration is designed once for every mission together (the
    /// optimized slew with `design_for = "joint"`).
    pub fn designs_jointly(&self, name: &str) -> bool {
        calibration(name).is_some_and(|c| c.designed() && c.designs_jointly(self))
    }

    /// The scenario's baseball stitch: `C₀ = C_S^I · rpy(baseball_stitch.initial_rpy_deg)`.
    pub fn baseball_stitch_profile(&self, system: &System) -> BaseballStitch {
        calibrations::BaseballStitchKind::stitch(self, system)
    }

    /// The designer of a designed calibration, for the mission whose downrange and crossrange
    /// covectors (full state vectors) are `covectors`.
    pub fn designer(
        &self,
        name: &str,
        system: &System,
        covectors: Vec<nalgebra::DVector<f64>>,
    ) -> Option<Box<dyn Designer>> {
        calibration(name)?.designer(self, system, covectors)
    }

    /// The designer of a calibration designed for every one of `missions` together (where
    /// [`Scenario::designs_jointly`]).
    pub fn joint_designer(
        &self,
        name: &str,
        system: &System,
        missions: Vec<crate::design::optimized::DesignMission>,
    ) -> Option<Box<dyn Designer>> {
        calibration(name)?.joint_designer(self, system, missions)
    }

    /// The greedy slew of a designed calibration (its designer as the concrete type, with its
    /// scores; [`Scenario::designer`] is the general form).
    pub fn designed_profile(
        &self,
        name: &str,
        system: &System,
        covectors: Vec<nalgebra::DVector<f64>>,
    ) -> Option<DesignedSlew> {
        let kind = calibration(name).filter(|c| c.designed())?;
        Some(calibrations::greedy_slew(
            self,
            system,
            covectors,
            kind.reorientation(self),
        ))
    }

    /// The switch kind a calibration uses, where it has switches.
    pub fn switches(&self, name: &str) -> Option<SwitchKind> {
        calibration(name)?.switches(self)
    }
}
