//! The HTML of slewcal's reports: one self-contained page (inline CSS, no script, no external
//! font or image) with headings, paragraphs, lists, named tables (`data-table`, which the
//! tests and readers find) and figures (inline SVG). No physics.

use crate::figures::Figure;
use crate::study_files::FIGURES_DIR;

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A header cell's text, escaped, with a line-break opportunity after every underscore (the
/// calibration names are long `snake_case`).
fn esc_header(s: &str) -> String {
    esc(s).replace('_', "_<wbr>")
}

/// How a table is laid out.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// Numbers in columns: right-aligned, compact.
    Numbers,
    /// Quantity and value: values left-aligned and wrapped.
    KeyValue,
}

/// One HTML table with a name (`data-table`) the tests and readers can find.
pub(super) struct Html {
    pub(super) out: String,
    /// Tables written so far.
    pub(super) tables: usize,
}

impl Html {
    /// A page titled `title`, its head (the style) written and `title` its first heading.
    pub(super) fn page(title: &str) -> Self {
        let mut h = Html {
            out: String::new(),
            tables: 0,
        };
        h.out.push_str(&format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
            esc(title)
        ));
        h.h(1, "top", title);
        h
    }

    /// The page, closed.
    pub(super) fn finish(mut self) -> String {
        self.out.push_str("</body>\n</html>\n");
        self.out
    }

    /// A table of numbers (in a box that scrolls sideways should it be wider than the page).
    pub(super) fn table(
        &mut self,
        name: &str,
        caption: &str,
        header: &[String],
        rows: &[Vec<String>],
    ) {
        self.table_as(Layout::Numbers, name, caption, header, rows);
    }

    /// A table of quantities and their values.
    pub(super) fn kv_table(
        &mut self,
        name: &str,
        caption: &str,
        header: &[String],
        rows: &[Vec<String>],
    ) {
        self.table_as(Layout::KeyValue, name, caption, header, rows);
    }

    fn table_as(
        &mut self,
        layout: Layout,
        name: &str,
        caption: &str,
        header: &[String],
        rows: &[Vec<String>],
    ) {
        self.tables += 1;
        let class = match layout {
            Layout::Numbers => "data",
            Layout::KeyValue => "data kv",
        };
        self.out.push_str(&format!(
            "<div class=\"scroll\">\n<table class=\"{class}\" data-table=\"{}\">\n<caption>{}</caption>\n<thead><tr>",
            esc(name),
            esc(caption)
        ));
        for h in header {
            self.out.push_str(&format!("<th>{}</th>", esc_header(h)));
        }
        self.out.push_str("</tr></thead>\n<tbody>\n");
        for r in rows {
            self.out.push_str("<tr>");
            for (i, c) in r.iter().enumerate() {
                if i == 0 {
                    self.out
                        .push_str(&format!("<th scope=\"row\">{}</th>", esc(c)));
                } else {
                    self.out.push_str(&format!("<td>{}</td>", esc(c)));
                }
            }
            self.out.push_str("</tr>\n");
        }
        self.out.push_str("</tbody>\n</table>\n</div>\n");
    }

    pub(super) fn figure(&mut self, f: &Figure) {
        self.out.push_str(&format!(
            "<figure data-figure=\"{}\">\n{}<figcaption><b>{}</b>. {} <code>{FIGURES_DIR}/{}</code></figcaption>\n</figure>\n",
            esc(&f.file),
            f.svg,
            esc(&f.title),
            esc(&f.caption),
            esc(&f.file)
        ));
    }

    pub(super) fn p(&mut self, text: &str) {
        self.out.push_str(&format!("<p>{}</p>\n", esc(text)));
    }

    pub(super) fn h(&mut self, level: u8, id: &str, text: &str) {
        self.out.push_str(&format!(
            "<h{level} id=\"{}\">{}</h{level}>\n",
            esc(id),
            esc(text)
        ));
    }

    pub(super) fn list(&mut self, items: &[String]) {
        self.out.push_str("<ul>\n");
        for i in items {
            self.out.push_str(&format!("<li>{}</li>\n", esc(i)));
        }
        self.out.push_str("</ul>\n");
    }
}

/// A number as the reports print it.
pub(super) fn g(v: f64) -> String {
    format!("{v:.4e}")
}

const STYLE: &str =
    "body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em;color:#222}\
table.data{border-collapse:collapse;margin:0.8em 0;font-size:0.8em}\
table.data td,table.data th{border:1px solid #bbb;padding:2px 5px;text-align:right;white-space:nowrap}\
table.data th[scope=row]{text-align:left}table.data thead th{text-align:center;white-space:normal;vertical-align:bottom}\
table.kv td{text-align:left;white-space:normal;overflow-wrap:anywhere}table.kv th[scope=row]{white-space:normal}\
caption{text-align:left;font-weight:bold;padding:4px 0;white-space:normal}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto}figcaption{font-size:0.85em}\
.scroll{overflow-x:auto;max-width:100%}\
.pair{display:flex;flex-wrap:wrap;gap:1em}.pair figure{flex:1 1 480px;min-width:0;margin:0}\
.summary{border-bottom:1px solid #bbb;padding-bottom:0.5em}";
