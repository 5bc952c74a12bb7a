//! Linearized error dynamics of the ECEF mechanization and their discretization
//! (MODEL.md "Linearized error dynamics", thesis eq. 2.1–2.3, 2.13–2.15).
//!
//! With the reference motion (x, v, f^E) from the fixture and the platform attitude
//! `C = C_P^E` and rate ω from the attitude profile, the error state obeys
//!
//! * `δẋ = δv`
//! * `δv̇ = (G(x) − [Ω_E×]²) δx − 2[Ω_E×] δv + [f^E×] φ + C δf^P`
//! * `φ̇ = −[Ω_E×] φ − C δω^P`
//!
//! with `δf^P = Σ_accel S_j(f^P) θ_j` and `δω^P = Σ_gyro S_j(ω) θ_j` from the
//! [`ErrorModel`]. Instrument states are constant, so `F = [[F_nn, F_ni], [0, 0]]` and over a
//! step `Φ = [[Φ_nn, Φ_ni], [0, I]]`. A step uses F at its midpoint and the second-order
//! Taylor series of eq. 2.13: `Φ_nn = I + F_nn Δt + F_nn² Δt²/2`,
//! `Φ_ni = F_ni Δt + F_nn F_ni Δt²/2` (the midpoint makes it second order for time-varying F).
//! Process noise (MODEL.md): `Q = diag(0, q_v² I, q_a² I, 0) Δt`.

use crate::model::earth::Earth;
use crate::model::instrument::{ErrorModel, Triad, MAX_TERM_DIM};
use crate::model::kinematics::Kinematics;
use crate::model::notation::skew;
use crate::model::state::{nav, NAV_DIM};
use nalgebra::{Dyn, Matrix3, OMatrix, SMatrix, Vector3, U9};

/// A 9×9 navigation block.
pub type Mat9 = SMatrix<f64, NAV_DIM, NAV_DIM>;
/// A navigation-rows × instrument-columns block (9 × n_i).
pub type Mat9xN = OMatrix<f64, U9, Dyn>;

/// White process noise of the navigation states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// Velocity random walk q_v (m/s/√s).
    pub vrw_m_s_sqrt_s: f64,
    /// Angle random walk q_a (rad/√s).
    pub arw_rad_sqrt_s: f64,
}

impl ProcessNoise {
    pub const NONE: ProcessNoise = ProcessNoise {
        vrw_m_s_sqrt_s: 0.0,
        arw_rad_sqrt_s: 0.0,
    };

    /// Discrete `Q_nn = diag(0, q_v² I, q_a² I) Δt` over a step of `dt_s`.
    pub fn q_nn(&self, dt_s: f64) -> Mat9 {
        let mut q = Mat9::zeros();
        for i in nav::VELOCITY {
            q[(i, i)] = self.vrw_m_s_sqrt_s.powi(2) * dt_s;
        }
        for i in nav::ATTITUDE {
            q[(i, i)] = self.arw_rad_sqrt_s.powi(2) * dt_s;
        }
        q
    }
}

/// Discrete transition of one step (or a composed interval): the navigation rows
/// `T = [Φ_nn Φ_ni]` of `Φ = [[Φ_nn, Φ_ni], [0, I]]` (9 × n, n = 9 + n_i, column-major, so the
/// navigation block is its first nine columns) and the accumulated `Q_nn`.
///
/// Storing T whole is what the covariance step wants (`P ← T P Tᵀ + Q` on the navigation
/// rows, one product with P, see `filter::propagate_structured`), and composing is one
/// uniform update of its columns.
#[derive(Debug, Clone, PartialEq)]
pub struct NavTransition {
    /// `T = [Φ_nn Φ_ni]`, 9 × n.
    pub phi_nav: Mat9xN,
    pub q_nn: Mat9,
}

/// `Φ_ni`, a view of columns 9.. of [`NavTransition::phi_nav`].
pub type PhiNiView<'a> = nalgebra::MatrixView<'a, f64, U9, Dyn, nalgebra::U1, U9>;

