//! A body-rate history as an attitude profile: the motion of a designed slew and of a replayed
//! rate file (MODEL.md "Optimal slew", "Improved optimal slew").
//!
//! **Motion.** The body rate is given at increasing instants (the rows `(t_k, ω_k)`) and ramps
//! linearly between consecutive rows, `ω(t) = ω_k + (ω_{k+1} − ω_k)(t − t_k)/(t_{k+1} − t_k)`;
//! after the last row it is held (once [`RateHistory::hold`] is called). The attitude follows
//! `Ċ = C[ω×]` from `C(t₀) = C_0`: every ramp is cut into knots no more than [`KNOT_S`] apart,
//! and from a knot the rotation is the fourth-order Magnus expansion of a linear rate
//! ([`super::ramp::ramp_rotation`]). An optional [`Reorientation`] adds an ideal jump (`C ← C R`) or
//! a flown turn (a constant extra body rate over `turn_s`).
//!
//! **Breaks.** The rows' instants are kinks of the rate, and the reorientation's instants
//! jumps or rate steps: all of them are [`AttitudeProfile::rate_breaks`], so the filter's grid,
//! the simulator's increments and the estimator's interpolation never straddle one.

use super::ramp::{ramp_rotation, ramp_sample, KNOT_S};
use super::AttitudeProfile;
use super::SwitchKind;
use crate::model::kinematics::AttitudeSample;
use crate::numerics::steps_in_span;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// A reorientation of the platform during the slew (the improved optimal slew's 90° x-turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reorientation {
    pub t_s: f64,
    /// Rotation vector in the platform frame (rad), e.g. (π/2, 0, 0).
    pub rotation_p: Vector3<f64>,
    pub kind: SwitchKind,
    /// Length of a flown turn (s).
    pub turn_s: f64,
}

/// One linear-rate piece of the motion: from `t0` the rate is `w0 + b (t − t0)` (which
/// includes the constant extra rate of a flown turn), the attitude
/// `c0 · ramp_rotation(w0, b, t − t0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Knot {
    pub(crate) t0: f64,
    pub(crate) c0: Matrix3<f64>,
    pub(crate) w0: Vector3<f64>,
    pub(crate) b: Vector3<f64>,
}

impl Knot {
    pub(crate) fn sample(&self, t: f64) -> AttitudeSample {
        let (r, w) = ramp_sample(&self.w0, &self.b, t - self.t0);
        // The rate is ramped linearly, ω = w₀ + b s, so ω̇ = b.
        AttitudeSample {
            c_p_to_i: self.c0 * r,
            omega_ip_p: w,
            omega_dot_ip_p: self.b,
        }
    }
}

/// One knot of a ramp's motion, as far as it is the same for every ramp of the span: its
/// start and length, the constant extra body rate of a flown turn, and an ideal reorientation
/// applied just before it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct KnotSlot {
    pub(crate) t0: f64,
    pub(crate) h: f64,
    pub(crate) extra: Vector3<f64>,
    pub(crate) jump: Option<Matrix3<f64>>,
}

