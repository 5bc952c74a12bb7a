//! The strict reader behind every recorded-data file ([`crate::sim::recorded`]): a CSV with a
//! fixed header read one line at a time ([`TableReader`], over [`TextLines`], which the other
//! tools' text logs use too), every field a finite number, the
//! first column (time) strictly increasing, blank lines skipped; and its error, [`DataError`],
//! naming the line and column (1-based, as an editor shows them) and the column's name. No
//! equations.

use std::io::BufRead;

/// Largest |time| of a row (s): about 300 years, room for Unix time stamps.
pub const MAX_ABS_TIME_S: f64 = 1e10;

/// The message of a gap error starts with this.
pub(crate) const GAP_MESSAGE: &str = "gap of ";

/// A data file that could not be used; line and column are 1-based.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}{}: {message}", column_name.as_ref().map(|n| format!(" (`{n}`)")).unwrap_or_default())]
pub struct DataError {
    pub line: usize,
    pub column: usize,
    pub column_name: Option<String>,
    pub message: String,
}

impl DataError {
    /// Whether this is a gap in the IMU samples longer than [`ImuReadOptions::max_gap_s`](crate::sim::recorded::ImuReadOptions::max_gap_s)
    /// (a caller may say how to bridge it).
    pub fn is_gap(&self) -> bool {
        self.message.starts_with(GAP_MESSAGE)
    }
}

pub(crate) fn data_err(
    line: usize,
    column: usize,
    name: Option<&str>,
    message: String,
) -> DataError {
    DataError {
        line,
        column,
        column_name: name.map(str::to_string),
        message,
    }
}

/// A number for a message: at most 10 significant digits (no binary noise such as
/// `1.0199999999999996`), in exponent form when very large or small.
pub fn short_number(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.9e}").parse().unwrap_or(x);
    let a = rounded.abs();
    if !(1e-4..1e9).contains(&a) {
        format!("{rounded:e}")
    } else {
        format!("{rounded}")
    }
}

/// A row: its line number and values.
pub(crate) type Row = (usize, Vec<f64>);

/// The rows of a CSV with a fixed header, read one line at a time: the header is chosen among
/// `headers` (the closest one names the error), every field must be a finite number, and the
/// first column (time) must increase strictly. Blank lines are skipped.
pub(crate) struct TableReader<'h, R> {
    /// The file's lines (`lines.line`: the 1-based number of the last line read).
    pub lines: TextLines<R>,
    /// Which of the headers the file has, and its column names.
    pub choice: usize,
    pub columns: Vec<&'h str>,
    /// Line and time of the previous row.
    prev: Option<(usize, f64)>,
    /// Pass a row whose time equals the previous row's on to the caller (who decides between
    /// an exact duplicate and an error); false: it is an error here.
    pub allow_repeats: bool,
}

