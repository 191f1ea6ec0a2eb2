//! `trajectories.png`: planned, control and learned paths with the obstacles.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{
    AGENT_COLOURS, Line, PlotError, Table, blank, canvas, draw_error, lighter, line_panel, save_png,
};
use crate::sim::COORDINATE_NAMES;
use crate::tables::columns;

fn any_nonzero(values: &[f64]) -> bool {
    values.iter().any(|v| v.is_finite() && *v != 0.0)
}
/// The outline of each shaped obstacle projected onto the x–`axis` plane
/// (docs/model.md §9): a sphere's circle; a box's rectangle; a cylinder's
/// circle seen from above (x–y), its rectangle from the side (x–z). Points
/// have none (they are drawn as markers). Tables without shape columns
/// hold points only.
fn outlines(
    obstacles: &Table,
    centre: &[Vec<f64>; 3],
    axis: usize,
) -> Result<Vec<Vec<(f64, f64)>>, PlotError> {
    let Ok(shape) = obstacles.strings(columns::SHAPE) else {
        return Ok(Vec::new());
    };
    let radius = obstacles.floats(columns::RADIUS)?;
    let half = obstacles.float_columns(columns::HALF_SIZES)?;
    let half_height = obstacles.floats(columns::HALF_HEIGHT)?;
    let circle = |cx: f64, cy: f64, r: f64| -> Vec<(f64, f64)> {
        (0..=64)
            .map(|k| {
                let t = k as f64 / 64.0 * std::f64::consts::TAU;
                (cx + r * t.cos(), cy + r * t.sin())
            })
            .collect()
    };
    let rectangle = |cx: f64, cy: f64, hx: f64, hy: f64| -> Vec<(f64, f64)> {
        vec![
            (cx - hx, cy - hy),
            (cx + hx, cy - hy),
            (cx + hx, cy + hy),
            (cx - hx, cy + hy),
            (cx - hx, cy - hy),
        ]
    };
    Ok((0..obstacles.height())
        .filter_map(|r| {
            let (cx, cy) = (centre[0][r], centre[axis][r]);
            match shape[r].as_str() {
                "sphere" => Some(circle(cx, cy, radius[r])),
                "box" => Some(rectangle(cx, cy, half[0][r], half[axis][r])),
                "cylinder" if axis == 1 => Some(circle(cx, cy, radius[r])),
                "cylinder" => Some(rectangle(cx, cy, radius[r], half_height[r])),
                _ => None,
            }
        })
        .collect())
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
    let trial = table.floats(columns::TRIAL)?;
    let agent = table.strings(columns::AGENT)?;
    let position = table.float_columns(columns::xyz(columns::POSITION))?;
    let planned = table.float_columns(columns::xyz(columns::PLANNED))?;
    let obstacle_xyz = obstacles.float_columns(columns::OBSTACLE_COORDINATES)?;
    // The recordings fitted agents' weights come from, if any.
    let demonstrations = run_dir.join("demonstrations.parquet");
    let demonstrations = if demonstrations.exists() {
        let table = Table::read(&demonstrations)?;
        let agent = table.strings(columns::AGENT)?;
        let xyz = table.float_columns(columns::OBSTACLE_COORDINATES)?;
        Some((agent, xyz))
    } else {
        None
    };
    let last_trial = trial.iter().copied().fold(0.0, f64::max);
    let slice = |name: &str, t: f64| TraceSlice {
        rows: (0..table.height())
            .filter(|&r| agent[r] == name && trial[r] == t)
            .collect(),
    };
    let uses_z =
        any_nonzero(&position[2]) || any_nonzero(&planned[2]) || any_nonzero(&obstacle_xyz[2]);
    let views: Vec<(usize, &str)> = if uses_z {
        vec![(1, COORDINATE_NAMES[1]), (2, COORDINATE_NAMES[2])]
    } else {
        vec![(1, COORDINATE_NAMES[1])]
    };
    let path = run_dir.join("trajectories.png");
    let size = (1400, 520 * views.len() as u32);
    let mut pixels = blank(size);
    let root = canvas(&mut pixels, &path, size, title)?;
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
        if let Some((agent, xyz)) = &demonstrations {
            for (j, name) in ["P", "Q"].iter().enumerate() {
                let points: Vec<(f64, f64)> = (0..agent.len())
                    .filter(|&r| agent[r] == *name)
                    .map(|r| (xyz[0][r], xyz[*axis][r]))
                    .collect();
                if !points.is_empty() {
                    lines.push(Line {
                        label: format!("{name} demonstration"),
                        colour: [RGBColor(44, 160, 44), RGBColor(148, 103, 189)][j],
                        points,
                        dashed: true,
                        width: 1,
                    });
                }
            }
        }
        let markers: Vec<(f64, f64)> = (0..obstacles.height())
            .map(|r| (obstacle_xyz[0][r], obstacle_xyz[*axis][r]))
            .collect();
        for (r, outline) in outlines(&obstacles, &obstacle_xyz, *axis)?
            .into_iter()
            .enumerate()
        {
            lines.push(Line {
                label: if r == 0 {
                    "obstacle surface".into()
                } else {
                    String::new()
                },
                colour: BLACK,
                points: outline,
                dashed: false,
                width: 2,
            });
        }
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
    save_png(&path, &pixels, size)?;
    Ok(path)
}
