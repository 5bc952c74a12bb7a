//! `slewcal orient [SCENARIO] [--mission NAME] [--covector downrange|crossrange] [--json]`:
//! the orientation design of the baseball stitch (thesis §3.3, `slewcal::design::orient`), printed as
//! tables or as JSON.

use crate::error::{bad_arg, CliError};
use crate::input::load_scenario;
use crate::output::{print, println};
use crate::tables::render;
use slewcal::design::orient::{start_rotations, Which};
use slewcal::study::orient::{
    orientation_design_with_progress, OrientError, Orientation, OrientationDesign,
};
use std::path::Path;

pub fn run(
    path: Option<&Path>,
    mission: Option<&str>,
    covector: &str,
    json: bool,
    quiet: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    let which: Which = covector
        .parse()
        .map_err(|allowed: String| bad_arg("--covector", &format!("\"{covector}\""), &allowed))?;
    let mission = mission
        .map(str::to_string)
        .or_else(|| scenario.study.missions.first().cloned())
        .unwrap_or_else(|| slewcal::scenario::mission_names()[0].to_string());
    let progress = crate::progress::Progress::new(start_rotations().len() as u64, "orient", quiet);
    let design = orientation_design_with_progress(&scenario, &mission, which, &|| progress.tick());
    progress.finish();
    let design = design.map_err(|e| match e {
        OrientError::Study(s) => CliError::study(s),
        OrientError::UnknownMission(m) => {
            bad_arg("--mission", &format!("\"{m}\""), "slewing, stabilized")
        }
        OrientError::Degenerate(msg) => bad_arg(
            "--mission",
            &format!("\"{mission}\""),
            &format!("a mission and calibration with a direction to design for ({msg})"),
        ),
    })?;
    if json {
        println(&serde_json::to_string_pretty(&design).expect("the design serializes"))
    } else {
        print(&report(&design, &origin))
    }
}

fn v3(v: &[f64; 3], digits: usize) -> String {
    format!("[{:+.d$}, {:+.d$}, {:+.d$}]", v[0], v[1], v[2], d = digits)
}

fn orientation_rows(label: &str, o: &Orientation) -> Vec<String> {
    vec![
        label.to_string(),
        format!("{:.4e}", o.cost),
        format!("{:.4e}", o.sigma_delta_v_m_s),
        format!("{:.2}", o.angle_deg),
    ]
}

