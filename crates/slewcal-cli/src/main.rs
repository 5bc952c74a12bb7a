//! `slewcal`: design and judge IMU calibration maneuvers. A thin binary over the `slewcal`
//! library: it parses arguments, reads and writes files, and prints tables. Exit codes: 0 on
//! success (also when the reader of standard output goes away early, as `| head` does), 2 for
//! bad input (arguments, scenario, data files), 3 for a result that fails its own consistency
//! check (written and flagged), 1 for any other failure.
//!
//! Every write to standard output and to files goes through [`output`]; `print!`/`println!`
//! and `eprint!`/`eprintln!` (which panic on a closed stream) are denied.
#![deny(clippy::print_stdout, clippy::print_stderr)]

mod allan_cmd;
mod args;
mod chart;
mod commands;
mod compensate_cmd;
mod design_cmd;
mod error;
mod estimate_batch_cmd;
mod estimate_cmd;
mod figures;
mod input;
mod montecarlo_cmd;
mod observe_cmd;
mod orient_cmd;
mod output;
mod progress;
mod report;
mod report_cmd;
mod simulate_cmd;
mod study_files;
mod sweep_cmd;
mod tables;

use clap::Parser;
use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error::CliError::StdoutClosed) => ExitCode::SUCCESS,
        Err(err) => {
            // A result that fails its consistency check was written: a warning, not an error.
            let kind = match err.exit_code() {
                3 => "warning",
                _ => "error",
            };
            let mut text = format!("{kind}: {err}\n");
            let mut source = std::error::Error::source(&err);
            while let Some(s) = source {
                text.push_str(&format!("  caused by: {s}\n"));
                source = s.source();
            }
            // Nothing more can be done if stderr is closed too.
            let _ = std::io::stderr().write_all(text.as_bytes());
            ExitCode::from(err.exit_code())
        }
    }
}
