//! `slewcal report DIR`: rebuild `DIR/figures/` and `DIR/report.html` from the files a study
//! wrote. `slewcal study` ends with the same drawing on what it just wrote (and the text of
//! the summary.json it writes after them), so the two reports are the same bytes. Both keep the
//! directory's manifest ([`crate::output::update_manifest`]).

use crate::error::CliError;
use crate::output::{prepare_dir, println, update_manifest, write_file};
use crate::study_files::{StudyFiles, FIGURES_DIR, REPORT_HTML};
use std::path::Path;

/// Draw every figure of `files` into `dir/figures/` and write `dir/report.html`. Returns the
/// files written, relative to `dir` (for the directory's manifest).
fn write_report_of(dir: &Path, files: &StudyFiles, quiet: bool) -> Result<Vec<String>, CliError> {
    let fig_dir = dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|source| CliError::Write {
        path: fig_dir.clone(),
        source,
    })?;
    let figures = crate::figures::all_figures(files, quiet);
    {
        use rayon::prelude::*;
        figures.par_iter().try_for_each(|f| {
            write_file(&fig_dir.join(&f.file), &f.svg)?;
            write_file(&fig_dir.join(f.png_file()), &f.png)
        })?;
    }
    let mut written = Vec::with_capacity(2 * figures.len() + 1);
    for f in &figures {
        written.push(format!("{FIGURES_DIR}/{}", f.file));
        written.push(format!("{FIGURES_DIR}/{}", f.png_file()));
    }
    write_file(
        &dir.join(REPORT_HTML),
        crate::report::report_html(files, &figures),
    )?;
    written.push(REPORT_HTML.to_string());
    Ok(written)
}

/// Read `dir` back, with `summary_json` as the text of its summary.json (which `study` writes
/// last), and draw the figures and the report. Returns the files written, relative to `dir`.
pub fn write_report_with_summary(
    dir: &Path,
    summary_json: &str,
    quiet: bool,
) -> Result<Vec<String>, CliError> {
    write_report_of(
        dir,
        &StudyFiles::read_with_summary(dir, summary_json)?,
        quiet,
    )
}

pub fn run(dir: &Path, quiet: bool) -> Result<(), CliError> {
    let files = StudyFiles::read(dir)?;
    // Whether the figures can be written, before drawing them.
    prepare_dir("DIR", &dir.join(FIGURES_DIR))?;
    let written = write_report_of(dir, &files, quiet)?;
    // This run is responsible for the figures and the report; a figure an earlier run drew
    // that this one did not is removed, the data files stay listed.
    update_manifest(dir, &written, |f| {
        f == REPORT_HTML || f.starts_with(&format!("{FIGURES_DIR}/"))
    })?;
    println(&format!("wrote {}", dir.join(REPORT_HTML).display()))
}
