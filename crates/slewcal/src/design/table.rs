//! The rate table's designed sequence (issue 13): a sequence of at most `max_turns` rotations
//! of ±90° or 180° about the body axes, at the table's rate, with dwells of at least
//! `min_dwell_s` between them, laid over a fixed length, chosen so that every calibration
//! state's final 1σ comes as close as it can to (or below) a reference sequence's (PSINS's
//! 19-position sequence by default).
//!
//! **Problem.** A candidate is the turns `(axis, angle)` and the share `w_j` (Σ w = 1) of the
//! free time each of its `n + 1` dwells gets: with `T` the length, `T_turn = Σ |angle|/rate`
//! and `d` the least dwell, dwell j lasts `d + w_j (T − T_turn − (n + 1) d)`. A covariance run
//! of the laid sequence (the caller's, through `score`) gives every state's ratio
//! `r_i = σ_i / σ_ref,i`; the merit is the soft maximum `(1/β) ln Σ exp(β ln r_i)` with
//! β = [`SOFT_MAX_BETA`] (within `ln(states)/β` of `ln max r_i`, but it still rewards the states
//! just below the worst, so the search does not stall on a plateau of the maximum).
//!
//! **Method.** Local search from each start: the neighbours of the current candidate, in a
//! seeded random order, are scored [`BATCH`] at a time (in parallel, rayon), and the best
//! improving one of the first batch that has one replaces it. A sweep is one such move, or
//! a halving of the dwell step when no neighbour improves; the search stops when none improves
//! at the least dwell step, or after `max_sweeps` sweeps (halvings included).
//! The neighbours are: each turn replaced by each of the other eight; each pair of
//! adjacent turns swapped; each turn deleted (its dwell after merged into the one before); a
//! turn of each kind inserted at each place (while fewer than `max_turns`); and each dwell's
//! share raised or lowered by a step, which halves when no neighbour improves. The starts are
//! the caller's and seeded random sequences; each start's search is deterministic and the best
//! result is kept (ties: the first start), so the design depends on the seed only, not on the
//! threads. The result is a local optimum of a combinatorial problem, not a proven global one.
//!
//! **The information-budget floor** ([`budget_floor`]). Some states' information has a budget
//! that no sequence can exceed. Condition on everything else known exactly, and replace the
//! zero-velocity updates by a perfect, continuous observation of the velocity error (and of
//! the attitude error): both only add information, so the posterior variance of state i is at
//! least `1/J_i`, `J_i = 1/σ₀,i² + ∫ u_i(t)² dt / q²`, where u_i is what the state multiplies
//! and q the random walk of the channel it enters (VRW q_v for an accelerometer term, ARW q_a
//! for a gyro term). For the diagonal scale factors of one triad Σ_axes u_a² is the squared
//! norm of the input, whatever the attitude: `|f|² = g²` at rest on the table, so the three
//! accelerometer diagonals share `g² T / q_v²` over a length T (the quadratic terms
//! `g⁴ T / q_v²`; a bias `T / q²` each). If every state of such a group had
//! `σ_i / σ_ref,i < ρ`, then `Σ J_i > Σ σ_ref,i⁻² / ρ²`, which the budget caps, so
//! `max_i σ_i / σ_ref,i ≥ ρ = √(Σ σ_ref,i⁻² / (Σ σ₀,i⁻² + budget))` for every sequence of that
//! length.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Neighbours scored together: the search moves to the best improving one of the first batch
/// that has one (a fixed size, so the path does not depend on the threads).
pub const BATCH: usize = 16;

/// β of the soft maximum of the log ratios.
pub const SOFT_MAX_BETA: f64 = 30.0;

/// One turn of the table: a quarter turn either way, or a half turn, about a body axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TableTurn {
    /// Body axis 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// +1: +90°, −1: −90°, 2: 180°.
    pub quarters: i8,
}

impl TableTurn {
    /// Every turn: x, y, z by +90°, −90° and 180°.
    pub fn all() -> Vec<TableTurn> {
        (0..3)
            .flat_map(|axis| [1, -1, 2].map(|quarters| TableTurn { axis, quarters }))
            .collect()
    }

    /// The angle turned about `+axis` (deg).
    pub fn angle_deg(&self) -> f64 {
        90.0 * f64::from(self.quarters)
    }

    /// The axis as `rate_table.rotations` writes it (`+x`, `+y`, `+z`; the sign is the
    /// angle's).
    pub fn axis_name(&self) -> &'static str {
        ["+x", "+y", "+z"][self.axis]
    }

    /// How long it takes at `rate_deg_s` (s).
    pub fn duration_s(&self, rate_deg_s: f64) -> f64 {
        self.angle_deg().abs() / rate_deg_s
    }
}

