//! What a hand-held record leaves worst observed, and which orientation to add (issue 25,
//! item 3): the greedy measure of the designers ([`crate::design`]) over candidate
//! orientations, judged on either estimate's own covariance.
//!
//! * **Worst observed**: the states whose 1σ keeps the largest fraction of its prior 1σ.
//! * **A candidate** is one more static with gravity along a body direction: the six axes, the
//!   twelve directions halfway between two axes (an axis down, turned 45° about a third), the
//!   eight corners, reached from the record's last static by the shortest rotation at
//!   100 °/s and held for the record's median static.
//! * **The measure**: the sum over the three worst states of `log(σ'/σ)`, σ' their 1σ with
//!   the candidate added; the candidate with the most negative sum is suggested
//!   ([`judge`], shared by both).
//! * **On the batch fit** ([`suggest`]), in its information form: the candidate's information
//!   is that of the residuals it would add to the batch fit, on a noise-free synthetic piece of
//!   record made with the fitted calibration: the static (its accelerometer magnitude
//!   residuals and its mean-rate residual) and the rotation to it (its direction residual).
//!   Their Jacobians (the accelerometer's analytic, the gyro's by central differences, both
//!   with the fit's own weights, the record's noise) are added to each stage's information
//!   ([`StageInformation`]), and the 1σ after them is the two-stage covariance of the sum, as
//!   the fit's own. (The Earth rate is left out of the synthetic piece: it changes the
//!   information by parts in 10⁴.)
//! * **On the filter** ([`suggest_from_filter`]), in its covariance form: the covariance
//!   analysis ([`crate::filter::run_calibration`], thesis eqs. 2.7 and 3.1–3.3) of the same
//!   piece — the rotation from the attitude the filter navigated at the record's end, then the
//!   static with its ZUPTs — started from the filter's covariance at the record's end
//!   (navigation and instrument states and their correlations), so σ' is what the filter's
//!   own model would keep after the candidate. The heading is a consider state there as in
//!   the filter (`FilterConfig::consider_attitude_e`, the site's down; module
//!   [`super::filter`]): carried, never corrected by the piece's ZUPTs. (On the test's record
//!   it moves the accelerometer biases' predictions by less than 1e-3 of themselves; the
//!   heading enters the piece only through the Earth rate's projection, 15 °/h beside the
//!   gyro biases.)

use super::batch::{
    gyro_residuals, gyro_step, AccelProblem, BatchFit, Data, Site, StageInformation, StaticSet,
    ACCEL_STEP,
};
use super::detect::Static;
use super::filter::FilterFit;
use super::sequence::HandheldSequence;
use crate::filter::{run_calibration, FilterConfig, NoObserver, System};
use crate::maneuver::BodyRotation;
use crate::model::earth::Geodetic;
use crate::model::state::NAV_DIM;
use crate::sim::static_intervals::StaticInterval;
use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Rotation3, Unit, Vector3};

pub use crate::sim::files::{Candidate, Suggestion, WorstState};

/// The rate of the synthetic rotation to a candidate (°/s).
pub const CANDIDATE_RATE_DEG_S: f64 = 100.0;

/// How many worst states the measure sums over.
pub const WORST: usize = 3;

/// What the information of a synthetic piece of record needs: the calibration it is read
/// through, the parameters' values in the fit's order, the noise and the sample interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Nominal {
    pub calibration: super::batch::HandheldCalibration,
    /// The 22 parameters ([`super::batch::ACCEL_STATES`], [`super::batch::GYRO_STATES`]).
    pub value: DVector<f64>,
    /// Per-axis 1σ of a gyro sample (rad/s), 1σ of an accelerometer sample (m/s²).
    pub sigma_gyro_rad_s: [f64; 3],
    pub sigma_accel_m_s2: f64,
    pub dt_s: f64,
}

