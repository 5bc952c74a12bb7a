//! `slewcal simulate`: the truth simulator's recorded-data set of one calibration.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::write_json_report;
use crate::output::{prepare_dir, println, write_file};
use slewcal::sim::files::{
    draw_injected_errors, Truth, FIXES_CSV, IMU_CSV, SCENARIO_TOML, SLEW_CSV, TRUTH_JSON,
};
use slewcal::sim::recorded::{format_fixes_csv, format_imu_csv, format_rate_csv};
use slewcal::sim::sensor::{run_rng, simulate};
use slewcal::study::prepare::prepare_calibration_alone;
use std::path::Path;

#[allow(clippy::too_many_arguments)]
pub fn run(
    path: Option<&Path>,
    calibration: &str,
    mission: Option<&str>,
    seed: u64,
    out: &Path,
    zero_errors: bool,
    no_noise: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let system = scenario.system().map_err(CliError::scenario)?;
    let prepared = prepare_calibration_alone(&scenario, &system, calibration, mission)
        .map_err(CliError::study)?;
    let mut rng = run_rng(seed, 0);
    let theta = draw_injected_errors(&system.model, &mut rng, zero_errors);
    let mut opts = scenario.sim_options();
    opts.noise = !no_noise;
    let data = simulate(
        &system,
        prepared.profile.as_ref(),
        scenario.calibration.duration_s,
        &theta,
        &opts,
        &mut rng,
    );
    write_file(&out.join(IMU_CSV), format_imu_csv(&data.imu))?;
    write_file(&out.join(FIXES_CSV), format_fixes_csv(&data.fixes))?;
    if let Some(rates) = &prepared.slew {
        write_file(&out.join(SLEW_CSV), format_rate_csv(rates))?;
    }
    let s = prepared.estimate_scenario(&scenario, SLEW_CSV);
    write_file(
        &out.join(SCENARIO_TOML),
        format!(
            "# written by `slewcal simulate --calibration {calibration} --seed {seed}` from {origin}\n{}",
            s.to_toml_string()
        ),
    )?;
    let truth = Truth::new(
        system.model.layout(),
        calibration,
        prepared.mission.clone(),
        seed,
        &opts,
        &theta,
    );
    // truth.json last: the record it describes is complete.
    write_json_report(out, TRUTH_JSON, &truth, false)?;
    println(&format!(
        "slewcal simulate — calibration `{calibration}`, scenario: {origin}\n{} IMU samples ({}, {} Hz), {} fixes, seed {seed}{}\nwrote {}, {}, {}, {}",
        data.imu.times_s.len(),
        opts.format.as_str(),
        opts.rate_hz,
        data.fixes.len(),
        if opts.noise { "" } else { ", no noise" },
        out.join(IMU_CSV).display(),
        out.join(FIXES_CSV).display(),
        out.join(TRUTH_JSON).display(),
        out.join(SCENARIO_TOML).display(),
    ))
}
