//! The floor of a maneuver class (issue 13, "The bound"): the mission index that no maneuver
//! of the class can beat, because some error combinations stay unobservable under every one of
//! them.
//!
//! **What it owns.** The unobservable subspace of a class on a system ([`unobservable_subspace`]),
//! the prior conditioned on exact knowledge of everything else ([`conditioned_covariance`]), and
//! its mission index ([`floor_index_m2`]). It prints nothing; the CLI prints [`Floor`].
//!
//! **Class.** [`ManeuverClass`]: flown motion only (`reorientations = 0`: the gyros sense every
//! turn, so there is no external attitude reference), or up to N ideal (known, instantaneous)
//! reorientations (MODEL.md "Platform attitude during calibration", the dwell's `ideal`
//! switches), with the body rate within ±`rate_limit_rad_s` per axis.
//!
//! **Unobservable subspace.** The prior-free information of a schedule about the state at t₀ is
//! `J = Σᵢ Φ(tᵢ,t₀)ᵀ Hᵀ R⁻¹ H Φ(tᵢ,t₀)` (thesis §4.1, MODEL.md "Other analyses of the thesis";
//! [`crate::analysis`]). Schedules flown from the same prior add their information (each with
//! its own Φ from its own t₀, all about the same error state: the instrument constants and the
//! navigation errors at the start), and a direction is observed by some member of a set iff
//! the summed `J` sees it (the null space of a sum of positive semidefinite matrices is the
//! intersection of theirs). So the null space of the summed information of a *rich set* of
//! maneuvers of the class ([`rich_set`]) is **what none of this rich set observes**. It
//! contains the class's structural null space (what no maneuver of the class observes), and
//! equals it when the rich set is rich enough; a finite set cannot prove that, so the floor is
//! the floor of the maneuvers like those of the set. The set: [`ManeuverClass::random_histories`]
//! seeded random rate histories (a knot every `knot_interval_s`, each axis uniform in
//! ±limit, linear ramps between knots: the motion a designed slew flies) and the baseball
//! stitch at ω = limit/2 (so its 2ω axis is at the limit); for a class with reorientations, the
//! same random histories once more with an ideal 90° reorientation about platform x, y and z at
//! mid-calibration (one per maneuver: [`RateHistory`] carries one).
//!
//! The information is accumulated in prior-normalized coordinates `z = D⁻¹x` (D the prior 1σ),
//! as a triangular factor (`J' = DJD = RᶠᵀRᶠ`, [`crate::analysis::InformationAccumulator`]),
//! never formed; its spectrum comes from the singular values of `Rᶠ`, accurate to ~1e-16 of
//! the largest. A normalized eigenvalue μ says how many times more the set tells about that
//! direction than the prior did.
//!
//! **Threshold.** A direction is unobservable when its μ is at most [`NULL_RELATIVE_INFORMATION`]
//! (1e-2) times the number of maneuvers in the set: when the set tells, per maneuver, less than
//! a hundredth of what the prior knew about it. Relative to the prior because μ is; per
//! maneuver because the discrete leak into an exactly unobservable direction (below) adds up
//! over the set just as real information does. It sits in a gap of decades on the default
//! centrifuge (30 s, 2.5 ms): the flown class's three null directions come out at μ ≤ 9e-7,
//! its weakest observed one at 2.9e2, against a threshold of 7e-2 (7 maneuvers); with
//! reorientations the weakest is 1.5e3 against 2.5e-1 (25 maneuvers). [`NullSpace`] carries
//! both margins, so a caller on another system can see whether the gap is still there. (The
//! study's per-schedule [`crate::analysis::UNOBSERVABLE_INFORMATION`], 1e-6, is too tight here:
//! a random slew at 10 ms leaks μ ~ 1e-4 into the common rotation in 30 s.)
//!
//! **Length and step.** The structural null space does not depend on the calibration's length,
//! but the discrete model leaks into it: the step transition (MODEL.md "Discretization",
//! second order in Δt) does not keep the common rotation exactly unobservable, and the leak's
//! information grows as Δt⁴ and steeply with the length. Measured on a random slew (μ along the
//! common rotations): 30 s at 10 ms 1e-4..2e-4, at 5 ms 8e-6..2e-5, at 2.5 ms 5e-7..1e-6;
//! 120 s at 10 ms 1e-2..1.2e-1; 600 s at 10 ms 50..310. So the rich set flies at most
//! [`RICH_SET_MAX_DURATION_S`] with steps of at most [`RICH_SET_MAX_STEP_S`] (a 60 s, 2.5 ms run
//! leaks ≲ 1e-4 by the scaling above, far below the threshold), while on the default centrifuge its 30 s already
//! observe every other direction with μ ≳ 3e2. (The same leak lets a long covariance run at
//! 10 ms "observe" the common rotation a little and go below the floor: an artifact of the
//! step, not information: 1e-2 of the floor's headroom at 600 s and 2.5 ms, ~2e-6 of the floor at
//! 1.25 ms, the step `tests/it/xval_floor.rs` flies its long run at.)
//!
//! **Floor.** With `N` a basis of the unobservable subspace and `O` one of the observable
//! directions (`O N = 0`), exact knowledge of `O x` leaves
//! `P_cond = P₀ − P₀Oᵀ(OP₀Oᵀ)⁻¹OP₀ = N (Nᵀ P₀⁻¹ N)⁻¹ Nᵀ`
//! (the Gaussian conditional; the two forms agree because `P₀⁻¹ N` spans the P₀-orthogonal
//! complement of Oᵀ's range). The floor of a mission is its index on it, `Σ_k λ_kᵀ P_cond,ii λ_k`
//! over the instrument block (MODEL.md "Mission and covector", thesis §6.2): what a perfect
//! calibration of everything observable would leave. Any schedule whose information has no
//! component in the null space has a final instrument covariance `P_N,ii ⪰ P_cond,ii` (it
//! learns functions of `O x` only, and less than all of them; the navigation block of P_N is
//! that of the errors at t_N, not t₀), so its index is at least the floor; with process noise
//! it is larger still.
//!
//! **What the floor is not.** It is the floor of the *union* of the set: a class's maneuver
//! is one maneuver. For the flown class every random history alone already leaves only the
//! common rotation, so the floor is approached by one long maneuver (the test). With
//! reorientations the set's jumps about x, y and z together observe everything (floor 0), but
//! one ideal jump about an axis leaves the common rotation about that axis unobservable: a
//! class of *one* reorientation has a positive floor that depends on the jump's axis (about a
//! platform axis, on the default centrifuge: x 2098 m², y 1747 m², z 1059 m²; the
//! `xval_one_jump_…` test prints them), which this module does not compute; 0 is a valid but
//! loose bound for it. Two jumps about different axes presumably leave nothing (what the union
//! says; no single two-jump maneuver is checked: [`RateHistory`] carries one).

