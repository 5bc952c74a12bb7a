//! The headline figures of two studies, pinned to 1e-6 relative: the solved flight, every
//! mission's miss per calibration and covector form, and the final 1σ of every state after each
//! calibration.
//!
//! * `regress_thesis_default_*`: the thesis's study, `examples/thesis_default.toml` (point-mass
//!   gravity), pinned in `tests/fixtures/thesis_default_study.json`, recorded from slewcal
//!   33ae57813e0d75e68084a24c1b373edfd60c4585 (`slewcal study --json` on the embedded default,
//!   which was then the thesis's, release build). The figures are unchanged since.
//! * `regress_default_study_*`: the embedded default (WGS-84 normal gravity), pinned in
//!   `tests/fixtures/default_study.json`; its `recorded_from` names the commit and command
//!   (`tests/fixtures/pin_study.py` turns `slewcal study --json` into the file).
//!
//! The pinned values are the program's own output, so they guard against change, not against
//! error; each test says what independent check the same figures also pass. A change of these
//! figures must be deliberate: re-record the fixture and say why in the commit.
//!
//! Each study is computed once for the whole binary (the designed slews cost most of it).

use serde_json::Value;
use slewcal::scenario::Scenario;
use slewcal::study::{run_study, Summary};
use std::path::Path;
use std::sync::OnceLock;

/// Relative tolerance of every pin.
const REL: f64 = 1e-6;

/// A study and its pins.
struct Pinned {
    summary: Summary,
    fixture: Value,
}

fn thesis_default() -> &'static Pinned {
    static S: OnceLock<Pinned> = OnceLock::new();
    S.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/thesis_default.toml");
        let scenario = Scenario::from_file(&path).unwrap();
        Pinned {
            summary: run_study(&scenario).unwrap().summary(),
            fixture: serde_json::from_str(include_str!("../fixtures/thesis_default_study.json"))
                .expect("valid JSON"),
        }
    })
}

fn default_study() -> &'static Pinned {
    static S: OnceLock<Pinned> = OnceLock::new();
    S.get_or_init(|| Pinned {
        summary: run_study(&Scenario::default()).unwrap().summary(),
        fixture: serde_json::from_str(include_str!("../fixtures/default_study.json"))
            .expect("valid JSON"),
    })
}

/// Collects every figure that differs from its pin, so that one run lists them all.
#[derive(Default)]
struct Pins {
    checked: usize,
    failures: Vec<String>,
}

impl Pins {
    fn relative(&mut self, what: &str, got: f64, pinned: &Value) {
        let want = pinned
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: not a number"));
        self.checked += 1;
        if (got - want).abs() > REL * want.abs() {
            self.failures.push(format!(
                "{what}: {got:.12e}, pinned {want:.12e} (relative {:.2e})",
                (got - want).abs() / want.abs()
            ));
        }
    }

    /// For a figure of order one that may be near zero (a correlation coefficient).
    fn absolute(&mut self, what: &str, got: f64, pinned: &Value) {
        let want = pinned
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: not a number"));
        self.checked += 1;
        if (got - want).abs() > REL {
            self.failures
                .push(format!("{what}: {got:.12e}, pinned {want:.12e}"));
        }
    }

    fn finish(self, expected: usize) {
        assert!(
            self.failures.is_empty(),
            "{} of {} pinned figures changed:\n{}",
            self.failures.len(),
            self.checked,
            self.failures.join("\n")
        );
        assert_eq!(self.checked, expected, "figures compared");
    }
}

/// The solved launch elevation, the ground range and the flight time.
///
/// Cross-checked against MODEL.md: elevation near 75°, impact near 444 s (to the precision it
/// states; `xval_mission_flight::xval_default_mission_matches_model_md`), and the range is the
/// requested 650 km within the solve's 0.1 m tolerance.
fn flight(study: &Pinned) {
    let f = &study.fixture["flight"];
    let s = &study.summary;
    assert_eq!(s.missions.len(), 4);
    let mut pins = Pins::default();
    for m in &s.missions {
        let at = |k: &str| format!("{} {}: {k}", m.name, m.covector.as_str());
        pins.relative(
            &at("launch_elevation_deg"),
            m.launch_elevation_deg,
            &f["launch_elevation_deg"],
        );
        pins.relative(&at("range_m"), m.range_m, &f["range_m"]);
        pins.relative(&at("flight_time_s"), m.flight_time_s, &f["flight_time_s"]);
    }
    assert!((s.missions[0].range_m - 650_000.0).abs() <= 0.1);
    pins.finish(12);
}

