//! The library's integration tests, one binary (each file of `tests/` used to be its own binary,
//! and each linked the whole library). Every file is a module named as it was, so a test's path
//! starts with its file: `cargo test -p slewcal --test it xval_` runs the cross-checks against
//! an independent reference, `regress_` the pinned figures (each says where they came from),
//! `prop_` the properties. Fixtures stay in `tests/fixtures/`.
//!
//! [`alloc_count`] is the binary's one global allocator: it counts per thread, for the tests
//! that measure their own allocations while others run beside them.

mod alloc_count;
mod prop_imu_memory;
mod prop_long_run;
mod prop_no_allocation_per_step;
mod prop_optimized_slew;
mod prop_readers;
mod prop_scenario_bounds;
mod regress_default_study;
mod xval_adjoint_gradient;
mod xval_allan;
mod xval_compensated_jacobian;
mod xval_dwell_start;
mod xval_estimate;
mod xval_estimate_breaks;
mod xval_floor;
mod xval_greedy_slew;
mod xval_handheld;
mod xval_handheld_filter;
mod xval_imu_formats;
mod xval_information_form;
mod xval_jacobian;
mod xval_measurement_kinds;
mod xval_miss_statistics;
mod xval_mission_covector;
mod xval_mission_flight;
mod xval_montecarlo;
mod xval_observability;
mod xval_orient;
mod xval_psins_accuracy;
mod xval_rate_table;
mod xval_replay;
mod xval_step_transition;
mod xval_strapdown;
mod xval_sweep;
mod xval_unobservable;
mod xval_update_stress;