use crate::analysis::{readable_basis, Combination, InformationAccumulator, InformationObserver};
use crate::filter::{prior_covariance, run_calibration, FilterConfig, FilterError, System};
use crate::maneuver::{AttitudeProfile, BaseballStitch, RateHistory, Reorientation, SwitchKind};
use crate::mission::MissCovectors;
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};

/// A direction whose normalized information, summed over the rich set, is at most this many
/// times the number of its maneuvers counts as unobservable (module doc, "Threshold").
pub const NULL_RELATIVE_INFORMATION: f64 = 1e-2;

/// The rich set flies at most this long (s), whatever the calibration's length (see the
/// module doc, "Length and step").
pub const RICH_SET_MAX_DURATION_S: f64 = 60.0;

/// ... and with integration steps of at most this (s).
pub const RICH_SET_MAX_STEP_S: f64 = 0.0025;

/// A class of maneuvers on the fixture, and the rich set that stands for it.
#[derive(Debug, Clone, PartialEq)]
pub struct ManeuverClass {
    /// At most this many ideal reorientations (0: flown motion only).
    pub reorientations: usize,
    /// Body-rate bound per axis (rad/s).
    pub rate_limit_rad_s: f64,
    /// Seeded random rate histories in the rich set.
    pub random_histories: usize,
    /// Time between the random histories' knots (s).
    pub knot_interval_s: f64,
    /// Seed of the random histories.
    pub seed: u64,
}

