//! The readings of a recording as functions of time (MODEL.md "Recorded data"): each channel
//! is reconstructed by local Lagrange interpolation over [`STENCIL`] neighbouring samples,
//! rates directly, increments through their running sum (the interpolated integral passes
//! through every recorded sum, so each increment is kept exactly and the rate is its
//! derivative). Stencils never cross a break of the profile; see [`super`] for how breaks
//! are served.

use crate::model::instrument::SensorInput;
use crate::sim::recorded::{ImuFormat, ImuRecord};
use nalgebra::Vector3;

/// Samples per interpolation stencil (degree 5 for rates; for increments the running sum is
/// degree 5, so the rate is degree 4).
pub const STENCIL: usize = 6;

/// A (gyro, accelerometer) pair of vectors.
type GyroAccel = (Vector3<f64>, Vector3<f64>);

/// Running sums of the gyro and accelerometer increments at the sample times.
type RunningSums = (Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// The readings of a recording as functions of time.
pub struct Readings<'a> {
    pub(super) imu: &'a ImuRecord,
    /// For increments, the running sums at the sample times (gyro, accel).
    pub(super) sums: Option<RunningSums>,
    /// Times where the readings are not smooth, increasing: segment boundaries.
    pub(super) cuts: Vec<f64>,
    /// The node range `[lo, hi]` a stencil of each segment may use.
    pub(super) segments: Vec<(usize, usize)>,
    /// For increments, per sample interval with one break inside: the constant (gyro, accel)
    /// rate added on it so that the interval's integral is the recorded increment
    /// (`(S_R(c) − S_L(c))/h`, the two sides' extrapolations to the break disagreeing).
    /// Sparse: `(sample interval, rates)`, increasing, for the intervals with a break.
    pub(super) straddle: Vec<(usize, GyroAccel)>,
    /// Whether [`Readings::raw`] also gives ω̇ (the derivative of the interpolated rate).
    pub(super) omega_dot: bool,
}

impl<'a> Readings<'a> {
    /// `breaks`: the times where the readings are not smooth, each with whether a reading
    /// itself jumps there (an ideal switch: f^P; a flown turn's start or end: ω) or only its
    /// smoothness ends (a ramp's kink). A stencil uses the samples of its own segment only; a
    /// sample exactly at a break serves both sides, except a rate sample at a jump, which
    /// holds the value after it.
    pub fn new(imu: &'a ImuRecord, breaks: &[(f64, bool)]) -> Self {
        let t = &imu.times_s;
        let n = t.len();
        let sums = (imu.format == ImuFormat::Increments).then(|| {
            let mut g = vec![Vector3::zeros(); n];
            let mut a = vec![Vector3::zeros(); n];
            for i in 1..n {
                g[i] = g[i - 1] + imu.gyro[i];
                a[i] = a[i - 1] + imu.accel[i];
            }
            (g, a)
        });
        let tol = 1e-6 * (t[n - 1] - t[0]) / (n - 1) as f64;
        let mut br: Vec<(f64, bool)> = breaks
            .iter()
            .copied()
            .filter(|(c, _)| *c > t[0] + tol && *c < t[n - 1] - tol)
            .collect();
        br.sort_by(|a, b| a.0.total_cmp(&b.0));
        br.dedup_by(|x, y| {
            let same = (x.0 - y.0).abs() <= tol;
            if same {
                y.1 |= x.1;
            }
            same
        });
        let mut segments = Vec::with_capacity(br.len() + 1);
        for s in 0..=br.len() {
            let lo = if s == 0 {
                0
            } else {
                t.partition_point(|x| *x < br[s - 1].0 - tol)
            };
            let hi = if s == br.len() {
                n - 1
            } else {
                let (c, jump) = br[s];
                let excl = jump && sums.is_none();
                let end = if excl { c - tol } else { c + tol };
                t.partition_point(|x| *x <= end).saturating_sub(1)
            };
            // A segment shorter than two samples borrows its neighbours'.
            let (lo, hi) = if hi > lo {
                (lo, hi)
            } else {
                (lo.min(n - 2), (lo.min(n - 2) + 1).max(hi))
            };
            segments.push((lo, hi));
        }
        let mut r = Self {
            imu,
            sums,
            cuts: br.into_iter().map(|b| b.0).collect(),
            segments,
            straddle: Vec::new(),
            omega_dot: false,
        };
        if r.sums.is_some() {
            let mut straddle = Vec::new();
            for (k, &c) in r.cuts.iter().enumerate() {
                let j = t.partition_point(|x| *x <= c).saturating_sub(1);
                let inside = |x: f64| x > t[j] + tol && x < t[j + 1] - tol;
                let alone = r.cuts.iter().filter(|x| inside(**x)).count() == 1;
                if j + 1 < n && inside(c) && alone {
                    let (gl, al) = r.sum_at(c, (k, j));
                    let (gr, ar) = r.sum_at(c, (k + 1, j));
                    let h = t[j + 1] - t[j];
                    straddle.push((j, ((gr - gl) / h, (ar - al) / h)));
                }
            }
            r.straddle = straddle;
        }
        r
    }

