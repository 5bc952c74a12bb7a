//! Every example in `examples/` runs as its README says, so none rots.
//!
//! Each scenario `examples/<name>.toml` has a README `examples/<name>.md` and a row in
//! `examples/README.md`. The README's shell block is the example's interface: every `slewcal …`
//! command in it runs here, in order, from a scratch directory in which `examples/` is the
//! repository's, and must exit 0. A README without a command, or a scenario without a README,
//! fails.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// The `slewcal …` commands of the first ```sh block of a README, continuation lines joined
/// and comments dropped, each split into its words (the examples quote nothing).
fn commands(readme: &str) -> Vec<Vec<String>> {
    let block: String = readme
        .split("```sh\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .unwrap_or_default()
        .to_string();
    let mut joined = Vec::new();
    let mut line = String::new();
    for raw in block.lines() {
        let text = raw.split(" #").next().unwrap_or_default();
        let text = if text.trim_start().starts_with('#') {
            ""
        } else {
            text
        };
        match text.trim_end().strip_suffix('\\') {
            Some(head) => {
                line.push_str(head);
                line.push(' ');
            }
            None => {
                line.push_str(text);
                if !line.trim().is_empty() {
                    joined.push(std::mem::take(&mut line));
                }
                line.clear();
            }
        }
    }
    joined
        .iter()
        .map(|l| l.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .filter(|words| words.first().is_some_and(|w| w == "slewcal"))
        .collect()
}

#[test]
fn every_example_has_a_readme_and_is_listed() {
    let dir = examples_dir();
    let index = fs::read_to_string(dir.join("README.md")).unwrap();
    let mut scenarios = 0;
    for entry in fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
        if stem == "psins_19_position_errors" {
            // Errors for `simulate --errors`, used by rate_table_19_position's README.
            let used = fs::read_to_string(dir.join("rate_table_19_position.md")).unwrap();
            assert!(used.contains("--errors examples/psins_19_position_errors.toml"));
            continue;
        }
        scenarios += 1;
        let readme = dir.join(format!("{stem}.md"));
        assert!(readme.exists(), "examples/{stem}.toml has no {stem}.md");
        assert!(
            index.contains(&format!("[{stem}]({stem}.md)")),
            "examples/README.md does not list {stem}"
        );
        let text = fs::read_to_string(&readme).unwrap();
        assert!(
            text.contains("What to look at"),
            "{stem}.md does not say what to look at"
        );
        let cmds = commands(&text);
        assert!(
            cmds.iter()
                .any(|c| c.iter().any(|w| w == &format!("examples/{stem}.toml"))),
            "{stem}.md runs no command on examples/{stem}.toml"
        );
    }
    assert!(scenarios >= 8, "{scenarios} example scenarios");
}

/// Runs every README's commands; the examples run side by side.
#[test]
#[ignore = "slow (about 25 s on 2 cores): CI runs it, `cargo test --workspace --tests -- --ignored`"]
fn every_example_runs_as_its_readme_says() {
    let dir = examples_dir().canonicalize().unwrap();
    let mut readmes: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().and_then(|e| e.to_str()) == Some("md")
                && p.file_name().and_then(|n| n.to_str()) != Some("README.md")
        })
        .collect();
    readmes.sort();
    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = readmes
            .iter()
            .map(|readme| {
                let dir = &dir;
                s.spawn(move || run_readme(dir, readme))
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// The failures of one README's commands, run in order in a scratch directory.
fn run_readme(examples: &Path, readme: &Path) -> Vec<String> {
    let name = readme.file_stem().unwrap().to_str().unwrap().to_string();
    let scratch = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(examples, scratch.path().join("examples")).unwrap();
    let text = fs::read_to_string(readme).unwrap();
    let mut failures = Vec::new();
    for words in commands(&text) {
        let out = Command::new(env!("CARGO_BIN_EXE_slewcal"))
            .arg("--quiet")
            .args(&words[1..])
            .current_dir(scratch.path())
            .output()
            .unwrap();
        if !out.status.success() {
            failures.push(format!(
                "{name}: `{}` exited {:?}\n{}",
                words.join(" "),
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
            ));
            break;
        }
    }
    failures
}

/// The thesis_default example is the embedded default scenario with the thesis's point-mass
/// gravity, the one key where the default differs from the thesis.
#[test]
fn thesis_default_example_is_the_default_scenario_with_point_mass_gravity() {
    let text = fs::read_to_string(examples_dir().join("thesis_default.toml")).unwrap();
    let scenario = slewcal::scenario::Scenario::from_toml_str(&text).unwrap();
    let mut default = slewcal::scenario::Scenario::default();
    assert_eq!(
        default.earth.gravity,
        slewcal::model::gravity::GravityModel::Normal
    );
    default.earth.gravity = slewcal::model::gravity::GravityModel::PointMass;
    assert_eq!(scenario, default);
}

#[test]
fn readme_commands_are_read_with_continuations_and_without_comments() {
    let text = "x\n```sh\n# a comment\nslewcal study a.toml --out b   # trailing\nslewcal simulate a \\\n    --errors e.toml\necho no\n```\n";
    assert_eq!(
        commands(text),
        vec![
            vec!["slewcal", "study", "a.toml", "--out", "b"],
            vec!["slewcal", "simulate", "a", "--errors", "e.toml"],
        ]
    );
}
