//! How a scenario key is declared: its doc, default and allowed range stand in one declaration
//! beside its field ([`section!`](crate::section)), and that declaration drives the TOML
//! parsing (serde, strict: unknown keys are errors), the range validation, the comments of
//! `slewcal scenario` and the README's reference table.
//!
//! A section is a struct declared as
//!
//! ```ignore
//! section! {
//!     /// The centrifuge (thesis §2.2).
//!     pub struct CentrifugeSection = "centrifuge" {
//!         /// arm radius r_a (m)
//!         pub arm_length_m: f64 = 10.0, range closed(0.01, 100.0);
//!         /// 1σ of each axis of a position fix (m)
//!         pub fix_sigma_m: f64 = 1e-3, range closed(1e-6, 100.0), note "and ...";
//!     }
//! }
//! ```
//!
//! which makes the struct (serde, `deny_unknown_fields`, every key optional), its `Default`
//! and its [`Section`] impl: the keys' [`KeyDecl`]s. A key's doc is the field's doc, then its
//! range in words ([`Range::text`]), then the note (what depends on other keys, checked by the
//! section's owner). In a doc, `{calibrations}`, `{missions}`, `{terms}` and `{fixtures}`
//! stand for the names the catalogues list.

use serde::{de::DeserializeOwned, Serialize};

/// The allowed range of a numeric key (of each number of a list key).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
    /// `min < v` rather than `min ≤ v`.
    pub min_open: bool,
    /// The range applies to `|v|`.
    pub abs: bool,
    /// The key is a list (of lists) of numbers, and the range applies to each.
    pub each: bool,
}

/// `min ≤ v ≤ max`.
pub const fn closed(min: f64, max: f64) -> Range {
    Range {
        min,
        max,
        min_open: false,
        abs: false,
        each: false,
    }
}

/// `min < v ≤ max`.
pub const fn above(min: f64, max: f64) -> Range {
    Range {
        min_open: true,
        ..closed(min, max)
    }
}

/// `min < |v| ≤ max`.
pub const fn abs_above(min: f64, max: f64) -> Range {
    Range {
        abs: true,
        ..above(min, max)
    }
}

/// `min ≤ each value ≤ max` of a list.
pub const fn each(min: f64, max: f64) -> Range {
    Range {
        each: true,
        ..closed(min, max)
    }
}

/// A number as ranges are written: plain from 0.001 to 99999, otherwise `1e-6`, `1e6`; a
/// negative sign as `−`.
pub fn range_number(x: f64) -> String {
    let a = x.abs();
    let s = if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{a:e}")
    } else {
        format!("{a}")
    };
    if x < 0.0 {
        format!("−{s}")
    } else {
        s
    }
}

impl Range {
    /// The range in words for the key `name`, e.g. `1e-6 ≤ position_m ≤ 1000`,
    /// `0 < |rate_rad_s| ≤ 20`, `−360 ≤ each value ≤ 360`.
    pub fn text(&self, name: &str) -> String {
        let name = if self.each { "each value" } else { name };
        let name = if self.abs {
            format!("|{name}|")
        } else {
            name.to_string()
        };
        format!(
            "{} {} {name} ≤ {}",
            range_number(self.min),
            if self.min_open { "<" } else { "≤" },
            range_number(self.max)
        )
    }

    /// Whether `v` is in range (NaN and infinities never are).
    pub fn contains(&self, v: f64) -> bool {
        let x = if self.abs { v.abs() } else { v };
        v.is_finite()
            && (if self.min_open {
                x > self.min
            } else {
                x >= self.min
            })
            && x <= self.max
    }
}

/// One key as declared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyDecl {
    pub name: &'static str,
    /// What it is, with its unit.
    pub doc: &'static str,
    pub range: Option<Range>,
    /// What the range leaves to other keys, in words (`and ≤ the fix interval`).
    pub note: &'static str,
}

