//! The classical fourth-order Runge–Kutta step, the one integrator of the truth navigator,
//! the estimator's strapdown, the mission's flight and the covector adjoint.
//!
//! For `y' = f(t, y)` over one step of length h from `t`:
//! `k1 = f(t, y)`, `k2 = f(t + h/2, y + h/2 k1)`, `k3 = f(t + h/2, y + h/2 k2)`,
//! `k4 = f(t + h, y + h k3)`, `y(t + h) ≈ y + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
//! The derivative is told which of the four [`Rk4Stage`]s it is evaluated at rather than a
//! time, so that a caller whose inputs are sampled (readings at the start, middle and end of
//! the step, an attitude known only there) picks them by stage.

use std::ops::{Add, Mul};

/// Where in the step a derivative is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rk4Stage {
    /// `k1`, at `t`.
    Start,
    /// `k2`, at `t + h/2`, from `y + h/2 k1`.
    FirstMid,
    /// `k3`, at `t + h/2`, from `y + h/2 k2`.
    SecondMid,
    /// `k4`, at `t + h`, from `y + h k3`.
    End,
}

impl Rk4Stage {
    /// The stage's time as a fraction of the step: 0, ½, ½ or 1.
    pub fn fraction(self) -> f64 {
        match self {
            Rk4Stage::Start => 0.0,
            Rk4Stage::FirstMid | Rk4Stage::SecondMid => 0.5,
            Rk4Stage::End => 1.0,
        }
    }
}

/// One classical RK4 step of length `h` from `y0`, with the derivative `f(stage, y)`.
/// Always inlined, so that the derivative is compiled into the caller's loop as when each
/// engine wrote the step out itself.
#[inline(always)]
pub fn rk4_step<Y>(y0: &Y, h: f64, mut f: impl FnMut(Rk4Stage, &Y) -> Y) -> Y
where
    Y: Clone + Add<Output = Y> + Mul<f64, Output = Y>,
{
    let k1 = f(Rk4Stage::Start, y0);
    let k2 = f(Rk4Stage::FirstMid, &(y0.clone() + k1.clone() * (h / 2.0)));
    let k3 = f(Rk4Stage::SecondMid, &(y0.clone() + k2.clone() * (h / 2.0)));
    let k4 = f(Rk4Stage::End, &(y0.clone() + k3.clone() * h));
    y0.clone() + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `y' = y`: one step is the degree-4 Taylor polynomial of `e^h`, exactly.
    #[test]
    fn xval_rk4_step_is_the_fourth_order_taylor_polynomial() {
        for h in [0.1, 0.5, 1.0] {
            let got = rk4_step(&1.0_f64, h, |_, y| *y);
            let want = 1.0 + h + h * h / 2.0 + h.powi(3) / 6.0 + h.powi(4) / 24.0;
            assert!((got - want).abs() < 1e-15, "{h}: {got} vs {want}");
        }
    }

    /// `y' = t³` from 0: RK4 integrates a cubic in t exactly (Simpson's rule).
    #[test]
    fn xval_rk4_step_integrates_a_cubic_in_time_exactly() {
        let h = 0.7;
        let got = rk4_step(&0.0_f64, h, |s, _| (s.fraction() * h).powi(3));
        assert!((got - h.powi(4) / 4.0).abs() < 1e-15);
    }
}
