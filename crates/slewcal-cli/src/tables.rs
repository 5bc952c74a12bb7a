//! Plain-text tables for the terminal.

use slewcal::model::state::BlockKind;
use slewcal::study::{MissionResult, MissionSummary, Study, Summary};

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

/// A table of states: `state`, `unit`, then the given columns, one row per
/// `(name, unit, cells)`.
pub fn state_table<'a>(
    columns: &[&str],
    rows: impl Iterator<Item = (&'a str, &'a str, Vec<String>)>,
) -> String {
    let header: Vec<String> = ["state", "unit"]
        .iter()
        .chain(columns)
        .map(|c| c.to_string())
        .collect();
    let rows: Vec<Vec<String>> = rows
        .map(|(name, unit, cells)| {
            [name.to_string(), unit.to_string()]
                .into_iter()
                .chain(cells)
                .collect()
        })
        .collect();
    render(&header, &rows)
}

/// A calibration's column label: its name, and `/mission` for a designed slew.
fn label(c: &slewcal::study::CalibrationSummary) -> String {
    match &c.mission {
        Some(m) => format!("{}/{m}", c.name),
        None => c.name.clone(),
    }
}

/// The per-instrument-state comparison of a study (the measure of thesis Figures 6-1 to 6-8).
pub fn study_report(study: &Study, summary: &Summary, origin: &str) -> String {
    let sc = &study.scenario;
    let measured: Vec<String> = summary
        .measurements
        .iter()
        .map(|m| format!("{} σ = {} {}", m.kind, m.sigma, m.unit))
        .collect();
    let mut out = format!(
        "slewcal study — scenario: {origin}\n{} s per calibration, step ≤ {} s, {} measurements ({})\n",
        sc.calibration.duration_s,
        sc.calibration.step_s,
        summary.calibrations.first().map(|c| c.fixes).unwrap_or(0),
        measured.join(", "),
    );
    out.push_str(&format!("gravity: {}\n", summary.gravity.describe()));
    out.push_str(&format!(
        "error model: {} states, platform frame `{}` ({})\n",
        study.layout.dim(),
        sc.model.platform_frame.as_str(),
        match sc.model.platform_frame {
            slewcal::scenario::PlatformFrame::Platform => "both triads misaligned from P",
            slewcal::scenario::PlatformFrame::Accelerometer =>
                "P is the accelerometer triad: no accelerometer misalignment",
        }
    ));
    for c in &summary.calibrations {
        let sw = c
            .switches
            .map(|s| format!(" (switches: {})", s.as_str()))
            .unwrap_or_default();
        let designed = c
            .mission
            .as_ref()
            .map(|m| match m.as_str() {
                slewcal::study::JOINT => ", designed for every mission jointly".to_string(),
                m => format!(", designed for mission `{m}`"),
            })
            .unwrap_or_default();
        out.push_str(&format!(
            "  {}{sw}{designed}: {} steps\n",
            label(c),
            c.steps
        ));
    }
    // Short column names: the calibrations in order, numbered, with a legend.
    out.push_str("\ncolumns: ");
    for (k, c) in summary.calibrations.iter().enumerate() {
        out.push_str(&format!(
            "{}{} = {}",
            if k > 0 { ", " } else { "" },
            k + 1,
            label(c)
        ));
    }
    out.push('\n');
    let instrument: Vec<(String, String)> = study
        .layout
        .blocks()
        .iter()
        .filter(|b| b.kind == BlockKind::Instrument)
        .flat_map(|b| b.range.clone())
        .map(|i| {
            let (name, unit) = study.layout.state(i).expect("in layout");
            (name, unit.to_string())
        })
        .collect();
    for (title, log) in [
        ("1σ of each instrument error after calibration", false),
        (
            "Δ = log10(σ₀/σ), the improvement of each 1σ (thesis Figures 6-1 to 6-8), larger is better",
            true,
        ),
    ] {
        if log {
            out.push_str(&display_table(summary, &instrument));
        }
        out.push_str(&format!("\n{title}\n\n"));
        let mut header = vec!["state".to_string(), "unit".into()];
        if !log {
            header.push("initial 1σ".into());
        }
        for k in 0..summary.calibrations.len() {
            header.push(format!("{}", k + 1));
        }
        let rows: Vec<Vec<String>> = instrument
            .iter()
            .map(|(name, unit)| {
                let mut r = vec![name.clone(), unit.clone()];
                if !log {
                    r.push(format!("{:.3e}", summary.calibrations[0].initial_sigma[name]));
                }
                for c in &summary.calibrations {
                    r.push(if log {
                        format!("{:.4}", c.log10_improvement[name])
                    } else {
                        format!("{:.4e}", c.final_sigma[name])
                    });
                }
                r
            })
            .collect();
        out.push_str(&render(&header, &rows));
    }
    out
}