/// A candidate sequence: its turns and the share of the free time each dwell gets (one more
/// dwell than turns: before the first, between each pair, after the last).
#[derive(Debug, Clone, PartialEq)]
pub struct TableCandidate {
    pub turns: Vec<TableTurn>,
    pub dwell_shares: Vec<f64>,
}

impl TableCandidate {
    /// `turns` with the free time shared equally among the dwells.
    pub fn even(turns: Vec<TableTurn>) -> Self {
        let n = turns.len() + 1;
        Self {
            turns,
            dwell_shares: vec![1.0 / n as f64; n],
        }
    }

    /// The candidate laid over the settings' length, or `None` if its turns and least
    /// dwells do not fit in it.
    pub fn laid(&self, s: &TableDesignSettings) -> Option<LaidSequence> {
        let turn_s: f64 = self
            .turns
            .iter()
            .map(|t| t.duration_s(s.turn_rate_deg_s))
            .sum();
        let n = self.dwell_shares.len() as f64;
        let free = s.total_s - turn_s - n * s.min_dwell_s;
        if free < -1e-9 {
            return None;
        }
        let total: f64 = self.dwell_shares.iter().sum();
        let dwell = |j: usize| s.min_dwell_s + free.max(0.0) * self.dwell_shares[j] / total;
        Some(LaidSequence {
            turns: self
                .turns
                .iter()
                .enumerate()
                .map(|(j, t)| LaidTurn {
                    turn: *t,
                    dwell_before_s: dwell(j),
                    duration_s: t.duration_s(s.turn_rate_deg_s),
                })
                .collect(),
            dwell_after_s: dwell(self.turns.len()),
        })
    }
}

/// One turn laid in time: the dwell before it and how long it takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaidTurn {
    pub turn: TableTurn,
    pub dwell_before_s: f64,
    pub duration_s: f64,
}

/// A sequence laid in time from t = 0: each turn after its dwell, then the last dwell.
#[derive(Debug, Clone, PartialEq)]
pub struct LaidSequence {
    pub turns: Vec<LaidTurn>,
    pub dwell_after_s: f64,
}

impl LaidSequence {
    /// Its length (s).
    pub fn total_s(&self) -> f64 {
        self.turns
            .iter()
            .map(|t| t.dwell_before_s + t.duration_s)
            .sum::<f64>()
            + self.dwell_after_s
    }
}

/// What the search may use.
#[derive(Debug, Clone, PartialEq)]
pub struct TableDesignSettings {
    /// At most this many turns.
    pub max_turns: usize,
    /// Every dwell lasts at least this (s).
    pub min_dwell_s: f64,
    /// The sequence's length (s).
    pub total_s: f64,
    /// The table's rate (deg/s): a quarter turn takes 90/rate s.
    pub turn_rate_deg_s: f64,
    /// Sweeps per start, at most (moves and halvings of the dwell step; the module doc).
    pub max_sweeps: usize,
    /// Seeded random starts besides the caller's.
    pub random_starts: usize,
    pub seed: u64,
}

/// One scored candidate: the ratio `σ_i / σ_ref,i` of every state and the merit.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    pub candidate: TableCandidate,
    pub ratios: Vec<f64>,
    pub merit: f64,
}

impl Scored {
    /// The worst ratio and its state's index.
    pub fn worst(&self) -> (usize, f64) {
        worst_of(&self.ratios)
    }
}

/// The index and value of the largest ratio (the first of equals).
pub fn worst_of(ratios: &[f64]) -> (usize, f64) {
    ratios
        .iter()
        .copied()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |b, (i, r)| if r > b.1 { (i, r) } else { b },
        )
}

/// How one start went.
#[derive(Debug, Clone, PartialEq)]
pub struct TableStartOutcome {
    pub label: String,
    /// The merit ([`merit`]) at the start and at the end: the search moves only to lower
    /// merits, so the end's is at most the start's.
    pub initial_merit: f64,
    pub final_merit: f64,
    /// The worst ratio at the start and at the end (the merit is a soft maximum, so a move
    /// that lowers it may raise the worst ratio).
    pub initial_worst: f64,
    pub final_worst: f64,
    pub sweeps: usize,
    pub evaluations: usize,
}

/// The design found.
#[derive(Debug, Clone, PartialEq)]
pub struct TableDesign {
    pub best: Scored,
    pub laid: LaidSequence,
    pub starts: Vec<TableStartOutcome>,
    /// Index of the best start in `starts`.
    pub best_start: usize,
}

