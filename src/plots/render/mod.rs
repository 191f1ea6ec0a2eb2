//! The one renderer: any [`Figure`] to a PNG at 300 dpi (drawn at twice the
//! size and averaged down, its resolution in the pHYs chunk) and to an SVG
//! of the same pixel size, both from one drawing routine over plotters'
//! backends; and the caption beside them. Legends sit in a column beside
//! each panel, never over the data; lines are split where they turn back
//! so that no join is drawn beyond the data.

mod chart;
mod glyphs;
mod heat;
mod legend;
mod lines;
mod panel;
mod raster;
mod text;
mod three_d;

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{Figure, TITLE_CM};
use super::style::{self, Rgb, pt_to_px};
use super::{BOLD, FAMILY, PlotError, draw_error, register_font};
use panel::draw_panel;
use text::wrap;

pub use lines::line_pieces;
pub use raster::{Canvases, PIXELS_PER_METRE, save_png};

/// Supersampling of the PNG: drawn this many times larger, averaged down.
const SUPERSAMPLE: u32 = 2;

/// A plotters font size per em (plotters-svg writes font-size = size /
/// 1.24, and draws glyphs of that em).
pub const PLOTTERS_EM: f64 = 1.24;

/// A drawing's result: plotters' errors as text.
type Result<T> = std::result::Result<T, String>;

/// The plotters colour of `c`.
fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Sizes at the scale being drawn (1 for SVG, [`SUPERSAMPLE`] for PNG).
#[derive(Clone, Copy)]
struct Scale(f64);

impl Scale {
    /// `pt` points in pixels.
    fn pt(self, pt: f64) -> f64 {
        pt_to_px(pt) * self.0
    }

    /// `pt` points in whole pixels (at least 1).
    fn px(self, pt: f64) -> u32 {
        self.pt(pt).round().max(1.0) as u32
    }

    /// A font whose em is `pt` points (plotters' size is 1.24 em: its SVG
    /// font-size and its glyphs' em are the size over [`PLOTTERS_EM`]).
    fn font(self, pt: f64) -> FontDesc<'static> {
        (FAMILY, self.pt(pt) * PLOTTERS_EM).into_font()
    }

    /// The bold face at `pt` points.
    fn bold(self, pt: f64) -> FontDesc<'static> {
        (BOLD, self.pt(pt) * PLOTTERS_EM).into_font()
    }
}

/// Writes `figure` into `dir` as `<name>.png` (300 dpi), `<name>.svg` and
/// `<name>.caption.txt`, atomically; returns the three paths.
pub fn write_figure(
    figure: &Figure,
    dir: &Path,
    canvases: &Canvases,
) -> std::result::Result<Vec<PathBuf>, PlotError> {
    register_font()?;
    let png = dir.join(format!("{}.png", figure.name));
    let svg = dir.join(format!("{}.svg", figure.name));
    let caption = dir.join(format!("{}.caption.txt", figure.name));
    // The PNG and the SVG drawn in parallel (a figure's two halves can go
    // to two threads when it is the last one drawn).
    let (drawn_png, drawn_svg) = rayon::join(
        || write_png(figure, &png, canvases),
        || write_svg(figure, &svg),
    );
    drawn_png?;
    drawn_svg?;
    write_text(
        &caption,
        &format!(
            "{}\n\n{}\n\nPrint width: {}, 300 dpi.\n",
            figure.title,
            figure.caption,
            figure.width.name()
        ),
    )?;
    Ok(vec![png, svg, caption])
}

/// Writes `figure` as the PNG `png`: drawn at twice the size, averaged
/// down.
fn write_png(
    figure: &Figure,
    png: &Path,
    canvases: &Canvases,
) -> std::result::Result<(), PlotError> {
    let (width, height) = figure.pixels();
    let (w2, h2) = (width * SUPERSAMPLE, height * SUPERSAMPLE);
    // Of any contents: the drawing fills it white first.
    let mut pixels = canvases.take(w2 as usize * h2 as usize * 3);
    {
        let root = glyphs::GlyphCache::new(BitMapBackend::with_buffer(&mut pixels, (w2, h2)))
            .into_drawing_area();
        draw(&root, figure, Scale(SUPERSAMPLE as f64)).map_err(draw_error(png))?;
        root.present().map_err(|e| draw_error(png)(e.to_string()))?;
    }
    let small = raster::downsample(&pixels, (w2, h2), SUPERSAMPLE, canvases);
    canvases.give(pixels);
    let saved = save_png(png, &small, (width, height));
    canvases.give(small);
    saved
}

/// Writes `figure` as the SVG `svg`, at the print size.
fn write_svg(figure: &Figure, svg: &Path) -> std::result::Result<(), PlotError> {
    let (width, height) = figure.pixels();
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        draw(&root, figure, Scale(1.0)).map_err(draw_error(svg))?;
        root.present().map_err(|e| draw_error(svg)(e.to_string()))?;
    }
    write_text(svg, &text)
}

/// Writes `text` to `path`, atomically.
fn write_text(path: &Path, text: &str) -> std::result::Result<(), PlotError> {
    crate::folder::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map(|_| ())
        .map_err(|e| draw_error(path)(format!("{e}; {}", crate::folder::advice(&e))))
}

