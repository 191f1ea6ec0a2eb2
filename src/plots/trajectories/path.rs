//! A path panel ([`path_panel`]): the agents' paths of the trials chosen in
//! one frame (a plane at true aspect or with its stretch said, or the 3-D
//! view), start and end marks, direction arrows, the carried object at a
//! few moments, the obstacles with Θ_T, and the legend keys.

use super::super::figure::{AXIS_ROOM_CM, Axis, Dash, HEADER_CM, Marker, Panel, PanelKind, Role};
use super::super::figure::{LEGEND_SHARE, Series, Shape, short_number};
use super::super::style::{self, AGENT_COLOUR, NEUTRAL, Phase, symbol};
use super::super::{PlotError, Traces};
use super::{MAX_LEARNING_TRIALS_DRAWN, Scene, drawn_trials, phase_of, silhouette, trial_colour};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES};
use crate::tables::columns;

/// Moments of the after-learning trial at which the object is drawn
/// (shares of the trial).
const OBJECT_MOMENTS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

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

/// A view and the two coordinates its plane draws (x and y in space).
#[derive(Clone, Copy)]
struct Frame {
    view: View,
    axes: (usize, usize),
}

impl Frame {
    /// The frame of `view`.
    fn of(view: View) -> Self {
        let axes = match view {
            View::Plane(axis) => (0, axis),
            View::Space => (0, 1),
        };
        Self { view, axes }
    }

    /// Row `r` of `source` in the plane.
    fn point(self, source: &[Vec<f64>; 3], r: usize) -> (f64, f64) {
        (source[self.axes.0][r], source[self.axes.1][r])
    }

    /// Row `r` of `source` in space.
    fn point3(source: &[Vec<f64>; 3], r: usize) -> [f64; 3] {
        [source[0][r], source[1][r], source[2][r]]
    }

    /// `series` with the points of `rows` of `source`: in space in the
    /// 3-D view, else in the plane.
    fn place(self, mut series: Series, source: &[Vec<f64>; 3], rows: &[usize]) -> Series {
        if self.view == View::Space {
            series.points3 = rows.iter().map(|&r| Self::point3(source, r)).collect();
        } else {
            series.points = rows.iter().map(|&r| self.point(source, r)).collect();
        }
        series
    }
}

/// The obstacles of a plane drawn as points (a cross each) and how many
/// were left out as far from the paths.
struct Obstacles {
    /// Point obstacles in the plane.
    points: Vec<(f64, f64)>,
    /// Every obstacle's centre, in the 3-D view.
    points3: Vec<[f64; 3]>,
    /// Obstacles far from the paths, not drawn.
    hidden: usize,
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
    let frame = Frame::of(view);
    let mut series = Vec::new();
    let mut shapes = Vec::new();
    let last = chosen.last().copied().unwrap_or(0);
    for &j in agents {
        series.extend(paths(traces, frame, j, [&planned, &position], &chosen));
        if view != View::Space {
            shapes.extend(arrows(traces, frame, j, &position, [chosen[0], last]));
        }
    }
    if agents.len() == 2 && view != View::Space {
        shapes.extend(object_segments(traces, frame, &position, last));
    }
    let values = |k: usize| -> Vec<f64> { series.iter().flat_map(|s| s.values(k)).collect() };
    let (xs, ys) = (values(0), values(1));
    let obstacles = obstacles(scene, frame, (&xs, &ys), &mut shapes);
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
    keys.extend(phase_keys(trials, &chosen, n));
    keys.extend(mark_keys(
        scene,
        &shapes,
        obstacles.points,
        &obstacles.points3,
    ));
    // Start and end labels are per agent in the data, once in the legend.
    for s in series.iter_mut() {
        if s.label.ends_with(" start") || s.label.ends_with(" end") {
            s.label.clear();
        }
    }
    if view != View::Space {
        series.extend(keys);
    } else if !obstacles.points3.is_empty() {
        // The 3-D view shares the legend of the planes beside it.
        let mut centres = Series::markers("", NEUTRAL, Marker::Cross, Vec::new());
        centres.points3 = obstacles.points3.clone();
        series.push(centres);
    }
    let names: Vec<&str> = agents.iter().map(|&j| AGENT_NAMES[j]).collect();
    let (mut all_x, mut all_y) = (xs, ys);
    for shape in &shapes {
        if let Shape::Outline { points, .. } = shape {
            all_x.extend(points.iter().map(|p| p.0));
            all_y.extend(points.iter().map(|p| p.1));
        }
    }
    let note = note(obstacles.hidden, trials, n);
    if view == View::Space {
        return Ok(space_panel(&names, (all_x, all_y), series, width_cm));
    }
    let (mut panel, height) = plane_panel(&names, frame, (all_x, all_y), series, width_cm);
    panel.shapes = shapes;
    panel.note = note;
    Ok((panel, height))
}

