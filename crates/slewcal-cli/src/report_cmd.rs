//! `slewcal report DIR`: rebuild `DIR/figures/` and `DIR/report.html` from the files a study
//! wrote. `slewcal study` ends with the same drawing on what it just wrote (and the text of
//! the summary.json it writes after them), so the two reports are the same bytes.

use crate::error::CliError;
use crate::output::{prepare_dir, println, write_file};
use crate::study_files::{StudyFiles, FIGURES_DIR, REPORT_HTML};
use std::path::Path;

/// Draw every figure of `files` into `dir/figures/` and write `dir/report.html`.
fn write_report_of(dir: &Path, files: &StudyFiles) -> Result<(), CliError> {
    let fig_dir = dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|source| CliError::Write {
        path: fig_dir.clone(),
        source,
    })?;
    let figures = crate::figures::all_figures(files);
    for f in &figures {
        write_file(&fig_dir.join(&f.file), &f.svg)?;
        write_file(&fig_dir.join(f.png_file()), &f.png)?;
    }
    write_file(
        &dir.join(REPORT_HTML),
        crate::report::report_html(files, &figures),
    )
}

/// Read `dir` back, with `summary_json` as the text of its summary.json (which `study` writes
/// last), and draw the figures and the report.
pub fn write_report_with_summary(dir: &Path, summary_json: &str) -> Result<(), CliError> {
    write_report_of(dir, &StudyFiles::read_with_summary(dir, summary_json)?)
}

pub fn run(dir: &Path) -> Result<(), CliError> {
    let files = StudyFiles::read(dir)?;
    // Whether the figures can be written, before drawing them.
    prepare_dir("DIR", &dir.join(FIGURES_DIR))?;
    write_report_of(dir, &files)?;
    println(&format!("wrote {}", dir.join(REPORT_HTML).display()))
}
