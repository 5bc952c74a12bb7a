//! The scenario's bounds keep the analysis finite: with every key of one family at its
//! bound (all at the upper, then all at the lower, the other keys at their defaults) the
//! study runs, and every 1σ, index and miss is finite and positive. Together with the unit
//! tests of `scenario` (just outside a bound is an error naming the key and the range), this
//! says a scenario is either refused with exit 2 or computed.

use slewcal::scenario::Scenario;
use slewcal::study::run_study;

/// A scenario with the given `section.key = value` (TOML values) over a short study: the
/// dwell with flown turns, the stitch, and the improved slew with a flown reorientation,
/// judged by the slewing mission.
fn scenario(keys: &[(&str, String)]) -> Scenario {
    let mut table: toml::Table = toml::from_str(
        "[study]\ncalibrations = [\"six_position\", \"baseball_stitch\", \"improved_optimal_slew\"]\n\
         missions = [\"slewing\"]\ncovectors = [\"fixed_time\"]\n\
         [six_position]\nswitches = \"flown\"\n\
         [improved_optimal_slew]\nswitches = \"flown\"\n",
    )
    .unwrap();
    for (key, value) in keys {
        let (s, k) = key.split_once('.').unwrap();
        let v = toml::from_str::<toml::Table>(&format!("x = {value}")).unwrap()["x"].clone();
        table
            .entry(s)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .unwrap()
            .insert(k.to_string(), v);
    }
    Scenario::from_toml_str(&toml::to_string(&table).unwrap())
        .unwrap_or_else(|e| panic!("{keys:?}: {e}"))
}

/// Run the study and check every figure is finite and positive.
fn finite_study(what: &str, s: &Scenario) {
    let study = run_study(s).unwrap_or_else(|e| panic!("{what}: {e}"));
    for c in &study.calibrations {
        let sigma = c.record.final_sigma();
        assert!(
            sigma.iter().all(|v| v.is_finite() && *v > 0.0),
            "{what}: {} has a 1σ that is not finite and positive",
            c.name
        );
    }
    let summary = study.summary();
    for m in &summary.missions {
        for r in std::iter::once(&m.uncalibrated).chain(&m.results) {
            for v in [
                r.miss.index_m2,
                r.miss.sigma_downrange_m,
                r.miss.sigma_crossrange_m,
                r.miss.cep_m,
            ] {
                assert!(v.is_finite() && v > 0.0, "{what}: {} {v}", r.calibration);
            }
        }
    }
}

/// The keys of a section, each at its upper (`max`) or lower bound (an open lower bound a
/// millionth inside), as TOML values; a list key has all three values at the bound.
fn at_bounds(section: &str, max: bool) -> Vec<(&'static str, String)> {
    let integers = [
        "centrifuge.fixes_per_revolution",
        "mission.covector_gauss_points",
        "optimal_slew.levels",
    ];
    Scenario::default()
        .numeric_ranges()
        .into_iter()
        .filter(|(key, _)| key.starts_with(&format!("{section}.")))
        .map(|(key, b)| {
            let x = if max {
                b.max
            } else if b.min_open {
                b.min + (b.min.abs() * 1e-6).max(1e-6)
            } else {
                b.min
            };
            let v = if integers.contains(&key.as_str()) {
                format!("{}", x as u32)
            } else if b.each {
                format!("[{x:e}, {x:e}, {x:e}]")
            } else {
                format!("{x:e}")
            };
            // (A test's key names live as long as the test.)
            (&*Box::leak(key.into_boxed_str()), v)
        })
        .collect()
}

#[test]
fn prop_priors_at_their_bounds_keep_the_study_finite() {
    for max in [true, false] {
        finite_study(
            &format!("priors at max = {max}"),
            &scenario(&at_bounds("prior", max)),
        );
    }
}

#[test]
fn prop_noise_and_fix_sigma_at_their_bounds_keep_the_study_finite() {
    for max in [true, false] {
        let mut keys = at_bounds("noise", max);
        keys.push((
            "centrifuge.fix_sigma_m",
            if max { "100.0" } else { "1e-6" }.to_string(),
        ));
        finite_study(&format!("noise and fix σ at max = {max}"), &scenario(&keys));
    }
    // The smallest fix σ without any process noise.
    let mut keys = at_bounds("noise", false);
    keys.push(("centrifuge.fix_sigma_m", "1e-6".to_string()));
    finite_study("fix σ 1e-6 without noise", &scenario(&keys));
}

