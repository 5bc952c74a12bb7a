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

use crate::attitude::{AttitudeProfile, AttitudeSample};
use crate::earth::Earth;
use crate::fixture::{Fixture, FixtureSample};
use crate::instrument::{ErrorModel, SensorInput, Triad};
use crate::notation::skew;
use crate::state::{nav, NAV_DIM};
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

/// The physical system a calibration runs on: Earth, fixture, error model, process noise.
pub struct System {
    pub earth: Earth,
    pub fixture: Box<dyn Fixture>,
    pub model: ErrorModel,
    pub noise: ProcessNoise,
}

/// The reference (true) motion at one instant, everything F depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    pub t_s: f64,
    pub x_e: Vector3<f64>,
    pub v_e: Vector3<f64>,
    /// True specific force in E.
    pub f_e: Vector3<f64>,
    /// `C_P^E`.
    pub c_p_to_e: Matrix3<f64>,
    /// Inputs of the two triads in P (`ω_IP^P`, `f^P = Cᵀ f^E`).
    pub input: SensorInput,
}

/// Discrete transition of one step (or a composed interval): `Φ_nn`, `Φ_ni` and the
/// accumulated `Q_nn`.
#[derive(Debug, Clone, PartialEq)]
pub struct NavTransition {
    pub phi_nn: Mat9,
    pub phi_ni: Mat9xN,
    pub q_nn: Mat9,
}

impl NavTransition {
    /// The identity transition for `n_instrument` instrument states.
    pub fn identity(n_instrument: usize) -> Self {
        Self {
            phi_nn: Mat9::identity(),
            phi_ni: Mat9xN::zeros(n_instrument),
            q_nn: Mat9::zeros(),
        }
    }

    pub fn reset(&mut self) {
        self.phi_nn = Mat9::identity();
        self.phi_ni.fill(0.0);
        self.q_nn = Mat9::zeros();
    }

    /// `self ← step ∘ self`: `Φ_nn ← A Φ_nn`, `Φ_ni ← A Φ_ni + B`, `Q ← A Q Aᵀ + Q_step`.
    /// `scratch` must have the shape of `phi_ni`.
    pub fn compose_after(&mut self, step: &NavTransition, scratch: &mut Mat9xN) {
        let a = &step.phi_nn;
        scratch.copy_from(&step.phi_ni);
        mul_nav_acc(scratch, a, &self.phi_ni);
        std::mem::swap(&mut self.phi_ni, scratch);
        self.phi_nn = a * self.phi_nn;
        self.q_nn = a * self.q_nn * a.transpose() + step.q_nn;
    }

    /// The full n×n Φ (a reference for tests and benchmarks; allocates).
    pub fn dense_phi(&self) -> nalgebra::DMatrix<f64> {
        let ni = self.phi_ni.ncols();
        let mut phi = nalgebra::DMatrix::identity(NAV_DIM + ni, NAV_DIM + ni);
        phi.fixed_view_mut::<9, 9>(0, 0).copy_from(&self.phi_nn);
        phi.view_mut((0, NAV_DIM), (NAV_DIM, ni))
            .copy_from(&self.phi_ni);
        phi
    }
}

/// `out += a · b` for a 9×9 `a` and a 9×n `b`, one static 9×9 mat-vec per column: for
/// these shapes this beats a general gemm and, unlike it, never allocates a packing buffer.
pub fn mul_nav_acc(out: &mut Mat9xN, a: &Mat9, b: &Mat9xN) {
    for j in 0..b.ncols() {
        let col = a * b.fixed_view::<9, 1>(0, j);
        let mut o = out.fixed_view_mut::<9, 1>(0, j);
        o += col;
    }
}

/// Scratch space for [`System::step_transition`], allocated once.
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

/// The reference motion at `t_s` from a fixture (or flight) sample and an attitude sample.
pub fn kinematics_of(
    earth: &Earth,
    t_s: f64,
    motion: &FixtureSample,
    att: &AttitudeSample,
) -> Kinematics {
    let c_p_to_e = earth.c_i_to_e(t_s) * att.c_p_to_i;
    let f_e = earth.specific_force_e(&motion.x_e, &motion.v_e, &motion.a_e);
    Kinematics {
        t_s,
        x_e: motion.x_e,
        v_e: motion.v_e,
        f_e,
        c_p_to_e,
        input: SensorInput {
            omega_ip_p: att.omega_ip_p,
            f_p: c_p_to_e.transpose() * f_e,
        },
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
/// terms, `−C S_j(ω)` on the attitude rows of gyro terms.
pub fn f_ni_into(model: &ErrorModel, k: &Kinematics, out: &mut Mat9xN) {
    out.fill(0.0);
    for t in model.terms() {
        let s = k.c_p_to_e * t.term.sensitivity(&k.input);
        let (row, sign) = match t.term.triad() {
            Triad::Accel => (nav::VELOCITY_ROW, 1.0),
            Triad::Gyro => (nav::ATTITUDE_ROW, -1.0),
        };
        out.fixed_view_mut::<3, 3>(row, t.range.start - NAV_DIM)
            .copy_from(&(sign * s));
    }
}

impl System {
    /// The reference motion at `t_s` for a platform following `profile`.
    pub fn kinematics(&self, profile: &dyn AttitudeProfile, t_s: f64) -> Kinematics {
        kinematics_of(
            &self.earth,
            t_s,
            &self.fixture.sample(t_s),
            &profile.sample(t_s),
        )
    }

    /// `F_nn` at `k`.
    pub fn f_nn(&self, k: &Kinematics) -> Mat9 {
        f_nn(&self.earth, &k.x_e, &k.f_e)
    }

    /// `F_ni` at `k` into `out`.
    pub fn f_ni_into(&self, k: &Kinematics, out: &mut Mat9xN) {
        f_ni_into(&self.model, k, out)
    }

    /// The step transition over `[t, t + dt_s]` from the kinematics at its midpoint, written
    /// into `out` (no allocation).
    pub fn step_transition(
        &self,
        k_mid: &Kinematics,
        dt_s: f64,
        ws: &mut StepWorkspace,
        out: &mut NavTransition,
    ) {
        let f = self.f_nn(k_mid);
        self.f_ni_into(k_mid, &mut ws.f_ni);
        let fdt = f * dt_s;
        out.phi_nn = Mat9::identity() + fdt + fdt * fdt * 0.5;
        // Φ_ni = (I + F_nn Δt/2) F_ni Δt
        let half = (Mat9::identity() + fdt * 0.5) * dt_s;
        out.phi_ni.fill(0.0);
        mul_nav_acc(&mut out.phi_ni, &half, &ws.f_ni);
        out.q_nn = self.noise.q_nn(dt_s);
    }
}
