//! Command-line arguments.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Design and judge IMU calibration maneuvers on a centrifuge (covariance analysis of the
/// 33-state error model of Becker 2005).
#[derive(Debug, Parser)]
#[command(name = "slewcal", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the default scenario as TOML, with a comment on every key.
    Scenario {
        /// Print the scenario reference as a Markdown table instead.
        #[arg(long)]
        markdown: bool,
    },
    /// Solve and fly the scenario's mission; print the trajectory and the miss sensitivity to
    /// every instrument error.
    Mission {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Print the missions as JSON instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Run every calibration the scenario lists and compare them per instrument state and by
    /// the miss they leave on each mission.
    Study {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Output directory for summary.json and sigma_<calibration>.csv.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print summary.json to stdout instead of the tables.
        #[arg(long)]
        json: bool,
    },
}
