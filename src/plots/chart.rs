//! The data of a figure, built from the tables and checked by tests
//! ([`Figure`], [`Panel`], [`Series`]), and the one renderer that draws any
//! figure ([`render`]): legends in a column beside each panel (never over
//! the data), line styles that the legend repeats, ticks chosen from the
//! data (or at given values, e.g. a sweep's grid), and lines drawn at twice
//! the resolution and averaged down, so they are smooth.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

use super::{FAMILY, PlotError, draw_error, register_font, save_png};

/// Supersampling factor: figures are drawn this many times larger and
/// averaged down (anti-aliased lines).
const SCALE: u32 = 2;
/// Width of the legend column beside each panel, in output pixels.
const LEGEND_WIDTH: u32 = 190;

/// How a line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    /// A solid line.
    Solid,
    /// Long dashes.
    Dashed,
    /// Short dashes.
    Dotted,
    /// No line: markers only.
    None,
}

/// The marker at each point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// None.
    None,
    /// A filled circle.
    Dot,
    /// An open circle (e.g. a mean over fewer than all sessions).
    Ring,
    /// A cross (e.g. a cell where nothing converged).
    Cross,
}

/// One labelled series of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; empty for none.
    pub label: String,
    /// RGB colour.
    pub colour: (u8, u8, u8),
    /// Line style.
    pub dash: Dash,
    /// Line width in output pixels.
    pub width: u32,
    /// The points (x, y) in data coordinates; NaN breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Marker at every point.
    pub marker: Marker,
    /// Vertical error bars (x, low, high).
    pub error_bars: Vec<(f64, f64, f64)>,
}

impl Series {
    /// A line series with no markers or error bars.
    pub fn line(
        label: impl Into<String>,
        colour: (u8, u8, u8),
        dash: Dash,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Self {
            label: label.into(),
            colour,
            dash,
            width: 2,
            points,
            marker: Marker::None,
            error_bars: Vec::new(),
        }
    }
}

/// An axis: label, range and ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label with symbol and unit, e.g. "μ" or "peak force |F^S| [N]".
    pub label: String,
    /// Shown range (in data units, before any log).
    pub range: Range<f64>,
    /// Logarithmic scale (range and data > 0).
    pub log: bool,
    /// Tick positions and labels.
    pub ticks: Vec<(f64, String)>,
}

impl Axis {
    /// A linear axis fitted to `values` (5 % margin), with about five
    /// round ticks whose labels never repeat. A span below `min_span` is
    /// widened to it around the middle, so that a change in the last digits
    /// is not drawn as a fall (e.g. a force constant to 2e-6 N).
    pub fn fit(label: impl Into<String>, values: impl Iterator<Item = f64>, min_span: f64) -> Self {
        let (low, high) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
        let (low, high) = if low.is_finite() {
            (low, high)
        } else {
            (0.0, 1.0)
        };
        let middle = 0.5 * (low + high);
        let span = (high - low)
            .max(min_span)
            .max(1e-12 * middle.abs())
            .max(1e-300);
        let (low, high) = if high - low < span {
            (middle - 0.5 * span, middle + 0.5 * span)
        } else {
            (low, high)
        };
        let margin = 0.05 * (high - low);
        Self::linear(label, (low - margin)..(high + margin))
    }

    /// A linear axis over `range` with round ticks.
    pub fn linear(label: impl Into<String>, range: Range<f64>) -> Self {
        let ticks = nice_ticks(&range);
        Self {
            label: label.into(),
            range,
            log: false,
            ticks,
        }
    }

    /// An axis for a share of sessions: [0, 1] with ticks at quarters, never
    /// beyond 1.
    pub fn fraction(label: impl Into<String>) -> Self {
        Self {
            ticks: [0.0, 0.25, 0.5, 0.75, 1.0]
                .iter()
                .map(|v| (*v, short_number(*v)))
                .collect(),
            ..Self::linear(label, -0.04..1.06)
        }
    }

    /// An axis from 0 for counts up to `max` (at least 1), with integer ticks.
    pub fn counts(label: impl Into<String>, max: f64) -> Self {
        let mut axis = Self::linear(label, -0.03 * max.max(1.0)..(max.max(1.0) * 1.08));
        axis.ticks.retain(|(v, _)| v.fract() == 0.0);
        for t in &mut axis.ticks {
            t.1 = format!("{}", t.0);
        }
        axis
    }

