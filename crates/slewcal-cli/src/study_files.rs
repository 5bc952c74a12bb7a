//! A study directory read back into typed data: `summary.json`, the `sigma_`, `slew_`,
//! `index_` CSVs and `flight.csv`. `slewcal report DIR` reads the files from disk; `slewcal
//! study` parses the same texts it is writing into its directory ([`StudyFiles::from_texts`]),
//! with the same parser and checks, so the two reports are the same bytes.
//!
//! The data files' names and texts are the library's ([`slewcal::study::files`]); this module
//! owns the report's own names ([`REPORT_HTML`], [`FIGURES_DIR`]), the checks the figures rely
//! on, and the views of the summary that both the figure catalogue ([`crate::figures`]) and the
//! report ([`crate::report`]) read: the calibration label, the scenario line, the instrument
//! blocks and the budget blocks.

use crate::error::CliError;
use slewcal::sim::recorded::parse_rate_csv;
use slewcal::study::files::{
    sigma_file_name, slew_file_name, FLIGHT_CSV, FLIGHT_CSV_HEADER, SUMMARY_JSON,
};
use slewcal::study::{CalibrationSummary, FlightPoint, MissionResult, MissionSummary, Summary};
use std::borrow::Cow;
use std::fs;
use std::path::Path;

/// A numeric CSV: a header and rows of numbers (an empty field reads as NaN).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    pub fn parse(text: &str) -> Result<CsvTable, String> {
        // (1-based line number, line), blank lines skipped.
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l))
            .filter(|(_, l)| !l.trim().is_empty());
        let header: Vec<String> = lines
            .next()
            .ok_or("empty file")?
            .1
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut rows = Vec::new();
        for (line, l) in lines {
            let row: Vec<f64> = l
                .split(',')
                .enumerate()
                .map(|(j, f)| {
                    let f = f.trim();
                    if f.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        f.parse::<f64>().map_err(|_| {
                            format!(
                                "line {line}, column {}{}: `{f}` is not a number",
                                j + 1,
                                header
                                    .get(j)
                                    .map(|h| format!(" (`{h}`)"))
                                    .unwrap_or_default()
                            )
                        })
                    }
                })
                .collect::<Result<_, _>>()?;
            if row.len() != header.len() {
                return Err(format!(
                    "line {line}, column {}: {} fields, the header has {}",
                    row.len().min(header.len()) + 1,
                    row.len(),
                    header.len()
                ));
            }
            rows.push(row);
        }
        Ok(CsvTable { header, rows })
    }

    /// The values of one column, by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }
}

/// A greedy slew's rate history (`slew_<stem>.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct SlewFile {
    /// Index into `summary.calibrations`.
    pub calibration: usize,
    pub rates: Vec<(f64, nalgebra::Vector3<f64>)>,
}

/// Everything a study directory holds.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFiles {
    pub summary: Summary,
    /// `sigma_<stem>.csv`, one per entry of `summary.calibrations`, in order.
    pub sigma: Vec<CsvTable>,
    /// `slew_<stem>.csv` of every designed slew.
    pub slews: Vec<SlewFile>,
    /// `index_<mission>[_<form>].csv`, one per entry of `summary.missions`, in order.
    pub index: Vec<CsvTable>,
    /// `flight.csv` (empty without missions).
    pub flight: Vec<FlightPoint>,
}

/// The report ([`crate::report`]).
pub const REPORT_HTML: &str = "report.html";
/// The folder of the figures, an SVG and a PNG each ([`crate::figures`]).
pub const FIGURES_DIR: &str = "figures";

/// `name` (`/mission` for a designed slew) and its switch kind.
pub fn calibration_label(c: &CalibrationSummary) -> String {
    let mut s = match &c.mission {
        Some(m) => format!("{}/{m}", c.name),
        None => c.name.clone(),
    };
    if let Some(sw) = c.switches {
        s.push_str(&format!(" ({} switches)", sw.as_str()));
    }
    s
}

/// The scenario in one line, for every figure's subtitle.
pub fn scenario_line(summary: &Summary) -> String {
    let sc = &summary.scenario;
    // The fixture's measurements (a summary from before they were listed: the centrifuge's
    // fixes).
    let measured = if summary.measurements.is_empty() {
        format!("fixes σ {} m", sc.centrifuge.fix_sigma_m)
    } else {
        summary
            .measurements
            .iter()
            .map(|m| format!("{} σ {} {}", m.kind.replace('_', " "), m.sigma, m.unit))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "scenario: {} s calibrations, {measured}, site {:.3}°, {:.3}°, platform frame `{}`",
        sc.calibration.duration_s,
        sc.site.latitude_deg,
        sc.site.longitude_deg,
        sc.model.platform_frame.as_str()
    )
}

