//! `slewcal study --out DIR` figures and report, and `slewcal report DIR`: the SVGs are
//! well-formed and plot the values of summary.json and the CSVs (read back here independently),
//! report.html is self-contained and holds every table and figure, and `report DIR` rebuilds
//! the same bytes from the files alone. One study run is shared by every test.

use assert_cmd::Command;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

struct Run {
    _dir: tempfile::TempDir,
    out: PathBuf,
    stderr: String,
}

/// The default study, run once.
fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let o = Command::cargo_bin("slewcal")
            .unwrap()
            .args(["study", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        Run {
            _dir: dir,
            out,
            stderr: String::from_utf8(o.stderr).unwrap(),
        }
    })
}

fn summary() -> Value {
    serde_json::from_str(&fs::read_to_string(run().out.join("summary.json")).unwrap()).unwrap()
}

/// A CSV as header and columns of numbers.
fn csv(path: &Path) -> BTreeMap<String, Vec<f64>> {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: BTreeMap<String, Vec<f64>> =
        header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for l in lines {
        for (h, v) in header.iter().zip(l.split(',')) {
            cols.get_mut(h).unwrap().push(v.parse().unwrap_or(f64::NAN));
        }
    }
    cols
}

/// One axis of a figure as its `<g class="axes">` states it.
struct AxisMap {
    log: bool,
    range: (f64, f64),
    pixels: (f64, f64),
}

impl AxisMap {
    fn pixel(&self, v: f64) -> f64 {
        let f = if self.log {
            (v.log10() - self.range.0.log10()) / (self.range.1.log10() - self.range.0.log10())
        } else {
            (v - self.range.0) / (self.range.1 - self.range.0)
        };
        self.pixels.0 + f * (self.pixels.1 - self.pixels.0)
    }
}

/// A parsed figure: axes and, per series, its polylines' points, rects and circles (pixels).
struct Svg {
    x: AxisMap,
    y: AxisMap,
    lines: BTreeMap<String, Vec<Vec<(f64, f64)>>>,
    rects: BTreeMap<String, Vec<(f64, f64, f64, f64)>>,
    circles: BTreeMap<String, Vec<(f64, f64)>>,
}

fn pair(s: &str) -> (f64, f64) {
    let v: Vec<f64> = s.split(' ').map(|v| v.parse().unwrap()).collect();
    (v[0], v[1])
}

fn parse_svg(path: &Path) -> Svg {
    let text = fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} is not well-formed XML: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let axes = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("axes"))
        .expect("an axes element");
    let axis = |a: &str| AxisMap {
        log: axes.attribute(format!("data-{a}-scale").as_str()) == Some("log"),
        range: pair(axes.attribute(format!("data-{a}-range").as_str()).unwrap()),
        pixels: pair(axes.attribute(format!("data-{a}-pixels").as_str()).unwrap()),
    };
    let mut svg = Svg {
        x: axis("x"),
        y: axis("y"),
        lines: BTreeMap::new(),
        rects: BTreeMap::new(),
        circles: BTreeMap::new(),
    };
    let f = |n: &roxmltree::Node, a: &str| -> f64 { n.attribute(a).unwrap().parse().unwrap() };
    for n in doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("series"))
    {
        let name = n.attribute("data-series").unwrap().to_string();
        match n.tag_name().name() {
            "polyline" => {
                let pts = n
                    .attribute("points")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (a, b) = p.split_once(',').unwrap();
                        (a.parse().unwrap(), b.parse().unwrap())
                    })
                    .collect();
                svg.lines.entry(name).or_default().push(pts);
            }
            "rect" => svg.rects.entry(name).or_default().push((
                f(&n, "x"),
                f(&n, "y"),
                f(&n, "width"),
                f(&n, "height"),
            )),
            "circle" => svg
                .circles
                .entry(name)
                .or_default()
                .push((f(&n, "cx"), f(&n, "cy"))),
            other => panic!("series element {other}"),
        }
    }
    svg
}

