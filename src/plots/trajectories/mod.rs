//! `trajectories.*`: both agents' paths of every trial in one frame (a map
//! at true aspect, or with its stretch said), the carried object at a few
//! moments, start and end marks, direction arrows, the obstacles with
//! their touch radius Θ_T; and the path panels the paper layouts reuse.

mod path;

use std::path::Path;

use super::figure::{Figure, Row};
use super::style::{self, AGENT_COLOUR, Phase, PrintWidth, tint};
use super::{PlotError, RunInfo, Table, Traces};
use crate::sim::{Shape as ObstacleShape, ShapeKind};
use crate::tables::columns;

pub use crate::tables::TOUCH_THRESHOLD_KEY;
pub use path::{Trials, View, path_panel};

/// Most learning trials drawn in one panel (evenly chosen, the first and
/// the last always), so that a long run stays readable and its SVG small.
pub const MAX_LEARNING_TRIALS_DRAWN: usize = 12;

/// A run's obstacles and touch radius, from `obstacles.parquet`.
pub struct Scene {
    /// Centre and shape of each obstacle.
    pub obstacles: Vec<([f64; 3], ObstacleShape)>,
    /// Θ_T, cm, if the table records it.
    pub touch_threshold: Option<f64>,
}

impl Scene {
    /// Reads `obstacles.parquet` of `run_dir` (a folder of an older idmp
    /// without shapes or Θ_T gets points and no touch radius).
    pub fn read(run_dir: &Path, _traces: &Traces) -> Result<Self, PlotError> {
        let path = run_dir.join("obstacles.parquet");
        let table = Table::read(&path)?;
        let centre = table.float_columns(columns::OBSTACLE_COORDINATES)?;
        let shapes: Vec<ObstacleShape> = if table.has(columns::SHAPE) {
            let shape = table.strings(columns::SHAPE)?;
            let radius = table.floats(columns::RADIUS)?;
            let half = table.float_columns(columns::HALF_SIZES)?;
            let half_height = table.floats(columns::HALF_HEIGHT)?;
            (0..table.height())
                .map(|r| match ShapeKind::from_name(&shape[r]) {
                    Some(ShapeKind::Sphere) => Ok(ObstacleShape::Sphere { radius: radius[r] }),
                    Some(ShapeKind::Cuboid) => Ok(ObstacleShape::Cuboid {
                        half_sizes: [half[0][r], half[1][r], half[2][r]],
                    }),
                    Some(ShapeKind::Cylinder) => Ok(ObstacleShape::Cylinder {
                        radius: radius[r],
                        half_height: half_height[r],
                    }),
                    Some(ShapeKind::Point) => Ok(ObstacleShape::Point),
                    None => Err(PlotError::Table(format!(
                        "{}: row {r}: shape `{}` is none of {}",
                        path.display(),
                        shape[r],
                        ShapeKind::ALL.map(ShapeKind::name).join(", ")
                    ))),
                })
                .collect::<Result<_, _>>()?
        } else {
            vec![ObstacleShape::Point; table.height()]
        };
        let touch_threshold = Self::touch_threshold_of(run_dir);
        Ok(Self {
            obstacles: (0..table.height())
                .map(|r| ([centre[0][r], centre[1][r], centre[2][r]], shapes[r]))
                .collect(),
            touch_threshold,
        })
    }
}

impl Scene {
    /// Θ_T recorded in `obstacles.parquet` of `run_dir`, if any.
    pub fn touch_threshold_of(run_dir: &Path) -> Option<f64> {
        crate::tables::read_parquet_metadata(&run_dir.join("obstacles.parquet"))
            .ok()?
            .iter()
            .find(|(k, _)| k == TOUCH_THRESHOLD_KEY)
            .and_then(|(_, v)| v.parse().ok())
    }
}

/// A circle's points.
fn circle(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|k| {
            let t = k as f64 / 72.0 * std::f64::consts::TAU;
            (c.0 + r * t.cos(), c.1 + r * t.sin())
        })
        .collect()
}

/// A rectangle of half sizes `h`, its corners rounded by `round`.
fn rounded_rectangle(c: (f64, f64), h: (f64, f64), round: f64) -> Vec<(f64, f64)> {
    if round <= 0.0 {
        return vec![
            (c.0 - h.0, c.1 - h.1),
            (c.0 + h.0, c.1 - h.1),
            (c.0 + h.0, c.1 + h.1),
            (c.0 - h.0, c.1 + h.1),
            (c.0 - h.0, c.1 - h.1),
        ];
    }
    let mut points = Vec::new();
    let corners = [
        (1.0, 1.0, 0.0),
        (-1.0, 1.0, 0.25),
        (-1.0, -1.0, 0.5),
        (1.0, -1.0, 0.75),
    ];
    for (sx, sy, start) in corners {
        for k in 0..=18 {
            let t = (start + k as f64 / 18.0 * 0.25) * std::f64::consts::TAU;
            points.push((
                c.0 + sx * h.0 + round * t.cos(),
                c.1 + sy * h.1 + round * t.sin(),
            ));
        }
    }
    points.push(points[0]);
    points
}

