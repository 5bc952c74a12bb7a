//! Numerical building blocks shared by the engines, one implementation each:
//!
//! * [`steps_in_span`]: how a span is cut into equal steps;
//! * [`quadrature`]: the Gauss–Legendre rules;
//! * [`roots`]: roots of a scalar function in a bracket (Brent's method, argmin's);
//! * [`minimize`]: golden-section search on an interval (argmin's) and Nelder–Mead on ℝᴺ;
//! * [`ode`]: the classical fourth-order Runge–Kutta step;
//! * [`simd`]: the one AVX2 dispatch of the hand-vectorized kernels.

pub mod minimize;
pub mod ode;
pub mod quadrature;
pub mod roots;
pub mod simd;

pub use minimize::{golden_section_min, nelder_mead, NelderMeadOptions};
pub use ode::{rk4_step, Rk4Stage};
pub use roots::{find_root, Root, RootError, RootTolerance};

pub use quadrature::{
    gauss_legendre, gauss_legendre_nodes, gauss_legendre_rule, gauss_legendre_unit, GAUSS_LEGENDRE,
    MAX_GAUSS_POINTS,
};

/// Number of equal steps, each at most `step_s`, that cover a span of `span_s`.
pub fn steps_in_span(span_s: f64, step_s: f64) -> usize {
    ((span_s / step_s) - 1e-9).ceil().max(1.0) as usize
}