impl NavTransition {
    /// The identity transition for `n_instrument` instrument states.
    pub fn identity(n_instrument: usize) -> Self {
        let mut phi_nav = Mat9xN::zeros(NAV_DIM + n_instrument);
        phi_nav.fixed_columns_mut::<NAV_DIM>(0).fill_with_identity();
        Self {
            phi_nav,
            q_nn: Mat9::zeros(),
        }
    }

    /// The transition with blocks `Φ_nn`, `Φ_ni` (9 × n_i) and noise `Q_nn`.
    pub fn from_blocks(phi_nn: &Mat9, phi_ni: &Mat9xN, q_nn: Mat9) -> Self {
        let mut tr = Self::identity(phi_ni.ncols());
        tr.phi_nav.fixed_columns_mut::<NAV_DIM>(0).copy_from(phi_nn);
        tr.phi_nav
            .columns_mut(NAV_DIM, phi_ni.ncols())
            .copy_from(phi_ni);
        tr.q_nn = q_nn;
        tr
    }

    /// Number of instrument states.
    pub fn n_instrument(&self) -> usize {
        self.phi_nav.ncols() - NAV_DIM
    }

    /// `Φ_nn` (a copy).
    pub fn phi_nn(&self) -> Mat9 {
        self.phi_nav.fixed_columns::<NAV_DIM>(0).into_owned()
    }

    /// `Φ_ni` (a view).
    pub fn phi_ni(&self) -> PhiNiView<'_> {
        self.phi_nav.columns(NAV_DIM, self.n_instrument())
    }

    pub fn reset(&mut self) {
        self.phi_nav.as_mut_slice().fill(0.0);
        self.phi_nav
            .fixed_columns_mut::<NAV_DIM>(0)
            .fill_with_identity();
        self.q_nn.fill(0.0);
    }

    /// `self ← step ∘ self`: with the step's `A = Φ_nn`, `B = Φ_ni`,
    /// `T ← A T + [0 | B]` (i.e. `Φ_nn ← A Φ_nn`, `Φ_ni ← A Φ_ni + B`) and
    /// `Q ← A Q Aᵀ + Q_step`. In place, no allocation.
    ///
    /// Exact zeros are used, never assumed: the attitude rows of a step's A do not see
    /// position and velocity (`A_φx = 0`, x = (δx, δv), as F's are), so a column of T whose
    /// attitude part is zero (the position, velocity and accelerometer columns) stays so and
    /// needs only the 6×6 `A_xx`, and the others need `A_x·` and `A_φφ`; while Q is zero (the
    /// interval's first step) the product is skipped, and while Q's attitude rows are zero
    /// (no angle random walk) only `A_xx Q_xx A_xxᵀ` is formed. Without those zeros the full
    /// products are taken.
    ///
    /// On x86-64 with AVX2 the same code runs compiled for AVX2 (chosen at run time); it has
    /// no fused multiply-adds, so both builds give bitwise the same result.
    pub fn compose_after(&mut self, step: &NavTransition) {
        let n = self.phi_nav.ncols();
        assert_eq!(step.phi_nav.ncols(), n, "transitions of different layouts");
        let (t, q) = (self.phi_nav.as_mut_slice(), self.q_nn.as_mut_slice());
        compose_best(t, q, step.phi_nav.as_slice(), step.q_nn.as_slice());
    }

    /// The full n×n Φ (a reference for tests and benchmarks; allocates).
    pub fn dense_phi(&self) -> nalgebra::DMatrix<f64> {
        let n = self.phi_nav.ncols();
        let mut phi = nalgebra::DMatrix::identity(n, n);
        phi.rows_mut(0, NAV_DIM).copy_from(&self.phi_nav);
        phi
    }
}

crate::numerics::simd::avx2_dispatch! {
    /// [`phi`], compiled for AVX2 where the CPU has it (bitwise the same result: no FMA).
    fn phi_best(f: &[f64; 81], f_ni: &[f64], dt: f64, t: &mut [f64]) => phi
}

