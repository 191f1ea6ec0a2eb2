//! The PNG canvas's text with each glyph rasterised once per figure.
//! plotters rasterises a glyph's outline every time the glyph is drawn,
//! and a figure draws the same few dozen characters at a few sizes over
//! and over (ticks, legends, labels);
//! [`GlyphCache`] wraps the bitmap backend and keeps each (face, size,
//! character)'s coverage, drawn where and as plotters' own text drawing
//! draws it: the same pixels (a test compares whole canvases with `==`).

use std::collections::HashMap;
use std::rc::Rc;
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScaleFont, ScaleFont};
use plotters::prelude::BitMapBackend;
use plotters::style::{FontFamily, FontStyle};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

use super::super::{BOLD, FAMILY, FONT, FONT_BOLD};

/// One glyph at one size: its covered pixels (relative to its left edge
/// and the text's top, plotters' offsets), the uncovered ones left out
/// (plotters draws them with alpha 0, which changes nothing).
struct Glyph {
    pixels: Vec<(i32, i32, f32)>,
}

/// The faces the figures use: the embedded DejaVu Sans and its bold face,
/// parsed once.
fn faces() -> Option<&'static [FontRef<'static>; 2]> {
    static FACES: OnceLock<Option<[FontRef<'static>; 2]>> = OnceLock::new();
    FACES
        .get_or_init(|| {
            Some([
                FontRef::try_from_slice(FONT).ok()?,
                FontRef::try_from_slice(FONT_BOLD).ok()?,
            ])
        })
        .as_ref()
}

/// The face of a text style among [`faces`], if it is one of them (as
/// plotters registers them: each family in its normal style).
fn face_of(family: FontFamily<'_>, style: FontStyle) -> Option<usize> {
    if !matches!(style, FontStyle::Normal) {
        return None;
    }
    match family.as_str() {
        name if name == FAMILY => Some(0),
        name if name == BOLD => Some(1),
        _ => None,
    }
}

/// A bitmap backend whose text is drawn from glyphs rasterised once; every
/// other drawing operation is the bitmap backend's own.
pub(super) struct GlyphCache<'a> {
    inner: BitMapBackend<'a>,
    /// Per (face, size's bits, character): the glyph, None when it has no
    /// outline (a space).
    glyphs: HashMap<(usize, u64, char), Option<Rc<Glyph>>>,
}

impl<'a> GlyphCache<'a> {
    /// `inner`, its text drawn from cached glyphs.
    pub(super) fn new(inner: BitMapBackend<'a>) -> Self {
        Self {
            inner,
            glyphs: HashMap::new(),
        }
    }

    /// Character `c` of face `face` at `size` (plotters' size), rasterised
    /// at the origin as plotters' ab_glyph text does.
    fn glyph(
        &mut self,
        face: usize,
        size: f64,
        c: char,
        font: &PxScaleFont<&FontRef<'static>>,
    ) -> Option<Rc<Glyph>> {
        self.glyphs
            .entry((face, size.to_bits(), c))
            .or_insert_with(|| {
                let outline = font.outline_glyph(font.scaled_glyph(c))?;
                let y_shift = ((size as f32) / 2.0 + outline.px_bounds().min.y) as i32;
                let mut pixels = Vec::new();
                outline.draw(|x, y, coverage| {
                    if coverage > 0.0 {
                        pixels.push((x as i32, y as i32 + y_shift, coverage));
                    }
                });
                Some(Rc::new(Glyph { pixels }))
            })
            .clone()
    }
}

