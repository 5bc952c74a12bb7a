//! `slewcal observe`: the prior-free and information analysis of one calibration.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::{print, println};
use slewcal::analysis::{Observability, UNOBSERVABLE_INFORMATION};
use slewcal::study::run_calibration_judged;
use std::path::Path;

pub fn run(
    path: Option<&Path>,
    calibration: &str,
    mission: Option<&str>,
    json: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    let system = scenario.system().map_err(CliError::scenario)?;
    let run = run_calibration_judged(&scenario, &system, calibration, mission)
        .map_err(CliError::study)?;
    if json {
        return println(&serde_json::to_string_pretty(&run.observability).expect("serializes"));
    }
    let designed = run
        .mission
        .as_ref()
        .map(|m| format!(", designed for mission `{m}`"))
        .unwrap_or_default();
    print(&format!(
        "slewcal observe — calibration `{calibration}`{designed}, scenario: {origin}\n\n{}",
        report(&run.observability, system.model.layout().dim())
    ))
}

fn report(o: &Observability, n: usize) -> String {
    let mut out = format!(
        "Information of the fixes about the state at t = 0, normalized by the prior (μ = how many\n\
         times the prior's information along a direction the fixes add):\n\
         {} of {n} directions observed (μ > {UNOBSERVABLE_INFORMATION:e})\n",
        o.rank
    );
    out.push_str("\nUnobservable combinations (readable basis, largest coefficient 1):\n");
    if o.unobservable.is_empty() {
        out.push_str("  none\n");
    }
    for c in &o.unobservable {
        out.push_str(&format!("  {c}\n"));
    }
    out.push_str("\nWeakest observed directions (μ, combination):\n");
    for c in &o.weakest {
        out.push_str(&format!(
            "  {:.3e}  {}\n",
            c.normalized_information,
            leading_terms(c, 6)
        ));
    }
    out.push_str("\nSpectrum μ, largest first:\n ");
    for (k, v) in o.normalized_spectrum.iter().enumerate() {
        out.push_str(&format!(" {v:.2e}"));
        if k % 8 == 7 {
            out.push_str("\n ");
        }
    }
    out.push_str("\n\nPrior-free (thesis §4.1):\n");
    match (o.trace_p_prior_free, o.normalized_trace_p_prior_free) {
        (Some(t), Some(nt)) => out.push_str(&format!(
            "  tr(P) (eq. 4.11) = {t:.4e} (mixed units); in prior variances {nt:.4e}\n"
        )),
        _ => out.push_str("  tr(P) (eq. 4.11): undefined, the information is singular\n"),
    }
    for (name, v) in &o.lambda_p_lambda_prior_free {
        match v {
            Some(v) => out.push_str(&format!("  λᵀPλ (eq. 4.15) {name}: {v:.4e} m²\n")),
            None => out.push_str(&format!(
                "  λᵀPλ (eq. 4.15) {name}: undefined (λ sees an unobservable combination)\n"
            )),
        }
    }
    out.push_str(&format!(
        "\nWith the prior (thesis §4.2):\n  information index tr(P_N⁻¹) (eq. 4.21) = {:.4e} (mixed units)\n  log det(P₀ P_N⁻¹) = {:.3} nats of information added\n",
        o.information_index, o.log_det_information_gain
    ));
    out.push_str("\nStrongly correlated after calibration (|ρ| > 0.9):\n");
    if o.correlated_pairs.is_empty() {
        out.push_str("  none\n");
    }
    for p in &o.correlated_pairs {
        out.push_str(&format!("  {:+.4}  {} ~ {}\n", p.correlation, p.a, p.b));
    }
    out
}

/// The combination with at most `k` terms (largest first), `+ …` for the rest.
fn leading_terms(c: &slewcal::analysis::Combination, k: usize) -> String {
    let mut short = c.clone();
    let more = short.terms.len() > k;
    short.terms.truncate(k);
    if more {
        format!("{short} + …")
    } else {
        short.to_string()
    }
}
