//! The scenario's parsing, validation and reference, tested together.

use super::key::{self, numbers_of, Range};
use super::*;
use crate::model::instrument::catalogue;

#[test]
fn default_round_trips_through_commented_toml() {
    let text = Scenario::commented_default();
    assert!(!text.contains("(undocumented)"), "{text}");
    // A placeholder is `{word}`; the rate table's rows are inline tables `{ axis = … }`.
    let placeholder = text.split('{').skip(1).find(|rest| {
        rest.split('}')
            .next()
            .is_some_and(|w| !w.is_empty() && w.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
    });
    assert!(
        placeholder.is_none(),
        "a name placeholder left: {placeholder:?}"
    );
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), Scenario::default());
    assert_eq!(Scenario::from_toml_str("").unwrap(), Scenario::default());
}

#[test]
fn every_key_is_documented_once() {
    let scenario = with_every_key();
    let value = toml::Value::try_from(&scenario).unwrap();
    let mut keys = Vec::new();
    for (s, body) in value.as_table().unwrap() {
        for k in body.as_table().unwrap().keys() {
            keys.push(format!("{s}.{k}"));
        }
    }
    let docs: Vec<String> = scenario.key_docs().into_iter().map(|d| d.0).collect();
    assert_eq!(keys.len(), docs.len(), "{keys:?}\n{docs:?}");
    for k in &keys {
        assert!(docs.contains(k), "{k} has no doc");
    }
}

fn err(text: &str) -> ScenarioError {
    Scenario::from_toml_str(text).unwrap_err()
}

/// The default with its optional keys set, so that every key serializes.
fn with_every_key() -> Scenario {
    let mut scenario = Scenario::default();
    scenario.site.gravity_m_s2 = Some(9.8038);
    scenario
}

/// Every key whose value holds numbers, with whether they are integers, and its range as
/// declared (the prior's from the model's declarations).
fn numeric_keys() -> Vec<(String, bool, Range)> {
    let scenario = with_every_key();
    let value = toml::Value::try_from(&scenario).unwrap();
    let mut keys = Vec::new();
    for (s, body) in value.as_table().unwrap() {
        for (k, v) in body.as_table().unwrap() {
            let mut nums = Vec::new();
            numbers_of(v, String::new(), &mut nums);
            if nums.is_empty() {
                continue;
            }
            let range = if s == "prior" {
                let d = prior::all_declarations()
                    .into_iter()
                    .find(|(d, _)| d.key == k)
                    .unwrap()
                    .0;
                Some(key::closed(d.min, d.max))
            } else {
                Scenario::declared_sections()
                    .into_iter()
                    .find(|(n, _)| n == s)
                    .and_then(|(_, keys)| keys.iter().find(|d| d.name == k))
                    .and_then(|d| d.range)
            };
            let range = range.unwrap_or_else(|| panic!("{s}.{k} has no range"));
            let int = matches!(v, toml::Value::Integer(_));
            keys.push((format!("{s}.{k}"), int, range));
        }
    }
    keys
}

#[test]
fn every_numeric_key_has_a_range_and_its_doc_states_it() {
    let scenario = Scenario::default();
    let docs = scenario.key_docs();
    for (k, _, range) in numeric_keys() {
        let doc = &docs.iter().find(|d| d.0 == k).unwrap().1;
        let name = k.rsplit('.').next().unwrap();
        let text = range.text(name);
        assert!(
            doc.contains(&text),
            "{k}: the doc `{doc}` does not say `{text}`"
        );
        assert!(range.min < range.max && range.max.is_finite(), "{k}");
    }
}

#[test]
fn list_docs_name_every_allowed_name() {
    let docs = Scenario::default().key_docs();
    let doc = |k: &str| docs.iter().find(|d| d.0 == k).unwrap().1.clone();
    for name in calibration_names() {
        assert!(doc("study.calibrations").contains(name), "{name}");
    }
    for name in mission_names() {
        assert!(doc("study.missions").contains(name), "{name}");
    }
    for t in catalogue() {
        assert!(doc("model.terms").contains(&t.block_name()));
    }
    for f in FIXTURES {
        assert!(doc("fixture.kind").contains(f.name()));
    }
}

/// The default with one number replaced (the first of a list), validated.
fn with_value(key: &str, int: bool, x: f64) -> Result<(), ScenarioError> {
    let mut value = toml::Value::try_from(with_every_key()).unwrap();
    let (s, k) = key.split_once('.').unwrap();
    let mut slot = value.get_mut(s).unwrap().get_mut(k).unwrap();
    while let toml::Value::Array(a) = slot {
        slot = &mut a[0];
    }
    *slot = if int {
        toml::Value::Integer(x as i64)
    } else {
        toml::Value::Float(x)
    };
    let scenario: Scenario = value.try_into().unwrap();
    scenario.validate()
}