/// The body of [`step_transition`] on column-major storage: from `f` = F_nn (9 × 9)
/// and `f_ni` = F_ni (9 × n_i), `t ← [Φ_nn Φ_ni]` (9 × (9 + n_i)).
///
/// With `H = (I + F_nn Δt/2) Δt`, `Φ_ni = H F_ni` and, as H commutes with F_nn,
/// `Φ_nn = I + F_nn Δt + F_nn² Δt²/2 = I + H F_nn`: so `[Φ_nn Φ_ni] = [I 0] + H [F_nn F_ni]`,
/// formed column by column from the non-zero 3-row blocks of each column of `[F_nn F_ni]`
/// (at most two of three: F_nn has five non-zero 3×3 blocks of nine, a column of F_ni one).
#[inline(always)]
fn phi(f: &[f64; 81], f_ni: &[f64], dt: f64, t: &mut [f64]) {
    const N: usize = NAV_DIM;
    let half_dt2 = 0.5 * dt * dt;
    let mut h = [0.0; N * N];
    for (h, f) in h.iter_mut().zip(f) {
        *h = f * half_dt2;
    }
    for d in 0..N {
        h[d * (N + 1)] += dt;
    }
    let columns = f.chunks_exact(N).chain(f_ni.chunks_exact(N));
    for (x, y) in columns.zip(t.chunks_exact_mut(N)) {
        let mut acc = [0.0; N];
        for kb in 0..3 {
            let xk = &x[3 * kb..3 * kb + 3];
            if xk.iter().all(|v| *v == 0.0) {
                continue;
            }
            for (l, xl) in xk.iter().enumerate() {
                let h_col: &[f64; N] = h[N * (3 * kb + l)..][..N].try_into().expect("a column");
                for i in 0..N {
                    acc[i] += h_col[i] * xl;
                }
            }
        }
        y.copy_from_slice(&acc);
    }
    for d in 0..N {
        t[d * (N + 1)] += 1.0;
    }
}

crate::numerics::simd::avx2_dispatch! {
    /// [`compose`], compiled for AVX2 where the CPU has it (bitwise the same result: no FMA).
    fn compose_best(t: &mut [f64], q: &mut [f64], st: &[f64], sq: &[f64]) => compose
}

/// The body of [`NavTransition::compose_after`] on the column-major storage: `t`, `q` the
/// composed T (9 × n) and Q (9 × 9), `st`, `sq` the step's.
#[inline(always)]
fn compose(t: &mut [f64], q: &mut [f64], st: &[f64], sq: &[f64]) {
    const N: usize = NAV_DIM;
    // A = the step's Φ_nn: a[i + 9k] = A_ik.
    let a: &[f64; N * N] = st[..N * N].try_into().expect("9×9 block");
    let decoupled = (0..6).all(|k| a[N * k + 6..N * k + N].iter().all(|v| *v == 0.0));
    for (j, (col, b)) in t.chunks_exact_mut(N).zip(st.chunks_exact(N)).enumerate() {
        let x: [f64; N] = (&*col).try_into().expect("a column");
        let mut y = [0.0; N];
        if j >= N {
            y.copy_from_slice(b);
        }
        if !decoupled {
            for (k, xk) in x.iter().enumerate() {
                for i in 0..N {
                    y[i] += a[N * k + i] * xk;
                }
            }
        } else if x[6..].iter().all(|v| *v == 0.0) {
            for (k, xk) in x[..6].iter().enumerate() {
                for i in 0..6 {
                    y[i] += a[N * k + i] * xk;
                }
            }
        } else {
            for (k, xk) in x.iter().enumerate() {
                for i in 0..6 {
                    y[i] += a[N * k + i] * xk;
                }
            }
            for (k, xk) in x.iter().enumerate().skip(6) {
                for i in 6..N {
                    y[i] += a[N * k + i] * xk;
                }
            }
        }
        col.copy_from_slice(&y);
    }
    let q_att_zero = q.chunks_exact(N).enumerate().all(|(k, c)| {
        let from = if k < 6 { 6 } else { 0 };
        c[from..].iter().all(|v| *v == 0.0)
    });
    let q_zero = q_att_zero && q[..6 * N].iter().all(|v| *v == 0.0);
    let q_old: [f64; N * N] = (&*q).try_into().expect("9×9");
    q.copy_from_slice(sq);
    if q_zero {
        // A 0 Aᵀ = 0.
    } else if decoupled && q_att_zero {
        // Q = [[Q_xx, 0], [0, 0]] and A_φx = 0: A Q Aᵀ = [[A_xx Q_xx A_xxᵀ, 0], [0, 0]].
        sandwich_acc::<6>(a, &q_old, q);
    } else {
        sandwich_acc::<N>(a, &q_old, q);
    }
}

