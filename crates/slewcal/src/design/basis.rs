//! What every candidate of one greedy decision shares (thesis §5.1; the discretization of
//! [`crate::model::dynamics`]'s step transition): the filter's steps over the interval to the
//! next measurement, `Φ_nn` and Q over it, the weights `G_j = Φ_nn(t₁, t_{j+1}) (I + F_nn,j
//! Δt/2) Δt` ([`IntervalBasis`]), and how each error term enters the observed rows of
//! `Φ_ni = Σ_j G_j F_ni,j(ω)`: through the triad's input moments for a term affine in its
//! input ([`TermPlan::Affine`]), step by step for a general one ([`TermPlan::General`]), each
//! term on its own path.

use crate::filter::grid::breakpoints;
use crate::filter::System;
use crate::maneuver::rate_history::Knot;
use crate::model::dynamics::{f_nn, Mat9};
use crate::model::instrument::Triad;
use crate::model::kinematics::AttitudeSample;
use crate::model::kinematics::{kinematics_of, Kinematics};
use crate::model::state::{nav, NAV_DIM};
use crate::numerics::steps_in_span;
use nalgebra::{Matrix3, OMatrix, Vector3, U3};

/// What every candidate of one decision shares: the filter's steps over the interval, the
/// reference motion at their midpoints, and the attitude-independent parts of Φ.
pub(super) struct IntervalBasis {
    /// (midpoint, length) of each step.
    pub(super) steps: Vec<(f64, f64)>,
    /// What every candidate shares at step j, with `G_j = Φ_nn(t₁, t_{j+1}) (I + F_nn,j Δt/2)
    /// Δt`: `G_j[obs, vel] C_I^E`, `−G_j[obs, att] C_I^E` and the specific force in I, so that
    /// a candidate's `C_P^I` finishes them.
    pub(super) g_v_i: Vec<Matrix3<f64>>,
    pub(super) g_a_i: Vec<Matrix3<f64>>,
    pub(super) f_i: Vec<Vector3<f64>>,
    pub(super) phi_nn: Mat9,
    pub(super) q_nn: Mat9,
}

/// The basis of the interval `[t0, t1]` for a measurement of the navigation rows
/// `row..row + 3` at `t1`.
pub(super) fn interval_basis(
    system: &System,
    t0: f64,
    t1: f64,
    events: &[f64],
    step_s: f64,
    row: usize,
) -> IntervalBasis {
    let grid = breakpoints(&[], events, t1);
    let mut steps = Vec::new();
    let mut t = t0;
    for bp in grid.iter().map(|g| g.t_s).filter(|bp| *bp > t0 + 1e-9) {
        let n = steps_in_span(bp - t, step_s);
        let h = (bp - t) / n as f64;
        for i in 0..n {
            steps.push((t + (i as f64 + 0.5) * h, h));
        }
        t = bp;
    }
    let level = AttitudeSample::steady(Matrix3::identity(), Vector3::zeros());
    let kin: Vec<Kinematics> = steps
        .iter()
        .map(|&(tm, _)| kinematics_of(&system.earth, tm, &system.fixture.sample(tm), &level))
        .collect();
    let c_i_to_e: Vec<Matrix3<f64>> = steps
        .iter()
        .map(|&(tm, _)| system.earth.c_i_to_e(tm))
        .collect();
    // Backward: M = Φ_nn(t₁, t_{j+1}); G_j = M (I + F Δt/2) Δt; M ← M A_j.
    let mut m = Mat9::identity();
    let mut q = Mat9::zeros();
    let mut g_obs = vec![OMatrix::<f64, U3, nalgebra::U9>::zeros(); steps.len()];
    for j in (0..steps.len()).rev() {
        let (_, h) = steps[j];
        let f = f_nn(&system.earth, &kin[j].x_e, &kin[j].f_e);
        let fdt = f * h;
        let a = Mat9::identity() + fdt + fdt * fdt * 0.5;
        let half = (Mat9::identity() + fdt * 0.5) * h;
        g_obs[j] = (m * half).fixed_rows::<3>(row).into_owned();
        q += m * system.noise.q_nn(h) * m.transpose();
        m *= a;
    }
    let g_v_i = (0..steps.len())
        .map(|j| g_obs[j].fixed_columns::<3>(nav::VELOCITY_ROW) * c_i_to_e[j])
        .collect();
    let g_a_i = (0..steps.len())
        .map(|j| -(g_obs[j].fixed_columns::<3>(nav::ATTITUDE_ROW) * c_i_to_e[j]))
        .collect();
    let f_i = (0..steps.len())
        .map(|j| c_i_to_e[j].transpose() * kin[j].f_e)
        .collect();
    IntervalBasis {
        steps,
        g_v_i,
        g_a_i,
        f_i,
        phi_nn: m,
        q_nn: q,
    }
}

