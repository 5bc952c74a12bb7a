//! Everything the binary writes goes through this module.
//!
//! * **Standard output**: [`print`]. When the reader has gone (`slewcal study | head -1`), the
//!   write fails with `BrokenPipe` and [`print`] returns [`CliError::StdoutClosed`], which
//!   `main` ends quietly with exit 0: every file has been written by then, and nobody reads
//!   the rest. (Rust ignores `SIGPIPE`, so the write reports the error instead of killing the
//!   process.) The crate denies `print!`/`println!` (clippy `print_stdout`), so no other path
//!   to stdout remains.
//! * **Files**: [`write_file`] writes to a temporary name in the target's directory
//!   (`.<name>.<random>.tmp`) and renames it over the target, so a killed run leaves either the
//!   old file, the complete new one, or a dot-named temporary, never a truncated file under the
//!   real name. [`write_marked_file`] does the same for the files of a directory whose
//!   completeness another file marks (a study's `summary.json`), removing the old file first.
//! * **Output directories**: [`prepare_dir`] creates the directory and proves it writable
//!   before a command starts its work, so a bad `--out` fails at once (exit 2).
//! * **JSON reports**: [`write_json_report`] writes one atomically and prints it too on `--json`.

use crate::error::CliError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `text` to standard output (and flush it).
pub fn print(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                CliError::StdoutClosed
            } else {
                CliError::Stdout(e)
            }
        })
}

/// Write `text` and a newline to standard output.
pub fn println(text: &str) -> Result<(), CliError> {
    print(&format!("{text}\n"))
}

/// Create `dir` (and its parents) and check that a file can be created in it. `flag` names the
/// argument that gave the directory, for the error (exit 2).
pub fn prepare_dir(flag: &str, dir: &Path) -> Result<(), CliError> {
    let bad = |source: std::io::Error| CliError::OutDir {
        flag: flag.to_string(),
        path: dir.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(bad)?;
    tempfile::Builder::new()
        .prefix(".slewcal-probe.")
        .tempfile_in(dir)
        .map_err(bad)?;
    Ok(())
}

/// Write `contents` to `path` atomically: into a temporary file in the same directory, then
/// renamed over `path`. On an error the temporary file is removed. The file gets the
/// permissions a plain create gives (0666 less the umask on Unix), not the temporary file's
/// private 0600. A killed run leaves the old file or the complete new one.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), CliError> {
    write_atomic(path, contents.as_ref(), false)
}

/// [`write_file`] for a file of a directory whose completeness another file marks: a study's
/// data files and figures (its `summary.json` is removed before the first of them and written
/// after the last) and a report's figures (`report.html` is written after them). The old file
/// is removed just before the new one is renamed into place, so a killed run leaves no file
/// or the complete new one, still never a truncated one. Why: ext4 writes a file back at once
/// when it is renamed over another (its `auto_da_alloc`, against zero-length files after a
/// crash), and that made rewriting a study's 118 figures in a reused `--out` about a fifth
/// slower (`cargo bench -p slewcal-cli --bench report`).
pub fn write_marked_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), CliError> {
    write_atomic(path, contents.as_ref(), true)
}

fn write_atomic(path: &Path, contents: &[u8], remove_old: bool) -> Result<(), CliError> {
    let err = |source: std::io::Error| CliError::Write {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(err)?;
    tmp.write_all(contents).map_err(err)?;
    if remove_old {
        remove_file(path)?;
    }
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// Remove `path` if it exists (a missing file is not an error).
pub fn remove_file(path: &Path) -> Result<(), CliError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(CliError::Write {
            path: path.to_path_buf(),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// Write `value` as pretty JSON to `dir/name` (atomically; `dir` was prepared by
/// [`prepare_dir`]), and print it too with `json`. Returns the file's path.
pub fn write_json_report(
    dir: &Path,
    name: &str,
    value: &impl serde::Serialize,
    json: bool,
) -> Result<PathBuf, CliError> {
    let text = serde_json::to_string_pretty(value).expect("reports serialize");
    let file = dir.join(name);
    write_file(&file, &text)?;
    if json {
        println(&text)?;
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_file_replaces_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_file(&p, "first").unwrap();
        write_file(&p, "second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["a.json"]);
        // The permissions of a plain create, not the temporary file's 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain");
            std::fs::write(&plain, "x").unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&p), mode(&plain));
            std::fs::remove_file(&plain).unwrap();
        }
        // A target whose directory is missing: an error naming it, nothing left behind.
        let e = write_file(&dir.path().join("no/b.json"), "x").unwrap_err();
        assert!(e.to_string().contains("b.json"), "{e}");
    }

    #[test]
    fn prepare_dir_refuses_a_path_under_a_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("afile"), "").unwrap();
        let e = prepare_dir("--out", &dir.path().join("afile/x")).unwrap_err();
        assert!(e.to_string().contains("--out"), "{e}");
        assert_eq!(e.exit_code(), 2);
        prepare_dir("--out", &dir.path().join("new/deep")).unwrap();
        // The probe file is gone.
        assert_eq!(
            std::fs::read_dir(dir.path().join("new/deep"))
                .unwrap()
                .count(),
            0
        );
    }
}

