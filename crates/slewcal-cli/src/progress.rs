//! Progress on long commands: a bar on stderr when stderr is a terminal and `--quiet` is not
//! given; nothing otherwise (so pipes, CI logs and `--json` output stay clean).
//!
//! The library never prints; long library calls take a "one unit done" callback that returns
//! whether to go on (`slewcal::progress`), and the CLI passes [`Progress::tick_on`] through
//! it: the command line never stops a run (Ctrl-C ends the process).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar that is hidden unless stderr is a terminal and the user did not ask for
/// `--quiet`.
pub struct Progress {
    bar: ProgressBar,
}

/// The time left, estimated from the average pace so far (elapsed × units left / units
/// done), as ` (about N s left)`; nothing until 5 % of the units and 1 s have passed, when too
/// little is known. (indicatif's own `{eta}` follows the recent rate, which early on read
/// "1 s" with 3 s of a 5 s run still to go.)
pub fn remaining_text(pos: u64, len: u64, elapsed: std::time::Duration) -> String {
    let secs = elapsed.as_secs_f64();
    if len == 0 || pos >= len || pos * 20 < len || secs < 1.0 {
        return String::new();
    }
    let left = secs * (len - pos) as f64 / pos as f64;
    format!(" (about {:.0} s left)", left.max(1.0))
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
                    "{prefix:>12} [{elapsed_precise}] {wide_bar} {pos}/{len}{remaining}",
                )
                .expect("valid template")
                .with_key(
                    "remaining",
                    |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let text = remaining_text(s.pos(), s.len().unwrap_or(0), s.elapsed());
                        let _ = w.write_str(&text);
                    },
                ),
            );
            // Redraw while a slow unit runs, so the elapsed time and the estimate move.
            bar.enable_steady_tick(std::time::Duration::from_millis(250));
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

    /// A bar of `len` figures being drawn (`slewcal study` and `slewcal report`).
    pub fn figures(len: usize, quiet: bool) -> Progress {
        Progress::new(len as u64, "figures", quiet)
    }

    /// One unit done (safe to call from rayon workers).
    pub fn tick(&self) {
        self.bar.inc(1);
    }

    /// One unit done, and go on: the library's callback (safe to call from rayon workers).
    pub fn tick_on(&self) -> std::ops::ControlFlow<()> {
        self.tick();
        std::ops::ControlFlow::Continue(())
    }

    /// A shared "one unit done, go on" callback for a library call that keeps it
    /// (`slewcal::design::EvaluationProgress`).
    pub fn ticker(&self) -> slewcal::design::EvaluationProgress {
        let bar = self.bar.clone();
        std::sync::Arc::new(move || {
            bar.inc(1);
            std::ops::ControlFlow::Continue(())
        })
    }

    /// Remove the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::remaining_text;
    use std::time::Duration;

    #[test]
    fn remaining_time_follows_the_average_pace_and_waits_for_data() {
        let s = Duration::from_secs_f64;
        // 3 s for 60 % of the units: 2 s left.
        assert_eq!(remaining_text(60, 100, s(3.0)), " (about 2 s left)");
        // 3 s for 3 of 5 equal units of a 5 s run.
        assert_eq!(remaining_text(3, 5, s(3.0)), " (about 2 s left)");
        // Too early: under 5 % done, or under a second.
        assert_eq!(remaining_text(4, 100, s(3.0)), "");
        assert_eq!(remaining_text(50, 100, s(0.5)), "");
        // Done, or no length.
        assert_eq!(remaining_text(100, 100, s(3.0)), "");
        assert_eq!(remaining_text(0, 0, s(3.0)), "");
    }
}
