//! The greedy slews' figures: each designed slew's rate history (from its `slew_` CSV) and the
//! path of its platform axes in the site's NED frame at t = 0, recomputed by replaying that
//! file through the library's designed-slew profile.

use super::{chart, time_axis, Plot, Section};
use crate::chart::{data_ranges, Axis, Legend, Scale, Series};
use crate::study_files::{calibration_label, StudyFiles};
use nalgebra::Vector3;
use slewcal::study::files::slew_file_name;
use slewcal::study::{CalibrationSummary, Summary};

/// Each greedy slew's rate history and the path of its platform axes.
pub(super) fn figures(files: &StudyFiles) -> Vec<Plot> {
    let summary = &files.summary;
    let mut out = Vec::new();
    for slew in &files.slews {
        let c = &summary.calibrations[slew.calibration];
        let stem = c.file_stem();
        let label = calibration_label(c);
        let form = summary.scenario.optimal_slew.design_covector.as_str();
        let series: Vec<Series> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(a, axis)| {
                Series::line(
                    format!("omega_{axis}"),
                    slew.rates.iter().map(|(t, w)| (*t, w[a])),
                )
            })
            .collect();
        let (x, y) = data_ranges(&series, Scale::Linear);
        out.push(Plot {
            file: format!("slew_rate_{stem}.svg"),
            caption: format!(
                "Body rate ω_IP^P chosen at t = 0 and after every fix ({}); the rate ramps \
                 linearly between decisions.",
                slew_file_name(&stem)
            ),
            section: Section::Slews,
            chart: chart(
                summary,
                format!("Rate history of {label}, designed with the {form} covector"),
                time_axis(x),
                Axis::linear("body rate (rad/s)", y),
                series,
                Legend::UpperRight,
            ),
        });
        let times = path_times(&slew.rates, c.duration_s);
        let paths = platform_axes_path(summary, c, &slew.rates, &times);
        let series: Vec<Series> = paths
            .iter()
            .zip(["x_P", "y_P", "z_P"])
            .map(|(p, name)| Series::Line {
                name: name.to_string(),
                segments: split_at_wraps(p),
            })
            .collect();
        out.push(Plot {
            file: format!("slew_axes_{stem}.svg"),
            caption: format!(
                "Azimuth and elevation of the platform's x, y, z axes in the site's NED frame at \
                 t = 0 (inertially fixed), every 0.05 s, recomputed by replaying {} through the \
                 library's designed-slew profile{}.",
                slew_file_name(&stem),
                if slewcal::scenario::calibration(&c.name)
                    .and_then(|k| k.reorientation(&summary.scenario))
                    .is_some()
                {
                    " with the scenario's reorientation"
                } else {
                    ""
                }
            ),
            section: Section::Slews,
            chart: chart(
                summary,
                format!("Platform axes path of {label}, designed with the {form} covector"),
                Axis::linear("azimuth (deg)", (-180.0, 180.0)),
                Axis::linear("elevation (deg)", (-90.0, 90.0)),
                series,
                Legend::UpperRight,
            ),
        });
    }
    out
}

/// Times at which the platform-axes path of a slew is sampled: every 0.05 s and every row.
fn path_times(rates: &[(f64, Vector3<f64>)], duration_s: f64) -> Vec<f64> {
    let n = (duration_s / 0.05).round() as usize;
    let mut t: Vec<f64> = (0..=n).map(|i| duration_s * i as f64 / n as f64).collect();
    t.extend(rates.iter().map(|r| r.0).filter(|&x| x <= duration_s));
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    t
}

/// Azimuth (deg, from north through east, in [−180, 180)) and elevation (deg, up positive) of
/// a direction given in NED.
fn azimuth_elevation(v: &Vector3<f64>) -> (f64, f64) {
    let az = v.y.atan2(v.x).to_degrees();
    let el = (-v.z / v.norm()).clamp(-1.0, 1.0).asin().to_degrees();
    (az, el)
}

/// Angle (deg) between two (azimuth, elevation) directions.
fn angle_between_deg(a: (f64, f64), b: (f64, f64)) -> f64 {
    let v = |(az, el): (f64, f64)| {
        let (az, el) = (az.to_radians(), el.to_radians());
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    };
    v(a).angle(&v(b)).to_degrees()
}

/// A step of the sampled path longer than this (deg) is a jump (an ideal switch), not drawn.
const PATH_JUMP_DEG: f64 = 20.0;

/// Split a path of (azimuth, elevation) where the azimuth wraps or the direction jumps.
fn split_at_wraps(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in points {
        let cur = out.last_mut().expect("non-empty");
        if let Some(last) = cur.last() {
            if (p.0 - last.0).abs() > 180.0 || angle_between_deg(*last, *p) > PATH_JUMP_DEG {
                out.push(Vec::new());
            }
        }
        out.last_mut().expect("non-empty").push(*p);
    }
    out.retain(|s| !s.is_empty());
    out
}

/// The platform axes of a replayed slew in the site's NED frame at t = 0 (fixed in inertial
/// space), as (azimuth, elevation) per axis at each of `times`.
fn platform_axes_path(
    summary: &Summary,
    calibration: &CalibrationSummary,
    rates: &[(f64, Vector3<f64>)],
    times: &[f64],
) -> [Vec<(f64, f64)>; 3] {
    let scenario = &summary.scenario;
    // The summary's scenario was validated when the study directory was read.
    let (Ok(system), Ok(att)) = (
        scenario.system(),
        slewcal::study::replayed_slew_attitude(scenario, &calibration.name, rates, times),
    ) else {
        return Default::default();
    };
    let c_l_to_i = system.fixture.c_site_to_i();
    let mut out: [Vec<(f64, f64)>; 3] = Default::default();
    for c in &att {
        let c_p_to_l = c_l_to_i.transpose() * c;
        for (a, path) in out.iter_mut().enumerate() {
            path.push(azimuth_elevation(&c_p_to_l.column(a).into_owned()));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_split_the_path_and_directions_map_to_azimuth_elevation() {
        let s = split_at_wraps(&[(170.0, 0.0), (179.0, 1.0), (-179.0, 2.0), (-170.0, 3.0)]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[1][0], (-179.0, 2.0));
        let s = split_at_wraps(&[(0.0, 0.0), (1.0, 0.0), (90.0, 0.0), (91.0, 0.0)]);
        assert_eq!(s.len(), 2);
        let (az, el) = azimuth_elevation(&Vector3::new(0.0, 1.0, 0.0));
        assert!((az - 90.0).abs() < 1e-12 && el.abs() < 1e-12);
        let (_, el) = azimuth_elevation(&Vector3::new(0.0, 0.0, 1.0));
        assert!((el + 90.0).abs() < 1e-12);
    }
}