/// The manifest a study leaves in its output directory: the files (relative paths) that run
/// wrote, so that the next run into the same directory can remove the ones it does not write
/// again, and never a file slewcal did not write.
pub const MANIFEST: &str = "slewcal-manifest.json";

#[derive(serde::Serialize, serde::Deserialize)]
struct Manifest {
    /// What wrote the directory: always `slewcal`.
    written_by: String,
    files: Vec<String>,
}

/// The files of `dir`'s manifest (none when there is none or it is not one of ours). Only
/// plain relative paths are kept: nothing absolute, nothing with `..`.
fn read_manifest(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) else {
        return Vec::new();
    };
    match serde_json::from_str::<Manifest>(&text) {
        Ok(m) if m.written_by == "slewcal" => m
            .files
            .into_iter()
            .filter(|f| {
                let p = Path::new(f);
                !f.is_empty()
                    && p.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// After a run wrote `written` (paths relative to `dir`): remove the files an earlier run's
/// manifest lists that this run did not write and that `owned` says this run is responsible
/// for, keep the earlier entries it is not responsible for (when they still exist), and write
/// the new manifest. Files no manifest lists are never touched. Returns the removed paths.
pub fn update_manifest(
    dir: &Path,
    written: &[String],
    owned: impl Fn(&str) -> bool,
) -> Result<Vec<String>, CliError> {
    let now: std::collections::BTreeSet<&str> = written.iter().map(String::as_str).collect();
    let mut keep: Vec<String> = written.to_vec();
    let mut removed = Vec::new();
    for f in read_manifest(dir) {
        if now.contains(f.as_str()) {
            continue;
        }
        let path = dir.join(&f);
        if owned(&f) {
            if path.is_file() {
                remove_file(&path)?;
                removed.push(f);
            }
        } else if path.is_file() {
            keep.push(f);
        }
    }
    keep.sort();
    keep.dedup();
    let manifest = Manifest {
        written_by: "slewcal".into(),
        files: keep,
    };
    write_file(
        &dir.join(MANIFEST),
        serde_json::to_string_pretty(&manifest).expect("the manifest serializes"),
    )?;
    Ok(removed)
}

#[cfg(test)]
mod manifest_tests {
    use super::*;

    #[test]
    fn a_rerun_removes_only_what_an_earlier_run_wrote() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("figures")).unwrap();
        for f in ["a.csv", "b.csv", "figures/a.svg", "mine.txt"] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        update_manifest(
            d,
            &["a.csv".into(), "b.csv".into(), "figures/a.svg".into()],
            |_| true,
        )
        .unwrap();
        // The second run writes only a.csv: b.csv and figures/a.svg go, mine.txt stays.
        let removed = update_manifest(d, &["a.csv".into()], |_| true).unwrap();
        assert_eq!(removed, ["b.csv", "figures/a.svg"]);
        assert!(d.join("a.csv").exists() && d.join("mine.txt").exists());
        assert!(!d.join("b.csv").exists() && !d.join("figures/a.svg").exists());
        // A run responsible only for figures keeps the others' entries.
        std::fs::write(d.join("figures/b.svg"), "x").unwrap();
        update_manifest(d, &["figures/b.svg".into()], |f| f.starts_with("figures/")).unwrap();
        assert!(d.join("a.csv").exists());
        let m = read_manifest(d);
        assert_eq!(m, ["a.csv", "figures/b.svg"]);
        // A manifest naming paths outside the directory, or not ours, removes nothing.
        let outside = tempfile::tempdir().unwrap();
        std::fs::write(outside.path().join("keep"), "x").unwrap();
        let evil = format!(
            "{{\"written_by\":\"slewcal\",\"files\":[\"../keep\",\"{}\"]}}",
            outside.path().join("keep").display()
        );
        std::fs::write(d.join(MANIFEST), evil).unwrap();
        update_manifest(d, &[], |_| true).unwrap();
        assert!(outside.path().join("keep").exists());
        std::fs::write(
            d.join(MANIFEST),
            "{\"written_by\":\"other\",\"files\":[\"mine.txt\"]}",
        )
        .unwrap();
        update_manifest(d, &[], |_| true).unwrap();
        assert!(d.join("mine.txt").exists());
    }
}
