//! The covariance steps of the estimator's passes ([`super`], "Filter"): the sample intervals
//! of the strapdown gathered into one step of at most `calibration.step_s`
//! ([`CovarianceWindow`]), propagated with the kinematics at the middle of its span (thesis
//! eq. 2.6–2.10 through [`CovarianceLoop::step`]).

use super::strapdown::{Compensation, StepPoint, StepResult};
use crate::filter::{CovarianceLoop, System};

/// The sample intervals gathered into one covariance step ([`EstimateOptions::covariance_step_s`]):
/// their span, and the midpoint and end of each, so that the step's kinematics are those at
/// the middle of its span (an odd count: the middle interval's midpoint; an even count: the
/// end of the interval before the middle).
pub(super) struct CovarianceWindow {
    max_s: f64,
    a: f64,
    b: f64,
    points: Vec<(StepPoint, StepPoint)>,
}

impl CovarianceWindow {
    pub(super) fn new(max_s: f64) -> Self {
        Self {
            max_s,
            a: 0.0,
            b: 0.0,
            points: Vec::new(),
        }
    }

    /// Add the strapdown step `[a, b]`.
    pub(super) fn push(&mut self, a: f64, b: f64, step: &StepResult) {
        if self.points.is_empty() {
            self.a = a;
        }
        self.b = b;
        self.points.push((step.mid, step.end));
    }

    /// Whether another interval of the length of the last would exceed the longest step.
    pub(super) fn full(&self) -> bool {
        let n = self.points.len() as f64;
        let span = self.b - self.a;
        span * (n + 1.0) / n > self.max_s * (1.0 + 1e-9)
    }

    /// Propagate the covariance over the gathered intervals as one step (nothing if none).
    pub(super) fn flush(
        &mut self,
        system: &System,
        comp: &Compensation<'_>,
        run: &mut CovarianceLoop,
    ) {
        let n = self.points.len();
        if n == 0 {
            return;
        }
        let point = if n % 2 == 1 {
            &self.points[n / 2].0
        } else {
            &self.points[n / 2 - 1].1
        };
        run.step(system, &point.kinematics(comp), self.b - self.a);
        self.points.clear();
    }
}
