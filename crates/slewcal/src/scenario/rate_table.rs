//! `[fixture] kind = "rate_table"` (issue 12): the `[rate_table]` section — the table's
//! rotations about body axes, their smoothing, the initial attitude and the references — its
//! validation, the fixture it builds ([`crate::fixture::RateTable`]) and the motion the
//! calibration `table_sequence` flies ([`RateTableSection::sequence`], the same one).
//!
//! Each row of `rotations` is `{ axis, angle_deg, duration_s, dwell_before_s, dwell_after_s }`;
//! the rows follow one another from t = 0: dwell before, the turn (a ramp of `angle_deg` over
//! `duration_s` about the body axis, smoothed by `smoothing_s`), dwell after. The default is
//! PSINS's 19-position sequence ([`crate::maneuver::body_sequence::psins_19_position`]).

use super::fixture::{FixtureKind, MAX_MEASUREMENTS};
use super::{show, Scenario, ScenarioError};
use crate::fixture::{Fixture, RateTable, TableReference, ZuptWhen};
use crate::maneuver::body_sequence::{psins_19_position, psins_attitude_to_ned};
use crate::maneuver::{rpy_deg_to_matrix, BodyRotation, BodySequence};
use crate::model::earth::{Earth, Geodetic};
use crate::section;
use crate::sim::static_intervals::ZuptSpec;
use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Serialize};

/// How `rate_table.initial_rpy_deg` reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AttitudeConvention {
    /// `C_P^S = R_z(yaw) R_y(pitch) R_x(roll)`, S the site's NED (slewcal's orientations).
    Ned,
    /// PSINS's `a2mat`: `C_b^n = R_z(yaw) R_x(pitch) R_y(roll)`, n east-north-up.
    Psins,
}

/// One row of `rate_table.rotations`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RotationRow {
    /// The body axis, `+x`, `-x`, `+y`, `-y`, `+z` or `-z`.
    pub axis: String,
    /// The angle turned about it (deg; with the axis, its sign gives the sense).
    pub angle_deg: f64,
    /// How long the turn takes (s).
    pub duration_s: f64,
    /// Dwell before the turn (s).
    #[serde(default)]
    pub dwell_before_s: f64,
    /// Dwell after it (s).
    #[serde(default)]
    pub dwell_after_s: f64,
}

/// The rows of PSINS's 19-position sequence.
pub fn psins_rows() -> Vec<RotationRow> {
    let (rotations, total_s) = psins_19_position();
    let n = rotations.len();
    rotations
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let next = rotations.get(k + 1).map_or(total_s, |q| q.start_s);
            let a = r.axis_p.into_inner();
            let axis = if a.x.abs() > 0.5 {
                ("x", a.x)
            } else if a.y.abs() > 0.5 {
                ("y", a.y)
            } else {
                ("z", a.z)
            };
            RotationRow {
                axis: format!("{}{}", if axis.1 > 0.0 { "+" } else { "-" }, axis.0),
                angle_deg: r.angle_rad.to_degrees().round(),
                duration_s: r.duration_s,
                dwell_before_s: if k == 0 { r.start_s } else { 0.0 },
                dwell_after_s: if k + 1 == n {
                    total_s - r.end_s()
                } else {
                    next - r.end_s()
                },
            }
        })
        .collect()
}