/// Pixels land within rounding of the mapped values.
fn assert_points(svg: &Svg, what: &str, pixels: &[(f64, f64)], values: &[(f64, f64)]) {
    assert_eq!(pixels.len(), values.len(), "{what}: number of points");
    for (k, ((px, py), (x, y))) in pixels.iter().zip(values).enumerate() {
        let (ex, ey) = (svg.x.pixel(*x), svg.y.pixel(*y));
        assert!(
            (px - ex).abs() <= 1.01 && (py - ey).abs() <= 1.01,
            "{what}, point {k}: pixel ({px}, {py}), value ({x}, {y}) maps to ({ex:.2}, {ey:.2})"
        );
    }
}

/// The one polyline of the series named `name` (or `name` followed by a note in parentheses).
fn single_line<'a>(svg: &'a Svg, name: &str) -> &'a [(f64, f64)] {
    let l = svg
        .lines
        .iter()
        .find(|(n, _)| *n == name || n.starts_with(&format!("{name} (")))
        .map(|(_, l)| l)
        .unwrap_or_else(|| panic!("no series {name}"));
    assert_eq!(l.len(), 1, "{name}: one polyline");
    &l[0]
}

fn figure(name: &str) -> Svg {
    parse_svg(&run().out.join("figures").join(name))
}

fn stem(c: &Value) -> String {
    match c["mission"].as_str() {
        Some(m) => format!("{}_{m}", c["name"].as_str().unwrap()),
        None => c["name"].as_str().unwrap().to_string(),
    }
}

/// The instrument blocks in layout order: state names without their axis suffix.
fn blocks(s: &Value) -> Vec<String> {
    let inst = s["calibrations"][0]["log10_improvement"]
        .as_object()
        .unwrap();
    let mut out: Vec<String> = Vec::new();
    for k in s["states"].as_array().unwrap() {
        let k = k.as_str().unwrap();
        if !inst.contains_key(k) {
            continue;
        }
        let b = k[..k.len() - 2].to_string();
        if out.last() != Some(&b) {
            out.push(b);
        }
    }
    out
}

fn index_stem(m: &Value) -> String {
    match m["covector"].as_str().unwrap() {
        "fixed_time" => m["name"].as_str().unwrap().to_string(),
        f => format!("{}_{f}", m["name"].as_str().unwrap()),
    }
}

#[test]
fn every_svg_is_well_formed_with_axes_and_series() {
    let dir = run().out.join("figures");
    let mut n = 0;
    for e in fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().unwrap() == "png" {
            // Beside every SVG, a PNG of the same figure: signature and IHDR size.
            let b = fs::read(&p).unwrap();
            assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
            assert_eq!(&b[12..16], b"IHDR");
            let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
            let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
            assert_eq!((w, h), (860, 540));
            assert!(p.with_extension("svg").exists());
            continue;
        }
        assert_eq!(p.extension().unwrap(), "svg");
        assert!(p.with_extension("png").exists(), "{}: no PNG", p.display());
        let svg = parse_svg(&p);
        assert!(
            !svg.lines.is_empty() || !svg.rects.is_empty(),
            "{}: no series",
            p.display()
        );
        let text = fs::read_to_string(&p).unwrap();
        assert!(!text.contains("@@series"), "{}: marker left", p.display());
        assert!(
            !text.contains("href"),
            "{}: external reference",
            p.display()
        );
        n += 1;
    }
    // The headline + 8 blocks × (pair + 4 other runs) + 4 index + flight + 4 × 2 slews
    // + 4 budgets + spectrum.
    assert_eq!(n, 1 + 40 + 4 + 1 + 8 + 4 + 1);
}

