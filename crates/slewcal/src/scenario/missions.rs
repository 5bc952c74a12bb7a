//! The missions a scenario can list in `study.missions` (thesis §2.4): one place mapping a
//! name to the platform it flies. A new mission is one [`MissionKind`] and one line in
//! [`MISSIONS`].

use super::Scenario;
use crate::mission::MissionPlatform;

/// A mission kind.
pub trait MissionKind: Sync {
    /// Its name in `study.missions`.
    fn name(&self) -> &'static str;
    /// What its platform does during the flight.
    fn doc(&self) -> &'static str;
    /// Its platform.
    fn platform(&self, scenario: &Scenario) -> MissionPlatform;
    /// The thesis figure of its mission index against calibration time (6-9, 6-10), if any.
    fn thesis_index_figure(&self) -> Option<&'static str> {
        None
    }
}

/// The baseball stitch during the flight.
pub struct Slewing;

impl MissionKind for Slewing {
    fn name(&self) -> &'static str {
        "slewing"
    }
    fn doc(&self) -> &'static str {
        "baseball stitch during the flight (mission.slew_rate_rad_s)"
    }
    fn platform(&self, s: &Scenario) -> MissionPlatform {
        MissionPlatform::Slewing {
            rate_rad_s: s.mission.slew_rate_rad_s,
        }
    }
    fn thesis_index_figure(&self) -> Option<&'static str> {
        Some("6-9")
    }
}

/// An inertially stabilized platform during the flight.
pub struct StabilizedMission;

impl MissionKind for StabilizedMission {
    fn name(&self) -> &'static str {
        "stabilized"
    }
    fn doc(&self) -> &'static str {
        "inertially stabilized platform during the flight (ω = 0)"
    }
    fn platform(&self, _s: &Scenario) -> MissionPlatform {
        MissionPlatform::Stabilized
    }
    fn thesis_index_figure(&self) -> Option<&'static str> {
        Some("6-10")
    }
}

/// Every mission kind, one line each.
pub static MISSIONS: &[&dyn MissionKind] = &[&Slewing, &StabilizedMission];

/// The mission kind of that name.
pub fn mission_kind(name: &str) -> Option<&'static dyn MissionKind> {
    MISSIONS.iter().copied().find(|m| m.name() == name)
}

/// The names of every mission kind.
pub fn mission_names() -> Vec<&'static str> {
    MISSIONS.iter().map(|m| m.name()).collect()
}
