//! Running a study: the scenario's missions solved ([`super::missions`]), each calibration run
//! through the covariance filter (a fixed profile, or a designed slew's design for one mission
//! or for all of them jointly, chosen in one place, `designed_run` of [`super::designed`]),
//! observed after every fix for the mission index `Σ_k λ_kᵀ P_ii λ_k` (§6.2, Figures 6-9 and 6-10) and for the
//! information analysis, with the prior-free `λᵀ J⁺ λ` of every mission covector (eq. 4.15;
//! [`crate::analysis`]). Every `run_` function validates the scenario first.

use super::designed::{design_report, designed_run, DesignedRun};
use super::missions::solve_missions;
use super::{CalibrationRun, Study, StudyError};
use crate::analysis::InformationObserver;
use crate::design::EvaluationProgress;
use crate::filter::{prior_covariance, CalibrationRecord, FilterError, FilterObserver, System};
use crate::mission::{MissCovectors, MissionRun};
use crate::model::instrument::ErrorModel;
use crate::model::measurement::Measurement;
use crate::progress::{go_on, ControlFlow};
use crate::scenario::{Scenario, ScenarioError};
use nalgebra::DMatrix;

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

/// Run one named calibration of a scenario on its system (no mission index). The scenario is
/// validated first, as by every `run_` function here.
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
    scenario.validate()?;
    calibration_for_missions(scenario, system, name, missions, &go_on)
}

pub(super) fn calibration_for_missions(
    scenario: &Scenario,
    system: &System,
    name: &str,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<CalibrationRun, StudyError> {
    let profile = scenario
        .profile(name, system)
        .ok_or_else(|| ScenarioError::Range {
            key: "study.calibrations".into(),
            value: format!("\"{name}\""),
            allowed: "a known calibration name (designed slews need a mission)".into(),
        })?;
    let config = scenario.filter_config();
    run_observed(scenario, system, name, missions, on_fix, &mut |p0, obs| {
        crate::filter::run_calibration(system, profile.as_ref(), &config, p0, obs)
    })
}

/// The calibration kind called `name`, or [`StudyError::Argument`] naming `calibration` and
/// the known names.
pub(crate) fn calibration_kind(
    name: &str,
) -> Result<&'static dyn crate::scenario::CalibrationKind, StudyError> {
    crate::scenario::calibration(name).ok_or_else(|| StudyError::Argument {
        name: "calibration".into(),
        value: format!("\"{name}\""),
        allowed: format!("one of {}", crate::scenario::calibration_names().join(", ")),
    })
}

/// Calibration `name` of `scenario`, judged by every mission it lists: a designed kind is
/// designed as `designed_run` chooses (for `mission`, default the first listed, or for every
/// mission jointly), any other flies its profile. An unknown name is [`StudyError::Argument`]
/// naming `calibration`, before any mission is solved.
pub fn run_calibration_judged(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
) -> Result<CalibrationRun, StudyError> {
    run_calibration_judged_with_progress(scenario, system, name, mission, &go_on)
}

/// [`run_calibration_judged`], calling `on_unit` after every fix of the calibration's run (one
/// per time of the fixture's schedule; a designed slew's design decides once per fix); a
/// `Break` stops the run at that fix: [`StudyError::Cancelled`].
pub fn run_calibration_judged_with_progress(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<CalibrationRun, StudyError> {
    let kind = calibration_kind(name)?;
    scenario.validate()?;
    let (_, missions) = solve_missions(scenario, system)?;
    if kind.designed() {
        designed_calibration(scenario, system, name, mission, &missions, on_unit, None)
    } else {
        calibration_for_missions(scenario, system, name, &missions, on_unit)
    }
}

/// Design a calibration (`optimal_slew`, `improved_optimal_slew`, `optimized_slew`) for
/// `mission`, one of `missions`, with the covectors of the scenario's design form, and run it
/// observed for every one of `missions`. A calibration the scenario designs for every mission
/// jointly is [`StudyError::Argument`] naming `mission` (`designed_run`).
pub fn run_designed_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: &MissionRun,
    missions: &[MissionRun],
) -> Result<CalibrationRun, StudyError> {
    scenario.validate()?;
    designed_calibration(
        scenario,
        system,
        name,
        Some(&mission.name),
        missions,
        &go_on,
        None,
    )
}

