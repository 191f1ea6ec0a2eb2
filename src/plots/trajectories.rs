//! `trajectories.*`: both agents' paths of every trial in one frame (a map
//! at true aspect, or with its stretch said), the carried object at a few
//! moments, start and end marks, direction arrows, the obstacles with
//! their touch radius Θ_T; and the path panels the paper layouts reuse.

use std::path::Path;

use super::figure::{
    AXIS_ROOM_CM, Axis, Dash, Figure, HEADER_CM, Marker, Panel, PanelKind, Role, Row, Series, Shape,
};
use super::style::{self, AGENT_COLOUR, NEUTRAL, Phase, PrintWidth, symbol, tint};
use super::{PlotError, RunInfo, Table, Traces};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES, Shape as ObstacleShape, ShapeKind};
use crate::tables::columns;

pub use crate::tables::TOUCH_THRESHOLD_KEY;

/// Most learning trials drawn in one panel (evenly chosen, the first and
/// the last always), so that a long run stays readable and its SVG small.
pub const MAX_LEARNING_TRIALS_DRAWN: usize = 12;

/// Moments of the after-learning trial at which the object is drawn
/// (shares of the trial).
const OBJECT_MOMENTS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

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

/// Which trials a path panel draws.
#[derive(Clone, Debug)]
pub enum Trials {
    /// Planned, control, learning (lighter = earlier) and after learning.
    Every,
    /// Exactly these trials (the paper's Fig. 4B: T0–T5), each with its
    /// phase's dash.
    These(Vec<usize>),
}

/// A view of the paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// x against `axis` (1: y, 2: z), a map.
    Plane(usize),
    /// The 3-D view.
    Space,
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

