//! The JSON Schemas of the JSON files the library defines, generated from their types with
//! schemars (`schema_for!`, draft-07) and committed under `docs/schemas/`: `calibration.json`
//! ([`crate::sim::calibration_file::CalibrationFile`]), `summary.json`
//! ([`crate::study::Summary`]), `estimate.json` ([`crate::sim::files::EstimateReport`]; of a
//! hand-held batch fit, [`crate::handheld::report::BatchReport`]) and the
//! Monte Carlo report `montecarlo_<stem>.json` ([`crate::sim::montecarlo::MonteCarloReport`]),
//! and the JSON a design prints: of a slew ([`crate::study::design::DesignResult`]) and of a
//! rate table's sequence ([`crate::study::table_design::TableDesignResult`]), and `allan.json`
//! ([`crate::noise::AllanReport`]).
//! A test keeps each committed file equal to what its type generates.

use schemars::{schema_for, JsonSchema};

/// The schema of `T` as JSON.
fn schema_of<T: JsonSchema>() -> serde_json::Value {
    serde_json::to_value(schema_for!(T)).expect("a schema serializes")
}

/// The JSON Schema of `summary.json` ([`crate::study::Summary`]).
pub fn summary_schema() -> serde_json::Value {
    schema_of::<crate::study::Summary>()
}

/// The JSON Schema of `estimate.json` ([`crate::sim::files::EstimateReport`]).
pub fn estimate_schema() -> serde_json::Value {
    schema_of::<crate::sim::files::EstimateReport>()
}

/// The JSON Schema of `estimate.json` of a hand-held batch fit
/// ([`crate::handheld::report::BatchReport`]).
pub fn estimate_batch_schema() -> serde_json::Value {
    schema_of::<crate::handheld::report::BatchReport>()
}

/// The JSON Schema of a Monte Carlo report ([`crate::sim::montecarlo::MonteCarloReport`]).
pub fn montecarlo_schema() -> serde_json::Value {
    schema_of::<crate::sim::montecarlo::MonteCarloReport>()
}

/// The JSON Schema of a slew design's JSON ([`crate::study::design::DesignResult`]).
pub fn design_schema() -> serde_json::Value {
    schema_of::<crate::study::design::DesignResult>()
}

/// The JSON Schema of a rate table design's JSON
/// ([`crate::study::table_design::TableDesignResult`]).
pub fn table_design_schema() -> serde_json::Value {
    schema_of::<crate::study::table_design::TableDesignResult>()
}

/// The JSON Schema of a hand-held design's JSON ([`crate::handheld::design::HandheldDesign`]).
pub fn handheld_design_schema() -> serde_json::Value {
    schema_of::<crate::handheld::design::HandheldDesign>()
}

/// The JSON Schema of `allan.json` ([`crate::noise::AllanReport`]).
pub fn allan_schema() -> serde_json::Value {
    schema_of::<crate::noise::AllanReport>()
}

/// Every schema: its file name under `docs/schemas/` and the schema.
pub fn all() -> Vec<(&'static str, serde_json::Value)> {
    vec![
        (
            "calibration.schema.json",
            crate::sim::calibration_file::calibration_schema(),
        ),
        ("summary.schema.json", summary_schema()),
        ("estimate.schema.json", estimate_schema()),
        ("estimate_batch.schema.json", estimate_batch_schema()),
        ("montecarlo.schema.json", montecarlo_schema()),
        ("design.schema.json", design_schema()),
        ("table_design.schema.json", table_design_schema()),
        ("allan.schema.json", allan_schema()),
        ("handheld_design.schema.json", handheld_design_schema()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each committed schema is the one its type generates (regenerate them with
    /// `SLEWCAL_BLESS=1 cargo test -p slewcal --lib schemas`).
    #[test]
    fn regress_committed_schemas_are_the_generated_ones() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schemas");
        for (name, schema) in all() {
            let path = dir.join(name);
            let text = format!("{}\n", serde_json::to_string_pretty(&schema).unwrap());
            if std::env::var_os("SLEWCAL_BLESS").is_some() {
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(&path, &text).unwrap();
            }
            let committed = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("docs/schemas/{name}: {e}"));
            assert_eq!(
                committed, text,
                "docs/schemas/{name} drifted from its type: regenerate it"
            );
        }
    }

    /// The schemas describe the types' JSON: each names its top-level type and requires the
    /// fields a file always has.
    #[test]
    fn schemas_require_the_files_fields() {
        for (schema, title, fields) in [
            (
                summary_schema(),
                "Summary",
                &["slewcal_version", "scenario", "calibrations", "missions"][..],
            ),
            (
                estimate_schema(),
                "EstimateReport",
                &["slewcal_version", "states", "consistency", "compensation"][..],
            ),
            (
                montecarlo_schema(),
                "MonteCarloReport",
                &["calibration", "runs", "nees", "states", "missions"][..],
            ),
            (
                design_schema(),
                "DesignResult",
                &["calibration", "covector", "index_m2", "compared"][..],
            ),
            (
                table_design_schema(),
                "TableDesignResult",
                &["fixture", "sequence", "states", "ratio", "starts", "floors"][..],
            ),
            (
                allan_schema(),
                "AllanReport",
                &[
                    "samples", "tau_s", "channels", "noise", "kalibr", "reported",
                ][..],
            ),
        ] {
            assert_eq!(schema["title"], title);
            let required: Vec<&str> = schema["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            for f in fields {
                assert!(required.contains(f), "{title}: {f} not required");
            }
        }
    }
}
