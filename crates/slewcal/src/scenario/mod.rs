//! The scenario: every value of MODEL.md in one TOML file, with the unit in each key, the
//! thesis defaults built in, and validation that names the key, the value and the allowed
//! range. This file owns the [`Scenario`] struct, its errors ([`ScenarioError`]) and parsing
//! ([`Scenario::from_toml_str`]); the rest is by concern:
//!
//! * Each key's doc, default and range stand in one declaration beside its field
//!   ([`key`], the [`crate::section!`] macro): the general sections in [`sections`], the
//!   fixture's in [`fixture`], each calibration's with its kind in [`calibrations`]; the
//!   `[prior]` keys are declared by the model's blocks ([`prior`]).
//! * The sections stand in one list, `scenario_sections!`, which declares [`Scenario`] and
//!   the walk over its sections the reference and the validation use ([`ScenarioSection`]).
//! * The catalogues map a name to its kind: [`calibrations::CALIBRATIONS`],
//!   [`missions::MISSIONS`], [`fixture::FIXTURES`], and the error terms'
//!   [`crate::model::instrument::catalogue`]; the rest of the code asks them.
//! * Parsing is strict: unknown keys, wrong types, NaN/inf and out-of-range values are errors
//!   ([`ScenarioError`]), never a silent default. A partial file is completed from the
//!   defaults, so a scenario need only hold what it changes. Validation (`validate`):
//!   [`Scenario::validate`], and [`Scenario::validate_missions`] for the missions alone.
//! * [`file`](mod@file): [`Scenario::from_file`] reads a scenario file and the files its keys name
//!   (`replay.file`, relative to the scenario's directory).
//! * The reference (`reference`): [`Scenario::commented_default`] renders the default
//!   scenario with a comment on every key (`slewcal scenario`), [`Scenario::reference_markdown`]
//!   the README's table.
//! * The scenario builds what the engines run on (`system`): [`Scenario::system`] (Earth,
//!   fixture, error model, noise), the calibrations' profiles and designed slews, the mission's
//!   flight.

pub mod calibrations;
pub mod file;
pub mod fixture;
pub mod handheld;
pub mod key;
pub mod missions;
pub mod prior;
pub mod rate_table;
mod reference;
pub mod sections;
mod system;
mod validate;

