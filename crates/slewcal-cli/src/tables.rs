//! Plain-text tables for the terminal.

use slewcal::state::BlockKind;
use slewcal::study::{Study, Summary};

/// A left-aligned first column and right-aligned others.
pub fn render(header: &[String], rows: &[Vec<String>]) -> String {
    let ncol = header.len();
    let mut width = vec![0usize; ncol];
    for r in std::iter::once(header).chain(rows.iter().map(|r| r.as_slice())) {
        for (i, c) in r.iter().enumerate() {
            width[i] = width[i].max(c.chars().count());
        }
    }
    let line = |r: &[String]| {
        let mut s = String::new();
        for (i, c) in r.iter().enumerate() {
            let pad = width[i] - c.chars().count();
            if i == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = line(header);
    out.push_str(&"-".repeat(width.iter().sum::<usize>() + 2 * (ncol - 1)));
    out.push('\n');
    for r in rows {
        out.push_str(&line(r));
    }
    out
}

/// The per-instrument-state comparison of a study (the measure of thesis Figures 6-1 to 6-8).
pub fn study_report(study: &Study, summary: &Summary, origin: &str) -> String {
    let sc = &study.scenario;
    let mut out = format!(
        "slewcal study — scenario: {origin}\n{} s per calibration, step ≤ {} s, {} fixes of σ = {} m\n",
        sc.calibration.duration_s,
        sc.calibration.step_s,
        summary.calibrations.first().map(|c| c.fixes).unwrap_or(0),
        sc.centrifuge.fix_sigma_m,
    );
    for c in &summary.calibrations {
        let sw = c
            .switches
            .map(|s| format!(" (switches: {})", s.as_str()))
            .unwrap_or_default();
        out.push_str(&format!("  {}{sw}: {} steps\n", c.name, c.steps));
    }
    out.push_str(
        "\n1σ of each instrument error after calibration; Δ = log10(σ₀/σ), larger is better\n\n",
    );
    let mut header = vec!["state".to_string(), "unit".into(), "initial 1σ".into()];
    for c in &summary.calibrations {
        header.push(c.name.clone());
    }
    for c in &summary.calibrations {
        header.push(format!("Δ {}", c.name));
    }
    let mut rows = Vec::new();
    for b in study
        .layout
        .blocks()
        .iter()
        .filter(|b| b.kind == BlockKind::Instrument)
    {
        for i in b.range.clone() {
            let (name, unit) = study.layout.state(i).expect("in layout");
            let mut r = vec![name.clone(), unit.to_string()];
            let s0 = summary.calibrations[0].initial_sigma[&name];
            r.push(format!("{s0:.3e}"));
            for c in &summary.calibrations {
                r.push(format!("{:.4e}", c.final_sigma[&name]));
            }
            for c in &summary.calibrations {
                r.push(format!("{:.4}", c.log10_improvement[&name]));
            }
            rows.push(r);
        }
    }
    out.push_str(&render(&header, &rows));
    out
}
