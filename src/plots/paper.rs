//! `paper.*`: a single run in the layout of its paper figure, with the
//! paper's panel letters (Kulvicius et al. 2013, Figs. 1–5), chosen by the
//! manifest's `figure.layout` (docs/figures.md). Panels of a signal that
//! stays 0 (an agent that cannot learn) are left out, not drawn empty.

use super::figure::{Figure, Panel, Row};
use super::signals::{Signal, Timeline, TrialSelection, signal_panel, touch_strip};
use super::style::PrintWidth;
use super::trajectories::{Scene, Trials, View, path_panel, varies};
use super::{PlotError, RunInfo, Traces};
use crate::tables::columns;

pub use crate::manifest::FigureLayout as Layout;

/// The paper's caption of each layout (what its panels are).
fn paper_caption(layout: Layout) -> &'static str {
    match layout {
        Layout::Fig1 => {
            "As the paper's Fig. 1 (interaction learning without obstacles): A1–A4 signals of agent Q: (A1) displacement D; (A2) force signal F; (A3) output uᴵ; (A4) weight ρ; (B) trajectories, start and end marked."
        }
        Layout::Fig2 => {
            "As the paper's Fig. 2 (interaction learning with obstacles): (A1) displacement signals D with the touch signals Aₜ below; (A2) force signals F; (A3) output signals uᴵ; (A4) weights ρ, of both agents; (B) trajectories."
        }
        Layout::Fig3 => {
            "As the paper's Fig. 3 (3-D scenario): A1–A3 signals of agent P: (A1) displacement D; (A2) force F; (A3) output uᴵ; (B1, B2) weights ρ of P and Q; (C1–C3) trajectories: C1 in 3-D, C2 the x–y plane, C3 the x–z plane."
        }
        Layout::Fig4 => {
            "As the paper's Fig. 4 (human–robot): (A) signals of six trials T0–T5 (T0: the control trial), separated by dashed lines: (A1) displacement D; (A2) force F; (A3) weight ρ; (A4) output uᴵ; (B) trajectories of T0–T5: dotted the planned, solid the actual paths."
        }
        Layout::Fig5 => {
            "As the paper's Fig. 5 (robot–robot): (B) trajectories planned, before learning and after learning, start and end at one point, arrows for the direction of movement; (C1, D1) displacement D; (C2, D2) force F; (C3, D3) weight ρ; (C4, D4) output uᴵ, C of P and D of Q. (The paper's A is a photograph of the set-up.)"
        }
        Layout::Auto => "",
    }
}

/// The layout `auto` stands for: Fig. 3's when the paths vary in z, else
/// Fig. 2's.
pub fn resolve(layout: Option<Layout>, traces: &Traces) -> Result<Layout, PlotError> {
    Ok(match layout {
        None | Some(Layout::Auto) => {
            if varies(traces, &traces.xyz(columns::POSITION)?, 2) {
                Layout::Fig3
            } else {
                Layout::Fig2
            }
        }
        Some(l) => l,
    })
}

/// Trials 0 to `last` (the control trial and the first learning trials),
/// those the run has.
fn first_trials(traces: &Traces, last: usize) -> Vec<usize> {
    (0..=last.min(traces.trials().saturating_sub(1))).collect()
}

/// The agent a one-agent layout shows: `preferred` if it learns, else
/// the other if it does, else `preferred`.
fn shown_agent(info: &RunInfo, preferred: usize) -> usize {
    if info.learns(preferred) || !info.learns(1 - preferred) {
        preferred
    } else {
        1 - preferred
    }
}

/// Signal panels with letters, the ones that stay 0 left out.
fn lettered(
    traces: &Traces,
    timeline: &Timeline,
    agents: &[usize],
    items: &[(&str, Signal)],
    x_label: &str,
) -> Result<Vec<Panel>, PlotError> {
    let mut panels = Vec::new();
    for (letter, signal) in items {
        if let Some(panel) = signal_panel(traces, timeline, agents, *signal, x_label)? {
            panels.push(panel.letter(*letter));
        }
    }
    Ok(panels)
}

/// Rows of `per_row` panels each, `height` cm tall.
fn rows_of(panels: Vec<Panel>, per_row: usize, height: f64) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut panels = panels.into_iter().peekable();
    while panels.peek().is_some() {
        rows.push(Row::of(height, panels.by_ref().take(per_row).collect()));
    }
    rows
}