section! {
    /// The rate table (issue 12): its rotations about body axes and its references (ZUPT,
    /// attitude and position fixes); the site is `[site]`.
    pub struct RateTableSection = "rate_table" {
        /// initial attitude of the body on the table, [roll, pitch, yaw] (deg), read as
        /// attitude_convention says
        pub initial_rpy_deg: [f64; 3] = [-91.0, 1.0, -91.0], range each(-360.0, 360.0);
        /// how initial_rpy_deg reads: "ned" (C_P^S = R_z(yaw) R_y(pitch) R_x(roll) in the
        /// site's NED) or "psins" (PSINS's a2mat: C_b^n = R_z(yaw) R_x(pitch) R_y(roll),
        /// n = east-north-up, body +x up at roll −91°, pitch 1°, yaw −91°)
        pub attitude_convention: AttitudeConvention = AttitudeConvention::Psins;
        /// the rotations in order, each { axis = "+x" | "-x" | "+y" | "-y" | "+z" | "-z",
        /// angle_deg (0 < |angle| ≤ 3600), duration_s (0 < duration ≤ 1e5),
        /// dwell_before_s, dwell_after_s (0 … 1e6, default 0) }; default: PSINS's
        /// 19-position sequence (982 s)
        pub rotations: Vec<RotationRow> = psins_rows();
        /// time constant τ of the zero-phase first-order smoothing of each angle ramp (s);
        /// 0: plain ramps
        pub smoothing_s: f64 = 0.1, range closed(0.0, 10.0);
        /// zero-velocity updates per second
        pub zupt_rate_hz: f64 = 5.0, range above(0.0, 1000.0);
        /// 1σ of each axis of a zero-velocity update (m/s)
        pub zupt_sigma_m_s: f64 = 1e-3, range closed(1e-9, 10.0);
        /// when the zero-velocity updates apply: "static" (only while the table's rate
        /// relative to the site is at most static_rate_limit_rad_s) or "always"
        pub zupt_when: ZuptWhen = ZuptWhen::Static;
        /// the table counts as static while |ω_SP| is at most this (rad/s; 20 °/h as PSINS)
        pub static_rate_limit_rad_s: f64 = 20.0 / 3600.0 * std::f64::consts::PI / 180.0,
            range closed(0.0, 1.0);
        /// length of a window of the static detector, which finds the static intervals of
        /// recorded data that come without them (s)
        pub detector_window_s: f64 = 1.0, range closed(0.01, 3600.0);
        /// a detector window is static when the norm of its mean gyro rate is at most this
        /// (rad/s; at rest the gyros read Earth rate, 7.3e-5 rad/s; default 20 °/h)
        pub detector_rate_limit_rad_s: f64 = 20.0 / 3600.0 * std::f64::consts::PI / 180.0,
            range closed(0.0, 1.0);
        /// attitude fixes from the table's encoders per second; 0: none
        pub attitude_fix_rate_hz: f64 = 0.0, range closed(0.0, 1000.0);
        /// 1σ of each axis of an attitude fix (rad)
        pub attitude_fix_sigma_rad: f64 = 1e-5, range closed(1e-12, 1.0);
        /// position fixes per second; 0: none
        pub position_fix_rate_hz: f64 = 0.0, range closed(0.0, 1000.0);
        /// 1σ of each axis of a position fix (m)
        pub position_fix_sigma_m: f64 = 1e-3, range closed(1e-9, 100.0);
    }
}

section! {
    /// The rate table's designed sequence (issue 13, `slewcal design` on a rate table;
    /// [`crate::design::table`]): at most max_turns turns of ±90° or 180° about body axes at
    /// turn_rate_deg_s, dwells of at least min_dwell_s, laid over total_s, chosen so that every
    /// instrument state's 1σ comes nearest to (or below) that of the rotations of
    /// [rate_table].
    pub struct TableDesignSection = "table_design" {
        /// most turns the sequence makes, an integer
        pub max_turns: u32 = 12, range closed(1.0, 64.0);
        /// least dwell before, between and after the turns (s)
        pub min_dwell_s: f64 = 10.0, range closed(0.0, 1e5);
        /// the sequence's length (s); 0: half the length of rate_table.rotations
        pub total_s: f64 = 0.0, range closed(0.0, 1e6);
        /// the table's rate during a turn (deg/s; a quarter turn takes 90/rate s)
        pub turn_rate_deg_s: f64 = 10.0, range above(0.0, 1000.0);
        /// sweeps of the local search per start, at most (each a move to the best improving
        /// neighbour of the first batch that has one, or a halving of the dwell step when none
        /// improves), an integer
        pub max_sweeps: u32 = 60, range closed(1.0, 10000.0);
        /// seeded random starts besides rate_table.rotations (its first max_turns), an integer
        pub random_starts: u32 = 1, range closed(0.0, 64.0);
        /// seed of the random starts, an integer
        pub seed: u32 = 1, range closed(0.0, 1e8);
        /// integration step of the search's covariance runs (s; coarser than calibration.step_s
        /// is faster and ranks sequences alike); the best is then polished, and every figure
        /// reported, at calibration.step_s; 0: calibration.step_s throughout
        pub search_step_s: f64 = 0.1, range closed(0.0, 10.0),
            note "and ≤ the table's shortest measurement interval";
        /// sweeps of the polish at calibration.step_s from the search's best, at most (as
        /// max_sweeps), an integer
        pub polish_sweeps: u32 = 20, range closed(0.0, 10000.0);
    }
}

impl RateTableSection {
    /// The table's motion at `site`: its rows laid end to end from t = 0.
    pub fn sequence(&self, site: &Geodetic, earth: Earth) -> BodySequence {
        let mut t = 0.0;
        let mut rotations = Vec::with_capacity(self.rotations.len());
        for row in &self.rotations {
            t += row.dwell_before_s;
            rotations.push(BodyRotation {
                axis_p: axis_of(&row.axis).expect("validated axis"),
                angle_rad: row.angle_deg.to_radians(),
                start_s: t,
                duration_s: row.duration_s,
            });
            t += row.duration_s + row.dwell_after_s;
        }
        let [roll, pitch, yaw] = self.initial_rpy_deg.map(f64::to_radians);
        let c0_p_to_site = match self.attitude_convention {
            AttitudeConvention::Ned => rpy_deg_to_matrix(&self.initial_rpy_deg),
            AttitudeConvention::Psins => psins_attitude_to_ned(pitch, roll, yaw),
        };
        BodySequence::new(
            site.c_ned_to_ecef(),
            c0_p_to_site,
            rotations,
            self.smoothing_s,
            earth,
        )
    }

