//! The one renderer: any [`Figure`] to a PNG at 300 dpi (drawn at twice the
//! size and averaged down, its resolution in the pHYs chunk) and to an SVG
//! of the same pixel size, both from one drawing routine over plotters'
//! backends; and the caption beside them. Legends sit in a column beside
//! each panel, never over the data; lines are split where they turn back
//! so that no join is drawn beyond the data.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{
    Axis, CellMark, Dash, Figure, Flag, HeatMap, Marker, Panel, PanelKind, Series, Shape, TITLE_CM,
};
use super::style::{self, Rgb, pt_to_px};
use super::{BOLD, FAMILY, PlotError, draw_error, register_font};

/// Supersampling of the PNG: drawn this many times larger, averaged down.
const SUPERSAMPLE: u32 = 2;

/// A plotters font size per em (plotters-svg writes font-size = size /
/// 1.24, and draws glyphs of that em).
pub const PLOTTERS_EM: f64 = 1.24;

/// Pixels per metre at 300 dpi (the PNG pHYs chunk).
pub const PIXELS_PER_METRE: u32 = 11_811;

type Result<T> = std::result::Result<T, String>;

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

    fn bold(self, pt: f64) -> FontDesc<'static> {
        (BOLD, self.pt(pt) * PLOTTERS_EM).into_font()
    }
}

/// The pieces a polyline is drawn in (pixel coordinates): points closer
/// than `min_step` to the last kept one are dropped (the last point is
/// kept), and the line is cut wherever it turns by more than 90°, so that
/// a thick line's joins (which plotters mitres) stay within 1.42 line widths
/// of the data. NaN points break the line.
pub fn line_pieces(points: &[(f64, f64)], min_step: f64) -> Vec<Vec<(i32, i32)>> {
    let mut pieces: Vec<Vec<(i32, i32)>> = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    let flush = |current: &mut Vec<(i32, i32)>, pieces: &mut Vec<Vec<(i32, i32)>>| {
        if current.len() >= 2 {
            pieces.push(std::mem::take(current));
        } else {
            current.clear();
        }
    };
    for (k, &p) in points.iter().enumerate() {
        if !(p.0.is_finite() && p.1.is_finite()) {
            flush(&mut current, &mut pieces);
            continue;
        }
        // Whole pixels first, so that the turns tested are the drawn ones.
        let p = (p.0.round() as i32, p.1.round() as i32);
        let last_point = k + 1 == points.len() || !points[k + 1].0.is_finite();
        match current.last() {
            None => current.push(p),
            Some(&q) => {
                let step = (((p.0 - q.0).pow(2) + (p.1 - q.1).pow(2)) as f64).sqrt();
                if step == 0.0 || (step < min_step && !last_point) {
                    continue;
                }
                if current.len() >= 2 {
                    let o = current[current.len() - 2];
                    let dot = (q.0 - o.0) * (p.0 - q.0) + (q.1 - o.1) * (p.1 - q.1);
                    if dot < 0 {
                        flush(&mut current, &mut pieces);
                        current.push(q);
                    }
                }
                current.push(p);
            }
        }
    }
    flush(&mut current, &mut pieces);
    pieces
}

/// Writes `figure` into `dir` as `<name>.png` (300 dpi), `<name>.svg` and
/// `<name>.caption.txt`, atomically; returns the three paths.
pub fn write_figure(figure: &Figure, dir: &Path) -> std::result::Result<Vec<PathBuf>, PlotError> {
    register_font()?;
    let png = dir.join(format!("{}.png", figure.name));
    let svg = dir.join(format!("{}.svg", figure.name));
    let caption = dir.join(format!("{}.caption.txt", figure.name));
    let (width, height) = figure.pixels();
    // PNG: at twice the size, averaged down.
    let (w2, h2) = (width * SUPERSAMPLE, height * SUPERSAMPLE);
    let mut pixels = vec![255u8; w2 as usize * h2 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w2, h2)).into_drawing_area();
        draw(&root, figure, Scale(SUPERSAMPLE as f64)).map_err(draw_error(&png))?;
        root.present()
            .map_err(|e| draw_error(&png)(e.to_string()))?;
    }
    let small = downsample(&pixels, (w2, h2), SUPERSAMPLE);
    save_png(&png, &small, (width, height))?;
    // SVG: the same drawing at the print size.
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (width, height)).into_drawing_area();
        draw(&root, figure, Scale(1.0)).map_err(draw_error(&svg))?;
        root.present()
            .map_err(|e| draw_error(&svg)(e.to_string()))?;
    }
    write_text(&svg, &text)?;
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

