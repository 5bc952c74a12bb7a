//! The readings of a recording as functions of time (MODEL.md "Recorded data"): each channel
//! is reconstructed by local polynomial interpolation over [`STENCIL`] neighbouring samples,
//! rates directly, increments through their running sum (the interpolated integral passes
//! through every recorded sum, so each increment is kept exactly and the rate is its
//! derivative); ω̇ is the derivative of the interpolated rate. Stencils never cross a break
//! of the profile; see [`super`] for how breaks are served. A step of the estimator reads its
//! stencil's polynomials many times: [`StepReadings`] forms them once (Newton form), the
//! Lagrange weights serve the single readings at the breaks.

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
    /// ([`Readings::locate`]), with ω̇ where asked for: the derivative of the interpolating
    /// polynomial of the rate. One reading; a step that reads many builds its
    /// `StepReadings` once.
    pub fn raw(&self, t: f64, at: (usize, usize)) -> SensorInput {
        self.at_step(at).raw(t)
    }

    /// The readings of the step at `at`: its stencil located and its polynomials formed once,
    /// for every reading the step takes.
    pub fn at_step(&self, at: (usize, usize)) -> StepReadings {
        let (start, k, xs, t0, h) = self.stencil(at);
        let mut gyro = [[0.0; STENCIL]; 3];
        let mut accel = [[0.0; STENCIL]; 3];
        let (g_nodes, a_nodes): (&[Vector3<f64>], &[Vector3<f64>]) = match &self.sums {
            None => (
                &self.imu.gyro[start..start + k],
                &self.imu.accel[start..start + k],
            ),
            Some((sg, sa)) => (&sg[start..start + k], &sa[start..start + k]),
        };
        // The reciprocals of the node differences each level of the table divides by.
        let mut inv = [[0.0; STENCIL]; STENCIL];
        for level in 1..k {
            for j in level..k {
                inv[level][j] = 1.0 / (xs[j] - xs[j - level]);
            }
        }
        for axis in 0..3 {
            for m in 0..k {
                gyro[axis][m] = g_nodes[m][axis];
                accel[axis][m] = a_nodes[m][axis];
            }
            divided_differences(&inv, k, &mut gyro[axis]);
            divided_differences(&inv, k, &mut accel[axis]);
        }
        let straddle = match &self.sums {
            None => None,
            Some(_) => {
                let i = self.straddle.partition_point(|x| x.0 < at.1);
                self.straddle.get(i).filter(|x| x.0 == at.1).map(|x| x.1)
            }
        };
        StepReadings {
            xs,
            k,
            t0,
            h,
            gyro,
            accel,
            increments: self.sums.is_some(),
            straddle,
            omega_dot: self.omega_dot,
        }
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

/// The readings of one step ([`Readings::at_step`]): each channel's interpolating polynomial
/// over the step's stencil in Newton form (divided differences at the normalized nodes), so
/// that a value and its derivatives cost a few multiplications each.
pub struct StepReadings {
    xs: [f64; STENCIL],
    k: usize,
    t0: f64,
    h: f64,
    /// Newton coefficients per axis: of the rates, or for increments of the running sums.
    gyro: [[f64; STENCIL]; 3],
    accel: [[f64; STENCIL]; 3],
    increments: bool,
    /// For increments, the constant rates added on an interval with a break inside.
    straddle: Option<GyroAccel>,
    omega_dot: bool,
}

impl StepReadings {
    /// Value, first and second derivative in the normalized time `s` of a Newton polynomial.
    fn newton(&self, c: &[f64; STENCIL], s: f64) -> (f64, f64, f64) {
        let k = self.k;
        let (mut p, mut dp, mut ddp) = (c[k - 1], 0.0, 0.0);
        for j in (0..k - 1).rev() {
            let d = s - self.xs[j];
            ddp = ddp * d + 2.0 * dp;
            dp = dp * d + p;
            p = p * d + c[j];
        }
        (p, dp, ddp)
    }

    /// A triad's reading at `s` and its rate of change (per second).
    fn channel(&self, c: &[[f64; STENCIL]; 3], s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let mut value = Vector3::zeros();
        let mut rate = Vector3::zeros();
        for axis in 0..3 {
            let (p, dp, ddp) = self.newton(&c[axis], s);
            if self.increments {
                // The running sum's derivative is the rate; its second, the rate's change.
                value[axis] = dp / self.h;
                rate[axis] = ddp / (self.h * self.h);
            } else {
                value[axis] = p;
                rate[axis] = dp / self.h;
            }
        }
        (value, rate)
    }

    /// The raw gyro rate at `t` (the value alone: for rates the polynomial, for increments
    /// the running sum's derivative).
    pub fn gyro(&self, t: f64) -> Vector3<f64> {
        let s = (t - self.t0) / self.h;
        let k = self.k;
        let mut g = Vector3::zeros();
        for axis in 0..3 {
            let c = &self.gyro[axis];
            let (mut p, mut dp) = (c[k - 1], 0.0);
            for j in (0..k - 1).rev() {
                let d = s - self.xs[j];
                dp = dp * d + p;
                p = p * d + c[j];
            }
            g[axis] = if self.increments { dp / self.h } else { p };
        }
        if let Some((kg, _)) = &self.straddle {
            g += kg;
        }
        g
    }

    /// The raw readings at `t`, with ω̇ (the derivative of the interpolated rate) where the
    /// readings give it.
    pub fn raw(&self, t: f64) -> SensorInput {
        let s = (t - self.t0) / self.h;
        let (mut g, g_dot) = self.channel(&self.gyro, s);
        let (mut a, _) = self.channel(&self.accel, s);
        if let Some((kg, ka)) = &self.straddle {
            g += kg;
            a += ka;
        }
        let mut out = SensorInput::new(g, a);
        if self.omega_dot {
            out.omega_dot_ip_p = g_dot;
        }
        out
    }
}

/// The divided differences of the first `n` values `y` at nodes `x`, in place:
/// `y[j] = f[x₀ … x_j]`, the coefficients of the Newton form `f[x₀] + f[x₀, x₁](s − x₀) + …`;
/// `inv[level][j] = 1/(x_j − x_{j−level})`.
fn divided_differences(inv: &[[f64; STENCIL]; STENCIL], n: usize, y: &mut [f64; STENCIL]) {
    for (level, inv_level) in inv.iter().enumerate().take(n).skip(1) {
        for j in (level..n).rev() {
            y[j] = (y[j] - y[j - 1]) * inv_level[j];
        }
    }
}
