//! Cross-validation of the discrete step transition `System::step_transition` (MODEL.md
//! "Linearized error dynamics", thesis eq. 2.13) against the matrix exponential of the dense
//! 33×33 `F Δt`, and of a composed fix interval (`NavTransition::compose_after`) against the
//! product of the per-step exponentials.
//!
//! The reference side uses only the analytic F (`System::f_nn`, `System::f_ni_into`, itself
//! checked against a numerical Jacobian in `xval_jacobian.rs`), assembled here into the dense
//! `F = [[F_nn, F_ni], [0, 0]]`, and nalgebra's `DMatrix::exp` (scaling and squaring with a
//! Padé approximant). None of the library's Φ, composition or block code is used on that side,
//! so a blockwise implementation of Φ that drops, doubles or misplaces any product of F blocks
//! is caught.
//!
//! # Tolerance
//!
//! With `A = F Δt`, the step transition is the second-order series `Φ₂ = I + A + A²/2`
//! (evaluated at the step's midpoint kinematics, which is exactly the F passed to both sides),
//! so `Φ₂ − exp(A) = −Σ_{k≥3} A^k/k!`. Entrywise, `|A B| ≤ |A| |B|` (|·| the entrywise absolute
//! value), hence the rigorous entrywise bound
//!
//! `|Φ₂ − exp(A)| ≤ T₃ := Σ_{k≥3} |A|^k / k!`,
//!
//! computed here for every tested step (entrywise bounds keep the mixed units of the state
//! honest: entry (i, j) of every term has the units of Φ_ij). Its size, for the default
//! centrifuge (arm 10 m at 2.6 rad/s, |f| ≈ 68 m/s²) and Δt = 0.01 s: the largest entries of A
//! are `|[f×]| Δt ≈ 0.68` (velocity ← attitude) and `|C S(f^P)| Δt ≈ 0.68` (velocity ←
//! accelerometer scale factor / misalignment), the position ← velocity `Δt = 0.01`, and gyro
//! terms `|S(ω)| Δt ≲ 0.016`, so the largest third-order entries are the chains
//! position ← velocity ← attitude ← gyro, `Δt · 0.68 · 0.016 / 6 ≈ 2e-5` (against a
//! second-order entry `≈ 5e-3` there): the second-order scheme is, by design, good to a few
//! 1e-3 relative in those entries — that is the discretization error of eq. 2.13, not an
//! implementation error. Where no third-order chain exists (e.g. attitude ← accelerometer,
//! the zero structure), T₃ is 0 and Φ must match exp(A) to rounding.
//!
//! On top of T₃ a rounding allowance `ρ · exp(|A|)` with ρ = 1e-13 (≈ 450 ε): `exp(|A|)`
//! bounds, entry by entry, the sum of the magnitudes of all the terms that make up that entry
//! of either side, and both the series and the Padé/squaring evaluation are accurate to a
//! modest multiple of ε of that (observed: well below).
//!
//! The bound is sharp: in entries where every third-order chain has the same sign, the error
//! *is* T₃ and the printed worst ratio is 1 − (rounding allowance)/T₃ there, 1 − O(ρ) where
//! the shortest chain has length 3 (e.g. position ← gyro, `Δt·[f×]·C S(ω)Δt²/6`, where Φ₂ is
//! exactly 0); both sides are computed to ~ε relative, far inside that margin.
//!
//! Sharper checks pin the implementation to *exactly* the second-order series: the residual
//! `Φ₂ − exp(A) + A³/6` must be within the fourth-order tail `T₄ = Σ_{k≥4} |A|^k/k!` (plus
//! rounding); the first-order `I + A` must **violate** the T₃ bound; and so must Φ with any
//! single non-zero 3×3 block of `A²/2` removed (every block product of F that the
//! second-order term contains is seen by the bound — a blockwise Φ cannot drop one).
//!
//! For a composed fix interval `Φ = Π_k Φ₂,k` against `Π_k exp(A_k)`: with `Φ₂,k = E_k + D_k`,
//! `|D_k| ≤ B_k` (the per-step allowance above), the product difference is bounded entrywise by
//! `Π_k (|E_k| + B_k) − Π_k |E_k|`, plus a rounding allowance `ρ · Π_k |E_k|`.
//!
//! Run with `-- --nocapture` for the observed error against the bound.

