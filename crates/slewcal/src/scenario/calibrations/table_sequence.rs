//! The rate table's own rotation sequence (`[rate_table]`, [`crate::maneuver::BodySequence`]):
//! PSINS's 19-position systematic calibration by default.

use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::AttitudeProfile;
use crate::scenario::rate_table::site_and_earth;
use crate::scenario::Scenario;

/// `table_sequence`.
pub struct TableSequence;

impl CalibrationKind for TableSequence {
    fn name(&self) -> &'static str {
        "table_sequence"
    }

    fn doc(&self) -> &'static str {
        "the rotations about body axes of [rate_table] (PSINS's 19-position sequence by default)"
    }

    fn profile(&self, s: &Scenario, _system: &System) -> Option<Box<dyn AttitudeProfile>> {
        let (site, earth) = site_and_earth(s);
        Some(Box::new(s.rate_table.sequence(&site, earth)))
    }
}