pub use calibrations::{
    calibration, calibration_names, BaseballStitchSection, CalibrationKind,
    ImprovedOptimalSlewSection, OptimalSlewSection, OptimizedSlewSection, ReplaySection,
    SixPositionSection, StabilizedSection, CALIBRATIONS,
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
        source: Box<crate::sim::recorded::DataError>,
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

/// What the scenario asks of each of its sections: its declared keys, for the reference
/// (`slewcal scenario`, the README table, the range list), and its check. A section declared
/// with [`crate::section!`] answers from its declaration; the prior, whose keys are the model's
/// blocks, lists none here (the reference lists them after `noise`) and checks its
/// declarations itself.
pub trait ScenarioSection {
    /// The section's name and keys as declared, if it declares them.
    fn declared() -> Option<(&'static str, &'static [key::KeyDecl])>;
    /// The first value out of its declared range, as an error.
    fn check(&self) -> Result<(), ScenarioError>;
}

impl<S: key::Section> ScenarioSection for S {
    fn declared() -> Option<(&'static str, &'static [key::KeyDecl])> {
        Some((S::NAME, S::keys()))
    }
    fn check(&self) -> Result<(), ScenarioError> {
        match self.out_of_range() {
            Some((key, value, allowed)) => Err(ScenarioError::range(key, show(value), allowed)),
            None => Ok(()),
        }
    }
}

impl ScenarioSection for PriorSection {
    fn declared() -> Option<(&'static str, &'static [key::KeyDecl])> {
        None
    }
    fn check(&self) -> Result<(), ScenarioError> {
        self.validate()
    }
}

/// Declares [`Scenario`] from its sections in the file's order, one line each, and from the
/// same list the walk over them that the reference ([`Scenario::declared_sections`]) and the
/// validation ([`Scenario::check_sections`]) use. A new section is one line here.
macro_rules! scenario_sections {
    ($($(#[$doc:meta])* $field:ident: $section:ty,)*) => {
        /// A whole scenario.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
        #[serde(deny_unknown_fields, default)]
        pub struct Scenario {
            $($(#[$doc])* pub $field: $section,)*
            /// The rate history of the `replay` calibration, read from `replay.file` by
            /// [`Scenario::from_file`] (or [`Scenario::resolve_files`]); not part of the file.
            #[serde(skip)]
            pub replay_rates: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
            /// The ideal reorientations `(t, rotation vector in rad)` of the `replay`
            /// calibration, read from `replay.reorient_file`; not part of the file.
            #[serde(skip)]
            pub replay_reorientations: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
        }

        impl Scenario {
            /// Every section that declares its keys: name and keys, in the file's order.
            pub fn declared_sections() -> Vec<(&'static str, &'static [key::KeyDecl])> {
                [$(<$section as ScenarioSection>::declared(),)*]
                    .into_iter()
                    .flatten()
                    .collect()
            }

            /// Every section's check, in the file's order: the first error.
            fn check_sections(&self) -> Result<(), ScenarioError> {
                $(self.$field.check()?;)*
                Ok(())
            }
        }
    };
}

scenario_sections! {
    study: StudySection,
    calibration: CalibrationSection,
    fixture: FixtureSection,
    site: SiteSection,
    centrifuge: CentrifugeSection,
    rate_table: rate_table::RateTableSection,
    table_design: rate_table::TableDesignSection,
    handheld: handheld::HandheldSection,
    noise: NoiseSection,
    prior: PriorSection,
    earth: EarthSection,
    six_position: SixPositionSection,
    baseball_stitch: BaseballStitchSection,
    stabilized: StabilizedSection,
    mission: MissionSection,
    model: ModelSection,
    optimal_slew: OptimalSlewSection,
    improved_optimal_slew: ImprovedOptimalSlewSection,
    optimized_slew: OptimizedSlewSection,
    replay: ReplaySection,
    sensor: SensorSection,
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
                .cloned()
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

    /// The value of a key `section.key` (e.g. `centrifuge.arm_length_m`), as TOML.
    pub fn get_key(&self, key: &str) -> Result<toml::Value, ScenarioError> {
        let table = toml::Table::try_from(self).expect("a scenario always serializes");
        let (section, name) = split_key(key)?;
        table
            .get(section)
            .and_then(|s| s.get(name))
            .cloned()
            .ok_or_else(|| unknown_key(key))
    }

    /// The scenario with key `section.key` set to `value`, validated as a whole as a file would
    /// be (an error names the key and its allowed range). Files a key names (`replay.file`)
    /// are not read: [`Scenario::resolve_files`] does that.
    pub fn with_key(&self, key: &str, value: toml::Value) -> Result<Scenario, ScenarioError> {
        self.with_keys(&[(key.to_string(), value)])
    }

    /// The scenario with every `(section.key, value)` set, then validated once as a whole (so
    /// keys that must fit together can change together). The rates and reorientations read
    /// for `replay` stay, unless a `replay.*` key is set (then [`Scenario::resolve_files`]
    /// reads them again).
    pub fn with_keys(&self, keys: &[(String, toml::Value)]) -> Result<Scenario, ScenarioError> {
        let mut table = toml::Table::try_from(self).expect("a scenario always serializes");
        for (key, value) in keys {
            let (section, name) = split_key(key)?;
            let known = Self::declared_sections()
                .iter()
                .any(|(s, keys)| *s == section && keys.iter().any(|k| k.name == name))
                || section == "prior";
            if !known {
                return Err(unknown_key(key));
            }
            table
                .entry(section.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .ok_or_else(|| unknown_key(key))?
                .insert(name.to_string(), value.clone());
        }
        let mut out =
            Scenario::from_toml_str(&toml::to_string(&table).expect("a table serializes"))?;
        if !keys.iter().any(|(k, _)| k.starts_with("replay.")) {
            out.replay_rates.clone_from(&self.replay_rates);
            out.replay_reorientations
                .clone_from(&self.replay_reorientations);
        }
        Ok(out)
    }
}

/// `section.key` split at its dot.
fn split_key(key: &str) -> Result<(&str, &str), ScenarioError> {
    key.split_once('.')
        .filter(|(s, k)| !s.is_empty() && !k.is_empty() && !k.contains('.'))
        .ok_or_else(|| unknown_key(key))
}

fn unknown_key(key: &str) -> ScenarioError {
    ScenarioError::Parse {
        key: key.to_string(),
        message: "no such scenario key (keys are `section.key`, as `slewcal scenario` lists them)"
            .into(),
    }
}

#[cfg(test)]
mod tests;
