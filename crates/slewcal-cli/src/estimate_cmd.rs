//! `slewcal estimate`: instrument errors from recorded data.

use crate::error::{bad_arg, CliError};
use crate::input::{data_file_error, load_data, load_scenario, ImuFileArgs};
use crate::output::write_json_report;
use crate::output::{prepare_dir, print, write_file};
use crate::tables::state_table;
use slewcal::sim::calibration_file::{CalibrationFile, CALIBRATION_JSON};
use slewcal::sim::estimate::EstimateError;
use slewcal::sim::exports::{kalibr_imu_yaml, ImucalCalibration, IMUCAL_JSON, KALIBR_IMU_YAML};
use slewcal::sim::files::{load_static_intervals, EstimateReport, EstimateSource, ESTIMATE_JSON};
use slewcal::study::pipeline::{
    add_zero_velocity_updates, estimate_calibration, EstimateOutcome, EstimateRunError,
    HandheldEstimateError, ReferencesError, ZuptSource,
};
use std::path::Path;

/// The recorded data `estimate` reads, and how.
pub struct Inputs<'a> {
    pub imu: &'a Path,
    pub fixes: Option<&'a Path>,
    /// The static intervals' file; `None`: the detector, on a fixture with zero-velocity
    /// updates.
    pub static_intervals: Option<&'a Path>,
    /// Passes over the record (≥ 1), and what the later ones do with the prior.
    pub passes: crate::input::PassArgs,
    /// Subtracted from every recorded time (s).
    pub time_offset_s: f64,
    /// How the IMU file is read (its format, topic, stamps, counts; gaps up to `max_gap_s`
    /// bridged).
    pub imu_args: ImuFileArgs,
    /// `slewcal allan`'s allan.json, whose [noise] replaces the scenario's.
    pub noise: Option<&'a Path>,
}

