//! The command-line tool's integration tests, one binary (each file of `tests/` used to be its
//! own binary, and each linked the whole library). Every file is a module named as it was, so a
//! test's path starts with its file: `cargo test -p slewcal-cli --test it robust::` runs one
//! file's tests. They run the `slewcal` binary cargo builds for them (`CARGO_BIN_EXE_slewcal`).

mod allan;
mod calibration_files;
mod chromium;
mod cli;
mod consistency;
mod examples;
mod handheld;
mod imu_formats;
mod optimized;
mod output_dir;
mod recorded_data;
mod report;
mod robust;
mod schemas;
mod sweep;
mod table_design;
