//! PNG plots drawn from the tables of a run folder (never from the
//! simulation), with an embedded font so text renders on a bare machine.
//!
//! One file per figure: `learning.rs` (`learning.png`), `trajectories.rs`
//! (`trajectories.png`), `signals.rs` (`signals.png`) and `summary.rs`
//! (`summary.png` of a sweep); `fit.rs` draws `idmp fit`'s `fit.png` from
//! the paths the fit has in hand. Each builds a [`chart::Figure`] (the
//! data, which tests check) and [`chart::render`] draws it. This file holds
//! what they share (font, table access, PNG output) and [`plot_run`].

pub mod chart;
mod fit;
mod learning;
mod signals;
mod summary;
mod survival;
mod trajectories;

pub use fit::plot_fit;
pub use learning::{learning_figure, plot_learning};
pub use signals::{TrialSelection, plot_signals, signals_figure};
pub use summary::{distributions_figure, plot_sweep, summary_figure};
pub use survival::survival_figure;
pub use trajectories::{plot_trajectories, trajectories_figure};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use polars::prelude::*;

use crate::sim::DIMENSIONS;
use crate::tables::read_parquet;

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), embedded.
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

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

    /// A string column with its nulls.
    pub fn optional_strings(&self, name: &str) -> Result<Vec<Option<String>>, PlotError> {
        let values = self
            .column(name)?
            .str()
            .map_err(|e| PlotError::Table(format!("{}: {name}: {e}", self.path.display())))?;
        Ok(values.iter().map(|v| v.map(str::to_string)).collect())
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.frame.height()
    }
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

/// Redraws every plot a run folder's tables allow: `summary.png` for a
/// sweep (`summary.parquet`), else `learning.png`, plus `trajectories.png`
/// and `signals.png` (of `trials`, or the default selection) when
/// `traces.parquet` exists. The title is the manifest's name and
/// description (`manifest.json` of the folder), else `title`.
pub fn plot_run(
    run_dir: &Path,
    title: &str,
    trials: Option<&TrialSelection>,
) -> Result<Vec<PathBuf>, PlotError> {
    let title = manifest_title(run_dir).unwrap_or_else(|| title.to_string());
    if run_dir.join("summary.parquet").exists() {
        return plot_sweep(run_dir, &title);
    }
    let mut written = vec![plot_learning(run_dir, &title)?];
    if run_dir.join("traces.parquet").exists() {
        written.push(plot_trajectories(run_dir, &title)?);
        written.push(plot_signals(run_dir, &title, trials)?);
    }
    Ok(written)
}

/// "name: description" of the folder's `manifest.json`, the description cut
/// to 90 characters.
pub(crate) fn manifest_title(run_dir: &Path) -> Option<String> {
    let file = crate::folder::open_read(&run_dir.join("manifest.json")).ok()?;
    let manifest: serde_json::Value = serde_json::from_reader(file).ok()?;
    let mut name = manifest.get("name")?.as_str()?.to_string();
    // A sweep session re-run (`idmp run --session N`) says which session.
    let session = crate::folder::open_read(&run_dir.join("run.json"))
        .ok()
        .and_then(|f| serde_json::from_reader::<_, serde_json::Value>(f).ok())
        .and_then(|run| run.get("session").and_then(|s| s.as_u64()));
    if let Some(n) = session {
        name = format!("{name}, session {n}");
    }
    Some(match manifest.get("description").and_then(|d| d.as_str()) {
        Some(d) if !d.is_empty() => {
            let cut: String = d.chars().take(90).collect();
            let more = if d.chars().count() > 90 { "…" } else { "" };
            format!("{name}: {cut}{more}")
        }
        _ => name,
    })
}
