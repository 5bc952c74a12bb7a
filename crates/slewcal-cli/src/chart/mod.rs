//! The chart layer: a [`Chart`] (title, subtitle, two [`Axis`] specs, a list of [`Series`],
//! where the legend goes) drawn with plotters as SVG ([`Chart::svg`]) and PNG
//! ([`Chart::png`]). It knows nothing of calibrations, missions or study files: what to plot
//! is the figure catalogue's business ([`crate::figures`]).
//!
//! It owns: the axis ranges ([`nice_range`], [`data_ranges`]) and tick labels, the palette,
//! the page size, the embedded font and the plotters drawing ([`draw`]), the SVG's read-back
//! metadata ([`svg`]) and the PNG encoding ([`png`]).
//!
//! Every SVG says how to read it back: each plotted quantity is one `<polyline>` (or one set of
//! `<rect>` bars / `<circle>` markers, or one `<polygon>` band) carrying `class="series" data-series="NAME"`, and one
//! `<g class="axes">` element gives each axis's value range, the pixels those values map to and
//! whether the axis is `linear` or `log` (base 10). Text is plain SVG `<text>` in the generic
//! `sans-serif` family, so the SVGs render with whatever fonts the viewer has; the PNGs draw
//! the same charts on plotters' bitmap backend with the embedded DejaVu Sans subset.

mod draw;
mod glyphs;
mod png;
mod svg;

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    Log,
}

impl Scale {
    /// The name the SVG's `<g class="axes">` element gives the scale.
    fn as_str(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// An axis: label with unit, value range and scale.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub range: (f64, f64),
    pub scale: Scale,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>, range: (f64, f64)) -> Axis {
        Axis {
            label: label.into(),
            range,
            scale: Scale::Linear,
        }
    }

    /// A log10 axis.
    pub fn log(label: impl Into<String>, range: (f64, f64)) -> Axis {
        Axis {
            label: label.into(),
            range,
            scale: Scale::Log,
        }
    }
}

/// A plotted quantity.
#[derive(Debug, Clone, PartialEq)]
pub enum Series {
    /// A line, drawn as one polyline per segment (a segment break where the data wraps).
    Line {
        name: String,
        segments: Vec<Vec<(f64, f64)>>,
    },
    /// Marked points (circles), with a legend entry.
    Points {
        name: String,
        points: Vec<(f64, f64)>,
    },
    /// Bars from the bottom of the y axis to each value, centred on x with the given width.
    Bars {
        name: String,
        bars: Vec<(f64, f64)>,
        width: f64,
    },
    /// A shaded band between a lower and an upper value at each x, `(x, lower, upper)` (a
    /// confidence interval), drawn as one `<polygon>` in a light tint of the colour of series
    /// number `color`, without a legend entry.
    Band {
        name: String,
        points: Vec<(f64, f64, f64)>,
        color: usize,
    },
    /// A thin line in the colour of series number `color` (a fit beside its data), without a
    /// legend entry.
    Fit {
        name: String,
        points: Vec<(f64, f64)>,
        color: usize,
    },
    /// A heat map: rectangles `[x0, x1] × [y0, y1]`, each filled by where its value lies in
    /// `range` (on `scale`), from dark blue (low) through green to yellow (high).
    Cells {
        name: String,
        cells: Vec<Cell>,
        range: (f64, f64),
        scale: Scale,
    },
}

/// One rectangle of a heat map and its value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub value: f64,
}

impl Series {
    /// A line of one segment through `points`.
    pub fn line(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Series {
        Series::Line {
            name: name.into(),
            segments: vec![points.into_iter().collect()],
        }
    }

    pub fn name(&self) -> &str {
        match self {
            Series::Line { name, .. }
            | Series::Points { name, .. }
            | Series::Bars { name, .. }
            | Series::Band { name, .. }
            | Series::Fit { name, .. }
            | Series::Cells { name, .. } => name,
        }
    }

    /// Every (x, y) the series plots: line vertices, marked points, bar tops or a band's
    /// lower and upper values.
    pub fn points(&self) -> Vec<(f64, f64)> {
        match self {
            Series::Line { segments, .. } => segments.iter().flatten().copied().collect(),
            Series::Points { points, .. } | Series::Fit { points, .. } => points.clone(),
            Series::Bars { bars, .. } => bars.clone(),
            Series::Band { points, .. } => points
                .iter()
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .collect(),
            Series::Cells { cells, .. } => cells
                .iter()
                .flat_map(|c| [(c.x.0, c.y.0), (c.x.1, c.y.1)])
                .collect(),
        }
    }
}

/// Where the legend goes (where the data leave room).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    UpperRight,
    LowerLeft,
    LowerMiddle,
}

/// Everything one chart needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub subtitle: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    /// Tick labels of a categorical x axis: label `k` at x = k.
    pub x_categories: Option<Vec<String>>,
    pub legend: Legend,
}

impl Chart {
    /// The chart as SVG, with the read-back metadata of the module doc.
    pub fn svg(&self) -> String {
        svg::render(self)
    }

    /// The chart as PNG (RGB, the same layout as the SVG, text in the embedded font).
    pub fn png(&self) -> Vec<u8> {
        png::render(self)
    }
}

/// The range `[lo, hi]` of finite values, widened a little (linear) or to whole decades (log,
/// positive values only); `(0, 1)` or `(1, 10)` when there is nothing to plot.
pub fn nice_range(values: impl IntoIterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() && (scale == Scale::Linear || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    match scale {
        Scale::Linear => {
            if lo > hi {
                return (0.0, 1.0);
            }
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            if lo > hi {
                return (1.0, 10.0);
            }
            let a = lo.log10().floor();
            let mut b = hi.log10().ceil();
            if b <= a {
                b = a + 1.0;
            }
            (10f64.powf(a), 10f64.powf(b))
        }
    }
}

/// The y values of every point of `series`.
pub fn y_values(series: &[Series]) -> impl Iterator<Item = f64> + '_ {
    series.iter().flat_map(|s| s.points()).map(|p| p.1)
}