/// The silhouette of an obstacle seen along the view's missing axis,
/// grown by `grow` cm (0: its surface; Θ_T: where A_T = 1), or None for
/// a point's surface. Exhaustive over the shapes (docs/model.md §9).
pub fn silhouette(
    centre: [f64; 3],
    shape: ObstacleShape,
    axes: (usize, usize),
    grow: f64,
) -> Option<Vec<(f64, f64)>> {
    let c = (centre[axes.0], centre[axes.1]);
    let top_view = axes == (0, 1);
    match shape {
        ObstacleShape::Point if grow > 0.0 => Some(circle(c, grow)),
        ObstacleShape::Point => None,
        ObstacleShape::Sphere { radius } => Some(circle(c, radius + grow)),
        ObstacleShape::Cuboid { half_sizes } => Some(rounded_rectangle(
            c,
            (half_sizes[axes.0], half_sizes[axes.1]),
            grow,
        )),
        ObstacleShape::Cylinder { radius, .. } if top_view => Some(circle(c, radius + grow)),
        ObstacleShape::Cylinder {
            radius,
            half_height,
        } => Some(rounded_rectangle(c, (radius, half_height), grow)),
    }
}

/// The trials a path panel draws: the control trial, up to
/// [`MAX_LEARNING_TRIALS_DRAWN`] learning trials and the last.
pub fn drawn_trials(trials: usize) -> Vec<usize> {
    if trials <= 2 {
        return (0..trials).collect();
    }
    let learning = trials - 2;
    let mut chosen = vec![0];
    if learning <= MAX_LEARNING_TRIALS_DRAWN {
        chosen.extend(1..trials - 1);
    } else {
        let n = MAX_LEARNING_TRIALS_DRAWN;
        chosen.extend((0..n).map(|k| 1 + (k * (learning - 1)) / (n - 1)));
        chosen.dedup();
    }
    chosen.push(trials - 1);
    chosen
}

/// The phase of trial `t` of a run of `trials` trials.
pub fn phase_of(t: usize, trials: usize) -> Phase {
    if t == 0 {
        Phase::Control
    } else if t + 1 == trials {
        Phase::After
    } else {
        Phase::Learning
    }
}

/// Colour of agent `j` in trial `t` of `trials`: learning trials are
/// lighter the earlier they are (from 70 % to 20 % white).
pub fn trial_colour(j: usize, t: usize, trials: usize) -> style::Rgb {
    match phase_of(t, trials) {
        Phase::Learning => {
            let learning = (trials - 2).max(1) as f64;
            tint(
                AGENT_COLOUR[j],
                0.7 - 0.5 * (t - 1) as f64 / (learning - 1.0).max(1.0),
            )
        }
        Phase::Planned | Phase::Control | Phase::After => AGENT_COLOUR[j],
    }
}

/// Whether a view along `axis` shows anything: the paths span at least
/// 1 cm along it, and differ along it (between the agents, or between
/// trials) by at least 0.5 cm somewhere. Else its views are left out as
/// degenerate (every path one line).
pub fn varies(traces: &Traces, position: &[Vec<f64>; 3], axis: usize) -> bool {
    let reference = traces.rows(0, 0);
    let differs = (0..2).any(|j| {
        (0..traces.trials()).any(|t| {
            traces
                .rows(j, t)
                .iter()
                .zip(reference)
                .any(|(&r, &r0)| (position[axis][r] - position[axis][r0]).abs() >= 0.5)
        })
    });
    differs && spans(traces, position, axis)
}

/// Whether the paths span at least 1 cm along `axis`.
fn spans(traces: &Traces, position: &[Vec<f64>; 3], axis: usize) -> bool {
    let (low, high) = (0..2)
        .flat_map(|j| (0..traces.trials()).flat_map(move |t| traces.rows(j, t).iter().copied()))
        .map(|r| position[axis][r])
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    high - low >= 1.0
}

/// The figure `trajectories.*` shows: both agents in one frame per view
/// (x–y; x–z when the paths vary in z by a centimetre or more), every
/// trial drawn (see [`path_panel`]).
pub fn figure(traces: &Traces, scene: &Scene, info: &RunInfo) -> Result<Figure, PlotError> {
    let width = PrintWidth::TwoColumns;
    let position = traces.xyz(columns::POSITION)?;
    let mut views = vec![View::Plane(1)];
    if varies(traces, &position, 2) {
        views.push(View::Plane(2));
    }
    let mut rows = Vec::new();
    for (k, view) in views.iter().enumerate() {
        let (panel, height) =
            path_panel(traces, scene, &[0, 1], *view, &Trials::Every, width.cm())?;
        let letter = if views.len() > 1 { ["A", "B"][k] } else { "" };
        rows.push(Row::of(height, vec![panel.letter(letter)]));
    }
    let left_out = if views.len() > 1 {
        ""
    } else if spans(traces, &position, 2) {
        " The x–z view is left out: z is the same (within 0.5 cm) for both agents in every trial."
    } else {
        " The x–z view is left out: the paths vary by less than 1 cm in z."
    };
    Ok(Figure {
        name: super::TRAJECTORIES.into(),
        title: info.title(),
        caption: format!("{}\n\n{}{left_out}", info.caption(), PATH_ENCODING,),
        width,
        rows,
    }
    .tidy())
}

/// How a path panel is drawn, for captions.
pub const PATH_ENCODING: &str = "Paths of P (blue) and Q (vermillion) in one frame, at true aspect unless an axis says it is drawn stretched. Dotted: planned path yₚ of the control trial; dashed: control trial (before learning); thin solid: learning trials, lighter the earlier; thick solid: the last trial (after learning). Ring: start; dot: end; arrowheads: direction of movement. Grey segments: the carried object (the spring between P and Q) at five moments of the last trial. Grey shapes: obstacles (a cross: a point obstacle); the thin grey outline around each: the touch radius Θₜ (Aₜ = 1 inside, Eq. 12).";

/// `trajectories_figure(run_dir, title)`: [`figure`] of a run folder.
pub fn trajectories_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let traces = Traces::read(run_dir)?;
    let scene = Scene::read(run_dir, &traces)?;
    figure(&traces, &scene, &RunInfo::read(run_dir, title))
}