#[test]
fn prop_centrifuge_at_its_bounds_keeps_the_study_finite() {
    // The longest arm at the fastest rate (10 000 m/s², about 1000 g), the shortest, and the
    // longest at a slow rate; fixes per revolution such that the fix interval still holds a
    // 0.01 s step.
    for (len, rate, fixes) in [(100.0, 10.0, 60), (0.01, 10.0, 60), (100.0, 0.3, 1)] {
        let keys = vec![
            ("centrifuge.arm_length_m", format!("{len:e}")),
            ("centrifuge.arm_rate_rad_s", format!("{rate:e}")),
            ("centrifuge.fixes_per_revolution", fixes.to_string()),
        ];
        finite_study(&format!("arm {len} m at {rate} rad/s"), &scenario(&keys));
    }
}

#[test]
fn prop_attitude_keys_at_their_bounds_keep_the_study_finite() {
    for max in [true, false] {
        let mut keys = at_bounds("baseball_stitch", max);
        keys.extend(at_bounds("optimal_slew", max));
        keys.extend(at_bounds("stabilized", max));
        keys.push((
            "six_position.orientations_rpy_deg",
            if max {
                "[[360.0, -360.0, 360.0], [-360.0, 360.0, 90.0]]"
            } else {
                "[[0.0, 0.0, 0.0]]"
            }
            .to_string(),
        ));
        keys.push((
            "six_position.dwell_s",
            if max { "1e6" } else { "0.02" }.to_string(),
        ));
        keys.push(("six_position.turn_s", "0.01".to_string()));
        keys.push((
            "improved_optimal_slew.turn_s",
            if max { "1000.0" } else { "0.01" }.to_string(),
        ));
        keys.push((
            "improved_optimal_slew.rotation_deg",
            if max {
                "[360.0, -360.0, 360.0]"
            } else {
                "[-360.0, 0.0, 1e-3]"
            }
            .to_string(),
        ));
        keys.push((
            "improved_optimal_slew.reorient_at_s",
            if max { "29.99" } else { "1e-6" }.to_string(),
        ));
        finite_study(&format!("attitude keys at max = {max}"), &scenario(&keys));
    }
}

#[test]
fn prop_earth_at_its_bounds_keeps_the_calibrations_finite() {
    // Without missions: a point-mass Earth of 1e12 or 1e16 m³/s² flies no ballistic mission
    // of the default vehicle (an error naming the flight, tested in `mission`).
    for max in [true, false] {
        let mut s = scenario(&at_bounds("earth", max));
        s.study.calibrations = vec!["six_position".into(), "baseball_stitch".into()];
        s.study.missions.clear();
        s.validate().unwrap();
        finite_study(&format!("earth at max = {max}"), &s);
    }
}

/// Each mission key alone at either bound: the missions are solved with finite covectors, or
/// the flight is an error that says why (unreachable range, no burnout, no impact), never a
/// panic or a non-finite number.
#[test]
fn prop_mission_keys_at_their_bounds_fly_or_say_why() {
    use rayon::prelude::*;
    use slewcal::study::{run_missions, StudyError};
    // The cases in parallel: each flies its missions alone (a few seconds at the step bounds).
    let cases: Vec<(bool, &str, String)> = [true, false]
        .into_iter()
        .flat_map(|max| {
            at_bounds("mission", max)
                .into_iter()
                .map(move |(k, v)| (max, k, v))
        })
        .collect();
    cases.par_iter().for_each(|(max, key, value)| {
        let (max, key) = (*max, *key);
        // The launch_* keys matter only off the site.
        let mut keys = vec![(key, value.clone())];
        if key.starts_with("mission.launch_") {
            keys.push(("mission.launch_at_site", "false".into()));
            if key == "mission.launch_height_m" {
                // The burnout above it, the impact at most at it.
                keys.push(("mission.burnout_altitude_m", "2e5".into()));
                keys.push(("mission.impact_altitude_m", "-1.1e4".into()));
            }
        }
        if key == "mission.impact_altitude_m" && max {
            return; // above the launch height: refused by the scenario (unit test)
        }
        if key == "mission.burnout_altitude_m" && !max {
            return; // below the launch height: likewise
        }
        let s = scenario(&keys);
        let system = s.system().unwrap();
        match run_missions(&s, &system) {
            Ok((flight, missions)) => {
                let f = flight.unwrap();
                assert!(f.ground_range_m().is_finite(), "{key} = {value}");
                for m in &missions {
                    for c in &m.covectors {
                        assert!(
                            c.downrange_t0
                                .iter()
                                .chain(c.crossrange_t0.iter())
                                .all(|x| x.is_finite()),
                            "{key} = {value}: covector not finite"
                        );
                    }
                }
            }
            Err(StudyError::Mission(e)) => {
                let text = e.to_string();
                assert!(
                    !text.is_empty() && !text.contains("NaN"),
                    "{key} = {value}: {text}"
                );
            }
            Err(e) => panic!("{key} = {value}: {e}"),
        }
    });
}
