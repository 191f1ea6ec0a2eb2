//! PNG plots drawn from the tables of a run folder (never from the
//! simulation), with an embedded font so text renders on a bare machine.
//!
//! One file per figure: `learning.rs` (`learning.png`), `trajectories.rs`
//! (`trajectories.png`), `signals.rs` (`signals.png`) and `summary.rs`
//! (`summary.png` of a sweep); `fit.rs` draws `idmp fit`'s `fit.png` from
//! the paths the fit has in hand. This file holds what they share (font,
//! colours, table access, the line panel) and [`plot_run`].

mod fit;
mod learning;
mod signals;
mod summary;
mod trajectories;

pub use fit::plot_fit;
pub use learning::plot_learning;
pub use signals::plot_signals;
pub use summary::plot_sweep;
pub use trajectories::plot_trajectories;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;

use crate::sim::DIMENSIONS;
use crate::tables::read_parquet;

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), embedded.
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Colour of agent P and of agent Q.
const AGENT_COLOURS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];
/// Colour of coordinates x, y, z.
const COORDINATE_COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

/// Errors while drawing.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A table could not be read or lacks a column.
    #[error("{0}")]
    Table(String),
    /// plotters failed.
    #[error("{path}: drawing failed: {reason}")]
    Draw {
        /// The PNG being drawn.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font_bytes().is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Table(
            "the embedded font could not be loaded".into(),
        ))
    }
}

fn register_font_bytes() -> Result<(), ()> {
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).map_err(|_| ())
}

fn draw_error(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |reason| PlotError::Draw {
        path: path.to_path_buf(),
        reason,
    }
}

/// A table loaded for plotting, with typed column access.
pub struct Table {
    frame: DataFrame,
    path: PathBuf,
}

impl Table {
    /// Reads `path`.
    pub fn read(path: &Path) -> Result<Self, PlotError> {
        let frame = read_parquet(path).map_err(|e| PlotError::Table(e.to_string()))?;
        Ok(Self {
            frame,
            path: path.to_path_buf(),
        })
    }

    fn column(&self, name: &str) -> Result<&Column, PlotError> {
        self.frame
            .column(name)
            .map_err(|e| PlotError::Table(format!("{}: {e}", self.path.display())))
    }

    /// A numeric column as f64 (nulls become NaN, which plots skip).
    pub fn floats(&self, name: &str) -> Result<Vec<f64>, PlotError> {
        let column = self
            .column(name)?
            .cast(&DataType::Float64)
            .map_err(|e| PlotError::Table(format!("{}: {name}: {e}", self.path.display())))?;
        let values = column
            .f64()
            .map_err(|e| PlotError::Table(format!("{}: {name}: {e}", self.path.display())))?;
        Ok(values.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
    }

    /// Three numeric columns, e.g. the coordinates of a vector quantity
    /// (`columns::xyz(prefix)`), as f64.
    fn float_columns<S: AsRef<str>>(
        &self,
        names: [S; DIMENSIONS],
    ) -> Result<[Vec<f64>; DIMENSIONS], PlotError> {
        let mut values: [Vec<f64>; DIMENSIONS] = Default::default();
        for (v, name) in values.iter_mut().zip(names) {
            *v = self.floats(name.as_ref())?;
        }
        Ok(values)
    }

    /// A string column.
    pub fn strings(&self, name: &str) -> Result<Vec<String>, PlotError> {
        let values = self
            .column(name)?
            .str()
            .map_err(|e| PlotError::Table(format!("{}: {name}: {e}", self.path.display())))?;
        Ok(values.iter().map(|v| v.unwrap_or("").to_string()).collect())
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.frame.height()
    }
}

/// One line of a panel.
struct Line {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    dashed: bool,
    width: u32,
}

/// Range of finite values with a 5 % margin (never empty).
fn padded_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (low, high) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if !low.is_finite() {
        return -1.0..1.0;
    }
    let scale = high.abs().max(low.abs()).max(1.0);
    let span = if high - low > 1e-9 * scale {
        high - low
    } else {
        scale
    };
    let margin = 0.05 * span;
    (low - margin)..(high + margin)
}

