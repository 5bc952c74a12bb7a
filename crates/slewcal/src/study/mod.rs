//! A study: every calibration a scenario lists, run through the covariance filter, judged by
//! every mission it lists — the per-state measure of thesis Figures 6-1 to 6-8 (log10 of each
//! 1σ and its improvement over the prior), the mission index of Figures 6-9 and 6-10
//! (`Σ_k λ_kᵀ P_ii λ_k` after every fix, §6.2), the 1σ misses, CEP and error budget.
//!
//! [`Summary`] is the stable interface written to `summary.json`; later capabilities add
//! fields to it, never rename them.

use crate::analysis::{InformationObserver, Observability};
use crate::filter::{prior_covariance, CalibrationRecord, FilterError, FilterObserver, System};
use crate::maneuver::SwitchKind;
use crate::mission::{
    budget_m2, instrument_part, miss_covectors, solve_for_range, CovectorForm, Flight,
    MissCovectors, MissStatistics, MissionError, MissionRun,
};
use crate::model::instrument::ErrorModel;
use crate::model::measurement::Measurement;
use crate::model::state::{BlockKind, StateLayout};
use crate::scenario::{Scenario, ScenarioError};
use indexmap::IndexMap;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

pub mod files;
pub mod montecarlo;
pub mod orient;
pub mod prepare;

/// Why a study failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// An argument of the call (not a scenario key) that the scenario cannot serve, e.g. a
    /// mission it does not list; `name` is the parameter's name (`mission`, `calibration`,
    /// `runs`), for the caller to translate into its own terms (a command-line flag).
    #[error("{name} {value} is not allowed; allowed: {allowed}")]
    Argument {
        name: String,
        value: String,
        allowed: String,
    },
    #[error(transparent)]
    MonteCarlo(#[from] crate::sim::montecarlo::MonteCarloError),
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
    /// The mission a designed slew was designed for.
    pub mission: Option<String>,
    /// The rate history `(t, ω)` of a designed or replayed slew.
    pub slew: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
    pub record: CalibrationRecord,
    /// Prior-free and information analysis of the run (thesis §4.1–4.2).
    pub observability: Observability,
    /// Mission index (m²) at t = 0 and after every fix, per entry of
    /// [`Study::mission_covectors`] (mission × covector form).
    pub index_history: Vec<Vec<f64>>,
}

/// All calibrations of a scenario, and the missions that judge them.
#[derive(Debug, Clone)]
pub struct Study {
    pub scenario: Scenario,
    pub layout: StateLayout,
    /// The error model the study ran.
    pub model: std::sync::Arc<ErrorModel>,
    /// The solved flight, when the scenario lists missions.
    pub flight: Option<Flight>,
    pub missions: Vec<MissionRun>,
    pub calibrations: Vec<CalibrationRun>,
}

/// Records the mission index after every fix.
struct IndexObserver<'a> {
    model: &'a ErrorModel,
    covectors: Vec<&'a MissCovectors>,
    history: Vec<Vec<f64>>,
}

impl FilterObserver for IndexObserver<'_> {
    fn on_update(
        &mut self,
        _t_s: f64,
        _meas: &dyn Measurement,
        _prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        for (h, c) in self.history.iter_mut().zip(&self.covectors) {
            h.push(c.index_m2(self.model, post));
        }
    }
}

/// Solve the scenario's flight and compute the covectors of every mission it lists.
pub fn run_missions(
    scenario: &Scenario,
    system: &System,
) -> Result<(Option<Flight>, Vec<MissionRun>), StudyError> {
    if scenario.study.missions.is_empty() {
        return Ok((None, Vec::new()));
    }
    let flight = solve_for_range(
        &system.earth,
        &scenario.flight_spec(),
        scenario.mission.range_m,
        scenario.mission.range_tolerance_m,
    )?;
    let mut missions = Vec::new();
    for (i, name) in scenario.study.missions.iter().enumerate() {
        let platform = scenario.mission_platform(name).ok_or_else(|| {
            ScenarioError::range(
                format!("study.missions[{i}]"),
                format!("\"{name}\""),
                format!("one of {}", crate::scenario::mission_names().join(", ")),
            )
        })?;
        missions.push(MissionRun {
            name: name.clone(),
            platform,
            covectors: miss_covectors(
                &system.model,
                &flight,
                &platform,
                &scenario.study.covectors,
                &scenario.covector_config(),
            ),
        });
    }
    Ok((Some(flight), missions))
}

