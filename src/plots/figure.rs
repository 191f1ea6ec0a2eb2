//! The data of a figure, built from the tables and checked by tests
//! ([`Figure`], [`Panel`], [`Series`]); `render` draws any of them. A figure
//! has a print width, a one-line title, a caption (written beside it), and
//! rows of lettered panels.

use std::ops::Range;

use super::style::{self, PrintWidth, Rgb};

pub use super::style::Dash;

/// The marker at each point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// None.
    None,
    /// A filled circle (an end point, a mean over every session).
    Dot,
    /// An open circle (a start point, a mean over fewer sessions).
    Ring,
    /// A cross.
    Cross,
    /// A filled square.
    Square,
    /// A short vertical tick (a rug of events along an axis).
    Tick,
}

/// One labelled series of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; empty for none.
    pub label: String,
    /// RGB colour.
    pub colour: Rgb,
    /// Line style.
    pub dash: Dash,
    /// Line width, points.
    pub width: f64,
    /// The points (x, y) in data coordinates; NaN breaks the line.
    pub points: Vec<(f64, f64)>,
    /// The points of a 3-D panel (x, y, z).
    pub points3: Vec<[f64; 3]>,
    /// Marker at every point.
    pub marker: Marker,
    /// Vertical error bars (x, low, high).
    pub error_bars: Vec<(f64, f64, f64)>,
    /// Drawn shifted right by this share of the x axis (error bars of
    /// several series at one x are dodged; the data keep their x).
    pub dodge: f64,
}

impl Series {
    /// A line series with no markers or error bars.
    pub fn line(
        label: impl Into<String>,
        colour: Rgb,
        dash: Dash,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Self {
            label: label.into(),
            colour,
            dash,
            width: style::LINE_PT,
            points,
            points3: Vec::new(),
            marker: Marker::None,
            error_bars: Vec::new(),
            dodge: 0.0,
        }
    }

    /// Markers only.
    pub fn markers(
        label: impl Into<String>,
        colour: Rgb,
        marker: Marker,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Self {
            marker,
            ..Self::line(label, colour, Dash::None, points)
        }
    }

    /// This series with marker `marker`.
    pub fn marker(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }

    /// This series with error bars.
    pub fn bars(mut self, bars: Vec<(f64, f64, f64)>) -> Self {
        self.error_bars = bars;
        self
    }

    /// A legend key: no points, only its sample in the legend.
    pub fn key(
        label: impl Into<String>,
        colour: Rgb,
        dash: Dash,
        width: f64,
        marker: Marker,
    ) -> Self {
        Self {
            width,
            marker,
            ..Self::line(label, colour, dash, Vec::new())
        }
    }

    /// This series with width `points`.
    pub fn width(mut self, points: f64) -> Self {
        self.width = points;
        self
    }

    /// The finite values of its points, error bars and 3-D points along
    /// axis `k` (0 = x, 1 = y, 2 = z).
    pub fn values(&self, k: usize) -> Vec<f64> {
        let mut out: Vec<f64> = match k {
            0 => self.points.iter().map(|p| p.0).collect(),
            1 => self.points.iter().map(|p| p.1).collect(),
            _ => Vec::new(),
        };
        if k == 1 {
            out.extend(self.error_bars.iter().flat_map(|e| [e.1, e.2]));
        }
        out.extend(self.points3.iter().map(|p| p[k]));
        out.retain(|v| v.is_finite());
        out
    }
}

/// An axis: label, range and ticks.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label with symbol and unit, e.g. "μ" or "‖Fˢ‖ [N]".
    pub label: String,
    /// Shown range (in data units, before any log).
    pub range: Range<f64>,
    /// Logarithmic scale (range and data > 0).
    pub log: bool,
    /// Tick positions and labels.
    pub ticks: Vec<(f64, String)>,
}

impl Axis {
    /// A linear axis fitted to `values` (5 % margin), with about five round
    /// ticks whose labels never repeat. A span below `min_span` is widened
    /// to it around the middle, so that a change in the last digits is not
    /// drawn as a fall (e.g. a force constant to 2e-6 N).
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

