//! Minima without derivatives: golden-section search on an interval (argmin's
//! `GoldenSectionSearch`) and Nelder–Mead on ℝᴺ (this module's own).
//!
//! * [`golden_section_min`]: the lofted branch's maximum range (`mission::range`). The function
//!   may be `+∞` where it cannot be evaluated (a flight that fails).
//! * [`nelder_mead`]: the §3.3 orientation search over rotation vectors (`design::orient`).
//!   It is not argmin's `NelderMead`, whose only stopping rule is an absolute tolerance on the
//!   standard deviation of the simplex's values: the orientation cost is of order 1e-12 to 1
//!   depending on the scenario, and the design reports how many starts reach the best value
//!   within 1e-7 (relative), so every start must converge in value *relative* to itself and in
//!   its vertices, within an evaluation budget — the rule below, which argmin cannot express.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::goldensectionsearch::GoldenSectionSearch;
use nalgebra::SVector;
use std::cell::RefCell;

/// The function of a golden-section search for argmin.
struct Interval<F>(RefCell<F>);

impl<F: FnMut(f64) -> f64> CostFunction for Interval<F> {
    type Param = f64;
    type Output = f64;

    fn cost(&self, x: &f64) -> Result<f64, argmin::core::Error> {
        Ok((self.0.borrow_mut())(*x))
    }
}

/// The minimum of `f` on `[lo, hi]` by golden-section search from `start` ∈ [lo, hi]: the
/// bracket shrinks by the golden ratio with one evaluation per step until it is shorter than
/// `rel_tol (|x₁| + |x₂|)` (its inner points). Returns the evaluated point of smallest `f` and
/// `f` there. For a unimodal `f` the minimum lies in the final bracket; otherwise it is a local
/// one.
///
/// # Panics
/// Unless `lo < hi`, `start ∈ [lo, hi]` and `rel_tol > 0`.
pub fn golden_section_min(
    f: impl FnMut(f64) -> f64,
    (lo, hi): (f64, f64),
    start: f64,
    rel_tol: f64,
) -> (f64, f64) {
    let solver = GoldenSectionSearch::new(lo, hi)
        .and_then(|s| s.with_tolerance(rel_tol))
        .expect("golden-section search needs lo < hi and rel_tol > 0");
    let result = Executor::new(Interval(RefCell::new(f)), solver)
        .configure(|state| state.param(start).max_iters(500))
        .run()
        .expect("golden-section search: start within [lo, hi], f infallible");
    let x = *result.state.get_best_param().expect("evaluated");
    (x, result.state.get_best_cost())
}

/// Settings of [`nelder_mead`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NelderMeadOptions {
    /// Edge of the initial simplex: `x0` and `x0 + step eᵢ`.
    pub step: f64,
    /// Stop when the simplex's values agree within `f_rel_tol (|f_best| + 1e-300)` …
    pub f_rel_tol: f64,
    /// … and its vertices within `x_tol` (max norm) of the best one …
    pub x_tol: f64,
    /// … or after this many evaluations.
    pub max_evals: usize,
}

