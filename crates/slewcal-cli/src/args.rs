//! Command-line arguments.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Design and judge IMU calibration maneuvers on a centrifuge (covariance analysis of the
/// 33-state error model of Becker 2005).
#[derive(Debug, Parser)]
#[command(name = "slewcal", version, about)]
pub struct Cli {
    /// No progress bars on stderr (they are shown only when stderr is a terminal anyway).
    #[arg(long, global = true)]
    pub quiet: bool,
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
        /// Output directory for summary.json, the CSV files, figures/ and report.html.
        #[arg(long, default_value = "slewcal-out")]
        out: PathBuf,
        /// Print summary.json to stdout instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// Rebuild DIR/figures/ and DIR/report.html from the summary.json and CSV files that
    /// `slewcal study --out DIR` wrote.
    Report {
        /// A directory written by `slewcal study --out DIR`.
        dir: PathBuf,
    },
    /// Prior-free and information analysis of one calibration (thesis §4.1–4.2): the
    /// unobservable combinations, the weakest directions, eq. 4.11/4.15/4.21.
    Observe {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// The calibration to analyse.
        #[arg(long)]
        calibration: String,
        /// For a designed slew: the mission it is designed for (default: the first listed).
        #[arg(long)]
        mission: Option<String>,
        /// Print the analysis as JSON instead of the report.
        #[arg(long)]
        json: bool,
    },
    /// Orientation design of the baseball stitch (thesis §3.3): the constant orientation that
    /// minimizes the accelerometer errors' velocity variance along a mission covector, the
    /// eigenvalue bound, and covariance runs of the original and the reoriented stitch.
    Orient {
        /// Scenario file (TOML); the embedded thesis default when omitted.
        scenario: Option<PathBuf>,
        /// Mission whose covector gives λ; default the first of the scenario's study.missions.
        #[arg(long, value_parser = ["slewing", "stabilized"])]
        mission: Option<String>,
        /// Which covector of the mission gives λ (its velocity part at launch).
        #[arg(long, default_value = "downrange", value_parser = ["downrange", "crossrange"])]
        covector: String,
        /// Print the design as JSON instead of the tables.
        #[arg(long)]
        json: bool,
    },
}
