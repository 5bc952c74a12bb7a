//! The overlapping Allan deviation of a phase series, its τ grid, and the confidence interval of
//! each point from its equivalent degrees of freedom.
//!
//! * **Phase.** For rates y_k sampled every τ₀ the phase is `x_0 = 0`, `x_{k+1} = x_k + τ₀ y_k`
//!   (N = n + 1 points of n samples); for increments it is their cumulative sum (the angle or
//!   velocity; the first row's increment is not used, N = n). A constant removed from every
//!   y before summing (the first sample's value, [`super::record`]) adds a straight line to x,
//!   which the second difference below annihilates exactly; it keeps the sums small.
//! * **Overlapping Allan variance** (IEEE Std 1139-2008 eq. (9); NIST SP 1065 (Riley 2008)
//!   eq. (11)): `σ²(mτ₀) = Σ_{i=0}^{N−2m−1} (x_{i+2m} − 2x_{i+m} + x_i)² / (2 (mτ₀)² (N − 2m))`.
//! * **τ grid**: averaging factors `m = round(10^{k/10})`, k = 0, 1, …, duplicates dropped, up to
//!   `(N − 1)/9` (a ninth of the record).
//! * **EDF** of each point by the simple approximations of Howe, Allan & Barnes (1981) for the
//!   overlapping estimator, as tabulated in NIST SP 1065 §5.2.2 (and used by IEEE 1139's
//!   annex), for the power-law noise type α of the point (S_y(f) ∝ f^α, [`edf`]).
//! * **Confidence interval** of σ at probability p (`CONFIDENCE`, 68.3 %, "1σ"):
//!   `[σ √(edf / χ²_{(1+p)/2}(edf)), σ √(edf / χ²_{(1−p)/2}(edf))]` (NIST SP 1065 §5.3), the χ²
//!   quantiles from statrs.
//!
//! The sums run over all channels in parallel (rayon, one channel per task) and, per channel,
//! in one sweep over the phase for all τ at once, in blocks, so that the three points a term
//! needs are read while they are in cache (the phase is stored in fixed chunks, [`Chunked`]).

use crate::numerics::simd::avx2_dispatch;
use crate::progress::{Cancelled, ControlFlow};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// log2 of the samples of one chunk of a [`Chunked`] series.
const CHUNK_BITS: u32 = 14;
/// Samples of one chunk (128 KiB of f64).
pub const CHUNK: usize = 1 << CHUNK_BITS;
const MASK: usize = CHUNK - 1;
/// Phase points of one block of the sweep (a divisor of [`CHUNK`]).
const BLOCK: usize = 4096;

/// The probability of each confidence interval (the "1σ" interval of NIST SP 1065 and of
/// allantools' default).
pub const CONFIDENCE: f64 = 0.683;

/// A series of f64 stored in chunks of [`CHUNK`] values: growing it never copies, so it holds
/// at most one chunk more than its values (the reading's memory bound).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Chunked {
    chunks: Vec<Box<[f64]>>,
    len: usize,
}

impl Chunked {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn push(&mut self, x: f64) {
        let off = self.len & MASK;
        if off == 0 {
            self.chunks.push(vec![0.0; CHUNK].into_boxed_slice());
        }
        self.chunks[self.len >> CHUNK_BITS][off] = x;
        self.len += 1;
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn get(&self, i: usize) -> f64 {
        assert!(i < self.len, "index {i} of {}", self.len);
        self.chunks[i >> CHUNK_BITS][i & MASK]
    }

    /// `len` values from `i`, which must lie in one chunk.
    fn slice(&self, i: usize, len: usize) -> &[f64] {
        let off = i & MASK;
        &self.chunks[i >> CHUNK_BITS][off..off + len]
    }

    /// The values, in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + '_ {
        let len = self.len;
        self.chunks.iter().flat_map(|c| c.iter().copied()).take(len)
    }
}

/// The averaging factors of the τ grid of a phase series of `n_phase` points (module doc).
pub fn averaging_factors(n_phase: usize) -> Vec<usize> {
    let m_max = n_phase.saturating_sub(1) / 9;
    let mut out: Vec<usize> = Vec::new();
    for k in 0.. {
        let m = 10f64.powf(k as f64 / 10.0).round() as usize;
        if m > m_max {
            break;
        }
        if out.last() != Some(&m) {
            out.push(m);
        }
    }
    out
}