/// Run one named calibration of a scenario on its system (no mission index).
pub fn run_named_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
) -> Result<CalibrationRun, StudyError> {
    run_calibration_for_missions(scenario, system, name, &[])
}

/// Run one named calibration, recording the index of every mission covector after every fix.
pub fn run_calibration_for_missions(
    scenario: &Scenario,
    system: &System,
    name: &str,
    missions: &[MissionRun],
) -> Result<CalibrationRun, StudyError> {
    calibration_for_missions(scenario, system, name, missions, &|| {})
}

fn calibration_for_missions(
    scenario: &Scenario,
    system: &System,
    name: &str,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() + Sync),
) -> Result<CalibrationRun, StudyError> {
    let profile = scenario
        .profile(name, system)
        .ok_or_else(|| ScenarioError::Range {
            key: "study.calibrations".into(),
            value: format!("\"{name}\""),
            allowed: "a known calibration name (designed slews need a mission)".into(),
        })?;
    let config = scenario.filter_config();
    let mut run = run_observed(scenario, system, name, missions, on_fix, &mut |p0, obs| {
        crate::filter::run_calibration(system, profile.as_ref(), &config, p0, obs)
    })?;
    if name == "replay" {
        run.slew = scenario.replay_rates.clone();
    }
    Ok(run)
}

/// The mission a designed slew is designed for: `mission` by name, or the first listed.
pub fn designed_mission<'a>(
    missions: &'a [MissionRun],
    mission: Option<&str>,
) -> Result<&'a MissionRun, StudyError> {
    match mission {
        Some(name) => missions.iter().find(|m| m.name == name),
        None => missions.first(),
    }
    .ok_or_else(|| {
        let listed: Vec<&str> = missions.iter().map(|m| m.name.as_str()).collect();
        StudyError::Argument {
            name: "mission".into(),
            value: mission.map_or_else(|| "(none)".into(), |m| format!("\"{m}\"")),
            allowed: if listed.is_empty() {
                "a mission listed in study.missions, which lists none (a designed slew needs one)"
                    .into()
            } else {
                format!("a mission listed in study.missions: {}", listed.join(", "))
            },
        }
    })
}

/// Design a calibration (`optimal_slew`, `improved_optimal_slew`) for one mission with the
/// covectors of the scenario's design form, and run it.
pub fn run_designed_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: &MissionRun,
    missions: &[MissionRun],
) -> Result<CalibrationRun, StudyError> {
    designed_calibration(scenario, system, name, mission, missions, &|| {})
}

fn designed_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: &MissionRun,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() + Sync),
) -> Result<CalibrationRun, StudyError> {
    let form = scenario.optimal_slew.design_covector;
    let cov = mission
        .covectors
        .iter()
        .find(|c| c.form == form)
        .ok_or_else(|| {
            ScenarioError::range(
                "optimal_slew.design_covector",
                form.as_str(),
                format!("a form mission `{}` was solved for", mission.name),
            )
        })?;
    let covectors = vec![cov.downrange_t0.clone(), cov.crossrange_t0.clone()];
    let mut designer =
        scenario
            .designer(name, system, covectors)
            .ok_or_else(|| StudyError::Argument {
                name: "calibration".into(),
                value: format!("\"{name}\""),
                allowed: "a designed calibration (optimal_slew, improved_optimal_slew)".into(),
            })?;
    let config = scenario.filter_config();
    let mut run = run_observed(scenario, system, name, missions, on_fix, &mut |p0, obs| {
        designer.design(system, &config, p0, obs)
    })?;
    run.mission = Some(mission.name.clone());
    run.slew = Some(designer.motion().rows().to_vec());
    Ok(run)
}

/// How [`run_observed`] runs a calibration: from the prior, told to the observer.
type RunFn<'a> = &'a mut dyn FnMut(
    DMatrix<f64>,
    &mut dyn FilterObserver,
) -> Result<CalibrationRecord, FilterError>;

/// The index history and the information of one run, observed together.
struct RunObserver<'a> {
    index: IndexObserver<'a>,
    info: InformationObserver,
    /// Told after every fix (progress).
    on_fix: &'a (dyn Fn() + Sync),
}

impl FilterObserver for RunObserver<'_> {
    fn on_interval(&mut self, t_end_s: f64, transition: &crate::model::dynamics::NavTransition) {
        self.info.on_interval(t_end_s, transition);
    }
    fn on_update(
        &mut self,
        t_s: f64,
        meas: &dyn Measurement,
        prior: &DMatrix<f64>,
        post: &DMatrix<f64>,
    ) {
        self.index.on_update(t_s, meas, prior, post);
        self.info.on_update(t_s, meas, prior, post);
        (self.on_fix)();
    }
}

