//! Measurement models: what a fixture's reference tells the filter (thesis eq. 2.8–2.10;
//! MODEL.md "Centrifuge fixture" for the position fix).
//!
//! A measurement `z = H δ + ν`, `ν ~ N(0, σ² I_m)`, is a type implementing [`Measurement`]: its
//! observation matrix H ([`Observation`]), its noise σ, and — for estimation from recorded
//! data — how its innovation is formed from the navigation state and the recorded value, and
//! for the truth simulator the value an ideal reference gives. The filter's Joseph update,
//! the information analysis, the greedy designer and the estimator all take a
//! `&dyn Measurement`; a fixture says which measurements it offers and when
//! ([`crate::fixture::Fixture::schedule`]).
//!
//! Kinds here, each observing one navigation block directly (`H = [0 … I₃ … 0]`):
//! * [`PositionFix`]: `z = x̂ − x_ref` (m), the centrifuge's position fixes;
//! * [`ZeroVelocity`]: `z = v̂ − v_ref` (m/s), a zero-velocity update of an IMU at rest on a
//!   table (`v_ref` the site's velocity in E, zero);
//! * [`AttitudeFix`]: `z = φ̂`, the attitude error against a reference attitude (rad), e.g. a
//!   rate table's encoders: with `Ĉ = (I − [φ×]) C`, `φ = log(C_ref Ĉᵀ)` for the reference
//!   `C_ref = C_P^E` (recorded as its rotation vector).
//!
//! # Adding a measurement
//!
//! A new kind is one type implementing [`Measurement`]; a fixture offers it by listing it in
//! its `measurements()` and scheduling it. No engine changes. For example a velocity fix of a
//! track whose reference velocity is recorded:
//!
//! ```
//! use nalgebra::DVector;
//! use slewcal::model::kinematics::NavState;
//! use slewcal::model::measurement::{Measurement, Observation};
//! use slewcal::model::state::nav;
//!
//! #[derive(Debug)]
//! struct VelocityFix {
//!     sigma_m_s: f64,
//! }
//!
//! impl Measurement for VelocityFix {
//!     fn kind(&self) -> &'static str {
//!         "velocity_fix"
//!     }
//!     fn observation(&self) -> Observation {
//!         Observation::NavBlock { row: nav::VELOCITY_ROW }
//!     }
//!     fn sigma(&self) -> f64 {
//!         self.sigma_m_s
//!     }
//!     fn unit(&self) -> &'static str {
//!         "m/s"
//!     }
//!     fn residual(&self, nav: &NavState, recorded: &DVector<f64>) -> DVector<f64> {
//!         DVector::from_column_slice((nav.v_e - recorded.fixed_rows::<3>(0)).as_slice())
//!     }
//!     fn ideal_value(&self, truth: &NavState) -> DVector<f64> {
//!         DVector::from_column_slice(truth.v_e.as_slice())
//!     }
//! }
//!
//! let m = VelocityFix { sigma_m_s: 0.01 };
//! assert_eq!(m.dim(), 3);
//! ```

use crate::model::kinematics::NavState;
use crate::model::state::{nav, NAV_DIM};
use nalgebra::{DMatrix, DVector, UnitQuaternion};
use std::fmt::Debug;

/// Which combination of the state a measurement observes.
#[derive(Debug, Clone, PartialEq)]
pub enum Observation {
    /// Three consecutive navigation states seen directly, `H = [0 … I₃ … 0]` with the identity
    /// at rows `row..row + 3` of the navigation block (position, velocity or attitude). The
    /// engines use this structure: the update is two rank-3 corrections, the designer scores
    /// only these rows of Φ.
    NavBlock { row: usize },
    /// A general `m × n` H (n the full state dimension).
    Dense(DMatrix<f64>),
}

impl Observation {
    /// The number of rows m of H.
    pub fn dim(&self) -> usize {
        match self {
            Observation::NavBlock { .. } => 3,
            Observation::Dense(h) => h.nrows(),
        }
    }

