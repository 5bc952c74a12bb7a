//! # slewcal
//!
//! Design and judge IMU calibration maneuvers on a centrifuge or a rate table: a linear
//! covariance analysis of the 33-state inertial error model of Becker (2005), *Approaches to
//! Optimal Inertial Instrument Calibration using Slewing* (MIT), as pinned down by the project's
//! `MODEL.md`, and of the richer models of rate-table tools (PSINS's systematic calibration).
//!
//! The library computes; it never prints, never writes files and never names a CLI flag.
//! Its modules stand on floors: each imports only from the floors below it (no import
//! circles), and each module's doc says what it owns, which equations it implements and which
//! trait a new kind implements.
//!
//! | floor | module | owns |
//! |---|---|---|
//! | 1 | [`numerics`] | one of each numerical tool: Gauss–Legendre rules, RK4 step, Brent roots, golden-section and Nelder–Mead minimization, the AVX2 dispatch |
//! | 2 | [`model`] | the Earth ([`model::earth`]), the thesis notation (eq. 2.16–2.18), the error-state layout of named blocks ([`model::state`]), the instrument error terms behind [`model::instrument::ErrorTerm`] (the thesis's and the rate table's, blocks of 1 to 9 states, with the field's display units), the linearized error dynamics F, Φ, Q (eq. 2.6–2.15; [`model::dynamics`]), the reference kinematics, and the measurement models behind [`model::measurement::Measurement`] |
//! | 3 | [`fixture`] | where the IMU is and which measurements its reference offers when, behind [`fixture::Fixture`] (the centrifuge, eq. 2.4–2.5; the rate table with zero-velocity updates) |
//! | 3 | [`maneuver`] | platform attitude profiles behind [`maneuver::AttitudeProfile`]: stabilized, six-position, baseball stitch, ramped rate histories with reorientations, a rate table's rotations about body axes |
//! | 4 | [`filter`] | the covariance filter of a calibration: grid, structured propagation, the one Joseph update, the run loop shared with the estimator, and the dense textbook filter it is checked against ([`mod@filter::reference`]) |
//! | 4 | [`mission`] | the ballistic flight, its range solution, the miss covectors (eq. 2.19–2.31), index, CEP and budget |
//! | 5 | [`analysis`] | prior-free information and unobservable combinations (eq. 4.8, 4.11, 4.15, 4.17–4.21) |
//! | 5 | [`design`] | maneuver designers behind [`design::Designer`] (the greedy optimal slew, §5.1), the public mission-index objective, the §3.3 orientation design |
//! | 5 | [`sim`] | the nonlinear truth: strapdown navigation, the simulator, recorded-data files and data sets ([`sim::files`]: names, `truth.json`, `estimate.json`), static intervals and ZUPTs, the estimator on recorded data (closed loop or iterated passes), consistency tests, Monte Carlo |
//! | 6 | [`handheld`] | calibration without a fixture (issue 25): imu_tk's static detector, the batch fit of its two costs by Levenberg–Marquardt with a Gauss–Newton covariance, its `.calib` files, hand-held sequences |
//! | 7 | [`scenario`] | the scenario file: every key declared once with its doc, default and range; the typed catalogues of fixtures, calibrations and missions (of error terms: `model::instrument::terms`); the factory of the system; a scenario read from its file ([`scenario::file`]) |
//! | 8 | [`noise`] | noise identification of a record at rest: the overlapping Allan deviation of the six channels, its confidence intervals, the IEEE Std 952 terms (Q, N, B, K, R) by slope lines and by a nonnegative least-squares fit, `allan.json`, the `[noise]` snippet and Kalibr's `imu.yaml` |
//! | 8 | [`study`] | running a scenario's calibrations and missions and summarizing them; the study directory's file names and CSV texts ([`study::files`]) |
//! | 9 | [`schemas`] | the JSON Schemas of `calibration.json`, `summary.json`, `estimate.json` and the Monte Carlo report, generated from their types (`docs/schemas/`) |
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
pub mod handheld;
pub mod maneuver;
pub mod mission;
pub mod model;
pub mod noise;
pub mod numerics;
pub mod progress;
pub mod scenario;
pub mod schemas;
pub mod sim;
pub mod study;