/// A calibration run by `run` (a covariance run of a fixed profile, or a designer's), observed
/// for the mission index after every fix and the information analysis.
fn run_observed(
    scenario: &Scenario,
    system: &System,
    name: &str,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() + Sync),
    run: RunFn<'_>,
) -> Result<CalibrationRun, StudyError> {
    let p0 = prior_covariance(system);
    let covectors: Vec<&MissCovectors> = missions.iter().flat_map(|m| &m.covectors).collect();
    let mut observer = RunObserver {
        index: IndexObserver {
            model: &system.model,
            history: covectors
                .iter()
                .map(|c| vec![c.index_m2(&system.model, &p0)])
                .collect(),
            covectors,
        },
        info: InformationObserver::new(system.model.prior_sigma()),
        on_fix,
    };
    let record = run(p0, &mut observer).map_err(|source| StudyError::Filter {
        name: name.to_string(),
        source,
    })?;
    // λᵀ J⁺ λ (eq. 4.15) for every mission covector, instrument part only (§6.2).
    let mut named = Vec::new();
    for m in missions {
        for c in &m.covectors {
            for (axis, lam) in [
                ("downrange", &c.downrange_t0),
                ("crossrange", &c.crossrange_t0),
            ] {
                let mut l = lam.clone();
                l.rows_mut(0, crate::model::state::NAV_DIM).fill(0.0);
                named.push((format!("{}/{}/{axis}", m.name, c.form.as_str()), l));
            }
        }
    }
    let observability =
        observer
            .info
            .accumulator()
            .analyse(system.model.layout(), &named, &record.p_final);
    Ok(CalibrationRun {
        name: name.to_string(),
        switches: scenario.switches(name),
        mission: None,
        slew: None,
        record,
        index_history: observer.index.history,
        observability,
    })
}

/// Validate the scenario and run every calibration it lists, in order; a designed slew once
/// per mission.
pub fn run_study(scenario: &Scenario) -> Result<Study, StudyError> {
    run_study_with_progress(scenario, &|| {})
}

/// How many units [`run_study_with_progress`] reports for a valid scenario: one per fix of
/// every calibration run (a designed slew decides once per fix).
pub fn study_units(scenario: &Scenario) -> u64 {
    let Ok(system) = scenario.system() else {
        return 0;
    };
    let fixes = system
        .fixture
        .measurement_times(scenario.calibration.duration_s)
        .len() as u64;
    let runs: u64 = scenario
        .study
        .calibrations
        .iter()
        .map(|name| {
            if Scenario::is_designed(name) {
                scenario.study.missions.len() as u64
            } else {
                1
            }
        })
        .sum();
    runs * fixes
}

/// [`run_study`], calling `on_unit` after every fix of every calibration run (see
/// [`study_units`]); the caller shows progress, the library never prints.
pub fn run_study_with_progress(
    scenario: &Scenario,
    on_unit: &(dyn Fn() + Sync),
) -> Result<Study, StudyError> {
    scenario.validate()?;
    let system = scenario.system()?;
    let (flight, missions) = run_missions(scenario, &system)?;
    let mut calibrations = Vec::new();
    for name in &scenario.study.calibrations {
        if Scenario::is_designed(name) {
            for m in &missions {
                calibrations.push(designed_calibration(
                    scenario, &system, name, m, &missions, on_unit,
                )?);
            }
        } else {
            calibrations.push(calibration_for_missions(
                scenario, &system, name, &missions, on_unit,
            )?);
        }
    }
    Ok(Study {
        scenario: scenario.clone(),
        layout: system.model.layout().clone(),
        model: std::sync::Arc::new(system.model),
        flight,
        missions,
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
    /// One entry per mission and covector form.
    pub missions: Vec<MissionSummary>,
}

/// A downrange/crossrange pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissPair<T> {
    pub downrange: T,
    pub crossrange: T,
}

/// What an instrument covariance leaves of one mission's miss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionResult {
    /// The calibration, or `uncalibrated` for the prior.
    pub calibration: String,
    /// The index `λ_DRᵀ P_ii λ_DR + λ_CRᵀ P_ii λ_CR` (m², Figures 6-9 and 6-10), the 1σ
    /// misses, their correlation and the exact CEP; flat in the JSON.
    #[serde(flatten)]
    pub miss: MissStatistics,
    /// Variance of each miss by instrument-error block (m²), with `correlation` the rest.
    pub budget_m2: MissPair<IndexMap<String, f64>>,
}

