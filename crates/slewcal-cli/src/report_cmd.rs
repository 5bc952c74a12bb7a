//! `slewcal report DIR`: rebuild `DIR/figures/` and `DIR/report.html` from the files a study
//! wrote. `slewcal study` ends with the same [`write_report`] on what it just wrote, so the two
//! reports are the same bytes.

use crate::commands::{write, CliError};
use crate::study_files::StudyFiles;
use std::fs;
use std::path::Path;

/// Read `dir` back, draw every figure into `dir/figures/` and write `dir/report.html`.
pub fn write_report(dir: &Path) -> Result<(), CliError> {
    let files = StudyFiles::read(dir)?;
    let figures = crate::figures::all_figures(&files);
    let fig_dir = dir.join("figures");
    fs::create_dir_all(&fig_dir).map_err(|source| CliError::Write {
        path: fig_dir.clone(),
        source,
    })?;
    for f in &figures {
        write(&fig_dir.join(&f.file), &f.svg)?;
        let png = fig_dir.join(f.file.replace(".svg", ".png"));
        fs::write(&png, &f.png).map_err(|source| CliError::Write { path: png, source })?;
    }
    write(
        &dir.join("report.html"),
        &crate::report::report_html(&files, &figures),
    )
}

pub fn run(dir: &Path) -> Result<(), CliError> {
    write_report(dir)?;
    println!("wrote {}", dir.join("report.html").display());
    Ok(())
}