impl TableDesign {
    /// Covariance runs over all starts.
    pub fn evaluations(&self) -> usize {
        self.starts.iter().map(|s| s.evaluations).sum()
    }
}

/// The least worst ratio `max_i σ_i / σ_ref,i` any sequence can reach for a group of states
/// whose data information over the sequence is at most `budget` in all (the module doc):
/// `√(Σ σ_ref,i⁻² / (Σ σ₀,i⁻² + budget))`.
pub fn budget_floor(reference_sigma: &[f64], prior_sigma: &[f64], budget: f64) -> f64 {
    let need: f64 = reference_sigma.iter().map(|s| s.powi(-2)).sum();
    let have: f64 = prior_sigma.iter().map(|s| s.powi(-2)).sum::<f64>() + budget;
    (need / have).sqrt()
}

/// The soft maximum of the log ratios (the module doc).
pub fn merit(ratios: &[f64]) -> f64 {
    let logs: Vec<f64> = ratios.iter().map(|r| r.max(1e-300).ln()).collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sum: f64 = logs.iter().map(|l| (SOFT_MAX_BETA * (l - top)).exp()).sum();
    top + sum.ln() / SOFT_MAX_BETA
}

/// Every neighbour of `c` (the module doc), in a fixed order; `step` is the dwell-share step.
fn neighbours(c: &TableCandidate, step: f64, s: &TableDesignSettings) -> Vec<TableCandidate> {
    let all = TableTurn::all();
    let n = c.turns.len();
    let mut out = Vec::new();
    for i in 0..n {
        for t in &all {
            if *t != c.turns[i] {
                let mut m = c.clone();
                m.turns[i] = *t;
                out.push(m);
            }
        }
    }
    for i in 0..n.saturating_sub(1) {
        if c.turns[i] != c.turns[i + 1] {
            let mut m = c.clone();
            m.turns.swap(i, i + 1);
            out.push(m);
        }
    }
    if n > 1 {
        for i in 0..n {
            let mut m = c.clone();
            m.turns.remove(i);
            let after = m.dwell_shares.remove(i + 1);
            m.dwell_shares[i] += after;
            out.push(m);
        }
    }
    if n < s.max_turns {
        for i in 0..=n {
            for t in &all {
                let mut m = c.clone();
                m.turns.insert(i, *t);
                let half = m.dwell_shares[i] / 2.0;
                m.dwell_shares[i] = half;
                m.dwell_shares.insert(i + 1, half);
                out.push(m);
            }
        }
    }
    let even = 1.0 / c.dwell_shares.len() as f64;
    for j in 0..c.dwell_shares.len() {
        for sign in [1.0, -1.0] {
            let mut m = c.clone();
            m.dwell_shares[j] = (m.dwell_shares[j] + sign * step * even).max(0.0);
            let total: f64 = m.dwell_shares.iter().sum();
            if total > 0.0 && m.dwell_shares != c.dwell_shares {
                m.dwell_shares.iter_mut().for_each(|w| *w /= total);
                out.push(m);
            }
        }
    }
    out.retain(|m| m.laid(s).is_some());
    out
}

/// A seeded random start: `max_turns` random turns, even dwells.
fn random_start(s: &TableDesignSettings, k: usize) -> TableCandidate {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed);
    rng.set_stream(k as u64);
    let all = TableTurn::all();
    let mut turns: Vec<TableTurn> = Vec::new();
    while turns.len() < s.max_turns {
        turns.push(all[rng.gen_range(0..all.len())]);
        if TableCandidate::even(turns.clone()).laid(s).is_none() {
            turns.pop();
            break;
        }
    }
    TableCandidate::even(turns)
}

/// Why a design failed: the caller's score, or settings that admit no sequence.
#[derive(Debug, thiserror::Error)]
pub enum TableDesignError<E: std::error::Error + 'static> {
    #[error(transparent)]
    Score(E),
    #[error("{0}")]
    Settings(String),
    /// The progress callback stopped the design ([`crate::progress`]).
    #[error("{}", crate::progress::CANCELLED)]
    Cancelled,
}

