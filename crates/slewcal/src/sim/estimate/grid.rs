//! The integration grid of a recorded estimate: the profile's breaks (attitude jumps, rate
//! steps, kinks), the readings split at them, and the walk over the sample intervals cut at the
//! fixes and the breaks, step by step without storing the grid. No equations beyond the
//! attitude jump's quaternion.

use super::Readings;
use crate::maneuver::AttitudeProfile;
use crate::sim::recorded::ImuRecord;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

/// What happens at the end of a step of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Mark<'b> {
    /// The index of a fix.
    Fix(usize),
    /// An attitude jump of the profile: `ΔC = C_P^I(t⁻)ᵀ C_P^I(t⁺)` in P.
    Jump(&'b Matrix3<f64>),
}

/// A step of the grid: `[a, b]`, the segment and sample interval of the readings it uses, and
/// whether `b` is a sample time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct GridStep {
    pub(super) a: f64,
    pub(super) b: f64,
    pub(super) at: (usize, usize),
    pub(super) at_sample: bool,
}

/// A break of the profile: where the readings are not smooth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Break {
    t_s: f64,
    /// The attitude jump `ΔC = C_P^I(t⁻)ᵀ C_P^I(t⁺)` of an ideal switch (f^P jumps with it).
    jump: Option<Matrix3<f64>>,
    /// Whether the body rate steps here (the start or end of a flown turn), so that the gyro
    /// reading itself is discontinuous, not only its derivative.
    rate_step: bool,
}

impl Break {
    /// Whether a reading (ω or f) takes another value after the break than before it.
    fn reading_jumps(&self) -> bool {
        self.jump.is_some() || self.rate_step
    }
}

/// The profile's breaks in `(t0, t1]`, each classified by comparing the profile just before
/// it with the profile at it (which is the value after it): an attitude jump, a rate step, or
/// only a kink (a ramp's end).
pub(super) fn profile_breaks(profile: &dyn AttitudeProfile, t0: f64, t1: f64) -> Vec<Break> {
    profile
        .rate_breaks(t1)
        .into_iter()
        .filter(|e| *e > t0)
        .map(|e| {
            let (before, after) = (profile.sample(e - 1e-9), profile.sample(e));
            let jump = before.c_p_to_i.transpose() * after.c_p_to_i;
            // Over 1e-9 s a ramp changes the rate by ~1e-9 of its angular acceleration; a
            // turn's step is its full rate.
            let step = (after.omega_ip_p - before.omega_ip_p).norm();
            Break {
                t_s: e,
                jump: ((jump - Matrix3::identity()).norm() > 1e-7).then_some(jump),
                rate_step: step > 1e-6 * (1.0 + after.omega_ip_p.norm()),
            }
        })
        .collect()
}

/// The readings of `imu` with the profile's breaks.
pub(super) fn readings_of<'a>(imu: &'a ImuRecord, breaks: &[Break]) -> Readings<'a> {
    let b: Vec<(f64, bool)> = breaks.iter().map(|b| (b.t_s, b.reading_jumps())).collect();
    Readings::new(imu, &b)
}

/// The integration grid over the whole record, walked step by step without being stored (a
/// recording of an hour at 1 kHz has 3.6e6 steps): the sample intervals, cut at the fixes and
/// the profile's breaks. Points within 1e-9 s of a step's end belong to that step (their
/// marks happen at its end, in time order: at equal times a fix before a jump); a mark at
/// the very start (only an attitude event can be: fixes within 1e-9 s of the first sample are
/// rejected) belongs to the first step.
pub(super) struct GridWalk<'r, 'b> {
    readings: &'r Readings<'r>,
    times: &'r [f64],
    /// The times of the recorded references (fixes and zero-velocity updates), in order.
    fixes: &'r [f64],
    breaks: &'b [Break],
    /// The next sample (from 1), fix and break to merge.
    next: (usize, usize, usize),
    /// The end of the last step emitted (or the first sample time).
    a: f64,
    t1: f64,
    /// The step being gathered, and its marks.
    current: Option<GridStep>,
    marks: Vec<Mark<'b>>,
}

/// Where a point of the grid comes from.
#[derive(Clone, Copy)]
enum Point {
    Fix(usize),
    Break(usize),
    Sample,
}

impl<'r, 'b> GridWalk<'r, 'b> {
    pub(super) fn new(readings: &'r Readings<'r>, breaks: &'b [Break], fixes: &'r [f64]) -> Self {
        let times = &readings.imu.times_s[..];
        let (t0, t1) = (times[0], times[times.len() - 1]);
        Self {
            readings,
            times,
            fixes,
            breaks,
            next: (
                1,
                fixes.partition_point(|f| *f <= t0),
                breaks.partition_point(|b| b.t_s <= t0),
            ),
            a: t0,
            t1,
            current: None,
            marks: Vec::new(),
        }
    }

    /// The next point in time order (at equal times: a fix, a break, a sample), within
    /// `(t0, t1 + 1e-9]`.
    fn point(&mut self) -> Option<(f64, Point)> {
        let (s, f, b) = self.next;
        let candidates = [
            self.fixes.get(f).map(|x| (*x, Point::Fix(f))),
            self.breaks.get(b).map(|x| (x.t_s, Point::Break(b))),
            self.times.get(s).map(|&t| (t, Point::Sample)),
        ];
        let (t, p) = candidates
            .into_iter()
            .flatten()
            .reduce(|x, y| if y.0 < x.0 { y } else { x })?;
        if t > self.t1 + 1e-9 {
            return None;
        }
        match p {
            Point::Fix(_) => self.next.1 += 1,
            Point::Break(_) => self.next.2 += 1,
            Point::Sample => self.next.0 += 1,
        }
        Some((t, p))
    }

    /// The next step and its marks, or `None` at the end of the record.
    pub(super) fn step(&mut self, marks: &mut Vec<Mark<'b>>) -> Option<GridStep> {
        marks.clear();
        loop {
            let Some((t, p)) = self.point() else {
                marks.append(&mut self.marks);
                return self.current.take();
            };
            let mark = match p {
                Point::Fix(k) => Some(Mark::Fix(k)),
                Point::Break(j) => self.breaks[j].jump.as_ref().map(Mark::Jump),
                Point::Sample => None,
            };
            let sample = matches!(p, Point::Sample);
            if t > self.a + 1e-9 {
                // A new step [a, t]; the one gathered so far is complete.
                let step = GridStep {
                    a: self.a,
                    b: t,
                    at: self.readings.locate(0.5 * (self.a + t)),
                    at_sample: sample,
                };
                self.a = t;
                let done = self.current.replace(step);
                let carried = std::mem::take(&mut self.marks);
                self.marks.extend(mark);
                if let Some(done) = done {
                    *marks = carried;
                    return Some(done);
                }
                // Marks before the first step belong to it.
                self.marks.splice(0..0, carried);
            } else {
                if sample {
                    if let Some(c) = self.current.as_mut() {
                        c.at_sample = true;
                    }
                }
                self.marks.extend(mark);
            }
        }
    }
}

pub(super) fn jump_quaternion(d: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*d))
}
