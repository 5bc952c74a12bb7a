//! `slewcal estimate`: instrument errors from recorded data.

use crate::commands::{bad_arg, load_scenario, write_json_report, CliError};
use crate::output::{prepare_dir, print};
use crate::tables::state_table;
use serde::Serialize;
use slewcal::sim::consistency::{estimate_consistency, Consistency};
use slewcal::sim::estimate::estimate;
use slewcal::sim::recorded::{
    read_fixes_csv, read_imu_csv, ImuFormat, ImuReadOptions, ImuReadReport, RecordedData,
};
use slewcal::study::prepare::prepare_calibration_alone;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

/// `estimate.json`.
#[derive(Serialize)]
struct EstimateJson {
    slewcal_version: String,
    imu_file: String,
    fixes_file: String,
    imu_format: ImuFormat,
    calibration: String,
    fixes: usize,
    steps: usize,
    /// The largest gap in the IMU samples that was accepted (s; 0: none).
    max_gap_s: f64,
    /// Gaps (intervals longer than 1.5 median intervals) integrated across.
    gaps_bridged: usize,
    /// RMS of the position residuals over the second half of the fixes (m).
    residual_rms_m: f64,
    /// Mean normalized innovation squared (3 expected).
    nis_mean: f64,
    /// The time stamp subtracted from every recorded time (`--time-offset-s`, s).
    time_offset_s: f64,
    /// Whether every consistency test passes; when not, the command exits 3.
    consistent: bool,
    /// The filter's consistency tests on these data (NIS, residual, prior).
    consistency: Consistency,
    /// How to compensate: the IMU reads `ũ = u + b + (diag(s) + [m×] + ñ) u` for true input
    /// `u` (gyro: ω_IP^P in rad/s; accel: f^P in m/s²), ñ = [[0,n3,n2],[n3,0,n1],[n2,n1,0]];
    /// solve for u.
    error_model: String,
    /// Per instrument state: estimate, its 1σ, the prior 1σ, and the covariance analysis's 1σ.
    states: Vec<StateEstimate>,
    /// Block name (`gyro_bias`, …) → the estimated [x, y, z].
    compensation: BTreeMap<String, [f64; 3]>,
}

#[derive(Serialize)]
struct StateEstimate {
    name: String,
    unit: String,
    estimate: f64,
    sigma: f64,
    prior_sigma: f64,
    covariance_sigma: f64,
}

/// Open a data file for reading, line by line.
fn open(path: &Path) -> Result<BufReader<File>, CliError> {
    File::open(path)
        .map(BufReader::new)
        .map_err(|source| CliError::ReadData {
            path: path.to_path_buf(),
            source,
        })
}

/// The recorded-data set of an IMU file and a fixes file, and what reading the IMU file found.
pub fn load_recorded(
    imu: &Path,
    fixes: &Path,
    options: &ImuReadOptions,
) -> Result<(RecordedData, ImuReadReport), CliError> {
    let (imu_rec, report) = read_imu_csv(open(imu)?, options).map_err(|source| {
        if source.is_gap() && options.max_gap_s == 0.0 {
            CliError::DataFileHint {
                path: imu.to_path_buf(),
                source,
                hint: "--max-gap-s SECONDS accepts gaps up to SECONDS and integrates across them"
                    .into(),
            }
        } else {
            CliError::DataFile {
                path: imu.to_path_buf(),
                source,
            }
        }
    })?;
    let fixes_rec = read_fixes_csv(open(fixes)?, Some(imu_rec.span_s())).map_err(|source| {
        CliError::DataFile {
            path: fixes.to_path_buf(),
            source,
        }
    })?;
    Ok((
        RecordedData {
            imu: imu_rec,
            fixes: fixes_rec,
        },
        report,
    ))
}

/// The recorded data `estimate` reads, and how.
pub struct Inputs<'a> {
    pub imu: &'a Path,
    pub fixes: &'a Path,
    /// Subtracted from every recorded time (s).
    pub time_offset_s: f64,
    /// Gaps in the IMU samples up to this length (s) are bridged; 0: none.
    pub max_gap_s: f64,
}

