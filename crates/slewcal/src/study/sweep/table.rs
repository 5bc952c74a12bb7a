//! A sweep's results: per point its overrides and its outcome (the named numbers of its run,
//! its error, or not run yet), as `sweep.csv` ([`SweepTable::csv`]; read back for a resumed
//! sweep, [`SweepTable::resume_from_csv`]) and as `sweep.json` ([`SweepReport`], its schema
//! `docs/schemas/sweep.schema.json`); and the lines of its index figure and its best point
//! ([`SweepTable::index_lines`], [`SweepTable::best`]). No equations.
//!
//! `sweep.csv` has a header `point,<key>…,error,<column>…` and one row per point in point
//! order: its index, each override as TOML writes it (`10.0`, `"psins"`), its error (empty
//! when it ran, [`NOT_RUN`] when it has not run yet), then every column's value in the
//! shortest form that reads back to the same double (`4.9996e-5`; empty where the point has no
//! such column). The columns are those of every point's run, in the order they first appear.

use super::csv::{field, fields};
use super::grid::value_text;
use super::{Job, JobOptions, PointValues, SweepError};
use crate::scenario::Scenario;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// The name of the results table.
pub const SWEEP_CSV: &str = "sweep.csv";
/// The name of the JSON report.
pub const SWEEP_JSON: &str = "sweep.json";
/// The error of a point the sweep has not run yet (an interrupted sweep's table).
pub const NOT_RUN: &str = "not run yet";

/// What a point gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Its run's named numbers.
    Done(PointValues),
    /// Its run's error, as text.
    Failed(String),
    /// Not run (yet).
    NotRun,
}

/// An error with its causes, `error: cause: cause`.
pub fn error_text(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

impl Outcome {
    /// A run's result as an outcome.
    pub fn of(r: Result<PointValues, crate::study::StudyError>) -> Outcome {
        match r {
            Ok(v) => Outcome::Done(v),
            Err(e) => Outcome::Failed(error_text(&e)),
        }
    }
}

/// One point: the value of each key, and its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    pub overrides: Vec<toml::Value>,
    pub outcome: Outcome,
}

/// Every point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepTable {
    pub job: Job,
    pub keys: Vec<String>,
    pub points: Vec<SweepPoint>,
}

/// A number as `sweep.csv` writes it: the shortest text that reads back to the same double.
pub fn number_text(x: f64) -> String {
    format!("{x:e}")
}

/// The best point: the smallest value of the figure's index ([`SweepTable::best`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BestPoint {
    pub point: usize,
    /// The line (calibration) it is on.
    pub line: String,
    /// The column of that value.
    pub column: String,
    pub value: f64,
}

/// One point in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ReportPoint {
    pub point: usize,
    /// Key → value set at this point.
    pub overrides: IndexMap<String, serde_json::Value>,
    /// Why the point failed (null when it ran).
    pub error: Option<String>,
    /// The value of each of `columns` (null where the point has none, or it is not finite).
    pub values: Vec<Option<f64>>,
}

/// `sweep.json`: the sweep's job, base scenario, keys, columns, every point and the best.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SweepReport {
    pub slewcal_version: String,
    /// `study`, `design` or `montecarlo`.
    pub what: Job,
    pub options: JobOptions,
    /// The base scenario every point overrides.
    pub scenario: Scenario,
    /// The varied keys.
    pub keys: Vec<String>,
    /// The result columns, as `sweep.csv` names them.
    pub columns: Vec<String>,
    pub points: Vec<ReportPoint>,
    /// The points that failed (or did not run).
    pub failed: Vec<usize>,
    /// The Monte Carlo points whose NEES is outside its χ² 99 % interval.
    pub inconsistent: Vec<usize>,
    /// The columns of the index figure: (line, column).
    pub index_lines: Vec<(String, String)>,
    pub best: Option<BestPoint>,
}

impl SweepTable {
    /// Every column of the points that ran, in the order they first appear.
    pub fn columns(&self) -> Vec<String> {
        let mut seen = indexmap::IndexSet::new();
        for p in &self.points {
            if let Outcome::Done(v) = &p.outcome {
                for (c, _) in v {
                    if !seen.contains(c.as_str()) {
                        seen.insert(c.clone());
                    }
                }
            }
        }
        seen.into_iter().collect()
    }

    /// Point `i`'s value of `column`.
    pub fn value(&self, i: usize, column: &str) -> Option<f64> {
        match &self.points[i].outcome {
            Outcome::Done(v) => v.iter().find(|(c, _)| c == column).map(|(_, x)| *x),
            _ => None,
        }
    }

    /// The points that failed or have not run.
    pub fn failed(&self) -> Vec<usize> {
        (0..self.points.len())
            .filter(|&i| !matches!(self.points[i].outcome, Outcome::Done(_)))
            .collect()
    }

    /// The Monte Carlo points whose NEES is outside its interval (a `…/nees_consistent` of 0).
    pub fn inconsistent(&self) -> Vec<usize> {
        (0..self.points.len())
            .filter(|&i| match &self.points[i].outcome {
                Outcome::Done(v) => v
                    .iter()
                    .any(|(c, x)| c.ends_with("/nees_consistent") && *x == 0.0),
                _ => false,
            })
            .collect()
    }