    /// An axis for a share of sessions: [0, 1] with ticks at quarters.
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
            let pad = 0.08 * (b - a).max(0.3);
            10f64.powf(a - pad)..10f64.powf(b + pad)
        } else {
            let pad = 0.08 * (high - low).max(1e-9 * high.abs().max(1.0));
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

    /// `value` on the drawn scale (its log10 on a log axis).
    pub fn map(&self, value: f64) -> f64 {
        if self.log { value.log10() } else { value }
    }

    /// The drawn range.
    pub fn mapped_range(&self) -> Range<f64> {
        self.map(self.range.start)..self.map(self.range.end)
    }

    /// A value `fraction` of the way along the drawn range (for offsets that
    /// look the same on linear and log axes).
    pub fn at_fraction(&self, fraction: f64) -> f64 {
        let r = self.mapped_range();
        let v = r.start + fraction * (r.end - r.start);
        if self.log { 10f64.powf(v) } else { v }
    }
}

/// A vertical marker line across a panel (e.g. a trial boundary).
#[derive(Clone, Debug, PartialEq)]
pub struct Marking {
    /// x in data coordinates.
    pub x: f64,
    /// Text at its top (e.g. "trial 3"), drawn right of the line.
    pub text: String,
    /// Trials were left out before this line (drawn as a break mark on
    /// the axis).
    pub gap: bool,
}

/// What an outline shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// An obstacle's surface (its silhouette in the view).
    Obstacle,
    /// The touch radius Θ_T around an obstacle: where A_T = 1 (Eq. 12).
    TouchRadius,
    /// The carried object between P and Q at one moment.
    Object,
    /// A band (e.g. an interquartile range).
    Band,
    /// A reference line (e.g. zero, Θ_T on a distance axis).
    Reference,
}

/// A drawing in data coordinates that is not a series: an obstacle's
/// outline, its touch radius, the carried object, a direction arrow.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A polyline (closed when its ends meet), optionally filled.
    Outline {
        /// What it shows.
        role: Role,
        /// Its points.
        points: Vec<(f64, f64)>,
        /// Line colour.
        colour: Rgb,
        /// Line style.
        dash: Dash,
        /// Width, points.
        width: f64,
        /// Fill colour, if filled.
        fill: Option<Rgb>,
    },
    /// An arrowhead at `at` pointing along `direction`.
    Arrow {
        /// Tip, data coordinates.
        at: (f64, f64),
        /// Direction, data coordinates (only its angle on the page counts).
        direction: (f64, f64),
        /// Colour.
        colour: Rgb,
    },
}

/// What a mark off the data axis says (drawn in a band above the data,
/// never at a value it does not have).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlagKind {
    /// No session of the cell converged.
    NoneConverged,
    /// Sessions of the cell diverged.
    Diverged,
}

impl FlagKind {
    /// The mark and its legend text.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::NoneConverged => "∅",
            Self::Diverged => "÷",
        }
    }

    /// The legend text.
    pub fn name(self) -> &'static str {
        match self {
            Self::NoneConverged => "none converged",
            Self::Diverged => "diverged",
        }
    }
}

/// A mark above the data at `x`.
#[derive(Clone, Debug, PartialEq)]
pub struct Flag {
    /// x in data coordinates.
    pub x: f64,
    /// What it marks.
    pub kind: FlagKind,
    /// Colour (the line's it belongs to).
    pub colour: Rgb,
}

/// How a heat-map cell that has no value is marked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellMark {
    /// No session of the cell converged.
    NoneConverged,
    /// Every session of the cell diverged.
    Diverged,
}

/// A heat map: one value per (x, y) cell of a two-axis grid.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// The first axis's values, left to right.
    pub x_labels: Vec<String>,
    /// The second axis's values, bottom to top.
    pub y_labels: Vec<String>,
    /// Values, `values[y][x]`.
    pub values: Vec<Vec<Option<f64>>>,
    /// The text printed in each cell.
    pub text: Vec<Vec<String>>,
    /// Marks of cells without a value.
    pub marks: Vec<Vec<Option<CellMark>>>,
    /// The colour scale's range.
    pub scale: Range<f64>,
    /// What the colour means, with its unit.
    pub scale_label: String,
    /// Decimals of the numbers in the cells and on the scale.
    pub digits: usize,
}

