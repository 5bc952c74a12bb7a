//! imu_tk's static detector (Tedaldi, Pretto and Menegatti, ICRA 2014, §III-A; imu_tk's
//! `staticIntervalsDetector` and `extractIntervalsSamples`).
//!
//! * **Window variance.** At every sample k the accelerometer's per-axis sample variance over
//!   the centred window `[k − h, k + h]` (`2h + 1 ≥ 11` samples, about `window_s`) is taken,
//!   and its Euclidean norm `ς(k) = |(σ²_x, σ²_y, σ²_z)|` (imu_tk's measure; the paper calls it
//!   the variance of the accelerometer signal). Running sums make it O(n).
//! * **Threshold.** `ς_init` is the same norm over the whole initial rest (`initial_rest_s`
//!   from the first sample); the detector runs with threshold `m · ς_init` for every integer
//!   multiple m from `multiple_min` to `multiple_max` (imu_tk: 2 to 10), and the caller keeps
//!   the multiple whose fit leaves the least residual ([`super::batch`]).
//! * **Intervals.** A static interval starts at the first window centre where `ς < threshold`
//!   and ends at the next centre where `ς ≥ threshold` (or at the last centre); only intervals
//!   of at least `min_static_s` are kept (imu_tk: 100 samples).
//!
//! Rates and increments both work: an increment is read as its mean rate over its interval.

use crate::sim::recorded::{ImuFormat, ImuRecord};
use crate::sim::static_intervals::StaticInterval;
use nalgebra::Vector3;

/// The detector's settings (the scenario's `[handheld]` keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorOptions {
    /// The variance window (s); at least 11 samples.
    pub window_s: f64,
    /// The rest at the start of the record that sets the threshold (s).
    pub initial_rest_s: f64,
    /// The least and greatest threshold multiple tried (integers, imu_tk's 2 and 10).
    pub multiple_min: u32,
    pub multiple_max: u32,
    /// The shortest static interval kept (s).
    pub min_static_s: f64,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        Self {
            window_s: 1.0,
            initial_rest_s: 50.0,
            multiple_min: 2,
            multiple_max: 10,
            min_static_s: 0.5,
        }
    }
}

/// A static interval as sample indices (inclusive) and times.
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct Static {
    pub start_index: usize,
    pub end_index: usize,
    pub start_s: f64,
    pub end_s: f64,
}

impl Static {
    pub fn interval(&self) -> StaticInterval {
        StaticInterval {
            start_s: self.start_s,
            end_s: self.end_s,
        }
    }
    /// The number of samples in it.
    pub fn samples(&self) -> usize {
        self.end_index + 1 - self.start_index
    }
}

/// The readings of a record as rates: ω (rad/s) and f (m/s²) at every sample. An increment
/// becomes its mean rate over the interval that ends at its sample (the first sample, which
/// covers no interval, takes the second's).
pub fn rates_of(imu: &ImuRecord) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    match imu.format {
        ImuFormat::Rates => (imu.gyro.clone(), imu.accel.clone()),
        ImuFormat::Increments => {
            let n = imu.times_s.len();
            let mut w = Vec::with_capacity(n);
            let mut f = Vec::with_capacity(n);
            for k in 1..n {
                let h = imu.times_s[k] - imu.times_s[k - 1];
                w.push(imu.gyro[k] / h);
                f.push(imu.accel[k] / h);
            }
            if let (Some(&w1), Some(&f1)) = (w.first(), f.first()) {
                w.insert(0, w1);
                f.insert(0, f1);
            }
            (w, f)
        }
    }
}

/// The window of `window_s` in samples of a record sampled every `dt`: odd, at least 11.
pub fn window_samples(window_s: f64, dt: f64) -> usize {
    let mut w = ((window_s / dt).round() as usize).max(11);
    if w.is_multiple_of(2) {
        w += 1;
    }
    w
}

/// The norm of the per-axis sample variance (n − 1 in the denominator) of `x[a..=b]`, from
/// running sums of the values and their squares (about a common offset, for precision).
struct VarianceSums {
    s1: Vec<Vector3<f64>>,
    s2: Vec<Vector3<f64>>,
}

impl VarianceSums {
    fn new(x: &[Vector3<f64>]) -> Self {
        let c = x.first().copied().unwrap_or_else(Vector3::zeros);
        let mut s1 = Vec::with_capacity(x.len() + 1);
        let mut s2 = Vec::with_capacity(x.len() + 1);
        let (mut a, mut b) = (Vector3::zeros(), Vector3::zeros());
        s1.push(a);
        s2.push(b);
        for v in x {
            let d = v - c;
            a += d;
            b += d.component_mul(&d);
            s1.push(a);
            s2.push(b);
        }
        Self { s1, s2 }
    }

    fn variance_norm(&self, a: usize, b: usize) -> f64 {
        let n = (b + 1 - a) as f64;
        let s1 = self.s1[b + 1] - self.s1[a];
        let s2 = self.s2[b + 1] - self.s2[a];
        let var = (s2 - s1.component_mul(&s1) / n).map(|v| v.max(0.0)) / (n - 1.0);
        var.norm()
    }
}