fn g(v: f64) -> String {
    format!("{v:.4e}")
}

/// A value in a display unit: four significant figures, plain where that reads well.
pub fn shown(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let digits = if a == 0.0 {
            0
        } else {
            (3 - a.log10().floor() as i32).max(0)
        };
        format!("{v:.*}", digits as usize)
    }
}

/// The 1σ table again, in the field's units (°/h, µg, ppm, arcsec, µg/g², cm, ms).
fn display_table(summary: &Summary, instrument: &[(String, String)]) -> String {
    let mut out =
        String::from("\n1σ of each instrument error after calibration, in the field's units\n\n");
    let mut header = vec!["state".to_string(), "unit".into(), "initial 1σ".into()];
    for k in 0..summary.calibrations.len() {
        header.push(format!("{}", k + 1));
    }
    let rows: Vec<Vec<String>> = instrument
        .iter()
        .map(|(name, unit)| {
            let (du, per_si) = summary
                .display_unit
                .get(name)
                .map_or((unit.clone(), 1.0), |d| (d.name.clone(), d.per_si));
            let mut r = vec![name.clone(), du];
            r.push(shown(summary.calibrations[0].initial_sigma[name] * per_si));
            for c in &summary.calibrations {
                r.push(shown(c.final_sigma[name] * per_si));
            }
            r
        })
        .collect();
    out.push_str(&render(&header, &rows));
    out
}

/// The flight of a study (trajectory figures).
pub fn flight_report(summary: &Summary) -> String {
    let Some(m) = summary.missions.first() else {
        return String::new();
    };
    let sc = &summary.scenario.mission;
    format!(
        "Flight: azimuth {az}°, {thrust} g along the velocity to {bo_alt} m, then ballistic to {imp_alt} m\n\
         \x20 launch elevation (solved)  {el:.4}°\n\
         \x20 burnout                    t = {bt:.3} s, speed {bs:.1} m/s, altitude {bo_alt} m\n\
         \x20 apogee                     {ap:.0} m\n\
         \x20 flight time                {tf:.3} s\n\
         \x20 impact                     {lat:.5}°, {lon:.5}°\n\
         \x20 ground range (geodesic)    {r:.1} m\n",
        az = sc.azimuth_deg,
        thrust = sc.thrust_g,
        bo_alt = sc.burnout_altitude_m,
        imp_alt = sc.impact_altitude_m,
        el = m.launch_elevation_deg,
        bt = m.burnout_time_s,
        bs = m.burnout_speed_m_s,
        ap = m.apogee_m,
        tf = m.flight_time_s,
        lat = m.impact_latitude_deg,
        lon = m.impact_longitude_deg,
        r = m.range_m,
    )
}

fn mission_title(m: &MissionSummary) -> String {
    format!("mission `{}`, {} covector", m.name, m.covector.as_str())
}

/// `slewcal mission`: the flight and, per mission and covector form, the miss per unit of
/// every instrument error and per prior 1σ.
pub fn mission_report(study: &Study, summary: &Summary, origin: &str) -> String {
    let mut out = format!("slewcal mission — scenario: {origin}\n\n");
    out.push_str(&flight_report(summary));
    let sigma0 = study.model.prior_sigma();
    for m in &summary.missions {
        out.push_str(&format!(
            "\nMiss sensitivity, {}: m per unit of each error, and m per prior 1σ\n\n",
            mission_title(m)
        ));
        let header: Vec<String> = [
            "state",
            "unit",
            "prior 1σ",
            "DR m/unit",
            "CR m/unit",
            "DR m/σ₀",
            "CR m/σ₀",
        ]
        .map(String::from)
        .to_vec();
        let mut rows = Vec::new();
        for (name, dr) in &m.sensitivity.downrange {
            let i = study.layout.index_of(name).expect("state in layout");
            let cr = m.sensitivity.crossrange[name];
            rows.push(vec![
                name.clone(),
                summary.units[name].clone(),
                format!("{:.3e}", sigma0[i]),
                g(*dr),
                g(cr),
                format!("{:.3}", dr * sigma0[i]),
                format!("{:.3}", cr * sigma0[i]),
            ]);
        }
        out.push_str(&render(&header, &rows));
        out.push_str(&format!(
            "uncalibrated: σ DR {:.2} m, σ CR {:.2} m, CEP {:.2} m\n",
            m.uncalibrated.miss.sigma_downrange_m,
            m.uncalibrated.miss.sigma_crossrange_m,
            m.uncalibrated.miss.cep_m
        ));
    }
    out
}