/// What a panel draws.
#[derive(Clone, Debug, PartialEq)]
pub enum PanelKind {
    /// A 2-D chart of `x` and `y`.
    Chart,
    /// A 3-D view with its z axis (series' `points3`).
    Chart3d {
        /// The z axis.
        z: Axis,
    },
    /// A heat map (x and y hold the axis titles).
    Heat(HeatMap),
    /// Only its note, in place of a chart (a signal that stays 0).
    Text,
}

/// One chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Its letter (A1, B, …), as in the paper; empty for none.
    pub letter: String,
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
    /// Outlines and arrows.
    pub shapes: Vec<Shape>,
    /// Marks off the data axis.
    pub flags: Vec<Flag>,
    /// A map: one unit on y is drawn `aspect` times one unit on x (1:
    /// true aspect; more: y stretched, said in the y label); None: each
    /// axis fills the panel.
    pub aspect: Option<f64>,
    /// Share of the panel's width the legend column takes (when it has one).
    pub legend_share: f64,
    /// 2-D, 3-D or a heat map.
    pub kind: PanelKind,
    /// A line of text under the legend (what is not drawn, and why).
    pub note: String,
}

impl Panel {
    /// A 2-D chart.
    pub fn chart(title: impl Into<String>, x: Axis, y: Axis, series: Vec<Series>) -> Self {
        Self {
            letter: String::new(),
            title: title.into(),
            x,
            y,
            series,
            markings: Vec::new(),
            shapes: Vec::new(),
            flags: Vec::new(),
            aspect: None,
            legend_share: LEGEND_SHARE,
            kind: PanelKind::Chart,
            note: String::new(),
        }
    }

    /// A heat map.
    pub fn heat(
        title: impl Into<String>,
        x: impl Into<String>,
        y: impl Into<String>,
        heat: HeatMap,
    ) -> Self {
        Self {
            kind: PanelKind::Heat(heat),
            ..Self::chart(
                title,
                Axis::linear(x, 0.0..1.0),
                Axis::linear(y, 0.0..1.0),
                Vec::new(),
            )
        }
    }

    /// The heat map it draws, if it is one.
    pub fn heat_map(&self) -> Option<&HeatMap> {
        match &self.kind {
            PanelKind::Heat(h) => Some(h),
            PanelKind::Chart | PanelKind::Chart3d { .. } | PanelKind::Text => None,
        }
    }

    /// The outlines of `role`.
    pub fn outlines(&self, role: Role) -> Vec<&[(f64, f64)]> {
        self.shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Outline {
                    role: r, points, ..
                } if *r == role => Some(points.as_slice()),
                Shape::Outline { .. } | Shape::Arrow { .. } => None,
            })
            .collect()
    }

    /// This panel with `letter`.
    pub fn letter(mut self, letter: impl Into<String>) -> Self {
        self.letter = letter.into();
        self
    }

    /// This panel with `note`.
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }

    /// Whether it draws nothing (a blank filling a row).
    pub fn is_blank(&self) -> bool {
        self.title.is_empty() && self.series.is_empty() && self.note.is_empty()
    }

    /// The labelled series' legend texts.
    pub fn labels(&self) -> Vec<&str> {
        self.series
            .iter()
            .map(|s| s.label.as_str())
            .filter(|l| !l.is_empty())
            .collect()
    }

    /// The series labelled `label`.
    pub fn series(&self, label: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.label == label)
    }

    /// Whether it needs a legend column.
    pub fn has_legend(&self) -> bool {
        if self.kind == PanelKind::Text {
            return false;
        }
        !self.labels().is_empty()
            || !self.note.is_empty()
            || !self.flags.is_empty()
            || matches!(self.kind, PanelKind::Heat(_))
    }
}

/// A row of panels: its height and each panel's share of the width.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Height, cm at print size.
    pub height: f64,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
    /// Their relative widths (equal when empty).
    pub weights: Vec<f64>,
}

impl Row {
    /// Panels of equal width.
    pub fn of(height: f64, panels: Vec<Panel>) -> Self {
        Self {
            height,
            panels,
            weights: Vec::new(),
        }
    }
}

/// A figure: its file name, title, caption, print width and rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File stem (`summary` → summary.png, summary.svg, summary.caption.txt).
    pub name: String,
    /// One line of what identifies the run (drawn).
    pub title: String,
    /// The long description (written beside the figure, not drawn).
    pub caption: String,
    /// Print width.
    pub width: PrintWidth,
    /// Rows of panels, top to bottom.
    pub rows: Vec<Row>,
}

