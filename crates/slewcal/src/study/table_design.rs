//! The rate table's designed sequence on request (`slewcal design` on a rate-table scenario,
//! issue 13): the search of [`crate::design::table`] under the scenario's `[table_design]`,
//! each candidate a covariance run of the calibration `table_sequence` with the candidate as
//! `rate_table.rotations`, judged against the same run of the scenario's own rotations (the
//! reference: PSINS's 19-position sequence by default); and [`TableDesignResult`], the
//! outcome as the JSON `slewcal design --json` prints on a rate table (its schema
//! `docs/schemas/table_design.schema.json`).

use super::design::override_key;
use super::StudyError;
use crate::design::table::{
    budget_floor, design_table_sequence, LaidSequence, TableCandidate, TableDesign,
    TableDesignError, TableDesignSettings, TableTurn,
};
use crate::scenario::rate_table::{axis_of, site_and_earth, RotationRow};
use crate::scenario::{Scenario, ScenarioError};
use crate::study::prepare::prepare_calibration_alone;
use nalgebra::DVector;

/// The design and what it is judged against.
#[derive(Debug, Clone)]
pub struct TableDesignOutcome {
    /// The instrument states and their units, in the layout's order.
    pub states: Vec<String>,
    pub units: Vec<String>,
    /// Final 1σ of each instrument state: the reference rotations' and the design's.
    pub reference_sigma: Vec<f64>,
    pub design_sigma: Vec<f64>,
    /// How many rotations the reference makes, and its length (s).
    pub reference_rotations: usize,
    pub reference_total_s: f64,
    pub design: TableDesign,
    /// The information-budget floors ([`crate::design::table::budget_floor`]) of the groups
    /// of states the model has: `(group, least worst ratio any sequence of the design's class
    /// and length can reach)`.
    pub floors: Vec<(String, f64)>,
    /// The same floors at the reference's own length: the reference rotations' worst ratio
    /// (1) is at or above each (a check of the bound).
    pub reference_floors: Vec<(String, f64)>,
    /// The scenario with the designed sequence as `rate_table.rotations`, its length as
    /// `calibration.duration_s`, `study.calibrations = ["table_sequence"]` and no
    /// `study.missions`: the file a user keeps.
    pub scenario: Scenario,
}

impl TableDesignOutcome {
    /// `σ_design / σ_reference` of each state.
    pub fn ratios(&self) -> Vec<f64> {
        self.design_sigma
            .iter()
            .zip(&self.reference_sigma)
            .map(|(d, r)| d / r)
            .collect()
    }

    /// The worst ratio's state index and value.
    pub fn worst(&self) -> (usize, f64) {
        crate::design::table::worst_of(&self.ratios())
    }

    /// The design's length (s).
    pub fn design_total_s(&self) -> f64 {
        self.design.laid.total_s()
    }