/// How each instrument term enters `Φ_ni[obs]`: an affine term (all of the thesis's) is
/// finished from the triad's input moments, any other by its own per-step products.
pub(super) enum TermPlan {
    /// The non-zero entries `(b, r, c, S_b[r, c])` of the term's `[S₀, S_x, S_y, S_z]`, so
    /// that `Σ_b M_b S_b` costs one column update per entry (3 for a bias or scale factor, 6
    /// for a misalignment or non-orthogonality, instead of four 3×3 products).
    Affine(Vec<(usize, usize, usize, f64)>),
    General,
}

pub(super) fn term_plans(system: &System) -> Vec<TermPlan> {
    system
        .model
        .terms()
        .iter()
        .map(|t| match t.term.affine_sensitivity() {
            Some(s) => {
                let mut entries = Vec::new();
                for (b, sb) in s.iter().enumerate() {
                    for c in 0..3 {
                        for r in 0..3 {
                            if sb[(r, c)] != 0.0 {
                                entries.push((b, r, c, sb[(r, c)]));
                            }
                        }
                    }
                }
                TermPlan::Affine(entries)
            }
            None => TermPlan::General,
        })
        .collect()
}

/// The input moments of both triads over an interval, `[triad][b]` with triad 0 the
/// accelerometer (u = f) and 1 the gyro (u = ω): `M₀ = Σ_j G_j`, `M_b = Σ_j u_j,b G_j`.
pub(super) type Moments = [[Matrix3<f64>; 4]; 2];

/// `Φ_ni[obs]` (3 × n_i) over the interval for the motion given by `knots`.
///
/// Per step j the position rows of `G_j F_ni,j` are `G_v,j ∂δ_a/∂θ(f_j)` for an accelerometer
/// term and `G_a,j ∂δ_g/∂θ(ω_j)` for a gyro term, with `G_v,j = G_j[obs, vel] C_P^E` and
/// `G_a,j = −G_j[obs, att] C_P^E`. For an affine term, `S(u) = S₀ + Σ_b u_b S_b`, the sum over
/// the steps is `M₀ S₀ + Σ_b M_b S_b` ([`Moments`]): four 3×3 accumulations per triad per
/// step, whatever the number of terms. (The batched kernel of [`lanes`] computes the same
/// moments for several candidates at once.)
pub(super) fn phi_ni_obs(
    system: &System,
    basis: &IntervalBasis,
    plans: &[TermPlan],
    knots: &[Knot],
) -> ObsRows {
    let general = plans.iter().any(|p| matches!(p, TermPlan::General));
    let mut moments: Moments = [[Matrix3::zeros(); 4]; 2];
    let mut steps = general.then(|| StepInputs::with_capacity(basis.steps.len()));
    walk_steps(basis, knots, Some(&mut moments), steps.as_mut());
    finish_phi_ni_obs(system, plans, &moments, |term, acc| {
        steps
            .as_ref()
            .expect("kept for general terms")
            .add(term, acc)
    })
}

/// What a term that is not affine in its input needs of a candidate's motion at every step:
/// `G_v,j`, `G_a,j` and the inputs.
pub(super) struct StepInputs {
    pub(super) g_v: Vec<Matrix3<f64>>,
    pub(super) g_a: Vec<Matrix3<f64>>,
    pub(super) inputs: Vec<crate::model::instrument::SensorInput>,
}

