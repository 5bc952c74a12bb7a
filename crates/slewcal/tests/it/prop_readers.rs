//! Property tests of the readers of everything a user hands the program: the scenario
//! (`Scenario::from_toml_str`, which validates), the IMU and fixes CSVs and the rate file.
//! Arbitrary mutations of valid files — byte edits, fields replaced by extreme or malformed
//! numbers, lines removed, duplicated or swapped, truncation — must never panic, and must
//! either be an error that names a key (scenario) or a line and column within the file (CSV),
//! or be accepted with finite values that satisfy the reader's promises (for a scenario: at
//! least one fix, and a prior covariance and fix variance that are finite and positive).

use proptest::prelude::*;
use slewcal::scenario::{Scenario, ScenarioError};
use slewcal::sim::recorded::{
    format_fixes_csv, format_imu_csv, read_imu_csv, DataError, Fix, ImuFormat, ImuReadOptions,
    ImuRecord,
};
use slewcal::sim::recorded::{format_rate_csv, parse_rate_csv};

/// Replacement fields: extreme, special and malformed numbers, and a few plausible ones.
const FIELDS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "1e309",
    "0",
    "-0",
    "",
    " ",
    "abc",
    "0x10",
    "1_000",
    "+5",
    "-1",
    "1.5.5",
    "9999999999999999999999",
    "1e10",
    "-3.5",
    "0.02",
    "0.01",
    "💥",
    "1,2",
];

/// One edit of a text.
#[derive(Debug, Clone)]
enum Edit {
    /// Replace the byte at (fraction of the length) by this byte.
    Byte(f64, u8),
    /// Delete the byte at.
    DeleteByte(f64),
    /// Insert a byte at.
    InsertByte(f64, u8),
    /// Replace field `col` of line `line` (fractions of the counts) by this text.
    Field(f64, f64, String),
    /// Replace field of a line by a number.
    Number(f64, f64, f64),
    /// Delete, duplicate a line; swap two.
    DeleteLine(f64),
    DuplicateLine(f64),
    SwapLines(f64, f64),
    /// Cut the text at.
    Truncate(f64),
}

