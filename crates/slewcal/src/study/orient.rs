//! The §3.3 orientation design of a scenario's baseball stitch ([`crate::design::orient`] has
//! the method and its equations): λ from the scenario's mission, u_F from its calibration,
//! the best orientation R̆ over rotations, and covariance runs of the original and the
//! reoriented stitch.
//!
//! * *λ.* The velocity part `λ(t₀)[3..6]` of the mission's downrange (or crossrange) covector
//!   at launch, normalized — MODEL.md: the optimal slews use the mission covectors; §3.3's
//!   problem is on Δv. The covector form is `optimal_slew.design_covector` (the form the optimal
//!   slews are designed with). Its coordinates are those of E at launch, whose axes are E's,
//!   the axes of the calibration's I (I = E at t = 0). The navigation part of a covector obeys
//!   `λ̇_n = −F_nnᵀ λ_n`, which does not involve the platform's attitude, so both missions give
//!   the same λ; the mission changes only how the covariance runs are judged.
//! * *Covariance runs.* The scenario's baseball stitch (`C₀` from
//!   `baseball_stitch.initial_rpy_deg`) and the reoriented one, `C₀ ← R̆ C₀` (R̆ acts in I), are
//!   run through [`crate::filter::run_calibration`] on the scenario's system and judged by the
//!   mission's index `σ²_DR + σ²_CR` and 1σ misses, for every covector form the scenario lists.
//!   The reoriented stitch is also given as the scenario key `baseball_stitch.initial_rpy_deg`
//!   that reproduces it.

use crate::design::orient::{
    cost, deg3, eigenvalues_ascending, k_matrix, matrix_to_rpy_deg, mean_specific_force,
    minimize_over_rotations_with_progress, start_rotations, to3, trace_bound, w_matrix, DPriors,
    LocalMinimum, SpecificForce, Which, PERIOD_POINTS, THETA_NAMES,
};
use crate::filter::{prior_covariance, run_calibration, CalibrationRecord, NoObserver, System};
use crate::maneuver::{shortest_rotation_vector, BaseballStitch};
use crate::mission::{CovectorForm, MissCovectors, MissStatistics};
use crate::scenario::{Scenario, ScenarioError};
use crate::study::{run_missions, StudyError};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Why an orientation design failed.
#[derive(Debug, thiserror::Error)]
pub enum OrientError {
    /// The scenario is invalid, or its mission cannot be flown, or a calibration failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The mission name is not one of [`crate::scenario::MISSIONS`].
    #[error("unknown mission `{0}`; allowed: slewing, stabilized")]
    UnknownMission(String),
    /// λ or u_F is zero, so there is no direction to design for.
    #[error("{0}")]
    Degenerate(String),
}

impl From<ScenarioError> for OrientError {
    fn from(e: ScenarioError) -> Self {
        OrientError::Study(StudyError::Scenario(e))
    }
}

/// One error state of D: its prior and the size of its column of K.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThetaColumn {
    pub name: String,
    pub prior_sigma: f64,
    /// `|K_j|`: the size of `vec(M)` per unit of the error; 0 (to rounding) for the
    /// misalignment and attitude columns on a zero-mean slew.
    pub k_column_norm: f64,
}

/// A constant orientation R̆ (acts in I) and its cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Orientation {
    /// `J(R̆)` (dimensionless).
    pub cost: f64,
    /// `T |F| √J`: 1σ of `λᵀΔv` after one period (m/s).
    pub sigma_delta_v_m_s: f64,
    /// R̆ as a 3×3 matrix, rows.
    pub matrix_i: [[f64; 3]; 3],
    /// R̆'s rotation vector in I (deg; angle in [0, 180°]).
    pub rotation_vector_i_deg: [f64; 3],
    /// Its angle (deg).
    pub angle_deg: f64,
    /// `(roll, pitch, yaw)` of R̆ in I (deg), `R̆ = R_z(yaw) R_y(pitch) R_x(roll)`.
    pub rpy_i_deg: [f64; 3],
    /// R̆'s rotation vector in the site's NED axes at t = 0, `C_L^Iᵀ R̆ C_L^I` (deg).
    pub rotation_vector_ned_deg: [f64; 3],
    /// The `baseball_stitch.initial_rpy_deg` that gives `C₀ = R̆ C₀` (deg).
    pub initial_rpy_deg: [f64; 3],
}

/// The miss one instrument covariance leaves, for one covector form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormMiss {
    pub covector: CovectorForm,
    /// Index, 1σ misses, correlation and CEP; flat in the JSON.
    #[serde(flatten)]
    pub miss: MissStatistics,
}

/// One covariance run of a stitch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StitchRun {
    /// `baseball_stitch` or `baseball_stitch_reoriented`.
    pub name: String,
    /// `C₀` (P → I), rows.
    pub c0_p_to_i: [[f64; 3]; 3],
    pub steps: usize,
    pub fixes: usize,
    /// The miss per covector form of the mission.
    pub miss: Vec<FormMiss>,
}