/// `out[..M, ..M] += A Q Aᵀ` on the leading M×M blocks of column-major 9×9 matrices.
#[inline(always)]
fn sandwich_acc<const M: usize>(a: &[f64; 81], q: &[f64; 81], out: &mut [f64]) {
    const N: usize = NAV_DIM;
    // aq = A Q, column by column: aq[:, c] = Σ_k A[:, k] Q_kc.
    let mut aq = [[0.0; M]; M];
    for (c, aq_c) in aq.iter_mut().enumerate() {
        for k in 0..M {
            let qkc = q[N * c + k];
            for i in 0..M {
                aq_c[i] += a[N * k + i] * qkc;
            }
        }
    }
    // out[:, c] += Σ_k aq[:, k] A_ck.
    for c in 0..M {
        let mut col = [0.0; M];
        for (k, aq_k) in aq.iter().enumerate() {
            let ack = a[N * k + c];
            for i in 0..M {
                col[i] += aq_k[i] * ack;
            }
        }
        for i in 0..M {
            out[N * c + i] += col[i];
        }
    }
}

/// Scratch space for [`step_transition`], allocated once.
#[derive(Debug, Clone)]
pub struct StepWorkspace {
    f_ni: Mat9xN,
}

impl StepWorkspace {
    pub fn new(n_instrument: usize) -> Self {
        Self {
            f_ni: Mat9xN::zeros(n_instrument),
        }
    }
}

/// `F_nn`, the navigation block of F. It depends on the position (gravity gradient) and the
/// specific force only, not on the attitude.
pub fn f_nn(earth: &Earth, x_e: &Vector3<f64>, f_e: &Vector3<f64>) -> Mat9 {
    let w = skew(&earth.omega_ie_e());
    let mut f = Mat9::zeros();
    f.fixed_view_mut::<3, 3>(nav::POSITION_ROW, nav::VELOCITY_ROW)
        .copy_from(&Matrix3::identity());
    f.fixed_view_mut::<3, 3>(nav::VELOCITY_ROW, nav::POSITION_ROW)
        .copy_from(&(earth.gravity_gradient_e(x_e) - w * w));
    f.fixed_view_mut::<3, 3>(nav::VELOCITY_ROW, nav::VELOCITY_ROW)
        .copy_from(&(-2.0 * w));
    f.fixed_view_mut::<3, 3>(nav::VELOCITY_ROW, nav::ATTITUDE_ROW)
        .copy_from(&skew(f_e));
    f.fixed_view_mut::<3, 3>(nav::ATTITUDE_ROW, nav::ATTITUDE_ROW)
        .copy_from(&(-w));
    f
}

/// `F_ni` into `out` (9 × n_i): `C S_j(f^P)` on the velocity rows of accelerometer
/// terms, `−C S_j(ω)` on the attitude rows of gyro terms. Where the readings were compensated
/// by an estimate ([`Kinematics::input_error_map`] `M`), the column `S_j` of either triad is
/// first mapped to the error of the compensated inputs, `[δω; δf] = M [S_j; 0]` (or `[0; S_j]`),
/// and then enters both rows: `−C δω` on the attitude, `C δf` on the velocity.
pub fn f_ni_into(model: &ErrorModel, k: &Kinematics, out: &mut Mat9xN) {
    out.as_mut_slice().fill(0.0);
    for t in model.terms() {
        let (row, sign) = match t.term.triad() {
            Triad::Accel => (nav::VELOCITY_ROW, 1.0),
            Triad::Gyro => (nav::ATTITUDE_ROW, -1.0),
        };
        if let Some(map) = &k.input_error_map {
            // The map's columns of this triad's reading error.
            let from = match t.term.triad() {
                Triad::Gyro => map.fixed_columns::<3>(0),
                Triad::Accel => map.fixed_columns::<3>(3),
            };
            let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
            for (j, c) in t.term.columns(&k.input, &mut buf).iter().enumerate() {
                let e = from * c;
                let col = t.range.start - NAV_DIM + j;
                out.fixed_view_mut::<3, 1>(nav::ATTITUDE_ROW, col)
                    .copy_from(&(-(k.c_p_to_e * e.fixed_rows::<3>(0))));
                out.fixed_view_mut::<3, 1>(nav::VELOCITY_ROW, col)
                    .copy_from(&(k.c_p_to_e * e.fixed_rows::<3>(3)));
            }
        } else if t.term.dim() == 3 {
            let s = k.c_p_to_e * t.term.sensitivity(&k.input);
            out.fixed_view_mut::<3, 3>(row, t.range.start - NAV_DIM)
                .copy_from(&(sign * s));
        } else {
            let mut buf = [Vector3::zeros(); MAX_TERM_DIM];
            for (j, c) in t.term.columns(&k.input, &mut buf).iter().enumerate() {
                out.fixed_view_mut::<3, 1>(row, t.range.start - NAV_DIM + j)
                    .copy_from(&(k.c_p_to_e * c * sign));
            }
        }
    }
}