    /// The fastest of the table's measurement rates: ZUPTs, attitude and position fixes (Hz).
    pub fn fastest_rate_hz(&self) -> f64 {
        [
            self.zupt_rate_hz,
            self.attitude_fix_rate_hz,
            self.position_fix_rate_hz,
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }

    /// An integration step `step_s` given by `key` is at most the table's shortest
    /// measurement interval (`1 / fastest_rate_hz`), or an error naming `key` and that range.
    pub fn check_step(&self, key: &str, step_s: f64) -> Result<(), ScenarioError> {
        let fastest = self.fastest_rate_hz();
        if step_s > 1.0 / fastest {
            let short = key.rsplit('.').next().unwrap_or(key);
            return Err(ScenarioError::range(
                key,
                show(step_s),
                format!(
                    "{short} ≤ the table's shortest measurement interval, 1/{} Hz = {} s",
                    show(fastest),
                    show(1.0 / fastest)
                ),
            ));
        }
        Ok(())
    }

    /// The length of the rows laid end to end (s).
    pub fn total_s(&self) -> f64 {
        self.rotations
            .iter()
            .map(|r| r.dwell_before_s + r.duration_s + r.dwell_after_s)
            .sum()
    }
}

/// The unit body axis of `+x` … `-z`.
pub(crate) fn axis_of(name: &str) -> Option<Unit<Vector3<f64>>> {
    let a = match name {
        "+x" | "x" => Vector3::x_axis(),
        "-x" => -Vector3::x_axis(),
        "+y" | "y" => Vector3::y_axis(),
        "-y" => -Vector3::y_axis(),
        "+z" | "z" => Vector3::z_axis(),
        "-z" => -Vector3::z_axis(),
        _ => return None,
    };
    Some(a)
}

/// The site and Earth of a scenario.
pub(crate) fn site_and_earth(s: &Scenario) -> (Geodetic, Earth) {
    (s.site_geodetic(), s.earth())
}

/// The rate table (`[rate_table]`, `[site]`).
pub struct RateTableKind;

impl RateTableKind {
    fn table(s: &Scenario) -> RateTable {
        let t = &s.rate_table;
        let (site, earth) = site_and_earth(s);
        let reference =
            |rate_hz: f64, sigma: f64| (rate_hz > 0.0).then_some(TableReference { rate_hz, sigma });
        RateTable::new(
            site,
            t.sequence(&site, earth),
            TableReference {
                rate_hz: t.zupt_rate_hz,
                sigma: t.zupt_sigma_m_s,
            },
            t.zupt_when,
            t.static_rate_limit_rad_s,
            reference(t.attitude_fix_rate_hz, t.attitude_fix_sigma_rad),
            reference(t.position_fix_rate_hz, t.position_fix_sigma_m),
        )
    }
}

impl FixtureKind for RateTableKind {
    fn name(&self) -> &'static str {
        "rate_table"
    }