    /// `sweep.csv`'s text.
    pub fn csv(&self) -> String {
        let columns = self.columns();
        let mut s = String::from("point");
        for k in &self.keys {
            s.push(',');
            s.push_str(&field(k));
        }
        s.push_str(",error");
        for c in &columns {
            s.push(',');
            s.push_str(&field(c));
        }
        s.push('\n');
        for (i, p) in self.points.iter().enumerate() {
            s.push_str(&i.to_string());
            for v in &p.overrides {
                s.push(',');
                s.push_str(&field(&value_text(v)));
            }
            s.push(',');
            match &p.outcome {
                Outcome::Done(values) => {
                    s.push_str(&self.row_values(&columns, values));
                }
                Outcome::Failed(e) => {
                    s.push_str(&field(e));
                    s.push_str(&",".repeat(columns.len()));
                }
                Outcome::NotRun => {
                    s.push_str(NOT_RUN);
                    s.push_str(&",".repeat(columns.len()));
                }
            }
            s.push('\n');
        }
        s
    }

    /// `,v,v,…` of `values` in `columns`' order (empty where absent).
    fn row_values(&self, columns: &[String], values: &PointValues) -> String {
        let mut s = String::new();
        // Columns of one point are nearly always every column, in order.
        let mut at = 0;
        for c in columns {
            s.push(',');
            let found = if values.get(at).is_some_and(|(n, _)| n == c) {
                at += 1;
                Some(values[at - 1].1)
            } else {
                values.iter().find(|(n, _)| n == c).map(|(_, x)| *x)
            };
            if let Some(x) = found {
                s.push_str(&number_text(x));
            }
        }
        s
    }

    /// Take the points an earlier run of this sweep finished from its `sweep.csv` text: a row
    /// whose point and overrides are this table's and whose error is empty keeps its values;
    /// every other point stays as it is (to be run). The header must have this sweep's keys.
    /// Returns how many points were taken.
    pub fn resume_from_csv(&mut self, text: &str) -> Result<usize, SweepError> {
        let mut lines = text.lines().enumerate();
        let Some((_, header)) = lines.next() else {
            return Ok(0);
        };
        let header = fields(header);
        let nk = self.keys.len();
        let keys_ok = header.len() >= nk + 2
            && header[0] == "point"
            && header[1..=nk] == self.keys[..]
            && header[nk + 1] == "error";
        if !keys_ok {
            return Err(SweepError::Resume(format!(
                "its header is `{}`; this sweep's starts `point,{},error`",
                header.join(","),
                self.keys.join(",")
            )));
        }
        let columns = &header[nk + 2..];
        let mut taken = 0;
        for (line, text) in lines {
            if text.is_empty() {
                continue;
            }
            let cells = fields(text);
            if cells.len() != header.len() {
                return Err(SweepError::Resume(format!(
                    "line {}: {} fields for {} columns",
                    line + 1,
                    cells.len(),
                    header.len()
                )));
            }
            let Ok(i) = cells[0].parse::<usize>() else {
                return Err(SweepError::Resume(format!(
                    "line {}: point `{}` is not an index",
                    line + 1,
                    cells[0]
                )));
            };
            let Some(point) = self.points.get_mut(i) else {
                continue;
            };
            let same = point
                .overrides
                .iter()
                .zip(&cells[1..=nk])
                .all(|(v, c)| value_text(v) == *c);
            if !same || !cells[nk + 1].is_empty() {
                continue;
            }
            let mut values = Vec::with_capacity(columns.len());
            for (c, v) in columns.iter().zip(&cells[nk + 2..]) {
                if v.is_empty() {
                    continue;
                }
                let x = v.parse::<f64>().map_err(|_| {
                    SweepError::Resume(format!(
                        "line {}, column `{c}`: `{v}` is not a number",
                        line + 1
                    ))
                })?;
                values.push((c.clone(), x));
            }
            point.outcome = Outcome::Done(values);
            taken += 1;
        }
        Ok(taken)
    }

    /// The lines of the index figure, `(line, column)`: the first mission and covector form's
    /// index of every calibration (`<calibration>/<mission>/<form>/index_m2`, the uncalibrated
    /// left out), and for a Monte Carlo its sample index beside it.
    pub fn index_lines(&self) -> Vec<(String, String)> {
        let columns = self.columns();
        let split = |c: &str| -> Option<(String, String, String)> {
            let p: Vec<&str> = c.split('/').collect();
            (p.len() == 4 && p[0] != "uncalibrated").then(|| {
                (
                    p[0].to_string(),
                    format!("{}/{}", p[1], p[2]),
                    p[3].to_string(),
                )
            })
        };
        let Some(first) = columns.iter().find_map(|c| {
            split(c)
                .filter(|(_, _, q)| q == "index_m2")
                .map(|(_, mf, _)| mf)
        }) else {
            return Vec::new();
        };
        columns
            .iter()
            .filter_map(|c| {
                let (cal, mf, q) = split(c)?;
                if mf != first {
                    return None;
                }
                match (self.job, q.as_str()) {
                    (Job::Montecarlo, "index_m2") => {
                        Some((format!("{cal} (covariance)"), c.clone()))
                    }
                    (Job::Montecarlo, "sample_index_m2") => {
                        Some((format!("{cal} (Monte Carlo)"), c.clone()))
                    }
                    (_, "index_m2") => Some((cal, c.clone())),
                    _ => None,
                }
            })
            .collect()
    }

