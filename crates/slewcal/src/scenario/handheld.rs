//! `[fixture] kind = "handheld"` (issue 25): the IMU put down by hand in one orientation after
//! another, with no fixture (Tedaldi, Pretto and Menegatti's method, imu_tk). The `[handheld]`
//! section holds:
//!
//! * imu_tk's static detector ([`crate::handheld::detect`]): window, initial rest, the range of
//!   threshold multiples tried, the shortest static kept;
//! * the planned sequence that `simulate` and `study` fly ([`crate::handheld::sequence`]): a
//!   seeded random sequence of `orientations`, with dwells, rotations, a rate cap and the
//!   hand's translation;
//! * the zero-velocity updates while static.
//!
//! The fixture it builds is [`crate::fixture::Handheld`] on the planned sequence; the
//! calibration that flies the same sequence is `handheld_sequence`.

use super::fixture::{FixtureKind, MAX_MEASUREMENTS};
use super::rate_table::site_and_earth;
use super::{show, Scenario, ScenarioError};
use crate::fixture::Fixture;
use crate::handheld::sequence::{random_sequence, HandheldSequence, SequenceOptions};
use crate::handheld::DetectorOptions;
use crate::section;
use crate::sim::static_intervals::ZuptSpec;

section! {
    /// A hand-held calibration (issue 25): imu_tk's static detector, the planned sequence that
    /// simulate and study fly, and the zero-velocity updates while static; the site is
    /// `[site]`.
    pub struct HandheldSection = "handheld" {
        /// the static detector's window: the accelerometer's variance is taken over this many
        /// seconds centred on each sample (at least 11 samples; imu_tk: 101 samples)
        pub window_s: f64 = 1.0, range closed(0.01, 60.0);
        /// the rest at the start of the record that sets the detector's thresholds (s)
        pub initial_rest_s: f64 = 50.0, range closed(1.0, 3600.0);
        /// the least threshold multiple of the initial rest's variance tried, an integer
        pub threshold_multiple_min: u32 = 2, range closed(1.0, 1000.0);
        /// the greatest threshold multiple tried (the one whose accelerometer fit leaves the
        /// least residual is kept), an integer
        pub threshold_multiple_max: u32 = 10, range closed(1.0, 1000.0);
        /// the shortest static interval kept (s)
        pub min_static_s: f64 = 0.5, range closed(0.01, 3600.0);
        /// orientations of the planned sequence, the initial rest's included, an integer
        pub orientations: u32 = 36, range closed(2.0, 10000.0);
        /// how long the planned sequence rests before its first rotation (s)
        pub sequence_rest_s: f64 = 55.0, range closed(0.0, 1e5);
        /// the shortest planned dwell (each is drawn between dwell_min_s and dwell_max_s, s)
        pub dwell_min_s: f64 = 2.0, range closed(0.01, 1e5);
        /// the longest planned dwell (s)
        pub dwell_max_s: f64 = 4.0, range closed(0.01, 1e5);
        /// the shortest planned rotation (each is drawn between rotation_min_s and
        /// rotation_max_s, s)
        pub rotation_min_s: f64 = 1.0, range closed(0.01, 1e4);
        /// the longest planned rotation (s)
        pub rotation_max_s: f64 = 2.0, range closed(0.01, 1e4);
        /// the fastest mean rate of a planned rotation (°/s; a longer angle takes longer)
        pub max_rate_deg_s: f64 = 200.0, range above(0.0, 5000.0);
        /// the hand's translation bound per axis during a rotation (m)
        pub translation_m: f64 = 0.05, range closed(0.0, 10.0);
        /// time constant of the zero-phase smoothing of each rotation (s)
        pub smoothing_s: f64 = 0.02, range closed(0.0, 10.0);
        /// seed of the planned random sequence, an integer
        pub seed: u32 = 1, range closed(0.0, 1e8);
        /// zero-velocity updates per second while static
        pub zupt_rate_hz: f64 = 10.0, range above(0.0, 1000.0);
        /// 1σ of each axis of a zero-velocity update (m/s)
        pub zupt_sigma_m_s: f64 = 1e-3, range closed(1e-9, 10.0);
        /// the IMU counts as static while its rate relative to the site is at most this
        /// (rad/s; default 20 °/h)
        pub static_rate_limit_rad_s: f64 = 20.0 / 3600.0 * std::f64::consts::PI / 180.0,
            range closed(0.0, 1.0);
    }
}

