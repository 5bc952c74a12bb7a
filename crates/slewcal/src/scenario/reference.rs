//! The scenario's reference: every key with its doc in the file's order ([`Scenario::key_docs`]),
//! the numeric keys' declared ranges ([`Scenario::numeric_ranges`]), the default scenario as
//! commented TOML ([`Scenario::commented_default`], `slewcal scenario`) and the README's
//! Markdown table ([`Scenario::reference_markdown`]). No equations.

use super::key::{self, Section};
use super::{
    calibration_names, mission_names, prior, NoiseSection, PriorSection, Scenario, FIXTURES,
};
use crate::model::instrument::catalogue;

/// A doc with the catalogues' names put in for `{calibrations}`, `{missions}`, `{terms}`,
/// `{fixtures}`.
fn with_names(doc: &str) -> String {
    let terms: Vec<String> = catalogue().iter().map(|t| t.block_name()).collect();
    let fixtures: Vec<&str> = FIXTURES.iter().map(|f| f.name()).collect();
    doc.replace("{calibrations}", &calibration_names().join(", "))
        .replace("{missions}", &mission_names().join(", "))
        .replace("{terms}", &terms.join(", "))
        .replace("{fixtures}", &fixtures.join(", "))
}

impl Scenario {
    /// Every key of the scenario with its doc (`section.key`, text), in the file's order.
    pub fn key_docs(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for (section, keys) in Scenario::declared_sections() {
            for k in keys {
                out.push((format!("{section}.{}", k.name), with_names(&k.text())));
            }
            if section == NoiseSection::NAME {
                for key in self.prior.0.keys() {
                    if let Some(doc) = PriorSection::doc(key) {
                        out.push((format!("prior.{key}"), doc));
                    }
                }
            }
        }
        out
    }

    /// Every numeric key of the scenario (`section.key`) with its declared range, in the
    /// file's order (the prior's as the model lists them).
    pub fn numeric_ranges(&self) -> Vec<(String, key::Range)> {
        let mut out = Vec::new();
        for (section, keys) in Scenario::declared_sections() {
            for k in keys {
                if let Some(r) = k.range {
                    out.push((format!("{section}.{}", k.name), r));
                }
            }
        }
        let decls = prior::all_declarations();
        for name in self.prior.0.keys() {
            if let Some((d, _)) = decls.iter().find(|(d, _)| d.key == name) {
                out.push((format!("prior.{name}"), key::closed(d.min, d.max)));
            }
        }
        out
    }

    /// The default scenario as TOML with a comment on every key.
    pub fn commented_default() -> String {
        Self::default().commented()
    }

    /// The scenario reference as a Markdown table: key, default, meaning (for the README).
    pub fn reference_markdown() -> String {
        let scenario = Self::default();
        let docs = scenario.key_docs();
        let value = toml::Value::try_from(&scenario).expect("a scenario always serializes");
        let mut out = String::from("| key | default | meaning |\n|---|---|---|\n");
        for (section, body) in value.as_table().expect("scenario is a table") {
            for (key, v) in body.as_table().expect("sections are tables") {
                let full = format!("{section}.{key}");
                let doc = docs
                    .iter()
                    .find(|(k, _)| *k == full)
                    .map(|(_, d)| d.replace('|', "\\|"))
                    .unwrap_or_else(|| "(undocumented)".into());
                let shown = match rows_of(v) {
                    Some(rows) => format!("{} rows", rows.len()),
                    None => format!("`{v}`"),
                };
                out.push_str(&format!("| `{full}` | {shown} | {doc} |\n"));
            }
            for k in unset_keys(section, body) {
                let doc = with_names(&k.text()).replace('|', "\\|");
                out.push_str(&format!("| `{section}.{}` | not set | {doc} |\n", k.name));
            }
        }
        out
    }

    /// The scenario as TOML with a comment on every key.
    pub fn commented(&self) -> String {
        let docs = self.key_docs();
        let value = toml::Value::try_from(self).expect("a scenario always serializes");
        let mut out = String::from(
            "# slewcal scenario. Every key is optional; a missing key takes the value shown here\n\
             # (the thesis defaults, Becker 2005 and MODEL.md). Units are in the key names.\n",
        );
        let table = value.as_table().expect("scenario is a table");
        for (section, body) in table {
            out.push_str(&format!("\n[{section}]\n"));
            for (key, v) in body.as_table().expect("sections are tables") {
                let full = format!("{section}.{key}");
                let doc = docs
                    .iter()
                    .find(|(k, _)| *k == full)
                    .map(|(_, d)| d.as_str())
                    .unwrap_or("(undocumented)");
                match rows_of(v) {
                    // A list of tables: one inline table per line.
                    Some(rows) => {
                        out.push_str(&format!("# {doc}\n{key} = [\n"));
                        for r in rows {
                            out.push_str(&format!("    {r},\n"));
                        }
                        out.push_str("]\n");
                    }
                    None => out.push_str(&format!("# {doc}\n{key} = {v}\n")),
                }
            }
            for k in unset_keys(section, body) {
                let doc = with_names(&k.text());
                out.push_str(&format!("# {doc} (not set)\n# {} =\n", k.name));
            }
        }
        out
    }
}

/// The declared keys of `section` that its serialized `body` leaves out: the optional keys not
/// set (`site.gravity_m_s2`).
fn unset_keys(section: &str, body: &toml::Value) -> Vec<&'static key::KeyDecl> {
    Scenario::declared_sections()
        .into_iter()
        .filter(|(name, _)| *name == section)
        .flat_map(|(_, keys)| keys.iter())
        .filter(|k| body.get(k.name).is_none())
        .collect()
}

/// The rows of a value that is a non-empty list of tables (`rate_table.rotations`).
fn rows_of(v: &toml::Value) -> Option<&Vec<toml::Value>> {
    v.as_array()
        .filter(|a| !a.is_empty() && a.iter().all(toml::Value::is_table))
}
