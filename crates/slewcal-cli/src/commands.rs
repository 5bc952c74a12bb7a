//! The commands: load input, call the library, write files, print tables.

use crate::args::{Cli, Command};
use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::{prepare_dir, print, println, remove_file, write_file, write_marked_file};
use crate::progress::Progress;
use crate::study_files::{StudyFiles, REPORT_HTML};
use crate::tables;
use slewcal::scenario::Scenario;
use slewcal::study::files::{data_files, SUMMARY_JSON};
use slewcal::study::{run_missions_study, run_study_with_progress, study_units};
use std::path::Path;

pub fn run(cli: Cli) -> Result<(), CliError> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Scenario { markdown } => print(&if markdown {
            Scenario::reference_markdown()
        } else {
            Scenario::commented_default()
        }),
        Command::Study {
            scenario,
            out,
            json,
        } => study(scenario.as_deref(), &out, json, quiet),
        Command::Report { dir } => crate::report_cmd::run(&dir, quiet),
        Command::Mission { scenario, json } => mission(scenario.as_deref(), json),
        Command::Observe {
            scenario,
            calibration,
            mission,
            json,
        } => crate::observe_cmd::run(scenario.as_deref(), &calibration, mission.as_deref(), json),
        Command::Orient {
            scenario,
            mission,
            covector,
            json,
        } => crate::orient_cmd::run(
            scenario.as_deref(),
            mission.as_deref(),
            &covector,
            json,
            quiet,
        ),
        Command::Design {
            scenario,
            mission,
            joint,
            reorientations,
            seed,
            starts,
            out,
            json,
        } => crate::design_cmd::run(
            scenario.as_deref(),
            &slewcal::study::design::DesignRequest {
                mission,
                joint,
                reorientations,
                seed,
                random_starts: starts,
            },
            &out,
            json,
            quiet,
        ),
        Command::Simulate {
            scenario,
            calibration,
            mission,
            seed,
            out,
            zero_errors,
            errors,
            no_noise,
        } => crate::simulate_cmd::run(
            scenario.as_deref(),
            &calibration,
            mission.as_deref(),
            seed,
            &out,
            zero_errors,
            errors.as_deref(),
            no_noise,
        ),
        Command::Estimate {
            scenario,
            imu,
            fixes,
            static_intervals,
            imu_args,
            noise,
            method: crate::args::EstimateMethod::Batch,
            out,
            json,
            ..
        } => {
            if fixes.is_some() || static_intervals.is_some() || noise.is_some() {
                let flag = if fixes.is_some() {
                    "--fixes"
                } else if static_intervals.is_some() {
                    "--static"
                } else {
                    "--noise"
                };
                return Err(crate::error::bad_arg(
                    flag,
                    "(given)",
                    "no references with --method batch: the fit finds the statics itself and \
                     reads the noise from the initial rest",
                ));
            }
            crate::estimate_batch_cmd::run(scenario.as_deref(), &imu, &imu_args, &out, json)
        }
        Command::Estimate {
            scenario,
            imu,
            fixes,
            static_intervals,
            passes,
            calibration,
            mission,
            time_offset_s,
            imu_args,
            noise,
            method: crate::args::EstimateMethod::Filter,
            out,
            json,
        } => crate::estimate_cmd::run(
            scenario.as_deref(),
            &crate::estimate_cmd::Inputs {
                imu: &imu,
                fixes: fixes.as_deref(),
                static_intervals: static_intervals.as_deref(),
                passes,
                time_offset_s,
                imu_args,
                noise: noise.as_deref(),
            },
            calibration.as_deref(),
            mission.as_deref(),
            &out,
            json,
        ),
        Command::Allan {
            imu_file,
            imu,
            imu_args,
            out,
        } => {
            let path = imu_file.or(imu).expect("clap requires IMU_FILE or --imu");
            crate::allan_cmd::run(&path, &imu_args, &out, quiet)
        }
        Command::Compensate {
            calibration,
            imu,
            out,
            imu_args,
        } => crate::compensate_cmd::run(&calibration, &imu, &out, &imu_args, quiet),
        Command::Montecarlo {
            scenario,
            calibration,
            mission,
            runs,
            seed,
            passes,
            out,
            json,
        } => crate::montecarlo_cmd::run(
            scenario.as_deref(),
            &calibration,
            mission.as_deref(),
            // At most 1e6 (the flag's range), so the conversion is exact.
            runs as usize,
            seed,
            passes,
            &out,
            json,
            quiet,
        ),
        Command::Sweep {
            scenario,
            vary,
            points,
            what,
            calibration,
            mission,
            runs,
            seed,
            passes,
            out,
            resume,
            json,
        } => crate::sweep_cmd::run(
            scenario.as_deref(),
            &crate::sweep_cmd::Grid {
                vary: &vary,
                points: points.as_deref(),
            },
            slewcal::study::sweep::Job::from_name(&what).expect("clap checked the name"),
            slewcal::study::sweep::JobOptions {
                calibration,
                mission,
                // At most 1e6 and 100 (the flags' ranges), so the conversions are exact.
                runs: runs as usize,
                seed,
                passes: passes as usize,
            },
            &out,
            resume,
            json,
            quiet,
        ),
    }
}