use nalgebra::DMatrix;
use slewcal::filter::grid::breakpoints;
use slewcal::filter::System;
use slewcal::maneuver::{AttitudeProfile, SwitchKind};
use slewcal::model::dynamics::{Mat9xN, NavTransition, StepWorkspace};
use slewcal::model::kinematics::Kinematics;
use slewcal::numerics::steps_in_span;
use slewcal::scenario::Scenario;

const NAV: usize = 9;
const DT: f64 = 0.01;
/// Rounding allowance relative to `exp(|A|)` (see the module doc).
const RHO: f64 = 1e-13;

struct Case {
    profile: &'static str,
    switches: SwitchKind,
    /// Step start times (s); the step is `[t, t + Δt]`, F taken at its midpoint.
    times: &'static [f64],
}

const CASES: [Case; 4] = [
    Case {
        profile: "stabilized",
        switches: SwitchKind::Ideal,
        times: &[0.0, 3.7, 17.25, 29.99],
    },
    Case {
        profile: "six_position",
        switches: SwitchKind::Ideal,
        times: &[0.0, 5.0, 12.34, 27.5],
    },
    Case {
        // Mid-turn (the turns are [5k, 5k + 1] s), at a turn's start and during a dwell.
        profile: "six_position",
        switches: SwitchKind::Flown,
        times: &[5.0, 5.5, 16.93, 22.2],
    },
    Case {
        profile: "baseball_stitch",
        switches: SwitchKind::Ideal,
        times: &[0.0, 1.96, 7.77, 21.3, 29.99],
    },
];

fn setup(case: &Case) -> (Scenario, System, Box<dyn AttitudeProfile>) {
    let mut scenario = Scenario::default();
    scenario.six_position.switches = case.switches;
    let system = scenario.system().unwrap();
    let profile = scenario
        .profile(case.profile, &system)
        .expect("a default-scenario profile");
    (scenario, system, profile)
}

/// The dense `F = [[F_nn, F_ni], [0, 0]]` at `k`.
fn dense_f(system: &System, k: &Kinematics) -> DMatrix<f64> {
    let n = system.model.layout().dim();
    let mut f_ni = Mat9xN::zeros(n - NAV);
    system.f_ni_into(k, &mut f_ni);
    let mut f = DMatrix::zeros(n, n);
    f.view_mut((0, 0), (NAV, NAV)).copy_from(&system.f_nn(k));
    f.view_mut((0, NAV), (NAV, n - NAV)).copy_from(&f_ni);
    f
}

fn abs(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.map(f64::abs)
}

/// `Σ_{k ≥ from} M^k / k!` for an entrywise non-negative `M`, summed until the next term
/// no longer changes the sum.
fn series_tail(m: &DMatrix<f64>, from: usize) -> DMatrix<f64> {
    let n = m.nrows();
    let mut term = DMatrix::<f64>::identity(n, n); // M^k / k!
    let mut sum = DMatrix::<f64>::zeros(n, n);
    for k in 0..200 {
        if k >= from {
            sum += &term;
        }
        term = &term * m / (k + 1) as f64;
        if k >= from && term.max() <= 1e-17 * sum.max() {
            break;
        }
    }
    sum
}

/// Largest `|x_ij| / bound_ij` (0/0 counts as 0, x/0 as ∞).
fn worst_ratio(x: &DMatrix<f64>, bound: &DMatrix<f64>) -> f64 {
    x.iter()
        .zip(bound.iter())
        .map(|(x, b)| {
            let x = x.abs();
            if x == 0.0 {
                0.0
            } else {
                x / b
            }
        })
        .fold(0.0, f64::max)
}

/// What one step's check found.
struct StepCheck {
    /// The reference exp(A).
    exp: DMatrix<f64>,
    /// The entrywise allowance `T₃ + ρ exp(|A|)`.
    allowance: DMatrix<f64>,
    /// max |Φ − exp(A)| / allowance.
    ratio: f64,
    /// max |Φ − exp(A) + A³/6| / (T₄ + ρ exp(|A|)).
    ratio_third: f64,
    /// max |I + A − exp(A)| / allowance (must exceed 1).
    ratio_first_order: f64,
    /// Non-zero 3×3 blocks of the navigation rows of `A²/2` whose removal from Φ would stay
    /// within the allowance (must be none).
    blind_blocks: Vec<(usize, usize)>,
    /// max |Φ − exp(A)| (absolute, for the printout).
    max_abs: f64,
}

