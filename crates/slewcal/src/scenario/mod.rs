//! The scenario: every value of MODEL.md in one TOML file, with the unit in each key, the
//! thesis defaults built in, and validation that names the key, the value and the allowed
//! range.
//!
//! * Each key's doc, default and range stand in one declaration beside its field
//!   ([`key`], the [`crate::section!`] macro): the general sections in [`sections`], the
//!   fixture's in [`fixture`], each calibration's with its kind in [`calibrations`]; the
//!   `[prior]` keys are declared by the model's blocks ([`prior`]).
//! * The catalogues map a name to its kind: [`calibrations::CALIBRATIONS`],
//!   [`missions::MISSIONS`], [`fixture::FIXTURES`], and the error terms'
//!   [`crate::model::instrument::catalogue`]; the rest of the code asks them.
//! * Parsing is strict: unknown keys, wrong types, NaN/inf and out-of-range values are errors
//!   ([`ScenarioError`]), never a silent default. A partial file is completed from the
//!   defaults, so a scenario need only hold what it changes. [`Scenario::commented_default`]
//!   renders the default scenario with a comment on every key (`slewcal scenario`),
//!   [`Scenario::reference_markdown`] the README's table.
//! * The scenario builds what the engines run on: [`Scenario::system`] (Earth, fixture, error
//!   model, noise), the calibrations' profiles and designed slews, the mission's flight.

pub mod calibrations;
pub mod file;
pub mod fixture;
pub mod key;
pub mod missions;
pub mod prior;
pub mod sections;

pub use calibrations::{
    calibration, calibration_names, BaseballStitchSection, CalibrationKind,
    ImprovedOptimalSlewSection, OptimalSlewSection, ReplaySection, SixPositionSection,
    StabilizedSection, CALIBRATIONS,
};
pub use file::IoCause;
pub use fixture::{fixture_kind, CentrifugeSection, FixtureKind, FixtureSection, FIXTURES};
pub use missions::{mission_kind, mission_names, MissionKind, MISSIONS};
pub use prior::{PriorSection, PriorValue};
pub use sections::{
    CalibrationSection, EarthSection, MissionSection, ModelSection, NoiseSection, PlatformFrame,
    SensorSection, SiteSection, StudySection,
};

pub use crate::maneuver::rpy_deg_to_matrix;

use crate::design::{DesignedSlew, Designer};
use crate::filter::{FilterConfig, System};
use crate::maneuver::{AttitudeProfile, BaseballStitch, Reorientation, SwitchKind};
use crate::mission::{CovectorConfig, FlightSpec, MissionPlatform};
use crate::model::dynamics::ProcessNoise;
use crate::model::earth::{Earth, Geodetic};
use crate::model::instrument::{catalogue, term, ErrorModel, NavPrior};
use key::{KeyDecl, Section};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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
    /// The scenario file could not be read ([`Scenario::from_file`]).
    #[error("cannot read scenario file {}", path.display())]
    ReadFile {
        path: PathBuf,
        #[source]
        source: IoCause,
    },
    /// The scenario file did not parse or validate; `source` names the key.
    #[error("invalid scenario {}", path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<ScenarioError>,
    },
    /// The file a key names (`replay.file`) could not be read from `path`.
    #[error("scenario key `{key}` = \"{value}\": cannot read {}", path.display())]
    ReadKeyFile {
        key: String,
        value: String,
        path: PathBuf,
        #[source]
        source: IoCause,
    },
    /// The rate file a key names (`replay.file`) was read from `path` but is not a rate file.
    #[error("scenario key `{key}` = \"{value}\": cannot use rate file {}", path.display())]
    RateFile {
        key: String,
        value: String,
        path: PathBuf,
        #[source]
        source: crate::sim::recorded::DataError,
    },
}

