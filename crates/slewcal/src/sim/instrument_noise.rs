//! The correlated noise and the quantization the truth simulator adds to each reading, beside
//! the white noise of [`crate::sim::sensor`] (the `[noise]` keys; IEEE Std 952-1997 Annex C):
//!
//! * **bias instability**: a first-order Gauss–Markov bias b per axis of correlation time τ_c,
//!   stationary from the first sample (`b_0 ~ N(0, σ_b²)`), then per sample interval h
//!   `b ← φ b + σ_b √(1 − φ²) w`, `φ = e^{−h/τ_c}` (exact for the process sampled every h), with
//!   σ_b from the bias instability B by
//!   [`markov_sigma_for_bias_instability`] (its Allan deviation peaks at 0.664 B);
//! * **rate random walk** r per axis: `r ← r + K √h w`, from 0;
//! * a rate sample carries `b + r` at its time; an increment carries their exact integral over
//!   its interval, drawn jointly with the step of each (the Markov's moments
//!   [`markov_step_moments`]; the walk's: `∫W` of variance K²h³/3 and covariance K²h²/2 with
//!   the step), so that increments have the Allan variance of the continuous processes at
//!   every τ;
//! * **quantization** to an LSB: the readings are those of a counter, `count_k =
//!   round(Σ_{j≤k} u_j / LSB)` of the running sum of the increments u (rates: rate × h), and
//!   the sample is `(count_k − count_{k−1}) LSB` (rates: over h), so the rounding error stays
//!   within half an LSB of the running sum: white phase noise of `Q = LSB/√12`.
//!
//! Every term defaults to 0, and a term that is 0 draws no random numbers, so a scenario
//! without them simulates exactly as before.

use crate::sim::recorded::ImuFormat;
use crate::sim::sensor::normal3;
use nalgebra::Vector3;
use rand::Rng;

/// `√(2 ln 2/π)`, the "0.664" of the flat-minimum rule: a flicker floor of bias instability B
/// has the Allan deviation `0.664 B`.
pub const FLICKER_FACTOR: f64 = 0.664_282_470_267_960_1;
/// Where the Allan variance of a first-order Markov process peaks, in correlation times.
pub const MARKOV_PEAK_TAU: f64 = 1.892_617_835_451_789_3;
/// The peak of [`markov_shape`]: `max_x f(x) = 0.381 138 658 102 450 07`.
pub const MARKOV_PEAK: f64 = 0.381_138_658_102_450_07;

/// `f(x) = σ²(τ)/σ_b²` of a first-order Gauss–Markov process of variance σ_b² at
/// `x = τ/τ_c`: `(2/x)[1 − (3 − 4e^{−x} + e^{−2x})/(2x)]` (IEEE Std 952-1997 Annex C, exponentially correlated (Markov) noise); its series
/// `−Σ_{k≥3} (−1)^k (2^k − 4)/k! x^{k−2}` below x = 0.5, where the closed form cancels.
pub fn markov_shape(x: f64) -> f64 {
    if x < 0.5 {
        let mut sum = 0.0;
        let mut fact = 2.0; // 2!
        for k in 3..30 {
            fact *= k as f64;
            let c = (2f64.powi(k) - 4.0) / fact * if k % 2 == 0 { 1.0 } else { -1.0 };
            sum -= c * x.powi(k - 2);
        }
        sum
    } else {
        (2.0 / x) * (1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x))
    }
}

/// The standard deviation σ_b of the Gauss–Markov bias whose Allan deviation peaks at
/// `0.664 B` (IEEE Std 952-1997 Annex C, exponentially correlated (Markov) noise): `σ_b = 0.664 B / √f_max`.
pub fn markov_sigma_for_bias_instability(b: f64) -> f64 {
    FLICKER_FACTOR * b / MARKOV_PEAK.sqrt()
}

/// The moments of one step h of a Gauss–Markov process of σ_b and τ_c given its start b₀:
/// the variance of the step's innovation `b(h) − φb₀`, σ_b²(1 − φ²); of the integral's,
/// `∫b − τ_c(1 − φ)b₀`, σ_b²τ_c²(2x − 3 + 4φ − φ²) with x = h/τ_c (its series 2x³/3 − x⁴/2 +
/// 7x⁵/30 below x = 0.01, where the closed form cancels); and their covariance
/// σ_b²τ_c(1 − φ)².
pub fn markov_step_moments(sigma_b: f64, tc: f64, h: f64) -> (f64, f64, f64) {
    let x = h / tc;
    let phi = (-x).exp();
    let s2 = sigma_b * sigma_b;
    let g = if x < 0.01 {
        x * x * x * (2.0 / 3.0 - x / 2.0 + 7.0 * x * x / 30.0)
    } else {
        2.0 * x - 3.0 + 4.0 * phi - phi * phi
    };
    let one_minus_phi = -(-x).exp_m1();
    (
        s2 * (1.0 - phi * phi),
        s2 * tc * tc * g,
        s2 * tc * one_minus_phi * one_minus_phi,
    )
}

/// One triad's correlated noise and quantization, in the units of its readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadNoise {
    /// Bias instability B (rad/s, m/s²).
    pub bias_instability: f64,
    /// Its correlation time τ_c (s).
    pub correlation_time_s: f64,
    /// Rate (or acceleration) random walk K (rad/s/√s, m/s²/√s).
    pub random_walk: f64,
    /// LSB of the count (rad, m/s); 0: not quantized.
    pub lsb: f64,
}

