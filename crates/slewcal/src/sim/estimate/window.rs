//! The covariance steps of the estimator's passes ([`super`], "Filter"): the sample intervals
//! of the strapdown gathered into one step of at most `calibration.step_s`
//! ([`CovarianceWindow`]), propagated with the kinematics at the middle of its span and the
//! span's mean inputs (thesis eq. 2.6–2.10 through [`CovarianceLoop::step`]).

use super::strapdown::{Compensation, StepPoint, StepResult};
use crate::filter::{CovarianceLoop, System};
use crate::model::instrument::SensorInput;
use nalgebra::Vector3;

/// An interval in which the platform is known to be at rest, with the mean raw reading over
/// its samples: F's instrument columns `S(u)` there read that mean, compensated, rather than
/// each step's. The error a term makes is its coefficient times the *true* input, and at rest
/// the true input is constant: a step's mean reading holds the sensor's white noise (a MEMS
/// accelerometer's 0.1 m/s/√h is 5e-3 m/s² over 0.1 s), which times a scale-factor error of
/// percent the filter would read as information about that error (a second-order term of
/// the noise it treats as first-order signal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestReading {
    pub start_s: f64,
    pub end_s: f64,
    /// The mean reading over the interval's samples (rates: ω in rad/s, f in m/s²), raw.
    pub raw_mean: SensorInput,
}

/// The sample intervals gathered into one covariance step ([`EstimateOptions::covariance_step_s`]):
/// their span, and the midpoint and end of each, so that the step's kinematics are those at
/// the middle of its span (an odd count: the middle interval's midpoint; an even count: the
/// end of the interval before the middle) with the inputs (ω, f, ω̇) the span's mean.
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

    /// Propagate the covariance over the gathered intervals as one step (nothing if none),
    /// inside a rest of `rests` (disjoint, in time order) with its mean input.
    pub(super) fn flush(
        &mut self,
        system: &System,
        comp: &Compensation<'_>,
        rests: &[RestReading],
        run: &mut CovarianceLoop,
    ) {
        let n = self.points.len();
        if n == 0 {
            return;
        }
        // The rest holding the whole step, if any (`rests` in time order: the last to start by
        // the step's start).
        let rest = rests[..rests.partition_point(|r| r.start_s <= self.a + 1e-9)]
            .last()
            .filter(|r| self.b <= r.end_s + 1e-9);
        let mut point = if n % 2 == 1 {
            self.points[n / 2].0
        } else {
            self.points[n / 2 - 1].1
        };
        // The inputs as the span's mean (each interval's midpoint reading weighted by its
        // length, `h = 2 (t_end − t_mid)`): F is linear in them, so Φ ≈ I + F̄ T reads their
        // integral over the step, as one step per interval would, rather than one sample
        // standing for the whole span. (A MEMS gyro's white noise, 0.3 °/√h, is 9e-4 rad/s in
        // a sample at 100 Hz, ten times the Earth rate: one sample taken for the rate of a
        // 0.1 s step made the gyro terms look observed at rest, NEES 1155 over 21 states on a
        // hand-held record filtered about its truth, 20.5 with the mean.)
        if n > 1 {
            let mut sum = SensorInput::new(Vector3::zeros(), Vector3::zeros());
            for (mid, end) in &self.points {
                let h = 2.0 * (end.t_s - mid.t_s);
                sum.omega_ip_p += mid.input.omega_ip_p * h;
                sum.f_p += mid.input.f_p * h;
                sum.omega_dot_ip_p += mid.input.omega_dot_ip_p * h;
            }
            let span = self.b - self.a;
            point.input = SensorInput {
                omega_ip_p: sum.omega_ip_p / span,
                f_p: sum.f_p / span,
                omega_dot_ip_p: sum.omega_dot_ip_p / span,
            };
        }
        let mut kinematics = point.kinematics(comp);
        if let Some(r) = rest {
            // At rest the instrument columns read the rest's mean input (see RestReading).
            kinematics.input = comp.apply(&r.raw_mean);
            kinematics.input_error_map = comp.input_error_map(&kinematics.input);
        }
        run.step(system, &kinematics, self.b - self.a);
        self.points.clear();
    }
}