/// Σ ((c − 2b) + a)² over equal-length slices (eight lanes, then the lanes summed pairwise).
#[inline(always)]
fn second_difference_sum_plain(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let n = a.len();
    let (b, c) = (&b[..n], &c[..n]);
    let mut acc = [0.0f64; 8];
    let split = n - n % 8;
    for ((x, y), z) in a[..split]
        .chunks_exact(8)
        .zip(b[..split].chunks_exact(8))
        .zip(c[..split].chunks_exact(8))
    {
        for l in 0..8 {
            let d = (z[l] - 2.0 * y[l]) + x[l];
            acc[l] += d * d;
        }
    }
    for k in split..n {
        let d = (c[k] - 2.0 * b[k]) + a[k];
        acc[k - split] += d * d;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

avx2_dispatch! {
    /// Σ ((c − 2b) + a)² over equal-length slices.
    fn second_difference_sum(a: &[f64], b: &[f64], c: &[f64]) -> f64 => second_difference_sum_plain
}

/// Phase points per progress unit of [`second_difference_sums`] (one per chunk per channel).
pub const UNIT_POINTS: usize = CHUNK;

/// Progress units of [`second_difference_sums`] over `channels` series of `n_phase` points.
pub fn sum_units(n_phase: usize, channels: usize) -> u64 {
    (n_phase.div_ceil(UNIT_POINTS) * channels) as u64
}

/// `S(m) = Σ_{i=0}^{N−2m−1} (x_{i+2m} − 2x_{i+m} + x_i)²` of one series for every m of `ms`
/// (each < N/2), in one sweep: for each block of i, every m in turn; the slices are cut where
/// i, i + m or i + 2m cross a chunk. `on_unit` is told after every [`UNIT_POINTS`] points of i
/// and at the end; a `Break` stops the sweep there.
pub fn second_difference_sums(
    x: &Chunked,
    ms: &[usize],
    on_unit: &(dyn Fn() -> ControlFlow<()> + Sync),
) -> Result<Vec<f64>, Cancelled> {
    let n = x.len();
    let mut sums = vec![0.0; ms.len()];
    let mut start = 0;
    while start < n {
        let block_end = (start + BLOCK).min(n);
        for (s, &m) in sums.iter_mut().zip(ms) {
            let end = block_end.min(n.saturating_sub(2 * m));
            let mut i = start;
            let mut partial = 0.0;
            while i < end {
                let room = [i, i + m, i + 2 * m]
                    .iter()
                    .map(|p| CHUNK - (p & MASK))
                    .min()
                    .expect("three points");
                let len = room.min(end - i);
                partial += second_difference_sum(
                    x.slice(i, len),
                    x.slice(i + m, len),
                    x.slice(i + 2 * m, len),
                );
                i += len;
            }
            *s += partial;
        }
        start = block_end;
        if (start % UNIT_POINTS == 0 || start == n) && on_unit().is_break() {
            return Err(Cancelled);
        }
    }
    Ok(sums)
}

/// The overlapping Allan variance from `S(m)` of [`second_difference_sums`] of a phase of
/// `n_phase` points whose unit is `phase_scale` times the rate's unit times seconds:
/// `σ² = phase_scale² S(m) / (2 (mτ₀)² (N − 2m))`.
pub fn allan_variance(sum: f64, m: usize, n_phase: usize, tau0_s: f64, phase_scale: f64) -> f64 {
    let tau = m as f64 * tau0_s;
    phase_scale * phase_scale * sum / (2.0 * tau * tau * (n_phase - 2 * m) as f64)
}

/// Power-law noise types (S_y(f) ∝ f^α) of the EDF approximations.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum NoiseType {
    /// α = 2, white phase: quantization.
    WhitePhase,
    /// α = 1, flicker phase.
    FlickerPhase,
    /// α = 0, white frequency: angle or velocity random walk.
    WhiteFrequency,
    /// α = −1, flicker frequency: bias instability.
    FlickerFrequency,
    /// α = −2, random-walk frequency: rate random walk (and, for want of a formula for
    /// α = −3, rate ramp).
    RandomWalkFrequency,
}

/// Equivalent degrees of freedom of the overlapping Allan variance at averaging factor `m` of
/// `n_phase` phase points for noise `noise`: Howe, Allan & Barnes (1981), "Properties of
/// signal sources and measurement methods", as given in NIST SP 1065 §5.2.2 (N the phase
/// points):
/// * white PM: `(N + 1)(N − 2m) / (2(N − m))`
/// * flicker PM: `exp(√(ln((N − 1)/(2m)) · ln((2m + 1)(N − 1)/4)))`
/// * white FM: `(3(N − 1)/(2m) − 2(N − 2)/N) · 4m²/(4m² + 5)`
/// * flicker FM: `2(N − 2)/(2.3N − 4.9)` for m = 1, `5N²/(4m(N + 3m))` for m ≥ 2
/// * random-walk FM: `(N − 2)/m · ((N − 1)² − 3m(N − 1) + 4m²)/(N − 3)²`
pub fn edf(n_phase: usize, m: usize, noise: NoiseType) -> f64 {
    let (n, m) = (n_phase as f64, m as f64);
    match noise {
        NoiseType::WhitePhase => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        NoiseType::FlickerPhase => {
            let a = ((n - 1.0) / (2.0 * m)).ln();
            let b = ((2.0 * m + 1.0) * (n - 1.0) / 4.0).ln();
            (a * b).sqrt().exp()
        }
        NoiseType::WhiteFrequency => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n)
                * (4.0 * m * m / (4.0 * m * m + 5.0))
        }
        NoiseType::FlickerFrequency if m == 1.0 => 2.0 * (n - 2.0) / (2.3 * n - 4.9),
        NoiseType::FlickerFrequency => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        NoiseType::RandomWalkFrequency => {
            (n - 2.0) / m * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
                / (n - 3.0).powi(2)
        }
    }
}

