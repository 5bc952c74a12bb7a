//! The greedy design's candidate kernel, [`L`] candidates at a time.
//!
//! Every candidate of one decision shares the interval's steps, its knot times and the
//! weights `G_j`; only the rate ramp differs. So the candidates are laid out as structure of
//! arrays (one lane per candidate) and each step's attitude (the Magnus/Rodrigues sample of
//! [`crate::maneuver::ramp::ramp_sample`]), the products `G_v,j C`, `G_a,j C` and the input moments
//! `M₀ = Σ_j G_j`, `M_b = Σ_j u_j,b G_j` of [`super::phi_ni_obs`] are computed lane-wise, which
//! the compiler vectorizes. The arithmetic per lane is that of the scalar path written in the
//! same order, with no FMA, so the AVX2 build gives bitwise the portable build's result, and
//! both agree with the scalar path to rounding (tests).

use super::basis::{IntervalBasis, Moments};
use crate::maneuver::ramp::{rodrigues_series, SERIES_TH2};
use crate::maneuver::rate_history::KnotSlot;
use nalgebra::{Matrix3, Vector3};

/// Candidates per kernel call.
pub(super) const L: usize = 4;

type S = [f64; L];
/// A vector per lane: `v[i][lane]`.
type V = [S; 3];
/// A 3×3 matrix per lane, row-major: `m[3 i + j][lane]`.
type M = [S; 9];

/// What one decision's kernel calls share.
pub(super) struct Interval<'a> {
    pub basis: &'a IntervalBasis,
    pub slots: &'a [KnotSlot],
    pub t0: f64,
    pub t1: f64,
    pub c_start: &'a Matrix3<f64>,
    pub w_start: &'a Vector3<f64>,
}

crate::numerics::simd::avx2_dispatch! {
    /// The moments of `L` candidates, or `None` if some knot rotates by 0.1 rad or more (then
    /// the caller takes the scalar path, whose Rodrigues coefficients switch to `sin_cos`).
    pub(super) fn moments(
        iv: &Interval<'_>,
        w_end: &[Vector3<f64>; L],
    ) -> Option<[Moments; L]> => kernel
}

/// The kernel without target features, what the AVX2 build is checked against.
#[cfg(test)]
pub(super) fn moments_portable(
    iv: &Interval<'_>,
    w_end: &[Vector3<f64>; L],
) -> Option<[Moments; L]> {
    kernel(iv, w_end)
}

#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> S {
    std::array::from_fn(f)
}

#[inline(always)]
fn cross(a: &V, b: &V) -> V {
    [
        lanes(|l| a[1][l] * b[2][l] - a[2][l] * b[1][l]),
        lanes(|l| a[2][l] * b[0][l] - a[0][l] * b[2][l]),
        lanes(|l| a[0][l] * b[1][l] - a[1][l] * b[0][l]),
    ]
}

/// `a b` per lane.
#[inline(always)]
fn mul(a: &M, b: &M) -> M {
    std::array::from_fn(|ij| {
        let (i, j) = (ij / 3, ij % 3);
        lanes(|l| {
            a[3 * i][l] * b[j][l] + a[3 * i + 1][l] * b[3 + j][l] + a[3 * i + 2][l] * b[6 + j][l]
        })
    })
}

/// `g c` with `g` shared by the lanes.
#[inline(always)]
fn mul_shared_left(g: &Matrix3<f64>, c: &M) -> M {
    std::array::from_fn(|ij| {
        let (i, j) = (ij / 3, ij % 3);
        let (g0, g1, g2) = (g[(i, 0)], g[(i, 1)], g[(i, 2)]);
        lanes(|l| g0 * c[j][l] + g1 * c[3 + j][l] + g2 * c[6 + j][l])
    })
}

/// `c g` with `g` shared by the lanes.
#[inline(always)]
fn mul_shared_right(c: &M, g: &Matrix3<f64>) -> M {
    std::array::from_fn(|ij| {
        let (i, j) = (ij / 3, ij % 3);
        let (g0, g1, g2) = (g[(0, j)], g[(1, j)], g[(2, j)]);
        lanes(|l| c[3 * i][l] * g0 + c[3 * i + 1][l] * g1 + c[3 * i + 2][l] * g2)
    })
}

/// The series branch of [`crate::maneuver::ramp::rodrigues_coefficients`] per lane.
#[inline(always)]
fn coefficients(x: &S) -> (S, S, S) {
    let (mut s1, mut c1, mut c2) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        (s1[l], c1[l], c2[l]) = rodrigues_series(x[l]);
    }
    (s1, c1, c2)
}

