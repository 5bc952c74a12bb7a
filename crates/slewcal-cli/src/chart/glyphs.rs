//! The PNG's text: a drawing backend that passes everything to plotters' [`BitMapBackend`]
//! except text, which it lays out on the font's baseline with `ab_glyph` and draws with
//! anti-aliased coverage. Plotters' own ab_glyph text placed each glyph by the top of its
//! pixel box, rounded toward zero, so a small glyph such as `.` or `,` stood up to 2 px above
//! the baseline of the digits beside it and read as a mid-dot. Each glyph at each position
//! within its text is rasterized once per thread and its coverage reused.

use plotters::prelude::{BitMapBackend, DrawingBackend};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

use ab_glyph::{point, Font, FontRef, Glyph, ScaleFont};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// A rasterized glyph: the top-left corner of its pixel box (relative to its text's origin)
/// and its covered pixels within the box, with their coverage in (0, 1], in the order the
/// outline yields them.
struct Coverage {
    x0: i32,
    y0: i32,
    pixels: Vec<(i32, i32, f32)>,
}

/// Which rasterization a glyph is: the font's data (address, length), the glyph id, and the
/// bits of its scale and of its position within its text.
type GlyphKey = (usize, usize, u16, [u32; 4]);

thread_local! {
    /// The glyphs this thread rasterized. A text's glyph positions start at 0 in every text,
    /// so a label drawn again (tick values, axis names, legends, in this figure or another)
    /// reuses the same coverage; keys are exact bit patterns, so a hit is the same
    /// rasterization.
    static RASTERIZED: RefCell<HashMap<GlyphKey, Rc<Coverage>>> = RefCell::new(HashMap::new());
}

/// The coverage of glyph `g` of `font`, rasterized once per thread.
fn coverage<F: Font>(font: &F, g: Glyph) -> Rc<Coverage> {
    let data = font.font_data();
    let key = (
        data.as_ptr() as usize,
        data.len(),
        g.id.0,
        [
            g.scale.x.to_bits(),
            g.scale.y.to_bits(),
            g.position.x.to_bits(),
            g.position.y.to_bits(),
        ],
    );
    RASTERIZED.with(|cache| {
        if let Some(c) = cache.borrow().get(&key) {
            return Rc::clone(c);
        }
        let mut c = Coverage {
            x0: 0,
            y0: 0,
            pixels: Vec::new(),
        };
        if let Some(o) = font.outline_glyph(g) {
            let b = o.px_bounds();
            (c.x0, c.y0) = (b.min.x as i32, b.min.y as i32);
            o.draw(|gx, gy, cov| {
                if cov > 0.0 {
                    c.pixels.push((gx as i32, gy as i32, cov.min(1.0)));
                }
            });
        }
        let c = Rc::new(c);
        cache.borrow_mut().insert(key, Rc::clone(&c));
        c
    })
}

/// A [`BitMapBackend`] whose text is drawn on a common baseline.
pub(super) struct GlyphBackend<'a> {
    pub inner: BitMapBackend<'a>,
    pub font: FontRef<'static>,
}

type Error<'a> = DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>;

impl<'a> DrawingBackend for GlyphBackend<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), Error<'a>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), Error<'a>> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), Error<'a>> {
        self.inner.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_rect(a, b, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Error<'a>> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Error<'a>> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), Error<'a>> {
        self.inner.blit_bitmap(pos, (iw, ih), src)
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), Error<'a>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let font = self.font.as_scaled(style.size() as f32);
        // Glyphs on one baseline, at the font's ascent below the text's top.
        let mut glyphs = Vec::with_capacity(text.len());
        let mut x = 0f32;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                x += font.kern(p, id);
            }
            glyphs.push(id.with_scale_and_position(font.scale(), point(x, font.ascent())));
            x += font.h_advance(id);
            prev = Some(id);
        }
        let (width, height) = (x, font.ascent() - font.descent());
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Right => -width,
            HPos::Center => -width / 2.0,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let (dx, dy) = (dx.round() as i32, dy.round() as i32);
        let trans = style.transform();
        for g in glyphs {
            let c = coverage(&self.font, g);
            for &(gx, gy, cov) in &c.pixels {
                let (tx, ty) = trans.transform(c.x0 + dx + gx, c.y0 + dy + gy);
                self.inner.draw_pixel(
                    (pos.0 + tx, pos.1 + ty),
                    BackendColor {
                        alpha: color.alpha * f64::from(cov),
                        rgb: color.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    /// `0.0` drawn in the PNG's text: the point's lowest inked row is the digits' (within the
    /// 1 px of anti-aliasing), not above it.
    #[test]
    fn a_decimal_point_sits_on_the_baseline() {
        let (w, h) = (120u32, 40u32);
        let mut rgb = vec![255u8; (w * h * 3) as usize];
        {
            let root = GlyphBackend {
                inner: BitMapBackend::with_buffer(&mut rgb, (w, h)),
                font: FontRef::try_from_slice(super::super::draw::FONT).unwrap(),
            }
            .into_drawing_area();
            root.draw(&Text::new("0.0", (5, 5), ("sans-serif", 13).into_font()))
                .unwrap();
            root.present().unwrap();
        }
        let ink = |x: u32, y: u32| rgb[((y * w + x) * 3) as usize] < 128;
        // Columns with ink, grouped into glyphs.
        let cols: Vec<u32> = (0..w).filter(|&x| (0..h).any(|y| ink(x, y))).collect();
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for x in cols {
            match groups.last_mut() {
                Some(g) if *g.last().unwrap() + 1 == x => g.push(x),
                _ => groups.push(vec![x]),
            }
        }
        assert_eq!(groups.len(), 3, "three glyphs: {groups:?}");
        let bottom = |g: &[u32]| {
            (0..h)
                .filter(|&y| g.iter().any(|&x| ink(x, y)))
                .max()
                .unwrap()
        };
        let (zero, point) = (bottom(&groups[0]), bottom(&groups[1]));
        assert!(
            zero.abs_diff(point) <= 1,
            "the point ends at row {point}, the zero at {zero}"
        );
    }
}
