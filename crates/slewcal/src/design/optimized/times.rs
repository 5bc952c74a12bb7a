//! The search over the reorientations' times on the knot grid (the module doc of
//! [`super`], "Jump times"): rounds of a pattern search ([`shifted_times`]) that score each
//! trial by a short descent of the best motion, each round followed by a full descent with the
//! moved times.

use super::{descend, Best, OptimizeError, OptimizeSettings, Problem, Start, StartOutcome};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What the jump-time search leaves: the best motion, its jump times, each round's descent
/// and the evaluations its trials took.
pub(super) struct SearchedTimes {
    pub best: Best,
    pub times: Vec<f64>,
    pub rounds: Vec<StartOutcome>,
    pub trial_evaluations: usize,
}

/// Up to `settings.time_rounds` rounds from the best motion `best` (objective `best_cost`) of
/// the starts, with its jumps at `settings.reorient_times_s`; `problem` makes the problem of
/// a set of settings.
pub(super) fn search_jump_times<'a>(
    problem: &(dyn Fn(&OptimizeSettings) -> Problem<'a> + Sync),
    settings: &OptimizeSettings,
    mut best: Best,
    mut best_cost: f64,
) -> Result<SearchedTimes, OptimizeError> {
    // The jump times (module doc): shift each jump to a nearby knot while that lowers the
    // objective of the best motion, then descend again from it with the new times.
    let mut times = settings.reorient_times_s.clone();
    let mut rounds = Vec::new();
    let trial_evaluations = AtomicUsize::new(0);
    for round in 0..settings.time_rounds {
        // A trial's cost: a short descent of the best motion with the jumps at the trial's
        // times (an unchanged motion would be tuned to the old times).
        let from = Start {
            label: String::new(),
            rates: best.rates.clone(),
            rotations: best.rotations.clone(),
        };
        let trial_cost = |trial: &[f64]| -> Result<f64, OptimizeError> {
            let s = OptimizeSettings {
                reorient_times_s: trial.to_vec(),
                max_iters: SHIFT_ITERS.min(settings.max_iters),
                ..settings.clone()
            };
            // Times at which the best motion's covariance fails cannot win.
            match descend(&problem(&s), &from) {
                Ok(r) => {
                    trial_evaluations.fetch_add(r.outcome.evaluations, Ordering::Relaxed);
                    Ok(r.outcome.final_objective)
                }
                Err(OptimizeError::Filter(e)) if e.is_numerical() => Ok(f64::INFINITY),
                Err(e) => Err(e),
            }
        };
        let Some(moved) = shifted_times(&times, &settings.knot_times_s, trial_cost, best_cost)?
        else {
            break;
        };
        let s = OptimizeSettings {
            reorient_times_s: moved.clone(),
            ..settings.clone()
        };
        let r = descend(
            &problem(&s),
            &Start {
                label: format!("jump times, round {}", round + 1),
                rates: best.rates.clone(),
                rotations: best.rotations.clone(),
            },
        )?;
        let improved = r.outcome.final_objective < best_cost;
        let cost = r.outcome.final_objective;
        rounds.push(r.outcome);
        if !improved {
            break;
        }
        best_cost = cost;
        times = moved;
        best = Best {
            rates: r.rates,
            rotations: r.rotations,
            index_m2: r.index_m2,
        };
    }
    Ok(SearchedTimes {
        best,
        times,
        rounds,
        trial_evaluations: trial_evaluations.into_inner(),
    })
}

/// L-BFGS iterations of the short descent that scores a trial of jump times.
pub const SHIFT_ITERS: u64 = 60;

/// Pattern search over the jump times on the knot grid `knots`: each jump in turn is tried one
/// knot earlier and one later (the two scored in parallel); if the lower of them is below the
/// current `cost`, the jump moves there and is tried once more one knot further the same way
/// (so a jump moves at most 2 knots a round). A jump stays strictly between its neighbours,
/// after t = 0 and before the last knot. Returns the new times, or `None` if no jump moved.
fn shifted_times(
    times: &[f64],
    knots: &[f64],
    cost: impl Fn(&[f64]) -> Result<f64, OptimizeError> + Sync,
    mut current: f64,
) -> Result<Option<Vec<f64>>, OptimizeError> {
    let slot = |t: f64| {
        knots
            .iter()
            .position(|k| (k - t).abs() < 1e-9)
            .expect("jumps are at knots")
    };
    let mut slots: Vec<usize> = times.iter().map(|t| slot(*t)).collect();
    let mut moved = false;
    for j in 0..slots.len() {
        let lo = if j == 0 { 0 } else { slots[j - 1] };
        let hi = slots.get(j + 1).copied().unwrap_or(knots.len() - 1);
        let inside = |k: &usize| *k > lo && *k < hi;
        // The cost with jump j at knot k.
        let at = |slots: &[usize], k: usize| -> Result<f64, OptimizeError> {
            let mut trial = slots.to_vec();
            trial[j] = k;
            let t: Vec<f64> = trial.iter().map(|k| knots[*k]).collect();
            cost(&t)
        };
        let mut direction = 0isize;
        let trials: Vec<usize> = [-1isize, 1]
            .iter()
            .filter_map(|d| slots[j].checked_add_signed(*d))
            .filter(inside)
            .collect();
        let costs: Vec<f64> = trials
            .par_iter()
            .map(|k| at(&slots, *k))
            .collect::<Result<_, _>>()?;
        // The lower (the earlier of equals), if below the current cost.
        let best = trials
            .iter()
            .zip(&costs)
            .fold(None::<(usize, f64)>, |b, (k, c)| match b {
                Some(b) if b.1 <= *c => Some(b),
                _ => Some((*k, *c)),
            })
            .filter(|(_, c)| *c < current);
        if let Some((k, c)) = best {
            direction = if k > slots[j] { 1 } else { -1 };
            slots[j] = k;
            current = c;
            moved = true;
        }
        // One knot further the same way.
        if let Some(k) = (direction != 0)
            .then(|| slots[j].checked_add_signed(direction))
            .flatten()
            .filter(inside)
        {
            let c = at(&slots, k)?;
            if c < current {
                slots[j] = k;
                current = c;
            }
        }
    }
    Ok(moved.then(|| slots.iter().map(|k| knots[*k]).collect()))
}