    /// The smallest index of the figure's lines over every point that ran (a Monte Carlo's:
    /// its sample index); the first point in point order on a tie.
    pub fn best(&self) -> Option<BestPoint> {
        let lines = self.index_lines();
        let mut best: Option<BestPoint> = None;
        for (line, column) in &lines {
            if self.job == Job::Montecarlo && !column.ends_with("/sample_index_m2") {
                continue;
            }
            for i in 0..self.points.len() {
                let Some(v) = self.value(i, column).filter(|v| v.is_finite()) else {
                    continue;
                };
                let better = best
                    .as_ref()
                    .is_none_or(|b| v < b.value || (v == b.value && i < b.point));
                if better {
                    best = Some(BestPoint {
                        point: i,
                        line: line.clone(),
                        column: column.clone(),
                        value: v,
                    });
                }
            }
        }
        best
    }

    /// `sweep.json`'s content.
    pub fn report(&self, base: &Scenario, options: &JobOptions) -> SweepReport {
        let columns = self.columns();
        let points = self
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| ReportPoint {
                point: i,
                overrides: self
                    .keys
                    .iter()
                    .zip(&p.overrides)
                    .map(|(k, v)| {
                        (
                            k.clone(),
                            serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
                        )
                    })
                    .collect(),
                error: match &p.outcome {
                    Outcome::Done(_) => None,
                    Outcome::Failed(e) => Some(e.clone()),
                    Outcome::NotRun => Some(NOT_RUN.into()),
                },
                values: columns
                    .iter()
                    .map(|c| self.value(i, c).filter(|v| v.is_finite()))
                    .collect(),
            })
            .collect();
        SweepReport {
            slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
            what: self.job,
            options: options.clone(),
            scenario: base.clone(),
            keys: self.keys.clone(),
            columns,
            points,
            failed: self.failed(),
            inconsistent: self.inconsistent(),
            index_lines: self.index_lines(),
            best: self.best(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> SweepTable {
        SweepTable {
            job: Job::Study,
            keys: vec!["a.x".into(), "b.s".into()],
            points: vec![
                SweepPoint {
                    overrides: vec![toml::Value::Float(1.0), toml::Value::String("p,q".into())],
                    outcome: Outcome::Done(vec![
                        ("six/m/fixed_time/index_m2".into(), 0.1 + 0.2),
                        ("six/final_sigma/s".into(), 1e-300),
                    ]),
                },
                SweepPoint {
                    overrides: vec![toml::Value::Float(2.0), toml::Value::String("r".into())],
                    outcome: Outcome::Failed("it broke, \"badly\"\nhere".into()),
                },
                SweepPoint {
                    overrides: vec![toml::Value::Float(3.0), toml::Value::String("r".into())],
                    outcome: Outcome::Done(vec![
                        ("six/m/fixed_time/index_m2".into(), 0.25),
                        ("stitch/m/fixed_time/index_m2".into(), f64::INFINITY),
                    ]),
                },
            ],
        }
    }

    /// What `sweep.csv` holds reads back to the same doubles and outcomes: a resumed table is
    /// the table.
    #[test]
    fn prop_the_csv_reads_back_to_the_same_table() {
        let t = table();
        let text = t.csv();
        assert!(text.starts_with(
            "point,a.x,b.s,error,six/m/fixed_time/index_m2,six/final_sigma/s,stitch/m/fixed_time/index_m2\n"
        ));
        let mut back = t.clone();
        for p in &mut back.points {
            p.outcome = Outcome::NotRun;
        }
        assert_eq!(back.resume_from_csv(&text).unwrap(), 2);
        // The failed point is not taken: it runs again.
        assert_eq!(back.points[1].outcome, Outcome::NotRun);
        back.points[1].outcome = t.points[1].outcome.clone();
        assert_eq!(back, t);
        assert_eq!(back.csv(), text);
        // Another sweep's table is refused.
        let mut other = t.clone();
        other.keys[1] = "b.t".into();
        assert!(matches!(
            other.resume_from_csv(&text),
            Err(SweepError::Resume(_))
        ));
    }

    #[test]
    fn the_best_point_is_the_smallest_finite_index() {
        let t = table();
        let b = t.best().unwrap();
        assert_eq!((b.point, b.line.as_str(), b.value), (2, "six", 0.25));
        assert_eq!(t.failed(), [1]);
        assert_eq!(t.index_lines().len(), 2);
    }
}