impl KeyDecl {
    /// The key's full doc: what it is, its range, the note.
    pub fn text(&self) -> String {
        let mut t = self.doc.trim().to_string();
        if let Some(r) = &self.range {
            // "…, an integer 1 ≤ n ≤ 1000" reads as one phrase.
            t.push_str(if t.ends_with("an integer") { " " } else { ", " });
            t.push_str(&r.text(self.name));
        }
        if !self.note.is_empty() {
            t.push_str(", ");
            t.push_str(self.note);
        }
        t
    }
}

/// A section of the scenario file, declared with [`section!`](crate::section).
pub trait Section: Default + Serialize + DeserializeOwned {
    /// Its name in the file (`[centrifuge]`).
    const NAME: &'static str;
    /// Its keys, in order.
    fn keys() -> &'static [KeyDecl];
    /// Every number of the section against its key's range: the key (`section.key[i]`), the
    /// value and the range in words of the first that is out of it.
    fn out_of_range(&self) -> Option<(String, f64, String)> {
        let value = toml::Value::try_from(self).ok()?;
        for k in Self::keys() {
            let (Some(range), Some(v)) = (k.range, value.get(k.name)) else {
                continue;
            };
            let mut nums = Vec::new();
            numbers_of(v, format!("{}.{}", Self::NAME, k.name), &mut nums);
            if let Some((key, x)) = nums.into_iter().find(|(_, x)| !range.contains(*x)) {
                return Some((key, x, range.text(k.name)));
            }
        }
        None
    }
}

/// Every number of a TOML value with its key: the value itself, or each element of a (nested)
/// list as `key[i]`.
pub fn numbers_of(v: &toml::Value, key: String, out: &mut Vec<(String, f64)>) {
    match v {
        toml::Value::Float(x) => out.push((key, *x)),
        toml::Value::Integer(i) => out.push((key, *i as f64)),
        toml::Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                numbers_of(e, format!("{key}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// Declare a scenario section: the struct, its `Default` and its [`Section`] impl (see the
/// module doc).
#[macro_export]
macro_rules! section {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident = $file_name:literal {
            $(
                $(#[doc = $doc:literal])+
                $fvis:vis $field:ident : $ty:ty = $default:expr
                    $(, range $range:expr)? $(, note $note:literal)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
        #[serde(deny_unknown_fields, default)]
        $vis struct $name {
            $( $(#[doc = $doc])+ $fvis $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        impl $crate::scenario::key::Section for $name {
            const NAME: &'static str = $file_name;
            fn keys() -> &'static [$crate::scenario::key::KeyDecl] {
                #[allow(unused_imports)]
                use $crate::scenario::key::{abs_above, above, closed, each};
                const KEYS: &[$crate::scenario::key::KeyDecl] = &[
                    $( $crate::scenario::key::KeyDecl {
                        name: stringify!($field),
                        doc: concat!($($doc),+),
                        range: $crate::section!(@range $($range)?),
                        note: $crate::section!(@note $($note)?),
                    }, )*
                ];
                KEYS
            }
        }
    };
    (@range) => { None };
    (@range $r:expr) => { Some($r) };
    (@note) => { "" };
    (@note $n:literal) => { $n };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_say_what_they_hold() {
        assert_eq!(
            closed(1e-6, 1000.0).text("position_m"),
            "1e-6 ≤ position_m ≤ 1000"
        );
        assert_eq!(
            abs_above(0.0, 20.0).text("rate_rad_s"),
            "0 < |rate_rad_s| ≤ 20"
        );
        assert_eq!(each(-360.0, 360.0).text("x"), "−360 ≤ each value ≤ 360");
        let r = above(0.0, 10.0);
        assert!(!r.contains(0.0) && r.contains(1e-300) && r.contains(10.0));
        assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY) && !r.contains(10.1));
        assert!(abs_above(0.0, 20.0).contains(-3.0));
    }
}
