//! A sweep: one job (a study, a design or a Monte Carlo) run at every point of a grid of
//! scenario overrides, and the table of what each point gave — the trade study of how the
//! mission index moves with a key. It owns no equations: each point is the job's own run
//! ([`crate::study::run_study`], [`crate::study::design::design_slew`],
//! [`crate::study::montecarlo::run_montecarlo`]) on the base scenario with the point's keys set
//! ([`Scenario::with_keys`]).
//!
//! * [`grid`]: the points (a varied key's values `V1,V2,…` or `LO:HI:N[:log]`, the Cartesian
//!   grid, a points CSV) and every point's scenario, each key checked against its declared
//!   range before anything runs;
//! * [`table`]: the per-point results ([`SweepTable`]), `sweep.csv` (written and read back for
//!   a resumed sweep), `sweep.json` ([`SweepReport`]) and the best point;
//! * this file: the job ([`Job`], [`JobOptions`]), one point's run ([`run_point`]: its results
//!   as named numbers, [`PointValues`], by [`summary_columns`] and its kin) and the sweep's
//!   ([`run_sweep`]: the points in parallel with rayon, each point's result independent of the
//!   thread count and gathered in point order).
//!
//! A point is self-contained: its base scenario's TOML text, its overrides and the job's
//! options are all it needs ([`run_point_text`]), so a caller may run points anywhere (other
//! processes, other machines) and gather them into the same table.

pub mod csv;
pub mod grid;
pub mod table;

pub use grid::{Axis, SweepGrid};
pub use table::{Outcome, SweepReport, SweepTable};

use crate::scenario::{Scenario, ScenarioError};
use crate::sim::montecarlo::{MonteCarloConfig, MonteCarloReport};
use crate::study::files::file_stem;
use crate::study::{judges_mission, StudyError, Summary};
use serde::{Deserialize, Serialize};

/// What a sweep runs at each point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Job {
    /// Every calibration of the scenario, judged by its missions (`run_study`).
    Study,
    /// One optimized slew, beside the thesis's maneuvers (`design_slew`).
    Design,
    /// A Monte Carlo of one calibration (`run_montecarlo`).
    Montecarlo,
}

impl Job {
    pub const ALL: [Job; 3] = [Job::Study, Job::Design, Job::Montecarlo];

    pub fn as_str(self) -> &'static str {
        match self {
            Job::Study => "study",
            Job::Design => "design",
            Job::Montecarlo => "montecarlo",
        }
    }

    /// The job named `name` (`study`, `design`, `montecarlo`).
    pub fn from_name(name: &str) -> Option<Job> {
        Job::ALL.into_iter().find(|j| j.as_str() == name)
    }
}

/// The job's settings beyond the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct JobOptions {
    /// The Monte Carlo's calibration (default: the scenario's first).
    pub calibration: Option<String>,
    /// The mission a designed slew is designed for (default: the first listed).
    pub mission: Option<String>,
    /// Monte Carlo runs per point.
    pub runs: usize,
    /// Monte Carlo seed: run k of every point draws from the stream (seed, k).
    pub seed: u64,
    /// Passes of each Monte Carlo run's estimate.
    pub passes: usize,
}

impl Default for JobOptions {
    fn default() -> Self {
        JobOptions {
            calibration: None,
            mission: None,
            runs: 50,
            seed: 1,
            passes: 1,
        }
    }
}

/// Why a sweep could not start.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A varied key's values could not be read.
    #[error("sweep key `{key}` = `{spec}`: {message}")]
    Spec {
        key: String,
        spec: String,
        message: String,
    },
    /// A points file's line could not be read (1-based).
    #[error("points file line {line}: {message}")]
    Points { line: usize, message: String },
    #[error("sweep key `{key}` is varied twice")]
    Repeated { key: String },
    #[error("the sweep has no points: {0}")]
    NoPoints(String),
    /// A point's scenario is not valid: `source` names the key and its allowed range.
    #[error("sweep point {point} ({overrides})")]
    Point {
        point: usize,
        overrides: String,
        #[source]
        source: Box<ScenarioError>,
    },
    /// An option of the job (`runs`, `calibration`, `mission`) out of its range.
    #[error(transparent)]
    Argument(Box<StudyError>),
    /// A results table read back for a resumed sweep is not of this sweep.
    #[error("cannot resume from the sweep's table: {0}")]
    Resume(String),
}

/// A sweep ready to run: the base scenario, the grid, every point's scenario (checked) and
/// the job.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub base: Scenario,
    pub grid: SweepGrid,
    pub scenarios: Vec<Scenario>,
    pub job: Job,
    pub options: JobOptions,
}

impl SweepPlan {
    /// Check every point's keys ([`SweepGrid::scenarios`]) and the job's options.
    pub fn new(
        base: &Scenario,
        grid: SweepGrid,
        job: Job,
        options: JobOptions,
    ) -> Result<SweepPlan, SweepError> {
        base.validate()
            .map_err(|e| SweepError::Argument(Box::new(StudyError::Scenario(e))))?;
        check_options(base, job, &options).map_err(|e| SweepError::Argument(Box::new(e)))?;
        let scenarios = grid.scenarios(base)?;
        Ok(SweepPlan {
            base: base.clone(),
            grid,
            scenarios,
            job,
            options,
        })
    }

