//! The covariance filter of a calibration (MODEL.md "Centrifuge fixture" and "Linearized
//! error dynamics", thesis eq. 2.6–2.13), in parts:
//!
//! * [`system`](System): what a run runs on (Earth, fixture, error model, noise);
//! * [`grid`]: the breakpoints (scheduled measurements, the profile's breaks) and steps;
//! * [`propagate`]: `P ← Φ P Φᵀ + Q` for `Φ = [[Φ_nn, Φ_ni], [0, I]]` in one structured pass;
//! * [`update`]: the Joseph-form update for any [`crate::model::measurement::Measurement`];
//! * [`run`]: the covariance run, its observers, profiles decided as it runs, and the
//!   [`CovarianceLoop`] the estimator shares;
//! * [`reference`](mod@reference): the same filter written densely, the textbook reference the structured run
//!   is checked and benchmarked against.
//!
//! Nothing allocates per step; per measurement only the recorded 1σ vector and the packing
//! buffers of the update's nalgebra `gemm` are allocated.

pub mod grid;
pub mod propagate;
pub mod reference;
pub mod run;
mod system;
pub mod update;

pub use run::{
    run_calibration, run_decided_calibration, CovarianceLoop, DecidedProfile, DecisionContext,
    FilterObserver, Fixed, NoObserver,
};
pub use system::System;

use nalgebra::{DMatrix, DVector};

/// Filter settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    /// Calibration length (s).
    pub duration_s: f64,
    /// Largest integration step (s).
    pub step_s: f64,
    /// The attitude-error axis (E, unit) that is a Schmidt consider state, carried in P and
    /// never corrected by an update ([`update::update_considering`]); `None`: none. The
    /// hand-held filter's heading (about the site's down) is one, so a covariance analysis
    /// that predicts that filter needs it too.
    pub consider_attitude_e: Option<nalgebra::Vector3<f64>>,
}

/// Why a covariance run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error("innovation covariance is not positive definite at t = {t_s:.6} s")]
    InnovationNotPositiveDefinite { t_s: f64 },
    #[error("covariance became non-finite at t = {t_s:.6} s")]
    NonFinite { t_s: f64 },
    #[error("invalid filter configuration: {0}")]
    Config(String),
    /// The observer asked the run to stop ([`FilterObserver::stop_requested`]).
    #[error("{}", crate::progress::CANCELLED)]
    Cancelled,
}

impl FilterError {
    /// A loss of precision (the covariance stopped being positive definite or finite), as
    /// opposed to a configuration the filter refuses.
    pub fn is_numerical(&self) -> bool {
        matches!(
            self,
            Self::InnovationNotPositiveDefinite { .. } | Self::NonFinite { .. }
        )
    }
}

/// What a calibration run leaves.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationRecord {
    /// t = 0 and the time of every fix.
    pub times_s: Vec<f64>,
    /// 1σ of every state at those times (after the update).
    pub sigma: Vec<DVector<f64>>,
    /// Covariance at t = 0.
    pub p_initial: DMatrix<f64>,
    /// Covariance at the end of the calibration (`duration_s`).
    pub p_final: DMatrix<f64>,
    pub duration_s: f64,
    pub n_steps: usize,
    pub n_fixes: usize,
}

impl CalibrationRecord {
    pub fn final_sigma(&self) -> DVector<f64> {
        self.p_final.diagonal().map(f64::sqrt)
    }
}

/// Prior covariance P₀ of the system's error model ([`ErrorModel::prior_covariance`]:
/// `diag(σ₀²)` unless the attitude prior is given in other axes).
///
/// [`ErrorModel::prior_covariance`]: crate::model::instrument::ErrorModel::prior_covariance
pub fn prior_covariance(system: &System) -> DMatrix<f64> {
    system.model.prior_covariance()
}
