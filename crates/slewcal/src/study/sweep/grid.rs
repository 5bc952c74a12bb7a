//! The points of a sweep: the values of a varied key written as a list (`V1,V2,…`) or a range
//! (`LO:HI:N` evenly spaced, `LO:HI:N:log` evenly spaced in log10, both ends exact), the
//! Cartesian grid of the varied keys ([`SweepGrid::cartesian`], the first key slowest), or one
//! point per row of a points CSV ([`SweepGrid::from_points_csv`]: a header of keys, then one row
//! of values per point). A value is a TOML value (`10.0`, `6`, `"psins"`, `[1.0, 2.0]`; a bare
//! word is a string); one given as an integer for a float key is that float, and one of a
//! range that is a whole number is an integer for an integer key. No equations.

use super::SweepError;
use crate::scenario::Scenario;

/// Most points a sweep may have.
pub const MAX_POINTS: usize = 1_000_000;

/// One varied key and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// `section.key`.
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// Split `text` at the commas outside quotes and brackets.
fn split_top(text: &str, sep: char) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0i32;
    let mut quote: Option<char> = None;
    let mut cur = String::new();
    for c in text.chars() {
        match quote {
            Some(q) => {
                if c == q {
                    quote = None;
                }
                cur.push(c);
            }
            None => match c {
                '"' | '\'' => {
                    quote = Some(c);
                    cur.push(c);
                }
                '[' | '{' => {
                    depth += 1;
                    cur.push(c);
                }
                ']' | '}' => {
                    depth -= 1;
                    cur.push(c);
                }
                c if c == sep && depth == 0 => out.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            },
        }
    }
    out.push(cur);
    out
}

/// One value as TOML (a bare word that is not TOML is a string).
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    let t = text.trim();
    if t.is_empty() {
        return Err("an empty value".into());
    }
    match toml::from_str::<toml::Table>(&format!("v = {t}")) {
        Ok(mut table) => Ok(table.remove("v").expect("the key just parsed")),
        Err(e) => {
            let bare = t
                .chars()
                .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '+' | '.'));
            if bare {
                Ok(toml::Value::String(t.to_string()))
            } else {
                Err(format!(
                    "`{t}` is not a TOML value ({})",
                    e.message().trim().replace('\n', "; ")
                ))
            }
        }
    }
}

/// `LO:HI:N[:log]`: N values from LO to HI (both exact), evenly spaced or evenly spaced in
/// log10.
fn range_values(parts: &[String]) -> Result<Vec<toml::Value>, String> {
    let num = |s: &str, what: &str| -> Result<f64, String> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{what} `{}` is not a finite number", s.trim()))
    };
    let lo = num(&parts[0], "LO")?;
    let hi = num(&parts[1], "HI")?;
    let n: usize = parts[2]
        .trim()
        .parse()
        .ok()
        .filter(|n| (1..=MAX_POINTS).contains(n))
        .ok_or_else(|| {
            format!(
                "N `{}` is not an integer 1 ≤ N ≤ {MAX_POINTS}",
                parts[2].trim()
            )
        })?;
    let log = match parts.get(3).map(|s| s.trim()) {
        None => false,
        Some("log") => true,
        Some(other) => return Err(format!("`{other}` after N: only `log` may follow it")),
    };
    if log && (lo <= 0.0 || hi <= 0.0) {
        return Err("a log range needs 0 < LO and 0 < HI".into());
    }
    Ok((0..n)
        .map(|i| {
            let v = if n == 1 || i == 0 {
                lo
            } else if i == n - 1 {
                hi
            } else {
                let f = i as f64 / (n - 1) as f64;
                if log {
                    10f64.powf(lo.log10() + f * (hi.log10() - lo.log10()))
                } else {
                    lo + f * (hi - lo)
                }
            };
            toml::Value::Float(v)
        })
        .collect())
}

impl Axis {
    /// `KEY=V1,V2,…` or `KEY=LO:HI:N[:log]`.
    pub fn parse(arg: &str) -> Result<Axis, SweepError> {
        let Some((key, spec)) = arg.split_once('=') else {
            return Err(SweepError::Spec {
                key: arg.to_string(),
                spec: String::new(),
                message: "no `=`: the form is KEY=V1,V2,… or KEY=LO:HI:N[:log]".into(),
            });
        };
        Axis::from_spec(key.trim(), spec)
    }

    /// The values `spec` gives key `key`: `V1,V2,…` or `LO:HI:N[:log]`.
    pub fn from_spec(key: &str, spec: &str) -> Result<Axis, SweepError> {
        let err = |message: String| SweepError::Spec {
            key: key.to_string(),
            spec: spec.to_string(),
            message,
        };
        let parts = split_top(spec, ':');
        let values = if (3..=4).contains(&parts.len()) && !spec.contains(',') {
            range_values(&parts).map_err(err)?
        } else {
            split_top(spec, ',')
                .iter()
                .map(|v| parse_value(v))
                .collect::<Result<_, _>>()
                .map_err(err)?
        };
        Ok(Axis {
            key: key.to_string(),
            values,
        })
    }
}