/// Height of a line of the figure's title, cm.
pub const TITLE_CM: f64 = 0.55;
/// Default share of a panel's width its legend column takes.
pub const LEGEND_SHARE: f64 = 0.27;
/// Height of a panel's header line (letter and title), cm.
pub const HEADER_CM: f64 = 0.48;
/// Room under and left of a chart for ticks and axis labels, cm.
pub const AXIS_ROOM_CM: (f64, f64) = (1.35, 1.1);

impl Figure {
    /// Every panel, row by row.
    pub fn panels(&self) -> impl Iterator<Item = &Panel> {
        self.rows.iter().flat_map(|r| r.panels.iter())
    }

    /// The panel lettered `letter`.
    pub fn panel(&self, letter: &str) -> Option<&Panel> {
        self.panels().find(|p| p.letter == letter)
    }

    /// The first panel whose title contains `text`.
    pub fn titled(&self, text: &str) -> Option<&Panel> {
        self.panels().find(|p| p.title.contains(text))
    }

    /// Lines the title takes (DejaVu Sans averages under 0.6 em a glyph).
    pub fn title_lines(&self) -> usize {
        let per_line = self.width.cm() * 0.92 / (style::TITLE_PT / 72.0 * 2.54 * 0.6);
        ((self.title.chars().count() as f64 / per_line).ceil() as usize).clamp(1, 3)
    }

    /// Size in pixels at 300 dpi.
    pub fn pixels(&self) -> (u32, u32) {
        let height: f64 =
            TITLE_CM * self.title_lines() as f64 + self.rows.iter().map(|r| r.height).sum::<f64>();
        (self.width.pixels(), style::cm_to_px(height).round() as u32)
    }

    /// The width in cm of each panel of row `r`.
    pub fn panel_widths(&self, r: usize) -> Vec<f64> {
        let row = &self.rows[r];
        let weights: Vec<f64> = if row.weights.len() == row.panels.len() {
            row.weights.clone()
        } else {
            vec![1.0; row.panels.len()]
        };
        let total: f64 = weights.iter().sum();
        weights
            .iter()
            .map(|w| w / total * self.width.cm())
            .collect()
    }

