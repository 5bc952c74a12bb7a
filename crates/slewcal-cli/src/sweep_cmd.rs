//! `slewcal sweep`: one job at every point of a grid of scenario overrides (the library's
//! `study::sweep`), with the files written here: `sweep.csv` (kept up to date while the sweep
//! runs, at most once a second, so that an interrupted sweep can be resumed), `figures/`,
//! `report.html`, and last `sweep.json`, which marks a complete sweep. `sweep_plan.json`
//! records the scenario, job and keys a `--resume` must match.

use crate::error::CliError;
use crate::input::load_scenario;
use crate::output::{
    prepare_dir, print, println, remove_file, update_manifest, write_file, write_marked_file,
};
use crate::progress::Progress;
use crate::study_files::{FIGURES_DIR, REPORT_HTML};
use slewcal::study::sweep::table::{number_text, NOT_RUN, SWEEP_CSV, SWEEP_JSON};
use slewcal::study::sweep::{
    run_sweep, Axis, Job, JobOptions, Outcome, SweepError, SweepGrid, SweepPlan, SweepReport,
};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The scenario, job and keys of a sweep directory, which `--resume` must match.
pub const SWEEP_PLAN: &str = "sweep_plan.json";

/// How often at most `sweep.csv` is rewritten while the sweep runs.
const SNAPSHOT_EVERY: Duration = Duration::from_secs(1);

/// Where the points come from: `--vary` or `--points`.
pub struct Grid<'a> {
    pub vary: &'a [String],
    pub points: Option<&'a Path>,
}

fn sweep_err(context: impl Into<String>, source: SweepError) -> CliError {
    match source {
        SweepError::Argument(e) => CliError::study(*e),
        source => CliError::Sweep {
            context: context.into(),
            source,
        },
    }
}

fn grid_of(grid: &Grid<'_>) -> Result<SweepGrid, CliError> {
    match grid.points {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| CliError::ReadData {
                path: p.to_path_buf(),
                source,
            })?;
            SweepGrid::from_points_csv(&text)
                .map_err(|e| sweep_err(format!("cannot use points file {}", p.display()), e))
        }
        None => {
            let axes = grid
                .vary
                .iter()
                .map(|v| {
                    Axis::parse(v).map_err(|e| sweep_err(format!("invalid argument --vary {v}"), e))
                })
                .collect::<Result<Vec<_>, _>>()?;
            SweepGrid::cartesian(axes).map_err(|e| sweep_err("invalid argument --vary", e))
        }
    }
}

/// `sweep_plan.json`'s text: what a resumed sweep must share with the one it goes on from.
fn plan_text(plan: &SweepPlan) -> String {
    serde_json::to_string_pretty(&serde_json::json!({
        "what": plan.job,
        "options": plan.options,
        "keys": plan.grid.keys,
        "scenario": plan.base.to_toml_string(),
    }))
    .expect("the plan serializes")
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    path: Option<&Path>,
    grid: &Grid<'_>,
    job: Job,
    options: JobOptions,
    out: &Path,
    resume: bool,
    json: bool,
    quiet: bool,
) -> Result<(), CliError> {
    let (scenario, origin) = load_scenario(path)?;
    let grid = grid_of(grid)?;
    let plan =
        SweepPlan::new(&scenario, grid, job, options).map_err(|e| sweep_err("invalid sweep", e))?;
    prepare_dir("--out", out)?;
    let csv_path = out.join(SWEEP_CSV);
    let plan_path = out.join(SWEEP_PLAN);
    let plan_json = plan_text(&plan);
    let mut table = plan.table();
    if resume {
        let refuse = |why: String| {
            sweep_err(
                format!("cannot resume the sweep in {}", out.display()),
                SweepError::Resume(why),
            )
        };
        match std::fs::read_to_string(&plan_path) {
            Ok(text) if text == plan_json => {}
            Ok(_) => {
                return Err(refuse(format!(
                    "{SWEEP_PLAN} is of another sweep (another scenario, job, options or keys); \
                     run without --resume to start over"
                )))
            }
            Err(_) => return Err(refuse(format!("it has no {SWEEP_PLAN}"))),
        }
        if let Ok(text) = std::fs::read_to_string(&csv_path) {
            table
                .resume_from_csv(&text)
                .map_err(|e| sweep_err(format!("cannot resume from {}", csv_path.display()), e))?;
        }
    }
    // sweep.json marks a complete sweep: an old one goes before anything else is written.
    let json_path = out.join(SWEEP_JSON);
    remove_file(&json_path)?;
    write_file(&plan_path, &plan_json)?;
    write_file(&csv_path, table.csv())?;
    let todo: Vec<usize> = (0..table.points.len())
        .filter(|&i| table.points[i].outcome == Outcome::NotRun)
        .collect();
    let progress = Progress::new(todo.len() as u64, "sweep", quiet);
    let shared = Mutex::new((table, Instant::now(), None::<CliError>));
    run_sweep(&plan, &todo, &|i, outcome| {
        let mut g = shared.lock().expect("no panic holds the lock");
        g.0.points[i].outcome = outcome.clone();
        progress.tick();
        if g.1.elapsed() >= SNAPSHOT_EVERY {
            if let Err(e) = write_file(&csv_path, g.0.csv()) {
                g.2 = Some(e);
                return std::ops::ControlFlow::Break(());
            }
            g.1 = Instant::now();
        }
        std::ops::ControlFlow::Continue(())
    });
    progress.finish();
    let (table, _, error) = shared.into_inner().expect("no panic holds the lock");
    if let Some(e) = error {
        return Err(e);
    }
    let report = table.report(&plan.base, &plan.options);
    let report_json = serde_json::to_string_pretty(&report).expect("the report serializes");
    write_marked_file(&csv_path, table.csv())?;
    let written_figures = write_figures(out, &report, quiet)?;
    let mut written = vec![SWEEP_CSV.to_string(), SWEEP_PLAN.to_string()];
    written.extend(written_figures);
    written.push(SWEEP_JSON.to_string());
    update_manifest(out, &written, |f| {
        f == REPORT_HTML
            || f.starts_with("sweep")
            || f.starts_with(&format!("{FIGURES_DIR}/sweep_"))
    })?;
    write_file(&json_path, &report_json)?;
    if json {
        println(&report_json)?;
    } else {
        print(&format!(
            "{}\nwrote {}, {} and {}\n",
            report_text(&report, &origin),
            csv_path.display(),
            out.join(REPORT_HTML).display(),
            json_path.display()
        ))?;
    }
    finish(&report, out)
}

