//! The observability spectrum: the eigenvalues of every calibration's prior-normalized
//! information, largest first (summary.json, `observability.normalized_spectrum`).

use super::{chart, Plot, Section};
use crate::chart::{nice_range, y_values, Axis, Legend, Scale, Series};
use crate::study_files::StudyFiles;

/// Smallest normalized eigenvalue drawn in the spectrum figure.
const SPECTRUM_FLOOR: f64 = 1e-12;

/// The observability spectrum of every calibration (none without calibrations).
pub(super) fn figure(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    if summary.calibrations.is_empty() {
        return Vec::new();
    }
    let series: Vec<Series> = summary
        .calibrations
        .iter()
        .map(|c| {
            let spectrum = &c.observability.normalized_spectrum;
            // Where the drawn line ends: the eigenvalues after it are 0 (or below the floor).
            let hidden = spectrum.iter().filter(|v| **v < SPECTRUM_FLOOR).count();
            let name = if hidden == 0 {
                c.file_stem()
            } else {
                format!(
                    "{} ({hidden} of {} μ < {SPECTRUM_FLOOR:e}: not drawn)",
                    c.file_stem(),
                    spectrum.len()
                )
            };
            Series::line(
                name,
                c.observability
                    .normalized_spectrum
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| **v >= SPECTRUM_FLOOR)
                    .map(|(k, v)| ((k + 1) as f64, *v)),
            )
        })
        .collect();
    let n = summary
        .calibrations
        .iter()
        .map(|c| c.observability.normalized_spectrum.len())
        .max()
        .unwrap_or(1);
    let y = nice_range(y_values(&series), Scale::Log);
    vec![Plot {
        file: "observability.svg".into(),
        caption: format!(
            "Eigenvalues μ of D J D (J the information of the fixes, D the prior 1σ), largest \
             first, per calibration (summary.json, observability.normalized_spectrum); μ below \
             {SPECTRUM_FLOOR:e} (0 for an unobservable direction) cannot be drawn on the log \
             scale, so a line ends at its last larger μ and its legend entry says how many are \
             left out; μ ≤ {:e} counts as unobservable.",
            slewcal::analysis::UNOBSERVABLE_INFORMATION
        ),
        section: Section::Observability,
        chart: chart(
            summary,
            "Observability spectrum: eigenvalues of the prior-normalized information".to_string(),
            Axis::linear("eigenvalue number (largest first)", (0.5, n as f64 + 0.5)),
            Axis::log("normalized information μ (1)", y),
            series,
            Legend::UpperRight,
        ),
    }]
}
