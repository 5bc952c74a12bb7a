//! The files a study and a Monte Carlo write: their names and the text of the CSVs. A study
//! directory holds `summary.json` ([`SUMMARY_JSON`], written last: it marks a complete study),
//! per calibration run `sigma_<stem>.csv` ([`sigma_csv`]: the 1σ of every state at t = 0 and
//! after every fix, the measure of thesis Figures 6-1 to 6-8) and for a designed slew
//! `slew_<stem>.csv` (its rate history, [`crate::sim::recorded::format_rate_csv`]), per
//! mission and covector form `index_<mission>[_<form>].csv` ([`index_csv`]: the mission index
//! `Σ_k λ_kᵀ P_ii λ_k` after every fix, Figures 6-9 and 6-10) and `flight.csv`
//! ([`flight_csv`]). The stem is `<calibration>`, or `<calibration>_<mission>` for a slew
//! designed for a mission ([`file_stem`]).
//!
//! Pure functions: the library names and renders the files, the caller writes them.

use super::{CalibrationRun, CalibrationSummary, FlightPoint, MissionSummary, Study};
use crate::mission::CovectorForm;
use crate::sim::montecarlo::MonteCarloReport;

/// The study's summary ([`crate::study::Summary`]).
pub const SUMMARY_JSON: &str = "summary.json";
/// Every node of the solved flight ([`flight_csv`]).
pub const FLIGHT_CSV: &str = "flight.csv";
/// The header of [`FLIGHT_CSV`].
pub const FLIGHT_CSV_HEADER: &str = "time_s,ground_range_m,altitude_m,speed_m_s";

/// `<name>` or, for a slew designed for `mission`, `<name>_<mission>`: the stem of a run's
/// `sigma_` and `slew_` files.
pub fn file_stem(name: &str, mission: Option<&str>) -> String {
    match mission {
        Some(m) => format!("{name}_{m}"),
        None => name.to_string(),
    }
}

/// The [`file_stem`] of a run.
pub fn run_file_stem(run: &CalibrationRun) -> String {
    file_stem(&run.name, run.mission.as_deref())
}

impl CalibrationSummary {
    /// The stem of the run's `sigma_` and `slew_` files, as [`run_file_stem`] names them.
    pub fn file_stem(&self) -> String {
        file_stem(&self.name, self.mission.as_deref())
    }
}

/// `sigma_<stem>.csv`: a calibration run's 1σ history ([`sigma_csv`]).
pub fn sigma_file_name(stem: &str) -> String {
    format!("sigma_{stem}.csv")
}

/// `reorient_<stem>.csv`: a designed slew's ideal reorientations
/// ([`crate::sim::recorded::format_reorient_csv`]).
pub fn reorient_file_name(stem: &str) -> String {
    format!("reorient_{stem}.csv")
}

/// `slew_<stem>.csv`: a designed slew's rate history.
pub fn slew_file_name(stem: &str) -> String {
    format!("slew_{stem}.csv")
}

/// `index_<mission>.csv` for the fixed-time covector form, `index_<mission>_<form>.csv` for
/// the others ([`index_csv`]).
pub fn index_file_name(mission: &str, form: CovectorForm) -> String {
    match form {
        CovectorForm::FixedTime => format!("index_{mission}.csv"),
        other => format!("index_{mission}_{}.csv", other.as_str()),
    }
}

impl MissionSummary {
    /// The name of this mission and covector form's index file ([`index_file_name`]).
    pub fn index_file_name(&self) -> String {
        index_file_name(&self.name, self.covector)
    }
}

/// `montecarlo_<calibration>.json`; for a designed slew `montecarlo_<calibration>_<mission>.json`
/// (as `sigma_<calibration>_<mission>.csv`), so that the slews of two missions do not overwrite
/// each other.
pub fn montecarlo_file_name(report: &MonteCarloReport) -> String {
    format!(
        "montecarlo_{}.json",
        file_stem(&report.calibration, report.mission.as_deref())
    )
}

/// `time_s` and the 1σ of every state (in layout order) at t = 0 and after every fix.
pub fn sigma_csv(study: &Study, run: &CalibrationRun) -> String {
    let mut s = String::from("time_s");
    for n in study.layout.state_names() {
        s.push(',');
        s.push_str(&n);
    }
    s.push('\n');
    for (t, sig) in run.record.times_s.iter().zip(&run.record.sigma) {
        s.push_str(&format!("{t:.6}"));
        for v in sig.iter() {
            s.push_str(&format!(",{v:.9e}"));
        }
        s.push('\n');
    }
    s
}

/// `time_s` and the mission index (m²) of every run that judges `mission`
/// ([`Study::runs_for_mission`]) at t = 0 and after every fix, for entry `k` of
/// [`Study::mission_covectors`].
pub fn index_csv(study: &Study, mission: &str, k: usize) -> String {
    let runs: Vec<_> = study.runs_for_mission(mission).collect();
    let mut s = String::from("time_s");
    for c in &runs {
        s.push(',');
        s.push_str(&c.name);
    }
    s.push('\n');
    let Some(first) = runs.first() else {
        return s;
    };
    for (row, t) in first.record.times_s.iter().enumerate() {
        s.push_str(&format!("{t:.6}"));
        for c in &runs {
            match c.index_history[k].get(row) {
                Some(v) => s.push_str(&format!(",{v:.9e}")),
                None => s.push(','),
            }
        }
        s.push('\n');
    }
    s
}

/// `flight.csv`: every node of the solved flight ([`Study::flight_profile`]).
pub fn flight_csv(points: &[FlightPoint]) -> String {
    let mut s = String::from(FLIGHT_CSV_HEADER);
    s.push('\n');
    for p in points {
        s.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6}\n",
            p.time_s, p.ground_range_m, p.altitude_m, p.speed_m_s
        ));
    }
    s
}

/// Every data file of a study but [`SUMMARY_JSON`], as (file name, text), in the order a
/// caller writes them: the sigma file of each run and the slew file of each designed slew, the
/// index file of each mission and covector form, then [`FLIGHT_CSV`] (a header only without
/// missions).
pub fn data_files(study: &Study) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for c in &study.calibrations {
        let stem = run_file_stem(c);
        out.push((sigma_file_name(&stem), sigma_csv(study, c)));
        if let Some(rates) = &c.slew {
            out.push((
                slew_file_name(&stem),
                crate::sim::recorded::format_rate_csv(rates),
            ));
        }
        if !c.reorientations.is_empty() {
            out.push((
                reorient_file_name(&stem),
                crate::sim::recorded::format_reorient_csv(&c.reorientations),
            ));
        }
    }
    for (k, (m, cov)) in study.mission_covectors().into_iter().enumerate() {
        out.push((
            index_file_name(&m.name, cov.form),
            index_csv(study, &m.name, k),
        ));
    }
    out.push((FLIGHT_CSV.to_string(), flight_csv(&study.flight_profile())));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_stem() {
        assert_eq!(
            file_stem("optimal_slew", Some("slewing")),
            "optimal_slew_slewing"
        );
        assert_eq!(file_stem("six_position", None), "six_position");
        assert_eq!(sigma_file_name("a_b"), "sigma_a_b.csv");
        assert_eq!(slew_file_name("a_b"), "slew_a_b.csv");
        assert_eq!(
            index_file_name("slewing", CovectorForm::FixedTime),
            "index_slewing.csv"
        );
        assert_eq!(
            index_file_name("stabilized", CovectorForm::GroundImpact),
            "index_stabilized_ground_impact.csv"
        );
    }
}