/// Figures 6-1 … 6-8 and the other runs' block figures plot log10 of the sigma CSVs.
#[test]
fn sigma_figures_plot_the_sigma_csv() {
    let s = summary();
    let cals = s["calibrations"].as_array().unwrap();
    let stems: Vec<String> = cals.iter().map(stem).collect();
    let sigma: BTreeMap<&String, _> = stems
        .iter()
        .map(|st| (st, csv(&run().out.join(format!("sigma_{st}.csv")))))
        .collect();
    for block in blocks(&s) {
        let mut figs = vec![(
            format!("sigma_{block}_six_position_vs_baseball_stitch.svg"),
            vec!["six_position".to_string(), "baseball_stitch".to_string()],
        )];
        for st in &stems[2..] {
            figs.push((format!("sigma_{block}_{st}.svg"), vec![st.clone()]));
        }
        for (file, runs) in figs {
            let svg = figure(&file);
            assert_eq!(svg.lines.len(), 3 * runs.len(), "{file}: series");
            for r in &runs {
                // Three equal histories: the legend says they coincide.
                let col = |a: &str| &sigma[r][&format!("{block}_{a}")];
                let same = col("x") == col("y") && col("x") == col("z");
                let noted = svg.lines.contains_key(&format!("{r} x (x, y, z coincide)"));
                assert_eq!(same, noted, "{file} {r}: coincide note");
                let t = &sigma[r]["time_s"];
                for axis in ["x", "y", "z"] {
                    let v = &sigma[r][&format!("{block}_{axis}")];
                    let values: Vec<(f64, f64)> =
                        t.iter().zip(v).map(|(t, v)| (*t, v.log10())).collect();
                    assert_points(
                        &svg,
                        &format!("{file} {r} {axis}"),
                        single_line(&svg, &format!("{r} {axis}")),
                        &values,
                    );
                }
            }
        }
    }
    // The final point is the summary's final sigma.
    let svg = figure("sigma_gyro_bias_six_position_vs_baseball_stitch.svg");
    let last = *single_line(&svg, "six_position y").last().unwrap();
    let fin = cals[0]["final_sigma"]["gyro_bias_y"].as_f64().unwrap();
    assert!((svg.y.pixel(fin.log10()) - last.1).abs() <= 1.01);
}

/// Figures 6-9, 6-10: one series per calibration column of each index CSV, log scale.
#[test]
fn index_figures_plot_the_index_csv() {
    let s = summary();
    for m in s["missions"].as_array().unwrap() {
        let st = index_stem(m);
        let table = csv(&run().out.join(format!("index_{st}.csv")));
        let svg = figure(&format!("index_{st}.svg"));
        assert!(svg.y.log, "index_{st}: log scale");
        assert_eq!(svg.lines.len(), table.len() - 1);
        for (name, v) in table.iter().filter(|(k, _)| *k != "time_s") {
            let values: Vec<(f64, f64)> = table["time_s"]
                .iter()
                .zip(v)
                .map(|(t, v)| (*t, *v))
                .collect();
            assert_points(
                &svg,
                &format!("index_{st} {name}"),
                single_line(&svg, name),
                &values,
            );
        }
        // The last point of each run is its summary index.
        for r in m["results"].as_array().unwrap() {
            let name = r["calibration"].as_str().unwrap();
            let last = single_line(&svg, name).last().unwrap();
            assert!((svg.y.pixel(r["index_m2"].as_f64().unwrap()) - last.1).abs() <= 1.01);
        }
    }
}

#[test]
fn flight_figure_plots_flight_csv_with_burnout_and_apogee() {
    let s = summary();
    let m = &s["missions"][0];
    let f = csv(&run().out.join("flight.csv"));
    let svg = figure("flight.svg");
    let values: Vec<(f64, f64)> = f["ground_range_m"]
        .iter()
        .zip(&f["altitude_m"])
        .map(|(r, h)| (r / 1e3, h / 1e3))
        .collect();
    assert_points(&svg, "flight", single_line(&svg, "trajectory"), &values);
    // Apogee at the summary's apogee altitude; burnout at the summary's burnout time.
    let apogee = svg.circles["apogee"][0];
    assert!((svg.y.pixel(m["apogee_m"].as_f64().unwrap() / 1e3) - apogee.1).abs() <= 1.5);
    let tb = m["burnout_time_s"].as_f64().unwrap();
    let i = f["time_s"]
        .iter()
        .position(|t| (t - tb).abs() < 1e-5)
        .unwrap();
    assert_points(&svg, "burnout", &svg.circles["burnout"], &[values[i]]);
    let impact = values.last().unwrap();
    assert!((impact.0 - m["range_m"].as_f64().unwrap() / 1e3).abs() < 1e-3);
}

