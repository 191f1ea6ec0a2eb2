//! `learning.*`: per trial of session 0, the pair's peak spring force, ρ
//! of each learning agent, touch samples and the nearest obstacle.

use std::path::Path;

use super::figure::{Axis, Dash, Figure, Marker, Marking, Panel, Role, Row, Series, Shape};
use super::style::{self, AGENT_COLOUR, NEUTRAL, PrintWidth, symbol, tint};
use super::{PlotError, RunInfo, Table};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES};
use crate::tables::columns;

/// The figure `learning.*` shows, from `trials.parquet` (session 0) and
/// `obstacles.parquet` (Θ_T): A the peak spring force per trial (the
/// pair's: one spring acts on both), B ρ after each trial per learning
/// agent and coordinate, C touch samples per trial, D the nearest
/// obstacle's distance with Θ_T (when there are obstacles); a line at the
/// trial each agent converged.
pub(super) fn learning_figure_of(run_dir: &Path, info: &RunInfo) -> Result<Figure, PlotError> {
    let table = Table::read(&run_dir.join("trials.parquet"))?;
    let session = table.floats(columns::SESSION)?;
    let trial = table.floats(columns::TRIAL)?;
    let agent = table.agents()?;
    let peak = table.floats(columns::PEAK_FORCE)?;
    let touch = table.floats(columns::TOUCH_SAMPLES)?;
    let distance = table.floats(columns::MIN_OBSTACLE_DISTANCE)?;
    let rho = table.float_columns(columns::xyz(columns::RHO))?;
    let rows = |j: usize| -> Vec<usize> {
        (0..table.height())
            .filter(|&r| session[r] == session[0] && agent[r] == j)
            .collect()
    };
    let trials = trial.iter().copied().fold(0.0, f64::max);
    let session0 = Session0 {
        rows: [rows(0), rows(1)],
        trial,
    };
    let markings = &converged_markings(info, trials);
    let mut panels = vec![
        force_panel(&session0, &peak, trials, markings),
        rho_panel(&session0, &rho, trials, markings),
        touch_panel(&session0, &touch, trials, markings),
    ];
    // D: the nearest obstacle, with Θ_T.
    let has_obstacles = distance.iter().any(|d| d.is_finite());
    if has_obstacles {
        let theta = super::trajectories::Scene::touch_threshold_of(run_dir);
        panels.push(distance_panel(
            &session0, &distance, theta, trials, markings,
        ));
    }
    let mut rows = Vec::new();
    let mut panels = panels.into_iter();
    while let Some(first) = panels.next() {
        let mut row = vec![first];
        row.extend(panels.next());
        rows.push(Row::of(5.0, row));
    }
    Ok(Figure {
        name: super::LEARNING.into(),
        title: info.title(),
        caption: format!(
            "{}\n\nPer trial of session 0 (T0: the control trial). A: peak spring force ‖{}‖ (Eq. 8), the pair's (grey; one spring acts on both agents alike). B: interaction weight ρ (Eq. 18) after each trial per learning agent and coordinate (a further coordinate is a lighter shade of its agent's colour). C: samples with {} = 1 (Eq. 12). D: the nearest obstacle's distance with the touch radius {}. Dashed vertical lines: the trial each agent converged (weights unchanged for the convergence window).",
            info.caption(),
            symbol::F_S,
            symbol::A_T,
            symbol::THETA_T
        ),
        width: PrintWidth::TwoColumns,
        rows,
    }
    .tidy())
}

/// Session 0's rows of `trials.parquet`, per agent.
struct Session0 {
    /// P's and Q's rows, in order.
    rows: [Vec<usize>; 2],
    /// The trial of every row.
    trial: Vec<f64>,
}

impl Session0 {
    /// Agent `j`'s (trial, value) points of the column `values`.
    fn points(&self, j: usize, values: &[f64]) -> Vec<(f64, f64)> {
        self.rows[j]
            .iter()
            .map(|&r| (self.trial[r], values[r]))
            .collect()
    }
}

/// The trial axis (0 to the last trial, `trials`) labelled `label`.
fn trial_axis(trials: f64, label: &str) -> Axis {
    Axis::fit(label, [0.0, trials.max(1.0)].into_iter(), 1.0)
}

/// `panel` with `markings`.
fn marked(markings: &[Marking], mut panel: Panel) -> Panel {
    panel.markings = markings.to_vec();
    panel
}

/// A line where each agent converged; agents converged together share it.
fn converged_markings(info: &RunInfo, trials: f64) -> Vec<Marking> {
    let mut markings: Vec<Marking> = Vec::new();
    for (j, outcome) in info.outcome.iter().enumerate() {
        let Some((status, Some(t))) = outcome.as_ref() else {
            continue;
        };
        if status != "converged" {
            continue;
        }
        let x = t.min(trials);
        match markings.iter_mut().find(|m| m.x == x) {
            Some(m) => m.text = "P, Q learned".to_string(),
            None => markings.push(Marking {
                x,
                text: format!("{} learned", AGENT_NAMES[j]),
                gap: false,
            }),
        }
    }
    markings
}