pub fn run(
    path: Option<&Path>,
    inputs: &Inputs<'_>,
    calibration: Option<&str>,
    mission: Option<&str>,
    out: &Path,
    json: bool,
) -> Result<(), CliError> {
    let (imu, fixes, max_gap_s) = (inputs.imu, inputs.fixes, inputs.imu_args.gaps.max_gap_s);
    if !inputs.time_offset_s.is_finite() {
        return Err(bad_arg(
            "--time-offset-s",
            &inputs.time_offset_s.to_string(),
            "a finite time (s)",
        ));
    }
    let (mut scenario, mut origin) = load_scenario(path)?;
    if let Some(allan) = inputs.noise {
        scenario.noise = crate::input::load_measured_noise(allan)?;
        scenario.validate().map_err(CliError::scenario)?;
        origin = format!("{origin}, [noise] from {}", allan.display());
    }
    let file_options = inputs.imu_args.options(&scenario.sensor)?;
    let options = file_options.read;
    prepare_dir("--out", out)?;
    let (mut data, read_report) = load_data(imu, fixes, &file_options)?;
    data.shift_time_s(inputs.time_offset_s);
    // Zero-velocity updates, on a fixture that has them: in the given static intervals, or in
    // those the detector finds.
    let given = match inputs.static_intervals {
        Some(path) if scenario.zupt_spec().is_some() => {
            Some(load_static_intervals(path).map_err(|e| data_file_error(e, &options))?)
        }
        // Refused below: the fixture has no zero-velocity updates.
        Some(_) => Some(Vec::new()),
        None => None,
    };
    let handheld = scenario.fixture.kind == "handheld";
    if let (true, Some(f)) = (handheld, fixes) {
        return Err(bad_arg(
            "--fixes",
            &f.display().to_string(),
            "no fixes on a hand-held scenario (fixture.kind = \"handheld\"): its references are \
             zero-velocity updates in the statics (--static, or imu_tk's detector)",
        ));
    }
    let static_source = if handheld {
        inputs
            .static_intervals
            .map_or_else(|| "detector".to_string(), |p| p.display().to_string())
    } else {
        let zupt_source = add_zero_velocity_updates(&scenario, &mut data, given.as_deref())
            .map_err(|e| {
                match e {
            ReferencesError::StaticWithoutZupts => bad_arg(
                "--static",
                &inputs.static_intervals.unwrap().display().to_string(),
                "a fixture with zero-velocity updates (fixture.kind = \"rate_table\")",
            ),
            ReferencesError::NoReferences => bad_arg(
                "--fixes",
                "(none)",
                "a fixes file, or on a rate table static intervals (--static) or a record in which \
                 the detector finds some",
            ),
        }
            })?;
        let static_source = match (zupt_source, inputs.static_intervals) {
            (ZuptSource::Given, Some(path)) => path.display().to_string(),
            (ZuptSource::Detector, _) => "detector".to_string(),
            _ => String::new(),
        };
        static_source
    };
    let system = scenario.system().map_err(CliError::scenario)?;
    let fixes_file = fixes.map(|f| f.display().to_string()).unwrap_or_default();
    let source = EstimateSource {
        imu_file: imu.display().to_string(),
        fixes_file: fixes_file.clone(),
        static_source: static_source.clone(),
        passes: inputs.passes.count(),
        pass_prior: inputs.passes.prior(),
        max_gap_s,
        read: read_report,
        time_offset_s: inputs.time_offset_s,
        gravity: scenario.site_gravity(),
    };
    let EstimateOutcome {
        calibration: name,
        estimate: est,
        report,
    } = if handheld {
        slewcal::study::pipeline::estimate_handheld(
            &scenario,
            &system,
            &mut data,
            given.as_deref(),
            &source,
            &slewcal::progress::go_on,
        )
        .map_err(|e| match e {
            HandheldEstimateError::Record(e) => {
                CliError::Estimate(EstimateError::Data(format!("{}: {e}", imu.display())))
            }
            HandheldEstimateError::Filter(e) => {
                CliError::Estimate(EstimateError::Data(format!("{}: {e}", imu.display())))
            }
            HandheldEstimateError::Run(EstimateRunError::Study(e)) => CliError::study(e),
            HandheldEstimateError::Run(EstimateRunError::Estimate(e)) => CliError::Estimate(e),
        })?
    } else {
        estimate_calibration(&scenario, &system, &data, calibration, mission, &source).map_err(
            |e| match e {
                EstimateRunError::Study(e) => CliError::study(e),
                EstimateRunError::Estimate(e) => CliError::Estimate(e),
            },
        )?
    };
    let file = write_json_report(out, ESTIMATE_JSON, &report, json)?;
    // The compensation an IMU applies, beside it. A singular I + A is no calibration: the
    // fitted result is written (estimate.json) and flagged, exit 3.
    let calibration_file = CalibrationFile::new(
        &system.model,
        &est.theta,
        &est.p_final,
        &name,
        scenario.model.platform_frame,
        Some(report.gravity),
    )
    .map_err(|e| {
        CliError::Inconsistent(format!(
            "{e}; results written to {} (no {CALIBRATION_JSON}, {KALIBR_IMU_YAML} or \
             {IMUCAL_JSON}): the estimate of that triad's scale and misalignment errors is far \
             outside any prior",
            file.display()
        ))
    })?;
    let cal_path = write_json_report(out, CALIBRATION_JSON, &calibration_file, false)?;
    // The neighbours' formats: Kalibr's noise model, imucal's matrices and biases.
    write_file(
        &out.join(KALIBR_IMU_YAML),
        kalibr_imu_yaml(&system.noise, scenario.sensor.rate_hz, "/imu0"),
    )?;
    let exports = match ImucalCalibration::from_calibration(&calibration_file) {
        Some(imucal) => {
            write_json_report(out, IMUCAL_JSON, &imucal, false)?;
            format!("{KALIBR_IMU_YAML}, {IMUCAL_JSON}")
        }
        None => format!(
            "{KALIBR_IMU_YAML}; no {IMUCAL_JSON}: a triad's diag(M⁻¹) has a zero, imucal's K"
        ),
    };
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
    let mut gaps = match read_report.gaps_bridged {
        0 => String::new(),
        n => format!(
            "; {n} gap{} bridged (the longest {:.6} s; sample interval {:.6} s)",
            if n == 1 { "" } else { "s" },
            read_report.longest_gap_s,
            read_report.median_interval_s
        ),
    };
    if read_report.duplicates_dropped > 0 {
        gaps.push_str(&format!(
            "; {} exact duplicate{} dropped",
            read_report.duplicates_dropped,
            if read_report.duplicates_dropped == 1 {
                ""
            } else {
                "s"
            }
        ));
    }
    let c = &report.consistency;
    let references = match (fixes, data.zupts.len()) {
        (Some(f), 0) => format!("{} ({} fixes)", f.display(), data.fixes.len()),
        (None, z) => format!("{z} zero-velocity updates ({static_source})"),
        (Some(f), z) => format!(
            "{} ({} fixes) and {z} zero-velocity updates ({static_source})",
            f.display(),
            data.fixes.len()
        ),
    };
    let passes = match inputs.passes.count() {
        1 => String::new(),
        n => format!(
            ", {n} passes (prior {})",
            match inputs.passes.prior() {
                slewcal::sim::estimate::PassPrior::Once => "counted once",
                slewcal::sim::estimate::PassPrior::Each => "restarted at each pass",
            }
        ),
    };
    let residual = match est.residual_kind {
        "zero_velocity" => "velocity residuals at the ZUPTs",
        _ => "position residuals",
    };
    let gravity = gravity_line(&report.gravity);
    let missions = fitted_missions_table(&report.missions);
    // On a hand-held record: how the filter started, and what its covariance column is.
    let (start, cov_only) = match &report.handheld {
        Some(h) => (
            format!(
                "start: levelled on the initial rest, heading {:+.3} ± {:.3} rad by the \
                 multi-position gyrocompass; {} statics{}; {} passes{}\n{}",
                h.initial_heading_rad,
                h.initial_heading_sigma_rad,
                h.statics.len(),
                h.threshold_multiple
                    .map(|m| format!(" at threshold multiple {m}"))
                    .unwrap_or_default(),
                h.passes.len(),
                if h.converged { "" } else { " (not converged)" },
                handheld_judgement(h),
            ),
            "the covariance analysis of the planned sequence of [handheld], not of the record's \
             motion",
        ),
        None => (
            String::new(),
            "the covariance analysis of the same calibration (the filter's own 1σ should agree)",
        ),
    };
    let printed = print(&format!(
        "slewcal estimate — {} ({}, {} samples, {}{gaps}) and {references}, calibration `{name}`{passes}, scenario: {origin}\n\
         gravity: {gravity}\n\
         {start}\
         {residual} {:.3e} {unit} RMS (second half; {:.3e} {unit} expected), mean NIS {:.2} (3 expected, 99% interval [{:.2}, {:.2}]){}\n\
         consistency: {}\n\n{}\n\
         1σ cov-only: {cov_only}\n\
         {missions}\
         wrote {} and {} (with {exports})\n",
        imu.display(),
        read_report.file_format,
        data.imu.times_s.len(),
        data.imu.format.as_str(),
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
        file.display(),
        cal_path.display(),
        unit = est.residual_unit,
    ));
    // An inconsistent result says so (exit 3) even when stdout has gone.
    verdict.and(printed)
}