    /// Point `i`'s overrides, as `(key, value)`.
    pub fn overrides(&self, i: usize) -> Vec<(String, toml::Value)> {
        self.grid.overrides(&self.base, i)
    }

    /// An empty table of this sweep's points (every point not run yet).
    pub fn table(&self) -> SweepTable {
        SweepTable {
            job: self.job,
            keys: self.grid.keys.clone(),
            points: (0..self.scenarios.len())
                .map(|i| table::SweepPoint {
                    overrides: self.overrides(i).into_iter().map(|(_, v)| v).collect(),
                    outcome: Outcome::NotRun,
                })
                .collect(),
        }
    }
}

/// The job's options against the base scenario: a Monte Carlo's runs, passes and calibration.
fn check_options(base: &Scenario, job: Job, o: &JobOptions) -> Result<(), StudyError> {
    let arg = |name: &str, value: String, allowed: &str| StudyError::Argument {
        name: name.into(),
        value,
        allowed: allowed.into(),
    };
    if let Some(m) = &o.mission {
        if !base.study.missions.contains(m) {
            return Err(arg(
                "mission",
                m.clone(),
                &format!("one of study.missions: {}", base.study.missions.join(", ")),
            ));
        }
    }
    if job == Job::Montecarlo {
        if !(1..=1_000_000).contains(&o.runs) {
            return Err(arg("runs", o.runs.to_string(), "1 ≤ runs ≤ 1000000"));
        }
        if !(1..=100).contains(&o.passes) {
            return Err(arg("passes", o.passes.to_string(), "1 ≤ passes ≤ 100"));
        }
        let name = montecarlo_calibration(base, o);
        if !crate::scenario::calibration_names().contains(&name.as_str()) {
            return Err(arg(
                "calibration",
                name,
                &crate::scenario::calibration_names().join(", "),
            ));
        }
    }
    Ok(())
}

/// The Monte Carlo's calibration: the option's, else the scenario's first.
fn montecarlo_calibration(scenario: &Scenario, o: &JobOptions) -> String {
    o.calibration
        .clone()
        .or_else(|| scenario.study.calibrations.first().cloned())
        .unwrap_or_else(|| "baseball_stitch".into())
}

/// One point's results, as named numbers (the columns of `sweep.csv`).
pub type PointValues = Vec<(String, f64)>;

/// Run `job` on `scenario` (a point's): its results as named numbers ([`PointValues`]).
pub fn run_point(
    scenario: &Scenario,
    job: Job,
    options: &JobOptions,
) -> Result<PointValues, StudyError> {
    match job {
        Job::Study => Ok(summary_columns(
            &crate::study::run_study(scenario)?.summary(),
        )),
        Job::Design => {
            let request = crate::study::design::DesignRequest {
                mission: options.mission.clone(),
                joint: false,
                reorientations: scenario.optimized_slew.reorientations as usize,
                seed: None,
                random_starts: None,
            };
            let o = crate::study::design::design_slew(scenario, &request, None)?;
            let system = o.scenario.system()?;
            let mut runs = vec![o.design];
            runs.extend(o.others);
            let study = crate::study::Study::new(o.scenario, system, o.flight, o.missions, runs);
            Ok(summary_columns(&study.summary()))
        }
        Job::Montecarlo => {
            let config = MonteCarloConfig {
                runs: options.runs,
                seed: options.seed,
                missions: !scenario.study.missions.is_empty(),
                passes: options.passes,
                ..MonteCarloConfig::default()
            };
            let name = montecarlo_calibration(scenario, options);
            let report = crate::study::montecarlo::run_montecarlo(
                scenario,
                &name,
                options.mission.as_deref(),
                &config,
                &crate::progress::go_on,
            )?;
            Ok(montecarlo_columns(&report))
        }
    }
}

/// [`run_point`] from the base scenario's TOML text and the point's overrides: what a point
/// shipped elsewhere carries. The scenario is parsed and the keys set as [`SweepPlan::new`]
/// does, so the point's scenario is the one the plan checked.
pub fn run_point_text(
    scenario_toml: &str,
    overrides: &[(String, toml::Value)],
    job: Job,
    options: &JobOptions,
) -> Result<PointValues, StudyError> {
    let base = Scenario::from_toml_str(scenario_toml)?;
    let scenario = base.with_keys(overrides)?;
    run_point(&scenario, job, options)
}

