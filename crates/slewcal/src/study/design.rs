//! One optimized maneuver designed on request (`slewcal design`, issue 13), beside the thesis's
//! maneuvers for the same missions: the six-position dwell and the baseball stitch, and the
//! greedy optimal and improved slews designed for the mission (for a joint design, for each
//! mission), with the floor of the design's class ([`crate::design::floor`]); and
//! [`DesignResult`], the outcome's final indices as the JSON `slewcal design --json` prints
//! (its schema `docs/schemas/design.schema.json`).

use super::designed::designed_run;
use super::missions::solve_missions;
use super::run::{calibration_for_missions, designed_calibration, run_designer};
use super::{CalibrationRun, DesignReport, StudyError};
use crate::design::EvaluationProgress;
use crate::mission::{CovectorForm, MissionRun};
use crate::scenario::calibrations::DesignFor;
use crate::scenario::Scenario;
use std::collections::BTreeMap;

/// What to design.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignRequest {
    /// The mission to design for (default: the first listed); none for a joint design.
    pub mission: Option<String>,
    /// One slew for every mission in `study.missions` (`Σ_m w_m ln J_m`, the weights
    /// `optimized_slew.mission_weights`), as `optimized_slew.design_for = "joint"` asks too.
    pub joint: bool,
    /// Ideal reorientations the slew makes (0: flown motion only).
    pub reorientations: usize,
    /// Override `optimized_slew.seed` and `optimized_slew.random_starts`.
    pub seed: Option<u64>,
    pub random_starts: Option<usize>,
}

/// The design and what it is compared with.
#[derive(Debug, Clone)]
pub struct DesignOutcome {
    /// The scenario designed on: the one asked for with the request's keys set
    /// (`optimized_slew.*`) and `study.calibrations = ["optimized_slew"]`.
    pub scenario: Scenario,
    /// The solved flight of the missions.
    pub flight: Option<crate::mission::Flight>,
    /// The missions of the study (each with its covectors).
    pub missions: Vec<MissionRun>,
    /// The optimized slew's run (`mission` its mission, or `joint`; `design` its report).
    pub design: CalibrationRun,
    /// The thesis's maneuvers, run for the same missions (designed ones for each mission
    /// designed for).
    pub others: Vec<CalibrationRun>,
}

impl DesignOutcome {
    /// The covector form the design is judged in: the first mission's first (`fixed_time`
    /// when there is none).
    pub fn form(&self) -> CovectorForm {
        self.missions
            .first()
            .and_then(|m| m.covectors.first())
            .map_or(CovectorForm::FixedTime, |c| c.form)
    }

    /// The missions designed for (the design report's; none without one).
    pub fn designed_for(&self) -> Vec<String> {
        self.design
            .design
            .as_ref()
            .map(|d| d.summary.missions.clone())
            .unwrap_or_default()
    }

    /// The final index (m²) of `run` for mission `mission` in covector form `form`: the last
    /// entry of its index history (none where the study has no such mission and form).
    pub fn final_index(
        &self,
        run: &CalibrationRun,
        mission: &str,
        form: CovectorForm,
    ) -> Option<f64> {
        let k = self
            .missions
            .iter()
            .flat_map(|mr| mr.covectors.iter().map(move |c| (mr.name.as_str(), c.form)))
            .position(|(n, f)| n == mission && f == form)?;
        run.index_history.get(k).and_then(|h| h.last().copied())
    }

    /// The final index of `run` for each mission designed for, in [`Self::form`].
    fn indices(&self, run: &CalibrationRun) -> BTreeMap<String, Option<f64>> {
        let form = self.form();
        self.designed_for()
            .into_iter()
            .map(|m| {
                let v = self.final_index(run, &m, form);
                (m, v)
            })
            .collect()
    }

    /// The design's and the compared maneuvers' final indices, with the design report.
    pub fn result(&self) -> DesignResult {
        DesignResult {
            calibration: self.design.name.clone(),
            mission: self.design.mission.clone(),
            covector: self.form(),
            design: self.design.design.clone(),
            index_m2: self.indices(&self.design),
            compared: self
                .others
                .iter()
                .map(|o| ComparedIndex {
                    calibration: o.name.clone(),
                    mission: o.mission.clone(),
                    index_m2: self.indices(o),
                })
                .collect(),
        }
    }
}

/// A designed slew's final indices beside the maneuvers it is compared with
/// ([`DesignOutcome::result`]): what `slewcal design --json` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct DesignResult {
    /// The designed calibration (`optimized_slew`).
    pub calibration: String,
    /// The mission designed for, or `joint` for one slew for every mission.
    pub mission: Option<String>,
    /// The covector form of every index here.
    pub covector: CovectorForm,
    /// The designer's report and the floor of the design's class.
    pub design: Option<DesignReport>,
    /// The design's final index (m²) for each mission designed for, by mission name (null
    /// where the study has no index of that mission in `covector`).
    pub index_m2: BTreeMap<String, Option<f64>>,
    /// The thesis's maneuvers, in [`COMPARED`]'s order (the designed ones once per mission
    /// designed for).
    pub compared: Vec<ComparedIndex>,
}

