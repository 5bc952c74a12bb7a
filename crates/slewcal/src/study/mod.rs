//! A study: every calibration a scenario lists, run through the covariance filter, judged by
//! every mission it lists — the per-state measure of thesis Figures 6-1 to 6-8 (log10 of each
//! 1σ and its improvement over the prior), the mission index of Figures 6-9 and 6-10
//! (`Σ_k λ_kᵀ P_ii λ_k` after every fix, §6.2), the 1σ misses, CEP and error budget.
//!
//! [`Summary`] is the stable interface written to `summary.json`; later capabilities add
//! fields to it, never rename them.
//!
//! This file owns the study's types and the summary ([`Study::summary`]: 1σ, log10
//! improvement, the miss statistics and budget of every mission and calibration). The rest by
//! concern: running the calibrations and missions in [`run`] (re-exported here), the files a
//! study writes in [`files`], a calibration made ready to fly again in [`prepare`], the Monte
//! Carlo in [`montecarlo`], the §3.3 orientation design in [`orient`], and one calibration's
//! simulated data set and its estimate from recorded data in [`pipeline`].

use crate::analysis::Observability;
use crate::filter::{CalibrationRecord, FilterError};
use crate::maneuver::SwitchKind;
use crate::mission::{
    budget_m2, instrument_part, CovectorForm, Flight, MissCovectors, MissStatistics, MissionError,
    MissionRun,
};
use crate::model::earth::SiteGravity;
use crate::model::instrument::ErrorModel;
use crate::model::state::{BlockKind, StateLayout};
use crate::scenario::{Scenario, ScenarioError};
use indexmap::IndexMap;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

pub mod design;
pub mod designed;
pub mod files;
pub mod handheld_design;
pub mod missions;
pub mod montecarlo;
pub mod orient;
pub mod pipeline;
pub mod prepare;
pub mod run;
pub mod sweep;
pub mod table_design;

pub use designed::designed_mission;
pub use missions::{run_missions, run_missions_study};
pub use run::{
    replayed_slew_attitude, run_calibration_for_missions, run_calibration_judged,
    run_calibration_judged_with_progress, run_designed_calibration, run_named_calibration,
    run_study, run_study_with_progress, study_units,
};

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
    /// The floor of a designed calibration's maneuver class could not be computed.
    #[error("calibration `{name}`: its floor: {source}")]
    Floor {
        name: String,
        #[source]
        source: crate::design::floor::FloorError,
    },
    /// A designed calibration's run kept no rate history (a designer that decided nothing).
    #[error("calibration `{name}`: the designer returned no rate history")]
    NoDesignedSlew { name: String },
    /// The progress callback stopped the run ([`crate::progress`]).
    #[error("{}", crate::progress::CANCELLED)]
    Cancelled,
}

/// The mission of a run designed for every mission together (`design_for = "joint"`).
pub const JOINT: &str = "joint";

/// Whether `mission` judges a run designed for `designed_for` (the run's
/// [`CalibrationRun::mission`]): every undesigned run (`None`), a run designed for that
/// mission, and a run designed for every mission together ([`JOINT`]).
pub fn judges_mission(designed_for: Option<&str>, mission: &str) -> bool {
    designed_for.is_none_or(|m| m == mission || m == JOINT)
}

/// One calibration's run.
#[derive(Debug, Clone)]
pub struct CalibrationRun {
    pub name: String,
    /// How the orientation changes, for calibrations with switches.
    pub switches: Option<SwitchKind>,
    /// The mission a designed slew was designed for ([`JOINT`] for every mission together).
    pub mission: Option<String>,
    /// The rate history `(t, ω)` of a designed slew.
    pub slew: Option<Vec<(f64, nalgebra::Vector3<f64>)>>,
    pub record: CalibrationRecord,
    /// Prior-free and information analysis of the run (thesis §4.1–4.2).
    pub observability: Observability,
    /// Mission index (m²) at t = 0 and after every fix, per entry of
    /// [`Study::mission_covectors`] (mission × covector form).
    pub index_history: Vec<Vec<f64>>,
    /// What an optimizing designer reported, with its class's floor.
    pub design: Option<DesignReport>,
    /// The ideal reorientations of a designed slew, `(t, rotation vector in platform axes,
    /// rad)` (the `reorient_` file; empty for flown motion).
    pub reorientations: Vec<(f64, nalgebra::Vector3<f64>)>,
}

/// The ideal reorientations a designed motion applies, `(t, rotation vector)`, for its
/// `reorient_` file.
pub fn ideal_reorientations(
    motion: &crate::maneuver::RateHistory,
) -> Vec<(f64, nalgebra::Vector3<f64>)> {
    motion
        .reorientations()
        .iter()
        .filter(|r| r.kind == SwitchKind::Ideal)
        .map(|r| (r.t_s, r.rotation_p))
        .collect()
}

