//! `[prior]`: the initial 1σ of every block, keyed as each block declares it — the navigation
//! blocks' [`NavPrior::DECLS`] and each error term's [`ErrorTerm::prior`] — as one value for
//! all of the block's states or a list of one per state (`[x, y, z]` for a vector block, nine
//! for a 3 × 3 matrix in the term's state order). A key the file leaves out takes its declared
//! default; a key of a catalogued term that the model does not list is accepted and unused (a
//! scenario written for another model still reads); any other key is an error naming the
//! allowed keys.
//!
//! [`ErrorTerm::prior`]: crate::model::instrument::ErrorTerm::prior

use super::{show, ScenarioError};
use crate::model::instrument::{catalogue, NavPrior, PriorDecl, THESIS_TERMS};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// A prior 1σ: the same for all of a block's states, or one per state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum PriorValue {
    All(f64),
    PerState(Vec<f64>),
}

impl PriorValue {
    /// The 1σ of each of `dim` states (a list of another length is refused by
    /// [`PriorSection::validate`]).
    pub fn states(&self, dim: usize) -> Vec<f64> {
        match self {
            PriorValue::All(v) => vec![*v; dim],
            PriorValue::PerState(v) => v.clone(),
        }
    }
}

/// The `[prior]` section (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(transparent)]
pub struct PriorSection(pub IndexMap<String, PriorValue>);

impl Default for PriorSection {
    /// Every navigation block's and every thesis term's default, in layout order.
    fn default() -> Self {
        let mut map = IndexMap::new();
        for d in declarations_of(&THESIS_TERMS) {
            map.insert(d.key.to_string(), PriorValue::All(d.default));
        }
        Self(map)
    }
}

/// The prior declarations of the navigation blocks and of the terms named `terms` (catalogued
/// ones; others are left to the model's validation), in layout order.
pub fn declarations_of<S: AsRef<str>>(terms: &[S]) -> Vec<PriorDecl> {
    let cat = catalogue();
    let mut out: Vec<PriorDecl> = NavPrior::DECLS.to_vec();
    for name in terms {
        if let Some(t) = cat.iter().find(|t| t.block_name() == name.as_ref()) {
            out.push(t.prior());
        }
    }
    out
}

/// Every key `[prior]` accepts, with the number of states of its block: the navigation
/// blocks' and every catalogued term's.
pub fn all_declarations() -> Vec<(PriorDecl, usize)> {
    let mut out: Vec<(PriorDecl, usize)> = NavPrior::DECLS.iter().map(|d| (*d, 3)).collect();
    out.extend(catalogue().iter().map(|t| (t.prior(), t.dim())));
    out
}

impl PriorSection {
    /// The 1σ of each of the `dim` states of the key `decl.key`, or `decl`'s default.
    pub fn sigma(&self, decl: &PriorDecl, dim: usize) -> Vec<f64> {
        self.0
            .get(decl.key)
            .map_or(vec![decl.default; dim], |v| v.states(dim))
    }

    /// Set a key to one 1σ for all three axes.
    pub fn set(&mut self, key: &str, sigma: f64) {
        self.0.insert(key.to_string(), PriorValue::All(sigma));
    }

    /// Every key known and every 1σ within its declared range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let decls = all_declarations();
        for (key, value) in &self.0 {
            let Some((d, dim)) = decls.iter().find(|(d, _)| d.key == key) else {
                let allowed: Vec<&str> = decls.iter().map(|(d, _)| d.key).collect();
                return Err(ScenarioError::Parse {
                    key: format!("prior.{key}"),
                    message: format!("unknown key; allowed: {}", allowed.join(", ")),
                });
            };
            let range = super::key::closed(d.min, d.max);
            if let PriorValue::PerState(v) = value {
                if v.len() != *dim {
                    return Err(ScenarioError::range(
                        format!("prior.{key}"),
                        format!("a list of {}", v.len()),
                        format!("one value, or a list of {dim} (one per state)"),
                    ));
                }
            }
            for (i, v) in value.states(*dim).iter().enumerate() {
                if !range.contains(*v) {
                    let k = match value {
                        PriorValue::All(_) => format!("prior.{key}"),
                        PriorValue::PerState(_) => format!("prior.{key}[{i}]"),
                    };
                    return Err(ScenarioError::range(k, show(*v), range.text(key)));
                }
            }
        }
        Ok(())
    }

    /// The doc of a key as `slewcal scenario` writes it: what it is, its range, and that a
    /// triple gives each axis.
    pub fn doc(key: &str) -> Option<String> {
        let (d, dim) = all_declarations().into_iter().find(|(d, _)| d.key == key)?;
        let list = if dim == 3 {
            "[x, y, z], one per axis".to_string()
        } else {
            format!("a list of {dim}, one per state")
        };
        Some(format!(
            "{}, {} (or {list})",
            d.doc,
            super::key::closed(d.min, d.max).text(key)
        ))
    }
}
