//! What the binary reads from the paths it is given: the scenario file (or the embedded
//! default), through the library's `Scenario::from_file`.

use crate::error::CliError;
use slewcal::scenario::Scenario;
use std::path::Path;

/// The scenario from a file, or the embedded default; with a label saying which.
pub fn load_scenario(path: Option<&Path>) -> Result<(Scenario, String), CliError> {
    match path {
        None => Ok((Scenario::default(), "embedded default".to_string())),
        Some(p) => Ok((
            Scenario::from_file(p).map_err(CliError::ScenarioFile)?,
            p.display().to_string(),
        )),
    }
}