/// Design the sequence: local search (the module doc) from each of `starts` (label,
/// candidate) and the settings' random starts. `score` runs the laid sequence and returns
/// every state's `σ / σ_ref`; `progress` is told after every evaluation, and a `Break` stops
/// the design ([`TableDesignError::Cancelled`]: evaluations under way finish, the others are
/// skipped).
pub fn design_table_sequence<E: std::error::Error + Send + 'static>(
    score: &(dyn Fn(&LaidSequence) -> Result<Vec<f64>, E> + Sync),
    starts: &[(String, TableCandidate)],
    settings: &TableDesignSettings,
    progress: &(dyn Fn() -> std::ops::ControlFlow<()> + Sync),
) -> Result<TableDesign, TableDesignError<E>> {
    let stop = std::sync::atomic::AtomicBool::new(false);
    let evaluate = |c: &TableCandidate| -> Result<Option<Scored>, TableDesignError<E>> {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return Err(TableDesignError::Cancelled);
        }
        let Some(laid) = c.laid(settings) else {
            return Ok(None);
        };
        let ratios = score(&laid).map_err(TableDesignError::Score)?;
        if progress().is_break() {
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            return Err(TableDesignError::Cancelled);
        }
        Ok(Some(Scored {
            candidate: c.clone(),
            merit: merit(&ratios),
            ratios,
        }))
    };
    let mut all: Vec<(String, TableCandidate)> = starts.to_vec();
    for k in 0..settings.random_starts {
        all.push((format!("random {}", k + 1), random_start(settings, k)));
    }
    let mut outcomes = Vec::new();
    let mut best: Option<(usize, Scored)> = None;
    for (label, start) in &all {
        let Some(mut current) = evaluate(start)? else {
            continue;
        };
        let (initial_merit, initial_worst) = (current.merit, current.worst().1);
        let mut evaluations = 1;
        let mut step = 0.5;
        let mut sweeps = 0;
        while sweeps < settings.max_sweeps {
            sweeps += 1;
            let mut candidates = neighbours(&current.candidate, step, settings);
            // A seeded order, then the best of the first batch that improves.
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
            rng.set_stream(1000 + sweeps as u64);
            candidates.shuffle(&mut rng);
            let mut next: Option<Scored> = None;
            for batch in candidates.chunks(BATCH) {
                evaluations += batch.len();
                let scored: Vec<Option<Scored>> =
                    batch.par_iter().map(evaluate).collect::<Result<_, _>>()?;
                next = scored
                    .into_iter()
                    .flatten()
                    .filter(|s| s.merit < current.merit - 1e-9)
                    .fold(None::<Scored>, |b, s| match b {
                        Some(b) if b.merit <= s.merit => Some(b),
                        _ => Some(s),
                    });
                if next.is_some() {
                    break;
                }
            }
            match next {
                Some(n) => current = n,
                None if step > 0.06 => step /= 2.0,
                None => break,
            }
        }
        outcomes.push(TableStartOutcome {
            label: label.clone(),
            initial_merit,
            final_merit: current.merit,
            initial_worst,
            final_worst: current.worst().1,
            sweeps,
            evaluations,
        });
        let i = outcomes.len() - 1;
        if best.as_ref().is_none_or(|(_, b)| current.merit < b.merit) {
            best = Some((i, current));
        }
    }
    let (best_start, best) = best.ok_or_else(|| {
        TableDesignError::Settings(
            "no start fits its turns and least dwells in the sequence's length".into(),
        )
    })?;
    let laid = best.candidate.laid(settings).expect("scored, so it fits");
    Ok(TableDesign {
        best,
        laid,
        starts: outcomes,
        best_start,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> TableDesignSettings {
        TableDesignSettings {
            max_turns: 4,
            min_dwell_s: 10.0,
            total_s: 100.0,
            turn_rate_deg_s: 10.0,
            max_sweeps: 50,
            random_starts: 2,
            seed: 1,
        }
    }

    #[test]
    fn prop_laid_sequence_fills_its_length_with_dwells_at_least_the_least() {
        let s = settings();
        let c = TableCandidate {
            turns: vec![
                TableTurn {
                    axis: 0,
                    quarters: 2,
                },
                TableTurn {
                    axis: 2,
                    quarters: -1,
                },
            ],
            dwell_shares: vec![0.0, 0.7, 0.3],
        };
        let l = c.laid(&s).expect("fits");
        assert!((l.total_s() - 100.0).abs() < 1e-9);
        assert_eq!(l.turns[0].duration_s, 18.0);
        assert_eq!(l.turns[0].dwell_before_s, 10.0);
        // Free time 100 − 27 − 30 = 43: 0.7 of it to the second dwell.
        assert!((l.turns[1].dwell_before_s - (10.0 + 0.7 * 43.0)).abs() < 1e-9);
        // Four half turns (72 s) and five least dwells (50 s) do not fit in 100 s.
        let too_long = TableCandidate::even(vec![
            TableTurn {
                axis: 1,
                quarters: 2
            };
            4
        ]);
        assert!(too_long.laid(&s).is_none());
    }

    /// One state whose prior equals the reference: the floor is 1 with no data, and falls as
    /// the budget buys the reference's information (σ_ref = σ₀/2 needs 3/σ₀²).
    #[test]
    fn prop_budget_floor_is_the_information_ratio() {
        assert!((budget_floor(&[1.0], &[1.0], 0.0) - 1.0).abs() < 1e-15);
        assert!((budget_floor(&[0.5], &[1.0], 3.0) - 1.0).abs() < 1e-15);
        assert!((budget_floor(&[0.5], &[1.0], 15.0) - 0.5).abs() < 1e-15);
        // Shared: two states that each need 4 share a budget of 6 (plus 1 + 1 of prior).
        assert!((budget_floor(&[0.5, 0.5], &[1.0, 1.0], 6.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn prop_merit_is_within_its_bound_of_the_worst_ratio() {
        let r = [0.5, 1.2, 1.19, 0.9];
        let m = merit(&r);
        assert!(m >= 1.2f64.ln() && m <= 1.2f64.ln() + (4f64).ln() / SOFT_MAX_BETA);
    }

    /// A `Break` from the progress stops the search: `Cancelled`, after fewer evaluations
    /// than the whole search makes (those begun in the batch of the `Break` finish).
    #[test]
    fn prop_a_break_stops_the_table_design() {
        let s = settings();
        let score = |l: &LaidSequence| -> Result<Vec<f64>, std::fmt::Error> {
            Ok(l.turns.iter().map(|t| 1.0 + t.dwell_before_s).collect())
        };
        let start = TableCandidate::even(vec![TableTurn {
            axis: 0,
            quarters: 1,
        }]);
        let starts = [("one".to_string(), start)];
        let all = std::sync::atomic::AtomicUsize::new(0);
        design_table_sequence(&score, &starts, &s, &|| {
            all.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
        let all = all.into_inner();
        let told = std::sync::atomic::AtomicUsize::new(0);
        let e = design_table_sequence(&score, &starts, &s, &|| {
            let n = told.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if n >= 3 {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        })
        .unwrap_err();
        assert!(matches!(e, TableDesignError::Cancelled), "{e}");
        let told = told.into_inner();
        assert!(
            (3..=3 + BATCH).contains(&told) && told < all,
            "{told} of {all}"
        );
    }

    /// A separable score whose best sequence is known: each axis wants exactly one half turn
    /// (a quarter turn counts 0.3 of one), and a longer first dwell lowers a ratio that stays
    /// below the others. The search must find three half
    /// turns about three different axes, and put the spare time in the first dwell.
    #[test]
    fn prop_local_search_finds_a_known_optimum_of_a_separable_score() {
        let s = settings();
        let score = |l: &LaidSequence| -> Result<Vec<f64>, std::fmt::Error> {
            let mut halves = [0.0; 3];
            for t in &l.turns {
                halves[t.turn.axis] += if t.turn.quarters == 2 { 1.0 } else { 0.3 };
            }
            let mut r: Vec<f64> = halves.iter().map(|h| 1.0 + (h - 1.0f64).powi(2)).collect();
            r.push(0.5 + 5.0 / l.turns.first().map_or(10.0, |t| t.dwell_before_s));
            Ok(r)
        };
        let start = TableCandidate::even(vec![TableTurn {
            axis: 0,
            quarters: 1,
        }]);
        let d = design_table_sequence(
            &score,
            &[("one".into(), start)],
            &s,
            &crate::progress::go_on,
        )
        .unwrap();
        let mut axes: Vec<usize> = d.laid.turns.iter().map(|t| t.turn.axis).collect();
        axes.sort_unstable();
        assert_eq!(axes, vec![0, 1, 2]);
        assert!(d.laid.turns.iter().all(|t| t.turn.quarters == 2));
        // 100 − 54 − 40 = 6 s of spare time, nearly all in the first dwell.
        assert!(d.laid.turns[0].dwell_before_s > 14.0, "{:?}", d.laid);
        assert_eq!(d.starts.len(), 3);
        // The same design from the same seed.
        let again = design_table_sequence(
            &score,
            &[(
                "one".into(),
                TableCandidate::even(vec![TableTurn {
                    axis: 0,
                    quarters: 1,
                }]),
            )],
            &s,
            &crate::progress::go_on,
        )
        .unwrap();
        assert_eq!(again.best, d.best);
    }
}
