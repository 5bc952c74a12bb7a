//! The ballistic mission and its miss covectors (thesis §2.4, eq. 2.19–2.31; MODEL.md
//! "Mission and covector").
//!
//! A vehicle is flown from the launch site to impact, its launch elevation solved for a
//! requested ground range, and the downrange and crossrange misses at impact are carried back
//! to launch as covectors of the 33-state error model; with a calibrated instrument covariance
//! they give the mission index of Figures 6-9 and 6-10, the 1σ misses and the CEP. The parts:
//!
//! * [`flight`]: [`FlightSpec`], [`fly`] (eq. 2.19–2.20, adaptive RK4 with burnout and impact
//!   located as events), the flight's nodes and their dense output, [`geodesic_range_m`].
//! * [`range`]: [`solve_for_range`], the launch elevation for a WGS-84 geodesic ground range
//!   on the lofted branch.
//! * [`covector`]: the impact frame ([`MissAxes`]), the two miss forms ([`CovectorForm`],
//!   eq. 2.22–2.23 and 2.28–2.29), the platform during the flight ([`MissionPlatform`]) and
//!   the backward sweep `λ(t) = Φᵀ(t_f, t) λ(t_f)` ([`propagate_covectors`], eq. 2.31;
//!   [`miss_covectors`], [`MissCovectors`], [`MissionRun`]).
//! * [`statistics`]: what an instrument covariance leaves of the miss ([`MissStatistics`]:
//!   index, 1σ, correlation, [`cep_m`] by [`probability_within`]), and [`budget_m2`], the
//!   miss variance split by error block.
//!
//! The solvers and quadrature rules they use are [`crate::numerics`]'s.

pub mod covector;
pub mod flight;
pub mod range;
pub mod statistics;

pub use covector::{
    miss_covectors, propagate_covectors, CovectorConfig, CovectorForm, MissAxes, MissCovectors,
    MissionPlatform, MissionRun,
};
pub use flight::{
    fly, geodesic_range_m, thrust_m_s2, thrust_vector, Flight, FlightNode, FlightSpec,
};
pub use range::solve_for_range;
pub use statistics::{budget_m2, cep_m, instrument_part, probability_within, MissStatistics};

/// Why a mission could not be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    #[error(
        "a launch at {elevation_deg:.3}° elevation never reaches the burnout altitude of \
         {burnout_altitude_m} m (it tips over under thrust and lands after {t_s:.1} s)"
    )]
    NoBurnout {
        elevation_deg: f64,
        burnout_altitude_m: f64,
        t_s: f64,
    },
    #[error("the flight did not reach impact within {max_time_s} s")]
    NoImpact { max_time_s: f64 },
    #[error(
        "ground range {requested_m:.0} m cannot be reached with this vehicle: reachable \
         {min_m:.0} m … {max_m:.0} m (lofted branch, elevations {max_range_elevation_deg:.2}° … \
         {max_elevation_deg:.2}°)"
    )]
    Unreachable {
        requested_m: f64,
        min_m: f64,
        max_m: f64,
        max_range_elevation_deg: f64,
        max_elevation_deg: f64,
    },
    #[error("covector quadrature: {points} Gauss–Legendre points per step, allowed 1 … {max}")]
    CovectorGaussPoints { points: usize, max: usize },
}