/// The gravity the estimate navigated in; with the thesis's point mass, what it costs at the
/// site against normal gravity (the magnitude goes into the accelerometer scale factors, the
/// tilt into the gyro biases).
fn gravity_line(g: &slewcal::model::earth::SiteGravity) -> String {
    let mut line = g.describe();
    if g.model == slewcal::model::gravity::GravityModel::PointMass {
        let [n, e] = g.tilt_vs_normal_arcsec;
        line.push_str(&format!(
            "\n  warning: a record of the real Earth sees normal gravity: point_mass puts about {:+.0} ppm into every \
             accelerometer scale factor sensing it and explains its {:.0}″ tilt by gyro biases (set earth.gravity = \"normal\")",
            -g.magnitude_vs_normal_ppm,
            n.hypot(e)
        ));
    }
    line
}

/// What the fitted calibration leaves of each mission's miss, beside the covariance analysis
/// and the prior (thesis §6.2), or nothing when the scenario has no mission.
fn fitted_missions_table(missions: &[slewcal::sim::files::FittedMission]) -> String {
    if missions.is_empty() {
        return String::new();
    }
    let mut out =
        String::from("\nWhat the fitted calibration buys each mission (index = σ²_DR + σ²_CR):\n");
    let header: Vec<String> = [
        "mission",
        "covector",
        "",
        "index m²",
        "σ_DR m",
        "σ_CR m",
        "CEP m",
    ]
    .map(String::from)
    .to_vec();
    let mut rows = Vec::new();
    for m in missions {
        for (what, s) in [
            ("fitted", &m.fitted),
            ("covariance analysis", &m.covariance_analysis),
            ("uncalibrated", &m.uncalibrated),
        ] {
            rows.push(vec![
                m.mission.clone(),
                m.covector.as_str().to_string(),
                what.to_string(),
                format!("{:.4e}", s.index_m2),
                format!("{:.3}", s.sigma_downrange_m),
                format!("{:.3}", s.sigma_crossrange_m),
                format!("{:.3}", s.cep_m),
            ]);
        }
    }
    out.push_str(&crate::tables::render(&header, &rows));
    out.push('\n');
    out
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
    if t0.abs() > 1e8 {
        msg.push_str(&format!(
            "\n  - absolute time stamps: the IMU record starts at t = {t0} s (Unix time, as a bag's stamps are), but recorded times must count from the profile's t = 0 (pass --time-zero first to count from the first sample, with --time-offset-s for where the profile starts after it)"
        ));
    } else if t0.abs() > 1.0 {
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

/// The worst-observed states of a hand-held record and the orientation to add, as the filter
/// judged them (the worst alone where no candidate's covariance analysis ran).
fn handheld_judgement(h: &slewcal::sim::files::HandheldStart) -> String {
    use crate::estimate_batch_cmd::{suggestion_text, worst_text};
    if h.suggestion.is_some() {
        return suggestion_text(h.suggestion.as_ref(), "");
    }
    let worst = worst_text(
        h.worst_observed
            .iter()
            .map(|w| (w.name.as_str(), w.sigma, w.fraction_of_prior)),
    );
    format!(
        "worst observed: {worst}\n{}",
        suggestion_text(None, "no candidate's covariance analysis ran")
    )
}
