//! `summary.png` of a sweep: trials to learn with confidence intervals,
//! converged fraction and peak force against the grid.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    AGENT_COLOURS, FAMILY, Line, PlotError, Table, blank, canvas, draw_error, lighter, line_panel,
    padded_range, save_png, tick,
};
use crate::tables::columns;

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
    let agent = table.strings(columns::AGENT)?;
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
    let stats = [
        columns::MEAN,
        columns::CI_LOW,
        columns::CI_HIGH,
        columns::CONVERGED_FRACTION,
        columns::MEAN_PEAK_FORCE_CONTROL,
        columns::MEAN_PEAK_FORCE_FINAL,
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
            stats[0][r],
            stats[1][r],
            stats[2][r],
            stats[3][r],
            stats[4][r],
            stats[5][r],
        ]);
    }
    let x_name = axes
        .first()
        .cloned()
        .unwrap_or_else(|| "(no grid axis)".into());
    let path = run_dir.join("summary.png");
    let written = path.clone();
    let size = (1500, 1000);
    let mut pixels = blank(size);
    let root = canvas(&mut pixels, &path, size, title)?;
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
    drop((top, bottom, lower, root));
    save_png(&path, &pixels, size)?;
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