    fn doc(&self) -> &'static str {
        "a rate table turning the IMU about its body axes at a fixed site, with zero-velocity \
         updates and optional attitude and position fixes ([rate_table], [site])"
    }

    fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let t = &s.rate_table;
        if t.rotations.is_empty() {
            return Err(ScenarioError::range(
                "rate_table.rotations",
                "[]",
                "at least one rotation",
            ));
        }
        for (i, r) in t.rotations.iter().enumerate() {
            let key = |k: &str| format!("rate_table.rotations[{i}].{k}");
            if axis_of(&r.axis).is_none() {
                return Err(ScenarioError::range(
                    key("axis"),
                    format!("\"{}\"", r.axis),
                    "one of \"+x\", \"-x\", \"+y\", \"-y\", \"+z\", \"-z\"",
                ));
            }
            let checks = [
                (
                    "angle_deg",
                    r.angle_deg.abs(),
                    0.0,
                    3600.0,
                    true,
                    "0 < |angle_deg| ≤ 3600",
                ),
                (
                    "duration_s",
                    r.duration_s,
                    0.0,
                    1e5,
                    true,
                    "0 < duration_s ≤ 1e5",
                ),
                (
                    "dwell_before_s",
                    r.dwell_before_s,
                    0.0,
                    1e6,
                    false,
                    "0 ≤ dwell_before_s ≤ 1e6",
                ),
                (
                    "dwell_after_s",
                    r.dwell_after_s,
                    0.0,
                    1e6,
                    false,
                    "0 ≤ dwell_after_s ≤ 1e6",
                ),
            ];
            for (name, v, min, max, open, text) in checks {
                let ok = v.is_finite() && v <= max && if open { v > min } else { v >= min };
                if !ok {
                    let shown = match name {
                        "angle_deg" => r.angle_deg,
                        _ => v,
                    };
                    return Err(ScenarioError::range(key(name), show(shown), text));
                }
            }
        }
        let c = &s.calibration;
        let mut count = (c.duration_s * t.zupt_rate_hz).floor();
        for rate in [t.attitude_fix_rate_hz, t.position_fix_rate_hz] {
            count += (c.duration_s * rate).floor();
        }
        if c.duration_s * t.zupt_rate_hz < 1.0 {
            return Err(ScenarioError::Keys {
                keys: vec![
                    "calibration.duration_s".into(),
                    "rate_table.zupt_rate_hz".into(),
                ],
                message: format!(
                    "no zero-velocity update within the calibration: 1/zupt_rate_hz = {} s is \
                     longer than duration_s = {} s; allowed: 1/zupt_rate_hz ≤ duration_s",
                    show(1.0 / t.zupt_rate_hz),
                    show(c.duration_s)
                ),
            });
        }
        if count > MAX_MEASUREMENTS {
            return Err(ScenarioError::Keys {
                keys: vec![
                    "calibration.duration_s".into(),
                    "rate_table.zupt_rate_hz".into(),
                ],
                message: format!(
                    "{} measurements of the table; allowed: at most {MAX_MEASUREMENTS:e}",
                    show(count)
                ),
            });
        }
        t.check_step("calibration.step_s", c.step_s)?;
        // "static" is judged on the table's own sequence, so only the calibration that flies
        // it may use it.
        if t.zupt_when == ZuptWhen::Static {
            if let Some((i, other)) = s
                .study
                .calibrations
                .iter()
                .enumerate()
                .find(|(_, c)| c.as_str() != "table_sequence")
            {
                return Err(ScenarioError::range(
                    format!("study.calibrations[{i}]"),
                    format!("\"{other}\""),
                    "\"table_sequence\" only while rate_table.zupt_when = \"static\" (the \
                     table's dwells are those of its own rotations; use zupt_when = \"always\" \
                     to fly another calibration on the table)",
                ));
            }
        }
        Ok(())
    }

    fn build(&self, s: &Scenario) -> Box<dyn Fixture> {
        Box::new(Self::table(s))
    }

    fn zupt_spec(&self, s: &Scenario) -> Option<ZuptSpec> {
        let t = &s.rate_table;
        Some(ZuptSpec {
            rate_hz: t.zupt_rate_hz,
            detector_window_s: t.detector_window_s,
            detector_rate_limit_rad_s: t.detector_rate_limit_rad_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psins_rows_lay_out_the_19_position_sequence() {
        let section = RateTableSection::default();
        assert_eq!(section.rotations.len(), 18);
        assert!((section.total_s() - 982.0).abs() < 1e-9);
        let (site, earth) = site_and_earth(&Scenario::default());
        let seq = section.sequence(&site, earth);
        let (want, _) = psins_19_position();
        for (a, b) in seq.rotations().iter().zip(&want) {
            assert!((a.start_s - b.start_s).abs() < 1e-9);
            assert!((a.axis_p.into_inner() - b.axis_p.into_inner()).norm() < 1e-15);
            assert!((a.angle_rad - b.angle_rad).abs() < 1e-15);
        }
        assert_eq!(section.rotations[3].axis, "-y");
        // Against the text, not the maneuver's construction: +y +y +y, −y −y −y, +z,
        // +x +x +x, −x −x −x, +z +z, −z −z −z, each 90° in 9 s; 70 s before the first, 90 s
        // after it, 40 s between the others, 20 s at the end.
        let axes = "+y +y +y -y -y -y +z +x +x +x -x -x -x +z +z -z -z -z";
        let rows: Vec<&str> = section.rotations.iter().map(|r| r.axis.as_str()).collect();
        assert_eq!(rows.join(" "), axes);
        let mut start = 70.0;
        for (k, (row, rot)) in section.rotations.iter().zip(seq.rotations()).enumerate() {
            assert_eq!((row.angle_deg, row.duration_s), (90.0, 9.0), "row {k}");
            assert!(
                (rot.start_s - start).abs() < 1e-9,
                "row {k} starts at {}",
                rot.start_s
            );
            start += 9.0 + if k == 0 { 90.0 } else { 40.0 };
        }
        assert_eq!(section.rotations[17].dwell_after_s, 20.0);
    }
}
