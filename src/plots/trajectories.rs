//! `trajectories.png`: planned, control and learned paths with the obstacles.

use std::path::{Path, PathBuf};

use super::chart::{Axis, Dash, Figure, Marker, PALETTE, Panel, Series, render};
use super::{PlotError, Table};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES, ShapeKind};
use crate::tables::columns;

fn any_nonzero(values: &[f64]) -> bool {
    values.iter().any(|v| v.is_finite() && *v != 0.0)
}
/// An obstacle's row in `obstacles.parquet` and its outline's points.
type Outline = (usize, Vec<(f64, f64)>);

/// The outline of each shaped obstacle projected onto the x–`axis` plane
/// (docs/model.md §9): a sphere's circle; a box's rectangle; a cylinder's
/// circle seen from above (x–y), its rectangle from the side (x–z). Points
/// have none (they are drawn as markers). Tables without shape columns
/// hold points only.
fn outlines(
    obstacles: &Table,
    centre: &[Vec<f64>; 3],
    axis: usize,
) -> Result<Vec<Outline>, PlotError> {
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
            match ShapeKind::from_name(&shape[r])? {
                ShapeKind::Point => None,
                ShapeKind::Sphere => Some(circle(cx, cy, radius[r])),
                ShapeKind::Cuboid => Some(rectangle(cx, cy, half[0][r], half[axis][r])),
                ShapeKind::Cylinder if axis == 1 => Some(circle(cx, cy, radius[r])),
                ShapeKind::Cylinder => Some(rectangle(cx, cy, radius[r], half_height[r])),
            }
            .map(|points| (r, points))
        })
        .collect())
}

/// The figure `trajectories.png` shows, from `traces.parquet` and
/// `obstacles.parquet`: per agent (columns) and view (rows: x–y, and x–z
/// when z varies), the planned path (y_p of the control trial, dashed), the
/// control trial and the last trial (after learning), any demonstration,
/// and the obstacles near that agent's path (centres and outlines). Each
/// panel's y axis fits its own agent, so centimetre effects stay visible
/// beside a 50 cm separation.
pub fn trajectories_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let table = Table::read(&run_dir.join("traces.parquet"))?;
    let obstacles = Table::read(&run_dir.join("obstacles.parquet"))?;
    let trial = table.floats(columns::TRIAL)?;
    let agent = table.strings(columns::AGENT)?;
    let position = table.float_columns(columns::xyz(columns::POSITION))?;
    let planned = table.float_columns(columns::xyz(columns::PLANNED))?;
    let obstacle_xyz = obstacles.float_columns(columns::OBSTACLE_COORDINATES)?;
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
    let uses_z =
        any_nonzero(&position[2]) || any_nonzero(&planned[2]) || any_nonzero(&obstacle_xyz[2]);
    let views: Vec<usize> = if uses_z { vec![1, 2] } else { vec![1] };
    let mut panels = Vec::new();
    for &axis in &views {
        let outline = outlines(&obstacles, &obstacle_xyz, axis)?;
        for (j, name) in AGENT_NAMES.iter().enumerate() {
            let points = |t: f64, source: &[Vec<f64>; 3]| -> Vec<(f64, f64)> {
                (0..table.height())
                    .filter(|&r| agent[r] == *name && trial[r] == t)
                    .map(|r| (source[0][r], source[axis][r]))
                    .collect()
            };
            let mut series = vec![
                Series::line(
                    "planned y_p (control trial)",
                    (90, 90, 90),
                    Dash::Dashed,
                    points(0.0, &planned),
                ),
                Series::line(
                    "control (trial 0)",
                    PALETTE[3],
                    Dash::Solid,
                    points(0.0, &position),
                ),
                {
                    let mut s = Series::line(
                        format!("after learning (trial {last_trial})"),
                        PALETTE[j],
                        Dash::Solid,
                        points(last_trial, &position),
                    );
                    s.width = 3;
                    s
                },
            ];
            if let Some((demo_agent, xyz)) = &demonstrations {
                let points: Vec<(f64, f64)> = (0..demo_agent.len())
                    .filter(|&r| demo_agent[r] == *name)
                    .map(|r| (xyz[0][r], xyz[axis][r]))
                    .collect();
                if !points.is_empty() {
                    series.push(Series::line(
                        "demonstration",
                        PALETTE[2],
                        Dash::Dotted,
                        points,
                    ));
                }
            }
            // Obstacles within reach of this agent's path (25 cm beyond
            // what it covers on this axis).
            let (low, high) = series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            let near = |r: usize| {
                obstacle_xyz[axis][r] >= low - 25.0 && obstacle_xyz[axis][r] <= high + 25.0
            };
            let shown: Vec<usize> = (0..obstacles.height()).filter(|&r| near(r)).collect();
            if !shown.is_empty() {
                let mut centres = Series::line(
                    "obstacle centre",
                    (0, 0, 0),
                    Dash::None,
                    shown
                        .iter()
                        .map(|&r| (obstacle_xyz[0][r], obstacle_xyz[axis][r]))
                        .collect(),
                );
                centres.marker = Marker::Cross;
                series.push(centres);
            }
            let mut first = true;
            for (r, points) in &outline {
                if near(*r) {
                    series.push(Series::line(
                        if first { "obstacle surface" } else { "" },
                        (0, 0, 0),
                        Dash::Solid,
                        points.clone(),
                    ));
                    first = false;
                }
            }
            let values = |k: usize| -> Vec<f64> {
                series
                    .iter()
                    .flat_map(|s| s.points.iter().map(move |p| if k == 0 { p.0 } else { p.1 }))
                    .collect()
            };
            let hidden = obstacles.height() - shown.len();
            panels.push(Panel {
                title: format!("{name}: path in the x–{} plane", COORDINATE_NAMES[axis]),
                x: Axis::fit("x [cm]", values(0).into_iter(), 1.0),
                y: Axis::fit(
                    format!("{} [cm]", COORDINATE_NAMES[axis]),
                    values(1).into_iter(),
                    2.0,
                ),
                series,
                markings: Vec::new(),
                note: {
                    let mut note = String::from(
                        "a vertical end is the agent\nsettling at its goal after\nthe ramp (n > T)",
                    );
                    if hidden > 0 {
                        note.push_str(&format!(
                            "\n{hidden} obstacle(s) near the\nother agent not shown"
                        ));
                    }
                    note
                },
            });
        }
    }
    Ok(Figure {
        title: title.to_string(),
        size: (1800, 460 * views.len() as u32),
        grid: (views.len(), 2),
        panels,
    }
    .tidy())
}

/// `trajectories.png` ([`trajectories_figure`]).
pub fn plot_trajectories(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    render(
        &trajectories_figure(run_dir, title)?,
        &run_dir.join("trajectories.png"),
    )
}