/// Ranges for the points of `series`: x from the smallest to the largest value (padded only
/// when that is empty or a single value), y by [`nice_range`] on `y_scale`.
pub fn data_ranges(series: &[Series], y_scale: Scale) -> ((f64, f64), (f64, f64)) {
    let x = series.iter().flat_map(|s| s.points()).map(|p| p.0);
    let (x0, x1) = {
        let (lo, hi) = x.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if lo < hi {
            (lo, hi)
        } else {
            nice_range([lo, hi], Scale::Linear)
        }
    };
    ((x0, x1), nice_range(y_values(series), y_scale))
}

/// Where value `v` of an axis lands in pixels, given the pixels `p0`, `p1` of the ends of its
/// range (what the `<g class="axes">` element states), before rounding.
#[cfg(test)]
pub fn to_pixel(axis: &Axis, p0: f64, p1: f64, v: f64) -> f64 {
    let (a, b) = axis.range;
    let f = match axis.scale {
        Scale::Linear => (v - a) / (b - a),
        Scale::Log => (v.log10() - a.log10()) / (b.log10() - a.log10()),
    };
    p0 + f * (p1 - p0)
}

/// The label of a tick at `v`.
fn tick_label(v: f64, scale: Scale) -> String {
    match scale {
        Scale::Log => {
            // Ticks come from powf: print the decade, or three significant digits.
            let e = v.log10();
            if (e - e.round()).abs() < 1e-6 {
                format!("1e{}", e.round() as i64)
            } else {
                let s = format!("{v:.2e}");
                let (m, x) = s.split_once('e').unwrap_or((&s, "0"));
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{x}")
            }
        }
        Scale::Linear => {
            let s = format!("{v:.4}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            if s == "-0" {
                "0".into()
            } else {
                s.to_string()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_range_is_whole_decades_and_linear_range_is_padded() {
        assert_eq!(
            nice_range([3e2, 4e5, 0.0, f64::NAN], Scale::Log),
            (1e2, 1e6)
        );
        assert_eq!(nice_range([10.0], Scale::Log), (10.0, 100.0));
        let (a, b) = nice_range([0.0, 10.0], Scale::Linear);
        assert!((a + 0.5).abs() < 1e-12 && (b - 10.5).abs() < 1e-12);
        assert_eq!(nice_range([], Scale::Linear), (0.0, 1.0));
    }

    #[test]
    fn log_ticks_print_decades_and_short_mantissas() {
        assert_eq!(tick_label(9.99999999996e9, Scale::Log), "1e10");
        assert_eq!(tick_label(1e-8, Scale::Log), "1e-8");
        assert_eq!(tick_label(0.9999999999, Scale::Log), "1e0");
        assert_eq!(tick_label(2.0000001e3, Scale::Log), "2e3");
        assert_eq!(tick_label(2.5e-3, Scale::Log), "2.5e-3");
        assert_eq!(tick_label(-0.00001, Scale::Linear), "0");
        assert_eq!(tick_label(2.5, Scale::Linear), "2.5");
    }

    #[test]
    fn pixel_mapping_is_linear_in_value_or_in_log10() {
        let lin = Axis::linear("", (0.0, 10.0));
        assert_eq!(to_pixel(&lin, 100.0, 600.0, 5.0), 350.0);
        let log = Axis::log("", (1.0, 1e4));
        assert!((to_pixel(&log, 500.0, 100.0, 100.0) - 300.0).abs() < 1e-9);
    }

    /// The axes element states where the range corners land, and the series points sit at the
    /// mapped pixels (within rounding).
    #[test]
    fn rendered_points_follow_the_stated_axis_mapping() {
        let chart = Chart {
            title: "t".into(),
            subtitle: "s".into(),
            x: Axis::linear("x", (0.0, 4.0)),
            y: Axis::log("y", (1.0, 1e4)),
            series: vec![Series::Line {
                name: "a".into(),
                segments: vec![vec![(0.0, 1.0), (1.0, 10.0), (3.0, 5e3)]],
            }],
            x_categories: None,
            legend: Legend::UpperRight,
        };
        let svg = chart.svg();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let axes = doc
            .descendants()
            .find(|n| n.attribute("class") == Some("axes"))
            .unwrap();
        let pixels = |name: &str| -> Vec<f64> {
            axes.attribute(name)
                .unwrap()
                .split(' ')
                .map(|v| v.parse().unwrap())
                .collect()
        };
        let (px, py) = (pixels("data-x-pixels"), pixels("data-y-pixels"));
        let line = doc
            .descendants()
            .find(|n| n.attribute("data-series") == Some("a"))
            .unwrap();
        let pts: Vec<(f64, f64)> = line
            .attribute("points")
            .unwrap()
            .split_whitespace()
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        assert_eq!(pts.len(), 3);
        for ((x, y), (qx, qy)) in [(0.0, 1.0), (1.0, 10.0), (3.0, 5e3)].iter().zip(&pts) {
            assert!((to_pixel(&chart.x, px[0], px[1], *x) - qx).abs() <= 1.0);
            assert!((to_pixel(&chart.y, py[0], py[1], *y) - qy).abs() <= 1.0);
        }
        assert!(!svg.contains("@@series"));
    }
}