impl TriadNoise {
    pub const NONE: TriadNoise = TriadNoise {
        bias_instability: 0.0,
        correlation_time_s: 100.0,
        random_walk: 0.0,
        lsb: 0.0,
    };
}

/// Both triads' correlated noise and quantization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstrumentNoise {
    pub gyro: TriadNoise,
    pub accel: TriadNoise,
}

impl InstrumentNoise {
    pub const NONE: InstrumentNoise = InstrumentNoise {
        gyro: TriadNoise::NONE,
        accel: TriadNoise::NONE,
    };

    /// Whether it adds nothing.
    pub fn is_none(&self) -> bool {
        [self.gyro, self.accel]
            .iter()
            .all(|t| t.bias_instability == 0.0 && t.random_walk == 0.0 && t.lsb == 0.0)
    }
}

/// One triad's state.
#[derive(Debug, Clone, Copy, Default)]
struct TriadState {
    bias: Option<Vector3<f64>>,
    walk: Vector3<f64>,
    sum: Vector3<f64>,
    count: Vector3<f64>,
}

impl TriadState {
    /// The reading `u` (a rate, or an increment over `h`) with the triad's noise added, and
    /// the state moved on to the next sample.
    fn apply(
        &mut self,
        n: &TriadNoise,
        h: f64,
        format: ImuFormat,
        u: Vector3<f64>,
        rng: &mut impl Rng,
    ) -> Vector3<f64> {
        let per = match format {
            ImuFormat::Rates => 1.0,
            ImuFormat::Increments => h,
        };
        let mut u = u;
        if n.bias_instability > 0.0 {
            let sigma = markov_sigma_for_bias_instability(n.bias_instability);
            let tc = n.correlation_time_s;
            let b = *self.bias.get_or_insert_with(|| normal3(rng) * sigma);
            let phi = (-h / tc).exp();
            let (z1, z2) = (normal3(rng), normal3(rng));
            let w1 = z1 * (sigma * (1.0 - phi * phi).sqrt());
            match format {
                ImuFormat::Rates => u += b,
                ImuFormat::Increments => {
                    // The integral over the interval, jointly Gaussian with the bias's step.
                    let (v1, v2, c) = markov_step_moments(sigma, tc, h);
                    let w2 = z1 * (c / v1.sqrt()) + z2 * (v2 - c * c / v1).max(0.0).sqrt();
                    u += b * (tc * (1.0 - phi)) + w2;
                }
            }
            self.bias = Some(b * phi + w1);
        }
        if n.random_walk > 0.0 {
            let k = n.random_walk;
            let (z1, z2) = (normal3(rng), normal3(rng));
            match format {
                ImuFormat::Rates => u += self.walk,
                ImuFormat::Increments => {
                    // ∫W over the interval: var K²h³/3, covariance K²h²/2 with the step.
                    let w2 = z1 * (k * h.powf(1.5) / 2.0) + z2 * (k * h.powf(1.5) / 12f64.sqrt());
                    u += self.walk * h + w2;
                }
            }
            self.walk += z1 * (k * h.sqrt());
        }
        if n.lsb > 0.0 {
            // The running sum of the increments, counted in LSBs.
            self.sum += u * (h / per);
            let count = (self.sum / n.lsb).map(f64::round);
            u = (count - self.count) * (n.lsb * per / h);
            self.count = count;
        }
        u
    }
}

/// The simulator's noise state of both triads along a record.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoiseState {
    gyro: TriadState,
    accel: TriadState,
}

impl NoiseState {
    /// The gyro and accelerometer readings of one sample (rates, or increments over `h`) with
    /// `noise` added; call once per sample, in order. Draws nothing for a term that is 0.
    pub fn apply(
        &mut self,
        noise: &InstrumentNoise,
        h: f64,
        format: ImuFormat,
        g: Vector3<f64>,
        a: Vector3<f64>,
        rng: &mut impl Rng,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let g = self.gyro.apply(&noise.gyro, h, format, g, rng);
        let a = self.accel.apply(&noise.accel, h, format, a, rng);
        (g, a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The series and the closed form agree where both are accurate, and the constants are
    /// the shape's maximum and its place.
    #[test]
    fn markov_shape_series_meets_the_closed_form() {
        for x in [0.3f64, 0.45, 0.5] {
            let closed =
                (2.0 / x) * (1.0 - (3.0 - 4.0 * (-x).exp() + (-2.0 * x).exp()) / (2.0 * x));
            let series = {
                let mut sum = 0.0;
                let mut fact = 2.0;
                for k in 3..30 {
                    fact *= k as f64;
                    let c = (2f64.powi(k) - 4.0) / fact * if k % 2 == 0 { 1.0 } else { -1.0 };
                    sum -= c * x.powi(k - 2);
                }
                sum
            };
            assert!((closed / series - 1.0).abs() < 1e-12, "{x}");
        }
        // Small x: the random walk 2x/3 (K² = 2σ_b²/τ_c); large x: white noise 2/x.
        assert!((markov_shape(1e-6) / (2e-6 / 3.0) - 1.0).abs() < 1e-5);
        assert!((markov_shape(1e4) / 2e-4 - 1.0).abs() < 1e-3);
        let f = markov_shape(MARKOV_PEAK_TAU);
        assert!((f / MARKOV_PEAK - 1.0).abs() < 1e-14);
        assert!(
            markov_shape(MARKOV_PEAK_TAU * 1.001) < f && markov_shape(MARKOV_PEAK_TAU / 1.001) < f
        );
        assert!((FLICKER_FACTOR - (2.0 * 2f64.ln() / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    }
}
