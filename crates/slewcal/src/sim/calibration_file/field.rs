//! A field of `calibration.json` as a path from the top of the file (`nonlinear_terms[0].value`),
//! and where its value starts in the file's text: found by walking the path through the JSON
//! itself (each object's keys and each array's items parsed by serde_json, the value kept as
//! the borrowed slice of the text it was read from), so that a key of the same name elsewhere
//! in the file is never taken for it.

use serde_json::value::RawValue;
use std::collections::HashMap;

/// One step of a [`FieldPath`]: a key of an object or an index into an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldStep {
    Key(&'static str),
    Index(usize),
}

/// A field of the file, from its top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath(pub Vec<FieldStep>);

impl FieldPath {
    /// The top-level field `key`.
    pub fn key(key: &'static str) -> Self {
        FieldPath(vec![FieldStep::Key(key)])
    }

    /// This path with `key` after it.
    pub fn then(&self, key: &'static str) -> Self {
        let mut p = self.clone();
        p.0.push(FieldStep::Key(key));
        p
    }

    /// This path with array index `k` after it.
    pub fn at(&self, k: usize) -> Self {
        let mut p = self.clone();
        p.0.push(FieldStep::Index(k));
        p
    }

    /// The 1-based line and column (in bytes, as serde_json's and the scenario reader's) where
    /// this field's value starts in `text`, a JSON document; none where `text` is not JSON or
    /// has no such field.
    pub fn position_in(&self, text: &str) -> Option<(usize, usize)> {
        let mut value: &str = text;
        for step in &self.0 {
            value = match *step {
                FieldStep::Key(key) => {
                    let object: HashMap<String, &RawValue> = serde_json::from_str(value).ok()?;
                    let v: &RawValue = object.get(key)?;
                    v.get()
                }
                FieldStep::Index(k) => {
                    let items: Vec<&RawValue> = serde_json::from_str(value).ok()?;
                    let v: &RawValue = items.get(k)?;
                    v.get()
                }
            };
        }
        // A borrowed raw value is a slice of the text it was read from.
        let offset = (value.as_ptr() as usize).checked_sub(text.as_ptr() as usize)?;
        let before = text.get(..offset)?;
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        Some((line, column))
    }
}

impl std::fmt::Display for FieldPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, step) in self.0.iter().enumerate() {
            match step {
                FieldStep::Key(k) if i == 0 => write!(f, "{k}")?,
                FieldStep::Key(k) => write!(f, ".{k}")?,
                FieldStep::Index(k) => write!(f, "[{k}]")?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The value's own position, not that of a key of the same name elsewhere (nor of the
    /// key inside a string); none for a field the text does not have.
    #[test]
    fn position_is_the_values_own() {
        let text = "{\n  \"a\": {\"sigma\": 1, \"b\": \"sigma\"},\n  \"list\": [\n    {\"sigma\": 2},\n    {\"x\": 0, \"sigma\": -3}\n  ],\n  \"sigma\": 4\n}";
        let list = FieldPath::key("list");
        assert_eq!(list.at(1).then("sigma").to_string(), "list[1].sigma");
        assert_eq!(list.at(1).then("sigma").position_in(text), Some((5, 23)));
        assert_eq!(list.at(0).then("sigma").position_in(text), Some((4, 15)));
        assert_eq!(FieldPath::key("sigma").position_in(text), Some((7, 12)));
        assert_eq!(
            FieldPath::key("a").then("b").position_in(text),
            Some((2, 26))
        );
        assert_eq!(list.position_in(text), Some((3, 11)));
        assert_eq!(list.at(2).position_in(text), None);
        assert_eq!(FieldPath::key("none").position_in(text), None);
        assert_eq!(FieldPath::key("a").position_in("{\"a\": "), None);
    }
}