fn mission(path: Option<&Path>, json: bool) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    let study = run_missions_study(&scenario).map_err(CliError::study)?;
    let summary = study.summary();
    if json {
        println(&serde_json::to_string_pretty(&summary.missions).expect("serializes"))
    } else {
        print(&tables::mission_report(&study, &summary, &origin))
    }
}

fn study(path: Option<&Path>, out: &Path, json: bool, quiet: bool) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    // Validate first: the unit count needs a valid scenario.
    scenario.validate().map_err(CliError::scenario)?;
    prepare_dir("--out", out)?;
    let progress = Progress::new(study_units(&scenario), "study", quiet);
    let study = run_study_with_progress(&scenario, &|| progress.tick_on());
    progress.finish();
    let study = study.map_err(CliError::study)?;
    let ((summary, summary_json), data) = rayon::join(
        || {
            let summary = study.summary();
            let json = serde_json::to_string_pretty(&summary).expect("summary serializes");
            (summary, json)
        },
        || data_files(&study),
    );
    // summary.json marks a complete study: an old one goes before the first new file is
    // written, and the new one is written last.
    let summary_path = out.join(SUMMARY_JSON);
    remove_file(&summary_path)?;
    // The data files are written while the figures and the report are drawn from their
    // texts: the parser and checks of `slewcal report`, which reads the same texts back.
    let files = StudyFiles::from_texts(out, &summary_json, &data)?;
    // The tables printed at the end, made meanwhile.
    let text = || {
        format!(
            "{}{}{}\nwrote {} and {}\n",
            tables::study_report(&study, &summary, &origin),
            tables::missions_report(&summary),
            tables::index_history_report(&study),
            summary_path.display(),
            out.join(REPORT_HTML).display()
        )
    };
    let ((data_written, text), report_written) = rayon::join(
        || {
            use rayon::prelude::*;
            rayon::join(
                || {
                    data.par_iter()
                        .try_for_each(|(name, text)| write_marked_file(&out.join(name), text))
                },
                || (!json).then(text),
            )
        },
        || crate::report_cmd::write_report(out, &files, quiet),
    );
    data_written?;
    let mut written: Vec<String> = data.into_iter().map(|(name, _)| name).collect();
    written.extend(report_written?);
    // Files an earlier study wrote into `out` and this one did not go; others stay. The
    // manifest lists summary.json, which is still written last.
    written.push(SUMMARY_JSON.to_string());
    crate::output::update_manifest(out, &written, |_| true)?;
    write_file(&summary_path, &summary_json)?;
    match text {
        Some(text) => print(&text),
        None => println(&summary_json),
    }
}
