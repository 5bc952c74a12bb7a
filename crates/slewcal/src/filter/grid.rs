//! The integration grid of a covariance run: the scheduled measurements and the profile's
//! breaks are breakpoints, and each span between breakpoints is cut into equal steps no longer
//! than the configured step ([`crate::numerics::steps_in_span`]), so no step straddles a break.

use crate::fixture::Scheduled;

/// A breakpoint of the grid: its time and the measurements taken there (indices into the
/// fixture's [`crate::fixture::Fixture::measurements`], in schedule order; none at a break or
/// the end).
#[derive(Debug, Clone, PartialEq)]
pub struct Breakpoint {
    pub t_s: f64,
    pub measurements: Vec<usize>,
}

/// Grid segment ends: the sorted union of the scheduled measurement times, the events and the
/// end, with duplicates (within 1e-9 s) merged.
pub fn breakpoints(schedule: &[Scheduled], events: &[f64], duration_s: f64) -> Vec<Breakpoint> {
    let mut all: Vec<(f64, Option<usize>)> = schedule
        .iter()
        .filter(|s| s.t_s > 0.0 && s.t_s <= duration_s + 1e-9)
        .map(|s| (s.t_s, Some(s.measurement)))
        .chain(
            events
                .iter()
                .filter(|t| **t > 0.0 && **t < duration_s)
                .map(|t| (*t, None)),
        )
        .chain(std::iter::once((duration_s, None)))
        .collect();
    // Stable: at equal times the measurements keep their schedule order.
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Breakpoint> = Vec::with_capacity(all.len());
    for (t, m) in all {
        match out.last_mut() {
            Some(last) if (t - last.t_s).abs() < 1e-9 => last.measurements.extend(m),
            _ => out.push(Breakpoint {
                t_s: t,
                measurements: m.into_iter().collect(),
            }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::steps_in_span;

    #[test]
    fn breakpoints_merge_fixes_and_events() {
        let fixes: Vec<Scheduled> = [0.4, 0.8, 1.2]
            .iter()
            .map(|&t_s| Scheduled {
                t_s,
                measurement: 0,
            })
            .collect();
        let g = breakpoints(&fixes, &[0.8 + 1e-12, 1.0, 5.0], 1.1);
        let got: Vec<(f64, bool)> = g
            .iter()
            .map(|b| (b.t_s, !b.measurements.is_empty()))
            .collect();
        assert_eq!(
            got,
            vec![(0.4, true), (0.8, true), (1.0, false), (1.1, false)]
        );
        assert_eq!(steps_in_span(0.4027, 0.01), 41);
        assert_eq!(steps_in_span(0.4, 0.01), 40);
    }
}
