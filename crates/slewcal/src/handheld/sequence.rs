//! Hand-held sequences: the orientations a person puts an IMU in, the rotations between
//! them and the hand's translation, as the fixture ([`crate::fixture::Handheld`]) and the
//! attitude profile ([`BodySequence`]) that the truth simulator and the covariance analysis
//! run on.
//!
//! **A random sequence** ([`random_sequence`]), the record of the checks: an initial
//! rest in a random orientation, then `orientations − 1` more, each drawn uniformly over the
//! rotations (a unit quaternion of four standard normals), each reached by the shortest
//! rotation about one body axis (`C_{i+1} = C_i R(a, θ)`, axis and angle of `C_iᵀ C_{i+1}`) in a
//! duration drawn between `rotation_s` bounds, lengthened where the angle would need more than
//! `max_rate_deg_s`, and held for a dwell drawn between `dwell_s` bounds. During each rotation
//! the hand moves the IMU to a displacement drawn uniformly within ±`translation_m` per axis.

use crate::fixture::{HandMove, Handheld};
use crate::maneuver::{BodyRotation, BodySequence};
use crate::model::earth::{Earth, Geodetic};
use nalgebra::{Matrix3, Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

/// How a random hand-held sequence is drawn (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceOptions {
    /// Orientations, the initial rest's included.
    pub orientations: usize,
    pub initial_rest_s: f64,
    /// Dwell bounds (s).
    pub dwell_s: (f64, f64),
    /// Rotation duration bounds (s).
    pub rotation_s: (f64, f64),
    /// The fastest mean rate of a rotation (°/s).
    pub max_rate_deg_s: f64,
    /// Translation bound per axis (m).
    pub translation_m: f64,
    /// The smoothing time constant of the rotations (s; [`BodySequence`]). Its tails reach
    /// into the dwells: at 0.02 s a 200 °/s turn is within 0.002 °/s of rest 0.1 s after its
    /// end, far inside the detector's half window.
    pub smoothing_s: f64,
}

impl Default for SequenceOptions {
    /// The record: 36 orientations of 2–4 s, rotations of 1–2 s at up to 200 °/s,
    /// ±5 cm of translation, after a 55 s rest (the detector reads the first 50 s; a user
    /// rests a little longer than asked).
    fn default() -> Self {
        Self {
            orientations: 36,
            initial_rest_s: 55.0,
            dwell_s: (2.0, 4.0),
            rotation_s: (1.0, 2.0),
            max_rate_deg_s: 200.0,
            translation_m: 0.05,
            smoothing_s: 0.02,
        }
    }
}

/// A planned or drawn hand-held sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct HandheldSequence {
    /// `C_P^S` of the first orientation.
    pub c0_p_to_site: Matrix3<f64>,
    pub rotations: Vec<BodyRotation>,
    pub moves: Vec<HandMove>,
    /// The record's length: the last dwell's end (s).
    pub duration_s: f64,
    pub smoothing_s: f64,
}

impl HandheldSequence {
    /// The attitude profile of the sequence at `site`.
    pub fn profile(&self, site: &Geodetic, earth: Earth) -> BodySequence {
        BodySequence::new(
            site.c_ned_to_ecef(),
            self.c0_p_to_site,
            self.rotations.clone(),
            self.smoothing_s,
            earth,
        )
    }

    /// The fixture of the sequence at `site`, with ZUPTs while static.
    pub fn fixture(
        &self,
        site: &Geodetic,
        earth: Earth,
        zupt_rate_hz: f64,
        zupt_sigma_m_s: f64,
        static_rate_limit_rad_s: f64,
    ) -> Handheld {
        Handheld::new(
            *site,
            self.profile(site, earth),
            self.moves.clone(),
            zupt_rate_hz,
            zupt_sigma_m_s,
            static_rate_limit_rad_s,
        )
    }

    /// The orientations `C_P^S` held in turn.
    pub fn orientations(&self) -> Vec<Matrix3<f64>> {
        let mut c = self.c0_p_to_site;
        let mut out = vec![c];
        for r in &self.rotations {
            c *= Rotation3::from_axis_angle(&r.axis_p, r.angle_rad).into_inner();
            out.push(c);
        }
        out
    }
}

fn uniform_rotation(rng: &mut impl Rng) -> Matrix3<f64> {
    let q = Quaternion::new(
        rng.sample::<f64, _>(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    );
    UnitQuaternion::from_quaternion(q)
        .to_rotation_matrix()
        .into_inner()
}

fn between(rng: &mut impl Rng, (a, b): (f64, f64)) -> f64 {
    if b > a {
        rng.gen_range(a..b)
    } else {
        a
    }
}

/// A random sequence (module doc).
pub fn random_sequence(opts: &SequenceOptions, rng: &mut impl Rng) -> HandheldSequence {
    let c0 = uniform_rotation(rng);
    let mut c = c0;
    let mut t = opts.initial_rest_s;
    let mut rotations = Vec::new();
    let mut moves = Vec::new();
    let mut at = Vector3::zeros();
    for _ in 1..opts.orientations {
        let next = uniform_rotation(rng);
        let rel = Rotation3::from_matrix_unchecked(c.transpose() * next);
        let (axis, angle) = rel
            .axis_angle()
            .unwrap_or((Unit::new_normalize(Vector3::z()), 0.0));
        let duration = between(rng, opts.rotation_s).max(angle.to_degrees() / opts.max_rate_deg_s);
        rotations.push(BodyRotation {
            axis_p: axis,
            angle_rad: angle,
            start_s: t,
            duration_s: duration,
        });
        let to = Vector3::from_fn(|_, _| between(rng, (-opts.translation_m, opts.translation_m)));
        moves.push(HandMove {
            start_s: t,
            duration_s: duration,
            from_m: at,
            to_m: to,
        });
        at = to;
        // The smoothed rotation's tails reach past its end; the dwell counts from there.
        c *= Rotation3::from_axis_angle(&axis, angle).into_inner();
        t += duration + between(rng, opts.dwell_s);
    }
    HandheldSequence {
        c0_p_to_site: c0,
        rotations,
        moves,
        duration_s: t,
        smoothing_s: opts.smoothing_s,
    }
}