fn edit() -> impl Strategy<Value = Edit> {
    let frac = || 0.0..1.0f64;
    let text = prop_oneof![
        prop::sample::select(FIELDS).prop_map(str::to_string),
        "[ -~]{0,6}",
    ];
    prop_oneof![
        (frac(), any::<u8>()).prop_map(|(a, b)| Edit::Byte(a, b)),
        frac().prop_map(Edit::DeleteByte),
        (frac(), any::<u8>()).prop_map(|(a, b)| Edit::InsertByte(a, b)),
        (frac(), frac(), text).prop_map(|(a, b, t)| Edit::Field(a, b, t)),
        (frac(), frac(), any::<f64>()).prop_map(|(a, b, x)| Edit::Number(a, b, x)),
        frac().prop_map(Edit::DeleteLine),
        frac().prop_map(Edit::DuplicateLine),
        (frac(), frac()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        frac().prop_map(Edit::Truncate),
    ]
}

fn at(frac: f64, n: usize) -> usize {
    ((frac * n as f64) as usize).min(n.saturating_sub(1))
}

/// Apply an edit to `bytes`; `sep` separates fields (`,` for CSV, `=` for TOML).
fn apply(bytes: &mut Vec<u8>, e: &Edit, sep: char) {
    let n = bytes.len();
    let text = || String::from_utf8_lossy(bytes).into_owned();
    let lines_of = |t: &str| t.split('\n').map(str::to_string).collect::<Vec<_>>();
    match e {
        Edit::Byte(p, b) if n > 0 => bytes[at(*p, n)] = *b,
        Edit::DeleteByte(p) if n > 0 => {
            bytes.remove(at(*p, n));
        }
        Edit::InsertByte(p, b) => bytes.insert(at(*p, n + 1), *b),
        Edit::Truncate(p) => bytes.truncate(at(*p, n + 1)),
        Edit::Field(l, c, v) => {
            *bytes = replace_field(&text(), *l, *c, v, sep).into_bytes();
        }
        Edit::Number(l, c, x) => {
            *bytes = replace_field(&text(), *l, *c, &format!("{x:?}"), sep).into_bytes();
        }
        Edit::DeleteLine(l) => {
            let mut lines = lines_of(&text());
            let i = at(*l, lines.len());
            lines.remove(i);
            *bytes = lines.join("\n").into_bytes();
        }
        Edit::DuplicateLine(l) => {
            let mut lines = lines_of(&text());
            let i = at(*l, lines.len());
            let dup = lines[i].clone();
            lines.insert(i, dup);
            *bytes = lines.join("\n").into_bytes();
        }
        Edit::SwapLines(a, b) => {
            let mut lines = lines_of(&text());
            let (i, j) = (at(*a, lines.len()), at(*b, lines.len()));
            lines.swap(i, j);
            *bytes = lines.join("\n").into_bytes();
        }
        _ => {}
    }
}

fn replace_field(text: &str, l: f64, c: f64, v: &str, sep: char) -> String {
    let mut lines: Vec<String> = text.split('\n').map(str::to_string).collect();
    let i = at(l, lines.len());
    if sep == '=' {
        // TOML: the value of a `key = value` line.
        if let Some((k, _)) = lines[i].split_once('=') {
            lines[i] = format!("{k}= {v}");
        }
    } else {
        let mut f: Vec<String> = lines[i].split(sep).map(str::to_string).collect();
        let j = at(c, f.len());
        f[j] = v.to_string();
        lines[i] = f.join(&sep.to_string());
    }
    lines.join("\n")
}

fn mutated(base: &str, edits: &[Edit], sep: char) -> Vec<u8> {
    let mut b = base.as_bytes().to_vec();
    for e in edits {
        apply(&mut b, e, sep);
    }
    b
}

/// A DataError names a line of the file (or the one after its end) and a column within the
/// line's fields (or the one after them), and a known column name.
fn check_error(e: &DataError, bytes: &[u8], headers: &[&str]) -> Result<(), TestCaseError> {
    let text = String::from_utf8_lossy(bytes);
    let lines = text.lines().count().max(1);
    prop_assert!(e.line >= 1 && e.line <= lines + 1, "{e} ({lines} lines)");
    prop_assert!(e.column >= 1, "{e}");
    if let Some(l) = text.lines().nth(e.line - 1) {
        let fields = l.split(',').count();
        prop_assert!(
            e.column <= fields.max(8) + 1,
            "{e}: line has {fields} fields"
        );
    }
    if let Some(name) = &e.column_name {
        prop_assert!(
            headers.iter().any(|h| h.split(',').any(|c| c == name)),
            "{e}: unknown column `{name}`"
        );
    }
    prop_assert!(!e.message.is_empty());
    Ok(())
}

fn imu_record(format: ImuFormat) -> ImuRecord {
    let n = 24;
    ImuRecord {
        format,
        times_s: (0..n).map(|k| k as f64 * 0.01).collect(),
        gyro: (0..n)
            .map(|k| nalgebra::Vector3::new(0.1 * (k as f64).sin(), -0.2, 1e-3))
            .collect(),
        accel: (0..n)
            .map(|k| nalgebra::Vector3::new(-67.6, 0.3 * (k as f64).cos(), -9.8))
            .collect(),
    }
}

const IMU_HEADERS: &[&str] = &[
    slewcal::sim::recorded::IMU_RATES_HEADER,
    slewcal::sim::recorded::IMU_INCREMENTS_HEADER,
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// IMU files, both formats, strict and with gaps bridged.
    #[test]
    fn prop_imu_reader_never_panics_and_names_line_and_column(
        increments in any::<bool>(),
        max_gap_s in prop_oneof![Just(0.0), 0.0..0.1f64],
        edits in prop::collection::vec(edit(), 1..5),
    ) {
        let format = if increments { ImuFormat::Increments } else { ImuFormat::Rates };
        let base = format_imu_csv(&imu_record(format));
        let bytes = mutated(&base, &edits, ',');
        match read_imu_csv(&bytes[..], &ImuReadOptions::bridging(max_gap_s).unwrap()) {
            Err(e) => check_error(&e, &bytes, IMU_HEADERS)?,
            Ok((rec, report)) => {
                prop_assert!(rec.times_s.len() >= 4);
                prop_assert_eq!(rec.gyro.len(), rec.times_s.len());
                prop_assert_eq!(rec.accel.len(), rec.times_s.len());
                prop_assert!(rec.times_s.windows(2).all(|w| w[1] > w[0]));
                prop_assert!(rec.times_s.iter().all(|t| t.is_finite()));
                prop_assert!(rec.gyro.iter().chain(&rec.accel).all(|v| v.iter().all(|x| x.is_finite())));
                let h = report.median_interval_s;
                prop_assert!(h > 0.0 && h.is_finite());
                let gaps = rec.times_s.windows(2).filter(|w| w[1] - w[0] > 1.5 * h).count();
                prop_assert_eq!(gaps, report.gaps_bridged);
                prop_assert!(report.longest_gap_s <= max_gap_s);
            }
        }
    }

    /// Fixes files, with and without an IMU span.
    #[test]
    fn prop_fixes_reader_never_panics_and_names_line_and_column(
        span in any::<bool>(),
        edits in prop::collection::vec(edit(), 1..5),
    ) {
        let fixes: Vec<Fix> = (1..8)
            .map(|k| Fix { t_s: k as f64 * 0.4, x_e: nalgebra::Vector3::new(1529724.9, -4465390.7, 4275239.8 + k as f64) })
            .collect();
        let base = format_fixes_csv(&fixes);
        let bytes = mutated(&base, &edits, ',');
        let span = span.then_some((0.0, 3.0));
        match slewcal::sim::recorded::read_fixes_csv(&bytes[..], span) {
            Err(e) => check_error(&e, &bytes, &[slewcal::sim::recorded::FIXES_HEADER])?,
            Ok(f) => {
                prop_assert!(!f.is_empty());
                prop_assert!(f.windows(2).all(|w| w[1].t_s > w[0].t_s));
                prop_assert!(f.iter().all(|x| x.t_s.is_finite() && x.x_e.iter().all(|v| v.is_finite())));
                if let Some((t0, t1)) = span {
                    prop_assert!(f.iter().all(|x| x.t_s > t0 && x.t_s <= t1 + 1e-9));
                }
            }
        }
    }

    /// Rate files (`replay.file`).
    #[test]
    fn prop_rate_file_reader_never_panics_and_names_line_and_column(
        edits in prop::collection::vec(edit(), 1..5),
    ) {
        let rates: Vec<(f64, nalgebra::Vector3<f64>)> = (0..10)
            .map(|k| (k as f64 * 0.4, nalgebra::Vector3::new(0.8, -0.4 * k as f64, 0.0)))
            .collect();
        let base = format_rate_csv(&rates);
        let bytes = mutated(&base, &edits, ',');
        let text = String::from_utf8_lossy(&bytes);
        match parse_rate_csv(&text) {
            Err(e) => check_error(&e, text.as_bytes(), &[slewcal::sim::recorded::RATE_CSV_HEADER])?,
            Ok(r) => {
                prop_assert!(!r.is_empty() && r[0].0 == 0.0);
                prop_assert!(r.windows(2).all(|w| w[1].0 > w[0].0));
                prop_assert!(r.iter().all(|(t, w)| t.is_finite() && w.iter().all(|x| x.is_finite())));
            }
        }
    }
}

/// Every number of a TOML value is finite.
fn all_finite(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(x) => x.is_finite(),
        toml::Value::Array(a) => a.iter().all(all_finite),
        toml::Value::Table(t) => t.values().all(all_finite),
        _ => true,
    }
}