/// Per mission and covector form, for the prior and each calibration: the index
/// σ²_DR + σ²_CR, σ_DR, σ_CR, the DR/CR correlation (to 1e-6 absolute) and the CEP.
///
/// Cross-checked: the baseball stitch's σ_DR and σ_CR against the sample misses of a 50-run
/// Monte Carlo on the nonlinear system (`xval_montecarlo`, within its sampling band); the
/// statistics against a dense λᵀPλ of the same covariance and covectors
/// (`xval_miss_statistics`); the orderings (a slew wins the slewing mission, the dwell the
/// stabilized one) are thesis §6.2–6.3's. The thesis's absolute values are not reproducible
/// (MODEL.md), so no figure here is checked against it.
fn mission_miss(study: &Pinned) {
    let missions = study.fixture["missions"].as_array().unwrap();
    let s = &study.summary;
    assert_eq!(missions.len(), s.missions.len());
    let mut pins = Pins::default();
    for (want, got) in missions.iter().zip(&s.missions) {
        assert_eq!(want["mission"], got.name.as_str());
        assert_eq!(want["covector"], got.covector.as_str());
        let results: Vec<_> = std::iter::once(&got.uncalibrated)
            .chain(&got.results)
            .collect();
        let pinned = want["results"].as_array().unwrap();
        assert_eq!(pinned.len(), results.len());
        for (p, r) in pinned.iter().zip(results) {
            assert_eq!(p["calibration"], r.calibration.as_str());
            let at = |k: &str| {
                format!(
                    "{} {} {}: {k}",
                    got.name,
                    got.covector.as_str(),
                    r.calibration
                )
            };
            pins.relative(&at("index_m2"), r.miss.index_m2, &p["index_m2"]);
            pins.relative(
                &at("sigma_downrange_m"),
                r.miss.sigma_downrange_m,
                &p["sigma_downrange_m"],
            );
            pins.relative(
                &at("sigma_crossrange_m"),
                r.miss.sigma_crossrange_m,
                &p["sigma_crossrange_m"],
            );
            pins.absolute(&at("correlation"), r.miss.correlation, &p["correlation"]);
            pins.relative(&at("cep_m"), r.miss.cep_m, &p["cep_m"]);
        }
    }
    // 4 mission × covector entries, 5 rows (prior and 4 calibrations), 5 figures.
    pins.finish(4 * 5 * 5);
}

/// The final 1σ of all 33 states after each of the six calibration runs.
///
/// Cross-checked: with no process noise the filter equals the information form to 1e-8
/// (`xval_information_form`, six-position and baseball stitch); the dwell leaves the nine
/// rate-dependent gyro errors exactly at their priors, and the stitch's gyro and accelerometer
/// misalignments sit at the limit the unobservable common misalignment sets
/// (`xval_observability`); the stitch's 1σ against the sample RMS of a 50-run Monte Carlo
/// (`xval_montecarlo`). The designed slews' 1σ have no check beyond the brute-force check of
/// their decision rule (`xval_greedy_slew`).
fn final_sigma(study: &Pinned) {
    let pinned = study.fixture["final_sigma"].as_array().unwrap();
    let s = &study.summary;
    assert_eq!(pinned.len(), s.calibrations.len());
    let mut pins = Pins::default();
    for (p, c) in pinned.iter().zip(&s.calibrations) {
        assert_eq!(p["calibration"], c.name.as_str());
        assert_eq!(p["mission"].as_str(), c.mission.as_deref());
        let want = p["final_sigma"].as_object().unwrap();
        let mut states: Vec<&String> = c.final_sigma.keys().collect();
        states.sort();
        assert_eq!(
            want.keys().collect::<Vec<_>>(),
            states,
            "{}: states",
            c.name
        );
        for (state, sigma) in &c.final_sigma {
            let run = match &c.mission {
                Some(m) => format!("{}/{m}", c.name),
                None => c.name.clone(),
            };
            pins.relative(&format!("{run} {state}"), *sigma, &want[state]);
        }
    }
    pins.finish(6 * 33);
}

#[test]
fn regress_thesis_default_flight() {
    flight(thesis_default());
}

#[test]
fn regress_thesis_default_mission_miss() {
    mission_miss(thesis_default());
}

#[test]
fn regress_thesis_default_final_sigma() {
    final_sigma(thesis_default());
}

#[test]
fn regress_default_study_flight() {
    flight(default_study());
}

#[test]
fn regress_default_study_mission_miss() {
    mission_miss(default_study());
}

#[test]
fn regress_default_study_final_sigma() {
    final_sigma(default_study());
}
