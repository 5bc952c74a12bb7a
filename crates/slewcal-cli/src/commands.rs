//! The commands: load input, call the library, write files, print tables.

use crate::args::{Cli, Command};
use crate::output::{prepare_dir, print, println, remove_file, write_file};
use crate::progress::Progress;
use crate::study_files::REPORT_HTML;
use crate::tables;
use slewcal::scenario::{Scenario, ScenarioError};
use slewcal::study::files::{data_files, SUMMARY_JSON};
use slewcal::study::{run_missions_study, run_study_with_progress, study_units, StudyError};
use std::path::{Path, PathBuf};

/// A failure of a command, with its exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scenario file could not be read, parsed or validated, or a file a key names
    /// (`replay.file`) could not be used: the library's error names the file and the key.
    #[error(transparent)]
    ScenarioFile(ScenarioError),
    #[error("invalid argument {flag} = {value}; allowed: {allowed}")]
    BadArgument {
        flag: String,
        value: String,
        allowed: String,
    },
    /// A library error; one about an argument of the call is turned into
    /// [`CliError::BadArgument`] by [`CliError::study`] instead.
    #[error(transparent)]
    Study(StudyError),
    /// The covariance analysis of a valid scenario failed numerically.
    #[error(
        "{0}\n  the covariance lost positive definiteness in double precision: the scenario's \
         numbers are each in range but too far apart together (fixes far more precise than the \
         priors, little process noise, strong motion); a larger centrifuge.fix_sigma_m, some \
         noise.vrw_m_s_sqrt_s or smaller prior.* values avoid it"
    )]
    Covariance(StudyError),
    #[error("cannot read study directory file {path}: {message}")]
    StudyDir { path: PathBuf, message: String },
    #[error("cannot read data file {path}")]
    ReadData {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot use data file {path}")]
    DataFile {
        path: PathBuf,
        #[source]
        source: slewcal::sim::recorded::DataError,
    },
    #[error("cannot use data file {path}; {hint}")]
    DataFileHint {
        path: PathBuf,
        #[source]
        source: slewcal::sim::recorded::DataError,
        hint: String,
    },
    #[error("cannot estimate from the recorded data")]
    Estimate(#[source] slewcal::sim::estimate::EstimateError),
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A result that fails its own consistency check: written and flagged, exit 3.
    #[error("{0}")]
    Inconsistent(String),
    #[error("invalid argument {flag} = {}: not a directory slewcal can write to", path.display())]
    OutDir {
        flag: String,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write to standard output")]
    Stdout(#[source] std::io::Error),
    /// The reader of standard output has gone (a closed pipe): `main` ends quietly.
    #[error("standard output was closed")]
    StdoutClosed,
}

impl CliError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::ScenarioFile(_)
            | CliError::OutDir { .. }
            | CliError::BadArgument { .. }
            | CliError::StudyDir { .. }
            | CliError::ReadData { .. }
            | CliError::DataFile { .. }
            | CliError::DataFileHint { .. } => 2,
            CliError::Estimate(slewcal::sim::estimate::EstimateError::Data(_)) => 2,
            CliError::Study(StudyError::Scenario(_) | StudyError::Mission(_)) => 2,
            CliError::Inconsistent(_) => 3,
            CliError::StdoutClosed => 0,
            _ => 1,
        }
    }

    /// A scenario the library refused.
    pub fn scenario(e: ScenarioError) -> CliError {
        CliError::study(StudyError::Scenario(e))
    }

    /// A library error, with an argument the library names by its parameter (`mission`,
    /// `calibration`, `runs`) turned into the flag that gave it (`--mission`, …).
    pub fn study(e: StudyError) -> CliError {
        match e {
            StudyError::Argument {
                name,
                value,
                allowed,
            } => bad_arg(&format!("--{name}"), &value, &allowed),
            e @ StudyError::Filter {
                source:
                    slewcal::filter::FilterError::InnovationNotPositiveDefinite { .. }
                    | slewcal::filter::FilterError::NonFinite { .. },
                ..
            } => CliError::Covariance(e),
            e => CliError::Study(e),
        }
    }
}