impl ScenarioError {
    /// A value out of its range.
    pub fn range(
        key: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> Self {
        ScenarioError::Range {
            key: key.into(),
            value: value.into(),
            allowed: allowed.into(),
        }
    }
}

/// A value for a message: at most 10 significant digits, exponent form when very large or
/// small (see [`crate::sim::recorded::short_number`]).
pub(crate) fn show(x: f64) -> String {
    crate::sim::recorded::short_number(x)
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub study: StudySection,
    pub calibration: CalibrationSection,
    pub fixture: FixtureSection,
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
    /// The rate history of the `replay` calibration, read from `replay.file` by
    /// [`Scenario::from_file`] (or [`Scenario::resolve_files`]); not part of the file.
    #[serde(skip)]
    pub replay_rates: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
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

/// The first number of a declared section out of its range, as an error.
fn check_section<S: Section>(section: &S) -> Result<(), ScenarioError> {
    match section.out_of_range() {
        Some((key, value, allowed)) => Err(ScenarioError::range(key, show(value), allowed)),
        None => Ok(()),
    }
}

/// Every declared section's name and keys, in the file's order (the prior's keys are the
/// model's; see [`prior`]).
fn declared_sections() -> Vec<(&'static str, &'static [KeyDecl])> {
    vec![
        (StudySection::NAME, StudySection::keys()),
        (CalibrationSection::NAME, CalibrationSection::keys()),
        (FixtureSection::NAME, FixtureSection::keys()),
        (SiteSection::NAME, SiteSection::keys()),
        (CentrifugeSection::NAME, CentrifugeSection::keys()),
        (NoiseSection::NAME, NoiseSection::keys()),
        (EarthSection::NAME, EarthSection::keys()),
        (SixPositionSection::NAME, SixPositionSection::keys()),
        (BaseballStitchSection::NAME, BaseballStitchSection::keys()),
        (StabilizedSection::NAME, StabilizedSection::keys()),
        (MissionSection::NAME, MissionSection::keys()),
        (ModelSection::NAME, ModelSection::keys()),
        (OptimalSlewSection::NAME, OptimalSlewSection::keys()),
        (
            ImprovedOptimalSlewSection::NAME,
            ImprovedOptimalSlewSection::keys(),
        ),
        (ReplaySection::NAME, ReplaySection::keys()),
        (SensorSection::NAME, SensorSection::keys()),
    ]
}

/// A doc with the catalogues' names put in for `{calibrations}`, `{missions}`, `{terms}`,
/// `{fixtures}`.
fn with_names(doc: &str) -> String {
    let terms: Vec<String> = catalogue().iter().map(|t| t.block_name()).collect();
    let fixtures: Vec<&str> = FIXTURES.iter().map(|f| f.name()).collect();
    doc.replace("{calibrations}", &calibration_names().join(", "))
        .replace("{missions}", &mission_names().join(", "))
        .replace("{terms}", &terms.join(", "))
        .replace("{fixtures}", &fixtures.join(", "))
}

/// Names in a list key that are unknown or repeated, as an error naming the entry.
fn check_names(
    key: &str,
    names: &[String],
    known: &[String],
    what: &str,
) -> Result<(), ScenarioError> {
    for (i, name) in names.iter().enumerate() {
        let k = format!("{key}[{i}]");
        if !known.contains(name) {
            return Err(ScenarioError::range(
                k,
                format!("\"{name}\""),
                format!("one of {}", known.join(", ")),
            ));
        }
        if names[..i].contains(name) {
            return Err(ScenarioError::range(
                k,
                format!("\"{name}\""),
                format!("each {what} at most once"),
            ));
        }
    }
    Ok(())
}

impl Scenario {
    /// Parse and validate a scenario from TOML text; missing keys take the defaults.
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::new(text);
        let mut scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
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
        scenario.complete_prior();
        scenario.validate()?;
        Ok(scenario)
    }

    /// Give every block of the model its prior key in `[prior]`, in layout order, with the
    /// declared default where the file left it out (so the scenario as written lists the
    /// prior of every state); keys of other catalogued terms stay as given, after them.
    fn complete_prior(&mut self) {
        let given = std::mem::take(&mut self.prior.0);
        let mut map = indexmap::IndexMap::new();
        for d in prior::declarations_of(&self.model_terms()) {
            let v = given
                .get(d.key)
                .copied()
                .unwrap_or(PriorValue::All(d.default));
            map.insert(d.key.to_string(), v);
        }
        for (k, v) in given {
            map.entry(k).or_insert(v);
        }
        self.prior = PriorSection(map);
    }

    /// The scenario as TOML (no comments).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Check every value against its allowed range: each section's declared ranges, then the
    /// catalogues' names and the checks that depend on other keys.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        check_section(&self.study)?;
        check_section(&self.calibration)?;
        check_section(&self.fixture)?;
        check_section(&self.site)?;
        check_section(&self.centrifuge)?;
        check_section(&self.noise)?;
        check_section(&self.earth)?;
        check_section(&self.six_position)?;
        check_section(&self.baseball_stitch)?;
        check_section(&self.stabilized)?;
        check_section(&self.mission)?;
        check_section(&self.model)?;
        check_section(&self.optimal_slew)?;
        check_section(&self.improved_optimal_slew)?;
        check_section(&self.replay)?;
        check_section(&self.sensor)?;
        self.prior.validate()?;
        self.validate_model()?;
        let kind = fixture_kind(&self.fixture.kind).ok_or_else(|| {
            let known: Vec<&str> = FIXTURES.iter().map(|f| f.name()).collect();
            ScenarioError::range(
                "fixture.kind",
                format!("\"{}\"", self.fixture.kind),
                format!("one of {}", known.join(", ")),
            )
        })?;
        kind.validate(self)?;
        for c in CALIBRATIONS {
            c.validate(self)?;
        }
        self.validate_mission()?;
        let known: Vec<String> = calibration_names().iter().map(|n| n.to_string()).collect();
        if self.study.calibrations.is_empty() {
            return Err(ScenarioError::range(
                "study.calibrations",
                "[]",
                format!("a non-empty list of {}", known.join(", ")),
            ));
        }
        check_names(
            "study.calibrations",
            &self.study.calibrations,
            &known,
            "calibration",
        )?;
        for (i, name) in self.study.calibrations.iter().enumerate() {
            calibration(name)
                .expect("a known name")
                .validate_listed(self, i)?;
        }
        Ok(())
    }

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

