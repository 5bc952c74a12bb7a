//! Progress callbacks and Ctrl-C: [`Callback`] turns a Python `progress(n)` into the
//! library's tick, and runs the library call on a thread of its own while the calling thread
//! polls Python's signal handlers; [`run_with_progress`] is that sequence for one library
//! call.

use pyo3::prelude::*;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// The progress callback as a library callback, told after every unit of work (from the
/// thread running the library call or from its worker threads; the calling thread waits in
/// [`Callback::run`]).
///
/// Each tick takes the GIL, numbers itself (so the numbers count up in the order the ticks get
/// the GIL) and calls `progress(n)`. The first error — an exception of the callback, or the
/// KeyboardInterrupt that Ctrl-C raises on the waiting main thread — is kept, the callback is
/// not called again, and every later tick returns `Break`: the library stops the run at its
/// next unit and returns its `Cancelled` error, and [`Callback::raise`] raises the kept error
/// instead. Without a callback a tick only says whether to stop.
pub(crate) struct Callback {
    callback: Option<PyObject>,
    /// Set by the first error: later ticks return `Break` at once, without the GIL.
    failed: AtomicBool,
    /// The first error.
    error: Mutex<Option<PyErr>>,
    /// Ticks numbered so far; only changed under the GIL.
    count: AtomicU64,
}

/// How often the waiting thread runs Python's signal handlers.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(20);

impl Callback {
    fn new(callback: Option<PyObject>) -> Arc<Self> {
        Arc::new(Callback {
            callback,
            failed: AtomicBool::new(false),
            error: Mutex::new(None),
            count: AtomicU64::new(0),
        })
    }

    /// Keep `e` if it is the first error; from now on every tick stops the run.
    fn fail(&self, e: PyErr) {
        let mut error = self.error.lock().expect("not poisoned");
        if !self.failed.swap(true, Ordering::AcqRel) {
            *error = Some(e);
        }
    }

    pub(crate) fn tick(&self) -> ControlFlow<()> {
        if self.failed.load(Ordering::Acquire) {
            return ControlFlow::Break(());
        }
        let Some(cb) = &self.callback else {
            return ControlFlow::Continue(());
        };
        Python::with_gil(|py| {
            // Another tick may have failed while this one waited for the GIL.
            if self.failed.load(Ordering::Acquire) {
                return;
            }
            let n = self.count.fetch_add(1, Ordering::Relaxed) + 1;
            if let Err(e) = cb.call1(py, (n,)) {
                // Dropped here, with the GIL, if another call (run while this one let go of
                // the GIL) failed first.
                self.fail(e);
            }
        });
        if self.failed.load(Ordering::Acquire) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// Run `work` (the library call, which gets the ticks) on a thread of its own while this
    /// thread, without the GIL, waits for it and every [`SIGNAL_POLL`] runs Python's signal
    /// handlers (they run only on Python's main thread): a KeyboardInterrupt stops the run at
    /// its next tick.
    fn run<T: Send>(&self, py: Python<'_>, work: impl FnOnce() -> T + Send) -> T {
        let done = (Mutex::new(false), std::sync::Condvar::new());
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let out = work();
                *done.0.lock().expect("not poisoned") = true;
                done.1.notify_all();
                out
            });
            // Until the work is done (or has panicked: then it is finished, not done).
            while !worker.is_finished() {
                let finished = py.allow_threads(|| {
                    let guard = done.0.lock().expect("not poisoned");
                    let (guard, _) = done
                        .1
                        .wait_timeout_while(guard, SIGNAL_POLL, |finished| !*finished)
                        .expect("not poisoned");
                    *guard
                });
                if finished {
                    break;
                }
                if let Err(e) = py.check_signals() {
                    self.fail(e);
                }
            }
            match worker.join() {
                Ok(out) => out,
                Err(panic) => std::panic::resume_unwind(panic),
            }
        })
    }

    fn raise(&self) -> PyResult<()> {
        match self.error.lock().expect("not poisoned").take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// Run the library call `work` (it gets the callback to tick) with [`Callback::run`], then
/// raise the callback's kept error if there is one (the exception of `progress`, or the
/// KeyboardInterrupt), else the call's own error as a ValueError.
pub(crate) fn run_with_progress<T: Send, E: std::fmt::Display + Send>(
    py: Python<'_>,
    progress: Option<PyObject>,
    work: impl FnOnce(&Arc<Callback>) -> Result<T, E> + Send,
) -> PyResult<T> {
    run_with_progress_raising(py, progress, |cb| {
        work(cb).map_err(crate::convert::value_error)
    })
}

/// [`run_with_progress`] for a `work` that makes its own Python errors: the callback's kept
/// error first, else `work`'s error as it is.
pub(crate) fn run_with_progress_raising<T: Send>(
    py: Python<'_>,
    progress: Option<PyObject>,
    work: impl FnOnce(&Arc<Callback>) -> PyResult<T> + Send,
) -> PyResult<T> {
    let cb = Callback::new(progress);
    let result = cb.run(py, || work(&cb));
    cb.raise()?;
    result
}