pub fn run(cli: Cli) -> Result<(), CliError> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Scenario { markdown } => print(&if markdown {
            Scenario::reference_markdown()
        } else {
            Scenario::commented_default()
        }),
        Command::Study {
            scenario,
            out,
            json,
        } => study(scenario.as_deref(), &out, json, quiet),
        Command::Report { dir } => crate::report_cmd::run(&dir),
        Command::Mission { scenario, json } => mission(scenario.as_deref(), json),
        Command::Observe {
            scenario,
            calibration,
            mission,
            json,
        } => crate::observe_cmd::run(scenario.as_deref(), &calibration, mission.as_deref(), json),
        Command::Orient {
            scenario,
            mission,
            covector,
            json,
        } => crate::orient_cmd::run(
            scenario.as_deref(),
            mission.as_deref(),
            &covector,
            json,
            quiet,
        ),
        Command::Simulate {
            scenario,
            calibration,
            mission,
            seed,
            out,
            zero_errors,
            no_noise,
        } => crate::simulate_cmd::run(
            scenario.as_deref(),
            &calibration,
            mission.as_deref(),
            seed,
            &out,
            zero_errors,
            no_noise,
        ),
        Command::Estimate {
            scenario,
            imu,
            fixes,
            calibration,
            mission,
            time_offset_s,
            max_gap_s,
            out,
            json,
        } => crate::estimate_cmd::run(
            scenario.as_deref(),
            &crate::estimate_cmd::Inputs {
                imu: &imu,
                fixes: &fixes,
                time_offset_s,
                max_gap_s,
            },
            calibration.as_deref(),
            mission.as_deref(),
            &out,
            json,
        ),
        Command::Montecarlo {
            scenario,
            calibration,
            mission,
            runs,
            seed,
            out,
            json,
        } => crate::montecarlo_cmd::run(
            scenario.as_deref(),
            &calibration,
            mission.as_deref(),
            // At most 1e6 (the flag's range), so the conversion is exact.
            runs as usize,
            seed,
            &out,
            json,
            quiet,
        ),
    }
}

fn mission(path: Option<&Path>, json: bool) -> Result<(), CliError> {
    let (mut scenario, origin) = load_scenario(path)?;
    if scenario.study.missions.is_empty() {
        scenario.study.missions = vec!["slewing".into(), "stabilized".into()];
    }
    // Only the missions: no calibration is run.
    scenario.study.calibrations.clear();
    let study = run_missions_study(&scenario).map_err(CliError::study)?;
    let summary = study.summary();
    if json {
        println(&serde_json::to_string_pretty(&summary.missions).expect("serializes"))
    } else {
        print(&tables::mission_report(&study, &summary, &origin))
    }
}

/// The scenario from a file, or the embedded default; with a label saying which.
pub fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String), CliError> {
    match path {
        None => Ok((Scenario::default(), "embedded default".to_string())),
        Some(p) => Ok((
            Scenario::from_file(p).map_err(CliError::ScenarioFile)?,
            p.display().to_string(),
        )),
    }
}

/// A command-line argument out of its allowed range (exit 2).
pub fn bad_arg(flag: &str, value: &str, allowed: &str) -> CliError {
    CliError::BadArgument {
        flag: flag.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Write `value` as pretty JSON to `dir/name` (atomically; `dir` was prepared by
/// [`prepare_dir`]), and print it too with `json`. Returns the file's path.
pub fn write_json_report(
    dir: &Path,
    name: &str,
    value: &impl serde::Serialize,
    json: bool,
) -> Result<PathBuf, CliError> {
    let text = serde_json::to_string_pretty(value).expect("reports serialize");
    let file = dir.join(name);
    write_file(&file, &text)?;
    if json {
        println(&text)?;
    }
    Ok(file)
}

fn study(path: Option<&Path>, out: &Path, json: bool, quiet: bool) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    // Validate first: the unit count needs a valid scenario.
    scenario
        .validate()
        .map_err(|e| CliError::Study(StudyError::Scenario(e)))?;
    prepare_dir("--out", out)?;
    let progress = Progress::new(study_units(&scenario), "study", quiet);
    let study = run_study_with_progress(&scenario, &|| progress.tick());
    progress.finish();
    let study = study.map_err(CliError::study)?;
    let summary = study.summary();
    let summary_json = serde_json::to_string_pretty(&summary).expect("summary serializes");
    // summary.json marks a complete study: an old one goes before the first new file is
    // written, and the new one is written last.
    let summary_path = out.join(SUMMARY_JSON);
    remove_file(&summary_path)?;
    for (name, text) in data_files(&study) {
        write_file(&out.join(name), text)?;
    }
    // Figures and report from the files just written and the summary's text: the code path
    // of `slewcal report`, which reads the same text from summary.json.
    crate::report_cmd::write_report_with_summary(out, &summary_json)?;
    write_file(&summary_path, &summary_json)?;
    if json {
        println(&summary_json)
    } else {
        print(&format!(
            "{}{}{}\nwrote {} and {}\n",
            tables::study_report(&study, &summary, &origin),
            tables::missions_report(&summary),
            tables::index_history_report(&study),
            summary_path.display(),
            out.join(REPORT_HTML).display()
        ))
    }
}