/// One calibration's and mission's miss, as the four columns `<calibration>/<mission>/<form>/`
/// `index_m2`, `sigma_dr_m`, `sigma_cr_m`, `cep_m`.
fn push_miss(
    out: &mut PointValues,
    calibration: &str,
    m: &crate::study::MissionSummary,
    miss: &crate::mission::MissStatistics,
) {
    let p = format!("{calibration}/{}/{}", m.name, m.covector.as_str());
    out.push((format!("{p}/index_m2"), miss.index_m2));
    out.push((format!("{p}/sigma_dr_m"), miss.sigma_downrange_m));
    out.push((format!("{p}/sigma_cr_m"), miss.sigma_crossrange_m));
    out.push((format!("{p}/cep_m"), miss.cep_m));
}

/// A study's columns: the uncalibrated miss of every mission and covector form, then per
/// calibration run the miss of every mission it is judged by (`<calibration>/<mission>/<form>/`
/// `index_m2`, `sigma_dr_m`, `sigma_cr_m`, `cep_m`), then per run the final 1σ of every state
/// (`<run stem>/final_sigma/<state>`, the stem as `sigma_<stem>.csv`'s).
pub fn summary_columns(summary: &Summary) -> PointValues {
    let mut out = Vec::new();
    for m in &summary.missions {
        push_miss(&mut out, "uncalibrated", m, &m.uncalibrated.miss);
    }
    for c in &summary.calibrations {
        for m in &summary.missions {
            if !judges_mission(c.mission.as_deref(), &m.name) {
                continue;
            }
            if let Some(r) = m.results.iter().find(|r| r.calibration == c.name) {
                push_miss(&mut out, &c.name, m, &r.miss);
            }
        }
    }
    for c in &summary.calibrations {
        let stem = c.file_stem();
        for (state, v) in &c.final_sigma {
            out.push((format!("{stem}/final_sigma/{state}"), *v));
        }
    }
    out
}

/// A Monte Carlo's columns (`<stem>` its calibration's, as `montecarlo_<stem>.json`'s):
/// `<stem>/nees_mean`, `<stem>/nees_consistent` (1 inside the χ² 99 % interval, 0 outside),
/// `<stem>/nis_mean`; per mission and form `<stem>/<mission>/<form>/` `index_m2` (the
/// covariance's σ_DR² + σ_CR²), `sigma_dr_m`, `sigma_cr_m`, and the sample's
/// `sample_index_m2` (RMS_DR² + RMS_CR²), `rms_dr_m`, `rms_cr_m`; per instrument state the
/// filter's final 1σ `<stem>/final_sigma/<state>` and the sample RMS
/// `<stem>/sample_rms/<state>`.
pub fn montecarlo_columns(r: &MonteCarloReport) -> PointValues {
    let stem = file_stem(&r.calibration, r.mission.as_deref());
    let mut out = vec![
        (format!("{stem}/nees_mean"), r.nees.instrument_mean),
        (
            format!("{stem}/nees_consistent"),
            if r.nees.consistent { 1.0 } else { 0.0 },
        ),
        (format!("{stem}/nis_mean"), r.nis_mean),
    ];
    for m in &r.missions {
        let p = format!("{stem}/{}/{}", m.mission, m.covector.as_str());
        let (s_dr, s_cr) = (
            m.predicted_sigma_downrange_m,
            m.predicted_sigma_crossrange_m,
        );
        let (r_dr, r_cr) = (m.sample_rms_downrange_m, m.sample_rms_crossrange_m);
        out.push((format!("{p}/index_m2"), s_dr * s_dr + s_cr * s_cr));
        out.push((format!("{p}/sigma_dr_m"), s_dr));
        out.push((format!("{p}/sigma_cr_m"), s_cr));
        out.push((format!("{p}/sample_index_m2"), r_dr * r_dr + r_cr * r_cr));
        out.push((format!("{p}/rms_dr_m"), r_dr));
        out.push((format!("{p}/rms_cr_m"), r_cr));
    }
    for s in &r.states {
        out.push((format!("{stem}/final_sigma/{}", s.name), s.predicted_sigma));
    }
    for s in &r.states {
        out.push((format!("{stem}/sample_rms/{}", s.name), s.sample_rms));
    }
    out
}

/// Run the points `todo` of `plan` in parallel (rayon), each point's run independent of the
/// others and of the thread count. `on_point(i, outcome)` is called as each finishes (from
/// worker threads); a `Break` stops the sweep: points under way finish, the others are not
/// started. A failed point's outcome is its error's text, and the others go on. Returns the
/// finished points' outcomes, in point order.
pub fn run_sweep(
    plan: &SweepPlan,
    todo: &[usize],
    on_point: &(dyn Fn(usize, &Outcome) -> std::ops::ControlFlow<()> + Sync),
) -> Vec<(usize, Outcome)> {
    use rayon::prelude::*;
    let stop = std::sync::atomic::AtomicBool::new(false);
    todo.par_iter()
        // One point per task: points differ in cost (a design is 100× a study).
        .with_max_len(1)
        .filter_map(|&i| {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                return None;
            }
            let outcome = Outcome::of(run_point(&plan.scenarios[i], plan.job, &plan.options));
            if on_point(i, &outcome).is_break() {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            Some((i, outcome))
        })
        .collect()
}