    /// The nodes and normalized abscissae of the stencil at `at`, and `(t0, h)`.
    fn stencil(&self, at: (usize, usize)) -> (usize, usize, [f64; STENCIL], f64, f64) {
        let times = &self.imu.times_s;
        let (seg, j) = at;
        let (lo, hi) = self.segments[seg];
        let k = STENCIL.min(hi - lo + 1);
        let start = (j + 1).saturating_sub(k / 2).clamp(lo, hi + 1 - k);
        let t0 = times[start];
        let h = times[start + 1] - t0;
        let mut xs = [0.0; STENCIL];
        for (x, ti) in xs.iter_mut().zip(&times[start..start + k]) {
            *x = (ti - t0) / h;
        }
        (start, k, xs, t0, h)
    }

    /// The interpolated running sums at `t` with the stencil at `at` (increments only).
    fn sum_at(&self, t: f64, at: (usize, usize)) -> (Vector3<f64>, Vector3<f64>) {
        let (sg, sa) = self.sums.as_ref().expect("increments");
        let (start, k, xs, t0, h) = self.stencil(at);
        let mut w = [0.0; STENCIL];
        lagrange(&xs[..k], (t - t0) / h, &mut w);
        let mut g = Vector3::zeros();
        let mut a = Vector3::zeros();
        for (m, w) in w[..k].iter().enumerate() {
            g += sg[start + m] * *w;
            a += sa[start + m] * *w;
        }
        (g, a)
    }

    /// Where a step is: its segment and sample interval, from a time inside it (not on a
    /// break or a sample time), so that every reading of the step uses one stencil.
    pub fn locate(&self, t: f64) -> (usize, usize) {
        let j = self
            .imu
            .times_s
            .partition_point(|x| *x <= t)
            .saturating_sub(1);
        (self.cuts.partition_point(|c| *c <= t), j)
    }

    /// Whether [`Readings::raw`] also gives the angular acceleration ω̇ (what a model with a
    /// term that reads it needs; otherwise ω̇ = 0).
    pub fn with_angular_acceleration(mut self, on: bool) -> Self {
        self.omega_dot = on;
        self
    }

    /// Raw (uncompensated) readings at `t`, interpolated with the stencil of a step at `at`
    /// ([`Readings::locate`]), with ω̇ where asked for: the central difference of the
    /// interpolating polynomial over ±1e-3 of a sample interval (exact to O(δ²) for the
    /// polynomial; its rounding, ε|ω|/δ, is ~1e-11 of the rate at 100 Hz).
    pub fn raw(&self, t: f64, at: (usize, usize)) -> SensorInput {
        let (g, a) = self.interpolate(t, at);
        let mut out = SensorInput::new(g, a);
        if self.omega_dot {
            let d = 1e-3 * self.stencil(at).4;
            let (gp, _) = self.interpolate(t + d, at);
            let (gm, _) = self.interpolate(t - d, at);
            out.omega_dot_ip_p = (gp - gm) / (2.0 * d);
        }
        out
    }

    /// The interpolated gyro and accelerometer readings at `t` with the stencil at `at`.
    fn interpolate(&self, t: f64, at: (usize, usize)) -> GyroAccel {
        let (start, k, xs, t0, h) = self.stencil(at);
        let x = &xs[..k];
        let s = (t - t0) / h;
        let mut g = Vector3::zeros();
        let mut a = Vector3::zeros();
        let mut w = [0.0; STENCIL];
        match &self.sums {
            None => {
                lagrange(x, s, &mut w);
                for (m, w) in w[..k].iter().enumerate() {
                    g += self.imu.gyro[start + m] * *w;
                    a += self.imu.accel[start + m] * *w;
                }
            }
            Some((sg, sa)) => {
                lagrange_derivative(x, s, &mut w);
                for (m, w) in w[..k].iter().enumerate() {
                    g += sg[start + m] * (w / h);
                    a += sa[start + m] * (w / h);
                }
                let k = self.straddle.partition_point(|x| x.0 < at.1);
                if let Some((_, (kg, ka))) = self.straddle.get(k).filter(|x| x.0 == at.1) {
                    g += kg;
                    a += ka;
                }
            }
        }
        (g, a)
    }
}

/// Lagrange weights of the nodes `x` at `s`, into `w`.
fn lagrange(x: &[f64], s: f64, w: &mut [f64]) {
    for (k, wk) in w.iter_mut().enumerate().take(x.len()) {
        *wk = x
            .iter()
            .enumerate()
            .filter(|(m, _)| *m != k)
            .map(|(_, xm)| (s - xm) / (x[k] - xm))
            .product();
    }
}

/// Weights of the derivative of the Lagrange interpolant at `s`, into `w`.
fn lagrange_derivative(x: &[f64], s: f64, w: &mut [f64]) {
    let n = x.len();
    for (k, wk) in w.iter_mut().enumerate().take(n) {
        *wk = (0..n)
            .filter(|l| *l != k)
            .map(|l| {
                let rest: f64 = (0..n)
                    .filter(|m| *m != k && *m != l)
                    .map(|m| (s - x[m]) / (x[k] - x[m]))
                    .product();
                rest / (x[k] - x[l])
            })
            .sum();
    }
}