    fn validate_model(&self) -> Result<(), ScenarioError> {
        let known: Vec<String> = catalogue().iter().map(|t| t.block_name()).collect();
        check_names("model.terms", &self.model.terms, &known, "term")
    }

    fn validate_mission(&self) -> Result<(), ScenarioError> {
        let m = &self.mission;
        let launch_h = self.launch_site().height_m;
        if m.impact_altitude_m > launch_h {
            return Err(ScenarioError::range(
                "mission.impact_altitude_m",
                show(m.impact_altitude_m),
                format!("impact_altitude_m ≤ the launch height {} m", show(launch_h)),
            ));
        }
        if m.burnout_altitude_m <= launch_h {
            return Err(ScenarioError::range(
                "mission.burnout_altitude_m",
                show(m.burnout_altitude_m),
                format!(
                    "burnout_altitude_m > the launch height {} m",
                    show(launch_h)
                ),
            ));
        }
        let known: Vec<String> = mission_names().iter().map(|n| n.to_string()).collect();
        check_names("study.missions", &self.study.missions, &known, "mission")?;
        for (i, form) in self.study.covectors.iter().enumerate() {
            if self.study.covectors[..i].contains(form) {
                return Err(ScenarioError::range(
                    format!("study.covectors[{i}]"),
                    form.as_str(),
                    "each form at most once",
                ));
            }
        }
        if !self.study.missions.is_empty() && self.study.covectors.is_empty() {
            return Err(ScenarioError::range(
                "study.covectors",
                "[]",
                "at least one of fixed_time, ground_impact when missions are listed",
            ));
        }
        Ok(())
    }

    /// Every key of the scenario with its doc (`section.key`, text), in the file's order.
    pub fn key_docs(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for (section, keys) in declared_sections() {
            for k in keys {
                out.push((format!("{section}.{}", k.name), with_names(&k.text())));
            }
            if section == NoiseSection::NAME {
                for key in self.prior.0.keys() {
                    if let Some(doc) = PriorSection::doc(key) {
                        out.push((format!("prior.{key}"), doc));
                    }
                }
            }
        }
        out
    }

    /// Every numeric key of the scenario (`section.key`) with its declared range, in the
    /// file's order (the prior's as the model lists them).
    pub fn numeric_ranges(&self) -> Vec<(String, key::Range)> {
        let mut out = Vec::new();
        for (section, keys) in declared_sections() {
            for k in keys {
                if let Some(r) = k.range {
                    out.push((format!("{section}.{}", k.name), r));
                }
            }
        }
        let decls = prior::all_declarations();
        for name in self.prior.0.keys() {
            if let Some(d) = decls.iter().find(|d| d.key == name) {
                out.push((format!("prior.{name}"), key::closed(d.min, d.max)));
            }
        }
        out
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
        mission_kind(name).map(|m| m.platform(self))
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
        let scenario = Self::default();
        let docs = scenario.key_docs();
        let value = toml::Value::try_from(&scenario).expect("a scenario always serializes");
        let mut out = String::from("| key | default | meaning |\n|---|---|---|\n");
        for (section, body) in value.as_table().expect("scenario is a table") {
            for (key, v) in body.as_table().expect("sections are tables") {
                let full = format!("{section}.{key}");
                let doc = docs
                    .iter()
                    .find(|(k, _)| *k == full)
                    .map(|(_, d)| d.replace('|', "\\|"))
                    .unwrap_or_else(|| "(undocumented)".into());
                out.push_str(&format!("| `{full}` | `{v}` | {doc} |\n"));
            }
        }
        out
    }

