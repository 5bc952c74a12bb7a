//! What the binary reads from the paths it is given: the scenario file (or the embedded
//! default), through the library's `Scenario::from_file`; and recorded IMU data (with fixes,
//! for `estimate`), through the library's `load_recorded`, with the `--max-gap-s` option
//! `estimate` and `compensate` share ([`ImuGapArgs`]).

use crate::error::{bad_arg, CliError};
use slewcal::scenario::Scenario;
use slewcal::sim::files::{load_recorded, RecordedFile, RecordedFileError};
use slewcal::sim::recorded::{ImuReadOptions, ImuReadReport, RecordedData};
use std::path::Path;

/// How an estimate passes over its record: one declaration for `estimate` and `montecarlo`.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct PassArgs {
    /// Passes over the record: each compensates with the previous pass's estimate and
    /// estimates what is left (for errors too large for one linearization).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub passes: u64,
    /// What the passes after the first do with the prior N(0, P₀): `once` counts it once (the
    /// Bayesian estimate, which keeps the prior's pull on weakly observed errors); `each`
    /// restarts every pass from P₀ about the last estimate, as PSINS's sysclbt does, so the
    /// passes converge to the data's own fit (on a noise-free record, to the true errors).
    #[arg(long, value_enum, default_value_t = PassPriorArg::Once)]
    pub pass_prior: PassPriorArg,
}

/// `--pass-prior`'s values ([`slewcal::sim::estimate::PassPrior`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PassPriorArg {
    Once,
    Each,
}

impl PassArgs {
    /// The passes (the flag's range makes the count exact).
    pub fn count(&self) -> usize {
        self.passes as usize
    }

    /// The library's pass prior.
    pub fn prior(&self) -> slewcal::sim::estimate::PassPrior {
        match self.pass_prior {
            PassPriorArg::Once => slewcal::sim::estimate::PassPrior::Once,
            PassPriorArg::Each => slewcal::sim::estimate::PassPrior::Each,
        }
    }
}

/// How an IMU file's gaps are read: one declaration for every command that reads one.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct ImuGapArgs {
    /// Accept gaps in the IMU samples (intervals longer than 1.5 median intervals, e.g.
    /// dropped samples) up to this length in seconds; `estimate` integrates across them and
    /// prints the number bridged (and writes it to estimate.json). 0: every gap is an error.
    #[arg(long, default_value_t = 0.0, value_name = "SECONDS")]
    pub max_gap_s: f64,
}

impl ImuGapArgs {
    /// The reader's options, or the flag's error (exit 2).
    pub fn options(&self) -> Result<ImuReadOptions, CliError> {
        ImuReadOptions::bridging(self.max_gap_s).map_err(|e| {
            bad_arg(
                "--max-gap-s",
                &e.value,
                &format!(
                    "0 ≤ seconds ≤ {} (0: no gap is bridged)",
                    ImuReadOptions::MAX_GAP_LIMIT_S
                ),
            )
        })
    }
}

/// The recorded-data set of an IMU file and, if given, a fixes file ([`load_recorded`]),
/// with the library's errors in the terms of the command line (a gap says how to bridge it).
pub fn load_data(
    imu: &Path,
    fixes: Option<&Path>,
    options: &ImuReadOptions,
) -> Result<(RecordedData, ImuReadReport), CliError> {
    load_recorded(imu, fixes, options).map_err(|e| data_file_error(e, options))
}

/// A data file's error in the terms of the command line.
pub fn data_file_error(e: RecordedFileError, options: &ImuReadOptions) -> CliError {
    match e {
        RecordedFileError::Read { path, source, .. } => CliError::ReadData { path, source },
        RecordedFileError::Data {
            path,
            file: RecordedFile::Imu,
            source,
        } if source.is_gap() && options.max_gap_s() == 0.0 => CliError::DataFileHint {
            path,
            source,
            hint: "--max-gap-s SECONDS accepts gaps up to SECONDS".into(),
        },
        RecordedFileError::Data { path, source, .. } => CliError::DataFile { path, source },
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

/// The `[noise]` section measured by `slewcal allan` (its allan.json), for `estimate --noise`;
/// a file that cannot be read or is not an allan.json is exit 2, naming it.
pub fn load_measured_noise(
    path: &Path,
) -> Result<slewcal::scenario::sections::NoiseSection, CliError> {
    let text = std::fs::read_to_string(path).map_err(|source| CliError::ReadData {
        path: path.to_path_buf(),
        source,
    })?;
    let report: slewcal::noise::AllanReport = serde_json::from_str(&text).map_err(|e| {
        bad_arg(
            "--noise",
            &path.display().to_string(),
            &format!("the allan.json `slewcal allan` writes ({e})"),
        )
    })?;
    Ok(report.noise_section())
}
