//! `slewcal estimate`: instrument errors from recorded data.

use crate::error::{bad_arg, CliError};
use crate::input::load_scenario;
use crate::output::write_json_report;
use crate::output::{prepare_dir, print};
use crate::tables::state_table;
use slewcal::sim::estimate::estimate;
use slewcal::sim::files::{
    load_recorded, EstimateReport, EstimateSource, RecordedFile, RecordedFileError, ESTIMATE_JSON,
};
use slewcal::sim::recorded::{ImuReadOptions, ImuReadReport, RecordedData};
use slewcal::study::prepare::prepare_calibration_alone;
use std::path::Path;

/// The recorded-data set of an IMU file and a fixes file ([`load_recorded`]), with the
/// library's errors in the terms of the command line (a gap says how to bridge it).
fn load(
    imu: &Path,
    fixes: &Path,
    options: &ImuReadOptions,
) -> Result<(RecordedData, ImuReadReport), CliError> {
    load_recorded(imu, fixes, options).map_err(|e| match e {
        RecordedFileError::Read { path, source, .. } => CliError::ReadData { path, source },
        RecordedFileError::Data {
            path,
            file: RecordedFile::Imu,
            source,
        } if source.is_gap() && options.max_gap_s() == 0.0 => CliError::DataFileHint {
            path,
            source,
            hint: "--max-gap-s SECONDS accepts gaps up to SECONDS and integrates across them"
                .into(),
        },
        RecordedFileError::Data { path, source, .. } => CliError::DataFile { path, source },
    })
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
    let options = ImuReadOptions::bridging(max_gap_s).map_err(|e| {
        bad_arg(
            "--max-gap-s",
            &e.value,
            "0 ≤ seconds ≤ 1000 (0: no gap is bridged)",
        )
    })?;
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let (mut data, read_report) = load(imu, fixes, &options)?;
    data.shift_time_s(inputs.time_offset_s);
    let system = scenario.system().map_err(CliError::scenario)?;
    let name = calibration
        .map(str::to_string)
        .unwrap_or_else(|| scenario.study.calibrations[0].clone());
    let prepared =
        prepare_calibration_alone(&scenario, &system, &name, mission).map_err(CliError::study)?;
    let est =
        estimate(&system, prepared.profile.as_ref(), &data, None).map_err(CliError::Estimate)?;
    let source = EstimateSource {
        imu_file: imu.display().to_string(),
        fixes_file: fixes.display().to_string(),
        max_gap_s,
        read: read_report,
        time_offset_s: inputs.time_offset_s,
    };
    let report = EstimateReport::new(
        &system,
        &name,
        &est,
        &prepared.record.final_sigma(),
        &data,
        &source,
    );
    let file = write_json_report(out, ESTIMATE_JSON, &report, json)?;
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
fn inconsistency(report: &EstimateReport, t0: f64, file: &Path) -> Result<(), CliError> {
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