fn check_step(
    system: &System,
    k_mid: &Kinematics,
    dt: f64,
    ws: &mut StepWorkspace,
    step: &mut NavTransition,
) -> StepCheck {
    let n = system.model.layout().dim();
    system.step_transition(k_mid, dt, ws, step);
    let phi = step.dense_phi();
    let a = dense_f(system, k_mid) * dt;
    let exp = a.exp();
    let a_abs = abs(&a);
    let round = series_tail(&a_abs, 0) * RHO;
    let allowance = series_tail(&a_abs, 3) + &round;
    let allowance4 = series_tail(&a_abs, 4) + &round;
    let diff = &phi - &exp;
    let a3 = &a * &a * &a / 6.0;
    let first = DMatrix::identity(n, n) + &a - &exp;
    let second = &a * &a / 2.0;
    let mut blind_blocks = Vec::new();
    for bi in 0..NAV / 3 {
        for bj in 0..n / 3 {
            let block = second.view((3 * bi, 3 * bj), (3, 3));
            if block.amax() == 0.0 {
                continue;
            }
            let mut mutated = diff.clone();
            let mut m = mutated.view_mut((3 * bi, 3 * bj), (3, 3));
            m -= block;
            if worst_ratio(&mutated, &allowance) <= 1.0 {
                blind_blocks.push((bi, bj));
            }
        }
    }
    StepCheck {
        ratio: worst_ratio(&diff, &allowance),
        ratio_third: worst_ratio(&(&diff + a3), &allowance4),
        ratio_first_order: worst_ratio(&first, &allowance),
        blind_blocks,
        max_abs: diff.amax(),
        exp,
        allowance,
    }
}

#[test]
fn xval_step_transition_equals_exp_of_f_dt_to_third_order() {
    for case in &CASES {
        let (_, system, profile) = setup(case);
        let ni = system.model.layout().instrument_dim();
        let mut ws = StepWorkspace::new(ni);
        let mut step = NavTransition::identity(ni);
        for &t in case.times {
            let k = system.kinematics(profile.as_ref(), t + 0.5 * DT);
            let c = check_step(&system, &k, DT, &mut ws, &mut step);
            let label = format!("{} {:?} t = {t} s", case.profile, case.switches);
            eprintln!(
                "{label}: max |Φ − exp(FΔt)| = {:.2e}, worst err/bound = {:.9}, \
                 worst |Φ − exp + A³/6| / T₄-bound = {:.9}, first-order err/bound = {:.1e}",
                c.max_abs, c.ratio, c.ratio_third, c.ratio_first_order
            );
            assert!(
                c.ratio <= 1.0,
                "{label}: Φ differs from exp(FΔt) beyond the third-order bound (×{})",
                c.ratio
            );
            assert!(
                c.ratio_third <= 1.0,
                "{label}: Φ − exp(FΔt) is not −(FΔt)³/6 to fourth order (×{})",
                c.ratio_third
            );
            assert!(
                c.ratio_first_order > 100.0,
                "{label}: the bound cannot tell the second-order series from the first-order one"
            );
            assert!(
                c.blind_blocks.is_empty(),
                "{label}: dropping the A²/2 blocks {:?} (block row, block column) would go unseen",
                c.blind_blocks
            );
            // The noise is MODEL.md's diag(0, q_v² I, q_a² I) Δt.
            let mut q = DMatrix::<f64>::zeros(NAV, NAV);
            for i in 3..6 {
                q[(i, i)] = system.noise.vrw_m_s_sqrt_s.powi(2) * DT;
            }
            for i in 6..9 {
                q[(i, i)] = system.noise.arw_rad_sqrt_s.powi(2) * DT;
            }
            assert_eq!(
                DMatrix::from_column_slice(NAV, NAV, step.q_nn.as_slice()),
                q,
                "{label}: Q"
            );
        }
    }
}

/// The grid steps `(midpoint, h)` of the fix interval that contains `t_s`, exactly as
/// `run_calibration` lays them out.
fn interval_steps(
    scenario: &Scenario,
    system: &System,
    profile: &dyn AttitudeProfile,
    t_s: f64,
) -> Vec<(f64, f64)> {
    let cfg = scenario.filter_config();
    let grid = breakpoints(
        &system.fixture.schedule(cfg.duration_s),
        &profile.events(cfg.duration_s),
        cfg.duration_s,
    );
    let mut t = 0.0;
    let mut steps = Vec::new();
    for bp in &grid {
        let (t_end, is_fix) = (bp.t_s, !bp.measurements.is_empty());
        let k = steps_in_span(t_end - t, cfg.step_s);
        let h = (t_end - t) / k as f64;
        for i in 0..k {
            steps.push((t + (i as f64 + 0.5) * h, h));
        }
        t = t_end;
        if is_fix {
            if t_end > t_s {
                return steps;
            }
            steps.clear();
        }
    }
    steps
}