/// The step transition over `[t, t + dt_s]` from the kinematics at its midpoint, written into
/// `out` (no allocation): `Φ_nn = I + F_nn Δt + F_nn² Δt²/2` and
/// `Φ_ni = (I + F_nn Δt/2) F_ni Δt` (module doc, eq. 2.13), and `Q_nn` of `noise`.
///
/// Both are formed from the F of [`f_nn`] and [`f_ni_into`] as
/// `[Φ_nn Φ_ni] = [I 0] + H [F_nn F_ni]` with `H = (I + F_nn Δt/2) Δt` (the same series: H
/// commutes with F_nn), skipping every 3-row block of `[F_nn F_ni]` that is exactly zero: F_nn
/// has five non-zero 3×3 blocks of nine, and each column of F_ni is non-zero on one block only
/// (velocity rows for accelerometer terms, attitude rows for gyro terms). The zero blocks are
/// found in the F at hand, not assumed, so this is the dense series with the zero terms left
/// out. (As in [`NavTransition::compose_after`], an AVX2 build of the same code is used where
/// the CPU has it, bitwise the same.)
pub fn step_transition(
    earth: &Earth,
    model: &ErrorModel,
    noise: &ProcessNoise,
    k_mid: &Kinematics,
    dt_s: f64,
    ws: &mut StepWorkspace,
    out: &mut NavTransition,
) {
    let ni = ws.f_ni.ncols();
    assert_eq!(
        out.phi_nav.ncols(),
        NAV_DIM + ni,
        "workspace and transition differ"
    );
    let f = f_nn(earth, &k_mid.x_e, &k_mid.f_e);
    f_ni_into(model, k_mid, &mut ws.f_ni);
    let f: &[f64; NAV_DIM * NAV_DIM] = f.as_slice().try_into().expect("9×9");
    phi_best(f, ws.f_ni.as_slice(), dt_s, out.phi_nav.as_mut_slice());
    out.q_nn = noise.q_nn(dt_s);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::System;
    use crate::scenario::Scenario;
    use nalgebra::DMatrix;

    /// Deterministic pseudo-random numbers in [−0.5, 0.5) (ChaCha8, seeded).
    fn uniform_centered(seed: u64) -> impl FnMut() -> f64 {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        move || rng.gen::<f64>() - 0.5
    }

    /// The steps of 0.41 s of the baseball stitch at 0.01 s, for the given noise.
    fn steps(noise: ProcessNoise) -> (System, Vec<NavTransition>) {
        let scenario = Scenario::default();
        let mut system = scenario.system().unwrap();
        system.noise = noise;
        let profile = scenario.profile("baseball_stitch", &system).unwrap();
        let ni = system.model.layout().instrument_dim();
        let mut ws = StepWorkspace::new(ni);
        let steps = (0..41)
            .map(|i| {
                let k = system.kinematics(profile.as_ref(), 7.5 + 0.01 * (i as f64 + 0.5));
                let mut step = NavTransition::identity(ni);
                system.step_transition(&k, 0.01, &mut ws, &mut step);
                step
            })
            .collect();
        (system, steps)
    }

    /// `Π Φ_k` and `Σ Φ(t, t_k) Q_k Φ(t, t_k)ᵀ` by dense n×n products.
    fn dense_composition(steps: &[NavTransition]) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = steps[0].phi_nav.ncols();
        let mut phi = DMatrix::<f64>::identity(n, n);
        let mut q = DMatrix::<f64>::zeros(n, n);
        for s in steps {
            let p = s.dense_phi();
            phi = &p * phi;
            q = &p * q * p.transpose();
            let mut qn = q.view_mut((0, 0), (NAV_DIM, NAV_DIM));
            qn += s.q_nn;
        }
        (phi, q.view((0, 0), (NAV_DIM, NAV_DIM)).into_owned())
    }

    fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).norm() / b.norm()
    }

    fn check_composition(steps: &[NavTransition], what: &str) {
        let mut c = NavTransition::identity(steps[0].n_instrument());
        for s in steps {
            c.compose_after(s);
        }
        let (phi, q) = dense_composition(steps);
        assert!(rel(&c.dense_phi(), &phi) < 1e-14, "{what}: Φ");
        let q_c = DMatrix::from_column_slice(NAV_DIM, NAV_DIM, c.q_nn.as_slice());
        if q.norm() == 0.0 {
            assert_eq!(q_c.norm(), 0.0, "{what}: Q");
        } else {
            assert!(rel(&q_c, &q) < 1e-14, "{what}: Q");
        }
    }

    #[test]
    fn compose_equals_dense_products_on_every_path() {
        // Q = 0 throughout (skipped), Q on the position/velocity block only (the 6×6 path),
        // Q with attitude noise (the 9×9 path); A is decoupled in all three.
        for (noise, what) in [
            (ProcessNoise::NONE, "no noise"),
            (
                ProcessNoise {
                    vrw_m_s_sqrt_s: 2e-5,
                    arw_rad_sqrt_s: 0.0,
                },
                "velocity noise",
            ),
            (
                ProcessNoise {
                    vrw_m_s_sqrt_s: 2e-5,
                    arw_rad_sqrt_s: 3e-6,
                },
                "velocity and angle noise",
            ),
        ] {
            let (_, steps) = steps(noise);
            check_composition(&steps, what);
        }
        // Dense transitions without any zero structure: the general path.
        let mut next = uniform_centered(3);
        let steps: Vec<NavTransition> = (0..5)
            .map(|_| {
                let mut s = NavTransition::identity(24);
                s.phi_nav.iter_mut().for_each(|v| *v += 0.3 * next());
                s.q_nn = Mat9::from_fn(|_, _| next());
                s.q_nn = s.q_nn * s.q_nn.transpose();
                s
            })
            .collect();
        check_composition(&steps, "dense");
    }

    #[test]
    fn simd_and_portable_builds_agree_bitwise() {
        let (system, steps) = steps(ProcessNoise {
            vrw_m_s_sqrt_s: 2e-5,
            arw_rad_sqrt_s: 3e-6,
        });
        // compose_after (dispatching) against the portable body.
        let mut a = NavTransition::identity(steps[0].n_instrument());
        let mut b = a.clone();
        for s in &steps {
            a.compose_after(s);
            compose(
                b.phi_nav.as_mut_slice(),
                b.q_nn.as_mut_slice(),
                s.phi_nav.as_slice(),
                s.q_nn.as_slice(),
            );
        }
        assert_eq!(a, b);
        // step_transition (dispatching) against the portable body.
        let scenario = Scenario::default();
        let profile = scenario.profile("baseball_stitch", &system).unwrap();
        let ni = system.model.layout().instrument_dim();
        let k = system.kinematics(profile.as_ref(), 3.3);
        let mut ws = StepWorkspace::new(ni);
        let mut out = NavTransition::identity(ni);
        system.step_transition(&k, 0.01, &mut ws, &mut out);
        let mut t = Mat9xN::zeros(NAV_DIM + ni);
        let f = system.f_nn(&k);
        phi(
            f.as_slice().try_into().unwrap(),
            ws.f_ni.as_slice(),
            0.01,
            t.as_mut_slice(),
        );
        assert_eq!(out.phi_nav, t);
    }
}