/// Designed calibration `name`, designed as [`designed_run`] chooses and run observed for
/// every one of `missions`.
pub(super) fn designed_calibration(
    scenario: &Scenario,
    system: &System,
    name: &str,
    mission: Option<&str>,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() -> ControlFlow<()> + Sync),
    on_evaluation: Option<EvaluationProgress>,
) -> Result<CalibrationRun, StudyError> {
    let designed = designed_run(scenario, system, name, mission, missions)?;
    run_designer(scenario, system, designed, missions, on_fix, on_evaluation)
}

/// Run a designed calibration observed for every mission, and keep its motion,
/// reorientations and report.
pub(super) fn run_designer(
    scenario: &Scenario,
    system: &System,
    designed: DesignedRun<'_>,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() -> ControlFlow<()> + Sync),
    on_evaluation: Option<EvaluationProgress>,
) -> Result<CalibrationRun, StudyError> {
    let DesignedRun {
        name,
        mut designer,
        mission,
        judged,
    } = designed;
    if let Some(p) = on_evaluation {
        designer.set_progress(p);
    }
    let config = scenario.filter_config();
    let mut run = run_observed(scenario, system, &name, missions, on_fix, &mut |p0, obs| {
        designer.design(system, &config, p0, obs)
    })?;
    run.mission = Some(mission);
    run.slew = Some(designer.motion().rows().to_vec());
    run.reorientations = super::ideal_reorientations(designer.motion());
    if let Some(mut summary) = designer.design_summary() {
        summary.missions = judged.iter().map(|m| m.name.clone()).collect();
        run.design = Some(design_report(scenario, system, &name, summary, &judged)?);
    }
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
    /// Told after every fix (progress); a `Break` stops the run at once.
    on_fix: &'a (dyn Fn() -> ControlFlow<()> + Sync),
    stop: bool,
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
        self.stop = (self.on_fix)().is_break();
    }
    fn stop_requested(&self) -> bool {
        self.stop
    }
}

/// A calibration run by `run` (a covariance run of a fixed profile, or a designer's), observed
/// for the mission index after every fix and the information analysis.
pub(super) fn run_observed(
    scenario: &Scenario,
    system: &System,
    name: &str,
    missions: &[MissionRun],
    on_fix: &(dyn Fn() -> ControlFlow<()> + Sync),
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
        stop: false,
    };
    let record = run(p0, &mut observer).map_err(|source| match source {
        FilterError::Cancelled => StudyError::Cancelled,
        source => StudyError::Filter {
            name: name.to_string(),
            source,
        },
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
        design: None,
        reorientations: Vec::new(),
    })
}

/// Validate the scenario and run every calibration it lists, in order; a designed slew once
/// per mission, or once for all of them when the scenario designs it jointly
/// (`designed_run`).
pub fn run_study(scenario: &Scenario) -> Result<Study, StudyError> {
    run_study_with_progress(scenario, &go_on)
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
            if scenario.designs_jointly(name) {
                1
            } else if Scenario::is_designed(name) {
                scenario.study.missions.len() as u64
            } else {
                1
            }
        })
        .sum();
    runs * fixes
}