#[test]
fn xval_composed_interval_equals_product_of_step_exponentials() {
    // Fix intervals (each ≈ 0.403 s, ≈ 41 steps) containing these times; for the flown
    // six-position ones that cross the start / end of a turn (events at 5 s and 6 s).
    // 29.9 s is the tail after the last fix (29.81 s), which the filter propagates at the end.
    let at: [&[f64]; 4] = [&[7.6], &[5.1, 20.0], &[5.1, 6.0], &[0.2, 7.6, 29.9]];
    for (case, times) in CASES.iter().zip(at) {
        let (scenario, system, profile) = setup(case);
        let n = system.model.layout().dim();
        let ni = n - NAV;
        let mut ws = StepWorkspace::new(ni);
        let mut step = NavTransition::identity(ni);
        for &t_s in times {
            let steps = interval_steps(&scenario, &system, profile.as_ref(), t_s);
            // A whole fix interval (≈ 41 steps), or the tail after the last fix.
            assert!(steps.len() >= 10, "{} steps", steps.len());
            let mut composed = NavTransition::identity(ni);
            let mut prod = DMatrix::<f64>::identity(n, n);
            let mut prod_abs = DMatrix::<f64>::identity(n, n);
            let mut prod_upper = DMatrix::<f64>::identity(n, n);
            let mut prod_first = DMatrix::<f64>::identity(n, n);
            for &(tm, h) in &steps {
                let k = system.kinematics(profile.as_ref(), tm);
                let c = check_step(&system, &k, h, &mut ws, &mut step);
                composed.compose_after(&step);
                let e_abs = abs(&c.exp);
                prod_upper = (&e_abs + &c.allowance) * prod_upper;
                prod_abs = &e_abs * prod_abs;
                prod = &c.exp * prod;
                let a = dense_f(&system, &k) * h;
                prod_first = (DMatrix::identity(n, n) + a) * prod_first;
            }
            let phi = composed.dense_phi();
            let bound = &prod_upper - &prod_abs + &prod_abs * RHO;
            let diff = &phi - &prod;
            let ratio = worst_ratio(&diff, &bound);
            let ratio_first = worst_ratio(&(&prod_first - &prod), &bound);
            let label = format!(
                "{} {:?} interval at {t_s} s ({} steps)",
                case.profile,
                case.switches,
                steps.len()
            );
            eprintln!(
                "{label}: max |Φ − Π exp| = {:.2e} (max |Π exp| {:.2e}), worst err/bound = {ratio:.9}, \
                 first-order steps err/bound = {ratio_first:.1e}",
                diff.amax(),
                prod.amax()
            );
            assert!(
                ratio <= 1.0,
                "{label}: composed Φ beyond the bound (×{ratio})"
            );
            assert!(
                ratio_first > 10.0,
                "{label}: the bound cannot tell second-order steps from first-order ones"
            );
            // The composed noise is Σ_k Φ(t, t_k) Q_k Φ(t, t_k)ᵀ on the navigation block:
            // recompute it densely from the per-step transitions.
            let mut q = DMatrix::<f64>::zeros(n, n);
            for &(tm, h) in &steps {
                let k = system.kinematics(profile.as_ref(), tm);
                system.step_transition(&k, h, &mut ws, &mut step);
                let phi_k = step.dense_phi();
                q = &phi_k * q * phi_k.transpose();
                let mut qn = q.view_mut((0, 0), (NAV, NAV));
                qn += DMatrix::from_column_slice(NAV, NAV, step.q_nn.as_slice());
            }
            let q_lib = DMatrix::from_column_slice(NAV, NAV, composed.q_nn.as_slice());
            let q_ref = q.view((0, 0), (NAV, NAV)).into_owned();
            assert!(
                (&q_lib - &q_ref).norm() <= 1e-12 * q_ref.norm(),
                "{label}: composed Q"
            );
        }
    }
}
