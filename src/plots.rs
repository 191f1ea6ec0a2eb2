//! PNG plots drawn from the tables of a run folder (never from the
//! simulation), with an embedded font so text renders on a bare machine.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::*;

use crate::tables::{SAMPLE_SECONDS, read_parquet};

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), embedded.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Colour of agent P and of agent Q.
const AGENT_COLOURS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];
/// Colour of coordinates x, y, z.
const COORDINATE_COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];

/// Colours of a line family (tab10).
const FAMILY_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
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

fn canvas<'a>(
    path: &'a Path,
    size: (u32, u32),
    title: &str,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>, PlotError> {
    register_font()?;
    let err = draw_error(path);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    root.titled(title, (FAMILY, 24))
        .map_err(|e| err(e.to_string()))
}

fn rows_where<'a>(mask: &'a [bool]) -> impl Iterator<Item = usize> + 'a {
    mask.iter().enumerate().filter(|(_, m)| **m).map(|(i, _)| i)
}

/// Halfway between `colour` and white.
fn lighter(colour: RGBColor) -> RGBColor {
    let mix = |c: u8| ((c as u16 + 255) / 2) as u8;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}

fn any_nonzero(values: &[f64]) -> bool {
    values.iter().any(|v| v.is_finite() && *v != 0.0)
}