/// The scenario's keys, `section.key`.
fn scenario_keys() -> Vec<String> {
    let v = toml::Value::try_from(Scenario::default()).unwrap();
    let mut keys = Vec::new();
    for (s, body) in v.as_table().unwrap() {
        keys.push(s.clone());
        for k in body.as_table().unwrap().keys() {
            keys.push(format!("{s}.{k}"));
        }
    }
    keys
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Scenario files: the commented default, mutated. An error names a key of the scenario
    /// (or, for a syntax error, the line and column); an accepted scenario has only finite
    /// numbers, builds its system, and has fixes.
    #[test]
    fn prop_scenario_reader_never_panics_and_names_the_key(
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let base = Scenario::commented_default();
        let bytes = mutated(&base, &edits, '=');
        let text = String::from_utf8_lossy(&bytes);
        let keys = scenario_keys();
        let known = |k: &str| {
            let stem = k.split('[').next().unwrap_or(k);
            keys.iter().any(|key| key == stem)
        };
        match Scenario::from_toml_str(&text) {
            Err(ScenarioError::Parse { key, message }) => {
                prop_assert!(!key.is_empty() && !message.is_empty());
                if key == "(top level)" {
                    prop_assert!(message.contains("(line "), "{}", message);
                } else {
                    // An unknown key's error names where it is (its section, or the key).
                    let section = key.split('.').next().unwrap_or(&key);
                    prop_assert!(known(&key) || known(section) || message.contains("unknown"), "{} {}", key, message);
                }
            }
            Err(ScenarioError::Range { key, value, allowed }) => {
                prop_assert!(known(&key), "unknown key {}", key);
                prop_assert!(!value.is_empty() && !allowed.is_empty());
            }
            Err(ScenarioError::Keys { keys: named, message }) => {
                prop_assert!(!named.is_empty() && named.iter().all(|k| known(k)), "{:?}", named);
                prop_assert!(!message.is_empty());
            }
            // The file errors of `Scenario::from_file`: text reads no file.
            Err(e @ (ScenarioError::ReadFile { .. }
            | ScenarioError::InFile { .. }
            | ScenarioError::ReadKeyFile { .. }
            | ScenarioError::RateFile { .. })) => {
                prop_assert!(false, "from_toml_str read a file: {}", e);
            }
            Ok(s) => {
                prop_assert!(all_finite(&toml::Value::try_from(&s).unwrap()));
                let system = s.system().unwrap();
                let fixes = system.fixture.measurement_times(s.calibration.duration_s);
                prop_assert!(!fixes.is_empty());
                // The squares of the priors and of the fix σ stay finite and positive.
                let p0 = slewcal::filter::prior_covariance(&system);
                prop_assert!(p0.iter().all(|x| x.is_finite()));
                prop_assert!(p0.diagonal().iter().all(|x| *x > 0.0));
                let r = system.fixture.measurements()[0].sigma().powi(2);
                prop_assert!(r.is_finite() && r > 0.0);
                prop_assert!(s.validate().is_ok());
            }
        }
    }
}

/// The hand-written kinds of bad data, each also reached by the mutations above, checked once
/// more by name: every one an error at its line and column.
#[test]
fn the_hand_written_kinds_are_errors_at_their_line_and_column() {
    let base = format_imu_csv(&imu_record(ImuFormat::Rates));
    let with = |l: usize, c: usize, v: &str| {
        let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
        let mut f: Vec<String> = lines[l - 1].split(',').map(str::to_string).collect();
        f[c - 1] = v.to_string();
        lines[l - 1] = f.join(",");
        lines.join("\n")
    };
    for (text, line, col) in [
        (with(5, 3, "abc"), 5, 3),
        (with(7, 6, "NaN"), 7, 6),
        (with(9, 2, "1e300"), 9, 2),
        (with(10, 1, "0.05"), 10, 1),
        (with(10, 1, "0.07"), 10, 1), // equal to line 9's time
        (with(1, 2, "gyro"), 1, 2),
    ] {
        let e = read_imu_csv(text.as_bytes(), &ImuReadOptions::default()).unwrap_err();
        assert_eq!((e.line, e.column), (line, col), "{e}");
    }
}