/// A tick label without floating-point noise (0.30000000000000004 → 0.3).
fn tick(value: &f64) -> String {
    let rounded = (value * 1e6).round() / 1e6;
    if rounded == 0.0 {
        "0".into()
    } else {
        format!("{rounded}")
    }
}

/// Draws `lines` (and optional `markers`) on `area` with labelled axes.
fn line_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    path: &Path,
    (caption, x_label, y_label): (&str, &str, &str),
    lines: &[Line],
    markers: &[(f64, f64)],
    legend: SeriesLabelPosition,
) -> Result<(), PlotError> {
    let err = draw_error(path);
    let all = || {
        lines
            .iter()
            .flat_map(|l| l.points.iter())
            .chain(markers.iter())
    };
    let x_range = padded_range(all().map(|p| p.0));
    let y_range = padded_range(all().map(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FAMILY, 18))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x_range, y_range)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for line in lines {
        let style = line.colour.stroke_width(line.width);
        // Split at NaN so gaps stay gaps.
        let segments: Vec<Vec<(f64, f64)>> = line
            .points
            .split(|p| !(p.0.is_finite() && p.1.is_finite()))
            .filter(|s| !s.is_empty())
            .map(|s| s.to_vec())
            .collect();
        let mut first = true;
        for segment in segments {
            let annotation = if line.dashed {
                chart.draw_series(DashedLineSeries::new(segment, 8, 5, style))
            } else {
                chart.draw_series(LineSeries::new(segment, style))
            }
            .map_err(|e| err(e.to_string()))?;
            if first && !line.label.is_empty() {
                let colour = line.colour;
                annotation.label(line.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            }
            first = false;
        }
    }
    if !markers.is_empty() {
        chart
            .draw_series(markers.iter().map(|&p| Circle::new(p, 5, BLACK.filled())))
            .map_err(|e| err(e.to_string()))?
            .label("obstacle")
            .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
    }
    if lines.iter().any(|l| !l.label.is_empty()) || !markers.is_empty() {
        chart
            .configure_series_labels()
            .position(legend)
            .label_font((FAMILY, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
    }
    Ok(())
}

/// White-to-be RGB pixels for a plot of `size`.
fn blank(size: (u32, u32)) -> Vec<u8> {
    vec![0; size.0 as usize * size.1 as usize * 3]
}

/// Writes RGB `pixels` of `size` to `path` as a PNG, atomically.
fn save_png(path: &Path, pixels: &[u8], size: (u32, u32)) -> Result<(), PlotError> {
    use image::ImageEncoder;
    crate::folder::write_atomic(path, |writer| {
        image::codecs::png::PngEncoder::new(writer)
            .write_image(pixels, size.0, size.1, image::ColorType::Rgb8)
            .map_err(|e| match e {
                image::ImageError::IoError(io) => io,
                other => std::io::Error::other(other.to_string()),
            })
    })
    .map(|_| ())
    .map_err(|e| draw_error(path)(format!("{e}; {}", crate::folder::advice(&e))))
}

/// The drawing area of a plot into `pixels` (saved by [`save_png`]).
fn canvas<'a>(
    pixels: &'a mut [u8],
    path: &Path,
    size: (u32, u32),
    title: &str,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>, PlotError> {
    register_font()?;
    let err = draw_error(path);
    let root = BitMapBackend::with_buffer(pixels, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    root.titled(title, (FAMILY, 24))
        .map_err(|e| err(e.to_string()))
}
/// Halfway between `colour` and white.
fn lighter(colour: RGBColor) -> RGBColor {
    let mix = |c: u8| ((c as u16 + 255) / 2) as u8;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}
/// Redraws every plot a run folder's tables allow: `summary.png` for a
/// sweep (`summary.parquet`), else `learning.png`, plus `trajectories.png`
/// and `signals.png` when `traces.parquet` exists.
pub fn plot_run(run_dir: &Path, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    if run_dir.join("summary.parquet").exists() {
        return plot_sweep(run_dir, title);
    }
    let mut written = vec![plot_learning(run_dir, title)?];
    if run_dir.join("traces.parquet").exists() {
        written.push(plot_trajectories(run_dir, title)?);
        written.push(plot_signals(run_dir, title)?);
    }
    Ok(written)
}