#[test]
fn slew_figures_plot_the_slew_csv_and_the_platform_axes() {
    let s = summary();
    for c in s["calibrations"].as_array().unwrap() {
        if c["mission"].is_null() {
            continue;
        }
        let st = stem(c);
        let rates = csv(&run().out.join(format!("slew_{st}.csv")));
        let svg = figure(&format!("slew_rate_{st}.svg"));
        assert_eq!(svg.lines.len(), 3);
        for axis in ["x", "y", "z"] {
            let values: Vec<(f64, f64)> = rates["time_s"]
                .iter()
                .zip(&rates[&format!("omega_{axis}_rad_s")])
                .map(|(t, w)| (*t, *w))
                .collect();
            assert_points(
                &svg,
                &format!("slew_rate_{st} {axis}"),
                single_line(&svg, &format!("omega_{axis}")),
                &values,
            );
        }
        // The axes path starts at the site's NED axes: x north, y east, z down.
        let svg = figure(&format!("slew_axes_{st}.svg"));
        assert_eq!(svg.lines.len(), 3);
        for (name, (az, el)) in [
            ("x_P", (0.0, 0.0)),
            ("y_P", (90.0, 0.0)),
            ("z_P", (0.0, -90.0)),
        ] {
            let first = svg.lines[name][0][0];
            assert!((svg.y.pixel(el) - first.1).abs() <= 1.01, "{st} {name}");
            if el == 0.0 {
                assert!((svg.x.pixel(az) - first.0).abs() <= 1.01, "{st} {name}");
            }
        }
    }
}

#[test]
fn budget_figures_are_bars_of_the_summary_budget() {
    let s = summary();
    for m in s["missions"].as_array().unwrap() {
        let st = index_stem(m);
        let svg = figure(&format!("budget_{st}.svg"));
        assert!(svg.y.log);
        let mut results = vec![&m["uncalibrated"]];
        results.extend(m["results"].as_array().unwrap());
        assert_eq!(svg.rects.len(), results.len(), "budget_{st}: series");
        for r in results {
            let name = r["calibration"].as_str().unwrap();
            let dr = r["budget_m2"]["downrange"].as_object().unwrap();
            let cr = r["budget_m2"]["crossrange"].as_object().unwrap();
            let values: Vec<f64> = blocks(&s)
                .iter()
                .map(|b| dr[b].as_f64().unwrap() + cr[b].as_f64().unwrap())
                .filter(|v| *v > 0.0)
                .collect();
            let bars = &svg.rects[name];
            assert_eq!(bars.len(), values.len(), "budget_{st} {name}");
            for (bar, v) in bars.iter().zip(&values) {
                assert!(
                    (svg.y.pixel(*v) - bar.1).abs() <= 1.01,
                    "budget_{st} {name}: top {} vs {v}",
                    bar.1
                );
            }
        }
    }
}

/// The headline figure: one bar per mission and calibration at the summary's index.
#[test]
fn headline_figure_is_bars_of_every_mission_index() {
    let s = summary();
    let svg = figure("summary_index.svg");
    assert!(svg.y.log);
    let mut want: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for m in s["missions"].as_array().unwrap() {
        for r in std::iter::once(&m["uncalibrated"]).chain(m["results"].as_array().unwrap()) {
            want.entry(r["calibration"].as_str().unwrap().to_string())
                .or_default()
                .push(r["index_m2"].as_f64().unwrap());
        }
    }
    assert_eq!(svg.rects.len(), want.len());
    for (name, values) in &want {
        let bars = &svg.rects[name];
        assert_eq!(bars.len(), values.len(), "{name}");
        for (bar, v) in bars.iter().zip(values) {
            assert!(
                (svg.y.pixel(*v) - bar.1).abs() <= 1.01,
                "{name}: {} vs {v}",
                bar.1
            );
        }
    }
}