impl HandheldSection {
    /// The detector's options.
    pub fn detector(&self) -> DetectorOptions {
        DetectorOptions {
            window_s: self.window_s,
            initial_rest_s: self.initial_rest_s,
            multiple_min: self.threshold_multiple_min,
            multiple_max: self.threshold_multiple_max,
            min_static_s: self.min_static_s,
        }
    }

    /// The planned sequence: drawn from `seed`.
    pub fn sequence(&self) -> HandheldSequence {
        let opts = SequenceOptions {
            orientations: self.orientations as usize,
            initial_rest_s: self.sequence_rest_s,
            dwell_s: (self.dwell_min_s, self.dwell_max_s),
            rotation_s: (self.rotation_min_s, self.rotation_max_s),
            max_rate_deg_s: self.max_rate_deg_s,
            translation_m: self.translation_m,
            smoothing_s: self.smoothing_s,
        };
        random_sequence(&opts, &mut crate::sim::sensor::run_rng(self.seed as u64, 0))
    }
}

/// The hand-held fixture (`[handheld]`, `[site]`).
pub struct HandheldKind;

impl FixtureKind for HandheldKind {
    fn name(&self) -> &'static str {
        "handheld"
    }

    fn doc(&self) -> &'static str {
        "no fixture: the IMU put down by hand in one orientation after another, zero-velocity \
         updates while static ([handheld], [site])"
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let h = &s.handheld;
        let pairs = [
            (
                "threshold_multiple",
                h.threshold_multiple_min as f64,
                h.threshold_multiple_max as f64,
            ),
            ("dwell", h.dwell_min_s, h.dwell_max_s),
            ("rotation", h.rotation_min_s, h.rotation_max_s),
        ];
        for (name, lo, hi) in pairs {
            let (min, max) = if name == "threshold_multiple" {
                (
                    format!("handheld.{name}_min"),
                    format!("handheld.{name}_max"),
                )
            } else {
                (
                    format!("handheld.{name}_min_s"),
                    format!("handheld.{name}_max_s"),
                )
            };
            if lo > hi {
                return Err(ScenarioError::Keys {
                    keys: vec![min, max],
                    message: format!(
                        "the least ({}) is above the greatest ({}); allowed: min ≤ max",
                        show(lo),
                        show(hi)
                    ),
                });
            }
        }
        let c = &s.calibration;
        if c.duration_s * h.zupt_rate_hz > MAX_MEASUREMENTS {
            return Err(ScenarioError::Keys {
                keys: vec![
                    "calibration.duration_s".into(),
                    "handheld.zupt_rate_hz".into(),
                ],
                message: format!(
                    "{} zero-velocity updates; allowed: at most {MAX_MEASUREMENTS:e}",
                    show((c.duration_s * h.zupt_rate_hz).floor())
                ),
            });
        }
        if c.step_s > 1.0 / h.zupt_rate_hz {
            return Err(ScenarioError::range(
                "calibration.step_s",
                show(c.step_s),
                format!(
                    "step_s ≤ the ZUPT interval 1/handheld.zupt_rate_hz = {} s",
                    show(1.0 / h.zupt_rate_hz)
                ),
            ));
        }
        Ok(())
    }

    fn build(&self, s: &Scenario) -> Box<dyn Fixture> {
        let h = &s.handheld;
        let (site, earth) = site_and_earth(s);
        Box::new(h.sequence().fixture(
            &site,
            earth,
            h.zupt_rate_hz,
            h.zupt_sigma_m_s,
            h.static_rate_limit_rad_s,
        ))
    }

    fn zupt_spec(&self, s: &Scenario) -> Option<ZuptSpec> {
        let h = &s.handheld;
        Some(ZuptSpec {
            rate_hz: h.zupt_rate_hz,
            detector_window_s: h.window_s,
            detector_rate_limit_rad_s: h.static_rate_limit_rad_s,
        })
    }
}