/// The window variance norm ς at every window centre of the specific force `f`, the initial
/// rest's ς_init, and the half window h: what every threshold of [`detect`] reads.
#[derive(Debug, Clone)]
pub struct VarianceSeries {
    pub half_window: usize,
    /// ς at centres `half_window ..= n − 1 − half_window` (index 0 is centre `half_window`).
    pub norm: Vec<f64>,
    /// ς over the initial rest.
    pub initial: f64,
    /// The samples in the initial rest.
    pub initial_samples: usize,
}

/// Why a record cannot be searched for statics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectError {
    #[error(
        "the record has {samples} samples; allowed: at least the variance window of \
         {window} samples (handheld.window_s) and the initial rest of {rest} \
         (handheld.initial_rest_s)"
    )]
    TooShort {
        samples: usize,
        window: usize,
        rest: usize,
    },
}

impl VarianceSeries {
    pub fn new(
        times_s: &[f64],
        f: &[Vector3<f64>],
        opts: &DetectorOptions,
    ) -> Result<Self, DetectError> {
        let n = f.len();
        let dt = if n > 1 {
            (times_s[n - 1] - times_s[0]) / (n - 1) as f64
        } else {
            1.0
        };
        let w = window_samples(opts.window_s, dt);
        let rest = ((opts.initial_rest_s / dt).round() as usize).max(2);
        if n <= w || n < rest {
            return Err(DetectError::TooShort {
                samples: n,
                window: w,
                rest,
            });
        }
        let h = w / 2;
        let sums = VarianceSums::new(f);
        let norm = (h..n - h)
            .map(|k| sums.variance_norm(k - h, k + h))
            .collect();
        Ok(Self {
            half_window: h,
            norm,
            initial: sums.variance_norm(0, rest - 1),
            initial_samples: rest,
        })
    }
}

/// The static intervals below `threshold` (imu_tk's detector, module doc), kept when at least
/// `min_samples` long.
pub fn detect(
    times_s: &[f64],
    series: &VarianceSeries,
    threshold: f64,
    min_samples: usize,
) -> Vec<Static> {
    let h = series.half_window;
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    let close = |a: usize, b: usize, out: &mut Vec<Static>| {
        if b + 1 - a >= min_samples {
            out.push(Static {
                start_index: a,
                end_index: b,
                start_s: times_s[a],
                end_s: times_s[b],
            });
        }
    };
    for (j, &s) in series.norm.iter().enumerate() {
        let k = j + h;
        match start {
            None if s < threshold => start = Some(k),
            Some(a) if s >= threshold => {
                // imu_tk ends the interval at the first centre above the threshold; the last
                // static sample is the one before it.
                close(a, k - 1, &mut out);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        close(a, h + series.norm.len() - 1, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_variance_norm_is_the_sample_variances_norm() {
        let x: Vec<Vector3<f64>> = (0..50)
            .map(|k| {
                let t = k as f64;
                Vector3::new(9.8 + (0.3 * t).sin(), (t * t * 0.01).cos(), -t * 0.02)
            })
            .collect();
        let s = VarianceSums::new(&x);
        let (a, b) = (7, 31);
        let n = (b + 1 - a) as f64;
        let mean: Vector3<f64> = x[a..=b].iter().sum::<Vector3<f64>>() / n;
        let var: Vector3<f64> = x[a..=b]
            .iter()
            .map(|v| (v - mean).component_mul(&(v - mean)))
            .sum::<Vector3<f64>>()
            / (n - 1.0);
        assert!((s.variance_norm(a, b) - var.norm()).abs() < 1e-12 * var.norm());
    }

    #[test]
    fn a_step_in_the_readings_splits_the_statics_and_short_ones_are_dropped() {
        // 0–99 quiet, 100–119 moving, 120–300 quiet; 1 Hz, a window of 11.
        let t: Vec<f64> = (0..300).map(|k| k as f64).collect();
        let f: Vec<Vector3<f64>> = t
            .iter()
            .map(|&t| {
                let wiggle = 1e-3 * (t * 1.7).sin();
                if (100.0..120.0).contains(&t) {
                    Vector3::new(5.0 * (t * 0.9).sin(), 0.0, 9.8)
                } else {
                    Vector3::new(wiggle, 0.0, 9.8)
                }
            })
            .collect();
        let opts = DetectorOptions {
            window_s: 11.0,
            initial_rest_s: 50.0,
            ..Default::default()
        };
        let s = VarianceSeries::new(&t, &f, &opts).unwrap();
        let st = detect(&t, &s, 3.0 * s.initial, 20);
        assert_eq!(st.len(), 2, "{st:?}");
        // Windows reaching into the motion are not static.
        assert_eq!(st[0].start_index, 5);
        assert!(
            st[0].end_index < 100 && st[0].end_index >= 100 - 6,
            "{st:?}"
        );
        assert!(
            st[1].start_index >= 119 && st[1].start_index <= 120 + 6,
            "{st:?}"
        );
        assert_eq!(st[1].end_index, 294);
        assert!(detect(&t, &s, 3.0 * s.initial, 200).is_empty());
    }
}