    /// An axis with ticks at `values` (a sweep's grid values), logarithmic
    /// or not, its range padded around them.
    pub fn at_values(label: impl Into<String>, values: &[f64], log: bool) -> Self {
        let finite: Vec<f64> = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        let (low, high) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        let (low, high) = if low.is_finite() {
            (low, high)
        } else {
            (1.0, 10.0)
        };
        let range = if log {
            let (a, b) = (low.log10(), high.log10());
            let pad = 0.06 * (b - a).max(0.3);
            10f64.powf(a - pad)..10f64.powf(b + pad)
        } else {
            let pad = 0.06 * (high - low).max(1e-9 * high.abs().max(1.0));
            (low - pad)..(high + pad)
        };
        let mut sorted = finite.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.dedup();
        let ticks = sorted.iter().map(|v| (*v, short_number(*v))).collect();
        Self {
            label: label.into(),
            range,
            log,
            ticks,
        }
    }

    /// True when `value` is inside the shown range.
    pub fn contains(&self, value: f64) -> bool {
        self.range.start <= value && value <= self.range.end
    }

    fn map(&self, value: f64) -> f64 {
        if self.log { value.log10() } else { value }
    }
}

/// A vertical marker line across a panel (e.g. a trial boundary).
#[derive(Clone, Debug, PartialEq)]
pub struct Marking {
    /// x in data coordinates.
    pub x: f64,
    /// Text at its top (e.g. "trial 3"), drawn right of the line.
    pub text: String,
}

/// One chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Dashed vertical lines with text.
    pub markings: Vec<Marking>,
    /// A line of text under the legend (what is not drawn, and why).
    pub note: String,
}

impl Panel {
    /// The labelled series' legend texts.
    pub fn labels(&self) -> Vec<&str> {
        self.series
            .iter()
            .map(|s| s.label.as_str())
            .filter(|l| !l.is_empty())
            .collect()
    }

    /// A panel that only fills its place in the grid (nothing to draw).
    pub fn is_blank(&self) -> bool {
        self.title.is_empty() && self.series.is_empty() && self.note.is_empty()
    }

    /// The series labelled `label`.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.label == label)
    }
}

/// A figure: a title and panels on a grid, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title (from the manifest).
    pub title: String,
    /// Size in pixels.
    pub size: (u32, u32),
    /// Rows and columns of panels.
    pub grid: (usize, usize),
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// Says in each panel's note what its legend cannot show: a labelled
    /// series with no finite point is dropped ("no data"), and one whose
    /// points equal an earlier series' (it would lie hidden under it) is
    /// dropped and named beside that one.
    pub fn tidy(mut self) -> Self {
        for panel in &mut self.panels {
            let mut notes: Vec<String> = Vec::new();
            let mut kept: Vec<Series> = Vec::new();
            let mut empty: Vec<String> = Vec::new();
            for series in panel.series.drain(..) {
                let finite = series
                    .points
                    .iter()
                    .any(|p| p.0.is_finite() && p.1.is_finite());
                // A series without points is a legend key (the ring of
                // "over fewer sessions"); one whose points are all missing
                // has no data.
                if !finite && !series.label.is_empty() && !series.points.is_empty() {
                    empty.push(series.label);
                    continue;
                }
                let same = |a: &[(f64, f64)], b: &[(f64, f64)]| {
                    a.len() == b.len()
                        && a.iter().zip(b).all(|(p, q)| {
                            (p.0 == q.0 || p.0.is_nan() && q.0.is_nan())
                                && (p.1 == q.1 || p.1.is_nan() && q.1.is_nan())
                        })
                };
                match kept.iter().find(|k| {
                    !k.label.is_empty()
                        && !series.label.is_empty()
                        && k.marker == series.marker
                        && same(&k.points, &series.points)
                }) {
                    Some(under) => notes.push(format!("{} = {}", series.label, under.label)),
                    None => kept.push(series),
                }
            }
            panel.series = kept;
            if !empty.is_empty() {
                notes.push(format!("no data: {}", empty.join(", ")));
            }
            if !notes.is_empty() {
                let mut text = notes.into_iter().take(8).collect::<Vec<_>>().join("\n");
                if !panel.note.is_empty() {
                    text = format!("{}\n{text}", panel.note);
                }
                panel.note = text;
            }
        }
        self
    }
}

/// Colours (tab10), in order of use.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// About five round tick values inside `range`, labelled with just enough
/// decimals that no two labels are equal.
pub fn nice_ticks(range: &Range<f64>) -> Vec<(f64, String)> {
    let span = range.end - range.start;
    if !(span.is_finite() && span > 0.0) {
        return vec![(range.start, short_number(range.start))];
    }
    let raw = span / 5.0;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let decimals =
        (-step.log10().floor()).max(0.0) as usize + usize::from((step / magnitude).fract() != 0.0);
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
            (v, format!("{v:.decimals$}"))
        })
        .collect()
}

