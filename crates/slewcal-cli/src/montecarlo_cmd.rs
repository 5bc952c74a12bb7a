//! `slewcal montecarlo`: simulate + estimate, many times, against the covariance analysis.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::write_json_report;
use crate::output::{prepare_dir, print};
use crate::progress::Progress;
use crate::tables::{render, state_table};
use slewcal::sim::montecarlo::{MonteCarloConfig, MonteCarloReport};
use slewcal::study::files::montecarlo_file_name;
use slewcal::study::montecarlo::run_montecarlo;
use std::path::Path;

#[allow(clippy::too_many_arguments)]
pub fn run(
    path: Option<&Path>,
    calibration: &str,
    mission: Option<&str>,
    runs: usize,
    seed: u64,
    passes: crate::input::PassArgs,
    out: &Path,
    json: bool,
    quiet: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    prepare_dir("--out", out)?;
    let config = MonteCarloConfig {
        runs,
        seed,
        missions: !scenario.study.missions.is_empty(),
        passes: passes.count(),
        pass_prior: passes.prior(),
        ..MonteCarloConfig::default()
    };
    let progress = Progress::new(runs as u64, "montecarlo", quiet);
    let result = run_montecarlo(&scenario, calibration, mission, &config, &|| {
        progress.tick_on()
    });
    progress.finish();
    let report = result.map_err(CliError::study)?;
    let file = write_json_report(out, &montecarlo_file_name(&report), &report, json)?;
    let printed = if json {
        Ok(())
    } else {
        print(&format!(
            "{}\nwrote {}\n",
            report_text(&report, &origin),
            file.display()
        ))
    };
    if report.nees.consistent {
        return printed;
    }
    // An inconsistent result says so (exit 3) even when stdout has gone.
    let [lo, hi] = report.nees.interval_99;
    Err(CliError::Inconsistent(format!(
        "the Monte Carlo disagrees with the filter's covariance; results written to {} with \"consistent\": false\n  \
         failed: NEES: mean {:.3} of the {} instrument states is outside its χ² 99% interval [{lo:.3}, {hi:.3}]\n  \
         likely causes: an estimator that does not fit its model (e.g. readings interpolated across a break of the profile), \
         errors too large for the linearized model (priors too large for one pass), or, once in a hundred seeds, chance (the interval's 1 % false-alarm rate)",
        file.display(),
        report.nees.instrument_mean,
        report.nees.dof,
    )))
}

fn report_text(r: &MonteCarloReport, origin: &str) -> String {
    let designed = r
        .mission
        .as_ref()
        .map(|m| format!(", designed for mission `{m}`"))
        .unwrap_or_default();
    let mut out = format!(
        "slewcal montecarlo — calibration `{}`{designed}, scenario: {origin}\n\
         {} runs, seed {}; each: draw a truth from the prior, simulate {} s at {} Hz ({}), estimate\n\n",
        r.calibration,
        r.runs,
        r.seed,
        r.duration_s,
        r.sensor_rate_hz,
        r.sensor_format.as_str()
    );
    let [lo, hi] = r.nees.interval_99;
    out.push_str(&format!(
        "NEES of the {} instrument states: mean {:.3}, χ² 99% interval [{lo:.3}, {hi:.3}] — {}\n\
         mean NIS of the fixes {:.3} (3 expected); filter 1σ / covariance-only 1σ ∈ [{:.4}, {:.4}]\n\n",
        r.nees.dof,
        r.nees.instrument_mean,
        if r.nees.consistent {
            "consistent"
        } else {
            "OUTSIDE"
        },
        r.nis_mean,
        r.filter_vs_covariance_sigma[0],
        r.filter_vs_covariance_sigma[1],
    ));
    out.push_str(&state_table(
        &[
            "prior 1σ",
            "predicted 1σ",
            "sample RMS",
            "RMS/1σ",
            "cov-only 1σ",
        ],
        r.states.iter().map(|s| {
            (
                s.name.as_str(),
                s.unit.as_str(),
                vec![
                    format!("{:.3e}", s.prior_sigma),
                    format!("{:.3e}", s.predicted_sigma),
                    format!("{:.3e}", s.sample_rms),
                    format!("{:.3}", s.ratio),
                    format!("{:.3e}", s.covariance_sigma),
                ],
            )
        }),
    ));
    if !r.missions.is_empty() {
        out.push_str(&format!(
            "\nMission miss of the residual instrument errors, nonlinear flight over {} runs against the covariance prediction\n\n",
            r.runs
        ));
        let header: Vec<String> = [
            "mission",
            "covector",
            "σ DR m",
            "RMS DR m",
            "σ CR m",
            "RMS CR m",
            "max |nonlin − λᵀε| m",
        ]
        .map(String::from)
        .to_vec();
        let rows: Vec<Vec<String>> = r
            .missions
            .iter()
            .map(|m| {
                vec![
                    m.mission.clone(),
                    m.covector.as_str().to_string(),
                    format!("{:.3}", m.predicted_sigma_downrange_m),
                    format!("{:.3}", m.sample_rms_downrange_m),
                    format!("{:.3}", m.predicted_sigma_crossrange_m),
                    format!("{:.3}", m.sample_rms_crossrange_m),
                    format!("{:.2e}", m.max_linear_difference_m),
                ]
            })
            .collect();
        out.push_str(&render(&header, &rows));
    }
    out
}
