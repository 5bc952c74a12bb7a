//! Where a recording is static, for zero-velocity updates (issue 12, the rate table):
//!
//! * **Static-intervals CSV**, [`STATIC_HEADER`]: `start_s, end_s`, one interval per row,
//!   increasing and not overlapping ([`read_static_csv`], [`format_static_csv`]);
//! * **the detector** ([`detect_static`]): a window of `window_s` is static when the norm of
//!   its mean gyro rate is at most `rate_limit_rad_s` (at rest the gyros read Earth rate,
//!   15 °/h; PSINS's test is 20 °/h); consecutive static windows make one interval;
//! * **the updates** ([`zupts_in`]): the epochs `k / rate_hz` (k ≥ 1, counted from t = 0 like
//!   the fixture's schedule) inside the intervals and the recording, each a [`Zupt`] of zero
//!   reference velocity.

use super::csv::{check_bound, data_err, short_number, DataError, TableReader};
use super::recorded::{ImuFormat, ImuRecord, Zupt, MAX_ABS_TIME_S};
use nalgebra::Vector3;
use std::io::BufRead;

/// How an estimate from recorded data makes its zero-velocity updates: their rate, and the
/// static detector's window and rate limit for data that come without static intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZuptSpec {
    pub rate_hz: f64,
    pub detector_window_s: f64,
    pub detector_rate_limit_rad_s: f64,
}

/// The header of a static-intervals file.
pub const STATIC_HEADER: &str = "start_s,end_s";

/// A time interval in which the IMU is at rest (s).
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct StaticInterval {
    pub start_s: f64,
    pub end_s: f64,
}

/// Static intervals given as rows `(start_s, end_s)`, read exactly as the rows of a
/// static-intervals file ([`read_static_csv`]); an error's line is the row's index + 2.
pub fn read_static_rows(rows: &[[f64; 2]]) -> Result<Vec<StaticInterval>, DataError> {
    let mut text = String::from(STATIC_HEADER);
    text.push('\n');
    for r in rows {
        super::recorded::push_row(&mut text, r);
    }
    read_static_csv(text.as_bytes())
}

/// Read a static-intervals file (see the module doc).
pub fn read_static_csv(reader: impl BufRead) -> Result<Vec<StaticInterval>, DataError> {
    let mut r = TableReader::new(reader, &[STATIC_HEADER])?;
    let names = r.columns.clone();
    let mut v = [0.0; 2];
    let mut out: Vec<StaticInterval> = Vec::new();
    while let Some(line) = r.next_row(&mut v)? {
        check_bound(line, &names, &v, 0..2, MAX_ABS_TIME_S, "a time in s")?;
        if v[1] < v[0] {
            return Err(data_err(
                line,
                2,
                Some("end_s"),
                format!(
                    "{} is before start_s = {}; allowed: end_s ≥ start_s",
                    short_number(v[1]),
                    short_number(v[0])
                ),
            ));
        }
        if let Some(prev) = out.last() {
            if v[0] < prev.end_s {
                return Err(data_err(
                    line,
                    1,
                    Some("start_s"),
                    format!(
                        "{} is before the previous interval's end {}; allowed: increasing, \
                         non-overlapping intervals",
                        short_number(v[0]),
                        short_number(prev.end_s)
                    ),
                ));
            }
        }
        out.push(StaticInterval {
            start_s: v[0],
            end_s: v[1],
        });
    }
    if out.is_empty() {
        return Err(data_err(
            r.lines.line,
            1,
            None,
            "no static intervals".into(),
        ));
    }
    Ok(out)
}

/// Parse a static-intervals file's text (see [`read_static_csv`]).
pub fn parse_static_csv(text: &str) -> Result<Vec<StaticInterval>, DataError> {
    read_static_csv(text.as_bytes())
}

/// Static intervals as CSV, with round-trip precision.
pub fn format_static_csv(intervals: &[StaticInterval]) -> String {
    let mut out = String::from(STATIC_HEADER);
    out.push('\n');
    for i in intervals {
        out.push_str(&format!("{:?},{:?}\n", i.start_s, i.end_s));
    }
    out
}