impl<'h, R: BufRead> TableReader<'h, R> {
    /// Read the header.
    pub fn new(reader: R, headers: &[&'h str]) -> Result<Self, DataError> {
        let mut r = TableReader {
            lines: TextLines::new(reader),
            choice: 0,
            columns: Vec::new(),
            prev: None,
            allow_repeats: false,
        };
        if !r.lines.next_line()? {
            return Err(data_err(
                1,
                1,
                None,
                "empty file (expected a header)".into(),
            ));
        }
        let hline = r.lines.line;
        let cols: Vec<&str> = r.lines.buf.split(',').map(str::trim).collect();
        let (k, want) = headers
            .iter()
            .enumerate()
            .map(|(k, h)| (k, h.split(',').collect::<Vec<_>>()))
            .max_by_key(|(_, want)| cols.iter().zip(want).filter(|(a, b)| a == b).count())
            .expect("at least one header");
        if cols != want {
            let alternatives = headers
                .iter()
                .map(|h| format!("`{h}`"))
                .collect::<Vec<_>>()
                .join(" or ");
            // The first column that differs from the closest header.
            let c = (0..want.len().max(cols.len()))
                .find(|&c| cols.get(c) != want.get(c))
                .unwrap_or(0);
            let message = match (cols.get(c), want.get(c)) {
                (_, Some(w)) if !cols.contains(w) => format!("missing column `{w}`"),
                (Some(found), Some(w)) => format!("column `{found}` where `{w}` is expected"),
                (Some(found), None) => format!("unexpected column `{found}`"),
                (None, _) => "missing columns".into(),
            };
            return Err(data_err(
                hline,
                c + 1,
                None,
                format!("{message}; the header must be {alternatives}"),
            ));
        }
        r.choice = k;
        r.columns = want;
        Ok(r)
    }

    /// The next row's values into `values` (one per column); its line number, or `None` at
    /// the end of the file.
    pub fn next_row(&mut self, values: &mut [f64]) -> Result<Option<usize>, DataError> {
        if !self.lines.next_line()? {
            return Ok(None);
        }
        let (line, want) = (self.lines.line, &self.columns);
        let mut n = 0;
        for (c, f) in self.lines.buf.split(',').map(str::trim).enumerate() {
            if c >= want.len() {
                let count = self.lines.buf.split(',').count();
                return Err(data_err(
                    line,
                    want.len() + 1,
                    None,
                    format!("{count} values where the header has {}", want.len()),
                ));
            }
            let x: f64 = f.parse().map_err(|_| {
                data_err(line, c + 1, Some(want[c]), format!("`{f}` is not a number"))
            })?;
            if !x.is_finite() {
                return Err(data_err(
                    line,
                    c + 1,
                    Some(want[c]),
                    format!("`{f}` is not a finite number"),
                ));
            }
            values[c] = x;
            n += 1;
        }
        if n < want.len() {
            return Err(data_err(
                line,
                n + 1,
                Some(want[n]),
                format!("missing value: {n} of {} columns", want.len()),
            ));
        }
        let t = values[0];
        if t.abs() > MAX_ABS_TIME_S {
            return Err(data_err(
                line,
                1,
                Some(want[0]),
                format!(
                    "time {} s is out of range; allowed: |time| ≤ {MAX_ABS_TIME_S:e} s",
                    short_number(t)
                ),
            ));
        }
        if let Some((pl, prev)) = self.prev {
            if t == prev && !self.allow_repeats {
                return Err(data_err(
                    line,
                    1,
                    Some(want[0]),
                    format!(
                        "time {} s repeats the time of line {pl}; each row needs a later time than the one before",
                        short_number(t)
                    ),
                ));
            }
            if t < prev {
                return Err(data_err(
                    line,
                    1,
                    Some(want[0]),
                    format!(
                        "time {} s does not increase (line {pl}: {} s)",
                        short_number(t),
                        short_number(prev)
                    ),
                ));
            }
        }
        self.prev = Some((line, t));
        Ok(Some(line))
    }
}

/// Rows of a CSV with a fixed header: which header, and `(line number, values)` per row (see
/// [`TableReader`]).
pub(crate) fn parse_table(text: &str, headers: &[&str]) -> Result<(usize, Vec<Row>), DataError> {
    let mut r = TableReader::new(text.as_bytes(), headers)?;
    let mut v = vec![0.0; r.columns.len()];
    let mut rows = Vec::new();
    while let Some(line) = r.next_row(&mut v)? {
        rows.push((line, v.clone()));
    }
    Ok((r.choice, rows))
}

/// Check `|v[c]| ≤ bound` for the columns `cols`, naming the first that is not.
pub(crate) fn check_bound(
    line: usize,
    names: &[&str],
    v: &[f64],
    cols: std::ops::Range<usize>,
    bound: f64,
    what: &str,
) -> Result<(), DataError> {
    for c in cols {
        if v[c].abs() > bound {
            return Err(data_err(
                line,
                c + 1,
                Some(names[c]),
                format!(
                    "{} is out of range; allowed: |value| ≤ {} ({what})",
                    short_number(v[c]),
                    short_number(bound)
                ),
            ));
        }
    }
    Ok(())
}

/// A text file read one line at a time: blank lines skipped, a UTF-8 byte-order mark on the
/// first line dropped, line numbers 1-based (the CSV tables here and the other tools' text logs,
/// [`crate::sim::imu_file`]).
pub(crate) struct TextLines<R> {
    reader: R,
    pub line: usize,
    pub buf: String,
}

impl<R: BufRead> TextLines<R> {
    pub fn new(reader: R) -> Self {
        TextLines {
            reader,
            line: 0,
            buf: String::new(),
        }
    }

    /// The next non-blank line into `buf`, without its line end; false at the end.
    pub fn next_line(&mut self) -> Result<bool, DataError> {
        loop {
            self.buf.clear();
            self.line += 1;
            let n = self.reader.read_line(&mut self.buf).map_err(|e| {
                data_err(
                    self.line,
                    1,
                    None,
                    if e.kind() == std::io::ErrorKind::InvalidData {
                        "not UTF-8 text".into()
                    } else {
                        format!("cannot read: {e}")
                    },
                )
            })?;
            if n == 0 {
                return Ok(false);
            }
            if self.line == 1 && self.buf.starts_with('\u{feff}') {
                self.buf.drain(..3);
            }
            if !self.buf.trim().is_empty() {
                let end = self.buf.trim_end_matches(['\n', '\r']).len();
                self.buf.truncate(end);
                return Ok(true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_have_no_binary_noise() {
        assert_eq!(short_number(1.0199999999999996), "1.02");
        assert_eq!(short_number(0.020000000000000018), "0.02");
        assert_eq!(short_number(1e300), "1e300");
        assert_eq!(short_number(-2.5e-7), "-2.5e-7");
        assert_eq!(short_number(30.0), "30");
        assert_eq!(short_number(0.0), "0");
    }
}