/// A compared maneuver's final indices.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ComparedIndex {
    pub calibration: String,
    /// The mission it was designed for (designed maneuvers only).
    pub mission: Option<String>,
    /// Final index (m²) for each mission designed for, as [`DesignResult::index_m2`].
    pub index_m2: BTreeMap<String, Option<f64>>,
}

/// The thesis's maneuvers the design is compared with.
pub const COMPARED: [&str; 4] = [
    "six_position",
    "baseball_stitch",
    "optimal_slew",
    "improved_optimal_slew",
];

/// Design the optimized slew of `request` on `scenario`.
/// `on_evaluation` is told after every objective evaluation of the design (of its own starts
/// and, for a joint design, of each mission's design it starts from).
pub fn design_slew(
    scenario: &Scenario,
    request: &DesignRequest,
    on_evaluation: Option<EvaluationProgress>,
) -> Result<DesignOutcome, StudyError> {
    let mut scenario = scenario.clone();
    let o = &mut scenario.optimized_slew;
    let section = "optimized_slew";
    o.reorientations = override_key(
        "reorientations",
        section,
        "reorientations",
        request.reorientations as u64,
    )?;
    if let Some(seed) = request.seed {
        o.seed = override_key("seed", section, "seed", seed)?;
    }
    if let Some(n) = request.random_starts {
        o.random_starts = override_key("starts", section, "random_starts", n as u64)?;
    }
    if request.joint {
        o.design_for = DesignFor::Joint;
    }
    scenario.study.calibrations = vec!["optimized_slew".into()];
    scenario.validate()?;
    let system = scenario.system()?;
    let (flight, missions) = solve_missions(&scenario, &system)?;
    let designed = designed_run(
        &scenario,
        &system,
        "optimized_slew",
        request.mission.as_deref(),
        &missions,
    )?;
    let designed_for: Vec<&MissionRun> = designed.judged.clone();
    let design = run_designer(
        &scenario,
        &system,
        designed,
        &missions,
        &crate::progress::go_on,
        on_evaluation,
    )?;
    let mut others = Vec::new();
    for name in COMPARED {
        if Scenario::is_designed(name) {
            for m in &designed_for {
                others.push(designed_calibration(
                    &scenario,
                    &system,
                    name,
                    Some(&m.name),
                    &missions,
                    &crate::progress::go_on,
                    None,
                )?);
            }
        } else {
            others.push(calibration_for_missions(
                &scenario,
                &system,
                name,
                &missions,
                &crate::progress::go_on,
            )?);
        }
    }
    Ok(DesignOutcome {
        scenario,
        flight,
        missions,
        design,
        others,
    })
}

/// The value of argument `name` for key `<section>.<key>`, within the key's declared range
/// (the scenario's one declaration of it), or [`StudyError::Argument`] naming the argument and
/// that range.
pub(super) fn override_key(
    name: &str,
    section: &str,
    key: &str,
    value: u64,
) -> Result<u32, StudyError> {
    let full = format!("{section}.{key}");
    let range = Scenario::default()
        .numeric_ranges()
        .into_iter()
        .find(|(k, _)| *k == full)
        .map(|(_, r)| r)
        .expect("the section declares the key with a range");
    u32::try_from(value)
        .ok()
        .filter(|v| range.contains(f64::from(*v)))
        .ok_or_else(|| StudyError::Argument {
            name: name.into(),
            value: value.to_string(),
            allowed: range.text(name),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::Arc;

    /// A `Break` at the third objective evaluation stops the design: the starts evaluate in
    /// parallel, and each evaluation checks the stop before it tells the progress, so at most
    /// one evaluation per other worker thread is told after the `Break`; the caller gets
    /// `Cancelled`, not a design (the whole design makes about a thousand evaluations).
    #[test]
    fn prop_a_break_stops_the_design_at_its_next_evaluation() {
        let calls = Arc::new(AtomicU64::new(0));
        let counted = calls.clone();
        let on_evaluation: EvaluationProgress = Arc::new(move || {
            if counted.fetch_add(1, Ordering::Relaxed) + 1 >= 3 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        });
        let request = DesignRequest {
            mission: Some("slewing".into()),
            joint: false,
            reorientations: 0,
            seed: None,
            random_starts: None,
        };
        let e =
            design_slew(&Scenario::default(), &request, Some(on_evaluation)).expect_err("stopped");
        assert!(matches!(e, StudyError::Cancelled), "{e}");
        let told = calls.load(Ordering::Relaxed);
        assert!(
            (3..3 + rayon::current_num_threads() as u64).contains(&told),
            "{told} evaluations told"
        );
    }
}