    /// `H x` for a vector `x_nav` of the nine navigation states alone (the instrument part
    /// zero), without forming H.
    pub fn of_navigation(&self, x_nav: &nalgebra::SVector<f64, NAV_DIM>) -> DVector<f64> {
        match self {
            Observation::NavBlock { row } => {
                DVector::from_column_slice(x_nav.fixed_rows::<3>(*row).as_slice())
            }
            Observation::Dense(h) => h.columns(0, NAV_DIM) * x_nav,
        }
    }

    /// H as a dense `m × n` matrix (for reference computations and the general path).
    pub fn matrix(&self, n: usize) -> DMatrix<f64> {
        match self {
            Observation::NavBlock { row } => {
                let mut h = DMatrix::zeros(3, n);
                for i in 0..3 {
                    h[(i, row + i)] = 1.0;
                }
                h
            }
            Observation::Dense(h) => h.clone(),
        }
    }
}

/// A measurement model (see the module doc).
pub trait Measurement: Debug + Send + Sync {
    /// What it is, e.g. `position_fix` (for messages and summaries).
    fn kind(&self) -> &'static str;
    /// Its H.
    fn observation(&self) -> Observation;
    /// 1σ of the noise of each of its m components: `R = σ² I_m`.
    fn sigma(&self) -> f64;
    /// The unit of its components and of [`Measurement::sigma`] (`m`, `m/s`, `rad`).
    fn unit(&self) -> &'static str;
    /// The innovation `z = h(x̂) − y` for the navigation state `nav` and a recorded value `y`
    /// (m components), in the sign of the error state (`δ = estimate − truth`).
    fn residual(&self, nav: &NavState, recorded: &DVector<f64>) -> DVector<f64>;
    /// What an ideal reference records when the truth is `truth` (the truth simulator adds
    /// the noise): the `y` for which [`Measurement::residual`] of the truth is zero.
    fn ideal_value(&self, truth: &NavState) -> DVector<f64>;
    /// The number of components m.
    fn dim(&self) -> usize {
        self.observation().dim()
    }
}

fn vector(v: &nalgebra::Vector3<f64>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

fn three(v: &DVector<f64>) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(v[0], v[1], v[2])
}

/// A 3-D position fix `z = x̂ − x_ref` (eq. 2.8–2.10), `R = σ_p² I`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    pub sigma_m: f64,
}

impl PositionFix {
    pub const KIND: &'static str = "position_fix";
}

impl Measurement for PositionFix {
    fn kind(&self) -> &'static str {
        Self::KIND
    }
    fn unit(&self) -> &'static str {
        "m"
    }
    fn observation(&self) -> Observation {
        Observation::NavBlock {
            row: nav::POSITION_ROW,
        }
    }
    fn sigma(&self) -> f64 {
        self.sigma_m
    }
    fn residual(&self, nav: &NavState, recorded: &DVector<f64>) -> DVector<f64> {
        vector(&(nav.x_e - three(recorded)))
    }
    fn ideal_value(&self, truth: &NavState) -> DVector<f64> {
        vector(&truth.x_e)
    }
}

/// A zero-velocity update `z = v̂ − v_ref`, `R = σ_v² I`: the IMU at rest on the site, whose
/// reference velocity in E is recorded (zero for a static site).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZeroVelocity {
    pub sigma_m_s: f64,
}

impl ZeroVelocity {
    pub const KIND: &'static str = "zero_velocity";
}

impl Measurement for ZeroVelocity {
    fn kind(&self) -> &'static str {
        Self::KIND
    }
    fn unit(&self) -> &'static str {
        "m/s"
    }
    fn observation(&self) -> Observation {
        Observation::NavBlock {
            row: nav::VELOCITY_ROW,
        }
    }
    fn sigma(&self) -> f64 {
        self.sigma_m_s
    }
    fn residual(&self, nav: &NavState, recorded: &DVector<f64>) -> DVector<f64> {
        vector(&(nav.v_e - three(recorded)))
    }
    fn ideal_value(&self, truth: &NavState) -> DVector<f64> {
        vector(&truth.v_e)
    }
}

