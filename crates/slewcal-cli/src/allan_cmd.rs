//! `slewcal allan`: the noise of a record at rest — the library's Allan analysis
//! (`slewcal::noise`), its files and a table of the terms.

use crate::error::CliError;
use crate::figures::allan::{allan_chart, ALLAN_SVG};
use crate::input::{imu_file_option_error, ImuFileArgs};
use crate::output::{prepare_dir, print, write_file, write_json_report};
use crate::progress::Progress;
use slewcal::noise::record::READ_UNIT_SAMPLES;
use slewcal::noise::report::{
    allan_csv, kalibr_yaml, noise_toml, ALLAN_CSV, ALLAN_JSON, ALLAN_KALIBR_YAML, NOISE_TOML,
};
use slewcal::noise::{allan_analysis, analysis_units, read_rest_file, AllanReport};
use slewcal::scenario::SensorSection;
use std::path::Path;

pub fn run(imu: &Path, imu_args: &ImuFileArgs, out: &Path, quiet: bool) -> Result<(), CliError> {
    prepare_dir("--out", out)?;
    // No scenario: raw counts need every scale and offset in --counts.
    let options = imu_args.options(&SensorSection::default())?;
    let reading = Progress::counter("reading", &format!("× {READ_UNIT_SAMPLES} samples"), quiet);
    let record = read_rest_file(imu, &options, &|| reading.tick_on());
    reading.finish();
    let record = record.map_err(imu_file_option_error)?;
    let progress = Progress::new(analysis_units(&record), "allan", quiet);
    let analysis = allan_analysis(&record, &|| progress.tick_on())
        .expect("the command line never stops a run");
    progress.finish();
    let report = AllanReport::new(&imu.display().to_string(), &record, analysis);
    drop(record);
    let json = write_json_report(out, ALLAN_JSON, &report, false)?;
    write_file(&out.join(ALLAN_CSV), allan_csv(&report))?;
    write_file(&out.join(NOISE_TOML), noise_toml(&report))?;
    write_file(&out.join(ALLAN_KALIBR_YAML), kalibr_yaml(&report, "/imu0"))?;
    let chart = allan_chart(&report);
    let (svg, png) = rayon::join(|| chart.svg(), || chart.png());
    write_file(&out.join(ALLAN_SVG), svg)?;
    write_file(&out.join(ALLAN_SVG.replace(".svg", ".png")), png)?;
    print(&format!(
        "slewcal allan — {} ({} samples of {}, {} Hz, {:.1} h)\n\n{}\n{}\n\
         wrote {}, {ALLAN_CSV}, {NOISE_TOML}, {ALLAN_KALIBR_YAML}, {ALLAN_SVG} and allan.png\n",
        imu.display(),
        report.samples,
        report.format.as_str(),
        slewcal::sim::recorded::short_number(1.0 / report.sample_interval_s),
        report.duration_s / 3600.0,
        terms_table(&report),
        "value: the weighted nonnegative least-squares fit of the whole curve (reported, ±1σ); \
         line: the IEEE slope-line reading at the τ given (an upper bound, high where terms \
         overlap); B is a Gauss–Markov bias's peak / 0.664, τ_c its correlation time",
        json.display(),
    ))
}

/// The terms of every channel: the fitted value ± 1σ and the slope-line reading with its τ.
fn terms_table(report: &AllanReport) -> String {
    let header: Vec<String> = ["channel", "term", "unit", "value", "±1σ", "line", "at τ s"]
        .map(String::from)
        .to_vec();
    let mut rows = Vec::new();
    for ch in &report.channels {
        let t = &ch.terms;
        let u = &ch.units;
        for (name, term, unit) in [
            ("Q", &t.quantization, &u.quantization),
            ("N", &t.white, &u.white),
            ("B", &t.bias_instability, &u.adev),
            ("K", &t.rate_random_walk, &u.rate_random_walk),
            ("R", &t.rate_ramp, &u.rate_ramp),
        ] {
            rows.push(vec![
                ch.channel.clone(),
                name.to_string(),
                unit.clone(),
                format!("{:.4e}", term.value),
                format!("{:.2e}", term.sigma),
                format!("{:.4e}", term.line.value),
                format!("{:.4}", term.line.tau_s),
            ]);
        }
        rows.push(vec![
            ch.channel.clone(),
            "τ_c".into(),
            "s".into(),
            format!("{:.4e}", t.correlation_time_s),
            String::new(),
            String::new(),
            String::new(),
        ]);
    }
    crate::tables::render(&header, &rows)
}