#[test]
fn spectrum_figure_plots_the_normalized_spectrum() {
    let s = summary();
    let svg = figure("observability.svg");
    let cals = s["calibrations"].as_array().unwrap();
    assert_eq!(svg.lines.len(), cals.len());
    for c in cals {
        let spectrum = c["observability"]["normalized_spectrum"]
            .as_array()
            .unwrap();
        let hidden = spectrum
            .iter()
            .filter(|v| v.as_f64().unwrap() < 1e-12)
            .count();
        let named = svg.lines.keys().find(|n| n.starts_with(&stem(c))).unwrap();
        assert_eq!(
            hidden > 0,
            named.contains(&format!("({hidden} of {} μ", spectrum.len())),
            "{named}"
        );
        let values: Vec<(f64, f64)> = c["observability"]["normalized_spectrum"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
            .map(|(k, v)| ((k + 1) as f64, v.as_f64().unwrap()))
            .filter(|(_, v)| *v >= 1e-12)
            .collect();
        assert_points(&svg, &stem(c), single_line(&svg, &stem(c)), &values);
    }
}

fn report() -> scraper::Html {
    scraper::Html::parse_document(&fs::read_to_string(run().out.join("report.html")).unwrap())
}

fn sel(s: &str) -> scraper::Selector {
    scraper::Selector::parse(s).unwrap()
}

#[test]
fn report_is_self_contained() {
    let html = report();
    assert!(html.errors.is_empty(), "parse errors: {:?}", html.errors);
    for tag in [
        "script", "link", "img", "iframe", "object", "embed", "image", "use",
    ] {
        assert_eq!(html.select(&sel(tag)).count(), 0, "<{tag}> in report");
    }
    for e in html.select(&sel("*")) {
        for (a, v) in e.value().attrs() {
            assert!(a != "src", "src attribute on <{}>", e.value().name());
            if a == "href" || a.ends_with(":href") {
                assert!(v.starts_with('#'), "non-local link {v}");
            }
        }
    }
    let text = fs::read_to_string(run().out.join("report.html")).unwrap();
    assert!(!text.contains("url("), "a url() in the report");
    assert!(!text.contains("@import"));
    assert!(!text.contains("@font-face"));
}

#[test]
fn report_holds_every_figure_and_table() {
    let html = report();
    let figures: BTreeMap<String, scraper::ElementRef> = html
        .select(&sel("figure[data-figure]"))
        .map(|f| (f.value().attr("data-figure").unwrap().to_string(), f))
        .collect();
    let dir = run().out.join("figures");
    let files: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|f| f.ends_with(".svg"))
        .collect();
    assert_eq!(figures.len(), files.len());
    for f in &files {
        let fig = figures
            .get(f)
            .unwrap_or_else(|| panic!("figure {f} not in report"));
        // The inline SVG is the file's: same series, same points.
        let file_svg = parse_svg(&dir.join(f));
        let inline: Vec<String> = fig
            .select(&sel("polyline.series"))
            .map(|p| p.value().attr("points").unwrap().to_string())
            .collect();
        let file_points: Vec<String> = file_svg
            .lines
            .values()
            .flatten()
            .map(|l| l.iter().map(|(x, y)| format!("{x},{y} ")).collect())
            .collect();
        let mut a = inline.clone();
        let mut b = file_points.clone();
        a.sort();
        b.sort();
        assert_eq!(a, b, "{f}: inline series differ from the file");
    }

    let s = summary();
    let tables: BTreeMap<String, scraper::ElementRef> = html
        .select(&sel("table[data-table]"))
        .map(|t| (t.value().attr("data-table").unwrap().to_string(), t))
        .collect();
    let cals = s["calibrations"].as_array().unwrap();
    let mut want = vec![
        "scenario".to_string(),
        "calibrations".into(),
        "final-sigma".into(),
        "final-sigma-display".into(),
        "log10-improvement".into(),
        "flight".into(),
    ];
    want.extend(cals.iter().map(|c| format!("observability-{}", stem(c))));
    for m in s["missions"].as_array().unwrap() {
        let st = index_stem(m);
        for k in ["miss", "budget", "index"] {
            want.push(format!("{k}-index_{st}"));
        }
    }
    for w in &want {
        assert!(tables.contains_key(w), "table {w} missing");
    }
    assert_eq!(tables.len(), want.len());
    // The final-sigma table holds the summary's values.
    let rows: Vec<Vec<String>> = tables["final-sigma"]
        .select(&sel("tbody tr"))
        .map(|r| {
            r.select(&sel("th, td"))
                .map(|c| c.text().collect())
                .collect()
        })
        .collect();
    let inst = cals[0]["final_sigma"].as_object().unwrap();
    assert_eq!(
        rows.len(),
        cals[0]["log10_improvement"].as_object().unwrap().len()
    );
    for r in &rows {
        for (k, c) in cals.iter().enumerate() {
            let v: f64 = r[3 + k].parse().unwrap();
            let want = c["final_sigma"][&r[0]].as_f64().unwrap();
            assert!((v / want - 1.0).abs() < 1e-4, "{} {}", r[0], stem(c));
        }
        assert!(inst.contains_key(&r[0]));
    }
}