/// A number as a short label: 0.05, 0.1, 1, 1e-05 → 1e-5.
pub fn short_number(value: f64) -> String {
    let rounded = format!("{:.6}", value);
    let trimmed = rounded.trim_end_matches('0').trim_end_matches('.');
    if trimmed == "0" && value != 0.0 || trimmed.len() > 10 {
        format!("{value:e}")
    } else if trimmed == "-0" {
        "0".into()
    } else {
        trimmed.to_string()
    }
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// Draws `figure` into the PNG `path` (atomically).
pub fn render(figure: &Figure, path: &Path) -> Result<PathBuf, PlotError> {
    register_font()?;
    let err = draw_error(path);
    let (width, height) = (figure.size.0 * SCALE, figure.size.1 * SCALE);
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let (top, body) = root.split_vertically(34 * SCALE);
        let title_style =
            (FAMILY, (20 * SCALE) as i32)
                .into_font()
                .color(&BLACK)
                .pos(text_anchor::Pos::new(
                    text_anchor::HPos::Center,
                    text_anchor::VPos::Top,
                ));
        top.draw(&Text::new(
            figure.title.clone(),
            ((width / 2) as i32, (8 * SCALE) as i32),
            title_style,
        ))
        .map_err(|e| err(e.to_string()))?;
        let cells = body.split_evenly(figure.grid);
        for (panel, area) in figure.panels.iter().zip(cells.iter()) {
            if !panel.is_blank() {
                draw_panel(&root, area, panel, path)?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let small = downsample(&pixels, (width, height), SCALE);
    save_png(path, &small, figure.size)?;
    Ok(path.to_path_buf())
}

/// Averages `scale` × `scale` blocks of RGB `pixels`.
fn downsample(pixels: &[u8], (width, height): (u32, u32), scale: u32) -> Vec<u8> {
    let (w, h) = ((width / scale) as usize, (height / scale) as usize);
    let s = scale as usize;
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                let mut total = 0u32;
                for dy in 0..s {
                    for dx in 0..s {
                        total +=
                            pixels[((y * s + dy) * width as usize + x * s + dx) * 3 + c] as u32;
                    }
                }
                out[(y * w + x) * 3 + c] = (total / (s * s) as u32) as u8;
            }
        }
    }
    out
}

fn style(series: &Series) -> ShapeStyle {
    rgb(series.colour).stroke_width(series.width * SCALE)
}

fn dash_lengths(dash: Dash) -> (u32, u32) {
    match dash {
        Dash::Dashed => (9 * SCALE, 5 * SCALE),
        _ => (3 * SCALE, 4 * SCALE),
    }
}

