//! Roots of a scalar function in a bracket: Brent's method (inverse quadratic interpolation and
//! secant steps, falling back to bisection), argmin's `BrentRoot`.
//!
//! [`find_root`] is the one root finder of the library. Its users: the events of the flight
//! (burnout and impact, on the length of an RK4 step, to full precision), the launch elevation for a
//! ground range (to `mission.range_tolerance_m` in range) and the CEP (`P(r) = ½`, to full
//! precision). It stops at the first point evaluated with `|f| ≤ f_tol` (argmin's target cost
//! on `|f|`; an end of the bracket that meets it is returned at once), or when the bracket is
//! shorter than `x_tol + 4ε|x|` (`BrentRoot`'s own test), at the end of the final bracket with
//! the smaller `|f|`. The function may fail (a flight that cannot be flown): the search stops at
//! the first error and returns it. The values at the bracket's ends are passed in, and not
//! evaluated again.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentRoot;
use std::cell::RefCell;

/// When [`find_root`] stops: at `|f| ≤ f` or once the bracket is shorter than `x` (plus four
/// ulp of the point); `x = 0` and `f = 0` ask for full precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootTolerance {
    pub x: f64,
    pub f: f64,
}

/// Why [`find_root`] found no root.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RootError<E> {
    /// `f` has the same sign at both ends of the bracket.
    #[error("no sign change in [{a}, {b}]: f = {fa:e} and {fb:e}")]
    NotBracketed { a: f64, b: f64, fa: f64, fb: f64 },
    /// The function failed at a point of the search.
    #[error(transparent)]
    Function(E),
}

/// A root in a bracket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    /// Where the search stopped (module doc).
    pub x: f64,
    /// `f(x)`.
    pub f: f64,
    /// Evaluations of `f` (the bracket's ends not counted).
    pub evaluations: usize,
}

/// The function of a search for argmin: known values at the bracket's ends; what argmin does
/// not keep (the first error, the signed values, the count) is kept in the caller's
/// [`Record`].
struct Bracketed<'r, F, E> {
    f: RefCell<F>,
    ends: [(f64, f64); 2],
    record: &'r RefCell<Record<E>>,
}

struct Record<E> {
    error: Option<E>,
    /// `(x, f(x))` of every evaluation, the bracket's ends first.
    values: Vec<(f64, f64)>,
}

impl<F: FnMut(f64) -> Result<f64, E>, E> CostFunction for Bracketed<'_, F, E> {
    type Param = f64;
    type Output = f64;

    fn cost(&self, x: &f64) -> Result<f64, argmin::core::Error> {
        let known = self.ends.iter().find(|e| e.0.to_bits() == x.to_bits());
        let value = match known {
            Some(&(_, fx)) => fx,
            None => {
                let value = (self.f.borrow_mut())(*x);
                let mut record = self.record.borrow_mut();
                match value {
                    Ok(v) => {
                        record.values.push((*x, v));
                        v
                    }
                    Err(e) => {
                        record.error = Some(e);
                        return Err(argmin::core::Error::msg("the function failed"));
                    }
                }
            }
        };
        Ok(value)
    }
}