pub fn run(
    path: Option<&Path>,
    inputs: &Inputs<'_>,
    calibration: Option<&str>,
    mission: Option<&str>,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    let (imu, fixes, max_gap_s) = (inputs.imu, inputs.fixes, inputs.max_gap_s);
    if !inputs.time_offset_s.is_finite() {
        return Err(bad_arg(
            "--time-offset-s",
            &inputs.time_offset_s.to_string(),
            "a finite time (s)",
        ));
    }
    if !(max_gap_s.is_finite() && (0.0..=1e3).contains(&max_gap_s)) {
        return Err(bad_arg(
            "--max-gap-s",
            &max_gap_s.to_string(),
            "0 ≤ seconds ≤ 1000 (0: no gap is bridged)",
        ));
    }
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let options = ImuReadOptions { max_gap_s };
    let (mut data, read_report) = load_recorded(imu, fixes, &options)?;
    data.shift_time_s(inputs.time_offset_s);
    let system = scenario.system().map_err(CliError::scenario)?;
    let name = calibration
        .map(str::to_string)
        .unwrap_or_else(|| scenario.study.calibrations[0].clone());
    let prepared =
        prepare_calibration_alone(&scenario, &system, &name, mission).map_err(CliError::study)?;
    let est =
        estimate(&system, prepared.profile.as_ref(), &data, None).map_err(CliError::Estimate)?;
    let layout = system.model.layout();
    let prior = system.model.prior_sigma();
    let cov_sigma = prepared.record.final_sigma();
    let states: Vec<StateEstimate> = layout
        .instrument_range()
        .map(|i| {
            let (n, u) = layout.state(i).expect("in layout");
            StateEstimate {
                name: n,
                unit: u.to_string(),
                estimate: est.theta[i],
                sigma: est.p_final[(i, i)].sqrt(),
                prior_sigma: prior[i],
                covariance_sigma: cov_sigma[i],
            }
        })
        .collect();
    let compensation = layout
        .instrument_blocks()
        .map(|b| {
            let r = b.range.start;
            (
                b.name.clone(),
                [est.theta[r], est.theta[r + 1], est.theta[r + 2]],
            )
        })
        .collect();
    let consistency = estimate_consistency(&est, &system.model);
    let report = EstimateJson {
        slewcal_version: env!("CARGO_PKG_VERSION").to_string(),
        imu_file: imu.display().to_string(),
        fixes_file: fixes.display().to_string(),
        imu_format: data.imu.format,
        calibration: name.clone(),
        fixes: est.n_fixes,
        steps: est.n_steps,
        max_gap_s,
        gaps_bridged: read_report.gaps_bridged,
        residual_rms_m: est.residual_rms_m,
        nis_mean: est.nis_mean,
        time_offset_s: inputs.time_offset_s,
        consistent: consistency.consistent(),
        consistency,
        error_model: "reading = u + b + (diag(s) + [m×] + ñ) u, ñ = [[0,n3,n2],[n3,0,n1],[n2,n1,0]]; compensate by solving for u".into(),
        states,
        compensation,
    };
    let file = write_json_report(out, "estimate.json", &report, json)?;
    let verdict = inconsistency(&report, data.imu.span_s().0, &file);
    if json {
        return verdict;
    }
    let table = state_table(
        &["estimate", "1σ", "prior 1σ", "1σ cov-only"],
        report.states.iter().map(|s| {
            (
                s.name.as_str(),
                s.unit.as_str(),
                vec![
                    format!("{:+.4e}", s.estimate),
                    format!("{:.3e}", s.sigma),
                    format!("{:.3e}", s.prior_sigma),
                    format!("{:.3e}", s.covariance_sigma),
                ],
            )
        }),
    );
    let gaps = match read_report.gaps_bridged {
        0 => String::new(),
        n => format!(
            "; {n} gap{} bridged (the longest {:.6} s; sample interval {:.6} s)",
            if n == 1 { "" } else { "s" },
            read_report.longest_gap_s,
            read_report.median_interval_s
        ),
    };
    let c = &report.consistency;
    let printed = print(&format!(
        "slewcal estimate — {} ({} samples, {}{gaps}) and {} ({} fixes), calibration `{name}`, scenario: {origin}\n\
         position residuals {:.3e} m RMS (second half; {:.3e} m expected), mean NIS {:.2} (3 expected, 99% interval [{:.2}, {:.2}]){}\n\
         consistency: {}\n\n{}\n\
         1σ cov-only: the covariance analysis of the same calibration (the filter's own 1σ should agree)\n\
         wrote {}\n",
        imu.display(),
        data.imu.times_s.len(),
        data.imu.format.as_str(),
        fixes.display(),
        est.n_fixes,
        est.residual_rms_m,
        c.residual.expected_rms_m,
        est.nis_mean,
        c.nis.interval_99[0],
        c.nis.interval_99[1],
        if c.nis.below {
            " — below: the data are quieter than the scenario's noise"
        } else {
            ""
        },
        if report.consistent {
            "the data fit the model (NIS, residual and prior tests pass)"
        } else {
            "FAILED (see the warning on stderr)"
        },
        table,
        file.display()
    ));
    // An inconsistent result says so (exit 3) even when stdout has gone.
    verdict.and(printed)
}

/// `Err(Inconsistent)` naming the failed tests and the likely causes when the estimate fails
/// its consistency tests; `t0` is the first IMU time after the offset.
fn inconsistency(report: &EstimateJson, t0: f64, file: &Path) -> Result<(), CliError> {
    if report.consistent {
        return Ok(());
    }
    let mut msg = format!(
        "the estimate does not fit the model; results written to {} with \"consistent\": false",
        file.display()
    );
    for f in report.consistency.failures() {
        msg.push_str(&format!("\n  failed: {f}"));
    }
    msg.push_str("\n  likely causes:");
    if t0.abs() > 1.0 {
        msg.push_str(&format!(
            "\n  - a time offset: the IMU record starts at t = {t0} s, but recorded times must count from the profile's t = 0 (pass --time-offset-s {t0} if the recording's clock starts elsewhere)"
        ));
    }
    msg.push_str(&format!(
        "\n  - the wrong scenario: the fixture (site, arm length and rate, fix schedule and σ), the prior or the noise differ from the run that recorded the data\n  \
         - the wrong calibration: the platform flew another motion than `{}` (--calibration, --mission)",
        report.calibration
    ));
    if t0.abs() <= 1.0 {
        msg.push_str(
            "\n  - a time offset between the recording and the profile's t = 0 (--time-offset-s)",
        );
    }
    Err(CliError::Inconsistent(msg))
}
