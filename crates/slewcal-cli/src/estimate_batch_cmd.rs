//! `slewcal estimate --method batch`: a hand-held record ([fixture] kind = "handheld") fitted
//! by imu_tk's two costs ([`slewcal::handheld::batch`]). Writes estimate.json (the batch's
//! report: every static interval, the states with their 1σ, imu_tk's residuals),
//! calibration.json, Kalibr's imu.yaml and imu_tk's two `.calib` files. A record the fit
//! cannot take (too few statics, every static about one axis, no initial rest) exits 2 with
//! the reason; a fit that did not converge, or whose residuals the record's noise does not
//! explain, is written and flagged, exit 3.

use crate::error::{bad_arg, CliError};
use crate::input::{load_data, load_scenario, ImuFileArgs};
use crate::output::{prepare_dir, print, write_file, write_json_report};
use crate::tables::state_table;
use slewcal::handheld::imu_tk::{
    format_calib, from_compensation, IMU_TK_ACC_CALIB, IMU_TK_GYRO_CALIB,
};
use slewcal::handheld::report::{full_layout, BatchReport, MAX_CHI2_PER_DOF};
use slewcal::handheld::suggest::{suggest, Suggestion};
use slewcal::handheld::{fit, Site};
use slewcal::sim::calibration_file::{CalibrationFile, CALIBRATION_JSON};
use slewcal::sim::estimate::EstimateError;
use slewcal::sim::exports::{kalibr_imu_yaml, KALIBR_IMU_YAML};
use slewcal::sim::files::ESTIMATE_JSON;
use std::path::Path;

pub fn run(
    path: Option<&Path>,
    imu: &Path,
    imu_args: &ImuFileArgs,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    if scenario.fixture.kind != "handheld" {
        return Err(bad_arg(
            "--method",
            "batch",
            &format!(
                "a hand-held scenario (fixture.kind = \"handheld\"; this one's is \"{}\"): the \
                 batch fit is imu_tk's method for records without a fixture",
                scenario.fixture.kind
            ),
        ));
    }
    let file_options = imu_args.options(&scenario.sensor)?;
    prepare_dir("--out", out)?;
    let (data, read_report) = load_data(imu, None, &file_options)?;
    let system = scenario.system().map_err(CliError::scenario)?;
    let site = scenario.site_geodetic();
    let detector = scenario.handheld.detector();
    let fitted = fit(&data.imu, &Site::of(&scenario.earth(), &site), &detector)
        .map_err(|e| CliError::Estimate(EstimateError::Data(format!("{}: {e}", imu.display()))))?;
    let (theta, p) = full_layout(&system.model, &fitted).map_err(|e| {
        bad_arg(
            "--method",
            "batch",
            &format!("{e}; set model.terms = [\"gyro_bias\", \"accel_bias\", \"gyro_scale_matrix\", \"accel_scale_matrix\"]"),
        )
    })?;
    let batch_site = Site::of(&scenario.earth(), &site);
    let names = system.model.layout().state_names();
    let prior = system.model.prior_sigma();
    let prior_of = |n: &str| names.iter().position(|m| m == n).map(|i| prior[i]);
    let suggestion = suggest(&fitted, &batch_site, &prior_of);
    let report = BatchReport::new(
        &fitted,
        &system.model,
        &detector,
        &imu.display().to_string(),
        read_report.file_format,
        data.imu.format,
        data.imu.times_s.len(),
        scenario.site_gravity(),
        suggestion,
    );
    let file = write_json_report(out, ESTIMATE_JSON, &report, json)?;
    let calibration = CalibrationFile::new(
        &system.model,
        &theta,
        &p,
        "handheld_batch",
        scenario.model.platform_frame,
        Some(report.gravity),
    )
    .map_err(|e| {
        CliError::Inconsistent(format!(
            "{e}; results written to {} (no {CALIBRATION_JSON}): the fit's scale matrix is singular",
            file.display()
        ))
    })?;
    let cal_path = write_json_report(out, CALIBRATION_JSON, &calibration, false)?;
    write_file(
        &out.join(KALIBR_IMU_YAML),
        kalibr_imu_yaml(&system.noise, scenario.sensor.rate_hz, "/imu0"),
    )?;
    let c = &fitted.calibration;
    let tk = from_compensation(&c.m_a(), &c.b_a, &c.m_g(), &c.b_g);
    write_file(&out.join(IMU_TK_ACC_CALIB), format_calib(&tk.accel))?;
    write_file(&out.join(IMU_TK_GYRO_CALIB), format_calib(&tk.gyro))?;
    let verdict = verdict(&report, &file);
    if json {
        return verdict;
    }
    let table = state_table(
        &["estimate", "1σ", "prior 1σ"],
        report.states.iter().map(|s| {
            (
                s.name.as_str(),
                s.unit.as_str(),
                vec![
                    format!("{:+.4e}", s.estimate),
                    format!("{:.3e}", s.sigma),
                    format!("{:.3e}", s.prior_sigma),
                ],
            )
        }),
    );
    let r = &tk.c_p_to_b;
    let printed = print(&format!(
        "slewcal estimate --method batch — {} ({}, {} samples), scenario: {origin}\n\
         statics: {} found at threshold multiple {} (tried {}..={})\n\
         imu_tk's residuals: accelerometer |a| − |g| {:.3e} m/s² RMS, gyro {:.3e} rad RMS after each motion\n\
         stages: accelerometer χ²/dof {:.2} ({}), gyro χ²/dof {:.2} ({})\n\n{}\n\
         initial heading {:+.3} rad ± {:.3} (a nuisance of the gyro fit)\n\
         {}\
         wrote {}, {}, {KALIBR_IMU_YAML}, {IMU_TK_ACC_CALIB} and {IMU_TK_GYRO_CALIB} (imu_tk's frame B = R P, R rows [{:+.6} {:+.6} {:+.6}; {:+.6} {:+.6} {:+.6}; {:+.6} {:+.6} {:+.6}])\n",
        imu.display(),
        read_report.file_format,
        data.imu.times_s.len(),
        report.statics.len(),
        report.threshold_multiple,
        detector.multiple_min,
        detector.multiple_max,
        report.accel_rms_m_s2,
        report.gyro_rms_rad,
        report.accel.chi2_per_dof,
        report.accel.termination,
        report.gyro.chi2_per_dof,
        report.gyro.termination,
        table,
        report.initial_heading_rad,
        report.initial_heading_sigma_rad,
        suggestion_text(
            report.suggestion.as_ref(),
            "the fit's covariance is singular"
        ),
        file.display(),
        cal_path.display(),
        r[(0, 0)], r[(0, 1)], r[(0, 2)], r[(1, 0)], r[(1, 1)], r[(1, 2)], r[(2, 0)], r[(2, 1)], r[(2, 2)],
    ));
    verdict.and(printed)
}

