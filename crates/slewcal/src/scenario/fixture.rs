//! The fixture a scenario runs on: `[fixture] kind` picks one of the [`FIXTURES`], each with
//! its own section, its validation (what depends on other keys: its measurement schedule
//! against the calibration's length, step and sample interval) and its factory. A new fixture
//! is one [`FixtureKind`] and one line in [`FIXTURES`] (plus its section's field in the
//! scenario).

use super::{show, Scenario, ScenarioError};
use crate::fixture::{Centrifuge, Fixture};
use crate::section;

section! {
    /// Which fixture carries the IMU.
    pub struct FixtureSection = "fixture" {
        /// the test fixture: {fixtures}
        pub kind: String = "centrifuge".into();
    }
}

section! {
    /// The centrifuge and its position fixes (thesis §2.2).
    pub struct CentrifugeSection = "centrifuge" {
        /// arm radius r_a (m)
        pub arm_length_m: f64 = 10.0, range closed(0.01, 100.0);
        /// arm rate ω_c (rad/s)
        pub arm_rate_rad_s: f64 = 2.6, range above(0.0, 10.0);
        /// position fixes per arm revolution, an integer
        pub fixes_per_revolution: u32 = 6, range closed(1.0, 1000.0);
        /// 1σ of each axis of a position fix (m)
        pub fix_sigma_m: f64 = 1e-3, range closed(1e-6, 100.0);
    }
}

/// A fixture a scenario can name in `fixture.kind`.
pub trait FixtureKind: Sync {
    fn name(&self) -> &'static str;
    /// What it is.
    fn doc(&self) -> &'static str;
    /// Its checks that depend on other keys.
    fn validate(&self, scenario: &Scenario) -> Result<(), ScenarioError>;
    /// The fixture of the scenario.
    fn build(&self, scenario: &Scenario) -> Box<dyn Fixture>;
    /// How an estimate from recorded data on this fixture makes zero-velocity updates; `None`
    /// for a fixture that offers none.
    fn zupt_spec(&self, _scenario: &Scenario) -> Option<crate::sim::static_intervals::ZuptSpec> {
        None
    }
}

/// Every fixture kind, one line each.
pub static FIXTURES: &[&dyn FixtureKind] = &[
    &CentrifugeKind,
    &super::rate_table::RateTableKind,
    &super::handheld::HandheldKind,
];

/// The fixture kind of that name.
pub fn fixture_kind(name: &str) -> Option<&'static dyn FixtureKind> {
    FIXTURES.iter().copied().find(|f| f.name() == name)
}

/// At most this many measurements per calibration (the covariance history keeps every one).
pub const MAX_MEASUREMENTS: f64 = 1e6;

/// The thesis's centrifuge (`[centrifuge]`, `[site]`).
pub struct CentrifugeKind;

impl FixtureKind for CentrifugeKind {
    fn name(&self) -> &'static str {
        "centrifuge"
    }

    fn doc(&self) -> &'static str {
        "the thesis's centrifuge with position fixes ([centrifuge], [site])"
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let c = &s.calibration;
        let f = &s.centrifuge;
        let fix_interval_s =
            std::f64::consts::TAU / (f.fixes_per_revolution as f64 * f.arm_rate_rad_s);
        let interval_text = format!(
            "the fix interval 2π/(centrifuge.fixes_per_revolution · centrifuge.arm_rate_rad_s) \
             = 2π/({} · {} rad/s) = {} s",
            f.fixes_per_revolution,
            show(f.arm_rate_rad_s),
            show(fix_interval_s)
        );
        let keys = || {
            vec![
                "calibration.duration_s".to_string(),
                "centrifuge.arm_rate_rad_s".to_string(),
                "centrifuge.fixes_per_revolution".to_string(),
            ]
        };
        // The fixture's fixes are at k·interval, k ≥ 1, up to duration_s + 1e-9.
        if fix_interval_s > c.duration_s + 1e-9 {
            return Err(ScenarioError::Keys {
                keys: keys(),
                message: format!(
                    "no position fix within the calibration: {interval_text} is longer than \
                     calibration.duration_s = {} s; allowed: a fix interval ≤ duration_s \
                     (at least one fix)",
                    show(c.duration_s)
                ),
            });
        }
        let fixes = (c.duration_s / fix_interval_s).floor();
        if fixes > MAX_MEASUREMENTS {
            return Err(ScenarioError::Keys {
                keys: keys(),
                message: format!(
                    "{} position fixes (calibration.duration_s = {} s over {interval_text}); \
                     allowed: at most {MAX_MEASUREMENTS:e}",
                    show(fixes),
                    show(c.duration_s)
                ),
            });
        }
        if c.step_s > fix_interval_s {
            return Err(ScenarioError::range(
                "calibration.step_s",
                show(c.step_s),
                format!("step_s ≤ {interval_text}"),
            ));
        }
        if 1.0 / s.sensor.rate_hz > fix_interval_s {
            return Err(ScenarioError::range(
                "sensor.rate_hz",
                show(s.sensor.rate_hz),
                format!("a sample interval 1/rate_hz ≤ {interval_text}"),
            ));
        }
        Ok(())
    }

    fn build(&self, s: &Scenario) -> Box<dyn Fixture> {
        let f = &s.centrifuge;
        Box::new(Centrifuge::new(
            s.site_geodetic(),
            f.arm_length_m,
            f.arm_rate_rad_s,
            f.fixes_per_revolution,
            f.fix_sigma_m,
        ))
    }
}
