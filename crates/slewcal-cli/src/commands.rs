//! The commands: load input, call the library, write files, print tables.

use crate::args::{Cli, Command};
use crate::tables;
use slewcal::scenario::{Scenario, ScenarioError};
use slewcal::study::{run_study, Study, StudyError};
use std::fs;
use std::path::{Path, PathBuf};

/// A failure of a command, with its exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("cannot read scenario file {path}")]
    ReadScenario {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid scenario {origin}")]
    Scenario {
        origin: String,
        #[source]
        source: ScenarioError,
    },
    #[error(transparent)]
    Study(StudyError),
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl CliError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::ReadScenario { .. } | CliError::Scenario { .. } => 2,
            CliError::Study(StudyError::Scenario(_)) => 2,
            _ => 1,
        }
    }
}

pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Scenario => {
            print!("{}", Scenario::commented_default());
            Ok(())
        }
        Command::Study {
            scenario,
            out,
            json,
        } => study(scenario.as_deref(), &out, json),
    }
}

/// The scenario from a file, or the embedded default; with a label saying which.
pub fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String), CliError> {
    match path {
        None => Ok((Scenario::default(), "embedded default".to_string())),
        Some(p) => {
            let text = fs::read_to_string(p).map_err(|source| CliError::ReadScenario {
                path: p.to_path_buf(),
                source,
            })?;
            let s = Scenario::from_toml_str(&text).map_err(|source| CliError::Scenario {
                origin: p.display().to_string(),
                source,
            })?;
            Ok((s, p.display().to_string()))
        }
    }
}

fn write(path: &Path, contents: &str) -> Result<(), CliError> {
    fs::write(path, contents).map_err(|source| CliError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn study(path: Option<&Path>, out: &Path, json: bool) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    let study = run_study(&scenario).map_err(CliError::Study)?;
    let summary = study.summary();
    fs::create_dir_all(out).map_err(|source| CliError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    let summary_json = serde_json::to_string_pretty(&summary).expect("summary serializes");
    write(&out.join("summary.json"), &summary_json)?;
    for c in &study.calibrations {
        write(
            &out.join(format!("sigma_{}.csv", c.name)),
            &sigma_csv(&study, c),
        )?;
    }
    if json {
        println!("{summary_json}");
    } else {
        print!("{}", tables::study_report(&study, &summary, &origin));
        println!("\nwrote {}", out.join("summary.json").display());
    }
    Ok(())
}

/// `time_s` and the 1σ of every state at t = 0 and after every fix.
fn sigma_csv(study: &Study, c: &slewcal::study::CalibrationRun) -> String {
    let mut s = String::from("time_s");
    for n in study.layout.state_names() {
        s.push(',');
        s.push_str(&n);
    }
    s.push('\n');
    for (t, sig) in c.record.times_s.iter().zip(&c.record.sigma) {
        s.push_str(&format!("{t:.6}"));
        for v in sig.iter() {
            s.push_str(&format!(",{v:.9e}"));
        }
        s.push('\n');
    }
    s
}