/// The §3.3 orientation design of the scenario's baseball stitch for one mission covector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrientationDesign {
    pub mission: String,
    pub covector: Which,
    /// The form of the covector λ comes from (`optimal_slew.design_covector`).
    pub covector_form: CovectorForm,
    /// `|λ(t₀)[3..6]|` before normalization (m per m/s of launch velocity error, = s).
    pub lambda_velocity_norm_s: f64,
    /// λ, unit, in I.
    pub lambda_i: [f64; 3],
    pub specific_force: SpecificForce,
    /// `c = λᵀ u_F`, which no R̆ changes.
    pub lambda_dot_u_f: f64,
    pub rate_rad_s: f64,
    /// T = 2π/|ω| (s).
    pub period_s: f64,
    /// θ's states, priors and columns of K.
    pub theta: Vec<ThetaColumn>,
    /// W (9×9), rows.
    pub w: Vec<[f64; 9]>,
    /// W's eigenvalues, ascending.
    pub w_eigenvalues: Vec<f64>,
    /// W's rank: eigenvalues above `1e-12 λ_max` (4 for the baseball stitch, module doc).
    pub w_rank: usize,
    /// `λ_min(W)`, the thesis's lower bound of J.
    pub bound: f64,
    /// `(c²/3) / (e_Iᵀ W⁺ e_I)`, the trace bound (module doc; [`trace_bound`]).
    pub bound_trace: f64,
    /// R̆ = I, the stitch as the scenario has it.
    pub identity: Orientation,
    /// The best R̆ found: of the starts at the best value, the first in the order of
    /// [`crate::design::orient::start_rotations`].
    pub optimum: Orientation,
    pub starts: usize,
    /// Starts whose local minimum is within 1e-7 (relative) of the best.
    pub starts_at_best: usize,
    /// Largest local minimum over the starts (how different the local minima are).
    pub worst_local_minimum: f64,
    /// The mission's miss with the prior instrument covariance, per covector form.
    pub uncalibrated: Vec<FormMiss>,
    /// The original stitch, then the reoriented one.
    pub runs: Vec<StitchRun>,
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

fn misses(
    system: &System,
    covectors: &[MissCovectors],
    p: &nalgebra::DMatrix<f64>,
) -> Vec<FormMiss> {
    covectors
        .iter()
        .map(|c| FormMiss {
            covector: c.form,
            miss: c.statistics(&system.model, p),
        })
        .collect()
}

/// The §3.3 orientation design (module doc) of the scenario's baseball stitch for the
/// downrange or crossrange covector of `mission` (`slewing` or `stabilized`; it need not be
/// listed in `study.missions`), with the covariance runs of the original and the reoriented
/// stitch.
pub fn orientation_design(
    scenario: &Scenario,
    mission: &str,
    covector: Which,
) -> Result<OrientationDesign, OrientError> {
    orientation_design_with_progress(scenario, mission, covector, &|| {})
}

