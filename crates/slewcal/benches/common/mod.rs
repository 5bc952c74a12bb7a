//! Timing shared by the ratio reports of the benchmarks.

use std::time::Instant;

/// Median over 5 batches of the time per call of `f` (µs), each batch `reps` calls.
pub fn median_us(mut f: impl FnMut(), reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..5)
        .map(|_| {
            let s = Instant::now();
            for _ in 0..reps {
                f();
            }
            s.elapsed().as_secs_f64() * 1e6 / reps as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[2]
}