/// `learning.png` from `trials.parquet`: peak force, ρ and touch samples
/// per trial and agent (session 0).
pub fn plot_learning(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    let table = Table::read(&run_dir.join("trials.parquet"))?;
    let session = table.floats("session")?;
    let trial = table.floats("trial")?;
    let agent = table.strings("agent")?;
    let peak = table.floats("peak_force")?;
    let touch = table.floats("touch_samples")?;
    let rho = [
        table.floats("rho_x")?,
        table.floats("rho_y")?,
        table.floats("rho_z")?,
    ];
    let path = run_dir.join("learning.png");
    let root = canvas(&path, (1500, 500), title)?;
    let panels = root.split_evenly((1, 3));
    let mut force_lines = Vec::new();
    let mut rho_lines = Vec::new();
    let mut touch_lines = Vec::new();
    for (j, name) in ["P", "Q"].iter().enumerate() {
        let mask: Vec<bool> = (0..table.height())
            .map(|r| session[r] == session[0] && agent[r] == *name)
            .collect();
        let series = |values: &[f64]| -> Vec<(f64, f64)> {
            rows_where(&mask).map(|r| (trial[r], values[r])).collect()
        };
        force_lines.push(Line {
            label: format!("agent {name}"),
            colour: AGENT_COLOURS[j],
            points: series(&peak),
            dashed: false,
            width: 2,
        });
        touch_lines.push(Line {
            label: format!("agent {name}"),
            colour: AGENT_COLOURS[j],
            points: series(&touch),
            dashed: j == 1,
            width: 2,
        });
        for (i, coordinate) in ["x", "y", "z"].iter().enumerate() {
            let points = series(&rho[i]);
            if points.iter().any(|p| p.1 != 0.0) {
                rho_lines.push(Line {
                    label: format!("{name}: ρ_{coordinate}"),
                    colour: COORDINATE_COLOURS[i],
                    points,
                    dashed: j == 1,
                    width: 2,
                });
            }
        }
    }
    line_panel(
        &panels[0],
        &path,
        (
            "Peak spring force |F^S| per trial",
            "trial (0 = control)",
            "peak force [N]",
        ),
        &force_lines,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    line_panel(
        &panels[1],
        &path,
        (
            "Interaction weight ρ after each trial",
            "trial (0 = control)",
            "ρ",
        ),
        &rho_lines,
        &[],
        SeriesLabelPosition::LowerRight,
    )?;
    line_panel(
        &panels[2],
        &path,
        (
            "Samples touching an obstacle (A_T = 1)",
            "trial (0 = control)",
            "touch samples",
        ),
        &touch_lines,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    drop(panels);
    drop(root);
    Ok(path)
}

/// Trace columns of one agent and trial.
struct TraceSlice {
    rows: Vec<usize>,
}

/// `trajectories.png` from `traces.parquet` and `obstacles.parquet`: the
/// planned path (y_p of the control trial, dashed), the control trial
/// (equilibrated) and the last trial (post-learning), seen from above (x–y)
/// and, when z varies, from the side (x–z), as in Figs. 1B, 2B, 3C.
pub fn plot_trajectories(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    let table = Table::read(&run_dir.join("traces.parquet"))?;
    let obstacles = Table::read(&run_dir.join("obstacles.parquet"))?;
    let trial = table.floats("trial")?;
    let agent = table.strings("agent")?;
    let position = [
        table.floats("position_x")?,
        table.floats("position_y")?,
        table.floats("position_z")?,
    ];
    let planned = [
        table.floats("planned_x")?,
        table.floats("planned_y")?,
        table.floats("planned_z")?,
    ];
    let obstacle_xyz = [
        obstacles.floats("x")?,
        obstacles.floats("y")?,
        obstacles.floats("z")?,
    ];
    let last_trial = trial.iter().copied().fold(0.0, f64::max);
    let slice = |name: &str, t: f64| TraceSlice {
        rows: (0..table.height())
            .filter(|&r| agent[r] == name && trial[r] == t)
            .collect(),
    };
    let uses_z =
        any_nonzero(&position[2]) || any_nonzero(&planned[2]) || any_nonzero(&obstacle_xyz[2]);
    let views: Vec<(usize, &str)> = if uses_z {
        vec![(1, "y"), (2, "z")]
    } else {
        vec![(1, "y")]
    };
    let path = run_dir.join("trajectories.png");
    let root = canvas(&path, (1400, 520 * views.len() as u32), title)?;
    let panels = root.split_evenly((views.len(), 1));
    for (panel, (axis, axis_name)) in panels.iter().zip(&views) {
        let mut lines = Vec::new();
        for (j, name) in ["P", "Q"].iter().enumerate() {
            let control = slice(name, 0.0);
            let last = slice(name, last_trial);
            let points = |s: &TraceSlice, source: &[Vec<f64>; 3]| -> Vec<(f64, f64)> {
                s.rows
                    .iter()
                    .map(|&r| (source[0][r], source[*axis][r]))
                    .collect()
            };
            lines.push(Line {
                label: format!("{name} planned"),
                colour: lighter(AGENT_COLOURS[j]),
                points: points(&control, &planned),
                dashed: true,
                width: 2,
            });
            lines.push(Line {
                label: format!("{name} control (trial 0)"),
                colour: RGBColor(150, 150, 150),
                points: points(&control, &position),
                dashed: false,
                width: 2,
            });
            lines.push(Line {
                label: format!("{name} after learning (trial {last_trial})"),
                colour: AGENT_COLOURS[j],
                points: points(&last, &position),
                dashed: false,
                width: 3,
            });
        }
        let markers: Vec<(f64, f64)> = (0..obstacles.height())
            .map(|r| (obstacle_xyz[0][r], obstacle_xyz[*axis][r]))
            .collect();
        line_panel(
            panel,
            &path,
            (
                &format!("Paths in the x–{axis_name} plane"),
                "x [cm]",
                &format!("{axis_name} [cm]"),
            ),
            &lines,
            &markers,
            SeriesLabelPosition::MiddleMiddle,
        )?;
    }
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    drop(panels);
    drop(root);
    Ok(path)
}

/// `signals.png` from `traces.parquet`: D, F, u^I and ρ over the trials
/// laid end to end (as in Figs. 1A, 2A, 3A), one column per agent, one line
/// per coordinate that is not identically zero.
pub fn plot_signals(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    let table = Table::read(&run_dir.join("traces.parquet"))?;
    let trial = table.floats("trial")?;
    let sample = table.floats("sample")?;
    let agent = table.strings("agent")?;
    let samples_per_trial = sample.iter().copied().fold(0.0, f64::max) + 1.0;
    let time: Vec<f64> = (0..table.height())
        .map(|r| (trial[r] * samples_per_trial + sample[r]) * SAMPLE_SECONDS)
        .collect();
    let signals = [
        ("displacement", "Displacement D (Eq. 15)", "D [cm]"),
        ("force", "Force sensor F (Eq. 16)", "F [N]"),
        ("interaction", "Interaction output u^I (Eq. 17)", "u^I"),
        ("rho", "Interaction weight ρ (Eq. 18)", "ρ"),
    ];
    let path = run_dir.join("signals.png");
    let root = canvas(&path, (1600, 1300), title)?;
    let panels = root.split_evenly((signals.len(), 2));
    for (row, (column, caption, unit)) in signals.iter().enumerate() {
        let values = [
            table.floats(&format!("{column}_x"))?,
            table.floats(&format!("{column}_y"))?,
            table.floats(&format!("{column}_z"))?,
        ];
        for (j, name) in ["P", "Q"].iter().enumerate() {
            let rows: Vec<usize> = (0..table.height()).filter(|&r| agent[r] == *name).collect();
            let mut lines = Vec::new();
            for (i, coordinate) in ["x", "y", "z"].iter().enumerate() {
                let points: Vec<(f64, f64)> =
                    rows.iter().map(|&r| (time[r], values[i][r])).collect();
                if points.iter().any(|p| p.1 != 0.0) {
                    lines.push(Line {
                        label: coordinate.to_string(),
                        colour: COORDINATE_COLOURS[i],
                        points,
                        dashed: false,
                        width: 1,
                    });
                }
            }
            line_panel(
                &panels[row * 2 + j],
                &path,
                (
                    &format!("Agent {name}: {caption}"),
                    "time [s] (trials of 5 s end to end; 0–5 s control)",
                    unit,
                ),
                &lines,
                &[],
                SeriesLabelPosition::UpperRight,
            )?;
        }
    }
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    drop(panels);
    drop(root);
    Ok(path)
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

/// One series of the sweep plot: an agent and, for 2-D grids, a value of
/// the second axis.
struct SweepSeries {
    label: String,
    colour: RGBColor,
    dashed: bool,
    /// (x, mean, ci_low, ci_high, converged fraction, force control, force final)
    points: Vec<[f64; 7]>,
}

/// `summary.png` from `summary.parquet` alone: mean trials-to-learn against
/// the first grid axis with 95 % Student-t error bars (Fig. 3D), the
/// converged fraction, and mean peak force before and after learning; one
/// line per agent and, for a second grid axis, per value of it. The axis
/// names and the log-x option come from the file's metadata.
pub fn plot_sweep(run_dir: &Path, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    let summary_path = run_dir.join("summary.parquet");
    let table = Table::read(&summary_path)?;
    let metadata = crate::tables::read_parquet_metadata(&summary_path)
        .map_err(|e| PlotError::Table(e.to_string()))?;
    let meta = |key: &str| {
        metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    };
    let axes: Vec<String> = meta("idmp.grid_axes")
        .and_then(|v| serde_json::from_str(&v).ok())
        .unwrap_or_default();
    let log_x = meta("idmp.log_x").is_some_and(|v| v == "true");
    let rows = table.height();
    let agent = table.strings("agent")?;
    let x: Vec<f64> = match axes.first() {
        Some(name) => table
            .floats(name)
            .unwrap_or_else(|_| (0..rows).map(|r| (r / 2) as f64).collect()),
        None => vec![0.0; rows],
    };
    let family: Vec<String> = match axes.get(1) {
        Some(name) => table
            .floats(name)
            .map(|v| v.iter().map(|f| format!("{name} = {f}")).collect())
            .or_else(|_| {
                table
                    .strings(name)
                    .map(|v| v.iter().map(|s| format!("{name} = {s}")).collect())
            })?,
        None => vec![String::new(); rows],
    };
    let columns = [
        "mean",
        "ci_low",
        "ci_high",
        "converged_fraction",
        "mean_peak_force_control",
        "mean_peak_force_final",
    ]
    .iter()
    .map(|c| table.floats(c))
    .collect::<Result<Vec<_>, _>>()?;
    let mut series: Vec<SweepSeries> = Vec::new();
    for r in 0..rows {
        let label = if family[r].is_empty() {
            format!("agent {}", agent[r])
        } else {
            format!("agent {}, {}", agent[r], family[r])
        };
        let index = match series.iter().position(|s| s.label == label) {
            Some(i) => i,
            None => {
                let j = usize::from(agent[r] == "Q");
                let k = series.len() / 2;
                series.push(SweepSeries {
                    label,
                    colour: if axes.len() > 1 {
                        FAMILY_COLOURS[(k * 2 + j) % FAMILY_COLOURS.len()]
                    } else {
                        AGENT_COLOURS[j]
                    },
                    dashed: j == 1,
                    points: Vec::new(),
                });
                series.len() - 1
            }
        };
        series[index].points.push([
            x[r],
            columns[0][r],
            columns[1][r],
            columns[2][r],
            columns[3][r],
            columns[4][r],
            columns[5][r],
        ]);
    }
    let x_name = axes
        .first()
        .cloned()
        .unwrap_or_else(|| "(no grid axis)".into());
    let path = run_dir.join("summary.png");
    let written = path.clone();
    let root = canvas(&path, (1500, 1000), title)?;
    let (top, bottom) = root.split_vertically(560);
    let lower = bottom.split_evenly((1, 2));
    draw_trials_panel(&top, &path, &series, &x_name, log_x)?;
    let fraction_lines: Vec<Line> = series
        .iter()
        .map(|s| Line {
            label: s.label.clone(),
            colour: s.colour,
            points: s.points.iter().map(|p| (p[0], p[4])).collect(),
            dashed: s.dashed,
            width: 2,
        })
        .collect();
    line_panel(
        &lower[0],
        &path,
        ("Converged fraction", &x_name, "converged / sessions"),
        &fraction_lines,
        &[],
        SeriesLabelPosition::LowerRight,
    )?;
    let mut force_lines = Vec::new();
    for s in &series {
        force_lines.push(Line {
            label: format!("{} control", s.label),
            colour: lighter(s.colour),
            points: s.points.iter().map(|p| (p[0], p[5])).collect(),
            dashed: true,
            width: 2,
        });
        force_lines.push(Line {
            label: format!("{} final", s.label),
            colour: s.colour,
            points: s.points.iter().map(|p| (p[0], p[6])).collect(),
            dashed: false,
            width: 2,
        });
    }
    line_panel(
        &lower[1],
        &path,
        (
            "Mean peak force before and after learning",
            &x_name,
            "peak force [N]",
        ),
        &force_lines,
        &[],
        SeriesLabelPosition::UpperRight,
    )?;
    root.present()
        .map_err(|e| draw_error(&path)(e.to_string()))?;
    Ok(vec![written])
}

fn draw_trials_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    path: &Path,
    series: &[SweepSeries],
    x_name: &str,
    log_x: bool,
) -> Result<(), PlotError> {
    let err = draw_error(path);
    let xs = || series.iter().flat_map(|s| s.points.iter().map(|p| p[0]));
    let ys = || {
        series
            .iter()
            .flat_map(|s| s.points.iter().flat_map(|p| [p[1], p[2], p[3]]))
    };
    let y_range = padded_range(ys().chain([0.0]));
    let caption = "Mean trials to learn, 95 % confidence interval of the mean (Fig. 3D)";
    let y_label = "learning trials";
    macro_rules! draw_with {
        ($chart:expr) => {{
            let mut chart = $chart.map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(x_name)
                .y_desc(y_label)
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .label_style((FAMILY, 13))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            for s in series {
                let style = s.colour.stroke_width(2);
                let points: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .filter(|p| p[1].is_finite())
                    .map(|p| (p[0], p[1]))
                    .collect();
                let colour = s.colour;
                if s.dashed {
                    chart.draw_series(DashedLineSeries::new(points.clone(), 8, 5, style))
                } else {
                    chart.draw_series(LineSeries::new(points.clone(), style))
                }
                .map_err(|e| err(e.to_string()))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .filter(|p| p[1].is_finite() && p[2].is_finite() && p[3].is_finite())
                            .map(|p| {
                                ErrorBar::new_vertical(
                                    p[0],
                                    p[2],
                                    p[1],
                                    p[3],
                                    colour.stroke_width(2),
                                    10,
                                )
                            }),
                    )
                    .map_err(|e| err(e.to_string()))?;
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                    .map_err(|e| err(e.to_string()))?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FAMILY, 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }};
    }
    let builder = |area| {
        let mut b = ChartBuilder::on(area);
        b.caption(caption, (FAMILY, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(64);
        b
    };
    if log_x {
        let positive: Vec<f64> = xs().filter(|v| *v > 0.0).collect();
        let low = positive.iter().copied().fold(f64::INFINITY, f64::min);
        let high = positive.iter().copied().fold(0.0, f64::max);
        let (low, high) = if low.is_finite() {
            (low / 1.3, high * 1.3)
        } else {
            (0.1, 10.0)
        };
        draw_with!(builder(area).build_cartesian_2d((low..high).log_scale(), y_range));
    } else {
        let x_range = padded_range(xs());
        let x_range = (x_range.start - 0.03 * (x_range.end - x_range.start))..x_range.end;
        draw_with!(builder(area).build_cartesian_2d(x_range, y_range));
    }
    Ok(())
}