fn write_text(path: &Path, text: &str) -> std::result::Result<(), PlotError> {
    crate::folder::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map(|_| ())
        .map_err(|e| draw_error(path)(format!("{e}; {}", crate::folder::advice(&e))))
}

/// Writes RGB `pixels` of `size` to `path` as a PNG with its resolution
/// (300 dpi in pHYs), atomically.
pub fn save_png(
    path: &Path,
    pixels: &[u8],
    size: (u32, u32),
) -> std::result::Result<(), PlotError> {
    crate::folder::write_atomic(path, |writer| {
        let mut encoder = png::Encoder::new(writer, size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_pixel_dims(Some(png::PixelDimensions {
            xppu: PIXELS_PER_METRE,
            yppu: PIXELS_PER_METRE,
            unit: png::Unit::Meter,
        }));
        let mut png = encoder.write_header().map_err(std::io::Error::other)?;
        png.write_image_data(pixels)
            .map_err(std::io::Error::other)?;
        png.finish().map_err(std::io::Error::other)
    })
    .map(|_| ())
    .map_err(|e| draw_error(path)(format!("{e}; {}", crate::folder::advice(&e))))
}

/// Averages `scale` × `scale` blocks of RGB `pixels`.
pub fn downsample(pixels: &[u8], (width, height): (u32, u32), scale: u32) -> Vec<u8> {
    let (w, h) = ((width / scale) as usize, (height / scale) as usize);
    let s = scale as usize;
    let row = width as usize * 3;
    let mut out = vec![0u8; w * h * 3];
    let area = (s * s) as u32;
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let mut total = 0u32;
                for dy in 0..s {
                    let base = (y * s + dy) * row + (x * s) * 3 + c;
                    for dx in 0..s {
                        total += pixels[base + dx * 3] as u32;
                    }
                }
                out[(y * w + x) * 3 + c] = ((total + area / 2) / area) as u8;
            }
        }
    }
    out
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

/// Pixel width of `text` in `font`.
fn text_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &FontDesc,
) -> u32 {
    area.estimate_text_size(text, &TextStyle::from(font.clone()))
        .map_or(0, |(w, _)| w)
}

