//! `slewcal simulate`: the truth simulator's recorded-data set of one calibration.

use crate::commands::{load_scenario, write_json_report, CliError};
use crate::output::{prepare_dir, println, write_file};
use serde::Serialize;
use slewcal::sim::recorded::{format_fixes_csv, format_imu_csv, ImuFormat};
use slewcal::sim::sensor::{draw_truth, run_rng, simulate};
use slewcal::study::prepare::prepare_calibration_alone;
use std::path::Path;

/// `truth.json`: what was injected.
#[derive(Serialize)]
struct Truth {
    slewcal_version: String,
    calibration: String,
    mission: Option<String>,
    seed: u64,
    noise: bool,
    sensor_rate_hz: f64,
    sensor_format: ImuFormat,
    /// The true instrument errors, per state.
    instrument_errors: Vec<StateValue>,
}

#[derive(Serialize)]
struct StateValue {
    name: String,
    unit: String,
    value: f64,
}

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
    let model = &system.model;
    let layout = model.layout();
    let mut rng = run_rng(seed, 0);
    let mut theta = draw_truth(model, &mut rng);
    // The record does not depend on the estimator's initial error: only the instrument part.
    theta.rows_mut(0, slewcal::model::state::NAV_DIM).fill(0.0);
    if zero_errors {
        theta.fill(0.0);
    }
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
    write_file(&out.join("imu.csv"), format_imu_csv(&data.imu))?;
    write_file(&out.join("fixes.csv"), format_fixes_csv(&data.fixes))?;
    // The scenario estimate needs: this calibration only; a designed slew as its replay.
    let mut s = scenario.clone();
    match &prepared.slew {
        Some(rates) => {
            write_file(
                &out.join("slew.csv"),
                slewcal::sim::recorded::format_rate_csv(rates),
            )?;
            s.study.calibrations = vec!["replay".into()];
            s.replay.file = "slew.csv".into();
            s.replay.reorient = calibration == "improved_optimal_slew";
        }
        None => s.study.calibrations = vec![calibration.to_string()],
    }
    s.replay_rates = None;
    write_file(
        &out.join("scenario.toml"),
        format!(
            "# written by `slewcal simulate --calibration {calibration} --seed {seed}` from {origin}\n{}",
            s.to_toml_string()
        ),
    )?;
    let truth = Truth {
        slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
        calibration: calibration.to_string(),
        mission: prepared.mission.clone(),
        seed,
        noise: opts.noise,
        sensor_rate_hz: opts.rate_hz,
        sensor_format: opts.format,
        instrument_errors: layout
            .instrument_range()
            .map(|i| {
                let (name, unit) = layout.state(i).expect("in layout");
                StateValue {
                    name,
                    unit: unit.to_string(),
                    value: theta[i],
                }
            })
            .collect(),
    };
    // truth.json last: the record it describes is complete.
    write_json_report(out, "truth.json", &truth, false)?;
    println(&format!(
        "slewcal simulate — calibration `{calibration}`, scenario: {origin}\n{} IMU samples ({}, {} Hz), {} fixes, seed {seed}{}\nwrote {}, {}, {}, {}",
        data.imu.times_s.len(),
        opts.format.as_str(),
        opts.rate_hz,
        data.fixes.len(),
        if opts.noise { "" } else { ", no noise" },
        out.join("imu.csv").display(),
        out.join("fixes.csv").display(),
        out.join("truth.json").display(),
        out.join("scenario.toml").display(),
    ))
}
