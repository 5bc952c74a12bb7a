//! The figure of `slewcal allan`: the six channels' overlapping Allan deviations against τ
//! (log-log), each with its confidence band and its fitted curve (allan.json). Not a study
//! figure: `allan_cmd` draws it beside allan.json.

use crate::chart::{nice_range, y_values, Axis, Chart, Legend, Series};
use slewcal::noise::AllanReport;

/// The figure's file name (its PNG beside it: `allan.png`).
pub const ALLAN_SVG: &str = "allan.svg";

/// The chart: per channel the curve (a line, in the legend), its band and its fit (thin, in
/// the curve's colour).
pub fn allan_chart(report: &AllanReport) -> Chart {
    let mut series = Vec::new();
    let positive = |v: f64| v > 0.0 && v.is_finite();
    for ch in &report.channels {
        series.push(Series::line(
            format!("{} ({})", ch.channel, ch.units.adev),
            report
                .tau_s
                .iter()
                .zip(&ch.adev)
                .filter(|(_, s)| positive(**s))
                .map(|(t, s)| (*t, *s)),
        ));
    }
    for (c, ch) in report.channels.iter().enumerate() {
        series.push(Series::Band {
            name: format!("{} {:.1} % interval", ch.channel, 100.0 * report.confidence),
            points: (0..report.tau_s.len())
                .filter(|&k| positive(ch.lower[k]) && positive(ch.upper[k]))
                .map(|k| (report.tau_s[k], ch.lower[k], ch.upper[k]))
                .collect(),
            color: c,
        });
        series.push(Series::Fit {
            name: format!("{} fit", ch.channel),
            points: report
                .tau_s
                .iter()
                .map(|t| (*t, ch.terms.fitted_adev(*t).0))
                .filter(|(_, s)| positive(*s))
                .collect(),
            color: c,
        });
    }
    let x = nice_range(report.tau_s.iter().copied(), crate::chart::Scale::Log);
    let y = nice_range(y_values(&series), crate::chart::Scale::Log);
    Chart {
        title: "Overlapping Allan deviation of the six channels".into(),
        subtitle: format!(
            "{}: {} samples at {} Hz ({:.1} h); bands: {:.1} % intervals from the EDF; thin lines: the fitted terms",
            report.imu_file,
            report.samples,
            slewcal::sim::recorded::short_number(1.0 / report.sample_interval_s),
            report.duration_s / 3600.0,
            100.0 * report.confidence
        ),
        x: Axis::log("averaging time τ (s)", x),
        y: Axis::log("Allan deviation σ(τ) (gyro rad/s, accelerometer m/s²)", y),
        series,
        x_categories: None,
        legend: Legend::LowerLeft,
    }
}
