//! A panel's series: its points, line style, markers and error bars.

use super::super::style::{self, Dash, Rgb};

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