/// The instrument-error blocks of a summary, in layout order: (block, its three states).
pub fn instrument_blocks(summary: &Summary) -> Vec<(String, Vec<String>)> {
    let Some(c) = summary.calibrations.first() else {
        return Vec::new();
    };
    if !summary.blocks.is_empty() {
        return summary
            .blocks
            .iter()
            .map(|(b, s)| (b.clone(), s.clone()))
            .collect();
    }
    // A summary written before the blocks were listed: `<block>_<axis>`.
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for name in c.log10_improvement.keys() {
        let block = name
            .rsplit_once('_')
            .map(|(b, _)| b)
            .unwrap_or(name)
            .to_string();
        match out.last_mut() {
            Some((b, states)) if *b == block => states.push(name.clone()),
            _ => out.push((block, vec![name.clone()])),
        }
    }
    out
}

/// The variance one block adds to the index: downrange plus crossrange (m²).
pub fn block_variance(r: &MissionResult, block: &str) -> f64 {
    r.budget_m2.downrange.get(block).copied().unwrap_or(0.0)
        + r.budget_m2.crossrange.get(block).copied().unwrap_or(0.0)
}

/// The instrument blocks of a mission's budget (without the `correlation` rest).
pub fn budget_blocks(m: &MissionSummary) -> Vec<String> {
    m.uncalibrated
        .budget_m2
        .downrange
        .keys()
        .filter(|b| *b != "correlation")
        .cloned()
        .collect()
}

