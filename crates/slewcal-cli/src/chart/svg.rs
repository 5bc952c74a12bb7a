//! A [`Chart`] as SVG text with its read-back metadata: the `<g class="axes">` element after
//! the opening `<svg>` tag, and `class="series" data-series="NAME"` on every polyline, rect and
//! circle of a series (where [`super::draw`] put marker texts around it).

use super::draw::{draw_any, BEGIN, END, HEIGHT, WIDTH};
use super::Chart;
use plotters::prelude::{IntoDrawingArea, SVGBackend};

/// Draw a chart as SVG.
pub(super) fn render(chart: &Chart) -> String {
    let mut svg = String::new();
    let corners = draw_any(
        SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area(),
        chart,
        true,
    );
    let ((px0, py0), (px1, py1)) = corners;
    let axes = format!(
        "<g class=\"axes\" data-x-scale=\"{}\" data-x-range=\"{:e} {:e}\" data-x-pixels=\"{px0} {px1}\" \
         data-y-scale=\"{}\" data-y-range=\"{:e} {:e}\" data-y-pixels=\"{py0} {py1}\"/>\n",
        chart.x.scale.as_str(),
        chart.x.range.0,
        chart.x.range.1,
        chart.y.scale.as_str(),
        chart.y.range.0,
        chart.y.range.1,
    );
    tag_series(&svg, &axes)
}

/// Replace the begin/end marker texts by `class`/`data-series` attributes on every polyline,
/// rect and circle between them, and insert `axes` after the opening `<svg>` tag.
fn tag_series(svg: &str, axes: &str) -> String {
    let mut out = String::with_capacity(svg.len() + 4096);
    let mut current: Option<String> = None;
    let mut rest = svg;
    let open_end = rest.find(">\n").expect("an svg tag") + 2;
    out.push_str(&rest[..open_end]);
    out.push_str(axes);
    rest = &rest[open_end..];
    while !rest.is_empty() {
        let line_end = rest.find('\n').map(|i| i + 1).unwrap_or(rest.len());
        let line = &rest[..line_end];
        if line.starts_with("<text") {
            let content_end = rest.find("</text>\n").map(|i| i + 8).unwrap_or(rest.len());
            let element = &rest[..content_end];
            if let Some(i) = element.find(BEGIN) {
                let name = &element[i + BEGIN.len()..];
                let name = &name[..name.find("@@").expect("marker end")];
                current = Some(name.to_string());
                rest = &rest[content_end..];
                continue;
            }
            if element.contains(END) {
                current = None;
                rest = &rest[content_end..];
                continue;
            }
            out.push_str(element);
            rest = &rest[content_end..];
            continue;
        }
        match &current {
            Some(name) => {
                let mut tagged = false;
                for tag in ["<polyline", "<polygon", "<rect", "<circle"] {
                    if let Some(body) = line.strip_prefix(tag) {
                        out.push_str(tag);
                        out.push_str(&format!(" class=\"series\" data-series=\"{name}\""));
                        out.push_str(body);
                        tagged = true;
                        break;
                    }
                }
                if !tagged {
                    out.push_str(line);
                }
            }
            None => out.push_str(line),
        }
        rest = &rest[line_end..];
    }
    out
}