/// The worst-observed states (name, 1σ, fraction of the prior 1σ), as a person reads them.
pub(crate) fn worst_text<'a>(worst: impl Iterator<Item = (&'a str, f64, f64)>) -> String {
    worst
        .map(|(name, sigma, fraction)| {
            format!(
                "{name} (1σ {sigma:.3e}, {:.0} % of its prior)",
                100.0 * fraction
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The worst-observed states and the orientation to add, as a person reads them (`none`: why
/// there is no suggestion).
pub(crate) fn suggestion_text(suggestion: Option<&Suggestion>, none: &str) -> String {
    let Some(s) = suggestion else {
        return format!("no suggestion: {none}\n");
    };
    let worst = worst_text(
        s.worst
            .iter()
            .map(|w| (w.name.as_str(), w.sigma, w.fraction_of_prior)),
    );
    let after: Vec<String> = s
        .worst
        .iter()
        .map(|w| format!("{:.3e}", w.sigma_with_suggestion))
        .collect();
    format!(
        "worst observed: {worst}\nadd an orientation: {} (their 1σ would become {})\n",
        s.suggested.orientation,
        after.join(", ")
    )
}

/// Exit 3 (written, flagged) when a stage did not converge or its residuals are more than the
/// record's noise explains.
fn verdict(report: &BatchReport, file: &Path) -> Result<(), CliError> {
    if report.consistent {
        return Ok(());
    }
    let mut msg = format!(
        "the batch fit is flagged; results written to {} with \"consistent\": false",
        file.display()
    );
    for (name, stage) in [("accelerometer", &report.accel), ("gyro", &report.gyro)] {
        if !stage.converged {
            msg.push_str(&format!(
                "\n  {name} stage did not converge: {} after {} evaluations",
                stage.termination, stage.evaluations
            ));
        } else if stage.chi2_per_dof > MAX_CHI2_PER_DOF {
            msg.push_str(&format!(
                "\n  {name} stage: χ²/dof {:.2} > {MAX_CHI2_PER_DOF}: the residuals are larger than the record's noise (motion inside the statics, or a model without a term the IMU has)",
                stage.chi2_per_dof
            ));
        }
    }
    Err(CliError::Inconsistent(msg))
}