fn draw_panel(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    panel: &Panel,
    path: &Path,
) -> Result<(), PlotError> {
    let err = draw_error(path);
    let (area_width, _) = area.dim_in_pixel();
    let legend_width = if panel.labels().is_empty() && panel.note.is_empty() {
        0
    } else {
        LEGEND_WIDTH * SCALE
    };
    let (plot_area, legend_area) = area.split_horizontally(area_width.saturating_sub(legend_width));
    let x_range = panel.x.map(panel.x.range.start)..panel.x.map(panel.x.range.end);
    let y_range = panel.y.map(panel.y.range.start)..panel.y.map(panel.y.range.end);
    let mut chart = ChartBuilder::on(&plot_area)
        .caption(&panel.title, (FAMILY, (16 * SCALE) as i32))
        .margin(8 * SCALE)
        .x_label_area_size(44 * SCALE)
        .y_label_area_size(70 * SCALE)
        .build_cartesian_2d(x_range.clone(), y_range.clone())
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .y_labels(0)
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .axis_desc_style((FAMILY, (14 * SCALE) as i32))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    // Grid lines and tick labels at the axes' own ticks.
    let grid = RGBColor(225, 225, 225).stroke_width(SCALE);
    let label_font = (FAMILY, (12 * SCALE) as i32).into_font();
    for (value, text) in &panel.x.ticks {
        let v = panel.x.map(*value);
        if !(x_range.start..=x_range.end).contains(&v) {
            continue;
        }
        chart
            .draw_series(LineSeries::new(
                [(v, y_range.start), (v, y_range.end)],
                grid,
            ))
            .map_err(|e| err(e.to_string()))?;
        let (px, py) = chart.backend_coord(&(v, y_range.start));
        let style = label_font.color(&BLACK).pos(text_anchor::Pos::new(
            text_anchor::HPos::Center,
            text_anchor::VPos::Top,
        ));
        root.draw(&Text::new(
            text.clone(),
            (px, py + (5 * SCALE) as i32),
            style,
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    for (value, text) in &panel.y.ticks {
        let v = panel.y.map(*value);
        if !(y_range.start..=y_range.end).contains(&v) {
            continue;
        }
        chart
            .draw_series(LineSeries::new(
                [(x_range.start, v), (x_range.end, v)],
                grid,
            ))
            .map_err(|e| err(e.to_string()))?;
        let (px, py) = chart.backend_coord(&(x_range.start, v));
        let style = label_font.color(&BLACK).pos(text_anchor::Pos::new(
            text_anchor::HPos::Right,
            text_anchor::VPos::Center,
        ));
        root.draw(&Text::new(
            text.clone(),
            (px - (6 * SCALE) as i32, py),
            style,
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    for marking in &panel.markings {
        let x = panel.x.map(marking.x);
        chart
            .draw_series(DashedLineSeries::new(
                [(x, y_range.start), (x, y_range.end)],
                6 * SCALE,
                5 * SCALE,
                RGBColor(120, 120, 120).stroke_width(SCALE),
            ))
            .map_err(|e| err(e.to_string()))?;
        let (px, py) = chart.backend_coord(&(x, y_range.end));
        root.draw(&Text::new(
            marking.text.clone(),
            (px + (4 * SCALE) as i32, py + (3 * SCALE) as i32),
            (FAMILY, (11 * SCALE) as i32)
                .into_font()
                .color(&RGBColor(90, 90, 90)),
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    let inside = |p: &(f64, f64)| {
        p.0.is_finite()
            && p.1.is_finite()
            && (!panel.x.log || p.0 > 0.0)
            && (!panel.y.log || p.1 > 0.0)
    };
    for series in &panel.series {
        let mapped: Vec<(f64, f64)> = series
            .points
            .iter()
            .map(|p| {
                if inside(p) {
                    (panel.x.map(p.0), panel.y.map(p.1))
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect();
        let s = style(series);
        for segment in mapped.split(|p| !p.0.is_finite()).filter(|s| s.len() > 1) {
            let segment = segment.to_vec();
            match series.dash {
                Dash::Solid => chart.draw_series(LineSeries::new(segment, s)),
                Dash::Dashed | Dash::Dotted => {
                    let (size, gap) = dash_lengths(series.dash);
                    chart.draw_series(DashedLineSeries::new(segment, size, gap, s))
                }
                Dash::None => continue,
            }
            .map_err(|e| err(e.to_string()))?;
        }
        // Whiskers only (plotters' ErrorBar also draws a dot at the middle,
        // which reads as a data point).
        for &(x, low, high) in &series.error_bars {
            if [x, low, high].iter().all(|v| v.is_finite()) {
                let x = panel.x.map(x);
                let (low, high) = (panel.y.map(low), panel.y.map(high));
                let cap = (5 * SCALE) as i32;
                chart
                    .draw_series([PathElement::new(vec![(x, low), (x, high)], s)])
                    .map_err(|e| err(e.to_string()))?;
                for end in [low, high] {
                    chart
                        .draw_series([EmptyElement::at((x, end))
                            + PathElement::new(vec![(-cap, 0), (cap, 0)], s)])
                        .map_err(|e| err(e.to_string()))?;
                }
            }
        }
        let colour = rgb(series.colour);
        let points = mapped.iter().filter(|p| p.0.is_finite());
        let radius = (4 * SCALE) as i32;
        match series.marker {
            Marker::Dot => chart
                .draw_series(points.map(|p| Circle::new(*p, radius, colour.filled())))
                .map(|_| ()),
            Marker::Ring => {
                let ring = radius + SCALE as i32;
                let centres: Vec<(f64, f64)> = points.copied().collect();
                chart
                    .draw_series(
                        centres
                            .iter()
                            .map(|p| Circle::new(*p, ring, WHITE.filled())),
                    )
                    .map_err(|e| err(e.to_string()))?;
                chart
                    .draw_series(
                        centres
                            .iter()
                            .map(|p| Circle::new(*p, ring, colour.stroke_width(2 * SCALE))),
                    )
                    .map(|_| ())
            }
            Marker::Cross => {
                chart
                    .draw_series(points.map(|p| {
                        Cross::new(*p, radius + SCALE as i32, colour.stroke_width(2 * SCALE))
                    }))
                    .map(|_| ())
            }
            Marker::None => Ok(()),
        }
        .map_err(|e| err(e.to_string()))?;
    }
    if legend_width > 0 {
        draw_legend(&legend_area, panel, path)?;
    }
    Ok(())
}

/// `text` in lines of at most about `width` characters, broken after a
/// comma or a space.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_inclusive([' ', ',']) {
        let current = lines.last_mut().expect("one line");
        if current.chars().count() + word.chars().count() > width && !current.is_empty() {
            lines.push(word.trim_start().to_string());
        } else {
            current.push_str(word);
        }
    }
    lines
}

/// The legend column: a sample of each labelled series (line style and
/// marker as drawn) and its text, then the panel's note.
fn draw_legend(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    panel: &Panel,
    path: &Path,
) -> Result<(), PlotError> {
    let err = draw_error(path);
    let font = (FAMILY, (12 * SCALE) as i32).into_font();
    let line_height = (18 * SCALE) as i32;
    let mut y = (40 * SCALE) as i32;
    let x0 = (4 * SCALE) as i32;
    let sample = (26 * SCALE) as i32;
    for series in panel.series.iter().filter(|s| !s.label.is_empty()) {
        let colour = rgb(series.colour);
        let s = style(series);
        match series.dash {
            Dash::Solid => area.draw(&PathElement::new(vec![(x0, y), (x0 + sample, y)], s)),
            Dash::Dashed | Dash::Dotted => {
                let (on, off) = dash_lengths(series.dash);
                let mut x = x0;
                while x < x0 + sample {
                    let end = (x + on as i32).min(x0 + sample);
                    area.draw(&PathElement::new(vec![(x, y), (end, y)], s))
                        .map_err(|e| err(e.to_string()))?;
                    x = end + off as i32;
                }
                Ok(())
            }
            Dash::None => Ok(()),
        }
        .map_err(|e| err(e.to_string()))?;
        let centre = (x0 + sample / 2, y);
        let radius = (4 * SCALE) as i32;
        match series.marker {
            Marker::Dot => area.draw(&Circle::new(centre, radius, colour.filled())),
            Marker::Ring => area.draw(&Circle::new(centre, radius, colour.stroke_width(2 * SCALE))),
            Marker::Cross => area.draw(&Cross::new(centre, radius, colour.stroke_width(2 * SCALE))),
            Marker::None => Ok(()),
        }
        .map_err(|e| err(e.to_string()))?;
        area.draw(&Text::new(
            series.label.clone(),
            (x0 + sample + (6 * SCALE) as i32, y - (7 * SCALE) as i32),
            font.clone(),
        ))
        .map_err(|e| err(e.to_string()))?;
        y += line_height;
    }
    for line in panel.note.lines().flat_map(|l| wrap(l, 34)) {
        y += line_height / 2;
        area.draw(&Text::new(
            line.to_string(),
            (x0, y - (7 * SCALE) as i32),
            (FAMILY, (11 * SCALE) as i32)
                .into_font()
                .color(&RGBColor(90, 90, 90)),
        ))
        .map_err(|e| err(e.to_string()))?;
        y += line_height / 2;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_never_repeat_and_lie_inside_the_range() {
        for range in [
            0.959914..0.959916,
            0.0..1.0,
            -0.05..0.05,
            3.0..250.0,
            1e-7..3e-7,
            0.95..1.05,
        ] {
            let ticks = nice_ticks(&range);
            assert!(ticks.len() >= 2, "{range:?}: {ticks:?}");
            let mut labels: Vec<&String> = ticks.iter().map(|t| &t.1).collect();
            labels.dedup();
            assert_eq!(labels.len(), ticks.len(), "{range:?}: {ticks:?}");
            assert!(
                ticks.iter().all(|t| range.start <= t.0 && t.0 <= range.end),
                "{range:?}: {ticks:?}"
            );
        }
    }

    #[test]
    fn a_nearly_constant_series_is_not_drawn_as_a_fall() {
        // 2e-6 N of change on 0.96 N: the axis spans at least min_span.
        let axis = Axis::fit("F", [0.959917, 0.959915].into_iter(), 0.05);
        assert!(axis.range.end - axis.range.start >= 0.05);
        assert!(axis.contains(0.959917) && axis.contains(0.959915));
    }

    #[test]
    fn log_axes_tick_at_the_grid_values() {
        let axis = Axis::at_values("μ", &[0.05, 0.1, 0.2, 0.4, 0.8], true);
        let labels: Vec<&str> = axis.ticks.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.05", "0.1", "0.2", "0.4", "0.8"]);
        assert!(axis.contains(0.05) && axis.contains(0.8) && axis.range.start > 0.0);
    }

    #[test]
    fn downsampling_averages_blocks() {
        let pixels = [0u8, 0, 0, 255, 255, 255, 255, 255, 255, 0, 0, 0];
        assert_eq!(downsample(&pixels, (2, 2), 2), vec![127, 127, 127]);
    }
}