/// The figures and report.html; the files written, relative to `out`.
fn write_figures(out: &Path, report: &SweepReport, quiet: bool) -> Result<Vec<String>, CliError> {
    let fig_dir = out.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|source| CliError::Write {
        path: fig_dir.clone(),
        source,
    })?;
    let figures = crate::figures::draw(crate::figures::sweep::sweep_plots(report), quiet);
    let mut written = Vec::new();
    for f in &figures {
        write_marked_file(&fig_dir.join(&f.file), &f.svg)?;
        write_marked_file(&fig_dir.join(f.png_file()), &f.png)?;
        written.push(format!("{FIGURES_DIR}/{}", f.file));
        written.push(format!("{FIGURES_DIR}/{}", f.png_file()));
    }
    write_file(
        &out.join(REPORT_HTML),
        crate::report::sweep_report_html(report, &figures),
    )?;
    written.push(REPORT_HTML.to_string());
    Ok(written)
}

/// Exit 3 when a point failed or a Monte Carlo point is inconsistent (everything written).
fn finish(report: &SweepReport, out: &Path) -> Result<(), CliError> {
    let mut problems = Vec::new();
    if !report.failed.is_empty() {
        let shown: Vec<String> = report
            .failed
            .iter()
            .take(5)
            .map(|&i| {
                format!(
                    "  point {i}: {}",
                    report.points[i].error.as_deref().unwrap_or(NOT_RUN)
                )
            })
            .collect();
        problems.push(format!(
            "{} of {} sweep points failed (recorded with their errors in {}; the others ran):\n{}{}",
            report.failed.len(),
            report.points.len(),
            out.join(SWEEP_CSV).display(),
            shown.join("\n"),
            if report.failed.len() > 5 { "\n  …" } else { "" }
        ));
    }
    if !report.inconsistent.is_empty() {
        problems.push(format!(
            "the Monte Carlo of sweep points {:?} disagrees with the filter's covariance (NEES \
             outside its χ² 99 % interval; `…/nees_consistent` is 0 in {})",
            report.inconsistent,
            out.join(SWEEP_CSV).display()
        ));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(CliError::Inconsistent(problems.join("\n")))
    }
}

/// The printed table: every point's overrides and the figure's indices (up to 200 points;
/// beyond, the best and the failed ones), and the best point.
fn report_text(r: &SweepReport, origin: &str) -> String {
    let mut out = format!(
        "slewcal sweep — `{}` at {} points of {}, scenario: {origin}; {} failed\n\n",
        r.what.as_str(),
        r.points.len(),
        r.keys.join(" × "),
        r.failed.len()
    );
    let cols: Vec<Option<usize>> = r
        .index_lines
        .iter()
        .map(|(_, c)| r.columns.iter().position(|x| x == c))
        .collect();
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(r.keys.iter().cloned());
    header.extend(r.index_lines.iter().map(|(l, _)| l.clone()));
    let shown: Vec<usize> = if r.points.len() <= 200 {
        (0..r.points.len()).collect()
    } else {
        let mut v: Vec<usize> = r
            .best
            .iter()
            .map(|b| b.point)
            .chain(r.failed.iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let rows: Vec<Vec<String>> = shown
        .iter()
        .map(|&i| {
            let p = &r.points[i];
            let mut row = vec![i.to_string()];
            row.extend(p.overrides.values().map(|v| v.to_string()));
            match &p.error {
                Some(e) => row.push(format!(
                    "failed: {}",
                    e.chars().take(80).collect::<String>()
                )),
                None => row.extend(cols.iter().map(|c| {
                    c.and_then(|c| p.values[c])
                        .map(|v| format!("{v:.4e}"))
                        .unwrap_or_else(|| "—".into())
                })),
            }
            row
        })
        .collect();
    if let Some((_, c)) = r.index_lines.first() {
        let p: Vec<&str> = c.split('/').collect();
        out.push_str(&format!(
            "final mission index (m²), mission `{}`, {} covector\n\n",
            p[1], p[2]
        ));
    }
    out.push_str(&crate::tables::render(&header, &rows));
    if let Some(b) = &r.best {
        out.push_str(&format!(
            "\nbest: point {}, {} with index {} m²\n",
            b.point,
            b.line,
            number_text(b.value)
        ));
    }
    out
}
