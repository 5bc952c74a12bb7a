//! A [`Chart`] drawn with plotters on any backend: the page size, the palette, the embedded
//! font, the title, the mesh with its tick labels, the series and the legend. For the SVG the
//! series are bracketed by marker texts that [`super::svg`] turns into attributes.

use super::{tick_label, Chart, Legend, Scale, Series};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(super) const WIDTH: u32 = 860;
pub(super) const HEIGHT: u32 = 540;

/// The text that opens a series (followed by its name and `@@`) and the one that closes it.
pub(super) const BEGIN: &str = "@@series-begin ";
pub(super) const END: &str = "@@series-end@@";

/// Distinguishable line colours (the "tab10" palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of fraction `f` (0 low, 1 high) of a heat map's range: a ramp through
/// viridis's dark blue, teal, green and yellow.
pub(super) fn ramp(f: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let k = STOPS
        .windows(2)
        .position(|w| f <= w[1].0)
        .unwrap_or(STOPS.len() - 2);
    let ((a, ca), (b, cb)) = (STOPS[k], STOPS[k + 1]);
    let t = (f - a) / (b - a);
    let c = |i: usize| (ca[i] + t * (cb[i] - ca[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Where `v` lies in `range` on `scale`, as a fraction.
fn fraction(v: f64, range: (f64, f64), scale: Scale) -> f64 {
    let (a, b, x) = match scale {
        Scale::Linear => (range.0, range.1, v),
        Scale::Log => (range.0.log10(), range.1.log10(), v.log10()),
    };
    if b > a {
        (x - a) / (b - a)
    } else {
        0.5
    }
}

/// The embedded font (DejaVu Sans, subset; `assets/LICENSE-DejaVu.txt`): plotters lays out all
/// text with it, and the PNGs draw it. SVG text names only the generic `sans-serif` family.
pub(super) static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded font parses"));
    });
}

/// The backend pixels of the (x, y) range's lower and upper corners.
pub(super) type Corners = ((i32, i32), (i32, i32));

impl Legend {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            Legend::LowerMiddle => SeriesLabelPosition::LowerMiddle,
        }
    }
}

/// The largest font size up to `size` (and not below 9) at which `text` fits the page's width
/// with a margin on each side.
fn fitted_size(text: &str, size: u32) -> u32 {
    let room = WIDTH.saturating_sub(2 * 16);
    (9..=size)
        .rev()
        .find(|&s| {
            ("sans-serif", s)
                .into_font()
                .box_size(text)
                .map_or(true, |(w, _)| w <= room)
        })
        .unwrap_or(9)
}

/// Draw a chart on any backend; with `markers`, series are bracketed by marker texts (SVG).
pub(super) fn draw_any<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    chart: &Chart,
    markers: bool,
) -> Corners {
    register_font();
    let (x, y) = (chart.x.range, chart.y.range);
    match (chart.x.scale, chart.y.scale) {
        (Scale::Linear, Scale::Linear) => draw(root, chart, x.0..x.1, y.0..y.1, markers),
        (Scale::Linear, Scale::Log) => draw(root, chart, x.0..x.1, (y.0..y.1).log_scale(), markers),
        (Scale::Log, Scale::Linear) => draw(root, chart, (x.0..x.1).log_scale(), y.0..y.1, markers),
        (Scale::Log, Scale::Log) => draw(
            root,
            chart,
            (x.0..x.1).log_scale(),
            (y.0..y.1).log_scale(),
            markers,
        ),
    }
}