/// A mission result's cells: calibration, index m², σ DR m, σ CR m, correlation, CEP m.
pub fn miss_cells(r: &MissionResult) -> Vec<String> {
    vec![
        r.calibration.clone(),
        g(r.miss.index_m2),
        format!("{:.3}", r.miss.sigma_downrange_m),
        format!("{:.3}", r.miss.sigma_crossrange_m),
        format!("{:+.3}", r.miss.correlation),
        format!("{:.3}", r.miss.cep_m),
    ]
}

fn result_row(r: &MissionResult, best: f64) -> Vec<String> {
    let mut row = miss_cells(r);
    row.push(if r.miss.index_m2 == best {
        "best".into()
    } else {
        format!("× {:.3}", r.miss.index_m2 / best)
    });
    row
}

/// Per mission: the index, misses and CEP each calibration leaves, and the error budget.
pub fn missions_report(summary: &Summary) -> String {
    if summary.missions.is_empty() {
        return String::new();
    }
    let mut out = String::from("\n");
    out.push_str(&flight_report(summary));
    for m in &summary.missions {
        out.push_str(&format!(
            "\nMiss after calibration, {} (index = σ²_DR + σ²_CR of the instrument errors)\n\n",
            mission_title(m)
        ));
        let header: Vec<String> = [
            "calibration",
            "index m²",
            "σ DR m",
            "σ CR m",
            "corr",
            "CEP m",
            "vs best",
        ]
        .map(String::from)
        .to_vec();
        let best = m
            .results
            .iter()
            .map(|r| r.miss.index_m2)
            .fold(f64::INFINITY, f64::min);
        let mut rows = vec![result_row(&m.uncalibrated, best)];
        rows.extend(m.results.iter().map(|r| result_row(r, best)));
        out.push_str(&render(&header, &rows));

        out.push_str(&format!(
            "\nError budget, {}: miss variance by block (m²)\n\n",
            mission_title(m)
        ));
        let mut header = vec!["block".to_string()];
        for r in std::iter::once(&m.uncalibrated).chain(&m.results) {
            header.push(format!("DR {}", r.calibration));
            header.push(format!("CR {}", r.calibration));
        }
        let mut rows = Vec::new();
        for block in m.uncalibrated.budget_m2.downrange.keys() {
            let mut row = vec![block.clone()];
            for r in std::iter::once(&m.uncalibrated).chain(&m.results) {
                row.push(format!("{:.3e}", r.budget_m2.downrange[block]));
                row.push(format!("{:.3e}", r.budget_m2.crossrange[block]));
            }
            rows.push(row);
        }
        out.push_str(&render(&header, &rows));
    }
    out
}

/// The mission index against calibration time (thesis Figures 6-9 and 6-10, as a table): for
/// each mission with the fixed-time covector (or the first form), the index of every
/// calibration at t = 0, at the fix nearest every 5 s, and at the final fix.
pub fn index_history_report(study: &Study) -> String {
    let mut out = String::new();
    let entries = study.mission_covectors();
    for (k, (m, cov)) in entries.iter().enumerate() {
        let first_form = entries
            .iter()
            .find(|(mm, _)| mm.name == m.name)
            .map(|(_, c)| c.form);
        if Some(cov.form) != first_form {
            continue;
        }
        let runs: Vec<_> = study.runs_for_mission(&m.name).collect();
        let Some(first) = runs.first() else {
            continue;
        };
        out.push_str(&format!(
            "\nMission index (m²) against calibration time, mission `{}`, {} covector{}\n\n",
            m.name,
            cov.form.as_str(),
            slewcal::scenario::mission_kind(&m.name)
                .and_then(|k| k.thesis_index_figure())
                .map(|f| format!(" (Figure {f})"))
                .unwrap_or_default()
        ));
        let mut header = vec!["t s".to_string()];
        header.extend(runs.iter().map(|r| r.name.clone()));
        let times = &first.record.times_s;
        let duration = study.scenario.calibration.duration_s;
        let mut picks = vec![0usize];
        let mut target = 5.0;
        while target <= duration + 1e-9 {
            let i = (0..times.len())
                .min_by(|&a, &b| {
                    (times[a] - target)
                        .abs()
                        .total_cmp(&(times[b] - target).abs())
                })
                .unwrap_or(0);
            if picks.last() != Some(&i) {
                picks.push(i);
            }
            target += 5.0;
        }
        let rows: Vec<Vec<String>> = picks
            .iter()
            .map(|&i| {
                let mut r = vec![format!("{:.2}", times[i])];
                for run in &runs {
                    r.push(format!("{:.4e}", run.index_history[k][i]));
                }
                r
            })
            .collect();
        out.push_str(&render(&header, &rows));
    }
    out
}
