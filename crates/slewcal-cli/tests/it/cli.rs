//! The `slewcal` binary itself: commands, files, exit codes, and its handling of bad input.

use assert_cmd::Command;
use std::fs;
use std::path::Path;

fn slewcal() -> Command {
    Command::cargo_bin("slewcal").unwrap()
}

fn scenario_file(dir: &Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("scenario.toml");
    fs::write(&p, text).unwrap();
    p
}

/// Every kind of bad scenario exits 2, names the key, and never panics.
#[test]
fn bad_scenarios_exit_2_naming_the_key() {
    const TABLE: &str = "[fixture]\nkind = \"rate_table\"\n[study]\ncalibrations = [\"table_sequence\"]\nmissions = []\n";
    let bad_axis = format!(
        "{TABLE}[rate_table]\nrotations = [{{ axis = \"+w\", angle_deg = 90.0, duration_s = 9.0 }}]\n"
    );
    let bad_duration = format!(
        "{TABLE}[rate_table]\nrotations = [{{ axis = \"+x\", angle_deg = 90.0, duration_s = 0.0 }}]\n"
    );
    let short_prior =
        format!("{TABLE}[model]\nterms = [\"gyro_scale_matrix\"]\n[prior]\ngyro_scale_matrix = [1e-4, 1e-4]\n");
    let cases: &[(&str, &str, &str)] = &[
        (
            "rate table: unknown axis",
            &bad_axis,
            "rate_table.rotations[0].axis",
        ),
        (
            "rate table: zero turn time",
            &bad_duration,
            "rate_table.rotations[0].duration_s",
        ),
        (
            "prior list of the wrong length",
            &short_prior,
            "prior.gyro_scale_matrix",
        ),
        (
            "static ZUPTs with another calibration",
            "[fixture]\nkind = \"rate_table\"\n",
            "study.calibrations[0]",
        ),
        (
            "nine-state term with the greedy slew",
            "[model]\nterms = [\"gyro_scale_matrix\", \"gyro_bias\"]\n",
            "model.terms[0]",
        ),
        (
            "unknown key",
            "[centrifuge]\narm_lenght_m = 3.0\n",
            "arm_lenght_m",
        ),
        (
            "unknown section",
            "[centrifug]\narm_length_m = 3.0\n",
            "centrifug",
        ),
        (
            "wrong type",
            "[centrifuge]\narm_length_m = \"ten\"\n",
            "centrifuge.arm_length_m",
        ),
        (
            "wrong type (int for list)",
            "[study]\ncalibrations = 3\n",
            "study.calibrations",
        ),
        (
            "NaN",
            "[prior]\ngyro_bias_rad_s = nan\n",
            "prior.gyro_bias_rad_s",
        ),
        (
            "inf",
            "[noise]\nvrw_m_s_sqrt_s = inf\n",
            "noise.vrw_m_s_sqrt_s",
        ),
        (
            "negative sigma",
            "[centrifuge]\nfix_sigma_m = -0.001\n",
            "centrifuge.fix_sigma_m",
        ),
        (
            "zero prior (singular P0)",
            "[prior]\naccel_bias_m_s2 = 0.0\n",
            "prior.accel_bias_m_s2",
        ),
        (
            "zero arm rate",
            "[centrifuge]\narm_rate_rad_s = 0.0\n",
            "centrifuge.arm_rate_rad_s",
        ),
        (
            "step longer than fix interval",
            "[calibration]\nstep_s = 0.5\n",
            "calibration.step_s",
        ),
        (
            "latitude out of range",
            "[site]\nlatitude_deg = 91.0\n",
            "site.latitude_deg",
        ),
        (
            "unknown calibration",
            "[study]\ncalibrations = [\"spin\"]\n",
            "study.calibrations[0]",
        ),
        (
            "bad switch kind",
            "[six_position]\nswitches = \"teleport\"\n",
            "six_position.switches",
        ),
        (
            "turn longer than dwell",
            "[six_position]\nturn_s = 6.0\n",
            "six_position.turn_s",
        ),
        (
            "negative fixes",
            "[centrifuge]\nfixes_per_revolution = -6\n",
            "centrifuge.fixes_per_revolution",
        ),
        (
            "syntax error",
            "[centrifuge\narm_length_m = 3.0\n",
            "line 1",
        ),
        (
            "thrust too weak",
            "[mission]\nthrust_g = 0.5\n",
            "mission.thrust_g",
        ),
        (
            "unknown mission",
            "[study]\nmissions = [\"orbital\"]\n",
            "study.missions[0]",
        ),
        (
            "unknown covector form",
            "[study]\ncovectors = [\"sideways\"]\n",
            "study.covectors",
        ),
        (
            "burnout below launch",
            "[mission]\nburnout_altitude_m = -5.0\n",
            "mission.burnout_altitude_m",
        ),
        ("NaN range", "[mission]\nrange_m = nan\n", "mission.range_m"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text, key) in cases {
        let path = scenario_file(dir.path(), text);
        let out = slewcal()
            .args(["study", path.to_str().unwrap(), "--out"])
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
        assert!(
            stderr.contains(key),
            "{what}: stderr does not name `{key}`:\n{stderr}"
        );
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        assert!(out.stdout.is_empty(), "{what}: printed results");
    }
}

#[test]
fn range_errors_give_value_and_allowed_range() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_file(dir.path(), "[centrifuge]\narm_rate_rad_s = 0.0\n");
    let out = slewcal()
        .args(["study", path.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("= 0 "), "{stderr}");
    assert!(stderr.contains("allowed: 0 < arm_rate_rad_s"), "{stderr}");
}

#[test]
fn missing_scenario_file_exits_2() {
    let out = slewcal()
        .args(["study", "/nonexistent/slewcal.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/slewcal.toml"));
}

/// `slewcal scenario` → file → `slewcal study FILE` gives the same summary as the embedded
/// default.
#[test]
fn printed_default_scenario_gives_identical_results() {
    let dir = tempfile::tempdir().unwrap();
    let printed = slewcal().arg("scenario").output().unwrap();
    assert!(printed.status.success());
    let text = String::from_utf8(printed.stdout).unwrap();
    // Every key carries a comment line above it (the rows of a list of tables, indented
    // inline tables, belong to the key above them).
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        if l.contains(" = ") && !l.starts_with('#') && !l.trim_start().starts_with('{') {
            assert!(lines[i - 1].starts_with("# "), "key without comment: {l}");
        }
    }
    let path = scenario_file(dir.path(), &text);
    let a = &default_study().dir;
    let b = dir.path().join("b");
    slewcal()
        .args(["study", path.to_str().unwrap(), "--out"])
        .arg(&b)
        .assert()
        .success();
    let ja = fs::read_to_string(a.join("summary.json")).unwrap();
    let jb = fs::read_to_string(b.join("summary.json")).unwrap();
    assert_eq!(ja, jb);
    for cal in ["six_position", "baseball_stitch"] {
        let name = format!("sigma_{cal}.csv");
        assert_eq!(
            fs::read_to_string(a.join(&name)).unwrap(),
            fs::read_to_string(b.join(&name)).unwrap()
        );
    }
}