/// The knots of `[t0, t1]`: at most [`KNOT_S`] apart, cut at the reorientations inside.
pub(crate) fn knot_slots(t0: f64, t1: f64, reorients: &[Reorientation]) -> Vec<KnotSlot> {
    // Cut points: the ends, each ideal jump and each flown turn's start and end.
    let mut cuts = vec![t0, t1];
    for r in reorients {
        for t in [
            r.t_s,
            r.t_s
                + if r.kind == SwitchKind::Flown {
                    r.turn_s
                } else {
                    0.0
                },
        ] {
            if t > t0 && t < t1 {
                cuts.push(t);
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut slots = Vec::new();
    for w in cuts.windows(2) {
        let (a, bnd) = (w[0], w[1]);
        // The ideal jumps at a, in the order given (C ← C R₁ R₂ …).
        let mut jump = reorients
            .iter()
            .filter(|r| r.kind == SwitchKind::Ideal && (a - r.t_s).abs() < 1e-12)
            .map(|r| Rotation3::new(r.rotation_p).into_inner())
            .reduce(|x, y| x * y);
        let extra = reorients
            .iter()
            .filter(|r| {
                r.kind == SwitchKind::Flown && a >= r.t_s - 1e-12 && bnd <= r.t_s + r.turn_s + 1e-12
            })
            .map(|r| r.rotation_p / r.turn_s)
            .sum();
        let n = steps_in_span(bnd - a, KNOT_S);
        let h = (bnd - a) / n as f64;
        for i in 0..n {
            slots.push(KnotSlot {
                t0: a + i as f64 * h,
                h,
                extra,
                jump: jump.take(),
            });
        }
    }
    // (A jump exactly at t1 belongs to the next span, which starts there.)
    slots
}

/// Knots of the motion from `(t0, c0)` with the rate ramping from `w_start` at `t0` to
/// `w_end` at `t1`, on the given slots; returns the attitude at `t1`.
pub(crate) fn build_knots(
    slots: &[KnotSlot],
    t0: f64,
    t1: f64,
    c0: &Matrix3<f64>,
    w_start: &Vector3<f64>,
    w_end: &Vector3<f64>,
    out: &mut Vec<Knot>,
) -> Matrix3<f64> {
    let ramp_b = (w_end - w_start) / (t1 - t0);
    let mut c = *c0;
    for slot in slots {
        if let Some(jump) = &slot.jump {
            c *= jump;
        }
        let k = Knot {
            t0: slot.t0,
            c0: c,
            w0: w_start + ramp_b * (slot.t0 - t0) + slot.extra,
            b: ramp_b,
        };
        c = k.c0 * ramp_rotation(&k.w0, &k.b, slot.h);
        out.push(k);
    }
    c
}

/// A body rate ramping linearly between rows, and the attitude it turns (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct RateHistory {
    /// The reorientations, in time order.
    reorients: Vec<Reorientation>,
    knots: Vec<Knot>,
    /// Attitude, rate and time at the last row.
    c_end: Matrix3<f64>,
    w_end: Vector3<f64>,
    t_end: f64,
    /// `(t, ω)`: the rows, from the first.
    rows: Vec<(f64, Vector3<f64>)>,
    /// Whether the rate is held after the last row (no row can follow).
    held: bool,
}

impl RateHistory {
    /// A history that starts at `t_s` with attitude `c0_p_to_i` and rate `w0`; rows follow by
    /// [`RateHistory::ramp_to`].
    pub fn new(
        t_s: f64,
        c0_p_to_i: Matrix3<f64>,
        w0: Vector3<f64>,
        reorient: Option<Reorientation>,
    ) -> Self {
        Self::with_reorientations(t_s, c0_p_to_i, w0, reorient.into_iter().collect())
    }

    /// A history with any number of reorientations (sorted by time here).
    pub fn with_reorientations(
        t_s: f64,
        c0_p_to_i: Matrix3<f64>,
        w0: Vector3<f64>,
        mut reorients: Vec<Reorientation>,
    ) -> Self {
        reorients.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Self {
            reorients,
            knots: Vec::new(),
            c_end: c0_p_to_i,
            w_end: w0,
            t_end: t_s,
            rows: vec![(t_s, w0)],
            held: false,
        }
    }

    /// The history of a rate file's rows (increasing times; see
    /// [`crate::sim::recorded::parse_rate_csv`]): from the first row's time and rate, linear between
    /// consecutive rows, held after the last. `None` for no rows.
    pub fn from_rows(
        c0_p_to_i: Matrix3<f64>,
        rows: &[(f64, Vector3<f64>)],
        reorient: Option<Reorientation>,
    ) -> Option<Self> {
        let (&(t0, w0), rest) = rows.split_first()?;
        let mut h = Self::new(t0, c0_p_to_i, w0, reorient);
        for &(t, w) in rest {
            h.ramp_to(t, w);
        }
        h.hold();
        Some(h)
    }

    /// Ramp the rate linearly from the last row to `w1` at `t1` (a new row). Ignored if `t1`
    /// is not after the last row or the history is held.
    pub fn ramp_to(&mut self, t1: f64, w1: Vector3<f64>) {
        if self.held || t1 <= self.t_end {
            return;
        }
        let slots = knot_slots(self.t_end, t1, &self.reorients);
        self.c_end = build_knots(
            &slots,
            self.t_end,
            t1,
            &self.c_end,
            &self.w_end,
            &w1,
            &mut self.knots,
        );
        self.w_end = w1;
        self.t_end = t1;
        self.rows.push((t1, w1));
    }

    /// Hold the last row's rate from then on: constant-rate knots (exact for any span), cut
    /// only where a reorientation still ahead jumps or turns.
    pub fn hold(&mut self) {
        if self.held {
            return;
        }
        let zero = Vector3::zeros();
        // The constant-rate pieces from the last row: cut at every jump and flown turn still
        // ahead (a jump exactly at the last row belongs here: a ramp applies only the jumps
        // at its start).
        let mut cuts = vec![self.t_end];
        for r in &self.reorients {
            match r.kind {
                SwitchKind::Ideal if r.t_s > self.t_end - 1e-12 => cuts.push(r.t_s),
                SwitchKind::Flown if r.t_s + r.turn_s > self.t_end => {
                    cuts.push(r.t_s);
                    cuts.push(r.t_s + r.turn_s);
                }
                _ => {}
            }
        }
        cuts.retain(|t| *t >= self.t_end - 1e-12);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|x, y| (*x - *y).abs() < 1e-12);
        let mut c = self.c_end;
        for (k, &t0) in cuts.iter().enumerate() {
            let t1 = cuts.get(k + 1).copied();
            for r in &self.reorients {
                if r.kind == SwitchKind::Ideal && (r.t_s - t0).abs() < 1e-12 {
                    c *= Rotation3::new(r.rotation_p).into_inner();
                }
            }
            let extra: Vector3<f64> = self
                .reorients
                .iter()
                .filter(|r| {
                    r.kind == SwitchKind::Flown
                        && t0 >= r.t_s - 1e-12
                        && t1.map_or(f64::INFINITY, |t| t) <= r.t_s + r.turn_s + 1e-12
                })
                .map(|r| r.rotation_p / r.turn_s)
                .sum();
            let knot = Knot {
                t0,
                c0: c,
                w0: self.w_end + extra,
                b: zero,
            };
            if let Some(t1) = t1 {
                c *= ramp_rotation(&knot.w0, &zero, t1 - t0);
            }
            self.knots.push(knot);
        }
        self.held = true;
    }

    /// The rows `(t, ω)`: the start and every instant the rate ramps to.
    pub fn rows(&self) -> &[(f64, Vector3<f64>)] {
        &self.rows
    }

    /// The (first) reorientation the motion applies, if any.
    pub fn reorientation(&self) -> Option<&Reorientation> {
        self.reorients.first()
    }

    /// Every reorientation the motion applies, in time order.
    pub fn reorientations(&self) -> &[Reorientation] {
        &self.reorients
    }

    /// The knots of the motion, in time order (for the design gradient).
    pub(crate) fn knots(&self) -> &[Knot] {
        &self.knots
    }

    /// Time, attitude and rate at the last row: where the next ramp starts.
    pub(crate) fn end(&self) -> (f64, &Matrix3<f64>, &Vector3<f64>) {
        (self.t_end, &self.c_end, &self.w_end)
    }
}

impl AttitudeProfile for RateHistory {
    fn sample(&self, t_s: f64) -> AttitudeSample {
        if self.knots.is_empty() {
            return AttitudeSample::steady(self.c_end, self.w_end);
        }
        let i = self.knots.partition_point(|k| k.t0 <= t_s).max(1) - 1;
        self.knots[i].sample(t_s)
    }

    fn events(&self, duration_s: f64) -> Vec<f64> {
        let mut e = Vec::new();
        for r in &self.reorients {
            e.push(r.t_s);
            if r.kind == SwitchKind::Flown {
                e.push(r.t_s + r.turn_s);
            }
        }
        e.retain(|t| *t > 0.0 && *t < duration_s);
        e.sort_by(f64::total_cmp);
        e.dedup_by(|x, y| (*x - *y).abs() < 1e-12);
        e
    }

    fn rate_breaks(&self, duration_s: f64) -> Vec<f64> {
        let mut b = self.events(duration_s);
        b.extend(
            self.rows
                .iter()
                .map(|r| r.0)
                .filter(|t| *t > 0.0 && *t < duration_s),
        );
        b.sort_by(f64::total_cmp);
        b.dedup_by(|x, y| (*x - *y).abs() < 1e-9);
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rate `ramp_sample` returns is the derivative of its attitude (central difference),
    /// and close to the nominal ramp; integrating it (RK4 on the quaternion) over the knots of
    /// a 0.4 s ramp reproduces the knots' attitude.
    #[test]
    fn xval_ramp_rate_is_the_derivative_of_the_attitude() {
        let a = Vector3::new(0.3, -0.8, 0.5);
        let b = Vector3::new(2.0, 1.0, -3.0);
        for &s in &[0.0, 1e-6, 0.005, 0.025] {
            let h = 1e-6;
            let (c, w) = ramp_sample(&a, &b, s);
            let dc = (ramp_rotation(&a, &b, s + h) - ramp_rotation(&a, &b, s - h)) / (2.0 * h);
            let m = c.transpose() * dc;
            let num = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
            assert!((num - w).norm() < 1e-8, "s={s}: {:e}", (num - w).norm());
            assert!((w - (a + b * s)).norm() < 1e-5, "s={s}");
        }
        let t_total = 0.4;
        let mut knots = Vec::new();
        let c_end = build_knots(
            &knot_slots(0.0, t_total, &[]),
            0.0,
            t_total,
            &Matrix3::identity(),
            &a,
            &(a + b * t_total),
            &mut knots,
        );
        let mut q = nalgebra::UnitQuaternion::identity();
        // Integrate knot by knot so no RK4 step straddles a knot.
        for k in &knots {
            let n = 50;
            let h = KNOT_S / n as f64;
            for i in 0..n {
                let t = k.t0 + i as f64 * h;
                let qd = |q: &nalgebra::Quaternion<f64>, t: f64| {
                    q * nalgebra::Quaternion::from_parts(0.0, k.sample(t).omega_ip_p) * 0.5
                };
                let q0 = *q.quaternion();
                let k1 = qd(&q0, t);
                let k2 = qd(&(q0 + k1 * (h / 2.0)), t + h / 2.0);
                let k3 = qd(&(q0 + k2 * (h / 2.0)), t + h / 2.0);
                let k4 = qd(&(q0 + k3 * h), t + h);
                q = nalgebra::UnitQuaternion::new_normalize(
                    q0 + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0),
                );
            }
        }
        let err = (q.to_rotation_matrix().into_inner() - c_end).norm();
        assert!(err < 1e-11, "{err:e}");
    }
}