fn bad(path: &Path, message: impl Into<String>) -> CliError {
    CliError::StudyDir {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn read(path: &Path) -> Result<String, CliError> {
    fs::read_to_string(path).map_err(|e| bad(path, e.to_string()))
}

impl StudyFiles {
    /// Read a directory written by `slewcal study`.
    pub fn read(dir: &Path) -> Result<StudyFiles, CliError> {
        Self::parse(dir, &read(&dir.join(SUMMARY_JSON))?, &|name| {
            read(&dir.join(name)).map(Cow::Owned)
        })
    }

    /// The study directory `dir` from the texts of its files: `summary_json` is its
    /// `summary.json` and `texts` its data files by name (what
    /// [`slewcal::study::files::data_files`] gives), for `slewcal study`, which draws the
    /// report while it writes them. Errors name the file in `dir`, as [`StudyFiles::read`]'s do.
    pub fn from_texts(
        dir: &Path,
        summary_json: &str,
        texts: &[(String, String)],
    ) -> Result<StudyFiles, CliError> {
        Self::parse(dir, summary_json, &|name| {
            texts
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, text)| Cow::Borrowed(text.as_str()))
                .ok_or_else(|| bad(&dir.join(name), "not among the files the study wrote"))
        })
    }

    /// Parse and check a study directory: `summary_json` is the text of its summary.json,
    /// `text(name)` gives the text of its data file `name` (read from disk, or borrowed from
    /// the texts `study` is writing).
    fn parse<'t>(
        dir: &Path,
        summary_json: &str,
        text: &dyn Fn(&str) -> Result<Cow<'t, str>, CliError>,
    ) -> Result<StudyFiles, CliError> {
        let path = dir.join(SUMMARY_JSON);
        let summary: Summary =
            serde_json::from_str(summary_json).map_err(|e| bad(&path, e.to_string()))?;
        let table = |name: String| -> Result<CsvTable, CliError> {
            CsvTable::parse(&text(&name)?).map_err(|m| bad(&dir.join(&name), m))
        };
        let mut sigma = Vec::new();
        let mut slews = Vec::new();
        for (k, c) in summary.calibrations.iter().enumerate() {
            let stem = c.file_stem();
            sigma.push(table(sigma_file_name(&stem))?);
            if c.mission.is_some() {
                let name = slew_file_name(&stem);
                let rates = parse_rate_csv(&text(&name)?)
                    .map_err(|e| bad(&dir.join(&name), e.to_string()))?;
                slews.push(SlewFile {
                    calibration: k,
                    rates,
                });
            }
        }
        let index = summary
            .missions
            .iter()
            .map(|m| table(m.index_file_name()))
            .collect::<Result<_, _>>()?;
        let mut flight = Vec::new();
        if !summary.missions.is_empty() {
            let t = table(FLIGHT_CSV.to_string())?;
            if t.header.join(",") != FLIGHT_CSV_HEADER {
                return Err(bad(
                    &dir.join(FLIGHT_CSV),
                    format!("header must be `{FLIGHT_CSV_HEADER}`"),
                ));
            }
            flight = t
                .rows
                .iter()
                .map(|r| FlightPoint {
                    time_s: r[0],
                    ground_range_m: r[1],
                    altitude_m: r[2],
                    speed_m_s: r[3],
                })
                .collect();
        }
        let files = StudyFiles {
            summary,
            sigma,
            slews,
            index,
            flight,
        };
        files.check(dir)?;
        Ok(files)
    }

    /// The data files of the directory, in the report's order: the summary, the flight, the
    /// sigma files, the slew files and the index files.
    pub fn data_file_names(&self) -> Vec<String> {
        let calibrations = &self.summary.calibrations;
        let mut out = vec![SUMMARY_JSON.to_string(), FLIGHT_CSV.into()];
        out.extend(calibrations.iter().map(|c| sigma_file_name(&c.file_stem())));
        out.extend(
            self.slews
                .iter()
                .map(|s| slew_file_name(&calibrations[s.calibration].file_stem())),
        );
        out.extend(
            self.summary
                .missions
                .iter()
                .map(MissionSummary::index_file_name),
        );
        out
    }

    /// What the figures and the report rely on, checked once, so that a hand-edited or
    /// foreign directory is an error naming the file rather than a panic or an empty figure.
    fn check(&self, dir: &Path) -> Result<(), CliError> {
        let summary_path = dir.join(SUMMARY_JSON);
        let summary = &self.summary;
        let bad_summary = |m: String| bad(&summary_path, m);
        summary
            .scenario
            .validate()
            .map_err(|e| bad_summary(format!("its scenario is invalid: {e}")))?;
        if summary.calibrations.is_empty() {
            return Err(bad_summary("no calibrations".into()));
        }
        let states: std::collections::BTreeSet<&String> = summary.states.iter().collect();
        let instrument: Vec<&String> = summary.calibrations[0].log10_improvement.keys().collect();
        for c in &summary.calibrations {
            let stem = c.file_stem();
            for (what, map) in [
                ("initial_sigma", &c.initial_sigma),
                ("final_sigma", &c.final_sigma),
            ] {
                if map.keys().collect::<std::collections::BTreeSet<_>>() != states {
                    return Err(bad_summary(format!(
                        "calibration `{stem}`: `{what}` must hold exactly the listed states"
                    )));
                }
            }
            if c.log10_improvement.keys().collect::<Vec<_>>() != instrument
                || instrument.iter().any(|s| !states.contains(s))
            {
                return Err(bad_summary(format!(
                    "calibration `{stem}`: `log10_improvement` must hold the same listed states \
                     as the first calibration"
                )));
            }
        }
        for m in &summary.missions {
            let blocks: Vec<&String> = m.uncalibrated.budget_m2.downrange.keys().collect();
            for r in std::iter::once(&m.uncalibrated).chain(&m.results) {
                if r.budget_m2.downrange.keys().collect::<Vec<_>>() != blocks
                    || r.budget_m2.crossrange.keys().collect::<Vec<_>>() != blocks
                {
                    return Err(bad_summary(format!(
                        "mission `{}` ({}), result `{}`: its budget must list the same blocks \
                         as `uncalibrated`",
                        m.name,
                        m.covector.as_str(),
                        r.calibration
                    )));
                }
            }
        }
        for (c, t) in summary.calibrations.iter().zip(&self.sigma) {
            let expected: Vec<&str> = std::iter::once("time_s")
                .chain(summary.states.iter().map(String::as_str))
                .collect();
            if t.header
                .iter()
                .map(String::as_str)
                .ne(expected.iter().copied())
            {
                return Err(bad(
                    &dir.join(sigma_file_name(&c.file_stem())),
                    "header must be `time_s` and the states of summary.json, in order",
                ));
            }
        }
        for (m, t) in summary.missions.iter().zip(&self.index) {
            if t.header.first().map(String::as_str) != Some("time_s") {
                return Err(bad(
                    &dir.join(m.index_file_name()),
                    "the first column must be `time_s`",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_table_reads_numbers_and_empty_fields() {
        let t = CsvTable::parse("time_s,a,b\n0.0,1e3,\n1.5,-2,3\n").unwrap();
        assert_eq!(t.header, ["time_s", "a", "b"]);
        assert_eq!(t.column("a").unwrap(), [1e3, -2.0]);
        assert!(t.column("b").unwrap()[0].is_nan());
        assert!(t.column("c").is_none());
        let e = CsvTable::parse("a,b\n1\n").unwrap_err();
        assert!(e.contains("line 2, column 2"), "{e}");
        let e = CsvTable::parse("a,b\n1,2\n\n3,x\n").unwrap_err();
        assert!(e.contains("line 4, column 2 (`b`)"), "{e}");
    }
}