/// Just outside either end of every range (and NaN, ±∞, ±1e300) is an error naming the
/// key and the range; at both ends the range itself holds (another, dependent check may
/// still refuse the value, with a different range).
#[test]
fn every_range_refuses_outside_and_holds_at_its_ends() {
    for (key, int, b) in numeric_keys() {
        let step = |x: f64| {
            if int {
                1.0
            } else {
                (x.abs() * 1e-6).max(1e-300)
            }
        };
        let mut outside = vec![b.max + step(b.max), 1e300, -1e300];
        if !int {
            outside.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        }
        outside.push(if b.min_open {
            b.min
        } else {
            b.min - step(b.min)
        });
        if b.abs {
            outside.push(-b.max - step(b.max));
        }
        let mut inside = vec![b.max];
        inside.push(if b.min_open {
            b.min + step(b.min)
        } else {
            b.min
        });
        if b.abs {
            inside.push(-b.max);
        }
        let text = b.text(key.rsplit('.').next().unwrap());
        for x in outside {
            if int && (x < 0.0 || x > u32::MAX as f64) {
                continue; // not a u32: a parse error, tested apart
            }
            match with_value(&key, int, x) {
                Err(ScenarioError::Range {
                    key: k, allowed, ..
                }) => {
                    assert!(k.starts_with(&key), "{key} = {x}: named `{k}`");
                    assert_eq!(allowed, text, "{key} = {x}");
                }
                other => panic!("{key} = {x}: {other:?}"),
            }
        }
        for x in inside {
            if let Err(ScenarioError::Range {
                key: k, allowed, ..
            }) = with_value(&key, int, x)
            {
                assert!(
                    !(k.starts_with(&key) && allowed == text),
                    "{key} = {x} is inside its range `{text}`"
                );
            }
        }
    }
}

/// The cases: huge priors, noise and σ name the key and the range.
#[test]
fn huge_priors_noise_and_sigma_name_the_key_and_range() {
    for key in [
        "prior.position_m",
        "prior.accel_bias_m_s2",
        "prior.gyro_bias_rad_s",
        "noise.vrw_m_s_sqrt_s",
        "noise.arw_rad_sqrt_s",
        "centrifuge.fix_sigma_m",
    ] {
        let (s, k) = key.split_once('.').unwrap();
        let e = err(&format!("[{s}]\n{k} = 1e300\n"));
        let text = e.to_string();
        assert!(
            text.contains(&format!("`{key}` = 1e300 is out of range; allowed: "))
                && text.contains(" ≤ "),
            "{text}"
        );
    }
}

#[test]
fn a_scenario_without_fixes_names_the_keys_that_empty_it() {
    let e = err("[centrifuge]\narm_rate_rad_s = 0.01\n");
    let text = e.to_string();
    for k in [
        "calibration.duration_s",
        "centrifuge.arm_rate_rad_s",
        "centrifuge.fixes_per_revolution",
    ] {
        assert!(text.contains(k), "{text}");
    }
    assert!(text.contains("no position fix"), "{text}");
    // One fix exactly at the end is a fix.
    let interval = std::f64::consts::TAU / (6.0 * 2.6);
    Scenario::from_toml_str(&format!(
        "[calibration]\nduration_s = {interval}\nstep_s = 0.01\n[improved_optimal_slew]\nreorient_at_s = 0.2\n"
    ))
    .unwrap();
}

#[test]
fn dependent_ranges_are_strict_where_the_docs_say_so() {
    // turn_s < dwell_s, not ≤.
    let e = err("[six_position]\nturn_s = 5.0\n");
    assert!(e.to_string().contains("turn_s < dwell_s"), "{e}");
    Scenario::from_toml_str("[six_position]\nturn_s = 4.99\n").unwrap();
    // reorient_at_s < duration_s.
    let e = err("[improved_optimal_slew]\nreorient_at_s = 30.0\n");
    assert!(
        e.to_string()
            .contains("improved_optimal_slew.reorient_at_s"),
        "{e}"
    );
    // Even levels are accepted, as the doc says.
    Scenario::from_toml_str("[optimal_slew]\nlevels = 4\n").unwrap();
}

