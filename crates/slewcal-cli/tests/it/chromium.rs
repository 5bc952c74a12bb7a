//! report.html rendered headless in Chromium: at 1280 px no element reaches past the page's
//! width (so nothing overflows sideways, tables included), and every figure of `figures/` is
//! in the page and drawn with a size; at 700 px every value of the scenario table is on the
//! page. The report needs no script: the test appends one to a copy that writes what it
//! measured into the DOM, which `--dump-dom` prints.
//!
//! Chromium is `chromium` (or `chromium-browser`) on PATH, or `$SLEWCAL_CHROMIUM`. Without it
//! the test prints a note and passes, unless `SLEWCAL_REQUIRE_CHROMIUM=1` (as `.ci/run` sets),
//! when it fails saying so.

use assert_cmd::Command;
use serde_json::Value;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SLEWCAL_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).find_map(|d| {
        ["chromium", "chromium-browser"]
            .iter()
            .map(|n| d.join(n))
            .find(|p| p.is_file())
    })
}

/// What the appended script measures.
const PROBE: &str = r#"<script>
(function () {
  var d = document.documentElement, vw = d.clientWidth, out = {
    scrollWidth: d.scrollWidth, clientWidth: vw, figures: [], wide: [], scenarioHidden: 0 };
  document.querySelectorAll('figure[data-figure]').forEach(function (f) {
    var s = f.querySelector('svg'), r = s ? s.getBoundingClientRect() : null;
    out.figures.push({ file: f.getAttribute('data-figure'),
      drawn: !!r && r.width > 100 && r.height > 50 });
  });
  document.querySelectorAll('body *').forEach(function (e) {
    var r = e.getBoundingClientRect();
    if (r.right > vw + 0.5 && out.wide.length < 20)
      out.wide.push(e.tagName + ' ' + (e.getAttribute('data-table') || e.className || '')
        + ' right ' + Math.round(r.right));
  });
  document.querySelectorAll('table[data-table=scenario] td').forEach(function (td) {
    var r = td.getBoundingClientRect();
    if (r.left < 0 || r.right > vw + 0.5 || r.width < 1) out.scenarioHidden++;
  });
  var p = document.createElement('pre');
  p.id = 'probe';
  p.textContent = JSON.stringify(out);
  document.body.appendChild(p);
})();
</script>"#;

/// Render `html` (a file in `dir`, where its copy goes) at `width` px and return what the
/// probe measured.
fn measure(chromium: &Path, dir: &Path, html: &Path, width: u32) -> Value {
    let page = dir.join(format!("probe-{width}.html"));
    let mut text = fs::read_to_string(html).unwrap();
    text.push_str(PROBE);
    fs::write(&page, text).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let o = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--window-size={width},2000"))
        .arg(format!("file://{}", page.display()))
        // Chromium is killed after 120 s; its status then is not success.
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", chromium.display()));
    assert!(
        o.status.success(),
        "Chromium failed or did not finish within 120 s ({}): {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let dom = String::from_utf8(o.stdout).expect("Chromium's DOM dump is UTF-8");
    let start = dom
        .find("<pre id=\"probe\">")
        .unwrap_or_else(|| panic!("no probe output in Chromium's DOM dump:\n{dom:.2000}"))
        + "<pre id=\"probe\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let json = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    serde_json::from_str(&json).unwrap()
}

#[test]
fn report_fits_1280_px_and_shows_every_figure_in_chromium() {
    let Some(chromium) = chromium() else {
        assert!(
            std::env::var("SLEWCAL_REQUIRE_CHROMIUM").as_deref() != Ok("1"),
            "SLEWCAL_REQUIRE_CHROMIUM=1 but no chromium on PATH (apt-get install chromium, or \
             set SLEWCAL_CHROMIUM)"
        );
        eprintln!("skipped: no chromium on PATH (set SLEWCAL_REQUIRE_CHROMIUM=1 to require it)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    Command::cargo_bin("slewcal")
        .unwrap()
        .args(["--quiet", "study", "--out"])
        .arg(&out)
        .assert()
        .success();
    let html = out.join("report.html");
    let svgs: Vec<String> = fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|f| f.ends_with(".svg"))
        .collect();

    let m = measure(&chromium, dir.path(), &html, 1280);
    let client = m["clientWidth"].as_f64().unwrap();
    assert!(client > 1000.0 && client <= 1280.0, "{m}");
    assert!(
        m["scrollWidth"].as_f64().unwrap() <= client,
        "the page scrolls sideways at 1280 px: {m}"
    );
    assert_eq!(
        m["wide"].as_array().unwrap().len(),
        0,
        "elements past the page's width at 1280 px: {}",
        m["wide"]
    );
    let figures = m["figures"].as_array().unwrap();
    let mut shown: Vec<String> = figures
        .iter()
        .map(|f| f["file"].as_str().unwrap().to_string())
        .collect();
    for f in figures {
        assert!(f["drawn"].as_bool().unwrap(), "figure not drawn: {f}");
    }
    shown.sort();
    shown.dedup();
    let mut want = svgs.clone();
    want.sort();
    assert_eq!(
        shown, want,
        "the figures in the page are the files of figures/"
    );

    // A narrow window: the scenario table's values stay on the page.
    let m = measure(&chromium, dir.path(), &html, 700);
    assert_eq!(
        m["scenarioHidden"], 0,
        "scenario values off the page at 700 px"
    );
}