/// Every table is named once (a table emitted inside a loop over the figures would repeat its
/// name), and the default study has exactly its expected tables: six reference tables, one
/// observability table per calibration, and per mission the miss, budget and index tables.
/// The index tables' caption says which rows they hold.
#[test]
fn report_names_each_table_once() {
    let html = report();
    let s = summary();
    let names: Vec<String> = html
        .select(&sel("table[data-table]"))
        .map(|t| t.value().attr("data-table").unwrap().to_string())
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for n in &names {
        assert!(seen.insert(n.as_str()), "table {n} appears more than once");
    }
    let (cals, missions) = (
        s["calibrations"].as_array().unwrap().len(),
        s["missions"].as_array().unwrap().len(),
    );
    assert!(cals > 0 && missions > 0);
    assert_eq!(names.len(), 6 + cals + 3 * missions, "{names:?}");
    for m in s["missions"].as_array().unwrap() {
        let caption: String = html
            .select(&sel(&format!(
                "table[data-table=\"index-index_{}\"] caption",
                index_stem(m)
            )))
            .next()
            .unwrap()
            .text()
            .collect();
        assert!(
            caption.contains("every 5 s, and the final time"),
            "{caption}"
        );
    }
}

/// The explanations are computed from the results: the winner of each mission, the blocks
/// a calibration does not observe, its unobservable combinations.
#[test]
fn report_explains_the_results() {
    let html = report();
    let text: String = html.root_element().text().collect();
    let s = summary();
    for m in s["missions"].as_array().unwrap() {
        let best = m["results"]
            .as_array()
            .unwrap()
            .iter()
            .min_by(|a, b| {
                a["index_m2"]
                    .as_f64()
                    .unwrap()
                    .total_cmp(&b["index_m2"].as_f64().unwrap())
            })
            .unwrap();
        let sentence = format!(
            "{} wins the {} mission with the {} covector",
            best["calibration"].as_str().unwrap(),
            m["name"].as_str().unwrap(),
            m["covector"].as_str().unwrap()
        );
        assert!(text.contains(&sentence), "missing: {sentence}");
    }
    // Six-position: ω = 0, so the gyro scale factor is not observed; listed as such.
    let six = &s["calibrations"][0];
    let para = html
        .select(&sel("p"))
        .map(|p| p.text().collect::<String>())
        .find(|p| p.starts_with("six_position"))
        .unwrap();
    let not = para.split("does not observe").nth(1).unwrap();
    assert!(not.contains("gyro_scale_factor"), "{para}");
    // Every unobservable combination is listed.
    for u in six["observability"]["unobservable"].as_array().unwrap() {
        for t in u["terms"].as_array().unwrap() {
            assert!(text.contains(t[0].as_str().unwrap()));
        }
    }
    assert!(text.contains(&format!(
        "{} combination(s) stay unobservable",
        six["observability"]["unobservable"]
            .as_array()
            .unwrap()
            .len()
    )));
}