/// One mission and covector form in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionSummary {
    /// `slewing` or `stabilized`.
    pub name: String,
    /// `fixed_time` or `ground_impact`.
    pub covector: CovectorForm,
    pub launch_elevation_deg: f64,
    /// WGS-84 geodesic ground range (m).
    pub range_m: f64,
    pub flight_time_s: f64,
    pub burnout_time_s: f64,
    pub burnout_speed_m_s: f64,
    pub apogee_m: f64,
    pub impact_latitude_deg: f64,
    pub impact_longitude_deg: f64,
    /// Miss per unit of each instrument error (m per unit): the instrument part of λ(t₀).
    pub sensitivity: MissPair<StateMap>,
    /// The miss with the prior instrument covariance.
    pub uncalibrated: MissionResult,
    /// The miss after each calibration.
    pub results: Vec<MissionResult>,
}

/// State name → unit.
pub type StateMapStr = IndexMap<String, String>;

/// One calibration in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    pub name: String,
    /// `ideal` or `flown` for calibrations with switches, else null.
    pub switches: Option<SwitchKind>,
    /// The mission a designed slew was designed for, else null.
    pub mission: Option<String>,
    pub duration_s: f64,
    pub fixes: usize,
    pub steps: usize,
    /// 1σ at t = 0.
    pub initial_sigma: StateMap,
    /// 1σ at the end of the calibration.
    pub final_sigma: StateMap,
    /// `log10(σ₀/σ_final)` of every instrument state (the measure of Figures 6-1 to 6-8).
    pub log10_improvement: StateMap,
    /// Prior-free and information figures: spectrum, unobservable combinations, weakest
    /// directions, eq. 4.11/4.15/4.21, log det, strongly correlated pairs.
    pub observability: Observability,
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
                    mission: c.mission.clone(),
                    duration_s: c.record.duration_s,
                    fixes: c.record.n_fixes,
                    steps: c.record.n_steps,
                    initial_sigma: map(s0),
                    final_sigma: map(&sf),
                    log10_improvement: instrument
                        .iter()
                        .map(|&i| (names[i].clone(), (s0[i] / sf[i]).log10()))
                        .collect(),
                    observability: c.observability.clone(),
                }
            })
            .collect();
        Summary {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: self.scenario.clone(),
            states: names,
            units,
            calibrations,
            missions: self.mission_summaries(),
        }
    }

    /// The runs that judge a mission, in the order of the scenario: every undesigned run, and
    /// of each designed slew the one designed for that mission.
    pub fn runs_for_mission<'a>(
        &'a self,
        mission: &'a str,
    ) -> impl Iterator<Item = &'a CalibrationRun> {
        self.calibrations
            .iter()
            .filter(move |c| c.mission.as_deref().is_none_or(|m| m == mission))
    }

    /// (mission, covectors) in the order of [`CalibrationRun::index_history`].
    pub fn mission_covectors(&self) -> Vec<(&MissionRun, &MissCovectors)> {
        self.missions
            .iter()
            .flat_map(|m| m.covectors.iter().map(move |c| (m, c)))
            .collect()
    }

    fn mission_summaries(&self) -> Vec<MissionSummary> {
        let Some(flight) = &self.flight else {
            return Vec::new();
        };
        let model = &self.model;
        let names = self.layout.state_names();
        let instrument = self.layout.instrument_range();
        let p0 = self
            .calibrations
            .first()
            .map(|c| c.record.p_initial.clone())
            .unwrap_or_else(|| {
                nalgebra::DMatrix::from_diagonal(&self.model.prior_sigma().map(|s| s * s))
            });
        let result = |calibration: &str, c: &MissCovectors, p: &DMatrix<f64>| MissionResult {
            calibration: calibration.to_string(),
            miss: c.statistics(model, p),
            budget_m2: MissPair {
                downrange: budget_m2(model, &c.downrange_t0, p),
                crossrange: budget_m2(model, &c.crossrange_t0, p),
            },
        };
        let impact = flight.impact_geodetic();
        self.mission_covectors()
            .into_iter()
            .map(|(m, c)| {
                let sens = |lam: &nalgebra::DVector<f64>| -> StateMap {
                    let li = instrument_part(model, lam);
                    instrument
                        .clone()
                        .zip(li.iter())
                        .map(|(i, v)| (names[i].clone(), *v))
                        .collect()
                };
                MissionSummary {
                    name: m.name.clone(),
                    covector: c.form,
                    launch_elevation_deg: flight.elevation_deg,
                    range_m: flight.ground_range_m(),
                    flight_time_s: flight.flight_time_s(),
                    burnout_time_s: flight.burnout().t_s,
                    burnout_speed_m_s: flight.burnout().v_e.norm(),
                    apogee_m: flight.apogee_m,
                    impact_latitude_deg: impact.latitude_rad.to_degrees(),
                    impact_longitude_deg: impact.longitude_rad.to_degrees(),
                    sensitivity: MissPair {
                        downrange: sens(&c.downrange_t0),
                        crossrange: sens(&c.crossrange_t0),
                    },
                    uncalibrated: result("uncalibrated", c, &p0),
                    results: self
                        .runs_for_mission(&m.name)
                        .map(|cal| result(&cal.name, c, &cal.record.p_final))
                        .collect(),
                }
            })
            .collect()
    }
}