/// The interval `[lower, upper]` of a deviation `sigma` with `edf` degrees of freedom at
/// probability `p` (module doc).
pub fn confidence_interval(sigma: f64, edf: f64, p: f64) -> [f64; 2] {
    match ChiSquared::new(edf) {
        Ok(chi2) => {
            let hi_q = chi2.inverse_cdf(0.5 * (1.0 + p));
            let lo_q = chi2.inverse_cdf(0.5 * (1.0 - p));
            [sigma * (edf / hi_q).sqrt(), sigma * (edf / lo_q).sqrt()]
        }
        Err(_) => [0.0, f64::INFINITY],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::go_on;

    fn chunked(v: &[f64]) -> Chunked {
        let mut c = Chunked::new();
        for x in v {
            c.push(*x);
        }
        c
    }

    /// The blocked, chunked sweep equals the plain double loop across chunk boundaries.
    #[test]
    fn xval_sums_equal_the_plain_loop_across_chunks() {
        let n = CHUNK * 2 + 777;
        let mut s = 1u64;
        let v: Vec<f64> = (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let x = chunked(&v);
        let ms = [1, 3, 4095, 4097, CHUNK - 1, CHUNK + 5, n / 2 - 1];
        let sums = second_difference_sums(&x, &ms, &go_on).unwrap();
        for (m, s) in ms.iter().zip(sums) {
            let plain: f64 = (0..n - 2 * m)
                .map(|i| (v[i + 2 * m] - 2.0 * v[i + m] + v[i]).powi(2))
                .sum();
            assert!((s - plain).abs() <= 1e-12 * plain, "m {m}: {s} vs {plain}");
        }
    }

    #[test]
    fn grid_has_ten_points_a_decade_to_a_ninth() {
        let ms = averaging_factors(9001);
        assert_eq!(ms[..8], [1, 2, 3, 4, 5, 6, 8, 10]);
        assert_eq!(*ms.last().unwrap(), 1000);
        assert_eq!(ms.iter().filter(|m| (100..1000).contains(*m)).count(), 10);
    }

    /// χ² intervals against SciPy 1.17's `chi2.ppf`: edf 1, 10 and 1000 at 68.3 %.
    #[test]
    fn xval_intervals_against_scipy() {
        // (edf, chi2.ppf(0.1585, edf), chi2.ppf(0.8415, edf))
        for (k, lo, hi) in [
            (1.0, 0.039_990_068_795_612_906, 1.988_479_039_791_410_5),
            (10.0, 5.678_656_885_483_909_5, 14.329_161_310_257_81),
            (1000.0, 955.265_736_866_774_7, 1_044.736_034_344_938_4),
        ] {
            let [a, b] = confidence_interval(1.0, k, CONFIDENCE);
            assert!(((k / hi).sqrt() / a - 1.0).abs() < 1e-9, "edf {k}: {a}");
            assert!(((k / lo).sqrt() / b - 1.0).abs() < 1e-9, "edf {k}: {b}");
        }
    }
}