/// A root of `f` in the bracket `[a, b]`, given as `(x, f(x))` at both ends with `f` of
/// opposite signs (or zero), by Brent's method; see the module doc for when it stops.
pub fn find_root<E>(
    f: impl FnMut(f64) -> Result<f64, E>,
    a: (f64, f64),
    b: (f64, f64),
    tol: RootTolerance,
) -> Result<Root, RootError<E>> {
    if a.1 * b.1 > 0.0 || a.1.is_nan() || b.1.is_nan() {
        return Err(RootError::NotBracketed {
            a: a.0,
            b: b.0,
            fa: a.1,
            fb: b.1,
        });
    }
    for end in [a, b] {
        if end.1.abs() <= tol.f {
            return Ok(Root {
                x: end.0,
                f: end.1,
                evaluations: 0,
            });
        }
    }
    let record = RefCell::new(Record {
        error: None,
        values: vec![a, b],
    });
    let problem = Bracketed {
        f: RefCell::new(f),
        ends: [a, b],
        record: &record,
    };
    let run = Executor::new(problem, BrentRoot::new(a.0, b.0, tol.x.max(0.0)))
        .configure(|state| state.max_iters(200).target_cost(tol.f))
        .run()
        .map(|result| *result.state.get_param().expect("BrentRoot sets its point"));
    let record = record.into_inner();
    match (run, record.error) {
        (_, Some(e)) => Err(RootError::Function(e)),
        (Ok(x), None) => {
            let f = record
                .values
                .iter()
                .find(|v| v.0.to_bits() == x.to_bits())
                .expect("an evaluated point")
                .1;
            Ok(Root {
                x,
                f,
                evaluations: record.values.len() - 2,
            })
        }
        // BrentRoot's other errors are a wrong sign and a negative tolerance, excluded above.
        (Err(e), None) => unreachable!("BrentRoot on a checked bracket: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::convert::Infallible;

    fn ok(f: impl Fn(f64) -> f64) -> impl FnMut(f64) -> Result<f64, Infallible> {
        move |x| Ok(f(x))
    }

    #[test]
    fn xval_roots_to_full_precision_and_to_a_tolerance_on_f() {
        let g = |x: f64| x * x - 2.0;
        let full = RootTolerance { x: 0.0, f: 0.0 };
        let r = find_root(ok(g), (0.0, g(0.0)), (2.0, g(2.0)), full).unwrap();
        assert!((r.x - 2f64.sqrt()).abs() <= 2.0 * f64::EPSILON, "{r:?}");
        assert!(r.evaluations < 15, "{r:?}");
        // Stopping on |f| ≤ f_tol: the point returned satisfies it, with fewer evaluations.
        let loose = RootTolerance { x: 0.0, f: 1e-3 };
        let s = find_root(ok(g), (2.0, g(2.0)), (0.0, g(0.0)), loose).unwrap();
        assert!(s.f.abs() <= 1e-3 && s.f == g(s.x), "{s:?}");
        assert!(s.evaluations < r.evaluations);
        // Stopping on the bracket: within x_tol of the root.
        let on_x = RootTolerance { x: 1e-6, f: 0.0 };
        let t = find_root(ok(g), (0.0, g(0.0)), (2.0, g(2.0)), on_x).unwrap();
        assert!((t.x - 2f64.sqrt()).abs() <= 1e-6, "{t:?}");
    }

    #[test]
    fn a_root_at_an_end_costs_nothing_and_a_bad_bracket_is_refused() {
        let g = |x: f64| x - 1.0;
        let tol = RootTolerance { x: 0.0, f: 0.0 };
        let r = find_root(ok(g), (1.0, 0.0), (3.0, 2.0), tol).unwrap();
        assert_eq!((r.x, r.f), (1.0, 0.0));
        assert!(matches!(
            find_root(ok(g), (2.0, 1.0), (3.0, 2.0), tol),
            Err(RootError::NotBracketed { .. })
        ));
    }

    /// A step function (the bisection fallback) and a flat-then-steep one (the interpolation
    /// steps rejected) still converge to the sign change.
    #[test]
    fn xval_hard_functions_converge_within_the_bracket_tolerance() {
        let tol = RootTolerance { x: 1e-12, f: 0.0 };
        let step = |x: f64| if x < 0.3 { -1.0 } else { 1.0 };
        let r = find_root(ok(step), (0.0, -1.0), (1.0, 1.0), tol).unwrap();
        assert!((r.x - 0.3).abs() <= 2e-12, "{r:?}");
        let steep = |x: f64| (x - 0.7).powi(9) * 1e6;
        let r = find_root(ok(steep), (0.0, steep(0.0)), (1.0, steep(1.0)), tol).unwrap();
        assert!((r.x - 0.7).abs() <= 1e-10, "{r:?}");
        assert!(r.evaluations < 200);
    }

    #[test]
    fn the_first_error_of_the_function_is_returned() {
        let mut calls = 0;
        let f = |x: f64| {
            calls += 1;
            if calls == 1 {
                Err(format!("failed at {x}"))
            } else {
                Ok(x - 0.5)
            }
        };
        let tol = RootTolerance { x: 0.0, f: 0.0 };
        match find_root(f, (0.0, -0.5), (1.0, 0.5), tol) {
            Err(RootError::Function(e)) => assert!(e.starts_with("failed at"), "{e}"),
            other => panic!("{other:?}"),
        }
    }
}