#[test]
fn bad_values_name_their_key() {
    let e = err("[centrifuge]\narm_rate_rad_s = 0.0\n");
    assert!(
        matches!(&e, ScenarioError::Range { key, .. } if key == "centrifuge.arm_rate_rad_s"),
        "{e}"
    );
    let e = err("[centrifuge]\nfix_sigma_m = -1.0\n");
    assert!(e.to_string().contains("centrifuge.fix_sigma_m"), "{e}");
    let e = err("[prior]\ngyro_bias_rad_s = nan\n");
    assert!(e.to_string().contains("prior.gyro_bias_rad_s"), "{e}");
    let e = err("[noise]\nvrw_m_s_sqrt_s = inf\n");
    assert!(e.to_string().contains("noise.vrw_m_s_sqrt_s"), "{e}");
    let e = err("[calibration]\nstep_s = 0.5\n");
    assert!(
        e.to_string().contains("calibration.step_s") && e.to_string().contains("fix interval"),
        "{e}"
    );
    let e = err("[centrifuge]\narm_lenght_m = 3.0\n");
    assert!(
        matches!(&e, ScenarioError::Parse { key, message } if key.contains("centrifuge") && message.contains("arm_lenght_m")),
        "{e}"
    );
    let e = err("[centrifuge]\narm_length_m = \"ten\"\n");
    assert!(e.to_string().contains("centrifuge.arm_length_m"), "{e}");
    let e = err("[study]\ncalibrations = [\"six_position\", \"spin\"]\n");
    assert!(e.to_string().contains("study.calibrations[1]"), "{e}");
    let e = err("[six_position]\nswitches = \"magic\"\n");
    assert!(e.to_string().contains("six_position.switches"), "{e}");
    let e = err("[surprise]\nx = 1\n");
    assert!(e.to_string().contains("surprise"), "{e}");
    let e = err("[prior]\ngyro_bais_rad_s = 1e-7\n");
    assert!(
        e.to_string().contains("prior.gyro_bais_rad_s")
            && e.to_string().contains("gyro_bias_rad_s"),
        "{e}"
    );
    let e = err("[fixture]\nkind = \"turntable\"\n");
    assert!(e.to_string().contains("fixture.kind") && e.to_string().contains("centrifuge"));
}

/// `model.terms` composes the model: unknown and repeated terms name their entry; a
/// subset gives its states only, with per-axis priors where `[prior]` gives a triple.
#[test]
fn model_terms_compose_the_error_model() {
    let e = err("[model]\nterms = [\"gyro_bias\", \"gyro_bias\"]\n");
    assert!(
        e.to_string().contains("model.terms[1]") && e.to_string().contains("at most once"),
        "{e}"
    );
    let e = err("[model]\nterms = [\"gyro_drift\"]\n");
    assert!(e.to_string().contains("model.terms[0]"), "{e}");
    let s = Scenario::from_toml_str(
        "[model]\nterms = [\"gyro_bias\", \"accel_bias\"]\n[prior]\naccel_bias_m_s2 = [1e-4, 2e-4, 3e-4]\n",
    )
    .unwrap();
    let model = s.error_model().unwrap();
    assert_eq!(model.layout().dim(), 15);
    let sigma = model.prior_sigma();
    assert_eq!(sigma[9], 4.8e-7);
    assert_eq!((sigma[12], sigma[13], sigma[14]), (1e-4, 2e-4, 3e-4));
    // The resolved scenario lists the model's priors only, in layout order.
    let keys: Vec<&String> = s.prior.0.keys().collect();
    assert_eq!(
        keys,
        [
            "position_m",
            "velocity_m_s",
            "attitude_rad",
            "gyro_bias_rad_s",
            "accel_bias_m_s2"
        ]
    );
    // The accelerometer frame leaves accel_misalignment out.
    let a = Scenario::from_toml_str("[model]\nplatform_frame = \"accelerometer\"\n").unwrap();
    let m = a.error_model().unwrap();
    assert_eq!(m.layout().dim(), 30);
    assert!(m.layout().block("accel_misalignment").is_none());
    assert_eq!(
        m.layout().block("accel_scale_factor").unwrap().range.start,
        21
    );
}

#[test]
fn a_key_is_read_and_set_by_name_and_validated() {
    let s = Scenario::default();
    assert_eq!(
        s.get_key("centrifuge.arm_length_m").unwrap(),
        toml::Value::Float(10.0)
    );
    let t = s
        .with_key("centrifuge.arm_length_m", toml::Value::Float(5.0))
        .unwrap();
    assert_eq!(t.centrifuge.arm_length_m, 5.0);
    assert_eq!(
        t.with_key("prior.gyro_bias_rad_s", toml::Value::Float(1e-6))
            .unwrap()
            .get_key("prior.gyro_bias_rad_s")
            .unwrap(),
        toml::Value::Float(1e-6)
    );
    let e = s
        .with_key("centrifuge.arm_length_m", toml::Value::Float(-1.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("centrifuge.arm_length_m") && e.contains("0.01"),
        "{e}"
    );
    for bad in [
        "centrifuge.arm_length_mm",
        "centrifuge",
        "nope.key",
        "a.b.c",
    ] {
        let e = s
            .with_key(bad, toml::Value::Float(1.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains(bad), "{e}");
        assert!(s.get_key(bad).is_err());
    }
}
