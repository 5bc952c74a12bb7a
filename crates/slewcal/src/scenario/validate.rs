//! Validation of a scenario: every value against its declared range (each section's
//! [`super::key::Section::out_of_range`], the prior's declarations), the catalogues' names in the list keys
//! (`study.calibrations`, `study.missions`, `model.terms`, `fixture.kind`), and the checks that
//! depend on other keys (the fixture's and each calibration kind's own, the mission's launch
//! and impact heights, the covector forms). [`Scenario::validate_missions`] is the part the
//! missions need. No equations.

use super::{
    calibration, calibration_names, fixture_kind, mission_names, show, Scenario, ScenarioError,
    CALIBRATIONS, FIXTURES,
};
use crate::model::instrument::catalogue;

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
    /// Check every value against its allowed range: each section's declared ranges, then the
    /// catalogues' names and the checks that depend on other keys.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.validate_sections()?;
        let kind = fixture_kind(&self.fixture.kind).ok_or_else(|| {
            let known: Vec<&str> = FIXTURES.iter().map(|f| f.name()).collect();
            ScenarioError::range(
                "fixture.kind",
                format!("\"{}\"", self.fixture.kind),
                format!("one of {}", known.join(", ")),
            )
        })?;
        kind.validate(self)?;
        self.validate_site_gravity()?;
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

    /// Every section's declared ranges (the prior's declarations included), and the model's
    /// term names.
    fn validate_sections(&self) -> Result<(), ScenarioError> {
        self.check_sections()?;
        self.validate_model()?;
        Ok(())
    }

    /// Check what solving the missions needs ([`crate::study::run_missions`]): every section's
    /// declared ranges, the prior, the model's terms, and the mission's own checks
    /// ([`Scenario::validate`] less the fixture's and the calibrations').
    pub fn validate_missions(&self) -> Result<(), ScenarioError> {
        self.validate_sections()?;
        self.validate_mission()
    }

    /// A surveyed gravity within 0.1 % of the model's at the site: real anomalies are below
    /// 0.05 %, so a value further off is a unit or a typing error (Gal for m/s², a digit).
    fn validate_site_gravity(&self) -> Result<(), ScenarioError> {
        let Some(g) = self.site.gravity_m_s2 else {
            return Ok(());
        };
        let site = self.site_geodetic();
        let model = self.earth_model().gravity_at_rest_e(&site.to_ecef()).norm();
        if (g - model).abs() > 1e-3 * model {
            return Err(ScenarioError::range(
                "site.gravity_m_s2",
                show(g),
                format!(
                    "within 0.1 % of the {} model's {} m/s² at the site",
                    self.earth.gravity.name(),
                    show(model)
                ),
            ));
        }
        Ok(())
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
}
