//! # slewcal
//!
//! Design and judge IMU calibration maneuvers on a centrifuge: a linear covariance analysis of
//! the 33-state inertial error model of Becker (2005), *Approaches to Optimal Inertial
//! Instrument Calibration using Slewing* (MIT), as pinned down by the project's `MODEL.md`.
//!
//! The library computes; it never prints and never writes files. Modules, one per concept:
//!
//! | module | owns |
//! |---|---|
//! | [`notation`] | the thesis's `[a×]`, `û`, `ũ` (eq. 2.16–2.18) |
//! | [`earth`] | WGS-84, NED basis, Earth rate, point-mass gravity and gradient |
//! | [`state`] | the error-state layout: named blocks with index ranges |
//! | [`instrument`] | instrument error terms `δ = b + E(s,m,n) u` behind a trait |
//! | [`fixture`] | the centrifuge and its position fixes (eq. 2.4–2.5) |
//! | [`attitude`] | platform attitude profiles: stabilized, six-position, baseball stitch |
//! | [`dynamics`] | F (eq. 2.15 / MODEL.md), Φ per step (eq. 2.13), Q |
//! | [`filter`] | the covariance filter: grid, structured propagation, Joseph update |
//! | [`mission`] | the ballistic flight, miss covectors (eq. 2.19–2.31), index, CEP, budget |
//! | [`analysis`] | prior-free information, unobservable combinations (eq. 4.8–4.21) |
//! | [`orient`] | the constant orientation of a zero-mean slew, W and its bound (eq. 3.12–3.16) |
//! | [`truth`] | nonlinear strapdown navigation, the reference of the linear model |
//! | [`recorded`] | recorded data: the IMU CSV (rates or increments) and the fixes CSV, with errors naming line and column |
//! | [`sim::files`] | a recorded-data set's files: names, `truth.json`, `estimate.json`, reading the IMU and fixes files by path |
//! | [`sensor`] | the truth simulator: true motion, injected instrument errors, white noise (VRW/ARW), noisy fixes |
//! | [`estimate`] | strapdown navigation from recorded readings and the closed-loop error-state Kalman filter |
//! | [`consistency`] | whether a result fits its model: NIS, residual and prior tests of an estimate; χ² quantiles |
//! | [`montecarlo`] | Monte Carlo of simulate + estimate against the covariance analysis: NEES, RMS, mission miss |
//! | [`scenario`] | the scenario file: every value, defaults, validation |
//! | [`scenario::file`] | a scenario read from its file, with `replay.file` resolved beside it |
//! | [`study`] | running a scenario's calibrations and summarizing them |
//! | [`study::files`] | the study directory's and the Monte Carlo's file names and CSV texts |
//!
//! ```
//! use slewcal::scenario::Scenario;
//! let scenario = Scenario::default();
//! let study = slewcal::study::run_study(&scenario).unwrap();
//! let dwell = &study.calibrations[0];
//! assert_eq!(dwell.name, "six_position");
//! assert_eq!(dwell.record.n_fixes, 74);
//! // The dwell keeps ω = 0, so gyro scale factor is not observed at all.
//! let i = study.layout.index_of("gyro_scale_factor_x").unwrap();
//! assert_eq!(dwell.record.final_sigma()[i], dwell.record.sigma[0][i]);
//! ```

pub mod analysis;
pub mod design;
pub mod filter;
pub mod fixture;
pub mod maneuver;
pub mod mission;
pub mod model;
pub mod numerics;
pub mod scenario;
pub mod sim;
pub mod study;