/// The tables of one design.
pub fn report(d: &OrientationDesign, origin: &str) -> String {
    let f = &d.specific_force;
    let mut out = format!(
        "slewcal orient — scenario: {origin}\n\
         Orientation of the baseball stitch (thesis §3.3, eq. 3.13–3.16): ω = {} rad/s, \
         T = {:.4} s, R₀(τ) = R̆ R̄(τ)\n\
         λ: mission `{}`, {} covector ({}), velocity part at launch, |λ_v| = {:.4e} s\n",
        d.rate_rad_s,
        d.period_s,
        d.mission,
        d.covector.as_str(),
        d.covector_form.as_str(),
        d.lambda_velocity_norm_s,
    );
    out.push_str(&format!(
        "  λ   (unit, I)  {}\n  u_F (unit, I)  {}   λ·u_F = {:+.4}\n",
        v3(&d.lambda_i, 5),
        v3(&f.direction_i, 5),
        d.lambda_dot_u_f
    ));
    out.push_str(&format!(
        "  specific force over {} s: |mean f| = {:.4} m/s², mean |f| = {:.4} m/s², \
         ratio {:.4} (1 = constant, as §3.3 assumes)\n",
        f.duration_s, f.mean_norm_m_s2, f.mean_magnitude_m_s2, f.constancy_ratio
    ));

    out.push_str("\nD = diag(s_a) + [(ψ_a + φ)×] + ñ_a; vec(M) = K θ, W = K P_θ Kᵀ\n\n");
    let header: Vec<String> = ["error state", "prior 1σ", "|K_j|"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let rows: Vec<Vec<String>> = d
        .theta
        .iter()
        .map(|t| {
            vec![
                t.name.clone(),
                if t.prior_sigma > 0.0 {
                    format!("{:.3e}", t.prior_sigma)
                } else {
                    "not in model".to_string()
                },
                format!("{:.4e}", t.k_column_norm),
            ]
        })
        .collect();
    out.push_str(&render(&header, &rows));

    out.push_str("\nEigenvalues of W (ascending)\n\n");
    let header: Vec<String> = ["k", "eigenvalue"].iter().map(|s| s.to_string()).collect();
    let rows: Vec<Vec<String>> = d
        .w_eigenvalues
        .iter()
        .enumerate()
        .map(|(k, e)| vec![(k + 1).to_string(), format!("{e:+.4e}")])
        .collect();
    out.push_str(&render(&header, &rows));
    out.push_str(&format!(
        "rank {} of 9 (eigenvalues ≤ 1e-12 λ_max count as 0): on a zero-mean slew misalignment\n\
         and attitude error average out of M, so λ_min(W) = 0 to rounding\n",
        d.w_rank
    ));

    out.push_str(&format!(
        "\nJ(R̆) = E[(λᵀ R̆ M R̆ᵀ u_F)²] = xᵀWx, x = (u_Fᵀ R̆ ⊗ R̆)ᵀ λ; σ λᵀΔv = T |F| √J \
         after one period\n{} starts, {} reached the best value; largest local minimum {:.4e}\n\n",
        d.starts, d.starts_at_best, d.worst_local_minimum
    ));
    let header: Vec<String> = ["", "J", "σ λᵀΔv m/s", "angle deg"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let rows = vec![
        vec![
            "bound λ_min(W)".to_string(),
            format!("{:.4e}", d.bound),
            String::new(),
            String::new(),
        ],
        vec![
            "bound, trace of M".to_string(),
            format!("{:.4e}", d.bound_trace),
            String::new(),
            String::new(),
        ],
        orientation_rows("identity", &d.identity),
        orientation_rows("optimum", &d.optimum),
    ];
    out.push_str(&render(&header, &rows));
    let o = &d.optimum;
    out.push_str(&format!(
        "\nR̆ (optimum), acting in I:\n  rotation vector, I    {} deg\n  \
         roll/pitch/yaw, I     {} deg\n  rotation vector, NED  {} deg\n  \
         scenario: [baseball_stitch] initial_rpy_deg = {}\n",
        v3(&o.rotation_vector_i_deg, 3),
        v3(&o.rpy_i_deg, 3),
        v3(&o.rotation_vector_ned_deg, 3),
        v3(&o.initial_rpy_deg, 3),
    ));

    for (k, u) in d.uncalibrated.iter().enumerate() {
        out.push_str(&format!(
            "\nCovariance run, mission `{}`, {} covector (index = σ²_DR + σ²_CR of the \
             instrument errors)\n\n",
            d.mission,
            u.covector.as_str()
        ));
        let header: Vec<String> = [
            "calibration",
            "steps",
            "index m²",
            "σ DR m",
            "σ CR m",
            "corr",
            "CEP m",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let row = |name: &str, steps: String, m: &slewcal::study::orient::FormMiss| {
            vec![
                name.to_string(),
                steps,
                format!("{:.4e}", m.miss.index_m2),
                format!("{:.3}", m.miss.sigma_downrange_m),
                format!("{:.3}", m.miss.sigma_crossrange_m),
                format!("{:+.3}", m.miss.correlation),
                format!("{:.3}", m.miss.cep_m),
            ]
        };
        let mut rows = vec![row("uncalibrated", String::new(), u)];
        for r in &d.runs {
            rows.push(row(&r.name, r.steps.to_string(), &r.miss[k]));
        }
        out.push_str(&render(&header, &rows));
    }
    out
}