/// One node of the flight, for the trajectory figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightPoint {
    pub time_s: f64,
    /// WGS-84 geodesic distance from the launch point to the point below (m).
    pub ground_range_m: f64,
    /// Geodetic height (m).
    pub altitude_m: f64,
    /// Speed relative to the Earth (m/s).
    pub speed_m_s: f64,
}

impl Study {
    /// Every node of the solved flight (empty without missions).
    pub fn flight_profile(&self) -> Vec<FlightPoint> {
        let Some(flight) = &self.flight else {
            return Vec::new();
        };
        flight
            .nodes
            .iter()
            .map(|n| {
                let g = crate::model::earth::ecef_to_geodetic(&n.x_e);
                FlightPoint {
                    time_s: n.t_s,
                    ground_range_m: crate::mission::geodesic_range_m(&flight.spec.launch, &g),
                    altitude_m: g.height_m,
                    speed_m_s: n.v_e.norm(),
                }
            })
            .collect()
    }
}

/// The platform attitude `C_P^I` of designed calibration `name` (`optimal_slew` or
/// `improved_optimal_slew`, with the scenario's reorientation for the latter) replayed from
/// its rate history `rates` (a `slew_` file), at each of `times_s`: the motion the filter
/// flew, recomputed from the file alone (the rate ramps linearly between rows).
pub fn replayed_slew_attitude(
    scenario: &Scenario,
    name: &str,
    rates: &[(f64, nalgebra::Vector3<f64>)],
    times_s: &[f64],
) -> Result<Vec<nalgebra::Matrix3<f64>>, ScenarioError> {
    use crate::maneuver::AttitudeProfile;
    let system = scenario.system()?;
    let reorient = crate::scenario::calibration(name).and_then(|c| c.reorientation(scenario));
    Ok(
        match crate::maneuver::RateHistory::from_rows(system.fixture.c_site_to_i(), rates, reorient)
        {
            Some(h) => times_s.iter().map(|&t| h.sample(t).c_p_to_i).collect(),
            None => Vec::new(),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::NoObserver;
    use crate::maneuver::AttitudeProfile;

    /// Replaying a designed slew's rate history flies the attitude the greedy design flew,
    /// through the reorientation of the improved slew too.
    #[test]
    fn replayed_slew_attitude_is_the_designed_attitude() {
        let mut scenario = Scenario::default();
        scenario.study.missions = vec!["slewing".into()];
        let system = scenario.system().unwrap();
        let (_, missions) = run_missions(&scenario, &system).unwrap();
        let cov = &missions[0].covectors[0];
        for name in ["optimal_slew", "improved_optimal_slew"] {
            let mut slew = scenario
                .designed_profile(
                    name,
                    &system,
                    vec![cov.downrange_t0.clone(), cov.crossrange_t0.clone()],
                )
                .unwrap();
            crate::filter::run_decided_calibration(
                &system,
                &mut slew,
                &scenario.filter_config(),
                prior_covariance(&system),
                &mut NoObserver,
            )
            .unwrap();
            let times: Vec<f64> = (0..=300).map(|i| i as f64 * 0.1).collect();
            let replayed =
                replayed_slew_attitude(&scenario, name, slew.rate_history(), &times).unwrap();
            for (t, c) in times.iter().zip(&replayed) {
                let d = (c - slew.motion().sample(*t).c_p_to_i).abs().max();
                assert!(d < 1e-9, "{name} at t = {t}: |ΔC| = {d:e}");
            }
        }
    }

    #[test]
    fn study_units_count_every_fix_of_every_run() {
        let scenario = Scenario::default();
        let count = std::sync::atomic::AtomicU64::new(0);
        run_study_with_progress(&scenario, &|| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
        assert_eq!(count.into_inner(), study_units(&scenario));
    }
}