/// Agent `j`'s lines: the planned path yₚ of the control trial, each trial
/// chosen in its phase's dash, the start (ring) of the first trial drawn
/// and the end (dot) of the last (`sources`: planned and actual
/// positions).
fn paths(
    traces: &Traces,
    frame: Frame,
    j: usize,
    [planned, position]: [&[Vec<f64>; 3]; 2],
    chosen: &[usize],
) -> Vec<Series> {
    let n = traces.trials();
    let colour = AGENT_COLOUR[j];
    let mut series = Vec::new();
    // The planned path y_p of the control trial.
    let plan =
        Series::line("", colour, Phase::Planned.dash(), Vec::new()).width(Phase::Planned.width());
    series.push(frame.place(plan, planned, traces.rows(j, 0)));
    for &t in chosen {
        let phase = phase_of(t, n);
        let line =
            Series::line("", trial_colour(j, t, n), phase.dash(), Vec::new()).width(phase.width());
        series.push(frame.place(line, position, traces.rows(j, t)));
    }
    // Start (ring) of the first trial drawn, end (dot) of the last.
    let last = chosen.last().copied().unwrap_or(0);
    let (first_rows, last_rows) = (traces.rows(j, chosen[0]), traces.rows(j, last));
    if let (Some(&a), Some(&b)) = (first_rows.first(), last_rows.last()) {
        let start = Series::markers(
            format!("{} start", AGENT_NAMES[j]),
            colour,
            Marker::Ring,
            Vec::new(),
        );
        let end = Series::markers(
            format!("{} end", AGENT_NAMES[j]),
            colour,
            Marker::Dot,
            Vec::new(),
        );
        series.push(frame.place(start, position, &[a]));
        series.push(frame.place(end, position, &[b]));
    }
    series
}

/// Arrowheads along agent `j`'s first and last trial drawn (`ends`), at
/// 35 % and 70 % of each.
fn arrows(
    traces: &Traces,
    frame: Frame,
    j: usize,
    position: &[Vec<f64>; 3],
    ends: [usize; 2],
) -> Vec<Shape> {
    let n = traces.trials();
    let point = |r: usize| frame.point(position, r);
    let mut shapes = Vec::new();
    for &t in ends.iter().collect::<std::collections::BTreeSet<_>>() {
        let rows = traces.rows(j, t);
        for share in [0.35, 0.7] {
            if rows.len() < 4 {
                continue;
            }
            let k = ((rows.len() - 2) as f64 * share) as usize;
            let (a, b) = (point(rows[k]), point(rows[k + 1]));
            // The direction over a few samples (one may not move).
            let ahead = point(rows[(k + 10).min(rows.len() - 1)]);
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
    shapes
}

/// The object between the agents at [`OBJECT_MOMENTS`] of trial `last`.
fn object_segments(
    traces: &Traces,
    frame: Frame,
    position: &[Vec<f64>; 3],
    last: usize,
) -> Vec<Shape> {
    let (p, q) = (traces.rows(0, last), traces.rows(1, last));
    let mut shapes = Vec::new();
    for share in OBJECT_MOMENTS {
        let k = ((p.len().min(q.len()).saturating_sub(1)) as f64 * share) as usize;
        if let (Some(&a), Some(&b)) = (p.get(k), q.get(k)) {
            shapes.push(Shape::Outline {
                role: Role::Object,
                points: vec![frame.point(position, a), frame.point(position, b)],
                colour: NEUTRAL,
                dash: Dash::Solid,
                width: style::LINE_PT,
                fill: None,
            });
        }
    }
    shapes
}

/// The obstacles near the paths drawn (25 cm beyond the box `xs` and `ys`
/// span) as outlines with their touch radius, pushed to `shapes`; point
/// obstacles, and in the 3-D view every centre, returned as points.
fn obstacles(
    scene: &Scene,
    frame: Frame,
    (xs, ys): (&[f64], &[f64]),
    shapes: &mut Vec<Shape>,
) -> Obstacles {
    let axes = frame.axes;
    let span = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                (l.min(*x), h.max(*x))
            })
    };
    let ((x_low, x_high), (y_low, y_high)) = (span(xs), span(ys));
    let near = |c: [f64; 3]| {
        c[axes.0] >= x_low - 25.0
            && c[axes.0] <= x_high + 25.0
            && c[axes.1] >= y_low - 25.0
            && c[axes.1] <= y_high + 25.0
    };
    let mut out = Obstacles {
        points: Vec::new(),
        points3: Vec::new(),
        hidden: 0,
    };
    for &(centre, shape) in &scene.obstacles {
        if frame.view != View::Space && !near(centre) {
            out.hidden += 1;
            continue;
        }
        if frame.view == View::Space {
            out.points3.push(centre);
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
            None => out.points.push((centre[axes.0], centre[axes.1])),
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
    out
}

/// Legend keys of the phases drawn, by dash.
fn phase_keys(trials: &Trials, chosen: &[usize], n: usize) -> Vec<Series> {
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
            for &t in chosen {
                let ph = phase_of(t, n);
                if !p.contains(&ph) {
                    p.push(ph);
                }
            }
            p
        }
    };
    phases
        .into_iter()
        .map(|phase| {
            let label = match phase {
                Phase::Learning => "learning".to_string(),
                Phase::After => format!("after (T{})", n.saturating_sub(1)),
                Phase::Control => "control (T0)".to_string(),
                Phase::Planned => "planned yₚ".to_string(),
            };
            Series::key(label, NEUTRAL, phase.dash(), phase.width(), Marker::None)
        })
        .collect()
}

