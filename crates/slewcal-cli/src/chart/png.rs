//! A [`Chart`] as PNG: drawn on plotters' bitmap backend (RGB, the SVG's layout, text in the
//! embedded font, laid out on its baseline by [`super::glyphs`]) and encoded with the `png`
//! crate.

use super::draw::{draw_any, FONT, HEIGHT, WIDTH};
use super::glyphs::GlyphBackend;
use super::Chart;
use plotters::prelude::{BitMapBackend, IntoDrawingArea};

thread_local! {
    /// Each drawing thread's RGB canvas, reused from chart to chart: a fresh 1.4 MB buffer per
    /// chart cost a page fault per 4 kB page, about a tenth of the PNG path's time.
    static CANVAS: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Draw a chart as PNG bytes.
pub(super) fn render(chart: &Chart) -> Vec<u8> {
    CANVAS.with_borrow_mut(|rgb| {
        rgb.clear();
        rgb.resize((WIDTH * HEIGHT * 3) as usize, 0);
        encode(chart, rgb)
    })
}

/// Draw `chart` on `rgb` (zeroed, WIDTH × HEIGHT × 3) and encode it.
fn encode(chart: &Chart, rgb: &mut [u8]) -> Vec<u8> {
    let backend = GlyphBackend {
        inner: BitMapBackend::with_buffer(rgb, (WIDTH, HEIGHT)),
        font: ab_glyph::FontRef::try_from_slice(FONT).expect("the embedded font parses"),
    };
    draw_any(backend.into_drawing_area(), chart, false);
    // The default study's PNGs are 60–300 kB.
    let mut out = Vec::with_capacity(256 << 10);
    {
        let mut enc = png::Encoder::new(&mut out, WIDTH, HEIGHT);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // The fast deflate (fdeflate): most of the default compression's encoding time saved
        // for a somewhat larger file. Every row Paeth-filtered: on these charts as small as
        // the adaptive choice per row (3.6 % larger on the default study's figures) at about
        // two thirds of its encoding time; the pixels are the same.
        enc.set_compression(png::Compression::Fast);
        enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        enc.set_filter(png::FilterType::Paeth);
        let mut w = enc.write_header().expect("writes into memory");
        w.write_image_data(rgb).expect("writes into memory");
    }
    out
}