/// `text` in lines of at most `width` pixels, broken at spaces.
fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: &FontDesc,
    width: u32,
) -> Vec<String> {
    let mut lines = Vec::new();
    for paragraph in text.lines() {
        let mut line = String::new();
        for word in paragraph.split(' ') {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if !line.is_empty() && text_width(area, &candidate, font) > width {
                lines.push(std::mem::take(&mut line));
                line = word.to_string();
            } else {
                line = candidate;
            }
        }
        lines.push(line);
    }
    lines
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = area.dim_in_pixel();
    // The letter and the title on one line above the chart.
    let header = (s.pt(style::LETTER_PT) * 1.5).round() as u32;
    let (head, rest) = area.split_vertically(header);
    let letter_font = s.bold(style::LETTER_PT);
    let mut x = s.pt(2.0) as i32;
    if !panel.letter.is_empty() {
        head.draw(&Text::new(
            panel.letter.clone(),
            (x, (header / 2) as i32),
            letter_font
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
        x += text_width(&head, &panel.letter, &letter_font) as i32 + s.pt(4.0) as i32;
    }
    // A title wider than its panel is set at the smallest print size and,
    // if still too wide, in two lines: never cut, never below 7.2 pt.
    let room = w.saturating_sub(x as u32);
    let mut font = s.font(style::LABEL_PT);
    if text_width(&head, &panel.title, &font) > room {
        font = s.font(style::TEXT_PT);
    }
    let lines = if text_width(&head, &panel.title, &font) > room {
        wrap(&head, &panel.title, &font, room)
    } else {
        vec![panel.title.clone()]
    };
    let step = (s.pt(style::TEXT_PT) * 1.1).round() as i32;
    let top = (header / 2) as i32 - step * (lines.len() as i32 - 1) / 2;
    for (i, line) in lines.into_iter().enumerate() {
        head.draw(&Text::new(
            line,
            (x, top + step * i as i32),
            font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
    }
    // The legend column beside the chart.
    let legend_width = if panel.has_legend() {
        (panel.legend_share * w as f64).round() as u32
    } else {
        0
    };
    if panel.kind == PanelKind::Text {
        let font = s.font(style::TEXT_PT);
        let line = (s.pt(style::TEXT_PT) * 1.35).round() as i32;
        let (x0, mut y) = (s.pt(4.0) as i32, (s.pt(style::TEXT_PT) * 2.0) as i32);
        for text in wrap(&rest, &panel.note, &font, w.saturating_sub(2 * x0 as u32)) {
            rest.draw(&Text::new(
                text,
                (x0, y),
                font.color(&rgb(style::NOTE))
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(err)?;
            y += line;
        }
        return Ok(());
    }
    let (plot, legend) = rest.split_horizontally(w.saturating_sub(legend_width));
    match &panel.kind {
        PanelKind::Chart => draw_chart(&plot, panel, s)?,
        PanelKind::Chart3d { z } => draw_chart3d(&plot, panel, z, s)?,
        PanelKind::Heat(heat) => draw_heat(&plot, panel, heat, s)?,
        PanelKind::Text => {}
    }
    if legend_width > 0 {
        draw_legend(&legend, panel, s)?;
    }
    Ok(())
}

/// Sizes of the label areas: (left, bottom), pixels.
fn label_areas<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    s: Scale,
) -> (u32, u32) {
    let font = s.font(style::TEXT_PT);
    let widest_tick = panel
        .y
        .ticks
        .iter()
        .map(|t| text_width(area, &t.1, &font))
        .max()
        .unwrap_or(0);
    let label = s.pt(style::LABEL_PT) * 1.5;
    let left = widest_tick as f64 + label + s.pt(6.0);
    let bottom = s.pt(style::TEXT_PT) * 1.5 + label + s.pt(4.0);
    (left.round() as u32, bottom.round() as u32)
}

/// The ranges of `panel`'s axes, for equal scales widened around the
/// middle of the one that would be stretched.
fn ranges(panel: &Panel, plot_px: (u32, u32)) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut x, mut y) = (panel.x.mapped_range(), panel.y.mapped_range());
    if let Some(aspect) = panel.aspect
        && plot_px.0 > 0
        && plot_px.1 > 0
        && aspect > 0.0
    {
        // Data units per pixel: y's are x's divided by the stretch.
        let per_x = (x.end - x.start) / plot_px.0 as f64;
        let per_y = (y.end - y.start) / plot_px.1 as f64 * aspect;
        let per = per_x.max(per_y);
        let widen = |r: std::ops::Range<f64>, per: f64, px: u32| {
            let (mid, half) = ((r.start + r.end) / 2.0, per * px as f64 / 2.0);
            (mid - half)..(mid + half)
        };
        x = widen(x, per, plot_px.0);
        y = widen(y, per / aspect, plot_px.1);
    }
    (x, y)
}

fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (left, bottom) = label_areas(area, panel, s);
    let margin = s.px(3.0);
    let flags_band = if panel.flags.is_empty() {
        0
    } else {
        (s.pt(style::TEXT_PT) * 1.6).round() as u32
    };
    let (aw, ah) = area.dim_in_pixel();
    let plot_px = (
        aw.saturating_sub(left + 2 * margin),
        ah.saturating_sub(bottom + 2 * margin + flags_band),
    );
    let (x_range, y_range) = ranges(panel, plot_px);
    let (band, area) = area.split_vertically(flags_band);
    let mut chart = ChartBuilder::on(&area)
        .margin(margin)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(x_range.clone(), y_range.clone())
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .axis_desc_style(s.font(style::LABEL_PT))
        .axis_style(BLACK.stroke_width(s.px(style::THIN_PT)))
        .draw()
        .map_err(err)?;
    let grid = rgb(style::GRID).stroke_width(s.px(style::THIN_PT));
    let tick_font = s.font(style::TEXT_PT);
    let tick_len = s.pt(2.0) as i32;
    for (value, text) in &panel.x.ticks {
        let v = panel.x.map(*value);
        if !(x_range.start..=x_range.end).contains(&v) {
            continue;
        }
        chart
            .draw_series([PathElement::new(
                vec![(v, y_range.start), (v, y_range.end)],
                grid,
            )])
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(v, y_range.start));
        area.draw(&Text::new(
            text.clone(),
            (
                px - area.get_base_pixel().0,
                py - area.get_base_pixel().1 + tick_len + s.pt(1.0) as i32,
            ),
            tick_font
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    for (value, text) in &panel.y.ticks {
        let v = panel.y.map(*value);
        if !(y_range.start..=y_range.end).contains(&v) {
            continue;
        }
        chart
            .draw_series([PathElement::new(
                vec![(x_range.start, v), (x_range.end, v)],
                grid,
            )])
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(x_range.start, v));
        area.draw(&Text::new(
            text.clone(),
            (
                px - area.get_base_pixel().0 - tick_len - s.pt(1.0) as i32,
                py - area.get_base_pixel().1,
            ),
            tick_font
                .color(&BLACK)
                .pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(err)?;
    }
    for marking in &panel.markings {
        let x = panel.x.map(marking.x);
        chart
            .draw_series(DashedLineSeries::new(
                [(x, y_range.start), (x, y_range.end)],
                s.px(3.0),
                s.px(2.0),
                rgb(style::NEUTRAL).stroke_width(s.px(style::THIN_PT)),
            ))
            .map_err(err)?;
        let (px, py) = chart.backend_coord(&(x, y_range.end));
        area.draw(&Text::new(
            marking.text.clone(),
            (
                px - area.get_base_pixel().0 + s.pt(1.5) as i32,
                py - area.get_base_pixel().1 + s.pt(1.0) as i32,
            ),
            s.font(style::TEXT_PT)
                .color(&rgb(style::NOTE))
                .pos(Pos::new(HPos::Left, VPos::Top)),
        ))
        .map_err(err)?;
        if marking.gap {
            // A break mark on the time axis: two short slanted strokes.
            let (bx, by) = chart.backend_coord(&(x, y_range.start));
            let (bx, by) = (bx - area.get_base_pixel().0, by - area.get_base_pixel().1);
            let d = s.pt(2.2) as i32;
            let stroke = BLACK.stroke_width(s.px(style::LINE_PT));
            for offset in [-d / 2, d / 2] {
                area.draw(&PathElement::new(
                    vec![(bx + offset - d / 2, by + d), (bx + offset + d / 2, by - d)],
                    stroke,
                ))
                .map_err(err)?;
            }
        }
    }
    let to_pixel = |p: (f64, f64)| {
        let (x, y) = chart.backend_coord(&(panel.x.map(p.0), panel.y.map(p.1)));
        (x as f64, y as f64)
    };
    for shape in &panel.shapes {
        draw_shape(&chart, shape, panel, s, &to_pixel)?;
    }
    for series in &panel.series {
        let shift = series.dodge * (x_range.end - x_range.start);
        let dodged = |p: (f64, f64)| {
            let (x, y) = chart.backend_coord(&(panel.x.map(p.0) + shift, panel.y.map(p.1)));
            (x as f64, y as f64)
        };
        draw_series(&chart, series, panel, s, &dodged)?;
    }
    if flags_band > 0 {
        draw_flags(&band, &panel.flags, panel, s, |x| {
            chart.backend_coord(&(panel.x.map(x), y_range.end)).0 - area.get_base_pixel().0
        })?;
    }
    Ok(())
}

type Chart2d<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn style_of(colour: Rgb, width: f64, s: Scale) -> ShapeStyle {
    rgb(colour).stroke_width(s.px(width))
}

fn draw_polyline<DB: DrawingBackend>(
    chart: &Chart2d<'_, DB>,
    pixels: &[(f64, f64)],
    dash: Dash,
    style: ShapeStyle,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let area = chart.plotting_area().strip_coord_spec();
    let base = area.get_base_pixel();
    for piece in line_pieces(pixels, s.0 * 0.75) {
        let local: Vec<(i32, i32)> = piece.iter().map(|p| (p.0 - base.0, p.1 - base.1)).collect();
        match dash {
            Dash::Solid => area.draw(&PathElement::new(local, style)).map_err(err)?,
            Dash::Dashed | Dash::Dotted => {
                let (on, off) = if dash == Dash::Dashed {
                    (s.pt(3.2), s.pt(1.8))
                } else {
                    (s.pt(1.0), s.pt(1.4))
                };
                for dash_piece in dashes(&local, on, off) {
                    area.draw(&PathElement::new(dash_piece, style))
                        .map_err(err)?;
                }
            }
            Dash::None => {}
        }
    }
    Ok(())
}

/// The "on" stretches of a dashed polyline: alternating `on` and `off`
/// pixels along its length.
fn dashes(points: &[(i32, i32)], on: f64, off: f64) -> Vec<Vec<(i32, i32)>> {
    let mut out = Vec::new();
    let mut current: Vec<(i32, i32)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in points.windows(2) {
        let (a, b) = (
            (w[0].0 as f64, w[0].1 as f64),
            (w[1].0 as f64, w[1].1 as f64),
        );
        let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let mut done = 0.0;
        while done < length {
            let step = left.min(length - done);
            let t0 = done / length;
            let t1 = (done + step) / length;
            let p0 = (a.0 + (b.0 - a.0) * t0, a.1 + (b.1 - a.1) * t0);
            let p1 = (a.0 + (b.0 - a.0) * t1, a.1 + (b.1 - a.1) * t1);
            if drawing {
                if current.is_empty() {
                    current.push((p0.0.round() as i32, p0.1.round() as i32));
                }
                current.push((p1.0.round() as i32, p1.1.round() as i32));
            }
            done += step;
            left -= step;
            if left <= 1e-9 {
                if drawing && current.len() >= 2 {
                    out.push(std::mem::take(&mut current));
                }
                current.clear();
                drawing = !drawing;
                left = if drawing { on } else { off };
            }
        }
    }
    if drawing && current.len() >= 2 {
        out.push(current);
    }
    out
}

fn draw_series<DB: DrawingBackend>(
    chart: &Chart2d<'_, DB>,
    series: &Series,
    panel: &Panel,
    s: Scale,
    to_pixel: &dyn Fn((f64, f64)) -> (f64, f64),
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let style = style_of(series.colour, series.width, s);
    let inside = |p: &(f64, f64)| {
        p.0.is_finite()
            && p.1.is_finite()
            && (!panel.x.log || p.0 > 0.0)
            && (!panel.y.log || p.1 > 0.0)
    };
    let pixels: Vec<(f64, f64)> = series
        .points
        .iter()
        .map(|p| {
            if inside(p) {
                to_pixel(*p)
            } else {
                (f64::NAN, f64::NAN)
            }
        })
        .collect();
    draw_polyline(chart, &pixels, series.dash, style, s)?;
    let area = chart.plotting_area().strip_coord_spec();
    let base = area.get_base_pixel();
    let local = |p: (f64, f64)| ((p.0.round() as i32) - base.0, (p.1.round() as i32) - base.1);
    let cap = s.pt(2.0) as i32;
    for &(x, low, high) in &series.error_bars {
        if [x, low, high].iter().all(|v| v.is_finite()) {
            let (a, b) = (local(to_pixel((x, low))), local(to_pixel((x, high))));
            let bar = style_of(series.colour, style::LINE_PT, s);
            area.draw(&PathElement::new(vec![a, b], bar)).map_err(err)?;
            for end in [a, b] {
                area.draw(&PathElement::new(
                    vec![(end.0 - cap, end.1), (end.0 + cap, end.1)],
                    bar,
                ))
                .map_err(err)?;
            }
        }
    }
    let colour = rgb(series.colour);
    let radius = s.pt(style::MARKER_PT) as i32;
    let stroke = s.px(style::LINE_PT);
    for p in series.points.iter().filter(|p| inside(p)) {
        let c = local(to_pixel(*p));
        match series.marker {
            Marker::Dot => area.draw(&Circle::new(c, radius, colour.filled())),
            Marker::Ring => {
                area.draw(&Circle::new(c, radius, WHITE.filled()))
                    .map_err(err)?;
                area.draw(&Circle::new(c, radius, colour.stroke_width(stroke)))
            }
            Marker::Cross => area.draw(&Cross::new(c, radius, colour.stroke_width(stroke))),
            Marker::Square => area.draw(&Rectangle::new(
                [(c.0 - radius, c.1 - radius), (c.0 + radius, c.1 + radius)],
                colour.filled(),
            )),
            Marker::Tick => area.draw(&PathElement::new(
                vec![(c.0, c.1 - radius), (c.0, c.1 + radius)],
                colour.stroke_width(stroke),
            )),
            Marker::None => Ok(()),
        }
        .map_err(err)?;
    }
    Ok(())
}

fn draw_shape<DB: DrawingBackend>(
    chart: &Chart2d<'_, DB>,
    shape: &Shape,
    _panel: &Panel,
    s: Scale,
    to_pixel: &dyn Fn((f64, f64)) -> (f64, f64),
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let area = chart.plotting_area().strip_coord_spec();
    let base = area.get_base_pixel();
    match shape {
        Shape::Outline {
            role: _,
            points,
            colour,
            dash,
            width,
            fill,
        } => {
            let pixels: Vec<(f64, f64)> = points.iter().map(|p| to_pixel(*p)).collect();
            if let Some(f) = fill {
                let poly: Vec<(i32, i32)> = pixels
                    .iter()
                    .map(|p| ((p.0.round() as i32) - base.0, (p.1.round() as i32) - base.1))
                    .collect();
                area.draw(&Polygon::new(poly, rgb(*f).filled()))
                    .map_err(err)?;
            }
            draw_polyline(chart, &pixels, *dash, style_of(*colour, *width, s), s)?;
        }
        Shape::Arrow {
            at,
            direction,
            colour,
        } => {
            let tip = to_pixel(*at);
            let ahead = to_pixel((at.0 + direction.0, at.1 + direction.1));
            let (dx, dy) = (ahead.0 - tip.0, ahead.1 - tip.1);
            let length = (dx * dx + dy * dy).sqrt();
            if length > 0.0 && tip.0.is_finite() {
                let (ux, uy) = (dx / length, dy / length);
                let size = s.pt(3.2);
                let back = (tip.0 - ux * size, tip.1 - uy * size);
                let side = (-uy * size * 0.45, ux * size * 0.45);
                let head = vec![
                    (tip.0 as i32 - base.0, tip.1 as i32 - base.1),
                    (
                        (back.0 + side.0) as i32 - base.0,
                        (back.1 + side.1) as i32 - base.1,
                    ),
                    (
                        (back.0 - side.0) as i32 - base.0,
                        (back.1 - side.1) as i32 - base.1,
                    ),
                ];
                area.draw(&Polygon::new(head, rgb(*colour).filled()))
                    .map_err(err)?;
            }
        }
    }
    Ok(())
}

/// Marks above the data, at their x (never at a y they do not have).
fn draw_flags<DB: DrawingBackend>(
    band: &DrawingArea<DB, Shift>,
    flags: &[Flag],
    _panel: &Panel,
    s: Scale,
    x_of: impl Fn(f64) -> i32,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (_, h) = band.dim_in_pixel();
    for flag in flags {
        band.draw(&Text::new(
            flag.kind.symbol(),
            (x_of(flag.x), (h / 2) as i32),
            s.font(style::LABEL_PT)
                .color(&rgb(flag.colour))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

fn draw_chart3d<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    z: &Axis,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .margin(s.px(4.0))
        .build_cartesian_3d(
            panel.x.range.clone(),
            z.range.clone(),
            panel.y.range.clone(),
        )
        .map_err(err)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.7;
        p.pitch = 0.35;
        p.scale = 0.75;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(s.font(style::TEXT_PT))
        .bold_grid_style(rgb(style::GRID).stroke_width(s.px(style::THIN_PT)))
        .light_grid_style(WHITE.stroke_width(0))
        .axis_panel_style(WHITE.mix(0.0))
        .x_labels(4)
        .y_labels(3)
        .z_labels(4)
        .x_formatter(&|v| super::figure::short_number(*v))
        .y_formatter(&|v| super::figure::short_number(*v))
        .z_formatter(&|v| super::figure::short_number(*v))
        .draw()
        .map_err(err)?;
    for series in &panel.series {
        if series.points3.len() >= 2 && series.dash != Dash::None {
            // Plotters' 3-D axes: (x, vertical, depth); the figure's y is depth.
            let points = series.points3.iter().map(|p| (p[0], p[2], p[1]));
            chart
                .draw_series(LineSeries::new(
                    points,
                    style_of(series.colour, series.width, s),
                ))
                .map_err(err)?;
        }
        let colour = rgb(series.colour);
        let radius = s.pt(style::MARKER_PT) as i32;
        for p in series
            .points3
            .iter()
            .take(if series.marker == Marker::None {
                0
            } else {
                usize::MAX
            })
        {
            let point = (p[0], p[2], p[1]);
            let element = match series.marker {
                Marker::Ring => {
                    Circle::new(point, radius, colour.stroke_width(s.px(style::LINE_PT)))
                }
                _ => Circle::new(point, radius, colour.filled()),
            };
            chart.draw_series([element]).map_err(err)?;
        }
    }
    Ok(())
}

fn draw_heat<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    heat: &HeatMap,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (nx, ny) = (heat.x_labels.len() as f64, heat.y_labels.len() as f64);
    let font = s.font(style::TEXT_PT);
    let widest = heat
        .y_labels
        .iter()
        .map(|t| text_width(area, t, &font))
        .max()
        .unwrap_or(0);
    let label = s.pt(style::LABEL_PT) * 1.4;
    let mut chart = ChartBuilder::on(area)
        .margin(s.px(3.0))
        .x_label_area_size((s.pt(style::TEXT_PT) * 1.4 + label + s.pt(3.0)) as u32)
        .y_label_area_size((widest as f64 + label + s.pt(5.0)) as u32)
        .build_cartesian_2d(0.0..nx, 0.0..ny)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .axis_desc_style(s.font(style::LABEL_PT))
        .axis_style(BLACK.stroke_width(s.px(style::THIN_PT)))
        .draw()
        .map_err(err)?;
    let span = (heat.scale.end - heat.scale.start).max(1e-300);
    for (yi, row) in heat.values.iter().enumerate() {
        for (xi, value) in row.iter().enumerate() {
            let (fill, ink) = match (value, heat.marks[yi][xi]) {
                (Some(v), _) => {
                    let f = (v - heat.scale.start) / span;
                    (style::heat(f), if f > 0.55 { WHITE } else { BLACK })
                }
                (None, Some(CellMark::Diverged)) => ((0, 0, 0), WHITE),
                (None, Some(CellMark::NoneConverged)) => ((200, 200, 200), BLACK),
                (None, None) => ((255, 255, 255), BLACK),
            };
            let (x0, y0) = (xi as f64, yi as f64);
            chart
                .draw_series([Rectangle::new(
                    [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                    rgb(fill).filled(),
                )])
                .map_err(err)?;
            let (cx, cy) = chart.backend_coord(&(x0 + 0.5, y0 + 0.5));
            let base = area.get_base_pixel();
            area.draw(&Text::new(
                heat.text[yi][xi].clone(),
                (cx - base.0, cy - base.1),
                font.color(&ink).pos(Pos::new(HPos::Center, VPos::Center)),
            ))
            .map_err(err)?;
        }
    }
    let base = area.get_base_pixel();
    for (k, text) in heat.x_labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(k as f64 + 0.5, 0.0));
        area.draw(&Text::new(
            text.clone(),
            (px - base.0, py - base.1 + s.pt(2.0) as i32),
            font.color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    for (k, text) in heat.y_labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(0.0, k as f64 + 0.5));
        area.draw(&Text::new(
            text.clone(),
            (px - base.0 - s.pt(2.0) as i32, py - base.1),
            font.color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The legend column: a sample of each labelled series (line style and
/// marker as drawn) and its text; a heat map's colour scale; the flags;
/// then the panel's note, wrapped to the column.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    s: Scale,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (width, _) = area.dim_in_pixel();
    let font = s.font(style::TEXT_PT);
    let line = (s.pt(style::TEXT_PT) * 1.35).round() as i32;
    let mut y = (s.pt(style::TEXT_PT) * 2.0) as i32;
    let x0 = s.pt(3.0) as i32;
    let sample = s.pt(18.0) as i32;
    for series in panel.series.iter().filter(|x| !x.label.is_empty()) {
        let style = style_of(series.colour, series.width, s);
        let stretch = [(x0, y), (x0 + sample, y)];
        match series.dash {
            Dash::Solid => area
                .draw(&PathElement::new(stretch.to_vec(), style))
                .map_err(err)?,
            Dash::Dashed | Dash::Dotted => {
                let (on, off) = if series.dash == Dash::Dashed {
                    (s.pt(3.2), s.pt(1.8))
                } else {
                    (s.pt(1.0), s.pt(1.4))
                };
                for piece in dashes(&stretch, on, off) {
                    area.draw(&PathElement::new(piece, style)).map_err(err)?;
                }
            }
            Dash::None => {}
        }
        let centre = (x0 + sample / 2, y);
        let radius = s.pt(style::MARKER_PT) as i32;
        let colour = rgb(series.colour);
        let stroke = s.px(style::LINE_PT);
        match series.marker {
            Marker::Dot => area.draw(&Circle::new(centre, radius, colour.filled())),
            Marker::Ring => {
                area.draw(&Circle::new(centre, radius, WHITE.filled()))
                    .map_err(err)?;
                area.draw(&Circle::new(centre, radius, colour.stroke_width(stroke)))
            }
            Marker::Cross => area.draw(&Cross::new(centre, radius, colour.stroke_width(stroke))),
            Marker::Square => area.draw(&Rectangle::new(
                [
                    (centre.0 - radius, centre.1 - radius),
                    (centre.0 + radius, centre.1 + radius),
                ],
                colour.filled(),
            )),
            Marker::Tick => area.draw(&PathElement::new(
                vec![(centre.0, centre.1 - radius), (centre.0, centre.1 + radius)],
                colour.stroke_width(stroke),
            )),
            Marker::None => Ok(()),
        }
        .map_err(err)?;
        area.draw(&Text::new(
            series.label.clone(),
            (x0 + sample + s.pt(3.0) as i32, y),
            font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
        y += line;
    }
    let mut kinds: Vec<_> = panel.flags.iter().map(|f| f.kind).collect();
    kinds.dedup();
    for kind in kinds {
        area.draw(&Text::new(
            format!("{} {}", kind.symbol(), kind.name()),
            (x0, y),
            font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
        y += line;
    }
    if let PanelKind::Heat(heat) = &panel.kind {
        // The colour scale: a bar with its ends labelled.
        let bar = (width as f64 * 0.5) as i32;
        let steps = 32;
        for k in 0..steps {
            let c = style::heat(k as f64 / (steps - 1) as f64);
            let xa = x0 + bar * k / steps;
            let xb = x0 + bar * (k + 1) / steps;
            area.draw(&Rectangle::new(
                [(xa, y - line / 3), (xb, y + line / 3)],
                rgb(c).filled(),
            ))
            .map_err(err)?;
        }
        y += line;
        area.draw(&Text::new(
            format!(
                "{:.d$} … {:.d$}",
                heat.scale.start,
                heat.scale.end,
                d = heat.digits
            )
            .replace('-', "−"),
            (x0, y),
            font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
        y += line;
        for text in wrap(
            area,
            &heat.scale_label,
            &font,
            width.saturating_sub(x0 as u32),
        ) {
            area.draw(&Text::new(
                text,
                (x0, y),
                font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(err)?;
            y += line;
        }
        for (fill, text) in [
            ((200, 200, 200), "none converged"),
            ((0, 0, 0), "all diverged"),
        ] {
            let used = heat.marks.iter().flatten().any(|m| {
                matches!(
                    (m, text),
                    (Some(CellMark::NoneConverged), "none converged")
                        | (Some(CellMark::Diverged), "all diverged")
                )
            });
            if used {
                area.draw(&Rectangle::new(
                    [(x0, y - line / 3), (x0 + line, y + line / 3)],
                    rgb(fill).filled(),
                ))
                .map_err(err)?;
                area.draw(&Text::new(
                    text,
                    (x0 + line + s.pt(3.0) as i32, y),
                    font.color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(err)?;
                y += line;
            }
        }
    }
    let note_font = s.font(style::TEXT_PT).color(&rgb(style::NOTE));
    y += line / 3;
    for text in wrap(
        area,
        &panel.note,
        &s.font(style::TEXT_PT),
        width.saturating_sub(x0 as u32 + s.px(2.0)),
    ) {
        area.draw(&Text::new(
            text,
            (x0, y),
            note_font.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(err)?;
        y += line;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downsampling_averages_blocks() {
        let pixels = [0u8, 0, 0, 255, 255, 255, 255, 255, 255, 0, 0, 0];
        assert_eq!(downsample(&pixels, (2, 2), 2), vec![128, 128, 128]);
    }

    #[test]
    fn a_line_is_cut_where_it_turns_back_so_no_join_reaches_past_the_data() {
        // A flat line with a one-sample spike of 0.5 px and a reversal.
        let points: Vec<(f64, f64)> = (0..200)
            .map(|k| (k as f64 * 0.4, if k == 100 { 0.5 } else { 0.0 }))
            .chain((0..50).map(|k| (80.0 - k as f64, 10.0)))
            .collect();
        for piece in line_pieces(&points, 1.5) {
            for w in piece.windows(3) {
                let (a, b, c) = (w[0], w[1], w[2]);
                let dot = (b.0 - a.0) * (c.0 - b.0) + (b.1 - a.1) * (c.1 - b.1);
                assert!(dot >= 0, "a join turning back at {b:?}");
            }
            // Every drawn point is a data point (rounded).
            for p in piece {
                assert!(
                    points
                        .iter()
                        .any(|q| (q.0.round() as i32, q.1.round() as i32) == p)
                );
            }
        }
    }

    #[test]
    fn dashes_alternate_on_and_off() {
        let d = dashes(&[(0, 0), (100, 0)], 10.0, 5.0);
        assert_eq!(d.len(), 7);
        assert_eq!(d[0], vec![(0, 0), (10, 0)]);
        assert_eq!(d[1], vec![(15, 0), (25, 0)]);
    }
}
