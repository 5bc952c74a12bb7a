//! A scenario read from its file, with the files its keys name resolved relative to the
//! scenario's directory: `replay.file`, the rate history of the `replay` calibration
//! ([`crate::sim::recorded::parse_rate_csv`]), into [`Scenario::replay_rates`]. No equations.

use super::{Scenario, ScenarioError};
use std::path::{Path, PathBuf};

/// An I/O error kept as its kind and message, so that [`ScenarioError`] stays `Clone` and
/// `PartialEq`; its message is the [`std::io::Error`]'s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct IoCause {
    pub kind: std::io::ErrorKind,
    pub message: String,
}

impl From<std::io::Error> for IoCause {
    fn from(e: std::io::Error) -> Self {
        IoCause {
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

impl Scenario {
    /// Read, parse and validate the scenario file `path` ([`Scenario::from_toml_str`]), then
    /// read the files its keys name ([`Scenario::resolve_files`], relative to `path`'s
    /// directory). Errors name the file; a key's file error names the key, its value and
    /// the path it was read from.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::ReadFile {
            path: path.to_path_buf(),
            source: e.into(),
        })?;
        let mut scenario = Scenario::from_toml_str(&text).map_err(|e| ScenarioError::InFile {
            path: path.to_path_buf(),
            source: Box::new(e),
        })?;
        scenario.resolve_files(path.parent().unwrap_or(Path::new(".")))?;
        Ok(scenario)
    }

    /// Read the files the scenario's keys name, relative to `dir` (the scenario file's
    /// directory): a non-empty `replay.file` into [`Scenario::replay_rates`].
    pub fn resolve_files(&mut self, dir: &Path) -> Result<(), ScenarioError> {
        if !self.replay.reorient_file.is_empty() {
            let value = self.replay.reorient_file.clone();
            let file: PathBuf = dir.join(&value);
            let text = std::fs::read_to_string(&file).map_err(|e| ScenarioError::ReadKeyFile {
                key: "replay.reorient_file".into(),
                value: value.clone(),
                path: file.clone(),
                source: e.into(),
            })?;
            let rows = crate::sim::recorded::parse_reorient_csv(&text).map_err(|source| {
                ScenarioError::RateFile {
                    key: "replay.reorient_file".into(),
                    value,
                    path: file,
                    source: Box::new(source),
                }
            })?;
            self.replay_reorientations = Some(rows);
        }
        if self.replay.file.is_empty() {
            return Ok(());
        }
        let value = self.replay.file.clone();
        let file: PathBuf = dir.join(&value);
        let text = std::fs::read_to_string(&file).map_err(|e| ScenarioError::ReadKeyFile {
            key: "replay.file".into(),
            value: value.clone(),
            path: file.clone(),
            source: e.into(),
        })?;
        let rates = crate::sim::recorded::parse_rate_csv(&text).map_err(|source| {
            ScenarioError::RateFile {
                key: "replay.file".into(),
                value,
                path: file,
                source: Box::new(source),
            }
        })?;
        self.replay_rates = Some(rates);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REPLAY: &str = "[study]\ncalibrations = [\"replay\"]\n[replay]\nfile = \"rates.csv\"\n";

    #[test]
    fn replay_file_is_read_relative_to_the_scenario() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir_all(&sub).unwrap();
        std::fs::write(sub.join("s.toml"), REPLAY).unwrap();
        std::fs::write(
            sub.join("rates.csv"),
            "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.5,0.1,0,0\n",
        )
        .unwrap();
        let s = Scenario::from_file(&sub.join("s.toml")).unwrap();
        let rates = s.replay_rates.unwrap();
        assert_eq!(rates.len(), 2);
        assert_eq!(rates[1].0, 0.5);
        // Without a file key nothing is read.
        std::fs::write(dir.path().join("d.toml"), "").unwrap();
        let d = Scenario::from_file(&dir.path().join("d.toml")).unwrap();
        assert_eq!(d, Scenario::default());
    }

    #[test]
    fn file_errors_name_the_file_the_key_and_the_value() {
        let dir = tempfile::tempdir().unwrap();
        let e = Scenario::from_file(&dir.path().join("none.toml")).unwrap_err();
        assert!(matches!(&e, ScenarioError::ReadFile { .. }), "{e}");
        assert!(e.to_string().contains("none.toml"), "{e}");

        std::fs::write(
            dir.path().join("bad.toml"),
            "[centrifuge]\narm_rate_rad_s = 0.0\n",
        )
        .unwrap();
        let e = Scenario::from_file(&dir.path().join("bad.toml")).unwrap_err();
        assert!(e.to_string().contains("bad.toml"), "{e}");
        let inner = std::error::Error::source(&e).unwrap().to_string();
        assert!(inner.contains("centrifuge.arm_rate_rad_s"), "{inner}");

        std::fs::write(dir.path().join("s.toml"), REPLAY).unwrap();
        let e = Scenario::from_file(&dir.path().join("s.toml")).unwrap_err();
        let text = e.to_string();
        assert!(matches!(&e, ScenarioError::ReadKeyFile { key, .. } if key == "replay.file"));
        assert!(
            text.contains("`replay.file` = \"rates.csv\"")
                && text.contains(&dir.path().join("rates.csv").display().to_string()),
            "{text}"
        );

        std::fs::write(
            dir.path().join("rates.csv"),
            "time_s,omega_x_rad_s,omega_y_rad_s,omega_z_rad_s\n0,0,0,0\n0.4,0.1,abc,0\n",
        )
        .unwrap();
        let e = Scenario::from_file(&dir.path().join("s.toml")).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("`replay.file` = \"rates.csv\"") && text.contains("rates.csv"),
            "{text}"
        );
        let ScenarioError::RateFile { source, .. } = &e else {
            panic!("{e:?}")
        };
        assert_eq!((source.line, source.column), (3, 3), "{source}");
    }
}