/// The static intervals of a set of update times spaced `1 / rate_hz` apart: each run of
/// consecutive epochs is one interval from its first to its last epoch.
pub fn intervals_of(times_s: &[f64], rate_hz: f64) -> Vec<StaticInterval> {
    let gap = 1.5 / rate_hz;
    let mut out: Vec<StaticInterval> = Vec::new();
    for &t in times_s {
        match out.last_mut() {
            Some(last) if t - last.end_s <= gap => last.end_s = t,
            _ => out.push(StaticInterval {
                start_s: t,
                end_s: t,
            }),
        }
    }
    out
}

/// The zero-velocity updates at `rate_hz` inside `intervals` and within `(t0, t1]`.
pub fn zupts_in(intervals: &[StaticInterval], rate_hz: f64, (t0, t1): (f64, f64)) -> Vec<Zupt> {
    let mut out = Vec::new();
    for i in intervals {
        let k0 = ((i.start_s.max(t0) * rate_hz) - 1e-6).ceil().max(1.0) as u64;
        for k in k0.. {
            let t = k as f64 / rate_hz;
            if t > i.end_s + 1e-9 || t > t1 + 1e-9 {
                break;
            }
            if t > t0 + 1e-9 && t >= i.start_s - 1e-9 {
                out.push(Zupt {
                    t_s: t,
                    v_e: Vector3::zeros(),
                });
            }
        }
    }
    out
}

/// The static intervals the detector finds in `imu` (see the module doc): non-overlapping
/// windows of about `window_s` (at least two samples), static when `|mean ω̃| ≤
/// rate_limit_rad_s`.
pub fn detect_static(imu: &ImuRecord, window_s: f64, rate_limit_rad_s: f64) -> Vec<StaticInterval> {
    let t = &imu.times_s;
    let n = t.len();
    if n < 2 {
        return Vec::new();
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let per = ((window_s / dt).round() as usize).max(2);
    let mut out: Vec<StaticInterval> = Vec::new();
    let mut i = 0;
    while i + per <= n {
        let w = i..i + per;
        let mean = match imu.format {
            ImuFormat::Rates => imu.gyro[w.clone()].iter().sum::<Vector3<f64>>() / per as f64,
            // An increment covers the interval that ends at its time: the window's first
            // sample's increment belongs before it.
            ImuFormat::Increments => {
                imu.gyro[i + 1..i + per].iter().sum::<Vector3<f64>>() / (t[i + per - 1] - t[i])
            }
        };
        if mean.norm() <= rate_limit_rad_s {
            let (a, b) = (t[i], t[i + per - 1]);
            match out.last_mut() {
                Some(last) if a - last.end_s <= 1.5 * dt => last.end_s = b,
                _ => out.push(StaticInterval {
                    start_s: a,
                    end_s: b,
                }),
            }
        }
        i += per - 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_round_trip_and_bad_rows_name_their_column() {
        let iv = vec![
            StaticInterval {
                start_s: 0.2,
                end_s: 70.0,
            },
            StaticInterval {
                start_s: 80.4,
                end_s: 169.0,
            },
        ];
        assert_eq!(parse_static_csv(&format_static_csv(&iv)).unwrap(), iv);
        let e = parse_static_csv("start_s,end_s\n5,4\n").unwrap_err();
        assert_eq!((e.line, e.column), (2, 2), "{e}");
        let e = parse_static_csv("start_s,end_s\n1,4\n3,5\n").unwrap_err();
        assert_eq!((e.line, e.column), (3, 1), "{e}");
        assert!(parse_static_csv("start_s,end_s\n").is_err());
    }

    #[test]
    fn zupts_fall_on_the_schedule_inside_the_intervals() {
        let iv = [
            StaticInterval {
                start_s: 0.0,
                end_s: 1.0,
            },
            StaticInterval {
                start_s: 2.1,
                end_s: 3.0,
            },
        ];
        let z: Vec<f64> = zupts_in(&iv, 5.0, (0.0, 10.0))
            .iter()
            .map(|z| z.t_s)
            .collect();
        let want = [0.2, 0.4, 0.6, 0.8, 1.0, 2.2, 2.4, 2.6, 2.8, 3.0];
        assert_eq!(z.len(), want.len(), "{z:?}");
        for (a, b) in z.iter().zip(want) {
            assert!((a - b).abs() < 1e-12);
        }
        // The epochs of a run of ZUPTs give back their interval.
        let back = intervals_of(&z, 5.0);
        assert_eq!(back.len(), 2);
        assert!((back[1].start_s - 2.2).abs() < 1e-12 && (back[1].end_s - 3.0).abs() < 1e-12);
    }
}