/// [`crate::maneuver::ramp::rodrigues`] per lane.
#[inline(always)]
fn rodrigues(om: &V, th2: &S, s1: &S, c1: &S) -> M {
    let d = lanes(|l| 1.0 - c1[l] * th2[l]);
    let [x, y, z] = om;
    [
        lanes(|l| d[l] + c1[l] * x[l] * x[l]),
        lanes(|l| c1[l] * x[l] * y[l] - s1[l] * z[l]),
        lanes(|l| c1[l] * x[l] * z[l] + s1[l] * y[l]),
        lanes(|l| c1[l] * y[l] * x[l] + s1[l] * z[l]),
        lanes(|l| d[l] + c1[l] * y[l] * y[l]),
        lanes(|l| c1[l] * y[l] * z[l] - s1[l] * x[l]),
        lanes(|l| c1[l] * z[l] * x[l] - s1[l] * y[l]),
        lanes(|l| c1[l] * z[l] * y[l] + s1[l] * x[l]),
        lanes(|l| d[l] + c1[l] * z[l] * z[l]),
    ]
}

/// The Magnus vector `a s + b s²/2 + (s³/12) a×b` given `a×b`, per lane.
#[inline(always)]
fn magnus(a: &V, b: &V, axb: &V, s: f64) -> V {
    let (h2, h3) = (0.5 * s * s, s * s * s / 12.0);
    std::array::from_fn(|i| lanes(|l| a[i][l] * s + b[i][l] * h2 + axb[i][l] * h3))
}

#[inline(always)]
fn norm2(v: &V) -> S {
    lanes(|l| v[0][l] * v[0][l] + v[1][l] * v[1][l] + v[2][l] * v[2][l])
}

#[inline(always)]
fn series_ok(th2: &S) -> bool {
    th2.iter().all(|&x| x < SERIES_TH2)
}

#[inline(always)]
fn kernel(iv: &Interval<'_>, w_end: &[Vector3<f64>; L]) -> Option<[Moments; L]> {
    let span = iv.t1 - iv.t0;
    // The ramp of each lane, b = (w_end − w_start)/(t1 − t0).
    let ramp_b: V = std::array::from_fn(|i| lanes(|l| (w_end[l][i] - iv.w_start[i]) / span));
    let mut c: M = std::array::from_fn(|ij| lanes(|_| iv.c_start[(ij / 3, ij % 3)]));
    let mut moments = [[[[0.0; L]; 9]; 4]; 2];
    let steps = &iv.basis.steps;
    let mut j = 0;
    for (k, slot) in iv.slots.iter().enumerate() {
        if let Some(jump) = &slot.jump {
            c = mul_shared_right(&c, jump);
        }
        let w0: V = std::array::from_fn(|i| {
            lanes(|l| iv.w_start[i] + ramp_b[i][l] * (slot.t0 - iv.t0) + slot.extra[i])
        });
        let axb = cross(&w0, &ramp_b);
        // The steps whose midpoints fall in this knot (the scalar path's lookup rule).
        let next_t0 = iv.slots.get(k + 1).map_or(f64::INFINITY, |s| s.t0);
        while j < steps.len() && steps[j].0 < next_t0 {
            let s = steps[j].0 - slot.t0;
            let om = magnus(&w0, &ramp_b, &axb, s);
            let th2 = norm2(&om);
            if !series_ok(&th2) {
                return None;
            }
            let (s1, c1, c2) = coefficients(&th2);
            let quarter = 0.25 * s * s;
            let om_dot: V = std::array::from_fn(|i| {
                lanes(|l| w0[i][l] + ramp_b[i][l] * s + axb[i][l] * quarter)
            });
            let k_dot = cross(&om, &om_dot);
            let kk = cross(&om, &k_dot);
            let rate: V = std::array::from_fn(|i| {
                lanes(|l| om_dot[i][l] - k_dot[i][l] * c1[l] + kk[i][l] * c2[l])
            });
            let cj = mul(&c, &rodrigues(&om, &th2, &s1, &c1));
            let fi = &iv.basis.f_i[j];
            let f_p: V = std::array::from_fn(|b| {
                lanes(|l| cj[b][l] * fi[0] + cj[3 + b][l] * fi[1] + cj[6 + b][l] * fi[2])
            });
            let gv = mul_shared_left(&iv.basis.g_v_i[j], &cj);
            let ga = mul_shared_left(&iv.basis.g_a_i[j], &cj);
            for (m, (g, u)) in moments.iter_mut().zip([(&gv, &f_p), (&ga, &rate)]) {
                for e in 0..9 {
                    for l in 0..L {
                        m[0][e][l] += g[e][l];
                        m[1][e][l] += g[e][l] * u[0][l];
                        m[2][e][l] += g[e][l] * u[1][l];
                        m[3][e][l] += g[e][l] * u[2][l];
                    }
                }
            }
            j += 1;
        }
        // On to the next knot: c ← c · exp(Ω(h)).
        let om = magnus(&w0, &ramp_b, &axb, slot.h);
        let th2 = norm2(&om);
        if !series_ok(&th2) {
            return None;
        }
        let (s1, c1, _) = coefficients(&th2);
        c = mul(&c, &rodrigues(&om, &th2, &s1, &c1));
    }
    Some(std::array::from_fn(|l| {
        std::array::from_fn(|t| {
            std::array::from_fn(|b| Matrix3::from_fn(|i, jj| moments[t][b][3 * i + jj][l]))
        })
    }))
}