impl Nominal {
    /// A fitted record's.
    pub fn of(fit: &BatchFit) -> Self {
        Self {
            calibration: fit.calibration,
            value: fit.value.clone(),
            sigma_gyro_rad_s: fit.sigma_gyro_rad_s,
            sigma_accel_m_s2: fit.sigma_accel_m_s2,
            dt_s: fit.dt_s,
        }
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];

fn axis_name(k: usize, sign: f64) -> String {
    format!("{}{}", if sign > 0.0 { "+" } else { "-" }, AXES[k])
}

/// The 26 candidates: (name, the down direction in the body).
pub fn candidates() -> Vec<(String, Vector3<f64>)> {
    let mut out = Vec::new();
    for k in 0..3 {
        for sign in [1.0, -1.0] {
            let mut d = Vector3::zeros();
            d[k] = sign;
            out.push((format!("{} down", axis_name(k, sign)), d));
        }
    }
    for a in 0..3 {
        for b in a + 1..3 {
            let c = 3 - a - b;
            for sa in [1.0, -1.0] {
                for sb in [1.0, -1.0] {
                    let mut d = Vector3::zeros();
                    d[a] = sa;
                    d[b] = sb;
                    out.push((
                        format!(
                            "{} down, turned 45° about {} toward {} down",
                            axis_name(a, sa),
                            AXES[c],
                            axis_name(b, sb)
                        ),
                        d.normalize(),
                    ));
                }
            }
        }
    }
    for sx in [1.0, -1.0] {
        for sy in [1.0, -1.0] {
            for sz in [1.0, -1.0] {
                out.push((
                    format!(
                        "a corner down: {}, {} and {} equally down",
                        axis_name(0, sx),
                        axis_name(1, sy),
                        axis_name(2, sz)
                    ),
                    Vector3::new(sx, sy, sz).normalize(),
                ));
            }
        }
    }
    out
}

/// The synthetic piece of record for a candidate (module doc): static at `up_a`, the shortest
/// rotation at [`CANDIDATE_RATE_DEG_S`], static at `up_b`, read through the fit's calibration.
fn synthetic(
    fit: &Nominal,
    site: &Site,
    up_a: &Vector3<f64>,
    up_b: &Vector3<f64>,
    n: usize,
) -> (Data, Vec<Static>) {
    let dt = fit.dt_s;
    let c = &fit.calibration;
    let (axis, angle) = shortest_turn(up_a, up_b);
    let rate = CANDIDATE_RATE_DEG_S.to_radians();
    let m = ((angle / rate / dt).ceil() as usize).max(2);
    let omega = angle / (m as f64 * dt);
    let g = site.gravity_m_s2;
    let k_g = nalgebra::Matrix3::identity() + c.k_g;
    let k_a = nalgebra::Matrix3::identity() + c.k_a;
    let total = 2 * n + m;
    let (mut times, mut w, mut f) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..total {
        let turned = (k.saturating_sub(n - 1)).min(m) as f64 * dt * omega;
        let moving = k >= n && k < n + m;
        let w_body = if moving {
            axis.into_inner() * omega
        } else {
            Vector3::zeros()
        };
        let f_body = Rotation3::from_axis_angle(&axis, turned).transpose() * up_a * g;
        times.push(k as f64 * dt);
        w.push(k_g * w_body + c.b_g);
        f.push(k_a * f_body + c.b_a);
    }
    let sigma_w = Vector3::from(fit.sigma_gyro_rad_s);
    let data = Data {
        times_s: times.clone(),
        w,
        f,
        dt,
        sigma_w,
        sigma_f: fit.sigma_accel_m_s2,
    };
    let statics = vec![
        Static {
            start_index: 0,
            end_index: n - 1,
            start_s: times[0],
            end_s: times[n - 1],
        },
        Static {
            start_index: n + m,
            end_index: total - 1,
            start_s: times[n + m],
            end_s: times[total - 1],
        },
    ];
    (data, statics)
}

/// The information `ΔI` (22 × 22, the fit's parameter order) that a static of `n` samples at
/// `up`, reached from a static at `up_last`, adds (module doc).
pub fn information(
    fit: &Nominal,
    site: &Site,
    up_last: &Vector3<f64>,
    up: &Vector3<f64>,
    n: usize,
) -> StageInformation {
    let quiet = Site {
        omega_ie_n: Vector3::zeros(),
        ..*site
    };
    let (data, statics) = synthetic(fit, &quiet, up_last, up, n);
    let p_a: Vec<f64> = fit.value.as_slice()[..9].to_vec();
    let q: Vec<f64> = fit.value.as_slice()[9..22].to_vec();
    // The accelerometer rows: the new static's n samples (all alike, noise-free): one row × √n.
    let set = StaticSet::new(&data, &statics);
    let sample = [data.f[statics[1].start_index]];
    let problem = AccelProblem {
        samples: &sample,
        g: site.gravity_m_s2,
        weight: 1.0 / data.sigma_f,
        p: DVector::from_vec(p_a.clone()),
    };
    let row_a = problem.jacobian().expect("analytic") * (n as f64).sqrt();
    // The gyro rows of the new static and the motion to it: rows 3..6 (its mean rate) and
    // 6..9 (the direction), of both parameter sets.
    let rows = |p: &[f64], q: &[f64]| {
        let r = gyro_residuals(&data, &set, &quiet, p, q, None);
        r.rows(3, 6).into_owned()
    };
    let mut j = DMatrix::zeros(7, 22);
    j.view_mut((0, 0), (1, 9)).copy_from(&row_a);
    for k in 0..9 {
        let (mut pp, mut pm) = (p_a.clone(), p_a.clone());
        pp[k] += ACCEL_STEP;
        pm[k] -= ACCEL_STEP;
        let col = (rows(&pp, &q) - rows(&pm, &q)) / (2.0 * ACCEL_STEP);
        j.view_mut((1, k), (6, 1)).copy_from(&col);
    }
    for k in 0..13 {
        let h = gyro_step(k);
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += h;
        qm[k] -= h;
        let col = (rows(&p_a, &qp) - rows(&p_a, &qm)) / (2.0 * h);
        j.view_mut((1, 9 + k), (6, 1)).copy_from(&col);
    }
    let (a, g) = (j.view((0, 0), (1, 9)), j.view((1, 9), (6, 13)));
    StageInformation {
        accel: a.transpose() * a,
        gyro: g.transpose() * g,
        gyro_accel: g.transpose() * j.view((1, 0), (6, 9)),
    }
}

/// The shortest rotation taking the up direction `up_a` to `up_b` (both in the body): axis
/// (body) and angle, `up_b = R(axis, angle)ᵀ up_a`; for opposite directions any axis normal
/// to them.
fn shortest_turn(up_a: &Vector3<f64>, up_b: &Vector3<f64>) -> (Unit<Vector3<f64>>, f64) {
    let cross = up_b.cross(up_a);
    let angle = cross.norm().atan2(up_a.dot(up_b));
    let axis = if cross.norm() > 1e-9 {
        Unit::new_normalize(cross)
    } else {
        let t = if up_a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        Unit::new_normalize(up_a.cross(&t))
    };
    (axis, angle)
}

/// The [`WORST`] worst-observed of the states `names` with 1σ `sigma` (module doc), worst
/// first, as `(index, σ, prior σ)`; `prior_sigma` names each state's prior 1σ (states without
/// one are never among them).
pub fn worst_observed(
    names: &[String],
    sigma: &DVector<f64>,
    prior_sigma: &dyn Fn(&str) -> Option<f64>,
) -> Vec<(usize, f64, f64)> {
    let mut ranked: Vec<(usize, f64, f64)> = names
        .iter()
        .enumerate()
        .filter_map(|(k, n)| prior_sigma(n).map(|p| (k, sigma[k], p)))
        .collect();
    ranked.sort_by(|a, b| (b.1 / b.2).total_cmp(&(a.1 / a.2)));
    ranked.truncate(WORST);
    ranked
}

/// The judgement of a record (module doc) whose states `names` have 1σ `sigma`:
/// `prior_sigma` names each state's prior 1σ (states without one are never among the worst),
/// and `sigma_after` gives every state's 1σ with the candidate whose up direction in the
/// body it is told added (`None`: that candidate is left out).
pub fn judge(
    names: &[String],
    sigma: &DVector<f64>,
    prior_sigma: &dyn Fn(&str) -> Option<f64>,
    sigma_after: &(dyn Fn(&Vector3<f64>) -> Option<DVector<f64>> + Sync),
) -> Option<Suggestion> {
    use rayon::prelude::*;
    let ranked = worst_observed(names, sigma, prior_sigma);
    let mut scored: Vec<(Candidate, DVector<f64>)> = candidates()
        .into_par_iter()
        .filter_map(|(name, down)| {
            let up = -down;
            let s_new = sigma_after(&up)?;
            let measure = ranked.iter().map(|&(k, s, _)| (s_new[k] / s).ln()).sum();
            Some((
                Candidate {
                    orientation: name,
                    up_in_body: [up.x, up.y, up.z],
                    measure,
                },
                s_new,
            ))
        })
        .collect();
    scored.sort_by(|a, b| a.0.measure.total_cmp(&b.0.measure));
    let (best, s_best) = scored.first()?.clone();
    Some(Suggestion {
        worst: ranked
            .iter()
            .map(|&(k, s, p)| WorstState {
                name: names[k].clone(),
                sigma: s,
                prior_sigma: p,
                fraction_of_prior: s / p,
                sigma_with_suggestion: s_best[k],
            })
            .collect(),
        suggested: best,
        candidates: scored.into_iter().map(|(c, _)| c).collect(),
    })
}

/// The median number of samples of `statics` (at least 2).
fn median_samples(statics: &[Static]) -> usize {
    let mut lengths: Vec<usize> = statics.iter().map(Static::samples).collect();
    lengths.sort_unstable();
    lengths.get(lengths.len() / 2).copied().unwrap_or(2).max(2)
}

/// The judgement of a record the batch fit fitted (module doc); `prior_sigma` is each state's
/// prior 1σ by name (the heading has none and is never among the worst).
pub fn suggest(
    fit: &BatchFit,
    site: &Site,
    prior_sigma: &dyn Fn(&str) -> Option<f64>,
) -> Option<Suggestion> {
    let nominal = Nominal::of(fit);
    let n = median_samples(&fit.statics);
    // The record's last static's up direction, with the fitted calibration.
    let up_last = fit.up_in_body(fit.statics.last()?)?;
    let names: Vec<String> = fit.names.iter().map(|n| n.to_string()).collect();
    judge(&names, &fit.sigma(), prior_sigma, &|up| {
        let p_new = fit
            .information
            .plus(&information(&nominal, site, &up_last, up, n))
            .covariance()?;
        Some(p_new.diagonal().map(|v| v.max(0.0).sqrt()))
    })
}

/// How the filter's judgement makes a candidate's piece of record: the hand-held fixture's
/// ZUPTs (rate, 1σ, the static rate limit), the rotations' smoothing, and the covariance's
/// largest step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterPiece {
    pub site: Geodetic,
    pub zupt_rate_hz: f64,
    pub zupt_sigma_m_s: f64,
    pub static_rate_limit_rad_s: f64,
    pub smoothing_s: f64,
    pub step_s: f64,
}

