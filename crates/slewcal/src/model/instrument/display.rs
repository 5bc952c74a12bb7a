//! The units the field reads instrument errors in: °/h for gyro bias, µg for accelerometer
//! bias, ppm for scale factors, arcsec for misalignments, µg/g² for K2, cm for lever arms, ms
//! for a time offset. A [`DisplayUnit`] is a name and the factor from SI; the states keep SI
//! everywhere else (files, covariances), and tables, the report and summary.json show both.

use std::f64::consts::PI;

/// Standard gravity g₀ (m/s², ISO 80000-3), the g of µg and µg/g².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// arcsec per rad.
const ARCSEC_PER_RAD: f64 = 180.0 / PI * 3600.0;

/// A unit to show a state in: `value_shown = value_si · per_si`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DisplayUnit {
    /// `°/h`, `µg`, `ppm`, ...
    pub name: &'static str,
    /// Display units per SI unit.
    pub per_si: f64,
}

impl DisplayUnit {
    /// The SI unit itself.
    pub const fn si(name: &'static str) -> Self {
        Self { name, per_si: 1.0 }
    }
    pub const PPM: DisplayUnit = DisplayUnit {
        name: "ppm",
        per_si: 1e6,
    };
    pub const ARCSEC: DisplayUnit = DisplayUnit {
        name: "arcsec",
        per_si: ARCSEC_PER_RAD,
    };
    pub const CM: DisplayUnit = DisplayUnit {
        name: "cm",
        per_si: 100.0,
    };
    /// `value_si` in this unit.
    pub fn show(&self, value_si: f64) -> f64 {
        value_si * self.per_si
    }
}

/// The field's unit for a state whose SI unit is `unit` (as the error terms write it); a unit
/// without one is shown as it is.
pub fn display_unit_of(unit: &str) -> DisplayUnit {
    match unit {
        "rad/s" => DisplayUnit {
            name: "°/h",
            per_si: ARCSEC_PER_RAD,
        },
        "m/s^2" => DisplayUnit {
            name: "µg",
            per_si: 1e6 / STANDARD_GRAVITY_M_S2,
        },
        "1" => DisplayUnit::PPM,
        "rad" => DisplayUnit::ARCSEC,
        "s^2/m" => DisplayUnit {
            name: "µg/g²",
            per_si: 1e6 * STANDARD_GRAVITY_M_S2,
        },
        "s" => DisplayUnit {
            name: "ms",
            per_si: 1e3,
        },
        "rad/s/(m/s^2)" => DisplayUnit {
            name: "°/h/g",
            per_si: ARCSEC_PER_RAD * STANDARD_GRAVITY_M_S2,
        },
        other => DisplayUnit::si(static_unit(other)),
    }
}

/// The units the layouts use, as `'static` names (an unknown unit shows as `SI`).
fn static_unit(unit: &str) -> &'static str {
    match unit {
        "m" => "m",
        "m/s" => "m/s",
        _ => "SI",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The factors from their definitions: 1 °/h = π/180/3600 rad/s, 1 µg = 1e-6 g₀,
    /// 1 µg/g² = 1e-6 g₀ / g₀² (s²/m), 1″ = π/180/3600 rad.
    #[test]
    fn xval_display_factors_are_the_definitions() {
        let dph = PI / 180.0 / 3600.0;
        assert!((display_unit_of("rad/s").show(dph) - 1.0).abs() < 1e-12);
        let ug = 1e-6 * STANDARD_GRAVITY_M_S2;
        assert!((display_unit_of("m/s^2").show(ug) - 1.0).abs() < 1e-12);
        let ugpg2 = ug / STANDARD_GRAVITY_M_S2.powi(2);
        assert!((display_unit_of("s^2/m").show(ugpg2) - 1.0).abs() < 1e-12);
        assert!((display_unit_of("rad").show(dph) - 1.0).abs() < 1e-12);
        assert!((display_unit_of("1").show(1e-6) - 1.0).abs() < 1e-12);
        assert!((display_unit_of("s").show(5e-3) - 5.0).abs() < 1e-12);
        assert_eq!(display_unit_of("m").per_si, 1.0);
    }
}
