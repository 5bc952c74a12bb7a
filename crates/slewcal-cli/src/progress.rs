//! Progress on long commands: a bar on stderr when stderr is a terminal and `--quiet` is not
//! given; nothing otherwise (so pipes, CI logs and `--json` output stay clean).
//!
//! The library never prints; long library calls take a `&(dyn Fn() + Sync)` "one unit done"
//! callback, and the CLI passes [`Progress::tick`] through it.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar that is hidden unless stderr is a terminal and the user did not ask for
/// `--quiet`.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar of `len` units labelled `label`.
    pub fn new(len: u64, label: &str, quiet: bool) -> Progress {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden())
        } else {
            let bar = ProgressBar::new(len);
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})",
                )
                .expect("valid template"),
            );
            bar
        };
        bar.set_prefix(label.to_string());
        Progress { bar }
    }

    /// A counter of units whose total is not known in advance (an optimizer's evaluations):
    /// the count and the time elapsed, no ETA.
    pub fn counter(label: &str, unit: &str, quiet: bool) -> Progress {
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::hidden()
        } else {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template(&format!(
                    "{{prefix:>12}} [{{elapsed_precise}}] {{spinner}} {{pos}} {unit}"
                ))
                .expect("valid template"),
            );
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        };
        bar.set_prefix(label.to_string());
        Progress { bar }
    }

    /// One unit done (safe to call from rayon workers).
    pub fn tick(&self) {
        self.bar.inc(1);
    }

    /// A shared "one unit done" callback for a library call that keeps it
    /// (`slewcal::design::EvaluationProgress`).
    pub fn ticker(&self) -> std::sync::Arc<dyn Fn() + Send + Sync> {
        let bar = self.bar.clone();
        std::sync::Arc::new(move || bar.inc(1))
    }

    /// Remove the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
