//! The binary's errors: every way a command fails, with its exit code (2 bad input, 3 a
//! result written but flagged, 1 anything else, 0 a closed standard output), and the error of
//! an argument out of its range.

use slewcal::scenario::ScenarioError;
use slewcal::study::StudyError;
use std::path::PathBuf;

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
    /// An IMU log (a bag, or an option it needs): the library's error names the file and the
    /// message; `hint` names the flag.
    #[error("{error}{hint}")]
    ImuFile {
        error: slewcal::sim::imu_file::ImuFileError,
        hint: String,
    },
    #[error("cannot use injected-errors file {path}")]
    ErrorsFile {
        path: PathBuf,
        #[source]
        source: slewcal::sim::files::InjectedErrorsError,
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
    /// A sweep's grid, points or resumed table could not be used; `source` names the key, the
    /// line or the point and, for a point's key, the allowed range.
    #[error("{context}")]
    Sweep {
        context: String,
        #[source]
        source: slewcal::study::sweep::SweepError,
    },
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
            | CliError::DataFileHint { .. }
            | CliError::ImuFile { .. }
            | CliError::ErrorsFile { .. }
            | CliError::Sweep { .. } => 2,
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

/// A command-line argument out of its allowed range (exit 2).
pub fn bad_arg(flag: &str, value: &str, allowed: &str) -> CliError {
    CliError::BadArgument {
        flag: flag.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}