    /// The largest information-budget floor, `(group, floor)`.
    pub fn floor(&self) -> Option<&(String, f64)> {
        self.floors.iter().max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The design, its 1σ beside the reference's, its starts and the floors.
    pub fn result(&self) -> TableDesignResult {
        let floors = |f: &[(String, f64)]| {
            f.iter()
                .map(|(g, f)| GroupFloor {
                    group: g.clone(),
                    worst_ratio_floor: *f,
                })
                .collect()
        };
        TableDesignResult {
            fixture: TableFixture::RateTable,
            reference_total_s: self.reference_total_s,
            design_total_s: self.design_total_s(),
            worst_ratio: self.worst().1,
            sequence: self
                .design
                .laid
                .turns
                .iter()
                .map(|t| TurnResult {
                    axis: t.turn.axis_name().into(),
                    angle_deg: t.turn.angle_deg(),
                    dwell_before_s: t.dwell_before_s,
                    duration_s: t.duration_s,
                })
                .collect(),
            dwell_after_s: self.design.laid.dwell_after_s,
            states: self.states.clone(),
            units: self.units.clone(),
            reference_sigma: self.reference_sigma.clone(),
            design_sigma: self.design_sigma.clone(),
            ratio: self.ratios(),
            starts: self
                .design
                .starts
                .iter()
                .map(|s| StartResult {
                    label: s.label.clone(),
                    initial_merit: s.initial_merit,
                    final_merit: s.final_merit,
                    initial_worst_ratio: s.initial_worst,
                    final_worst_ratio: s.final_worst,
                    sweeps: s.sweeps,
                    evaluations: s.evaluations,
                })
                .collect(),
            evaluations: self.design.evaluations(),
            floors: floors(&self.floors),
            reference_floors: floors(&self.reference_floors),
        }
    }
}

/// A rate table's designed sequence ([`TableDesignOutcome::result`]): what `slewcal design
/// --json` prints on a rate-table scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct TableDesignResult {
    /// The fixture designed for: always `rate_table`.
    pub fixture: TableFixture,
    /// The length (s) of the scenario's own rotations and of the design.
    pub reference_total_s: f64,
    pub design_total_s: f64,
    /// The largest ratio of a state's final 1σ to the reference's.
    pub worst_ratio: f64,
    /// The designed turns, in order.
    pub sequence: Vec<TurnResult>,
    /// The dwell after the last turn (s).
    pub dwell_after_s: f64,
    /// The instrument states and their units, in the layout's order.
    pub states: Vec<String>,
    pub units: Vec<String>,
    /// Final 1σ of each state: the reference's and the design's, and their ratio.
    pub reference_sigma: Vec<f64>,
    pub design_sigma: Vec<f64>,
    pub ratio: Vec<f64>,
    /// Each start of the search.
    pub starts: Vec<StartResult>,
    /// Covariance runs over all starts.
    pub evaluations: usize,
    /// The information-budget floors of the groups of states at the design's length, and at
    /// the reference's ([`TableDesignOutcome::floors`], [`TableDesignOutcome::reference_floors`]).
    pub floors: Vec<GroupFloor>,
    pub reference_floors: Vec<GroupFloor>,
}

/// The fixture a table design is for.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TableFixture {
    RateTable,
}

/// One turn of a designed sequence, as `rate_table.rotations` gives it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct TurnResult {
    /// `+x`, `+y` or `+z` (the sign is the angle's).
    pub axis: String,
    /// ±90 or 180 (°).
    pub angle_deg: f64,
    /// The dwell before the turn and the turn's length (s).
    pub dwell_before_s: f64,
    pub duration_s: f64,
}

/// One start of the table search ([`crate::design::table::TableStartOutcome`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct StartResult {
    pub label: String,
    /// The merit (a soft maximum of the log ratios) at the start and at the end.
    pub initial_merit: f64,
    pub final_merit: f64,
    /// The worst ratio at the start and at the end.
    pub initial_worst_ratio: f64,
    pub final_worst_ratio: f64,
    pub sweeps: usize,
    pub evaluations: usize,
}

/// A group of states' information-budget floor: the least worst ratio any sequence of the
/// design's class and length can reach.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct GroupFloor {
    pub group: String,
    pub worst_ratio_floor: f64,
}

/// Overrides of `table_design.seed` and `table_design.random_starts`, each within its key's
/// range or [`StudyError::Argument`] naming `seed` or `starts` and that range.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TableDesignRequest {
    pub seed: Option<u64>,
    pub random_starts: Option<usize>,
}

/// The rows of a laid sequence for `rate_table.rotations`.
pub fn rows_of(laid: &LaidSequence) -> Vec<RotationRow> {
    let n = laid.turns.len();
    laid.turns
        .iter()
        .enumerate()
        .map(|(k, t)| RotationRow {
            axis: t.turn.axis_name().into(),
            angle_deg: t.turn.angle_deg(),
            duration_s: t.duration_s,
            dwell_before_s: t.dwell_before_s,
            dwell_after_s: if k + 1 == n { laid.dwell_after_s } else { 0.0 },
        })
        .collect()
}

/// The turn a row makes, if it is ±90° or 180° about a body axis.
fn turn_of(row: &RotationRow) -> Option<TableTurn> {
    let a = axis_of(&row.axis)?;
    let axis = a.iamax();
    let sign = a[axis];
    let quarters = match (sign * row.angle_deg).round() as i64 {
        90 => 1,
        -90 => -1,
        180 | -180 => 2,
        _ => return None,
    };
    Some(TableTurn { axis, quarters })
}