/// The figure `paper.*` shows: the run in the layout `info.layout` (auto:
/// [`resolve`]).
pub fn figure(traces: &Traces, scene: &Scene, info: &RunInfo) -> Result<Figure, PlotError> {
    use Signal::{Displacement as D, Force as F, Interaction as U, Weight as W};
    let layout = resolve(info.layout, traces)?;
    let width = PrintWidth::TwoColumns;
    let full = width.cm();
    let both = [0usize, 1];
    let mut rows = Vec::new();
    let map = |agents: &[usize], view: View, trials: &Trials, w: f64| {
        path_panel(traces, scene, agents, view, trials, w)
    };
    match layout {
        Layout::Fig1 | Layout::Fig4 => {
            let j = shown_agent(info, 1);
            let (timeline, items): (Timeline, [(&str, Signal); 4]) = if layout == Layout::Fig1 {
                (
                    Timeline::new(traces, first_trials(traces, 5)),
                    [("A1", D), ("A2", F), ("A3", U), ("A4", W)],
                )
            } else {
                (
                    Timeline::new(traces, first_trials(traces, 5)),
                    [("A1", D), ("A2", F), ("A3", W), ("A4", U)],
                )
            };
            let panels = lettered(traces, &timeline, &[j], &items, &timeline.label())?;
            rows.extend(rows_of(panels, 2, 4.2));
            let trials = if layout == Layout::Fig4 {
                Trials::These(timeline.trials.clone())
            } else {
                Trials::Every
            };
            let (b, height) = map(&both, View::Plane(1), &trials, full)?;
            rows.push(Row::of(height, vec![b.letter("B")]));
        }
        Layout::Fig2 | Layout::Auto => {
            let timeline = Timeline::new(traces, first_trials(traces, 3));
            let label = timeline.label();
            let panels = lettered(
                traces,
                &timeline,
                &both,
                &[("A1", D), ("A2", F), ("A3", U), ("A4", W)],
                &label,
            )?;
            rows.extend(rows_of(panels, 2, 4.2));
            if let Some(strip) = touch_strip(traces, &timeline, &both, &label)? {
                rows.push(Row::of(2.6, vec![strip.letter("A1′")]));
            }
            let (b, height) = map(&both, View::Plane(1), &Trials::Every, full)?;
            rows.push(Row::of(height, vec![b.letter("B")]));
        }
        Layout::Fig3 => {
            let timeline = Timeline::new(traces, first_trials(traces, 3));
            let label = timeline.label();
            let j = shown_agent(info, 0);
            let a = lettered(
                traces,
                &timeline,
                &[j],
                &[("A1", D), ("A2", F), ("A3", U)],
                &label,
            )?;
            rows.extend(rows_of(a, 3, 3.8));
            let mut b = Vec::new();
            for (letter, k) in [("B1", 0), ("B2", 1)] {
                if let Some(panel) = signal_panel(traces, &timeline, &[k], W, &label)? {
                    b.push(panel.letter(letter));
                }
            }
            rows.extend(rows_of(b, 2, 3.8));
            let (c1, h1) = map(&both, View::Space, &Trials::Every, full * 0.6)?;
            let mut row = Row::of(h1, vec![c1.letter("C1")]);
            row.weights = vec![1.0];
            rows.push(row);
            let (c2, h2) = map(&both, View::Plane(1), &Trials::Every, full)?;
            rows.push(Row::of(h2, vec![c2.letter("C2")]));
            let (c3, h3) = map(&both, View::Plane(2), &Trials::Every, full)?;
            rows.push(Row::of(h3, vec![c3.letter("C3")]));
        }
        Layout::Fig5 => {
            let (b, height) = map(&both, View::Plane(1), &Trials::Every, full)?;
            rows.push(Row::of(height, vec![b.letter("B")]));
            let timeline = Timeline::new(traces, TrialSelection::default_for(traces.trials()));
            let label = timeline.label();
            let items = [(1, D), (2, F), (3, W), (4, U)];
            for (n, signal) in items {
                let mut row = Vec::new();
                for (column, j) in [("C", 0), ("D", 1)] {
                    if let Some(panel) = signal_panel(
                        traces,
                        &timeline,
                        &[j],
                        signal,
                        if n == 4 { &label } else { "" },
                    )? {
                        row.push(panel.letter(format!("{column}{n}")));
                    }
                }
                if !row.is_empty() {
                    rows.push(Row::of(3.6, row));
                }
            }
        }
    }
    Ok(Figure {
        name: super::PAPER.into(),
        title: format!("{} · layout {}", info.title(), layout.name()),
        caption: format!(
            "{}\n\n{} {}",
            info.caption(),
            paper_caption(layout),
            super::trajectories::PATH_ENCODING
        ),
        width,
        rows,
    }
    .tidy())
}