impl DrawingBackend for GlyphCache<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        self.inner.estimate_text_size(text, style)
    }

    /// plotters' text drawing (the backend's default `draw_text` over its
    /// ab_glyph font's `draw`), step for step, with each glyph's coverage
    /// from the cache. A face not among [`faces`] is plotters' own.
    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let (Some(face), Some(faces)) = (face_of(style.family(), style.style()), faces()) else {
            return self.inner.draw_text(text, style, pos);
        };
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let transform = style.transform();
        let (w, h) = self.get_size();
        let size = style.size();
        let font = faces[face].as_scaled(size as f32);
        let mut x_shift = 0f32;
        let mut previous = None;
        for c in text.chars() {
            if let Some(p) = previous {
                x_shift += font.kern(font.glyph_id(p), font.glyph_id(c));
            }
            previous = Some(c);
            if let Some(glyph) = self.glyph(face, size, c, &font) {
                let x_shift = x_shift as i32;
                for &(x, y, coverage) in &glyph.pixels {
                    let (x, y) = transform.transform(x + x_shift + dx - min_x, y + dy - min_y);
                    let (x, y) = (pos.0 + x, pos.1 + y);
                    if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                        self.inner
                            .draw_pixel((x, y), color.mix(f64::from(coverage)))?;
                    }
                }
            }
            x_shift += font.h_advance(font.glyph_id(c));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use plotters::coord::Shift;
    use plotters::prelude::*;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    use plotters::style::{FontDesc, FontTransform};

    use super::super::super::register_font;
    use super::*;

    const SIZE: (u32, u32) = (300, 200);

    /// Texts in both faces, at several sizes, anchors and rotations, in
    /// colours with and without alpha, some running off the canvas.
    fn texts<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>) {
        root.fill(&WHITE).unwrap();
        let anchors = [
            Pos::new(HPos::Left, VPos::Top),
            Pos::new(HPos::Center, VPos::Center),
            Pos::new(HPos::Right, VPos::Bottom),
        ];
        let transforms = [
            FontTransform::None,
            FontTransform::Rotate90,
            FontTransform::Rotate180,
            FontTransform::Rotate270,
        ];
        let colours = [
            BLACK.mix(1.0),
            RGBColor(0, 114, 178).mix(0.6),
            RGBColor(213, 94, 0).mix(0.002),
            BLACK.mix(0.0),
        ];
        let mut k = 0;
        for family in [FAMILY, BOLD] {
            for size in [9.0, 14.5, 23.25] {
                for transform in &transforms {
                    let anchor = anchors[k % anchors.len()];
                    let colour = colours[k % colours.len()];
                    let at = ((k * 37 % 340) as i32 - 20, (k * 53 % 240) as i32 - 20);
                    // Bold and italic styles are plotters' own (not cached).
                    let style = [
                        FontStyle::Normal,
                        FontStyle::Normal,
                        FontStyle::Bold,
                        FontStyle::Italic,
                    ][k % 4];
                    let font = FontDesc::new(FontFamily::Name(family), size, style)
                        .transform(transform.clone());
                    let style = font.color(&colour).pos(anchor);
                    let text = [
                        "AVAWAY To 0.05",
                        "μ = 0.8 · −3.2e−4 …",
                        "Fig. 3D (j) w",
                        "ffi ☃ \u{10FFFF}\t%",
                    ][k % 4];
                    root.draw(&Text::new(text, at, style)).unwrap();
                    k += 1;
                }
            }
        }
    }

    /// What a test draws.
    #[derive(Clone, Copy)]
    enum Drawing {
        Texts,
        Thrice,
    }

    /// `drawing` on plotters' bitmap backend, or on the glyph cache over
    /// it: its pixels.
    fn pixels(drawing: Drawing, cached: bool) -> Vec<u8> {
        fn on<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, drawing: Drawing) {
            match drawing {
                Drawing::Texts => texts(&root),
                Drawing::Thrice => thrice(&root),
            }
            root.present().unwrap();
        }
        register_font().unwrap();
        let mut buffer = vec![0u8; 3 * SIZE.0 as usize * SIZE.1 as usize];
        let bitmap = BitMapBackend::with_buffer(&mut buffer, SIZE);
        if cached {
            on(GlyphCache::new(bitmap).into_drawing_area(), drawing);
        } else {
            on(bitmap.into_drawing_area(), drawing);
        }
        buffer
    }

    #[test]
    fn cached_glyphs_draw_the_pixels_plotters_draws() {
        let direct = pixels(Drawing::Texts, false);
        assert!(direct.iter().any(|&b| b < 128), "the texts drew something");
        assert!(
            pixels(Drawing::Texts, true) == direct,
            "the canvases differ"
        );
    }

    /// The same text three times, at three places.
    fn thrice<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>) {
        root.fill(&WHITE).unwrap();
        for at in [(10, 10), (11, 60), (250, 150)] {
            let style = (FAMILY, 17.3).into_font().color(&BLACK);
            root.draw(&Text::new("aaa 111", at, style)).unwrap();
        }
    }

    /// The cache holds each (face, size, character) once: a text drawn
    /// three times rasterises its distinct characters, the space too (as
    /// a glyph without outline), and nothing more.
    #[test]
    fn each_glyph_is_rasterised_once() {
        register_font().unwrap();
        let mut buffer = vec![0u8; 3 * SIZE.0 as usize * SIZE.1 as usize];
        let mut cache = GlyphCache::new(BitMapBackend::with_buffer(&mut buffer, SIZE));
        let style = TextStyle::from((FAMILY, 17.3).into_font()).color(&BLACK);
        for at in [(10, 10), (11, 60), (250, 150)] {
            cache.draw_text("aaa 111", &style, at).unwrap();
        }
        let outlined = cache.glyphs.values().filter(|g| g.is_some()).count();
        assert_eq!((cache.glyphs.len(), outlined), (3, 2));
    }

    /// A glyph drawn again comes from the cache: the same text at three
    /// places draws what plotters draws.
    #[test]
    fn a_glyph_drawn_again_is_the_one_plotters_draws() {
        assert!(pixels(Drawing::Thrice, true) == pixels(Drawing::Thrice, false));
    }
}