/// A path panel: the agents `agents` in one frame, the trials chosen,
/// start ring and end dot, arrows along the path, the object between P
/// and Q at a few moments of the last trial drawn, and the obstacles with
/// Θ_T. `width_cm` is the panel's print width (a map's height follows).
/// Returns the panel and the height its row needs, cm.
pub fn path_panel(
    traces: &Traces,
    scene: &Scene,
    agents: &[usize],
    view: View,
    trials: &Trials,
    width_cm: f64,
) -> Result<(Panel, f64), PlotError> {
    let position = traces.xyz(columns::POSITION)?;
    let planned = traces.xyz(columns::PLANNED)?;
    let n = traces.trials();
    let chosen = match trials {
        Trials::Every => drawn_trials(n),
        Trials::These(t) => t.iter().copied().filter(|t| *t < n).collect(),
    };
    let axes = match view {
        View::Plane(axis) => (0, axis),
        View::Space => (0, 1),
    };
    let point = |source: &[Vec<f64>; 3], r: usize| (source[axes.0][r], source[axes.1][r]);
    let point3 = |source: &[Vec<f64>; 3], r: usize| [source[0][r], source[1][r], source[2][r]];
    let mut series = Vec::new();
    let mut shapes = Vec::new();
    let last = chosen.last().copied().unwrap_or(0);
    for &j in agents {
        let colour = AGENT_COLOUR[j];
        // The planned path y_p of the control trial.
        let rows = traces.rows(j, 0);
        let mut plan = Series::line("", colour, Phase::Planned.dash(), Vec::new())
            .width(Phase::Planned.width());
        if view == View::Space {
            plan.points3 = rows.iter().map(|&r| point3(&planned, r)).collect();
        } else {
            plan.points = rows.iter().map(|&r| point(&planned, r)).collect();
        }
        series.push(plan);
        for &t in &chosen {
            let phase = match trials {
                Trials::Every => phase_of(t, n),
                Trials::These(_) => phase_of(t, n),
            };
            let rows = traces.rows(j, t);
            let mut line = Series::line("", trial_colour(j, t, n), phase.dash(), Vec::new())
                .width(phase.width());
            if view == View::Space {
                line.points3 = rows.iter().map(|&r| point3(&position, r)).collect();
            } else {
                line.points = rows.iter().map(|&r| point(&position, r)).collect();
            }
            series.push(line);
        }
        // Start (ring) of the first trial drawn, end (dot) of the last.
        let (first_rows, last_rows) = (traces.rows(j, chosen[0]), traces.rows(j, last));
        if let (Some(&a), Some(&b)) = (first_rows.first(), last_rows.last()) {
            let mut start = Series::markers(
                format!("{} start", AGENT_NAMES[j]),
                colour,
                Marker::Ring,
                Vec::new(),
            );
            let mut end = Series::markers(
                format!("{} end", AGENT_NAMES[j]),
                colour,
                Marker::Dot,
                Vec::new(),
            );
            if view == View::Space {
                start.points3 = vec![point3(&position, a)];
                end.points3 = vec![point3(&position, b)];
            } else {
                start.points = vec![point(&position, a)];
                end.points = vec![point(&position, b)];
            }
            series.push(start);
            series.push(end);
        }
        // Arrows along the control and the last trial.
        if view != View::Space {
            for &t in [chosen[0], last]
                .iter()
                .collect::<std::collections::BTreeSet<_>>()
            {
                let rows = traces.rows(j, t);
                for share in [0.35, 0.7] {
                    if rows.len() < 4 {
                        continue;
                    }
                    let k = ((rows.len() - 2) as f64 * share) as usize;
                    let (a, b) = (point(&position, rows[k]), point(&position, rows[k + 1]));
                    // The direction over a few samples (one may not move).
                    let ahead = point(&position, rows[(k + 10).min(rows.len() - 1)]);
                    let direction = if ahead != a {
                        (ahead.0 - a.0, ahead.1 - a.1)
                    } else {
                        (b.0 - a.0, b.1 - a.1)
                    };
                    if direction != (0.0, 0.0) {
                        shapes.push(Shape::Arrow {
                            at: a,
                            direction,
                            colour: trial_colour(j, t, n),
                        });
                    }
                }
            }
        }
    }
    // The object between the agents at a few moments of the last trial.
    if agents.len() == 2 && view != View::Space {
        let (p, q) = (traces.rows(0, last), traces.rows(1, last));
        for share in OBJECT_MOMENTS {
            let k = ((p.len().min(q.len()).saturating_sub(1)) as f64 * share) as usize;
            if let (Some(&a), Some(&b)) = (p.get(k), q.get(k)) {
                shapes.push(Shape::Outline {
                    role: Role::Object,
                    points: vec![point(&position, a), point(&position, b)],
                    colour: NEUTRAL,
                    dash: Dash::Solid,
                    width: style::LINE_PT,
                    fill: None,
                });
            }
        }
    }
    // Obstacles near the paths drawn (25 cm beyond the box they span), and
    // their touch radius.
    let values = |k: usize| -> Vec<f64> { series.iter().flat_map(|s| s.values(k)).collect() };
    let span = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                (l.min(*x), h.max(*x))
            })
    };
    let (xs, ys) = (values(0), values(1));
    let ((x_low, x_high), (y_low, y_high)) = (span(&xs), span(&ys));
    let near = |c: [f64; 3]| {
        c[axes.0] >= x_low - 25.0
            && c[axes.0] <= x_high + 25.0
            && c[axes.1] >= y_low - 25.0
            && c[axes.1] <= y_high + 25.0
    };
    let mut obstacle_points = Vec::new();
    let mut obstacle_points3 = Vec::new();
    let mut hidden = 0;
    for &(centre, shape) in &scene.obstacles {
        if view != View::Space && !near(centre) {
            hidden += 1;
            continue;
        }
        if view == View::Space {
            obstacle_points3.push(centre);
            continue;
        }
        match silhouette(centre, shape, axes, 0.0) {
            Some(points) => shapes.push(Shape::Outline {
                role: Role::Obstacle,
                points,
                colour: NEUTRAL,
                dash: Dash::Solid,
                width: style::THIN_PT,
                fill: Some(style::OBSTACLE_FILL),
            }),
            None => obstacle_points.push((centre[axes.0], centre[axes.1])),
        }
        if let Some(theta) = scene.touch_threshold
            && let Some(points) = silhouette(centre, shape, axes, theta)
        {
            shapes.push(Shape::Outline {
                role: Role::TouchRadius,
                points,
                colour: NEUTRAL,
                dash: Dash::Solid,
                width: style::THIN_PT,
                fill: None,
            });
        }
    }
    // Legend: agents by colour, phases by dash, marks.
    let mut keys: Vec<Series> = agents
        .iter()
        .map(|&j| {
            Series::key(
                AGENT_NAMES[j],
                AGENT_COLOUR[j],
                Dash::Solid,
                style::THICK_PT,
                Marker::None,
            )
        })
        .collect();
    let phases: Vec<Phase> = match trials {
        Trials::Every if n > 2 => vec![
            Phase::Planned,
            Phase::Control,
            Phase::Learning,
            Phase::After,
        ],
        Trials::Every => vec![Phase::Planned, Phase::Control, Phase::After],
        Trials::These(_) => {
            let mut p = vec![Phase::Planned];
            for &t in &chosen {
                let ph = phase_of(t, n);
                if !p.contains(&ph) {
                    p.push(ph);
                }
            }
            p
        }
    };
    for phase in phases {
        let label = match phase {
            Phase::Learning => "learning".to_string(),
            Phase::After => format!("after (T{})", n.saturating_sub(1)),
            Phase::Control => "control (T0)".to_string(),
            Phase::Planned => "planned yₚ".to_string(),
        };
        keys.push(Series::key(
            label,
            NEUTRAL,
            phase.dash(),
            phase.width(),
            Marker::None,
        ));
    }
    keys.push(Series::key(
        "start",
        NEUTRAL,
        Dash::None,
        style::LINE_PT,
        Marker::Ring,
    ));
    keys.push(Series::key(
        "end",
        NEUTRAL,
        Dash::None,
        style::LINE_PT,
        Marker::Dot,
    ));
    if shapes.iter().any(|s| {
        matches!(
            s,
            Shape::Outline {
                role: Role::Object,
                ..
            }
        )
    }) {
        keys.push(Series::key(
            "object",
            NEUTRAL,
            Dash::Solid,
            style::LINE_PT,
            Marker::None,
        ));
    }
    if !obstacle_points.is_empty() || !obstacle_points3.is_empty() {
        let mut centres = Series::markers("obstacle", NEUTRAL, Marker::Cross, obstacle_points);
        centres.points3 = obstacle_points3.clone();
        keys.push(centres);
    } else if shapes.iter().any(|s| {
        matches!(
            s,
            Shape::Outline {
                role: Role::Obstacle,
                ..
            }
        )
    }) {
        keys.push(Series::key(
            "obstacle",
            NEUTRAL,
            Dash::None,
            style::LINE_PT,
            Marker::Square,
        ));
    }
    let touch = shapes.iter().any(|s| {
        matches!(
            s,
            Shape::Outline {
                role: Role::TouchRadius,
                ..
            }
        )
    });
    if touch {
        keys.push(Series::key(
            format!(
                "{} = {} cm",
                symbol::THETA_T,
                super::figure::short_number(scene.touch_threshold.unwrap_or(0.0))
            ),
            NEUTRAL,
            Dash::Solid,
            style::THIN_PT,
            Marker::None,
        ));
    }
    // Start and end labels are per agent in the data, once in the legend.
    for s in series.iter_mut() {
        if s.label.ends_with(" start") || s.label.ends_with(" end") {
            s.label.clear();
        }
    }
    if view != View::Space {
        series.extend(keys);
    } else if !obstacle_points3.is_empty() {
        // The 3-D view shares the legend of the planes beside it.
        let mut centres = Series::markers("", NEUTRAL, Marker::Cross, Vec::new());
        centres.points3 = obstacle_points3.clone();
        series.push(centres);
    }
    let names: Vec<&str> = agents.iter().map(|&j| AGENT_NAMES[j]).collect();
    let (a, b) = (COORDINATE_NAMES[axes.0], COORDINATE_NAMES[axes.1]);
    let mut all_x = xs.clone();
    let mut all_y = ys.clone();
    for shape in &shapes {
        if let Shape::Outline { points, .. } = shape {
            all_x.extend(points.iter().map(|p| p.0));
            all_y.extend(points.iter().map(|p| p.1));
        }
    }
    let mut note = String::new();
    if hidden > 0 {
        note = format!("{hidden} obstacle(s) far from these paths not drawn");
    }
    if let Trials::Every = trials
        && n > 2 + MAX_LEARNING_TRIALS_DRAWN
    {
        note.push_str(&format!(
            "{}{} of {} learning trials drawn",
            if note.is_empty() { "" } else { "\n" },
            MAX_LEARNING_TRIALS_DRAWN,
            n - 2
        ));
    }
    if view == View::Space {
        let z_values: Vec<f64> = series.iter().flat_map(|s| s.values(2)).collect();
        let mut panel = Panel::chart(
            format!(
                "{}: paths in space (x, y, z in cm; z up)",
                names.join(" and ")
            ),
            Axis::fit("x [cm]", all_x.into_iter(), 1.0),
            Axis::fit("y [cm]", all_y.into_iter(), 2.0),
            series,
        );
        panel.kind = PanelKind::Chart3d {
            z: Axis::fit("z [cm]", z_values.into_iter(), 2.0),
        };
        panel.note = String::new();
        panel.legend_share = 0.0;
        let height = (width_cm * 0.5).clamp(4.5, 6.0);
        return Ok((panel, height));
    }
    let x = Axis::fit(format!("{a} [cm]"), all_x.into_iter(), 1.0);
    let y_fit = Axis::fit(format!("{b} [cm]"), all_y.into_iter(), 2.0);
    // True aspect unless the plot would be under 2.2 cm tall: then y is
    // stretched by a whole factor, said on its axis.
    let plot_width = width_cm * (1.0 - super::figure::LEGEND_SHARE) - AXIS_ROOM_CM.0 - 0.2;
    let ratio = (y_fit.range.end - y_fit.range.start) / (x.range.end - x.range.start);
    let mut stretch = 1.0;
    while plot_width * ratio * stretch < 2.2 && stretch < 20.0 {
        stretch += 1.0;
    }
    let plot_height = (plot_width * ratio * stretch).min(9.0);
    let y = if stretch > 1.0 {
        Axis {
            label: format!("{b} [cm], drawn ×{stretch}"),
            ..y_fit
        }
    } else {
        y_fit
    };
    let mut panel = Panel::chart(
        format!("{}: paths in the {a}–{b} plane", names.join(" and ")),
        x,
        y,
        series,
    );
    panel.shapes = shapes;
    panel.aspect = Some(stretch);
    panel.note = note;
    Ok((panel, plot_height + AXIS_ROOM_CM.1 + HEADER_CM + 0.15))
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