impl StepInputs {
    pub(super) fn with_capacity(n: usize) -> Self {
        Self {
            g_v: Vec::with_capacity(n),
            g_a: Vec::with_capacity(n),
            inputs: Vec::with_capacity(n),
        }
    }

    /// `acc += Σ_j G_j ∂δ/∂θ(u_j)` of `term` (its triad's `G`).
    pub(super) fn add(
        &self,
        term: &dyn crate::model::instrument::ErrorTerm,
        acc: &mut Matrix3<f64>,
    ) {
        let g = match term.triad() {
            Triad::Accel => &self.g_v,
            Triad::Gyro => &self.g_a,
        };
        term.add_left_products(g, &self.inputs, acc);
    }
}

/// Walk the steps of the interval on the motion `knots`: the affine terms' input moments
/// into `moments`, and for the general terms the per-step `G` and inputs into `steps`.
pub(super) fn walk_steps(
    basis: &IntervalBasis,
    knots: &[Knot],
    mut moments: Option<&mut Moments>,
    mut steps: Option<&mut StepInputs>,
) {
    let mut k = 0;
    for (j, &(tm, _)) in basis.steps.iter().enumerate() {
        while k + 1 < knots.len() && knots[k + 1].t0 <= tm {
            k += 1;
        }
        let att = knots[k].sample(tm);
        let c = &att.c_p_to_i;
        let f_p = c.tr_mul(&basis.f_i[j]);
        let gv = basis.g_v_i[j] * c;
        let ga = basis.g_a_i[j] * c;
        if let Some(moments) = moments.as_deref_mut() {
            for (m, (g, u)) in moments
                .iter_mut()
                .zip([(&gv, &f_p), (&ga, &att.omega_ip_p)])
            {
                m[0] += g;
                m[1] += g * u.x;
                m[2] += g * u.y;
                m[3] += g * u.z;
            }
        }
        if let Some(steps) = steps.as_deref_mut() {
            steps.inputs.push(crate::model::instrument::SensorInput {
                omega_ip_p: att.omega_ip_p,
                f_p,
                omega_dot_ip_p: att.omega_dot_ip_p,
            });
            steps.g_v.push(gv);
            steps.g_a.push(ga);
        }
    }
}

/// `Φ_ni[obs]` (3 × n_i), its three rows contiguous (what the scores read).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ObsRows {
    pub(super) ni: usize,
    pub(super) data: Vec<f64>,
}

impl ObsRows {
    pub(super) fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.ni..(i + 1) * self.ni]
    }
}

/// `Φ_ni[obs]` from the moments; a non-affine term is summed by `general`.
pub(super) fn finish_phi_ni_obs(
    system: &System,
    plans: &[TermPlan],
    moments: &Moments,
    mut general: impl FnMut(&dyn crate::model::instrument::ErrorTerm, &mut Matrix3<f64>),
) -> ObsRows {
    let ni = system.model.layout().instrument_dim();
    let mut out = ObsRows {
        ni,
        data: vec![0.0; 3 * ni],
    };
    for (t, plan) in system.model.terms().iter().zip(plans) {
        let m = match t.term.triad() {
            Triad::Accel => &moments[0],
            Triad::Gyro => &moments[1],
        };
        let col0 = t.range.start - NAV_DIM;
        match plan {
            TermPlan::Affine(entries) => {
                // (M_b S_b)[:, c] += S_b[r, c] M_b[:, r].
                for &(b, r, c, v) in entries {
                    for i in 0..3 {
                        out.data[i * ni + col0 + c] += v * m[b][(i, r)];
                    }
                }
            }
            TermPlan::General => {
                let mut acc = Matrix3::zeros();
                general(t.term.as_ref(), &mut acc);
                for i in 0..3 {
                    for c in 0..3 {
                        out.data[i * ni + col0 + c] = acc[(i, c)];
                    }
                }
            }
        }
    }
    out
}
