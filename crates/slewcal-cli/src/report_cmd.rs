//! `slewcal report DIR`: rebuild `DIR/figures/` and `DIR/report.html` from the files a study
//! wrote. `slewcal study` draws the same report from the texts it writes
//! ([`StudyFiles::from_texts`]), so the two reports are the same bytes. Both keep the
//! directory's manifest ([`crate::output::update_manifest`]).

use crate::error::CliError;
use crate::output::{prepare_dir, println, update_manifest, write_file, write_marked_file};
use crate::study_files::{StudyFiles, FIGURES_DIR, REPORT_HTML};
use std::path::Path;

/// Draw every figure of `files` into `dir/figures/` and write `dir/report.html`. Returns the
/// files written, relative to `dir` (for the directory's manifest).
pub fn write_report(dir: &Path, files: &StudyFiles, quiet: bool) -> Result<Vec<String>, CliError> {
    let fig_dir = dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|source| CliError::Write {
        path: fig_dir.clone(),
        source,
    })?;
    let figures = crate::figures::all_figures(files, quiet);
    {
        use rayon::prelude::*;
        figures.par_iter().try_for_each(|f| {
            write_marked_file(&fig_dir.join(&f.file), &f.svg)?;
            write_marked_file(&fig_dir.join(f.png_file()), &f.png)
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

pub fn run(dir: &Path, quiet: bool) -> Result<(), CliError> {
    let files = StudyFiles::read(dir)?;
    // Whether the figures can be written, before drawing them.
    prepare_dir("DIR", &dir.join(FIGURES_DIR))?;
    let written = write_report(dir, &files, quiet)?;
    // This run is responsible for the figures and the report; a figure an earlier run drew
    // that this one did not is removed, the data files stay listed.
    update_manifest(dir, &written, |f| {
        f == REPORT_HTML || f.starts_with(&format!("{FIGURES_DIR}/"))
    })?;
    println(&format!("wrote {}", dir.join(REPORT_HTML).display()))
}