/// [`run_study`], calling `on_unit` after every fix of every calibration run (see
/// [`study_units`]); the caller shows progress, the library never prints. A `Break` from
/// `on_unit` stops the study at that fix: [`StudyError::Cancelled`] ([`crate::progress`]).
pub fn run_study_with_progress(
    scenario: &Scenario,
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Study, StudyError> {
    scenario.validate()?;
    let system = scenario.system()?;
    let (flight, missions) = solve_missions(scenario, &system)?;
    // Every run the study makes, in report order: a designed slew once per mission, or once
    // for every mission when the scenario designs it jointly. The runs are independent, so
    // they run in parallel (rayon); the results keep this order, and the first failing run in
    // it is the error returned.
    let runs: Vec<(&str, Option<&str>)> = scenario
        .study
        .calibrations
        .iter()
        .flat_map(|name| {
            let name = name.as_str();
            if Scenario::is_designed(name) && !scenario.designs_jointly(name) {
                missions
                    .iter()
                    .map(|m| (name, Some(m.name.as_str())))
                    .collect::<Vec<_>>()
            } else {
                vec![(name, None)]
            }
        })
        .collect();
    let calibrations = {
        use rayon::prelude::*;
        runs.par_iter()
            .map(|&(name, mission)| {
                if Scenario::is_designed(name) {
                    designed_calibration(scenario, &system, name, mission, &missions, on_unit, None)
                } else {
                    calibration_for_missions(scenario, &system, name, &missions, on_unit)
                }
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?
    };
    Ok(Study::new(
        scenario.clone(),
        system,
        flight,
        missions,
        calibrations,
    ))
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
    use crate::mission::CovectorForm;
    use crate::study::missions::run_missions;

    /// The study's runs go in parallel, and a `Break` still stops them all: every run makes
    /// at most one callback after the first `Break` (the fix at which it hears it), so a break
    /// at fix 5 of the default study's 6 × 74 fixes ends after at most 5 + 6, and the caller
    /// gets `Cancelled`. Without a break every fix is counted once.
    #[test]
    fn prop_a_break_stops_every_run_of_the_study() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let scenario = Scenario::default();
        let units = study_units(&scenario);
        let runs = 6;
        assert_eq!(units, runs * 74, "the default study's runs × fixes");
        let counted = AtomicU64::new(0);
        run_study_with_progress(&scenario, &|| {
            counted.fetch_add(1, Ordering::Relaxed);
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(counted.load(Ordering::Relaxed), units);

        let calls = AtomicU64::new(0);
        let e = run_study_with_progress(&scenario, &|| {
            if calls.fetch_add(1, Ordering::Relaxed) + 1 >= 5 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap_err();
        assert!(matches!(e, StudyError::Cancelled), "{e}");
        let told = calls.load(Ordering::Relaxed);
        assert!((5..=5 + runs).contains(&told), "{told} callbacks");
    }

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
            // Independently: the rates through the slew file's text, and `Ċ = C [ω×]`
            // integrated here by RK4 (steps of 1 ms ending at the rows) with the rate ramped
            // linearly between rows, up to the improved slew's reorientation (whose jump the
            // file does not hold). Measured: 1.2e-7 (optimal) and 7.5e-8 (improved) over the
            // run, the same with 0.25 ms steps — so it is the motion model's own error, the
            // fourth-order Magnus rotation over 25 ms knots (maneuver::ramp), 0.025″, shared by
            // the covariance run and the truth; the bound is 4× it.
            let rows = crate::sim::recorded::parse_rate_csv(
                &crate::sim::recorded::format_rate_csv(slew.rate_history()),
            )
            .unwrap();
            let reorient_t = crate::scenario::calibration(name)
                .and_then(|k| k.reorientation(&scenario))
                .map_or(f64::INFINITY, |r| r.t_s);
            let t_last = rows.last().unwrap().0.min(reorient_t);
            let rate = |t: f64| {
                let i = rows.partition_point(|r| r.0 <= t).clamp(1, rows.len() - 1);
                let ((t0, w0), (t1, w1)) = (rows[i - 1], rows[i]);
                w0 + (w1 - w0) * ((t - t0) / (t1 - t0))
            };
            let skew = |w: nalgebra::Vector3<f64>| w.cross_matrix();
            let f = |t: f64, c: &nalgebra::Matrix3<f64>| c * skew(rate(t));
            let h: f64 = 1e-3;
            let mut c = system.fixture.c_site_to_i();
            let mut t = 0.0;
            let mut worst: f64 = 0.0;
            let checks: Vec<f64> = times.iter().copied().filter(|x| *x < t_last).collect();
            let replayed = replayed_slew_attitude(&scenario, name, &rows, &checks).unwrap();
            for (tc, c_rep) in checks.iter().zip(&replayed) {
                while t < *tc - 1e-12 {
                    // Steps end at the rows, where the ramped rate has its kinks.
                    let next_row = rows[rows
                        .partition_point(|r| r.0 <= t + 1e-12)
                        .min(rows.len() - 1)]
                    .0;
                    let end = if next_row > t + 1e-12 {
                        tc.min(next_row)
                    } else {
                        *tc
                    };
                    let step = h.min(end - t);
                    let k1 = f(t, &c);
                    let k2 = f(t + step / 2.0, &(c + k1 * (step / 2.0)));
                    let k3 = f(t + step / 2.0, &(c + k2 * (step / 2.0)));
                    let k4 = f(t + step, &(c + k3 * step));
                    c += (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (step / 6.0);
                    t += step;
                }
                let d = (c_rep - c).abs().max();
                worst = worst.max(d);
            }
            println!(
                "{name}: worst |C_replay − C_rk4| = {worst:e} over {} times",
                checks.len()
            );
            assert!(worst < 5e-7, "{name}: |C_replay − C_rk4| = {worst:e}");
            assert!(checks.len() > 100, "{name}: {} checked times", checks.len());
        }
    }

    /// An unvalidated scenario is an error naming the key, not a panic in the engines (the
    /// covector sweep panics outside 1 … 16 Gauss points and beyond 8 covector columns).
    #[test]
    fn unvalidated_scenarios_are_errors() {
        let mut scenario = Scenario::default();
        scenario.study.missions = vec!["slewing".into()];
        let system = scenario.system().unwrap();
        let key_of = |e: StudyError| match e {
            StudyError::Scenario(ScenarioError::Range { key, .. }) => key,
            e => panic!("{e}"),
        };
        let mut s = scenario.clone();
        s.mission.covector_gauss_points = 0;
        let e = run_missions(&s, &system).unwrap_err();
        assert_eq!(key_of(e), "mission.covector_gauss_points");
        let mut s = scenario.clone();
        s.study.covectors = vec![CovectorForm::FixedTime; 5];
        let e = run_missions(&s, &system).unwrap_err();
        assert!(key_of(e).starts_with("study.covectors["));
        // The missions need no calibration listed.
        let mut s = scenario.clone();
        s.study.calibrations.clear();
        assert_eq!(run_missions(&s, &system).unwrap().1.len(), 1);
        // A calibration run on a bad grid.
        let mut s = scenario.clone();
        s.calibration.step_s = 0.0;
        let e = run_named_calibration(&s, &system, "six_position").unwrap_err();
        assert_eq!(key_of(e), "calibration.step_s");
        // A designed run of a calibration that is not designed.
        let (_, missions) = run_missions(&scenario, &system).unwrap();
        let e = run_designed_calibration(&scenario, &system, "six_position", &missions[0], &[])
            .unwrap_err();
        assert!(
            matches!(&e, StudyError::Argument { name, .. } if name == "calibration"),
            "{e}"
        );
        // The allowed names are every designed kind of the catalogue, the optimized slew too.
        let StudyError::Argument { allowed, .. } = &e else {
            unreachable!()
        };
        assert!(
            ["optimal_slew", "improved_optimal_slew", "optimized_slew"]
                .iter()
                .all(|n| allowed.contains(n))
                && !allowed.contains("six_position"),
            "{allowed}"
        );
    }

    /// A short two-mission scenario whose optimized slew is designed jointly.
    fn joint_scenario() -> Scenario {
        let mut s = Scenario::default();
        s.study.missions = vec!["slewing".into(), "stabilized".into()];
        s.study.covectors = vec![CovectorForm::FixedTime];
        s.study.calibrations = vec!["optimized_slew".into()];
        s.calibration.duration_s = 10.0;
        s.improved_optimal_slew.reorient_at_s = 5.0;
        s.optimized_slew.random_starts = 0;
        s.optimized_slew.max_iters = 5;
        s.optimized_slew.design_for = crate::scenario::calibrations::DesignFor::Joint;
        s
    }

    /// `design_for = "joint"` is honoured by every route that designs (an observation, a
    /// prepared run, `design_slew` without its `joint` flag), not only by a study: one design
    /// for both missions, written `joint`; naming a mission for it is an error naming
    /// `mission`, and a kind designed per mission still takes the mission named.
    #[test]
    fn every_route_designs_a_joint_slew_jointly() {
        let s = joint_scenario();
        let system = s.system().unwrap();
        let observed = run_calibration_judged(&s, &system, "optimized_slew", None).unwrap();
        assert_eq!(observed.mission.as_deref(), Some(crate::study::JOINT));
        let report = observed.design.as_ref().unwrap();
        assert_eq!(report.summary.missions, ["slewing", "stabilized"]);
        assert_eq!(report.floor_index_m2.len(), 2);
        let prepared =
            crate::study::prepare::prepare_calibration_alone(&s, &system, "optimized_slew", None)
                .map_err(|e| e.to_string())
                .unwrap();
        assert_eq!(prepared.mission.as_deref(), Some(crate::study::JOINT));
        // The same design: its replay leaves the observed run's final 1σ.
        let (a, b) = (prepared.record.final_sigma(), observed.record.final_sigma());
        for (x, y) in a.iter().zip(b.iter()) {
            assert!((x / y - 1.0).abs() < 1e-6, "replayed {x} vs designed {y}");
        }
        let request = crate::study::design::DesignRequest {
            mission: None,
            joint: false,
            reorientations: 0,
            seed: None,
            random_starts: None,
        };
        let outcome = crate::study::design::design_slew(&s, &request, None).unwrap();
        assert_eq!(outcome.design.mission.as_deref(), Some(crate::study::JOINT));
        assert_eq!(
            outcome.design.record.final_sigma(),
            observed.record.final_sigma()
        );
        // The six-position dwell, the stitch, and the greedy and improved slews for each
        // mission.
        assert_eq!(outcome.others.len(), 6);
        let e = run_calibration_judged(&s, &system, "optimized_slew", Some("slewing")).unwrap_err();
        assert!(
            matches!(&e, StudyError::Argument { name, .. } if name == "mission"),
            "{e}"
        );
        let greedy =
            run_calibration_judged(&s, &system, "optimal_slew", Some("stabilized")).unwrap();
        assert_eq!(greedy.mission.as_deref(), Some("stabilized"));
    }

    /// A mission without covectors of the design form is an error naming the key, never a
    /// mission left out of a joint design.
    #[test]
    fn a_joint_design_refuses_a_mission_without_the_design_form() {
        let mut s = joint_scenario();
        s.study.covectors = vec![CovectorForm::GroundImpact];
        s.study.calibrations = vec!["six_position".into()];
        let system = s.system().unwrap();
        let e =
            crate::study::prepare::prepare_calibration_alone(&s, &system, "optimized_slew", None)
                .err()
                .expect("refused");
        match e {
            StudyError::Scenario(ScenarioError::Range { key, allowed, .. }) => {
                assert_eq!(key, "optimal_slew.design_covector");
                assert!(allowed.contains("slewing"), "{allowed}");
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn study_units_count_every_fix_of_every_run() {
        let scenario = Scenario::default();
        let count = std::sync::atomic::AtomicU64::new(0);
        run_study_with_progress(&scenario, &|| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(count.into_inner(), study_units(&scenario));
    }

    /// An observed calibration, fixed or designed, tells every fix once (its result is the
    /// run without progress), and a `Break` stops it at that fix: no callback after it, and
    /// `Cancelled`.
    #[test]
    fn prop_a_break_stops_the_observed_run_at_its_fix() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let mut scenario = Scenario::default();
        scenario.study.missions = vec!["slewing".into()];
        let system = scenario.system().unwrap();
        let fixes = system
            .fixture
            .measurement_times(scenario.calibration.duration_s)
            .len() as u64;
        assert_eq!(fixes, 74, "the default 30 s run's fixes");
        for name in ["baseball_stitch", "optimal_slew"] {
            let calls = AtomicU64::new(0);
            let told =
                run_calibration_judged_with_progress(&scenario, &system, name, None, &|| {
                    calls.fetch_add(1, Ordering::Relaxed);
                    ControlFlow::Continue(())
                })
                .unwrap();
            assert_eq!(calls.swap(0, Ordering::Relaxed), fixes, "{name}");
            let plain = run_calibration_judged(&scenario, &system, name, None).unwrap();
            assert_eq!(
                serde_json::to_string(&plain.observability).unwrap(),
                serde_json::to_string(&told.observability).unwrap(),
                "{name}"
            );
            let e = run_calibration_judged_with_progress(&scenario, &system, name, None, &|| {
                if calls.fetch_add(1, Ordering::Relaxed) + 1 >= 5 {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            })
            .unwrap_err();
            assert!(matches!(e, StudyError::Cancelled), "{name}: {e}");
            assert_eq!(calls.into_inner(), 5, "{name}");
        }
    }
}