/// `scenario` flying `rows` for `total_s` (the calibration `table_sequence` only).
fn with_rows(scenario: &Scenario, rows: Vec<RotationRow>, total_s: f64) -> Scenario {
    let mut s = scenario.clone();
    s.rate_table.rotations = rows;
    s.calibration.duration_s = total_s;
    s.study.calibrations = vec!["table_sequence".into()];
    s.study.missions = Vec::new();
    s
}

/// Final 1σ of every state of one covariance run of `table_sequence` on `scenario`.
fn final_sigma(scenario: &Scenario) -> Result<DVector<f64>, StudyError> {
    let system = scenario.system()?;
    let prepared = prepare_calibration_alone(scenario, &system, "table_sequence", None)?;
    Ok(prepared.record.final_sigma())
}

/// Design the sequence of `scenario` (a rate-table scenario) under its `[table_design]`;
/// `progress` is told after every covariance run; a `Break` stops the design
/// ([`StudyError::Cancelled`]).
pub fn design_table(
    scenario: &Scenario,
    request: &TableDesignRequest,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<TableDesignOutcome, StudyError> {
    if scenario.fixture.kind != "rate_table" {
        return Err(ScenarioError::range(
            "fixture.kind",
            format!("\"{}\"", scenario.fixture.kind),
            "\"rate_table\" for a table sequence design",
        )
        .into());
    }
    let mut scenario = scenario.clone();
    if let Some(seed) = request.seed {
        scenario.table_design.seed = override_key("seed", "table_design", "seed", seed)?;
    }
    if let Some(n) = request.random_starts {
        scenario.table_design.random_starts =
            override_key("starts", "table_design", "random_starts", n as u64)?;
    }
    scenario.validate()?;
    // Only a design runs at the search's step, so only a design needs it to fit the table's
    // measurements (a study of the same scenario does not).
    scenario.rate_table.check_step(
        "table_design.search_step_s",
        scenario.table_design.search_step_s,
    )?;
    let reference_total_s = scenario.rate_table.total_s();
    let reference = with_rows(
        &scenario,
        scenario.rate_table.rotations.clone(),
        reference_total_s,
    );
    let system = reference.system()?;
    let range = system.model.layout().instrument_range();
    let reference_sigma: Vec<f64> = final_sigma(&reference)?.as_slice()[range.clone()].to_vec();
    let d = &scenario.table_design;
    let settings = TableDesignSettings {
        max_turns: d.max_turns as usize,
        min_dwell_s: d.min_dwell_s,
        total_s: if d.total_s > 0.0 {
            d.total_s
        } else {
            0.5 * reference_total_s
        },
        turn_rate_deg_s: d.turn_rate_deg_s,
        max_sweeps: d.max_sweeps as usize,
        random_starts: d.random_starts as usize,
        seed: u64::from(d.seed),
    };
    // The ratios of a laid sequence, its runs at `step_s`, against the reference run at the
    // same step (so that a coarse search compares like with like).
    let fine_step_s = scenario.calibration.step_s;
    let search_step_s = match scenario.table_design.search_step_s {
        s if s > 0.0 => s,
        _ => fine_step_s,
    };
    let coarse_reference: Vec<f64> = if search_step_s == fine_step_s {
        reference_sigma.clone()
    } else {
        let mut r = reference.clone();
        r.calibration.step_s = search_step_s;
        final_sigma(&r)?.as_slice()[range.clone()].to_vec()
    };
    let score_at = |step_s: f64, against: &[f64], laid: &LaidSequence| {
        let mut s = with_rows(&scenario, rows_of(laid), laid.total_s());
        s.calibration.step_s = step_s;
        let sigma = final_sigma(&s)?;
        Ok::<Vec<f64>, StudyError>(
            sigma.as_slice()[range.clone()]
                .iter()
                .zip(against)
                .map(|(a, b)| a / b)
                .collect(),
        )
    };
    let coarse = |laid: &LaidSequence| score_at(search_step_s, &coarse_reference, laid);
    let fine = |laid: &LaidSequence| score_at(fine_step_s, &reference_sigma, laid);
    // The reference's own turns, as many as the design may make, are the first start.
    let own: Vec<TableTurn> = scenario
        .rate_table
        .rotations
        .iter()
        .filter_map(turn_of)
        .take(settings.max_turns)
        .collect();
    let mut starts = Vec::new();
    if !own.is_empty() {
        starts.push((
            "rate_table.rotations".to_string(),
            TableCandidate::even(own),
        ));
    }
    let settings_error = |e: TableDesignError<StudyError>| match e {
        TableDesignError::Score(e) => e,
        TableDesignError::Cancelled => StudyError::Cancelled,
        // The settings are scenario keys, not arguments: the error names them.
        TableDesignError::Settings(m) => StudyError::Scenario(ScenarioError::Keys {
            keys: ["max_turns", "min_dwell_s", "total_s"]
                .map(|k| format!("table_design.{k}"))
                .to_vec(),
            message: format!(
                "max_turns = {}, min_dwell_s = {}, total_s = {}: {m}",
                settings.max_turns, settings.min_dwell_s, settings.total_s
            ),
        }),
    };
    let mut design =
        design_table_sequence(&coarse, &starts, &settings, progress).map_err(settings_error)?;
    if search_step_s != fine_step_s {
        // The polish at the calibration's step from the search's best (listed as one more
        // start; the best start stays the search's).
        let polish = TableDesignSettings {
            max_sweeps: scenario.table_design.polish_sweeps as usize,
            random_starts: 0,
            ..settings.clone()
        };
        let from = vec![("search".to_string(), design.best.candidate.clone())];
        let polished =
            design_table_sequence(&fine, &from, &polish, progress).map_err(settings_error)?;
        let p = &polished.starts[0];
        design.starts.push(crate::design::table::TableStartOutcome {
            label: format!(
                "polish of `{}` at {} s",
                design.starts[design.best_start].label, fine_step_s
            ),
            ..p.clone()
        });
        design.best = polished.best;
        design.laid = polished.laid;
    }
    let design_total_s = design.laid.total_s();
    let designed = with_rows(&scenario, rows_of(&design.laid), design_total_s);
    let design_sigma = final_sigma(&designed)?.as_slice()[range.clone()].to_vec();
    // The design's class turns at most max_turns half turns.
    let floors = information_floors(
        &scenario,
        &system,
        &reference_sigma,
        design_total_s,
        settings.turn_rate_deg_s,
        settings.max_turns as f64 * 180.0,
    );
    let rows = &scenario.rate_table.rotations;
    let reference_floors = information_floors(
        &scenario,
        &system,
        &reference_sigma,
        reference_total_s,
        rows.iter()
            .map(|r| r.angle_deg.abs() / r.duration_s)
            .fold(0.0, f64::max),
        rows.iter().map(|r| r.angle_deg.abs()).sum(),
    );
    let layout = system.model.layout();
    let (states, units) = range
        .clone()
        .filter_map(|i| layout.state(i))
        .map(|(n, u)| (n, u.to_string()))
        .unzip();
    Ok(TableDesignOutcome {
        states,
        units,
        reference_sigma,
        design_sigma,
        reference_rotations: scenario.rate_table.rotations.len(),
        reference_total_s,
        design,
        floors,
        reference_floors,
        scenario: designed,
    })
}

/// The information-budget floor of every group of states the model has (the module doc of
/// [`crate::design::table`]) for sequences of length `total_s` turning at most
/// `turn_rate_deg_s` through `turned_deg` in all: at rest on the table `|f| = g` at the site,
/// and the turns bound the gyros' `∫|ω|² dt ≤ (ω_t + 2Ω) Θ + Ω² T` (Θ the angle turned).
fn information_floors(
    scenario: &Scenario,
    system: &crate::filter::System,
    reference_sigma: &[f64],
    total_s: f64,
    turn_rate_deg_s: f64,
    turned_deg: f64,
) -> Vec<(String, f64)> {
    let (site, earth) = site_and_earth(scenario);
    let zero = nalgebra::Vector3::zeros();
    let g = earth.specific_force_e(&site.to_ecef(), &zero, &zero).norm();
    let q_v = scenario.noise.vrw_m_s_sqrt_s;
    let q_a = scenario.noise.arw_rad_sqrt_s;
    let w_t = turn_rate_deg_s.to_radians();
    let big_omega = scenario.earth.rate_rad_s;
    let theta = turned_deg.to_radians();
    let omega_sq = (w_t + 2.0 * big_omega) * theta + big_omega * big_omega * total_s;
    let layout = system.model.layout();
    let start = layout.instrument_range().start;
    let prior = system.model.prior_sigma();
    let mut floors = Vec::new();
    // (group, its states, data information per q², the channel's q).
    let mut groups: Vec<(String, Vec<String>, f64, f64)> = Vec::new();
    for (triad, q, input_sq) in [("accel", q_v, g * g * total_s), ("gyro", q_a, omega_sq)] {
        for a in ["x", "y", "z"] {
            groups.push((
                format!("{triad}_bias_{a}"),
                vec![format!("{triad}_bias_{a}")],
                total_s,
                q,
            ));
        }
        for (block, diag) in [
            ("scale_matrix", ["xx", "yy", "zz"]),
            ("scale_factor", ["x", "y", "z"]),
        ] {
            groups.push((
                format!("{triad}_{block} diagonal"),
                diag.iter()
                    .map(|d| format!("{triad}_{block}_{d}"))
                    .collect(),
                input_sq,
                q,
            ));
        }
    }
    groups.push((
        "accel_quadratic".into(),
        ["x", "y", "z"]
            .map(|a| format!("accel_quadratic_{a}"))
            .to_vec(),
        g.powi(4) * total_s,
        q_v,
    ));
    for (label, names, per_q2, q) in groups {
        if q <= 0.0 {
            continue;
        }
        let idx: Option<Vec<usize>> = names.iter().map(|n| layout.index_of(n)).collect();
        let Some(idx) = idx else { continue };
        let r: Vec<f64> = idx.iter().map(|i| reference_sigma[i - start]).collect();
        let p: Vec<f64> = idx.iter().map(|i| prior[*i]).collect();
        floors.push((label, budget_floor(&r, &p, per_q2 / (q * q))));
    }
    floors
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioError;

    /// The 6-position example with zero-velocity updates at 20 Hz (every 0.05 s, finer than
    /// the default search step of 0.1 s) and a step that fits them.
    fn fast_zupt_table() -> Scenario {
        let text = include_str!("../../../../examples/rate_table_6_position.toml");
        let mut s = Scenario::from_toml_str(text).unwrap();
        s.rate_table.zupt_rate_hz = 20.0;
        s.calibration.step_s = 0.05;
        s
    }

    /// `table_design.search_step_s` binds only a design: a study of a table whose ZUPTs come
    /// faster than the search step runs, and its design is refused naming the key and range.
    #[test]
    fn search_step_is_checked_by_the_design_not_by_the_study() {
        let s = fast_zupt_table();
        assert_eq!(s.table_design.search_step_s, 0.1);
        let study = crate::study::run_study(&s).expect("a study does not search");
        assert_eq!(study.calibrations.len(), 1);
        let e =
            design_table(&s, &TableDesignRequest::default(), &crate::progress::go_on).unwrap_err();
        match e {
            StudyError::Scenario(ScenarioError::Range {
                key,
                value,
                allowed,
            }) => {
                assert_eq!(key, "table_design.search_step_s");
                assert_eq!(value, "0.1");
                assert!(allowed.contains("1/20 Hz = 0.05 s"), "{allowed}");
            }
            e => panic!("{e}"),
        }
        // calibration.step_s stays checked on every rate-table scenario.
        let mut s = fast_zupt_table();
        s.calibration.step_s = 0.1;
        match s.validate().unwrap_err() {
            ScenarioError::Range { key, .. } => assert_eq!(key, "calibration.step_s"),
            e => panic!("{e}"),
        }
    }
}