/// A: the pair's force, once when P's and Q's rows agree.
fn force_panel(session: &Session0, peak: &[f64], trials: f64, markings: &[Marking]) -> Panel {
    let (p, q) = (session.points(0, peak), session.points(1, peak));
    let force = if p == q {
        vec![Series::line("pair (one spring)", NEUTRAL, Dash::Solid, p).marker(Marker::Dot)]
    } else {
        vec![
            Series::line("P", AGENT_COLOUR[0], Dash::Solid, p).marker(Marker::Dot),
            Series::line("Q", AGENT_COLOUR[1], Dash::Solid, q).marker(Marker::Dot),
        ]
    };
    let force_axis = Axis::fit(
        format!("max ‖{}‖ [N]", symbol::F_S),
        force.iter().flat_map(|s| s.values(1)).chain([0.0]),
        0.05,
    );
    marked(
        markings,
        Panel::chart(
            "Peak spring force per trial",
            trial_axis(trials, ""),
            force_axis,
            force,
        ),
    )
    .letter("A")
}

/// B: ρ after each trial per learning agent and coordinate; an agent whose
/// ρ stays 0 is said in the note.
fn rho_panel(session: &Session0, rho: &[Vec<f64>], trials: f64, markings: &[Marking]) -> Panel {
    let mut rho_series = Vec::new();
    let mut idle = Vec::new();
    for j in 0..2 {
        let learned: Vec<usize> = (0..3)
            .filter(|&i| session.points(j, &rho[i]).iter().any(|p| p.1 != 0.0))
            .collect();
        if learned.is_empty() {
            idle.push(AGENT_NAMES[j]);
        }
        for (k, &i) in learned.iter().enumerate() {
            rho_series.push(
                Series::line(
                    format!("{}, {}", AGENT_NAMES[j], COORDINATE_NAMES[i]),
                    tint(AGENT_COLOUR[j], [0.0, 0.4, 0.65][k]),
                    Dash::Solid,
                    session.points(j, &rho[i]),
                )
                .marker(Marker::Dot),
            );
        }
    }
    let rho_axis = Axis::fit(
        format!("{} [cm/(sample²·N)]", symbol::RHO),
        rho_series.iter().flat_map(|s| s.values(1)).chain([0.0]),
        1e-3,
    );
    let mut b = marked(
        markings,
        Panel::chart(
            "Interaction weight ρ after each trial (Eq. 18)",
            trial_axis(trials, ""),
            rho_axis,
            rho_series,
        ),
    )
    .letter("B");
    if !idle.is_empty() {
        b.note = format!("{}: ρ stays 0", idle.join(", "));
    }
    b
}

/// One dotted line per agent of a per-trial column.
fn per_agent(session: &Session0, values: &[f64]) -> Vec<Series> {
    (0..2)
        .map(|j| {
            Series::line(
                AGENT_NAMES[j],
                AGENT_COLOUR[j],
                Dash::Solid,
                session.points(j, values),
            )
            .marker(Marker::Dot)
        })
        .collect()
}

/// C: samples touching an obstacle per trial.
fn touch_panel(session: &Session0, touch: &[f64], trials: f64, markings: &[Marking]) -> Panel {
    let touch_series = per_agent(session, touch);
    let touch_max = touch_series
        .iter()
        .flat_map(|s| s.values(1))
        .fold(0.0, f64::max);
    let mut c = marked(
        markings,
        Panel::chart(
            format!("Samples touching an obstacle ({} = 1)", symbol::A_T),
            trial_axis(trials, "trial (T0: control)"),
            Axis::counts("samples", touch_max),
            touch_series,
        ),
    )
    .letter("C");
    if touch_max == 0.0 {
        c.note = "no trial touches an obstacle".into();
    }
    c
}

/// D: the nearest obstacle's distance per trial, with Θ_T when known.
fn distance_panel(
    session: &Session0,
    distance: &[f64],
    theta: Option<f64>,
    trials: f64,
    markings: &[Marking],
) -> Panel {
    let series = per_agent(session, distance);
    let values: Vec<f64> = series
        .iter()
        .flat_map(|s| s.values(1))
        .chain(theta)
        .chain([0.0])
        .collect();
    let mut d = marked(
        markings,
        Panel::chart(
            "Nearest obstacle's distance per trial",
            trial_axis(trials, "trial (T0: control)"),
            Axis::fit("min distance [cm]", values.into_iter(), 1.0),
            series,
        ),
    )
    .letter("D");
    if let Some(theta) = theta {
        let ends = d.x.range.clone();
        d.shapes.push(Shape::Outline {
            role: Role::Reference,
            points: vec![(ends.start, theta), (ends.end, theta)],
            colour: NEUTRAL,
            dash: Dash::Solid,
            width: style::THIN_PT,
            fill: None,
        });
        d.series.push(Series::key(
            format!(
                "{} = {} cm",
                symbol::THETA_T,
                super::figure::short_number(theta)
            ),
            NEUTRAL,
            Dash::Solid,
            style::THIN_PT,
            Marker::None,
        ));
    }
    d
}

/// The figure `learning.*` shows of the folder `run_dir` (`title` names it when its manifest
/// does not).
pub fn learning_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    learning_figure_of(run_dir, &RunInfo::read(run_dir, title))
}