impl ManeuverClass {
    /// Flown motion only, within ±0.8 rad/s (the thesis's slew bound), six random histories.
    pub fn flown() -> Self {
        Self {
            reorientations: 0,
            rate_limit_rad_s: 0.8,
            random_histories: 6,
            knot_interval_s: 1.0,
            seed: 13,
        }
    }

    /// Up to `n` ideal reorientations, otherwise as [`ManeuverClass::flown`].
    pub fn with_reorientations(n: usize) -> Self {
        Self {
            reorientations: n,
            ..Self::flown()
        }
    }

    fn validate(&self) -> Result<(), FloorError> {
        let bad = |what: &str, v: f64| FloorError::Class(format!("{what} = {v}"));
        if !(self.rate_limit_rad_s.is_finite() && self.rate_limit_rad_s > 0.0) {
            return Err(bad(
                "rate_limit_rad_s must be positive and finite, got",
                self.rate_limit_rad_s,
            ));
        }
        if !(self.knot_interval_s.is_finite() && self.knot_interval_s > 0.0) {
            return Err(bad(
                "knot_interval_s must be positive and finite, got",
                self.knot_interval_s,
            ));
        }
        if self.random_histories == 0 {
            return Err(FloorError::Class(
                "random_histories must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// Why a floor could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FloorError {
    #[error("invalid maneuver class: {0}")]
    Class(String),
    #[error("invalid filter configuration: duration_s = {duration_s} s, step_s = {step_s} s")]
    Config { duration_s: f64, step_s: f64 },
    #[error("covariance run of the rich set's maneuver `{name}` failed: {source}")]
    Filter {
        name: String,
        #[source]
        source: FilterError,
    },
    #[error("the prior covariance is not positive definite")]
    Prior,
}

/// One maneuver of the rich set.
pub struct RichManeuver {
    pub name: String,
    pub profile: Box<dyn AttitudeProfile>,
}

/// The rich set of maneuvers of `class` for calibrations of `duration_s` (see the module doc),
/// all starting in the site's axes at rest.
pub fn rich_set(
    system: &System,
    duration_s: f64,
    class: &ManeuverClass,
) -> Result<Vec<RichManeuver>, FloorError> {
    class.validate()?;
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(FloorError::Config {
            duration_s,
            step_s: f64::NAN,
        });
    }
    let c0 = system.fixture.c_site_to_i();
    let limit = class.rate_limit_rad_s;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(class.seed);
    // Knot rates drawn once, reused with each reorientation (the same motions, jumped).
    let knots: Vec<Vec<(f64, Vector3<f64>)>> = (0..class.random_histories)
        .map(|_| {
            let n = (duration_s / class.knot_interval_s).ceil() as usize;
            (1..=n)
                .map(|k| {
                    let t = (k as f64 * class.knot_interval_s).min(duration_s);
                    let w = Vector3::from_fn(|_, _| rng.gen_range(-limit..=limit));
                    (t, w)
                })
                .collect()
        })
        .collect();
    let history = |rows: &[(f64, Vector3<f64>)], reorient: Option<Reorientation>| {
        let mut h = RateHistory::new(0.0, c0, Vector3::zeros(), reorient);
        for &(t, w) in rows {
            h.ramp_to(t, w);
        }
        h.hold();
        h
    };
    let mut set = vec![RichManeuver {
        name: format!("baseball_stitch(ω = {} rad/s)", limit / 2.0),
        profile: Box::new(BaseballStitch {
            c0_p_to_i: c0,
            rate_rad_s: limit / 2.0,
        }),
    }];
    for (i, rows) in knots.iter().enumerate() {
        set.push(RichManeuver {
            name: format!("random_{i}"),
            profile: Box::new(history(rows, None)),
        });
    }
    if class.reorientations > 0 {
        for (axis, e) in ["x", "y", "z"]
            .iter()
            .zip([Vector3::x(), Vector3::y(), Vector3::z()])
        {
            for (i, rows) in knots.iter().enumerate() {
                let r = Reorientation {
                    t_s: duration_s / 2.0,
                    rotation_p: e * std::f64::consts::FRAC_PI_2,
                    kind: SwitchKind::Ideal,
                    turn_s: 0.0,
                };
                set.push(RichManeuver {
                    name: format!("random_{i}+ideal_90deg_{axis}"),
                    profile: Box::new(history(rows, Some(r))),
                });
            }
        }
    }
    Ok(set)
}

/// What none of a class's rich set observes.
#[derive(Debug, Clone, PartialEq)]
pub struct NullSpace {
    /// Orthonormal basis (columns) in prior-normalized coordinates `z = D⁻¹x`.
    pub basis_normalized: DMatrix<f64>,
    /// A readable basis of the same span, in physical units of each state.
    pub combinations: Vec<Combination>,
    /// Eigenvalues of the summed normalized information `DJD`, largest first.
    pub normalized_spectrum: Vec<f64>,
    /// The threshold applied to the spectrum ([`NULL_RELATIVE_INFORMATION`] × maneuvers).
    pub threshold: f64,
    /// The largest normalized information counted unobservable and the smallest counted
    /// observed: the margin on either side of the threshold (`None` where there is none).
    pub largest_null_information: Option<f64>,
    pub smallest_observed_information: Option<f64>,
    /// The rich set's maneuvers, in the order accumulated.
    pub maneuvers: Vec<String>,
    /// `D`, the prior 1σ of every state.
    pub prior_sigma: DVector<f64>,
}

impl NullSpace {
    pub fn dim(&self) -> usize {
        self.basis_normalized.ncols()
    }

    /// The basis in physical units, `N = D Z` (columns).
    pub fn basis_physical(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&self.prior_sigma) * &self.basis_normalized
    }

    /// The fraction of the physical direction `v` (prior-normalized) in the null space.
    pub fn unobservable_fraction(&self, v: &DVector<f64>) -> f64 {
        let z = v.component_div(&self.prior_sigma);
        let norm = z.norm();
        if norm == 0.0 || self.dim() == 0 {
            return 0.0;
        }
        (self.basis_normalized.transpose() * &z).norm() / norm
    }
}

/// The unobservable subspace of `class` on `system` for calibrations of `config`: the null
/// space of the summed prior-free information of the class's [`rich_set`].
pub fn unobservable_subspace(
    system: &System,
    config: &FilterConfig,
    class: &ManeuverClass,
) -> Result<NullSpace, FloorError> {
    if !(config.duration_s.is_finite()
        && config.duration_s > 0.0
        && config.step_s.is_finite()
        && config.step_s > 0.0)
    {
        return Err(FloorError::Config {
            duration_s: config.duration_s,
            step_s: config.step_s,
        });
    }
    let rich = FilterConfig {
        duration_s: config.duration_s.min(RICH_SET_MAX_DURATION_S),
        step_s: config.step_s.min(RICH_SET_MAX_STEP_S),
        consider_attitude_e: None,
    };
    let set = rich_set(system, rich.duration_s, class)?;
    let scale = system.model.prior_sigma();
    let p0 = prior_covariance(system);
    let mut acc = InformationAccumulator::new(scale.clone());
    for m in &set {
        let mut obs = InformationObserver::continuing(acc);
        run_calibration(system, m.profile.as_ref(), &rich, p0.clone(), &mut obs).map_err(
            |source| FloorError::Filter {
                name: m.name.clone(),
                source,
            },
        )?;
        acc = obs.into_accumulator();
    }
    let threshold = NULL_RELATIVE_INFORMATION * set.len() as f64;
    let r = acc.normalized_factor();
    let n = r.ncols();
    let svd = r.clone().svd(false, true);
    let v_t = svd.v_t.ok_or(FloorError::Prior)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let mu = |k: usize| svd.singular_values[k].powi(2);
    let null: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&k| mu(k) <= threshold)
        .collect();
    let z = DMatrix::from_fn(n, null.len(), |i, c| v_t[(null[c], i)]);
    let names = system.model.layout().state_names();
    let combinations = if null.is_empty() {
        Vec::new()
    } else {
        readable_basis(&z, &scale, &names)
            .into_iter()
            .map(|terms| {
                // μ along the combination: |Rᶠ ẑ|² for its unit normalized direction.
                let mut v = DVector::zeros(n);
                for (name, c) in &terms {
                    if let Some(i) = names.iter().position(|s| s == name) {
                        v[i] = c / scale[i];
                    }
                }
                // μ along its projection onto the null space (the readable form drops
                // coefficients below a thousandth, which would pick up the large μ of the
                // observed directions they belong to).
                let p = &z * (z.transpose() * &v);
                let information = (r * &p).norm_squared() / p.norm_squared().max(f64::MIN_POSITIVE);
                Combination {
                    terms,
                    normalized_information: information,
                }
            })
            .collect()
    };
    let mut observed = order.iter().copied().filter(|&k| mu(k) > threshold);
    Ok(NullSpace {
        basis_normalized: z,
        combinations,
        normalized_spectrum: order.iter().map(|&k| mu(k)).collect(),
        largest_null_information: null.first().map(|&k| mu(k)),
        smallest_observed_information: observed.next_back().map(mu),
        threshold,
        maneuvers: set.into_iter().map(|m| m.name).collect(),
        prior_sigma: scale,
    })
}

/// `P_cond = N (Nᵀ P₀⁻¹ N)⁻¹ Nᵀ` for the null basis `N = D Z` (`z_normalized` = Z, columns,
/// D = `prior_sigma`): the prior conditioned on exact knowledge of every observable
/// combination. Computed in normalized coordinates
/// (`P̃₀ = D⁻¹P₀D⁻¹`, well conditioned where P₀ spans twenty decades):
/// `P_cond = D Z (Zᵀ P̃₀⁻¹ Z)⁻¹ Zᵀ D`. Zero for an empty null space.
pub fn conditioned_covariance(
    p0: &DMatrix<f64>,
    prior_sigma: &DVector<f64>,
    z_normalized: &DMatrix<f64>,
) -> Result<DMatrix<f64>, FloorError> {
    let n = p0.nrows();
    if p0.ncols() != n || prior_sigma.len() != n || z_normalized.nrows() != n {
        return Err(FloorError::Prior);
    }
    if z_normalized.ncols() == 0 {
        return Ok(DMatrix::zeros(n, n));
    }
    let d_inv = DMatrix::from_diagonal(&prior_sigma.map(|s| 1.0 / s));
    let p_tilde = &d_inv * p0 * &d_inv;
    let chol = p_tilde.cholesky().ok_or(FloorError::Prior)?;
    let m = z_normalized.transpose() * chol.solve(z_normalized);
    let m_chol = m.cholesky().ok_or(FloorError::Prior)?;
    let dz = DMatrix::from_diagonal(prior_sigma) * z_normalized;
    let p = &dz * m_chol.solve(&dz.transpose());
    Ok((&p + p.transpose()) * 0.5)
}

/// The floor of a class: per covector set, the index a perfect calibration of everything the
/// class observes would leave, and what it cannot observe.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// `Σ_k λ_kᵀ P_cond,ii λ_k` (m²) per covector set, in the order given.
    pub index_m2: Vec<f64>,
    /// The conditioned covariance `P_cond` (full state).
    pub p_conditioned: DMatrix<f64>,
    /// The unobservable subspace it is conditioned to.
    pub null_space: NullSpace,
}

/// The floor of `class` on `system` for calibrations of `config`, for every covector set
/// (mission and form) in `covectors` (see the module doc).
pub fn floor_index_m2(
    system: &System,
    config: &FilterConfig,
    covectors: &[&MissCovectors],
    class: &ManeuverClass,
) -> Result<Floor, FloorError> {
    let null_space = unobservable_subspace(system, config, class)?;
    let p_conditioned = conditioned_covariance(
        &prior_covariance(system),
        &null_space.prior_sigma,
        &null_space.basis_normalized,
    )?;
    let index_m2 = covectors
        .iter()
        .map(|c| c.index_m2(&system.model, &p_conditioned))
        .collect();
    Ok(Floor {
        index_m2,
        p_conditioned,
        null_space,
    })
}