/// Legend keys of the marks: start, end, the object, the obstacles (their
/// centres as crosses when some are points) and Θ_T when drawn.
fn mark_keys(
    scene: &Scene,
    shapes: &[Shape],
    obstacle_points: Vec<(f64, f64)>,
    obstacle_points3: &[[f64; 3]],
) -> Vec<Series> {
    let drawn = |role: Role| {
        shapes
            .iter()
            .any(|s| matches!(s, Shape::Outline { role: r, .. } if *r == role))
    };
    let mut keys = vec![
        Series::key("start", NEUTRAL, Dash::None, style::LINE_PT, Marker::Ring),
        Series::key("end", NEUTRAL, Dash::None, style::LINE_PT, Marker::Dot),
    ];
    if drawn(Role::Object) {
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
        centres.points3 = obstacle_points3.to_vec();
        keys.push(centres);
    } else if drawn(Role::Obstacle) {
        keys.push(Series::key(
            "obstacle",
            NEUTRAL,
            Dash::None,
            style::LINE_PT,
            Marker::Square,
        ));
    }
    if drawn(Role::TouchRadius) {
        keys.push(Series::key(
            format!(
                "{} = {} cm",
                symbol::THETA_T,
                short_number(scene.touch_threshold.unwrap_or(0.0))
            ),
            NEUTRAL,
            Dash::Solid,
            style::THIN_PT,
            Marker::None,
        ));
    }
    keys
}

/// The panel's note: obstacles not drawn, learning trials left out.
fn note(hidden: usize, trials: &Trials, n: usize) -> String {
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
    note
}

/// The 3-D view of `series` (its x and y values `all`), and its height.
fn space_panel(
    names: &[&str],
    (all_x, all_y): (Vec<f64>, Vec<f64>),
    series: Vec<Series>,
    width_cm: f64,
) -> (Panel, f64) {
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
    (panel, height)
}

/// The plane of `frame` with `series` (axes fitted to `all`), at true
/// aspect unless the plot would be under 2.2 cm tall: then y is stretched
/// by a whole factor, said on its axis; and the height its row needs, cm.
fn plane_panel(
    names: &[&str],
    frame: Frame,
    (all_x, all_y): (Vec<f64>, Vec<f64>),
    series: Vec<Series>,
    width_cm: f64,
) -> (Panel, f64) {
    let (a, b) = (
        COORDINATE_NAMES[frame.axes.0],
        COORDINATE_NAMES[frame.axes.1],
    );
    let x = Axis::fit(format!("{a} [cm]"), all_x.into_iter(), 1.0);
    let y_fit = Axis::fit(format!("{b} [cm]"), all_y.into_iter(), 2.0);
    let plot_width = width_cm * (1.0 - LEGEND_SHARE) - AXIS_ROOM_CM.0 - 0.2;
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
    panel.aspect = Some(stretch);
    (panel, plot_height + AXIS_ROOM_CM.1 + HEADER_CM + 0.15)
}
