//! Progress and stopping of long runs. A long library call takes a callback that it tells
//! after every unit of work (a fix of a calibration run, a measurement update of an estimate's
//! filter pass, a block of samples of a simulated record, an objective evaluation of a design,
//! a Monte Carlo run, a covariance run of a table design), from the calling thread or from
//! worker threads. The callback returns [`ControlFlow::Continue`] to go on, or
//! [`ControlFlow::Break`] to stop the run: it stops at its next unit (units begun on other
//! threads finish, those not begun are skipped) and the call returns its error type's
//! `Cancelled` variant. The library never prints; the caller shows the progress.

pub use std::ops::ControlFlow;

/// The message of every `Cancelled` error.
pub const CANCELLED: &str = "cancelled: the progress callback asked the run to stop";

/// The error of a call that has no error but being stopped ([`crate::sim::sensor::simulate_with_progress`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{}", CANCELLED)]
pub struct Cancelled;

/// A callback that never stops a run (for callers without progress).
pub fn go_on() -> ControlFlow<()> {
    ControlFlow::Continue(())
}
