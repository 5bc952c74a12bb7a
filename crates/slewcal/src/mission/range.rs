//! The launch elevation for a ground range ([`solve_for_range`]).
//!
//! A flight of [`super::flight`] reaches a WGS-84 geodesic ground range that depends on the
//! launch elevation. Below the elevation of maximum range (the depressed branch) and above it
//! (the lofted branch) each reachable range has one elevation; the mission is flown on the
//! lofted branch, elevations from that of maximum range up to 89.5°.

use super::flight::{fly, Flight, FlightSpec};
use super::MissionError;
use crate::model::earth::Earth;
use crate::numerics::{find_root, golden_section_min, RootError, RootTolerance};

/// Solve the launch elevation for a ground range, on the lofted branch.
///
/// A scan in 1.5° steps downwards from 89.5° follows the lofted branch, where the range grows
/// as the elevation falls, until it passes the range (a bracket) or the branch ends (the range
/// stops growing, or the flight fails: the boundary is then bisected). Without a bracket the
/// branch's maximum is searched between the scan's points (`lofted_branch_maximum`, golden-section search): a
/// range up to it lies between the maximum's elevation and the scan point above, and only a
/// range beyond it is [`MissionError::Unreachable`], with the interval the branch reaches.
/// The bracket is refined by Brent's method ([`find_root`]) until the range is within `tol_m`
/// (or the elevations within 1e-12°); the flight returned is the one of the elevation whose
/// range is closest to the request among those flown.
pub fn solve_for_range(
    earth: &Earth,
    spec: &FlightSpec,
    range_m: f64,
    tol_m: f64,
) -> Result<Flight, MissionError> {
    let max_el = 89.5;
    let range_at = |el: f64| fly(earth, spec, el).map(|f| f.ground_range_m());
    let r_top = range_at(max_el)?;
    // Scan down the lofted branch, where the range grows as the elevation falls, until the
    // range is passed (a bracket of (elevation, range) with the range at or beyond the request
    // at its lower end and short of it at its upper end), or the branch ends: the range stops
    // growing, or the flight fails (it tips over under thrust, or does not come down). At a
    // failure the boundary is bisected, since the longest ranges lie just before it.
    let mut prev = (max_el, r_top);
    let mut bracket = None;
    if range_m >= r_top {
        let mut el = max_el;
        while el > 2.0 && bracket.is_none() {
            el -= 1.5;
            match range_at(el) {
                Ok(r) if r >= range_m => bracket = Some(((el, r), prev)),
                Ok(r) if r > prev.1 => prev = (el, r),
                Ok(_) => break,
                Err(_) => {
                    let (mut bad, mut good) = (el, prev.0);
                    for _ in 0..40 {
                        let mid = 0.5 * (bad + good);
                        match range_at(mid) {
                            Ok(r) if r >= range_m => {
                                bracket = Some(((mid, r), prev));
                                break;
                            }
                            Ok(r) if r > prev.1 => {
                                prev = (mid, r);
                                good = mid;
                            }
                            _ => bad = mid,
                        }
                    }
                    break;
                }
            }
        }
    }
    let mut maximum = None;
    if bracket.is_none() && range_m >= r_top {
        // The scan stepped over the branch's maximum (it lies within 1.5° of the last point
        // that grew): search it, and bracket between it and a point above it, where the
        // range is still short of the request (the last point that grew, or 89.5°).
        let (el_max, r_max) = lofted_branch_maximum(earth, spec, max_el, r_top);
        if r_max >= range_m {
            let hi = if prev.0 > el_max {
                prev
            } else {
                (max_el, r_top)
            };
            bracket = Some(((el_max, r_max), hi));
        }
        maximum = Some((el_max, r_max));
    }
    let Some((lo, hi)) = bracket else {
        let (max_range_elevation_deg, max_m) =
            maximum.unwrap_or_else(|| lofted_branch_maximum(earth, spec, max_el, r_top));
        return Err(MissionError::Unreachable {
            requested_m: range_m,
            min_m: r_top,
            max_m: max_m.max(prev.1),
            max_range_elevation_deg,
            max_elevation_deg: max_el,
        });
    };
    // On the lofted branch the range falls as the elevation rises: f(lo) ≥ 0 > f(hi) (or = 0
    // when the request is the range at 89.5°), by the scan's construction.
    let mut closest: Option<(f64, Flight)> = None;
    let f = |el: f64| {
        let flight = fly(earth, spec, el)?;
        let miss = flight.ground_range_m() - range_m;
        if closest.as_ref().is_none_or(|c| miss.abs() < c.0.abs()) {
            closest = Some((miss, flight));
        }
        Ok(miss)
    };
    let tol = RootTolerance { x: 1e-12, f: tol_m };
    let root = match find_root(f, (lo.0, lo.1 - range_m), (hi.0, hi.1 - range_m), tol) {
        Ok(root) => root,
        Err(RootError::Function(e)) => return Err(e),
        Err(e @ RootError::NotBracketed { .. }) => unreachable!("the scan brackets: {e}"),
    };
    match closest {
        Some((_, flight)) if flight.elevation_deg == root.x => Ok(flight),
        // The closest is an end of the bracket, flown by the scan.
        _ => fly(earth, spec, root.x),
    }
}

/// The largest range of the lofted branch below `max_el` and its elevation (for the message
/// of an unreachable range, and the bracket of a range beyond the scan's points): a 1.5° scan
/// down from `max_el`, refined by golden-section search ([`golden_section_min`] on −range,
/// +∞ where a flight fails) between the scan's neighbours of its best point, to 1e-8 of the
/// elevation.
fn lofted_branch_maximum(earth: &Earth, spec: &FlightSpec, max_el: f64, r_top: f64) -> (f64, f64) {
    let range_at = |el: f64| fly(earth, spec, el).map(|f| f.ground_range_m()).ok();
    let mut best = (max_el, r_top);
    let mut el = max_el;
    while el > 2.0 {
        el -= 1.5;
        match range_at(el) {
            Some(r) if r > best.1 => best = (el, r),
            _ => break,
        }
    }
    // The maximum lies within 1.5° of the best scanned elevation (or at the end of the
    // branch, where flights start to fail); refine where flights succeed.
    let bracket = (best.0 - 1.5, (best.0 + 1.5).min(max_el));
    let neg_range = |el: f64| range_at(el).map_or(f64::INFINITY, |r| -r);
    let (el, neg) = golden_section_min(neg_range, bracket, best.0, 1e-8);
    if -neg > best.1 {
        best = (el, -neg);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A range within the lofted branch's reach but beyond every 1.5° scan point (the issue's
    /// 1.9e7 m, where the maximum is about 1.9935e7 m) is solved; one beyond the maximum is
    /// unreachable with an interval that excludes it.
    #[test]
    fn ranges_near_the_branch_maximum_are_solved_or_refused_consistently() {
        let scenario = crate::scenario::Scenario::default();
        let (earth, spec) = (Earth::default(), scenario.flight_spec());
        let f = solve_for_range(&earth, &spec, 1.9e7, 0.1).unwrap();
        assert!(
            (f.ground_range_m() - 1.9e7).abs() <= 0.1,
            "{}",
            f.ground_range_m()
        );
        match solve_for_range(&earth, &spec, 1.999e7, 0.1) {
            Err(MissionError::Unreachable {
                requested_m,
                min_m,
                max_m,
                ..
            }) => assert!(min_m <= max_m && !(min_m..=max_m).contains(&requested_m)),
            other => panic!("{other:?}"),
        }
    }
}