/// A copy of the study's data files (summary.json and the CSVs), without report or figures.
fn copy_of_data_files() -> tempfile::TempDir {
    let copy = tempfile::tempdir().unwrap();
    for e in fs::read_dir(&run().out).unwrap() {
        let p = e.unwrap().path();
        if p.is_file() && p.file_name().unwrap() != "report.html" {
            fs::copy(&p, copy.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    copy
}

/// `slewcal report DIR` on a copy of the data files alone writes the same report and figures.
#[test]
fn report_command_reproduces_the_study_report() {
    let copy = copy_of_data_files();
    Command::cargo_bin("slewcal")
        .unwrap()
        .arg("report")
        .arg(copy.path())
        .assert()
        .success();
    let a = fs::read(run().out.join("report.html")).unwrap();
    let b = fs::read(copy.path().join("report.html")).unwrap();
    assert!(a == b, "report.html differs");
    for e in fs::read_dir(run().out.join("figures")).unwrap() {
        let p = e.unwrap().path();
        let q = copy.path().join("figures").join(p.file_name().unwrap());
        assert!(
            fs::read(&p).unwrap() == fs::read(&q).unwrap(),
            "{} differs",
            p.display()
        );
    }
    // A directory without a study is bad input.
    let empty = tempfile::tempdir().unwrap();
    Command::cargo_bin("slewcal")
        .unwrap()
        .arg("report")
        .arg(empty.path())
        .assert()
        .code(2)
        .stderr(predicates::str::contains("summary.json"));
}

/// Files that do not fit together are bad input naming the file and what is wrong, not a
/// panic or an empty figure.
#[test]
fn report_command_rejects_inconsistent_files() {
    let reject = |dir: &Path, needle: &str| {
        Command::cargo_bin("slewcal")
            .unwrap()
            .arg("report")
            .arg(dir)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(needle));
    };
    // A state missing from a calibration's final 1σ.
    let copy = copy_of_data_files();
    let mut v = summary();
    let state = v["states"][12].as_str().unwrap().to_string();
    v["calibrations"][1]["final_sigma"]
        .as_object_mut()
        .unwrap()
        .remove(&state);
    fs::write(copy.path().join("summary.json"), v.to_string()).unwrap();
    reject(copy.path(), "final_sigma");
    // A budget without one block.
    let copy = copy_of_data_files();
    let mut v = summary();
    v["missions"][0]["results"][2]["budget_m2"]["crossrange"]
        .as_object_mut()
        .unwrap()
        .remove("gyro_bias");
    fs::write(copy.path().join("summary.json"), v.to_string()).unwrap();
    reject(copy.path(), "budget");
    // An invalid scenario inside summary.json.
    let copy = copy_of_data_files();
    let mut v = summary();
    v["scenario"]["calibration"]["step_s"] = serde_json::json!(-1.0);
    fs::write(copy.path().join("summary.json"), v.to_string()).unwrap();
    reject(copy.path(), "scenario");
    // A sigma file whose columns are not the states.
    let copy = copy_of_data_files();
    let p = copy.path().join("sigma_six_position.csv");
    let text = fs::read_to_string(&p)
        .unwrap()
        .replacen("gyro_misalignment_x", "gyro_x", 1);
    fs::write(&p, text).unwrap();
    reject(copy.path(), "sigma_six_position.csv");
}

/// Not a terminal: no progress bar on stderr; with `--json` only the summary on stdout.
#[test]
fn progress_stays_off_stderr_when_not_a_terminal() {
    assert_eq!(run().stderr, "");
    let dir = tempfile::tempdir().unwrap();
    let o = Command::cargo_bin("slewcal")
        .unwrap()
        .args(["--quiet", "study", "--json", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stderr.is_empty());
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v, summary());
}

/// The index tables end with the CSV's last row; the scenario table left-aligns its values;
/// every table sits in a box that scrolls sideways; the summary opens the report with the
/// headline figure and the first mission's index figure.
#[test]
fn report_reads_top_down_and_tables_fit() {
    let html = report();
    let s = summary();
    for m in s["missions"].as_array().unwrap() {
        let st = index_stem(m);
        let t_end = *csv(&run().out.join(format!("index_{st}.csv")))["time_s"]
            .last()
            .unwrap();
        let table = html
            .select(&sel(&format!("table[data-table=\"index-index_{st}\"]")))
            .next()
            .unwrap();
        let last: String = table
            .select(&sel("tbody tr:last-child th"))
            .next()
            .unwrap()
            .text()
            .collect();
        assert_eq!(last, format!("{t_end:.2}"), "index_{st}: last row");
    }
    let text: String = html.root_element().text().collect();
    assert!(!text.contains("(es)"), "a do(es) construction");
    for t in html.select(&sel("table[data-table]")) {
        let parent = scraper::ElementRef::wrap(t.parent().unwrap()).unwrap();
        assert_eq!(parent.value().attr("class"), Some("scroll"));
    }
    let scenario = html
        .select(&sel("table[data-table=\"scenario\"]"))
        .next()
        .unwrap();
    assert!(scenario.value().attr("class").unwrap().contains("kv"));
    // The summary comes first and holds the headline and index figures.
    let first = html.select(&sel("body > section")).next().unwrap();
    assert_eq!(first.value().attr("id"), Some("summary"));
    let opening: Vec<&str> = first
        .select(&sel("figure[data-figure]"))
        .map(|f| f.value().attr("data-figure").unwrap())
        .collect();
    let m0 = &s["missions"][0];
    assert_eq!(
        opening,
        [
            "summary_index.svg".to_string(),
            format!("index_{}.svg", index_stem(m0))
        ]
    );
}