/// Nelder–Mead on ℝᴺ (reflection 1, expansion 2, contraction ½, shrink ½; outside contraction
/// when the reflected point beats the worst, inside otherwise): the minimum of `f` from `x0`,
/// as `(x, f(x))` of the best vertex.
pub fn nelder_mead<const N: usize>(
    f: &dyn Fn(&SVector<f64, N>) -> f64,
    x0: SVector<f64, N>,
    opts: &NelderMeadOptions,
) -> (SVector<f64, N>, f64) {
    let mut s: Vec<(SVector<f64, N>, f64)> = (0..=N)
        .map(|i| {
            let mut x = x0;
            if i > 0 {
                x[i - 1] += opts.step;
            }
            (x, f(&x))
        })
        .collect();
    let mut evals = N + 1;
    while evals < opts.max_evals {
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread_f = s[N].1 - s[0].1;
        let spread_x = (1..=N)
            .map(|i| (s[i].0 - s[0].0).amax())
            .fold(0.0, f64::max);
        if spread_f <= opts.f_rel_tol * (s[0].1.abs() + 1e-300) && spread_x <= opts.x_tol {
            break;
        }
        // Centroid of all but the worst vertex.
        let mut c = s[0].0;
        for v in &s[1..N] {
            c += v.0;
        }
        let c = c / N as f64;
        let worst = s[N];
        let xr = c + (c - worst.0);
        let fr = f(&xr);
        evals += 1;
        if fr < s[0].1 {
            let xe = c + 2.0 * (c - worst.0);
            let fe = f(&xe);
            evals += 1;
            s[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr < s[N - 1].1 {
            s[N] = (xr, fr);
            continue;
        }
        let (xc, fc) = if fr < worst.1 {
            let xc = c + 0.5 * (xr - c);
            (xc, f(&xc))
        } else {
            let xc = c + 0.5 * (worst.0 - c);
            (xc, f(&xc))
        };
        evals += 1;
        if fc < fr.min(worst.1) {
            s[N] = (xc, fc);
            continue;
        }
        let best = s[0].0;
        for v in s.iter_mut().skip(1) {
            v.0 = best + 0.5 * (v.0 - best);
            v.1 = f(&v.0);
        }
        evals += N;
    }
    s.sort_by(|a, b| a.1.total_cmp(&b.1));
    s[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn xval_golden_section_finds_a_smooth_minimum_and_skips_failures() {
        let g = |x: f64| (x - 1.3).powi(2) + 2.0;
        let (x, v) = golden_section_min(g, (0.0, 3.0), 0.5, 1e-9);
        assert!((x - 1.3).abs() < 1e-7 && (v - 2.0).abs() < 1e-14, "{x} {v}");
        // A part where f cannot be evaluated (+∞), next to the minimum, as at the end of the
        // lofted branch.
        let h = |x: f64| {
            if x < 1.0 {
                f64::INFINITY
            } else {
                -(x - 0.5).ln()
            }
        };
        let (x, _) = golden_section_min(h, (1.0, 4.0), 4.0, 1e-9);
        assert!((x - 4.0).abs() < 1e-6, "{x}");
        let k = |x: f64| if x > 2.0 { f64::INFINITY } else { -x };
        let (x, v) = golden_section_min(k, (0.0, 3.0), 1.0, 1e-10);
        assert!((x - 2.0).abs() < 1e-8 && v.is_finite(), "{x} {v}");
    }

    #[test]
    fn xval_nelder_mead_reaches_rosenbrock_and_quadratic_minima() {
        let opts = NelderMeadOptions {
            step: 0.3,
            f_rel_tol: 1e-13,
            x_tol: 1e-10,
            max_evals: 4000,
        };
        let rosenbrock =
            |x: &Vector2<f64>| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(&rosenbrock, Vector2::new(-1.2, 1.0), &opts);
        assert!(
            (x - Vector2::new(1.0, 1.0)).amax() < 1e-6 && v < 1e-12,
            "{x} {v}"
        );
        // A minimum of 1 (the relative rule) in an ill-scaled bowl.
        let bowl = |x: &Vector3<f64>| {
            1.0 + (x[0] - 0.1).powi(2) + 1e3 * (x[1] + 0.2).powi(2) + 1e-2 * (x[2] - 0.3).powi(2)
        };
        let (x, v) = nelder_mead(&bowl, Vector3::zeros(), &opts);
        assert!((x - Vector3::new(0.1, -0.2, 0.3)).amax() < 1e-5, "{x}");
        assert!((v - 1.0).abs() < 1e-12, "{v}");
        // The budget bounds the evaluations.
        let count = std::cell::Cell::new(0);
        let counted = |x: &Vector3<f64>| {
            count.set(count.get() + 1);
            bowl(x)
        };
        let few = NelderMeadOptions {
            max_evals: 50,
            ..opts
        };
        nelder_mead(&counted, Vector3::zeros(), &few);
        assert!(count.get() <= 50 + 3, "{}", count.get());
    }
}
