//! The attitude of a linearly ramped body rate `ω(s) = a + b s` over `[0, s]`: the
//! fourth-order Magnus expansion `Ω = a s + b s²/2 + (s³/12) a×b` and its rotation
//! `exp([Ω×])` by Rodrigues' formula, with the exact body rate of that rotation (MODEL.md
//! "Optimal slew"). The motion of [`super::RateHistory`] and the designer's candidate kernel
//! are built from these.

use nalgebra::{Matrix3, Vector3};

/// Largest spacing of the attitude knots of a ramp (s).
pub const KNOT_S: f64 = 0.025;

/// The Magnus rotation vector of a linear body rate `a + b s` over `[0, s]` (fourth order):
/// `Ω = a s + b s²/2 + (s³/12) a×b`.
pub(crate) fn magnus(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Vector3<f64> {
    a * s + b * (0.5 * s * s) + a.cross(b) * (s * s * s / 12.0)
}

/// Largest θ² for which [`rodrigues_series`] is used (θ < 0.1).
pub(crate) const SERIES_TH2: f64 = 1e-2;

/// The series branch of [`rodrigues_coefficients`]: Horner in x = θ² with the coefficients
/// ±1/(2k+1)!, ±1/(2k+2)!, ±1/(2k+3)! (also the batched kernel's, lane by lane).
#[inline(always)]
pub(crate) fn rodrigues_series(x: f64) -> (f64, f64, f64) {
    let s1 = 1.0
        + x * (-1.0 / 6.0
            + x * (1.0 / 120.0
                + x * (-1.0 / 5040.0 + x * (1.0 / 362880.0 + x * (-1.0 / 39916800.0)))));
    let c1 = 0.5
        + x * (-1.0 / 24.0
            + x * (1.0 / 720.0
                + x * (-1.0 / 40320.0 + x * (1.0 / 3628800.0 + x * (-1.0 / 479001600.0)))));
    let c2 = 1.0 / 6.0
        + x * (-1.0 / 120.0
            + x * (1.0 / 5040.0
                + x * (-1.0 / 362880.0 + x * (1.0 / 39916800.0 + x * (-1.0 / 6227020800.0)))));
    (s1, c1, c2)
}

/// `sin θ/θ`, `(1 − cos θ)/θ²` and `(θ − sin θ)/θ³` of `θ² = th2`. Below θ = 0.1 (every knot
/// at the thesis's rates: |Ω| ≤ |ω| · KNOT_S) by their Taylor series to the θ¹⁰ term, whose
/// remainder (< θ¹²/12! < 3e-21) is far below rounding; otherwise by `sin_cos`. This is the
/// design loop's hot spot, and the series needs no `sqrt`, `sin_cos` or division.
pub(crate) fn rodrigues_coefficients(th2: f64) -> (f64, f64, f64) {
    if th2 < SERIES_TH2 {
        rodrigues_series(th2)
    } else {
        let th = th2.sqrt();
        let (sn, cs) = th.sin_cos();
        (sn / th, (1.0 - cs) / th2, (th - sn) / (th2 * th))
    }
}

/// Rodrigues, `exp([Ω×]) = I + (sin θ/θ) K + ((1 − cos θ)/θ²) K²`, written with
/// `K² = ΩΩᵀ − θ² I` so that no matrix product is formed.
pub(crate) fn rodrigues(om: &Vector3<f64>, th2: f64, s1: f64, c1: f64) -> Matrix3<f64> {
    let d = 1.0 - c1 * th2;
    let (x, y, z) = (om.x, om.y, om.z);
    Matrix3::new(
        d + c1 * x * x,
        c1 * x * y - s1 * z,
        c1 * x * z + s1 * y,
        c1 * y * x + s1 * z,
        d + c1 * y * y,
        c1 * y * z - s1 * x,
        c1 * z * x - s1 * y,
        c1 * z * y + s1 * x,
        d + c1 * z * z,
    )
}

/// `exp([Ω×])` of the Magnus expansion of a linear body rate `a + b s` over `[0, s]`.
pub fn ramp_rotation(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Matrix3<f64> {
    let om = magnus(a, b, s);
    let th2 = om.norm_squared();
    let (s1, c1, _) = rodrigues_coefficients(th2);
    rodrigues(&om, th2, s1, c1)
}

/// The rotation of [`ramp_rotation`] and its exact body rate `J_r(Ω) Ω̇`, with `J_r` the right
/// Jacobian of SO(3), `J_r(θ) = I − (1 − cos|θ|)/|θ|² [θ×] + (|θ| − sin|θ|)/|θ|³ [θ×]²`. The
/// rate differs from the nominal `a + b s` by the Magnus truncation (≲ 1e-8 rad/s), but is the
/// true derivative of the attitude returned, so a truth simulation reading it is consistent.
pub fn ramp_sample(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let om = magnus(a, b, s);
    let om_dot = a + b * s + a.cross(b) * (0.25 * s * s);
    let th2 = om.norm_squared();
    let (s1, c1, c2) = rodrigues_coefficients(th2);
    // J_r Ω̇ = Ω̇ − c1 Ω×Ω̇ + c2 Ω×(Ω×Ω̇).
    let k_dot = om.cross(&om_dot);
    let rate = om_dot - k_dot * c1 + om.cross(&k_dot) * c2;
    (rodrigues(&om, th2, s1, c1), rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn xval_rodrigues_series_against_sin_cos_and_nalgebra() {
        // The series branch (θ < 0.1) against the closed forms, and the rotation against
        // nalgebra's axis-angle, on both sides of the switch.
        for &th in &[1e-9, 1e-4, 0.01, 0.05, 0.0999, 0.1001, 0.5, 2.0] {
            let (s1, c1, c2) = rodrigues_coefficients(th * th);
            let (sn, cs) = f64::sin_cos(th);
            assert!((s1 - sn / th).abs() < 2e-16, "θ={th}");
            // The closed forms cancel: their own rounding is ~ε/θ² and ~ε/θ³.
            if th > 1e-3 {
                let tol = 1e-15 + 4.0 * f64::EPSILON / (th * th * th);
                assert!((c1 - (1.0 - cs) / (th * th)).abs() < tol, "θ={th}");
                assert!((c2 - (th - sn) / (th * th * th)).abs() < tol, "θ={th}");
            }
            let om = Vector3::new(0.48, -0.6, 0.64) * th;
            let r = rodrigues(&om, om.norm_squared(), s1, c1);
            let reference = Rotation3::new(om).into_inner();
            assert!((r - reference).norm() < 1e-15, "θ={th}");
        }
    }
}