fn draw<DB, XS, YS, X, Y>(
    root: DrawingArea<DB, Shift>,
    chart: &Chart,
    x: XS,
    y: YS,
    markers: bool,
) -> Corners
where
    DB: DrawingBackend,
    XS: AsRangedCoord<CoordDescType = X, Value = f64>,
    YS: AsRangedCoord<CoordDescType = Y, Value = f64>,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let corners;
    {
        root.fill(&WHITE).expect("draws into memory");
        let area = root
            .titled(&chart.title, ("sans-serif", fitted_size(&chart.title, 19)))
            .expect("draws into memory");
        let mut ctx = ChartBuilder::on(&area)
            .caption(
                &chart.subtitle,
                ("sans-serif", fitted_size(&chart.subtitle, 13)),
            )
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(78)
            .build_cartesian_2d(x, y)
            .expect("draws into memory");
        let xs = chart.x.scale;
        let ys = chart.y.scale;
        let cats = chart.x_categories.clone();
        let x_fmt = move |v: &f64| match &cats {
            Some(c) => {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < c.len() {
                    c[k as usize].clone()
                } else {
                    String::new()
                }
            }
            None => tick_label(*v, xs),
        };
        let y_fmt = move |v: &f64| tick_label(*v, ys);
        let mut mesh = ctx.configure_mesh();
        mesh.x_desc(&chart.x.label)
            .y_desc(&chart.y.label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .axis_desc_style(("sans-serif", 15))
            .label_style(("sans-serif", 12));
        if let Some(c) = &chart.x_categories {
            mesh.x_labels(c.len() + 1).disable_x_mesh();
        }
        mesh.draw().expect("draws into memory");
        let (x0, x1) = chart.x.range;
        let (y0, y1) = chart.y.range;
        corners = (ctx.backend_coord(&(x0, y0)), ctx.backend_coord(&(x1, y1)));
        let marker_at = (x0, y0);
        for (k, s) in chart.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let marker = |text: String| {
                Text::new(text, marker_at, ("sans-serif", 1).into_font().color(&BLACK))
            };
            if markers {
                ctx.plotting_area()
                    .draw(&marker(format!("{BEGIN}{}@@", s.name())))
                    .expect("draws into memory");
            }
            match s {
                Series::Line { name, segments } => {
                    let mut first = true;
                    for seg in segments {
                        let drawn = ctx
                            .draw_series(LineSeries::new(
                                seg.iter().copied(),
                                color.stroke_width(2),
                            ))
                            .expect("draws into memory");
                        if first {
                            drawn.label(name.as_str()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2))
                            });
                            first = false;
                        }
                    }
                }
                Series::Points { name, points } => {
                    ctx.draw_series(points.iter().map(|&p| Circle::new(p, 6, color.filled())))
                        .expect("draws into memory")
                        .label(name.as_str())
                        .legend(move |(x, y)| Circle::new((x + 11, y), 5, color.filled()));
                }
                Series::Cells {
                    name,
                    cells,
                    range,
                    scale,
                } => {
                    let (range, scale) = (*range, *scale);
                    ctx.draw_series(cells.iter().map(|c| {
                        Rectangle::new(
                            [(c.x.0, c.y.0), (c.x.1, c.y.1)],
                            ramp(fraction(c.value, range, scale)).filled(),
                        )
                    }))
                    .expect("draws into memory")
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], ramp(0.5).filled())
                    });
                }
                Series::Bars { name, bars, width } => {
                    let w = *width;
                    ctx.draw_series(bars.iter().map(|&(bx, by)| {
                        Rectangle::new([(bx - w / 2.0, y0), (bx + w / 2.0, by)], color.filled())
                    }))
                    .expect("draws into memory")
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.filled())
                    });
                }
                Series::Band { points, color, .. } => {
                    let tint = PALETTE[color % PALETTE.len()].mix(0.15);
                    let outline: Vec<(f64, f64)> = points
                        .iter()
                        .map(|p| (p.0, p.1))
                        .chain(points.iter().rev().map(|p| (p.0, p.2)))
                        .collect();
                    ctx.draw_series(std::iter::once(Polygon::new(outline, tint.filled())))
                        .expect("draws into memory");
                }
                Series::Fit { points, color, .. } => {
                    let c = PALETTE[color % PALETTE.len()];
                    ctx.draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(1)))
                        .expect("draws into memory");
                }
            }
            if markers {
                ctx.plotting_area()
                    .draw(&marker(END.to_string()))
                    .expect("draws into memory");
            }
        }
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .position(chart.legend.position())
            .draw()
            .expect("draws into memory");
        root.present().expect("draws into memory");
    }
    corners
}
