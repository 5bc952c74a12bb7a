//! A study: every calibration a scenario lists, run through the covariance filter, and its
//! summary — the per-state measure of thesis Figures 6-1 to 6-8 (log10 of each 1σ and its
//! improvement over the prior).
//!
//! [`Summary`] is the stable interface written to `summary.json`; later capabilities add
//! fields to it, never rename them.

use crate::attitude::SwitchKind;
use crate::dynamics::System;
use crate::filter::{
    prior_covariance, run_calibration, CalibrationRecord, FilterError, NoObserver,
};
use crate::scenario::{Scenario, ScenarioError};
use crate::state::{BlockKind, StateLayout};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// Why a study failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("calibration `{name}`: {source}")]
    Filter {
        name: String,
        #[source]
        source: FilterError,
    },
}

/// One calibration's run.
#[derive(Debug, Clone)]
pub struct CalibrationRun {
    pub name: String,
    /// How the orientation changes, for calibrations with switches.
    pub switches: Option<SwitchKind>,
    pub record: CalibrationRecord,
}

/// All calibrations of a scenario.
#[derive(Debug, Clone)]
pub struct Study {
    pub scenario: Scenario,
    pub layout: StateLayout,
    pub calibrations: Vec<CalibrationRun>,
}

/// Run one named calibration of a scenario on its system.
pub fn run_named_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
) -> Result<CalibrationRun, StudyError> {
    let mut profile = scenario
        .profile(name, system)
        .ok_or_else(|| ScenarioError::Range {
            key: "study.calibrations".into(),
            value: format!("\"{name}\""),
            allowed: "a known calibration name".into(),
        })?;
    let record = run_calibration(
        system,
        profile.as_mut(),
        &scenario.filter_config(),
        prior_covariance(system),
        &mut NoObserver,
    )
    .map_err(|source| StudyError::Filter {
        name: name.to_string(),
        source,
    })?;
    Ok(CalibrationRun {
        name: name.to_string(),
        switches: scenario.switches(name),
        record,
    })
}

/// Validate the scenario and run every calibration it lists, in order.
pub fn run_study(scenario: &Scenario) -> Result<Study, StudyError> {
    scenario.validate()?;
    let system = scenario.system();
    let calibrations = scenario
        .study
        .calibrations
        .iter()
        .map(|name| run_named_calibration(scenario, &system, name))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Study {
        scenario: scenario.clone(),
        layout: system.model.layout().clone(),
        calibrations,
    })
}

/// State name → value, in layout order.
pub type StateMap = IndexMap<String, f64>;

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub slewcal_version: String,
    /// Every resolved scenario value.
    pub scenario: Scenario,
    /// State names in layout order.
    pub states: Vec<String>,
    /// Unit of each state (`1` = dimensionless).
    pub units: StateMapStr,
    pub calibrations: Vec<CalibrationSummary>,
}

/// State name → unit.
pub type StateMapStr = IndexMap<String, String>;

/// One calibration in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    pub name: String,
    /// `ideal` or `flown` for calibrations with switches, else null.
    pub switches: Option<SwitchKind>,
    pub duration_s: f64,
    pub fixes: usize,
    pub steps: usize,
    /// 1σ at t = 0.
    pub initial_sigma: StateMap,
    /// 1σ at the end of the calibration.
    pub final_sigma: StateMap,
    /// `log10(σ₀/σ_final)` of every instrument state (the measure of Figures 6-1 to 6-8).
    pub log10_improvement: StateMap,
}

impl Study {
    pub fn summary(&self) -> Summary {
        let names = self.layout.state_names();
        let units = (0..self.layout.dim())
            .map(|i| {
                let (n, u) = self.layout.state(i).expect("index in layout");
                (n, u.to_string())
            })
            .collect();
        let instrument: Vec<usize> = self
            .layout
            .blocks()
            .iter()
            .filter(|b| b.kind == BlockKind::Instrument)
            .flat_map(|b| b.range.clone())
            .collect();
        let calibrations = self
            .calibrations
            .iter()
            .map(|c| {
                let s0 = &c.record.sigma[0];
                let sf = c.record.final_sigma();
                let map = |v: &nalgebra::DVector<f64>| -> StateMap {
                    names.iter().cloned().zip(v.iter().copied()).collect()
                };
                CalibrationSummary {
                    name: c.name.clone(),
                    switches: c.switches,
                    duration_s: c.record.duration_s,
                    fixes: c.record.n_fixes,
                    steps: c.record.n_steps,
                    initial_sigma: map(s0),
                    final_sigma: map(&sf),
                    log10_improvement: instrument
                        .iter()
                        .map(|&i| (names[i].clone(), (s0[i] / sf[i]).log10()))
                        .collect(),
                }
            })
            .collect();
        Summary {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: self.scenario.clone(),
            states: names,
            units,
            calibrations,
        }
    }
}