/// [`orientation_design`], calling `on_start` after the search from each of the
/// [`start_rotations`] (progress; the library never prints).
pub fn orientation_design_with_progress(
    scenario: &Scenario,
    mission: &str,
    covector: Which,
    on_start: &(dyn Fn() + Sync),
) -> Result<OrientationDesign, OrientError> {
    scenario.validate()?;
    if scenario.mission_platform(mission).is_none() {
        return Err(OrientError::UnknownMission(mission.to_string()));
    }
    let form = scenario.optimal_slew.design_covector;
    let mut sc = scenario.clone();
    sc.study.missions = vec![mission.to_string()];
    if !sc.study.covectors.contains(&form) {
        sc.study.covectors.push(form);
    }
    let system = sc.system()?;
    let (_, missions) = run_missions(&sc, &system)?;
    let mission_run = &missions[0];
    let cov = mission_run
        .covectors
        .iter()
        .find(|c| c.form == form)
        .expect("the form was added");
    let full = match covector {
        Which::Downrange => &cov.downrange_t0,
        Which::Crossrange => &cov.crossrange_t0,
    };
    let lam_v = Vector3::new(full[3], full[4], full[5]);
    let lam_norm = lam_v.norm();
    if !(lam_norm > 0.0 && lam_norm.is_finite()) {
        return Err(OrientError::Degenerate(format!(
            "the {} covector of mission `{mission}` has no velocity part",
            covector.as_str()
        )));
    }
    let lambda = lam_v / lam_norm;

    let stitch = sc.baseball_stitch_profile(&system);
    let force = mean_specific_force(
        &system,
        &stitch,
        sc.calibration.duration_s,
        sc.calibration.step_s,
    );
    if !(force.mean_norm_m_s2 > 0.0 && force.mean_norm_m_s2.is_finite()) {
        return Err(OrientError::Degenerate(
            "the mean specific force of the calibration is zero".into(),
        ));
    }
    let u_f = Vector3::from(force.direction_i);
    let c = lambda.dot(&u_f);

    let priors = DPriors::of_model(&system.model);
    let sigmas = priors.sigmas();
    let k = k_matrix(&stitch, PERIOD_POINTS);
    let w = w_matrix(&k, &sigmas);
    let eig = eigenvalues_ascending(&w);
    let bound = eig[0];
    let bound_trace = trace_bound(&w, c);

    let t = stitch.period_s();
    let c_l_to_i = system.fixture.c_site_to_i();
    let describe = |r: &Matrix3<f64>| {
        let j = cost(&w, r, &u_f, &lambda);
        let rv = shortest_rotation_vector(r);
        Orientation {
            cost: j,
            sigma_delta_v_m_s: t * force.mean_norm_m_s2 * j.max(0.0).sqrt(),
            matrix_i: rows(r),
            rotation_vector_i_deg: deg3(&rv),
            angle_deg: rv.norm().to_degrees(),
            rpy_i_deg: matrix_to_rpy_deg(r),
            rotation_vector_ned_deg: deg3(&shortest_rotation_vector(
                &(c_l_to_i.transpose() * r * c_l_to_i),
            )),
            initial_rpy_deg: matrix_to_rpy_deg(&(c_l_to_i.transpose() * r * stitch.c0_p_to_i)),
        }
    };

    // Minimize J / λ_max(W), O(1) for the search's tolerances.
    let scale = eig[8].max(f64::MIN_POSITIVE);
    let f = |r: &Matrix3<f64>| cost(&w, r, &u_f, &lambda) / scale;
    let starts = start_rotations();
    let minima = minimize_over_rotations_with_progress(&f, &starts, on_start);
    // The local minima within 1e-7 of the lowest are equally good for J (here they differ by
    // rounding, or are the same (a, b) up to the half turn (−a, −b)). The first of them in the
    // order of the starts is reported, a choice that rounding does not change.
    let lowest = minima.iter().map(|m| m.value).fold(f64::INFINITY, f64::min);
    let tol = 1e-7 * lowest.abs().max(1e-300);
    let at_best = |m: &&LocalMinimum| m.value - lowest <= tol;
    let starts_at_best = minima.iter().filter(at_best).count();
    let best = minima.iter().find(at_best).expect("at least one start");
    let worst_local_minimum = minima.iter().map(|m| m.value).fold(f64::MIN, f64::max) * scale;
    let identity = describe(&Matrix3::identity());
    let optimum = describe(&best.rotation);

    let reoriented = BaseballStitch {
        c0_p_to_i: best.rotation * stitch.c0_p_to_i,
        rate_rad_s: stitch.rate_rad_s,
    };
    let config = sc.filter_config();
    let run = |s: BaseballStitch| -> Result<CalibrationRecord, StudyError> {
        run_calibration(
            &system,
            &s,
            &config,
            prior_covariance(&system),
            &mut NoObserver,
        )
        .map_err(|source| StudyError::Filter {
            name: "baseball_stitch".into(),
            source,
        })
    };
    let (r0, r1) = rayon::join(|| run(stitch.clone()), || run(reoriented.clone()));
    let runs = [
        ("baseball_stitch", &stitch, r0?),
        ("baseball_stitch_reoriented", &reoriented, r1?),
    ]
    .into_iter()
    .map(|(name, s, rec)| StitchRun {
        name: name.into(),
        c0_p_to_i: rows(&s.c0_p_to_i),
        steps: rec.n_steps,
        fixes: rec.n_fixes,
        miss: misses(&system, &mission_run.covectors, &rec.p_final),
    })
    .collect();

    let theta = THETA_NAMES
        .iter()
        .enumerate()
        .map(|(j, name)| ThetaColumn {
            name: name.to_string(),
            prior_sigma: sigmas[j],
            k_column_norm: k.column(j).norm(),
        })
        .collect();

    Ok(OrientationDesign {
        mission: mission.to_string(),
        covector,
        covector_form: form,
        lambda_velocity_norm_s: lam_norm,
        lambda_i: to3(&lambda),
        specific_force: force,
        lambda_dot_u_f: c,
        rate_rad_s: stitch.rate_rad_s,
        period_s: t,
        theta,
        w: (0..9)
            .map(|i| {
                let mut r = [0.0; 9];
                for (j, v) in r.iter_mut().enumerate() {
                    *v = w[(i, j)];
                }
                r
            })
            .collect(),
        w_rank: eig.iter().filter(|e| **e > 1e-12 * eig[8]).count(),
        w_eigenvalues: eig,
        bound,
        bound_trace,
        identity,
        optimum,
        starts: starts.len(),
        starts_at_best,
        worst_local_minimum,
        uncalibrated: misses(&system, &mission_run.covectors, &prior_covariance(&system)),
        runs,
    })
}
