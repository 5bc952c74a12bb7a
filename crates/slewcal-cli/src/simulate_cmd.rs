//! `slewcal simulate`: the truth simulator's recorded-data set of one calibration.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::write_json_report;
use crate::output::{prepare_dir, println, write_file};
use slewcal::sim::files::{
    FIXES_CSV, IMU_CSV, REORIENT_CSV, SCENARIO_TOML, SLEW_CSV, STATIC_CSV, TRUTH_JSON,
};
use slewcal::sim::recorded::{format_fixes_csv, format_imu_csv, format_rate_csv};
use slewcal::sim::static_intervals::format_static_csv;
use slewcal::study::pipeline::{simulate_calibration, SimulateError, SimulateRequest, Simulation};
use std::path::Path;

#[allow(clippy::too_many_arguments)]
pub fn run(
    path: Option<&Path>,
    calibration: &str,
    mission: Option<&str>,
    seed: u64,
    out: &Path,
    zero_errors: bool,
    errors: Option<&Path>,
    no_noise: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let system = scenario.system().map_err(CliError::scenario)?;
    let errors_toml = match errors {
        Some(path) => Some(
            std::fs::read_to_string(path).map_err(|source| CliError::ReadData {
                path: path.to_path_buf(),
                source,
            })?,
        ),
        None => None,
    };
    let request = SimulateRequest {
        calibration,
        mission,
        seed,
        zero_errors,
        errors_toml: errors_toml.as_deref(),
        noise: !no_noise,
    };
    let Simulation {
        prepared,
        data,
        static_intervals,
        options: opts,
        truth,
    } = simulate_calibration(&scenario, &system, &request).map_err(|e| match e {
        SimulateError::Study(e) => CliError::study(e),
        SimulateError::Errors(source) => CliError::ErrorsFile {
            path: errors.expect("errors come from a file").to_path_buf(),
            source,
        },
    })?;
    write_file(&out.join(IMU_CSV), format_imu_csv(&data.imu))?;
    let mut written = vec![out.join(IMU_CSV)];
    if !data.fixes.is_empty() {
        write_file(&out.join(FIXES_CSV), format_fixes_csv(&data.fixes))?;
        written.push(out.join(FIXES_CSV));
    }
    if !static_intervals.is_empty() {
        write_file(&out.join(STATIC_CSV), format_static_csv(&static_intervals))?;
        written.push(out.join(STATIC_CSV));
    }
    if let Some(rates) = &prepared.slew {
        write_file(&out.join(SLEW_CSV), format_rate_csv(rates))?;
    }
    if !prepared.reorientations.is_empty() {
        write_file(
            &out.join(REORIENT_CSV),
            slewcal::sim::recorded::format_reorient_csv(&prepared.reorientations),
        )?;
    }
    let s = prepared.estimate_scenario_with(&scenario, SLEW_CSV, REORIENT_CSV);
    write_file(
        &out.join(SCENARIO_TOML),
        format!(
            "# written by `slewcal simulate --calibration {calibration} --seed {seed}` from {origin}\n{}",
            s.to_toml_string()
        ),
    )?;
    // truth.json last: the record it describes is complete.
    write_json_report(out, TRUTH_JSON, &truth, false)?;
    written.push(out.join(TRUTH_JSON));
    written.push(out.join(SCENARIO_TOML));
    let zupts = match data.zupts.len() {
        0 => String::new(),
        n => format!(", {n} zero-velocity updates"),
    };
    println(&format!(
        "slewcal simulate — calibration `{calibration}`, scenario: {origin}\n{} IMU samples ({}, {} Hz), {} fixes{zupts}, seed {seed}{}\nwrote {}",
        data.imu.times_s.len(),
        opts.format.as_str(),
        opts.rate_hz,
        data.fixes.len(),
        if opts.noise { "" } else { ", no noise" },
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    ))
}
