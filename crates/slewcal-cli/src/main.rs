//! `slewcal`: design and judge IMU calibration maneuvers. A thin binary over the `slewcal`
//! library: it parses arguments, reads and writes files, and prints tables. Exit codes: 0 on
//! success, 2 for bad input (arguments, scenario, data files), 3 for a result that fails its
//! own consistency check (written and flagged), 1 for any other failure.

mod args;
mod commands;
mod estimate_cmd;
mod figures;
mod montecarlo_cmd;
mod observe_cmd;
mod orient_cmd;
mod progress;
mod report;
mod report_cmd;
mod simulate_cmd;
mod study_files;
mod tables;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            let kind = match err.exit_code() {
                3 => "warning",
                _ => "error",
            };
            eprintln!("{kind}: {err}");
            let mut source = std::error::Error::source(&err);
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::from(err.exit_code())
        }
    }
}
