//! A study into a reused `--out`: the files an earlier slewcal run wrote and this one did not
//! are removed, files slewcal did not write stay, and `slewcal-manifest.json` lists exactly
//! what the directory holds from slewcal.

use assert_cmd::Command;
use std::collections::BTreeSet;
use std::fs;
use std::path::Path;

/// Every file under `dir`, relative, with `/` separators.
fn files(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel);
            }
        }
    }
    out
}

fn manifest(dir: &Path) -> BTreeSet<String> {
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("slewcal-manifest.json")).unwrap())
            .unwrap();
    v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect()
}

fn study(scenario: &Path, out: &Path) {
    Command::cargo_bin("slewcal")
        .unwrap()
        .arg("study")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .assert()
        .success();
}

#[test]
fn a_rerun_with_fewer_calibrations_leaves_only_its_files_and_foreign_ones() {
    let dir = tempfile::tempdir().unwrap();
    let both = dir.path().join("both.toml");
    fs::write(
        &both,
        "[study]\ncalibrations = [\"six_position\", \"baseball_stitch\"]\nmissions = [\"slewing\"]\n",
    )
    .unwrap();
    let one = dir.path().join("one.toml");
    fs::write(
        &one,
        "[study]\ncalibrations = [\"baseball_stitch\"]\nmissions = [\"slewing\"]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    study(&both, &out);
    let first = files(&out);
    assert!(first.contains("sigma_six_position.csv"));
    // The manifest lists every file of the run, and nothing else is there.
    let mut listed = manifest(&out);
    listed.insert("slewcal-manifest.json".into());
    assert_eq!(listed, first);
    // Files slewcal did not write, beside and among its own.
    fs::write(out.join("notes.txt"), "mine").unwrap();
    fs::write(out.join("figures/sketch.png"), "mine").unwrap();
    study(&one, &out);
    // What a fresh run writes, plus the foreign files.
    let fresh = dir.path().join("fresh");
    study(&one, &fresh);
    let mut want = files(&fresh);
    want.insert("notes.txt".into());
    want.insert("figures/sketch.png".into());
    assert_eq!(files(&out), want);
    assert!(!files(&out).iter().any(|f| f.contains("six_position")));
    assert_eq!(fs::read_to_string(out.join("notes.txt")).unwrap(), "mine");
    assert_eq!(manifest(&out), manifest(&fresh));
    // `slewcal report` redraws the figures and keeps the data files listed.
    Command::cargo_bin("slewcal")
        .unwrap()
        .arg("report")
        .arg(&out)
        .assert()
        .success();
    assert_eq!(files(&out), want);
    assert_eq!(manifest(&out), manifest(&fresh));
}