/// An optimized design's report (summary.json `design`): the designer's summary and the floor
/// of its maneuver class for each mission designed for ([`crate::design::floor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct DesignReport {
    #[serde(flatten)]
    pub summary: crate::design::optimized::DesignSummary,
    /// The class's floor (m²) for the design covector form of each mission designed for
    /// (in the order of `missions`).
    pub floor_index_m2: Vec<f64>,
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
    /// The fixture's measurements.
    pub measurements: Vec<MeasurementSummary>,
}

/// State name → value, in layout order.
pub type StateMap = IndexMap<String, f64>;

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Summary {
    pub slewcal_version: String,
    /// Every resolved scenario value.
    pub scenario: Scenario,
    /// The calibration's gravity at the site (`earth.gravity`, the survey), beside WGS-84
    /// normal gravity.
    pub gravity: SiteGravity,
    /// State names in layout order.
    pub states: Vec<String>,
    /// Unit of each state (`1` = dimensionless).
    pub units: StateMapStr,
    /// The unit each state is shown in (°/h, µg, ppm, arcsec, µg/g², cm, ms, …) and the
    /// factor from its SI unit: `shown = si · per_si`.
    #[serde(default)]
    pub display_unit: IndexMap<String, ShownUnit>,
    /// The fixture's measurements: kind, 1σ and unit of each.
    #[serde(default)]
    pub measurements: Vec<MeasurementSummary>,
    /// Every instrument block and its states, in layout order.
    #[serde(default)]
    pub blocks: IndexMap<String, Vec<String>>,
    pub calibrations: Vec<CalibrationSummary>,
    /// One entry per mission and covector form.
    pub missions: Vec<MissionSummary>,
}

/// A display unit in `summary.json` ([`crate::model::instrument::DisplayUnit`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ShownUnit {
    pub name: String,
    pub per_si: f64,
}

/// One measurement the fixture offers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MeasurementSummary {
    pub kind: String,
    pub sigma: f64,
    pub unit: String,
}

/// A downrange/crossrange pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct MissPair<T> {
    pub downrange: T,
    pub crossrange: T,
}

/// What an instrument covariance leaves of one mission's miss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CalibrationSummary {
    pub name: String,
    /// `ideal` or `flown` for calibrations with switches, else null.
    pub switches: Option<SwitchKind>,
    /// The mission a designed slew was designed for (`joint` for every mission together),
    /// else null.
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
    /// An optimized design's report (absent for the other calibrations).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub design: Option<DesignReport>,
}

impl Study {
    /// The study of `scenario` on its `system`: the flight and missions solved, the
    /// calibrations run.
    pub fn new(
        scenario: Scenario,
        system: crate::filter::System,
        flight: Option<Flight>,
        missions: Vec<MissionRun>,
        calibrations: Vec<CalibrationRun>,
    ) -> Study {
        // The fixture's measurements as `summary.json` lists them.
        let measurements = system
            .fixture
            .measurements()
            .iter()
            .map(|m| MeasurementSummary {
                kind: m.kind().to_string(),
                sigma: m.sigma(),
                unit: m.unit().to_string(),
            })
            .collect();
        Study {
            scenario,
            layout: system.model.layout().clone(),
            model: std::sync::Arc::new(system.model),
            flight,
            missions,
            calibrations,
            measurements,
        }
    }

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
                    design: c.design.clone(),
                }
            })
            .collect();
        Summary {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            scenario: self.scenario.clone(),
            gravity: self.scenario.site_gravity(),
            states: names,
            units,
            display_unit: (0..self.layout.dim())
                .map(|i| {
                    let d = self.model.display_unit(i);
                    (
                        self.layout.state(i).expect("index in layout").0,
                        ShownUnit {
                            name: d.name.to_string(),
                            per_si: d.per_si,
                        },
                    )
                })
                .collect(),
            measurements: self.measurements.clone(),
            blocks: self
                .layout
                .instrument_blocks()
                .map(|b| {
                    let states = (0..b.range.len()).map(|k| b.state_name(k)).collect();
                    (b.name.clone(), states)
                })
                .collect(),
            calibrations,
            missions: self.mission_summaries(),
        }
    }

    /// The runs a mission judges ([`judges_mission`]), in the order of the scenario: every
    /// undesigned run, and of each designed slew the one designed for that mission or the one
    /// designed for every mission ([`JOINT`]).
    pub fn runs_for_mission<'a>(
        &'a self,
        mission: &'a str,
    ) -> impl Iterator<Item = &'a CalibrationRun> {
        self.calibrations
            .iter()
            .filter(move |c| judges_mission(c.mission.as_deref(), mission))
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
            .unwrap_or_else(|| self.model.prior_covariance());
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