    /// Says in each panel's note what its legend cannot show: a labelled
    /// series with no finite point is dropped ("no data"), and one whose
    /// points equal an earlier series' (it would lie hidden under it) is
    /// dropped and named beside that one.
    pub fn tidy(mut self) -> Self {
        for panel in self.rows.iter_mut().flat_map(|r| r.panels.iter_mut()) {
            let mut notes: Vec<String> = Vec::new();
            let mut kept: Vec<Series> = Vec::new();
            let mut empty: Vec<String> = Vec::new();
            for series in panel.series.drain(..) {
                let finite = series
                    .points
                    .iter()
                    .any(|p| p.0.is_finite() && p.1.is_finite())
                    || !series.points3.is_empty();
                // A series without points is a legend key; one whose points
                // are all missing has no data.
                if !finite && !series.label.is_empty() && !series.points.is_empty() {
                    empty.push(series.label);
                    continue;
                }
                let same = |a: &[(f64, f64)], b: &[(f64, f64)]| {
                    !a.is_empty()
                        && a.len() == b.len()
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
                    None => {
                        let mut series = series;
                        // Nearly equal to one drawn before: drawn thinner on
                        // top, so both colours show, and said.
                        let span = panel.y.range.end - panel.y.range.start;
                        if let Some(under) = kept.iter().find(|k| {
                            !k.label.is_empty()
                                && !series.label.is_empty()
                                && k.dash != Dash::None
                                && series.dash != Dash::None
                                && near(&k.points, &series.points, NEAR_SHARE * span)
                        }) {
                            series.width = series.width.min(under.width) * 0.45;
                            notes.push(format!("{} ≈ {}", series.label, under.label));
                        }
                        kept.push(series);
                    }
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
        // Every legend column wide enough for its longest label (up to
        // 45 % of the panel), and every row tall enough for its legends: a
        // legend never runs past its panel.
        for r in 0..self.rows.len() {
            let widths = self.panel_widths(r);
            for (panel, w) in self.rows[r].panels.iter_mut().zip(&widths) {
                if panel.legend_share > 0.0 && panel.has_legend() {
                    let longest = panel
                        .labels()
                        .iter()
                        .map(|l| l.chars().count())
                        .max()
                        .unwrap_or(0) as f64;
                    let needed = longest * GLYPH_EM * style::TEXT_PT / 72.0 * 2.54
                        + (LEGEND_SAMPLE_PT + 9.0) / 72.0 * 2.54;
                    panel.legend_share = panel.legend_share.max((needed / w).min(0.45));
                }
            }
            let needed = self.rows[r]
                .panels
                .iter()
                .zip(widths)
                .map(|(p, w)| p.legend_height(w))
                .fold(0.0, f64::max);
            let row = &mut self.rows[r];
            row.height = row.height.max(needed);
        }
        self
    }
}

/// Height of one line of legend text, cm.
pub fn legend_line_cm() -> f64 {
    style::TEXT_PT * LEGEND_LINE / 72.0 * 2.54
}

/// A generous average glyph width of DejaVu Sans, in em.
pub const GLYPH_EM: f64 = 0.62;
/// Length of a legend's line sample, points.
pub const LEGEND_SAMPLE_PT: f64 = 18.0;

/// Line spacing of legends and notes, in text heights.
pub const LEGEND_LINE: f64 = 1.35;

impl Panel {
    /// The height its legend column needs at a panel width of `width_cm`
    /// (header, entries, flags, heat scale, the note wrapped), cm.
    pub fn legend_height(&self, width_cm: f64) -> f64 {
        if !self.has_legend() || self.legend_share <= 0.0 {
            return 0.0;
        }
        let column = (width_cm * self.legend_share - 0.15).max(0.5);
        // DejaVu Sans averages under 0.6 em a glyph.
        let per_line = (column / (style::TEXT_PT / 72.0 * 2.54 * GLYPH_EM)).max(4.0);
        let wrapped = |text: &str| -> usize {
            text.lines()
                .map(|l| (l.chars().count() as f64 / per_line).ceil().max(1.0) as usize)
                .sum()
        };
        let mut lines = self.labels().len();
        let mut kinds: Vec<FlagKind> = self.flags.iter().map(|f| f.kind).collect();
        kinds.sort_by_key(|k| *k as u8);
        kinds.dedup();
        lines += kinds.len();
        if let PanelKind::Heat(h) = &self.kind {
            lines += 4 + wrapped(&h.scale_label);
        }
        if !self.note.is_empty() {
            lines += wrapped(&self.note) + 1;
        }
        HEADER_CM + 0.8 + lines as f64 * legend_line_cm()
    }
}

/// Share of the y axis within which two lines count as nearly equal.
pub const NEAR_SHARE: f64 = 0.004;

/// Whether `a` and `b` have the same x and y within `tolerance` at every
/// point (and at least one finite point).
fn near(a: &[(f64, f64)], b: &[(f64, f64)], tolerance: f64) -> bool {
    a.len() == b.len()
        && a.iter().any(|p| p.1.is_finite())
        && a.iter().zip(b).all(|(p, q)| {
            (p.0 == q.0 || p.0.is_nan() && q.0.is_nan())
                && ((p.1 - q.1).abs() <= tolerance || p.1.is_nan() && q.1.is_nan())
        })
}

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
    // Just enough decimals to write the step exactly (25 → 0, 2.5 → 1).
    let decimals = (0..12)
        .find(|d| {
            let scaled = step * 10f64.powi(*d as i32);
            scaled.round() >= 1.0 && (scaled - scaled.round()).abs() < 1e-6 * scaled.abs()
        })
        .unwrap_or(12);
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
            (v, format!("{v:.decimals$}").replace('-', "−"))
        })
        .collect()
}

/// A number as a short label: 0.05, 0.1, 1, 1e-05 → 1e-5; a minus sign,
/// not a hyphen.
pub fn short_number(value: f64) -> String {
    let rounded = format!("{:.6}", value);
    let trimmed = rounded.trim_end_matches('0').trim_end_matches('.');
    let text = if trimmed == "0" && value != 0.0 || trimmed.len() > 10 {
        format!("{value:e}")
    } else if trimmed == "-0" {
        "0".into()
    } else {
        trimmed.to_string()
    };
    text.replace('-', "−")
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
}