/// The points of a sweep: the keys, and per point one value of each key.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGrid {
    pub keys: Vec<String>,
    pub points: Vec<Vec<toml::Value>>,
}

impl SweepGrid {
    /// The Cartesian grid of `axes`, the first key slowest.
    pub fn cartesian(axes: Vec<Axis>) -> Result<SweepGrid, SweepError> {
        if axes.is_empty() {
            return Err(SweepError::NoPoints("no key is varied".into()));
        }
        let mut n: usize = 1;
        for a in &axes {
            n = n
                .checked_mul(a.values.len())
                .filter(|&n| n <= MAX_POINTS)
                .ok_or_else(|| SweepError::NoPoints(format!("more than {MAX_POINTS} points")))?;
        }
        let keys: Vec<String> = axes.iter().map(|a| a.key.clone()).collect();
        check_keys(&keys)?;
        let mut points = Vec::with_capacity(n);
        for mut i in 0..n {
            let mut p = vec![toml::Value::Boolean(false); axes.len()];
            for (k, a) in axes.iter().enumerate().rev() {
                p[k] = a.values[i % a.values.len()].clone();
                i /= a.values.len();
            }
            points.push(p);
        }
        Ok(SweepGrid { keys, points })
    }

    /// One point per row of a points CSV: a header of `section.key` names, then per row a value
    /// of each (blank lines and lines starting with `#` skipped; a field may be quoted with
    /// `"`, `""` inside for a quote; a quoted cell that is not a TOML value is a string).
    pub fn from_points_csv(text: &str) -> Result<SweepGrid, SweepError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((_, header)) = lines.next() else {
            return Err(SweepError::NoPoints("the points file has no header".into()));
        };
        let keys: Vec<String> = super::csv::fields(header)
            .into_iter()
            .map(|k| k.trim().to_string())
            .collect();
        check_keys(&keys)?;
        let mut points = Vec::new();
        for (i, line) in lines {
            let cells = super::csv::quoted_fields(line);
            if cells.len() != keys.len() {
                return Err(SweepError::Points {
                    line: i + 1,
                    message: format!("{} values for {} keys", cells.len(), keys.len()),
                });
            }
            let row = cells
                .iter()
                .zip(&keys)
                .enumerate()
                .map(|(c, ((v, quoted), k))| {
                    // A quoted cell that is not a TOML value is the text it quotes.
                    let value = match parse_value(v) {
                        Err(_) if *quoted && !v.trim().is_empty() => {
                            Ok(toml::Value::String(v.trim().to_string()))
                        }
                        other => other,
                    };
                    value.map_err(|m| SweepError::Points {
                        line: i + 1,
                        message: format!("column {} (`{k}`): {m}", c + 1),
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            points.push(row);
            if points.len() > MAX_POINTS {
                return Err(SweepError::NoPoints(format!(
                    "more than {MAX_POINTS} points"
                )));
            }
        }
        if points.is_empty() {
            return Err(SweepError::NoPoints("the points file has no rows".into()));
        }
        Ok(SweepGrid { keys, points })
    }

    /// Point `i`'s overrides as `(key, value)`, each value of the type of the base's key.
    pub fn overrides(&self, base: &Scenario, i: usize) -> Vec<(String, toml::Value)> {
        self.keys
            .iter()
            .zip(&self.points[i])
            .map(|(k, v)| (k.clone(), coerce(base, k, v)))
            .collect()
    }

    /// Every point's scenario: the base with the point's overrides, each key checked against
    /// its declared range (and the whole as a file is) before anything runs. The first bad
    /// point is an error naming it, its key and the allowed range.
    pub fn scenarios(&self, base: &Scenario) -> Result<Vec<Scenario>, SweepError> {
        use rayon::prelude::*;
        (0..self.points.len())
            .into_par_iter()
            .map(|i| {
                let o = self.overrides(base, i);
                base.with_keys(&o).map_err(|source| SweepError::Point {
                    point: i,
                    overrides: overrides_text(&o),
                    source: Box::new(source),
                })
            })
            .collect()
    }
}

/// The keys of a grid: each `section.key` once.
fn check_keys(keys: &[String]) -> Result<(), SweepError> {
    for (i, k) in keys.iter().enumerate() {
        if keys[..i].contains(k) {
            return Err(SweepError::Repeated { key: k.clone() });
        }
        if k.is_empty() {
            return Err(SweepError::NoPoints("an empty key".into()));
        }
    }
    Ok(())
}

/// `v` for key `key` of `base`: an integer for a float key is that float; a whole float for an
/// integer key is that integer; otherwise `v`.
fn coerce(base: &Scenario, key: &str, v: &toml::Value) -> toml::Value {
    match (base.get_key(key), v) {
        (Ok(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        (Ok(toml::Value::Integer(_)), toml::Value::Float(x))
            if x.fract() == 0.0 && x.abs() < 9.0e15 =>
        {
            toml::Value::Integer(*x as i64)
        }
        _ => v.clone(),
    }
}

/// A value as the sweep's files write it: TOML's inline form (`10.0`, `6`, `"psins"`).
pub fn value_text(v: &toml::Value) -> String {
    v.to_string()
}

/// `key = value, …` of a point.
pub fn overrides_text(o: &[(String, toml::Value)]) -> String {
    o.iter()
        .map(|(k, v)| format!("{k} = {}", value_text(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_give_lists_and_ranges_with_exact_ends() {
        let a = Axis::parse("centrifuge.arm_length_m=2,5.5,10").unwrap();
        assert_eq!(a.key, "centrifuge.arm_length_m");
        assert_eq!(
            a.values,
            [
                toml::Value::Integer(2),
                toml::Value::Float(5.5),
                toml::Value::Integer(10)
            ]
        );
        let r = Axis::parse("centrifuge.fix_sigma_m=1e-4:1e-2:3:log").unwrap();
        assert_eq!(
            r.values,
            [
                toml::Value::Float(1e-4),
                toml::Value::Float(10f64.powf(-3.0)),
                toml::Value::Float(1e-2)
            ]
        );
        let l = Axis::parse("x.y=0:1:5").unwrap();
        assert_eq!(l.values[2], toml::Value::Float(0.5));
        assert_eq!(l.values[4], toml::Value::Float(1.0));
        let s = Axis::parse(
            "study.calibrations=[\"six_position\"],[\"baseball_stitch\", \"optimal_slew\"]",
        )
        .unwrap();
        assert_eq!(s.values.len(), 2);
        assert_eq!(
            Axis::parse("a.b=psins,ned").unwrap().values[1],
            toml::Value::String("ned".into())
        );
        for bad in [
            "a.b",
            "a.b=1:2:0",
            "a.b=0:1:3:lg",
            "a.b=-1:1:3:log",
            "a.b=1,,2",
            "a.b=x:1:2",
        ] {
            assert!(Axis::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_cartesian_grid_runs_the_first_key_slowest() {
        let g = SweepGrid::cartesian(vec![
            Axis::parse("a.x=1,2").unwrap(),
            Axis::parse("b.y=10,20,30").unwrap(),
        ])
        .unwrap();
        assert_eq!(g.points.len(), 6);
        assert_eq!(
            g.points[1],
            [toml::Value::Integer(1), toml::Value::Integer(20)]
        );
        assert_eq!(
            g.points[3],
            [toml::Value::Integer(2), toml::Value::Integer(10)]
        );
        assert!(matches!(
            SweepGrid::cartesian(vec![
                Axis::parse("a.x=1").unwrap(),
                Axis::parse("a.x=2").unwrap()
            ]),
            Err(SweepError::Repeated { .. })
        ));
    }

    #[test]
    fn a_points_file_names_its_bad_line() {
        let g =
            SweepGrid::from_points_csv("# two points\na.x,b.y\n1,\"p,q\"\n\n2.5,word\n").unwrap();
        assert_eq!(g.keys, ["a.x", "b.y"]);
        assert_eq!(g.points[0][1], toml::Value::String("p,q".into()));
        assert_eq!(g.points[1][0], toml::Value::Float(2.5));
        match SweepGrid::from_points_csv("a.x,b.y\n1,2\n3\n") {
            Err(SweepError::Points { line: 3, .. }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn values_take_the_type_of_their_key_and_bad_points_are_named() {
        let base = Scenario::default();
        let g = SweepGrid::cartesian(vec![
            Axis::parse("centrifuge.arm_length_m=5").unwrap(),
            Axis::parse("centrifuge.fixes_per_revolution=4:6:2").unwrap(),
        ])
        .unwrap();
        let s = g.scenarios(&base).unwrap();
        assert_eq!(s[0].centrifuge.arm_length_m, 5.0);
        assert_eq!(s[1].centrifuge.fixes_per_revolution, 6);
        let bad = SweepGrid::cartesian(vec![Axis::parse("centrifuge.arm_length_m=5,200").unwrap()])
            .unwrap();
        let e = bad.scenarios(&base).unwrap_err();
        let text = format!("{e}: {}", std::error::Error::source(&e).unwrap());
        assert!(
            text.contains("point 1") && text.contains("centrifuge.arm_length_m"),
            "{text}"
        );
        assert!(text.contains("0.01 ≤ arm_length_m ≤ 100"), "{text}");
    }
}