/// The judgement of a record the hand-held filter fitted (module doc), its ZUPTs taken in
/// `statics`: every candidate's piece is a [`HandheldSequence`] from the attitude navigated at
/// the record's end, whose fixture `make_system` puts in a system like `system` (the
/// record's), for the covariance analysis started from the filter's end covariance. The worst
/// are ranked among the instrument states.
pub fn suggest_from_filter(
    system: &System,
    make_system: &(dyn Fn(Box<dyn crate::fixture::Fixture>) -> Option<System> + Sync),
    fit: &FilterFit,
    statics: &[StaticInterval],
    piece: &FilterPiece,
) -> Option<Suggestion> {
    let model = &system.model;
    let names = model.layout().state_names();
    let prior = model.prior_sigma();
    let sigma = fit.estimate.p_final.diagonal().map(|v| v.max(0.0).sqrt());
    let index: std::collections::HashMap<&str, usize> = names
        .iter()
        .enumerate()
        .map(|(k, n)| (n.as_str(), k))
        .collect();
    let prior_of = |n: &str| {
        let k = *index.get(n)?;
        (k >= NAV_DIM && prior[k] > 0.0).then_some(prior[k])
    };
    // The attitude at the record's end, in the site's NED frame, and its up in the body.
    let c_site_to_e = piece.site.c_ned_to_ecef();
    let c_end_p_to_s = c_site_to_e.transpose()
        * fit
            .estimate
            .nav_final
            .q_p_to_e
            .to_rotation_matrix()
            .into_inner();
    let up_last = c_end_p_to_s.transpose() * Vector3::new(0.0, 0.0, -1.0);
    let mut dwells: Vec<f64> = statics.iter().map(|s| s.end_s - s.start_s).collect();
    dwells.sort_by(f64::total_cmp);
    let dwell_s = *dwells.get(dwells.len() / 2)?;
    let earth = system.earth;
    judge(&names, &sigma, &prior_of, &|up| {
        let (axis, angle) = shortest_turn(&up_last, up);
        let turn_s = angle.to_degrees() / CANDIDATE_RATE_DEG_S;
        let rotations = if angle > 1e-9 {
            vec![BodyRotation {
                axis_p: axis,
                angle_rad: angle,
                start_s: 0.0,
                duration_s: turn_s,
            }]
        } else {
            Vec::new()
        };
        let sequence = HandheldSequence {
            c0_p_to_site: c_end_p_to_s,
            rotations,
            moves: Vec::new(),
            duration_s: turn_s + dwell_s,
            smoothing_s: piece.smoothing_s,
        };
        let candidate_system = make_system(Box::new(sequence.fixture(
            &piece.site,
            earth,
            piece.zupt_rate_hz,
            piece.zupt_sigma_m_s,
            piece.static_rate_limit_rad_s,
        )))?;
        // The heading a consider state, as in the filter whose continuation this predicts.
        let config = FilterConfig {
            duration_s: sequence.duration_s,
            step_s: piece.step_s,
            consider_attitude_e: Some(candidate_system.fixture.c_site_to_e() * Vector3::z()),
        };
        let record = run_calibration(
            &candidate_system,
            &sequence.profile(&piece.site, earth),
            &config,
            fit.estimate.p_final.clone(),
            &mut NoObserver,
        )
        .ok()?;
        Some(record.final_sigma())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_26_distinct_unit_candidates() {
        let c = candidates();
        assert_eq!(c.len(), 26);
        for (i, (_, a)) in c.iter().enumerate() {
            assert!((a.norm() - 1.0).abs() < 1e-15);
            for (_, b) in &c[i + 1..] {
                assert!((a - b).norm() > 0.1);
            }
        }
        assert_eq!(c[5].0, "-z down");
    }
}