    /// The scenario as TOML with a comment on every key.
    pub fn commented(&self) -> String {
        let docs = self.key_docs();
        let value = toml::Value::try_from(self).expect("a scenario always serializes");
        let mut out = String::from(
            "# slewcal scenario. Every key is optional; a missing key takes the value shown here\n\
             # (the thesis defaults, Becker 2005 and MODEL.md). Units are in the key names.\n",
        );
        let table = value.as_table().expect("scenario is a table");
        for (section, body) in table {
            out.push_str(&format!("\n[{section}]\n"));
            for (key, v) in body.as_table().expect("sections are tables") {
                let full = format!("{section}.{key}");
                let doc = docs
                    .iter()
                    .find(|(k, _)| *k == full)
                    .map(|(_, d)| d.as_str())
                    .unwrap_or("(undocumented)");
                out.push_str(&format!("# {doc}\n{key} = {v}\n"));
            }
        }
        out
    }

    /// The error model: `model.terms` (see [`Scenario::model_terms`]) with the priors of
    /// `[prior]`.
    pub fn error_model(&self) -> Result<ErrorModel, ScenarioError> {
        let nav: Vec<[f64; 3]> = NavPrior::DECLS
            .iter()
            .map(|d| self.prior.sigma(d))
            .collect();
        let nav_prior = NavPrior {
            position_m: nav[0],
            velocity_m_s: nav[1],
            attitude_rad: nav[2],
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
            let sigma = self.prior.sigma(&t.prior());
            terms.push((t, sigma));
        }
        ErrorModel::new(nav_prior, terms).map_err(|e| ScenarioError::Parse {
            key: "model.terms".into(),
            message: e.to_string(),
        })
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
            earth: Earth {
                mu_m3_s2: self.earth.mu_m3_s2,
                omega_e_rad_s: self.earth.rate_rad_s,
            },
            fixture: kind.build(self),
            model: self.error_model()?,
            noise: ProcessNoise {
                vrw_m_s_sqrt_s: self.noise.vrw_m_s_sqrt_s,
                arw_rad_sqrt_s: self.noise.arw_rad_sqrt_s,
            },
        })
    }

    pub fn filter_config(&self) -> FilterConfig {
        FilterConfig {
            duration_s: self.calibration.duration_s,
            step_s: self.calibration.step_s,
        }
    }

    /// How the truth simulator samples (`[sensor]`), with noise.
    pub fn sim_options(&self) -> crate::sim::sensor::SimOptions {
        crate::sim::sensor::SimOptions {
            rate_hz: self.sensor.rate_hz,
            format: self.sensor.format,
            noise: true,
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

    /// The improved slew's reorientation.
    pub fn reorientation(&self) -> Reorientation {
        calibrations::improved_optimal_slew_reorientation(self)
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

#[cfg(test)]
mod tests {
    use super::key::{numbers_of, Range};
    use super::*;

    #[test]
    fn default_round_trips_through_commented_toml() {
        let text = Scenario::commented_default();
        assert!(!text.contains("(undocumented)"), "{text}");
        assert!(!text.contains('{'), "a name placeholder left: {text}");
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), Scenario::default());
        assert_eq!(Scenario::from_toml_str("").unwrap(), Scenario::default());
    }

    #[test]
    fn every_key_is_documented_once() {
        let scenario = Scenario::default();
        let value = toml::Value::try_from(&scenario).unwrap();
        let mut keys = Vec::new();
        for (s, body) in value.as_table().unwrap() {
            for k in body.as_table().unwrap().keys() {
                keys.push(format!("{s}.{k}"));
            }
        }
        let docs: Vec<String> = scenario.key_docs().into_iter().map(|d| d.0).collect();
        assert_eq!(keys.len(), docs.len(), "{keys:?}\n{docs:?}");
        for k in &keys {
            assert!(docs.contains(k), "{k} has no doc");
        }
    }

    fn err(text: &str) -> ScenarioError {
        Scenario::from_toml_str(text).unwrap_err()
    }

    /// Every key whose value holds numbers, with whether they are integers, and its range as
    /// declared (the prior's from the model's declarations).
    fn numeric_keys() -> Vec<(String, bool, Range)> {
        let scenario = Scenario::default();
        let value = toml::Value::try_from(&scenario).unwrap();
        let mut keys = Vec::new();
        for (s, body) in value.as_table().unwrap() {
            for (k, v) in body.as_table().unwrap() {
                let mut nums = Vec::new();
                numbers_of(v, String::new(), &mut nums);
                if nums.is_empty() {
                    continue;
                }
                let range = if s == "prior" {
                    let d = prior::all_declarations()
                        .into_iter()
                        .find(|d| d.key == k)
                        .unwrap();
                    Some(key::closed(d.min, d.max))
                } else {
                    declared_sections()
                        .into_iter()
                        .find(|(n, _)| n == s)
                        .and_then(|(_, keys)| keys.iter().find(|d| d.name == k))
                        .and_then(|d| d.range)
                };
                let range = range.unwrap_or_else(|| panic!("{s}.{k} has no range"));
                let int = matches!(v, toml::Value::Integer(_));
                keys.push((format!("{s}.{k}"), int, range));
            }
        }
        keys
    }

    #[test]
    fn every_numeric_key_has_a_range_and_its_doc_states_it() {
        let scenario = Scenario::default();
        let docs = scenario.key_docs();
        for (k, _, range) in numeric_keys() {
            let doc = &docs.iter().find(|d| d.0 == k).unwrap().1;
            let name = k.rsplit('.').next().unwrap();
            let text = range.text(name);
            assert!(
                doc.contains(&text),
                "{k}: the doc `{doc}` does not say `{text}`"
            );
            assert!(range.min < range.max && range.max.is_finite(), "{k}");
        }
    }

    #[test]
    fn list_docs_name_every_allowed_name() {
        let docs = Scenario::default().key_docs();
        let doc = |k: &str| docs.iter().find(|d| d.0 == k).unwrap().1.clone();
        for name in calibration_names() {
            assert!(doc("study.calibrations").contains(name), "{name}");
        }
        for name in mission_names() {
            assert!(doc("study.missions").contains(name), "{name}");
        }
        for t in catalogue() {
            assert!(doc("model.terms").contains(&t.block_name()));
        }
        for f in FIXTURES {
            assert!(doc("fixture.kind").contains(f.name()));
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

    /// Just outside either end of every range (and NaN, ±∞, ±1e300) is an error naming the
    /// key and the range; at both ends the range itself holds (another, dependent check may
    /// still refuse the value, with a different range).
    #[test]
    fn every_range_refuses_outside_and_holds_at_its_ends() {
        for (key, int, b) in numeric_keys() {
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
            let text = b.text(key.rsplit('.').next().unwrap());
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
                        "{key} = {x} is inside its range `{text}`"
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
        let e = err("[prior]\ngyro_bais_rad_s = 1e-7\n");
        assert!(
            e.to_string().contains("prior.gyro_bais_rad_s")
                && e.to_string().contains("gyro_bias_rad_s"),
            "{e}"
        );
        let e = err("[fixture]\nkind = \"turntable\"\n");
        assert!(e.to_string().contains("fixture.kind") && e.to_string().contains("centrifuge"));
    }

    /// `model.terms` composes the model: unknown and repeated terms name their entry; a
    /// subset gives its states only, with per-axis priors where `[prior]` gives a triple.
    #[test]
    fn model_terms_compose_the_error_model() {
        let e = err("[model]\nterms = [\"gyro_bias\", \"gyro_bias\"]\n");
        assert!(
            e.to_string().contains("model.terms[1]") && e.to_string().contains("at most once"),
            "{e}"
        );
        let e = err("[model]\nterms = [\"gyro_drift\"]\n");
        assert!(e.to_string().contains("model.terms[0]"), "{e}");
        let s = Scenario::from_toml_str(
            "[model]\nterms = [\"gyro_bias\", \"accel_bias\"]\n[prior]\naccel_bias_m_s2 = [1e-4, 2e-4, 3e-4]\n",
        )
        .unwrap();
        let model = s.error_model().unwrap();
        assert_eq!(model.layout().dim(), 15);
        let sigma = model.prior_sigma();
        assert_eq!(sigma[9], 4.8e-7);
        assert_eq!((sigma[12], sigma[13], sigma[14]), (1e-4, 2e-4, 3e-4));
        // The resolved scenario lists the model's priors only, in layout order.
        let keys: Vec<&String> = s.prior.0.keys().collect();
        assert_eq!(
            keys,
            [
                "position_m",
                "velocity_m_s",
                "attitude_rad",
                "gyro_bias_rad_s",
                "accel_bias_m_s2"
            ]
        );
        // The accelerometer frame leaves accel_misalignment out.
        let a = Scenario::from_toml_str("[model]\nplatform_frame = \"accelerometer\"\n").unwrap();
        let m = a.error_model().unwrap();
        assert_eq!(m.layout().dim(), 30);
        assert!(m.layout().block("accel_misalignment").is_none());
        assert_eq!(
            m.layout().block("accel_scale_factor").unwrap().range.start,
            21
        );
    }
}