/// An attitude fix against a reference attitude `C_ref = C_P^E`, recorded as its rotation
/// vector (rad): `z = φ̂ = log(C_ref Ĉᵀ)` (since `Ĉ = (I − [φ×]) C`), `R = σ² I`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeFix {
    pub sigma_rad: f64,
}

impl Measurement for AttitudeFix {
    fn kind(&self) -> &'static str {
        "attitude_fix"
    }
    fn unit(&self) -> &'static str {
        "rad"
    }
    fn observation(&self) -> Observation {
        Observation::NavBlock {
            row: nav::ATTITUDE_ROW,
        }
    }
    fn sigma(&self) -> f64 {
        self.sigma_rad
    }
    fn residual(&self, nav: &NavState, recorded: &DVector<f64>) -> DVector<f64> {
        let c_ref = UnitQuaternion::from_scaled_axis(three(recorded));
        vector(&(c_ref * nav.q_p_to_e.inverse()).scaled_axis())
    }
    fn ideal_value(&self, truth: &NavState) -> DVector<f64> {
        vector(&truth.q_p_to_e.scaled_axis())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn state() -> NavState {
        NavState {
            x_e: Vector3::new(1.5e6, -4.4e6, 4.3e6),
            v_e: Vector3::new(3.0, -2.0, 0.5),
            q_p_to_e: UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.2, 2.0)),
        }
    }

    /// `of_navigation` is `H [x; 0]` with H written out densely.
    #[test]
    fn of_navigation_is_h_times_the_navigation_part() {
        let x = nalgebra::SVector::<f64, NAV_DIM>::from_fn(|i, _| (i as f64 + 1.0).sin());
        let n = NAV_DIM + 4;
        let mut full = DVector::zeros(n);
        full.rows_mut(0, NAV_DIM).copy_from(&x);
        let dense = DMatrix::from_fn(2, n, |i, j| (i * n + j) as f64 * 0.1 - 0.7);
        for o in [
            Observation::NavBlock { row: 3 },
            Observation::NavBlock { row: 6 },
            Observation::Dense(dense),
        ] {
            assert_eq!(o.of_navigation(&x), o.matrix(n) * &full);
        }
    }

    /// The residual of the truth against its own ideal value is zero, and a small error δ of
    /// the observed block comes out as `H δ` to first order, in the error state's sign.
    #[test]
    fn xval_residuals_are_h_times_the_error() {
        let truth = state();
        let kinds: Vec<Box<dyn Measurement>> = vec![
            Box::new(PositionFix { sigma_m: 1e-3 }),
            Box::new(ZeroVelocity { sigma_m_s: 1e-3 }),
            Box::new(AttitudeFix { sigma_rad: 1e-4 }),
        ];
        let delta = Vector3::new(2e-7, -3e-7, 1e-7);
        for m in &kinds {
            let y = m.ideal_value(&truth);
            assert!(m.residual(&truth, &y).norm() < 1e-9, "{}", m.kind());
            let Observation::NavBlock { row } = m.observation() else {
                panic!("a block")
            };
            let mut est = truth;
            match row {
                nav::POSITION_ROW => est.x_e += delta,
                nav::VELOCITY_ROW => est.v_e += delta,
                _ => {
                    // Ĉ = (I − [φ×]) C, to first order exp(−[φ×]) C.
                    est.q_p_to_e = UnitQuaternion::from_scaled_axis(-delta) * truth.q_p_to_e
                }
            }
            let z = m.residual(&est, &y);
            let h = m.observation().matrix(NAV_DIM);
            let mut d = DVector::zeros(NAV_DIM);
            d.rows_mut(row, 3).copy_from(&delta);
            let want = &h * d;
            let tol = if row == nav::ATTITUDE_ROW {
                1e-12
            } else {
                1e-8
            };
            assert!((z - want).norm() < tol, "{}", m.kind());
        }
    }
}