/// `slewcal study --out DIR` on the embedded default, run once for this test binary.
struct DefaultStudy {
    dir: std::path::PathBuf,
    stdout: String,
    summary: serde_json::Value,
}

fn default_study() -> &'static DefaultStudy {
    static STUDY: std::sync::OnceLock<DefaultStudy> = std::sync::OnceLock::new();
    STUDY.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-default-study");
        let _ = fs::remove_dir_all(&dir);
        let run = slewcal()
            .args(["study", "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let summary =
            serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        DefaultStudy {
            dir,
            stdout: String::from_utf8(run.stdout).unwrap(),
            summary,
        }
    })
}

/// The files `study` writes hold what the interface promises.
#[test]
fn study_writes_summary_and_sigma_csv() {
    let DefaultStudy {
        dir: out,
        stdout,
        summary: j,
    } = default_study();
    assert!(stdout.contains("gyro_scale_factor_x"));
    assert!(stdout.contains("switches: ideal"));

    assert!(j["slewcal_version"].is_string());
    assert_eq!(j["scenario"]["centrifuge"]["arm_length_m"], 10.0);
    let states = j["states"].as_array().unwrap();
    assert_eq!(states.len(), 33);
    assert_eq!(states[0], "position_x");
    assert_eq!(states[32], "accel_nonorthogonality_z");
    let cals = j["calibrations"].as_array().unwrap();
    // The thesis's four calibrations; each designed slew once per mission.
    let names: Vec<(String, String)> = cals
        .iter()
        .map(|c| {
            (
                c["name"].as_str().unwrap().to_string(),
                c["mission"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    assert_eq!(
        names,
        [
            ("six_position", ""),
            ("baseball_stitch", ""),
            ("optimal_slew", "slewing"),
            ("optimal_slew", "stabilized"),
            ("improved_optimal_slew", "slewing"),
            ("improved_optimal_slew", "stabilized")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    assert_eq!(cals[0]["name"], "six_position");
    assert_eq!(cals[0]["switches"], "ideal");
    assert_eq!(cals[0]["duration_s"], 30.0);
    assert_eq!(cals[0]["fixes"], 74);
    assert_eq!(cals[0]["initial_sigma"]["position_x"], 10.0);
    assert_eq!(cals[1]["name"], "baseball_stitch");
    for c in cals {
        assert_eq!(c["final_sigma"].as_object().unwrap().len(), 33);
        assert_eq!(c["log10_improvement"].as_object().unwrap().len(), 24);
        assert!(c["log10_improvement"]["gyro_bias_x"].is_f64());
    }

    let csv = fs::read_to_string(out.join("sigma_baseball_stitch.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 1 + 74, "header, t = 0, 74 fixes");
    let header: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(header[0], "time_s");
    assert_eq!(header.len(), 34);
    let first: Vec<f64> = rows[1].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(first[0], 0.0);
    assert!((first[1] - 10.0).abs() < 1e-12);
    // The CSV's last row agrees with summary.json's final instrument sigmas.
    let last: Vec<f64> = rows[75].split(',').map(|v| v.parse().unwrap()).collect();
    let i = header
        .iter()
        .position(|h| *h == "gyro_scale_factor_y")
        .unwrap();
    let fin = cals[1]["final_sigma"]["gyro_scale_factor_y"]
        .as_f64()
        .unwrap();
    assert!((last[i] - fin).abs() <= 1e-8 * fin);
}

#[test]
fn json_flag_prints_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let run = slewcal()
        .args(["study", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(run.status.success());
    let j: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(j["calibrations"][1]["name"], "baseball_stitch");
}

/// The README's scenario reference is the current `slewcal scenario --markdown` (every key,
/// its default and its meaning).
#[test]
fn readme_documents_every_scenario_key() {
    let readme =
        fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let reference = slewcal::scenario::Scenario::reference_markdown();
    assert!(!reference.contains("(undocumented)"));
    assert!(
        readme.contains(&reference),
        "README's scenario reference is stale: paste `slewcal scenario --markdown`"
    );
    assert!(readme.contains("cargo test --workspace"));
    let ci = fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../.ci/run")).unwrap();
    assert!(
        ci.contains("cargo test --workspace"),
        ".ci/run must run the README's test command"
    );
}

/// `summary.json` holds one mission entry per mission and covector form, with the keys the
/// interface promises, and the index CSVs exist with one column per calibration.
#[test]
fn study_writes_missions_and_index_csv() {
    let DefaultStudy {
        dir: out,
        stdout,
        summary: j,
    } = default_study();
    assert!(stdout.contains("launch elevation (solved)"));
    assert!(stdout.contains("Error budget, mission `stabilized`, fixed_time covector"));

    let missions = j["missions"].as_array().unwrap();
    let keys: Vec<(String, String)> = missions
        .iter()
        .map(|m| {
            (
                m["name"].as_str().unwrap().to_string(),
                m["covector"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        keys,
        [
            ("slewing", "fixed_time"),
            ("slewing", "ground_impact"),
            ("stabilized", "fixed_time"),
            ("stabilized", "ground_impact")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    for m in missions {
        for k in [
            "launch_elevation_deg",
            "range_m",
            "flight_time_s",
            "burnout_time_s",
            "burnout_speed_m_s",
            "apogee_m",
        ] {
            assert!(m[k].is_f64(), "{k}");
        }
        assert!((m["range_m"].as_f64().unwrap() - 650_000.0).abs() < 1.0);
        assert_eq!(m["sensitivity"]["downrange"].as_object().unwrap().len(), 24);
        assert!(m["sensitivity"]["crossrange"]["gyro_bias_x"].is_f64());
        let results = m["results"].as_array().unwrap();
        let names: Vec<&str> = results
            .iter()
            .map(|r| r["calibration"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "six_position",
                "baseball_stitch",
                "optimal_slew",
                "improved_optimal_slew"
            ]
        );
        for r in results {
            for k in [
                "index_m2",
                "sigma_downrange_m",
                "sigma_crossrange_m",
                "cep_m",
            ] {
                assert!(r[k].as_f64().unwrap() > 0.0, "{k}");
            }
        }
        check_budget_against_the_files(m, j);
        assert!(
            m["uncalibrated"]["index_m2"].as_f64().unwrap()
                >= results[0]["index_m2"].as_f64().unwrap()
        );
    }
    // Thesis §6.2–6.3: the slew wins the slewing mission, the dwell the stabilized one.
    let idx = |m: usize, c: usize| missions[m]["results"][c]["index_m2"].as_f64().unwrap();
    assert!(
        idx(0, 1) < idx(0, 0),
        "slewing mission: baseball stitch should beat the dwell"
    );
    assert!(
        idx(2, 0) < idx(2, 1),
        "stabilized mission: the dwell should beat the stitch"
    );

    for name in [
        "index_slewing.csv",
        "index_slewing_ground_impact.csv",
        "index_stabilized.csv",
        "index_stabilized_ground_impact.csv",
    ] {
        let csv = fs::read_to_string(out.join(name)).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(
            rows[0], "time_s,six_position,baseball_stitch,optimal_slew,improved_optimal_slew",
            "{name}"
        );
        assert_eq!(rows.len(), 1 + 75, "{name}");
    }
    // The CSV's last index equals summary.json's final index (no fix after the last one
    // changes the instrument covariance).
    let csv = fs::read_to_string(out.join("index_stabilized.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let fin = idx(2, 0);
    assert!((last[1] - fin).abs() <= 1e-8 * fin);
}

/// The miss statistics of one mission entry of `summary.json`, from what the files give on
/// their own: the sensitivities λ and, per calibration, the 1σ of every state.
///
/// The prior covariance is diagonal, so for `uncalibrated` each block's variance is
/// `Σ_j (λ_j σ₀_j)²` over its states, the correlation entry is zero, and σ² is the sum over
/// all 24 states: computed here from `sensitivity` and `initial_sigma`. After a calibration
/// the files hold only the 1σ, and `|P_jk| ≤ σ_j σ_k` bounds each block's variance by
/// `(Σ_j |λ_j| σ_j)²` over its states and σ by `Σ_j |λ_j| σ_j` over all. (The exact dense
/// λᵀPλ of the full covariance is the library test `xval_miss_statistics`.)
fn check_budget_against_the_files(m: &serde_json::Value, j: &serde_json::Value) {
    let states: Vec<&str> = j["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    let blocks = [
        "gyro_misalignment",
        "gyro_scale_factor",
        "gyro_bias",
        "gyro_nonorthogonality",
        "accel_misalignment",
        "accel_scale_factor",
        "accel_bias",
        "accel_nonorthogonality",
    ];
    let calibration_sigma = |name: &str| -> &serde_json::Value {
        j["calibrations"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name && c["mission"].as_str().is_none_or(|mi| mi == m["name"]))
            .map(|c| &c["final_sigma"])
            .unwrap_or_else(|| panic!("no calibration {name}"))
    };
    let prior = &j["calibrations"][0]["initial_sigma"];
    let entries = std::iter::once((&m["uncalibrated"], prior, true)).chain(
        m["results"].as_array().unwrap().iter().map(|r| {
            (
                r,
                calibration_sigma(r["calibration"].as_str().unwrap()),
                false,
            )
        }),
    );
    for (r, sigma, diagonal) in entries {
        let what = format!("{} {} {}", m["name"], m["covector"], r["calibration"]);
        for (axis, sigma_key) in [
            ("downrange", "sigma_downrange_m"),
            ("crossrange", "sigma_crossrange_m"),
        ] {
            let lam = &m["sensitivity"][axis];
            let budget = r["budget_m2"][axis].as_object().unwrap();
            assert_eq!(budget.len(), blocks.len() + 1, "{what}");
            let mut total_abs = 0.0;
            let mut total_var = 0.0;
            for b in blocks {
                let terms: Vec<f64> = ["x", "y", "z"]
                    .iter()
                    .map(|a| {
                        let s = format!("{b}_{a}");
                        assert!(states.contains(&s.as_str()));
                        lam[&s].as_f64().unwrap().abs() * sigma[&s].as_f64().unwrap()
                    })
                    .collect();
                let var: f64 = terms.iter().map(|t| t * t).sum();
                let abs: f64 = terms.iter().sum();
                total_abs += abs;
                total_var += var;
                let got = budget[b].as_f64().unwrap();
                if diagonal {
                    assert!(
                        (got - var).abs() <= 1e-12 * var,
                        "{what} {axis} {b}: {got} vs Σ(λσ)² = {var}"
                    );
                } else {
                    assert!(
                        got >= 0.0 && got <= abs * abs * (1.0 + 1e-12),
                        "{what} {axis} {b}: {got} outside [0, {}]",
                        abs * abs
                    );
                }
            }
            let s = r[sigma_key].as_f64().unwrap();
            if diagonal {
                assert!(
                    (s * s - total_var).abs() <= 1e-12 * total_var,
                    "{what} {axis}: σ² {} vs {total_var}",
                    s * s
                );
                assert!(budget["correlation"].as_f64().unwrap().abs() <= 1e-12 * total_var);
            } else {
                assert!(
                    s <= total_abs * (1.0 + 1e-12),
                    "{what} {axis}: σ {s} > {total_abs}"
                );
            }
        }
        let rho = r["correlation"].as_f64().unwrap();
        assert!(rho.abs() <= 1.0, "{what}: correlation {rho}");
    }
}

#[test]
fn mission_command_prints_trajectory_and_sensitivities() {
    let run = slewcal().arg("mission").output().unwrap();
    assert!(run.status.success());
    let s = String::from_utf8(run.stdout).unwrap();
    for needle in [
        "launch elevation (solved)",
        "burnout",
        "apogee",
        "flight time",
        "impact",
        "ground range (geodesic)    650000",
        "Miss sensitivity, mission `slewing`, fixed_time covector",
        "gyro_scale_factor_y",
    ] {
        assert!(s.contains(needle), "missing `{needle}`:\n{s}");
    }
    let json = slewcal().args(["mission", "--json"]).output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(j.as_array().unwrap().len(), 4);
}

#[test]
fn unreachable_range_exits_2_with_the_reachable_interval() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_file(dir.path(), "[mission]\nrange_m = 1000.0\n");
    for cmd in ["mission", "study"] {
        let out = slewcal()
            .args([cmd, path.to_str().unwrap(), "--json"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains("cannot be reached") && stderr.contains("reachable"),
            "{stderr}"
        );
        assert!(!stderr.contains("panicked"));
    }
}

fn csv_values(path: &Path) -> Vec<Vec<f64>> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// A designed slew's rate file, replayed as calibration `replay`, reproduces the designed
/// slew's covariance (every 1σ at every fix), for the plain and the improved slew.
#[test]
fn replayed_slew_file_reproduces_the_designed_covariance() {
    let dir = tempfile::tempdir().unwrap();
    let design = dir.path().join("design");
    let base = "[study]\nmissions = [\"slewing\"]\ncalibrations = [\"optimal_slew\", \"improved_optimal_slew\"]\n";
    let path = dir.path().join("design.toml");
    fs::write(&path, base).unwrap();
    slewcal()
        .args(["study", path.to_str().unwrap(), "--out"])
        .arg(&design)
        .assert()
        .success();
    for (cal, reorient) in [("optimal_slew", false), ("improved_optimal_slew", true)] {
        let rates = design.join(format!("slew_{cal}_slewing.csv"));
        let header = fs::read_to_string(&rates).unwrap();
        assert!(header.starts_with("time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n"));
        assert_eq!(header.lines().count(), 1 + 75, "t = 0 and 74 decisions");
        let scen = dir.path().join(format!("replay_{cal}.toml"));
        fs::write(
            &scen,
            format!(
                "[study]\nmissions = [\"slewing\"]\ncalibrations = [\"replay\"]\n[replay]\nfile = \"design/slew_{cal}_slewing.csv\"\nreorient = {reorient}\n"
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("out_{cal}"));
        let run = slewcal()
            .args(["study", scen.to_str().unwrap(), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let designed = csv_values(&design.join(format!("sigma_{cal}_slewing.csv")));
        let replayed = csv_values(&out.join("sigma_replay.csv"));
        assert_eq!(designed.len(), replayed.len());
        for (a, b) in designed.iter().zip(&replayed) {
            for (x, y) in a.iter().zip(b) {
                assert!(
                    (x - y).abs() <= 1e-12 * x.abs().max(1e-30),
                    "{cal}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn bad_rate_file_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(
        dir.path().join("rates.csv"),
        "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,0.1,abc,0\n",
    )
    .unwrap();
    let path = scenario_file(
        dir.path(),
        "[study]\nmissions = [\"slewing\"]\ncalibrations = [\"replay\"]\n[replay]\nfile = \"rates.csv\"\n",
    );
    let out = slewcal()
        .args(["study", path.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("rates.csv") && stderr.contains("line 3, column 3"),
        "{stderr}"
    );
    // Without a file, replay is a scenario error naming replay.file.
    let path = scenario_file(dir.path(), "[study]\ncalibrations = [\"replay\"]\n");
    let out = slewcal()
        .args(["study", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("replay.file"));
}

/// Bad arguments of `observe` exit 2 and name the flag and what is allowed.
#[test]
fn observe_rejects_an_unknown_calibration_or_mission() {
    use predicates::prelude::PredicateBooleanExt;
    slewcal()
        .args(["observe", "--calibration", "spin"])
        .assert()
        .code(2)
        .stderr(
            predicates::str::contains("--calibration")
                .and(predicates::str::contains("baseball_stitch")),
        );
    slewcal()
        .args([
            "observe",
            "--calibration",
            "optimal_slew",
            "--mission",
            "lunar",
        ])
        .assert()
        .code(2)
        .stderr(
            predicates::str::contains("--mission").and(predicates::str::contains("study.missions")),
        );
}

/// The README's excerpt of `slewcal study` (section "What the output says": the head, the Δ
/// table's first rows, the Flight block and the two fixed-time "Miss after calibration"
/// tables) is what the program prints, character for character: each blank-line-separated
/// chunk of the README's blocks, up to a `...` line, is a run of consecutive lines of the
/// output, in the README's order.
#[test]
fn readme_study_excerpt_is_the_program_output() {
    let readme =
        fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let start = readme.find("## What the output says").unwrap();
    let end = start + readme[start..].find("\n## Figures and report").unwrap();
    let section = &readme[start..end];
    let blocks: Vec<&str> = section.split("```").skip(1).step_by(2).collect();
    assert_eq!(blocks.len(), 2, "the two excerpt blocks");
    let out: Vec<&str> = default_study().stdout.lines().collect();
    let mut at = 0;
    let mut shown = 0;
    for block in &blocks {
        for chunk in block.trim_matches('\n').split("\n\n") {
            let lines: Vec<&str> = chunk.lines().take_while(|l| *l != "...").collect();
            assert!(!lines.is_empty());
            let found = (at..out.len().saturating_sub(lines.len() - 1))
                .find(|&i| out[i..i + lines.len()] == lines[..]);
            let Some(i) = found else {
                // Show the program's lines that start like the README's first one.
                let key: String = lines[0].chars().take(24).collect();
                let near: Vec<&str> = out[at..]
                    .iter()
                    .enumerate()
                    .filter(|(_, l)| l.starts_with(&key))
                    .flat_map(|(k, _)| out[at + k..(at + k + lines.len()).min(out.len())].iter())
                    .copied()
                    .collect();
                panic!(
                    "README's study excerpt is stale; it shows\n{}\nthe program prints\n{}",
                    lines.join("\n"),
                    near.join("\n")
                );
            };
            at = i + lines.len();
            shown += lines.len();
        }
    }
    for needle in [
        "Δ = log10(σ₀/σ)",
        "Flight: azimuth 90°",
        "Miss after calibration, mission `slewing`, fixed_time covector",
        "Miss after calibration, mission `stabilized`, fixed_time covector",
    ] {
        assert!(
            blocks.iter().any(|b| b.contains(needle)),
            "excerpt lacks {needle}"
        );
    }
    assert!(shown >= 40, "{shown} lines compared");
}