/// Draws `figure` on `root`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (width, _) = root.dim_in_pixel();
    let line_height = (style::cm_to_px(TITLE_CM) * s.0).round() as u32;
    let lines = figure.title_lines();
    let (top, mut body) = root.split_vertically(line_height * lines as u32);
    let font = s.font(style::TITLE_PT);
    let mut wrapped = wrap(&top, &figure.title, &font, (width as f64 * 0.96) as u32);
    if wrapped.len() > lines {
        // Never drawn past its room: the rest is in the caption file.
        wrapped.truncate(lines);
        if let Some(last) = wrapped.last_mut() {
            last.push('…');
        }
    }
    for (k, line) in wrapped.into_iter().enumerate() {
        top.draw(&Text::new(
            line,
            (
                (width / 2) as i32,
                (line_height as f64 * (k as f64 + 0.5)) as i32,
            ),
            font.color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
    }
    for row in &figure.rows {
        let height = (style::cm_to_px(row.height) * s.0).round() as u32;
        let (area, rest) = body.split_vertically(height);
        body = rest;
        let weights: Vec<f64> = if row.weights.len() == row.panels.len() {
            row.weights.clone()
        } else {
            vec![1.0; row.panels.len()]
        };
        let total: f64 = weights.iter().sum();
        let (row_width, _) = area.dim_in_pixel();
        let mut breaks = Vec::new();
        let mut acc = 0.0;
        for w in &weights[..weights.len().saturating_sub(1)] {
            acc += w;
            breaks.push((acc / total * row_width as f64).round() as i32);
        }
        let cells = area.split_by_breakpoints(breaks, Vec::<i32>::new());
        for (panel, cell) in row.panels.iter().zip(cells.iter()) {
            if !panel.is_blank() {
                draw_panel(cell, panel, s)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::fit::fit_figure;

    fn path(points: usize, scale: f64) -> Vec<[f64; 3]> {
        (0..points)
            .map(|n| {
                let t = n as f64 / points as f64;
                [scale * t, (6.0 * t).sin(), scale * t * t]
            })
            .collect()
    }

    /// A canvas handed on from another figure holds that figure's pixels:
    /// the PNG drawn on it equals the PNG drawn on a fresh one.
    #[test]
    fn regression_a_reused_canvas_draws_the_png_of_a_fresh_one() {
        let (first, second) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let mut other = fit_figure("other", &path(40, 30.0), &path(40, 20.0));
        other.name = "other".into();
        let mut figure = fit_figure("figure", &path(60, -10.0), &path(60, 5.0));
        figure.name = "figure".into();
        let shared = Canvases::default();
        write_figure(&other, first.path(), &shared).unwrap();
        let pooled = shared.pooled();
        write_figure(&figure, first.path(), &shared).unwrap();
        write_figure(&figure, second.path(), &Canvases::default()).unwrap();
        // The second figure took the first one's canvas and downsampled
        // pixels back from the pool (none was added).
        assert_eq!((pooled, shared.pooled()), (2, 2));
        let png = |dir: &tempfile::TempDir| std::fs::read(dir.path().join("figure.png")).unwrap();
        assert_eq!(png(&first), png(&second));
    }

    /// A whole figure (titles, ticks, rotated axis labels, a legend) on
    /// the glyph cache is, pixel for pixel, the figure plotters draws.
    #[test]
    fn a_figure_on_the_glyph_cache_is_the_figure_plotters_draws() {
        register_font().unwrap();
        let figure = fit_figure("a fit: AVA 0.05 μ", &path(60, -10.0), &path(60, 5.0));
        let (width, height) = figure.pixels();
        let size = (width * SUPERSAMPLE, height * SUPERSAMPLE);
        let len = size.0 as usize * size.1 as usize * 3;
        let (mut cached, mut plain) = (vec![0u8; len], vec![0u8; len]);
        {
            let root = glyphs::GlyphCache::new(BitMapBackend::with_buffer(&mut cached, size))
                .into_drawing_area();
            draw(&root, &figure, Scale(SUPERSAMPLE as f64)).unwrap();
            root.present().unwrap();
        }
        {
            let root = BitMapBackend::with_buffer(&mut plain, size).into_drawing_area();
            draw(&root, &figure, Scale(SUPERSAMPLE as f64)).unwrap();
            root.present().unwrap();
        }
        assert!(cached == plain, "the canvases differ");
    }

    #[test]
    fn canvases_hand_out_the_smallest_buffer_that_holds_the_length() {
        let canvases = Canvases::default();
        canvases.give(vec![1; 10]);
        canvases.give(vec![2; 100]);
        canvases.give(vec![3; 1000]);
        let taken = canvases.take(50);
        assert_eq!((taken.len(), taken[0]), (50, 2));
        // None holds 5000: the largest, grown.
        let grown = canvases.take(5000);
        assert_eq!((grown.len(), grown[0], grown[4999]), (5000, 3, 0));
        assert_eq!(canvases.take(5).len(), 5);
        assert_eq!(canvases.take(7), vec![0; 7]);
    }
}
