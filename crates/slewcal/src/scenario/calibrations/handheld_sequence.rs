//! The hand-held fixture's planned sequence (`[handheld]`, [`crate::handheld::sequence`]): the
//! orientations and rotations that `simulate` records and `study` analyses.

use super::CalibrationKind;
use crate::filter::System;
use crate::maneuver::AttitudeProfile;
use crate::scenario::rate_table::site_and_earth;
use crate::scenario::Scenario;

/// `handheld_sequence`.
pub struct HandheldSequence;

impl CalibrationKind for HandheldSequence {
    fn name(&self) -> &'static str {
        "handheld_sequence"
    }

    fn doc(&self) -> &'static str {
        "the planned hand-held sequence of [handheld] (seeded random orientations with dwells)"
    }

    fn profile(&self, s: &Scenario, _system: &System) -> Option<Box<dyn AttitudeProfile>> {
        let (site, earth) = site_and_earth(s);
        Some(Box::new(s.handheld.sequence().profile(&site, earth)))
    }
}
