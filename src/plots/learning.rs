//! `learning.png`: per-trial peak force, ρ and touch samples.

use std::path::{Path, PathBuf};

use super::chart::{Axis, Dash, Figure, Marker, PALETTE, Panel, Series, render};
use super::{PlotError, Table};
use crate::sim::{AGENT_NAMES, COORDINATE_NAMES};
use crate::tables::columns;

/// Line style of agent P and of agent Q.
pub(super) const AGENT_DASH: [Dash; 2] = [Dash::Solid, Dash::Dashed];

/// Series of P and Q for one quantity, said once as "P = Q" when the two
/// are equal (the pair's spring force is).
pub(super) fn pair_series(
    name: &str,
    colour: [(u8, u8, u8); 2],
    points: [Vec<(f64, f64)>; 2],
) -> Vec<Series> {
    if points[0] == points[1] {
        let mut series = Series::line(
            format!("P = Q{name}"),
            colour[0],
            Dash::Solid,
            points[0].clone(),
        );
        series.marker = Marker::Dot;
        return vec![series];
    }
    points
        .into_iter()
        .enumerate()
        .map(|(j, p)| {
            let mut series = Series::line(
                format!("{}{name}", AGENT_NAMES[j]),
                colour[j],
                AGENT_DASH[j],
                p,
            );
            series.marker = Marker::Dot;
            series
        })
        .collect()
}

/// The figure `learning.png` shows, from `trials.parquet` (session 0):
/// peak spring force per trial, ρ after each trial per agent and learning
/// coordinate, and touch samples per trial.
pub fn learning_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let table = Table::read(&run_dir.join("trials.parquet"))?;
    let session = table.floats(columns::SESSION)?;
    let trial = table.floats(columns::TRIAL)?;
    let agent = table.strings(columns::AGENT)?;
    let peak = table.floats(columns::PEAK_FORCE)?;
    let touch = table.floats(columns::TOUCH_SAMPLES)?;
    let rho = table.float_columns(columns::xyz(columns::RHO))?;
    let of = |j: usize, values: &[f64]| -> Vec<(f64, f64)> {
        (0..table.height())
            .filter(|&r| session[r] == session[0] && agent[r] == AGENT_NAMES[j])
            .map(|r| (trial[r], values[r]))
            .collect()
    };
    let trials = trial.iter().copied().fold(0.0, f64::max);
    let x_axis = || {
        Axis::fit(
            "trial (0 = control)",
            [0.0, trials.max(1.0)].into_iter(),
            1.0,
        )
    };
    let agent_colours = [PALETTE[0], PALETTE[1]];
    let force = pair_series("", agent_colours, [of(0, &peak), of(1, &peak)]);
    let force_values = force
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain([0.0]);
    let mut rho_series = Vec::new();
    let mut unchanged = Vec::new();
    for (i, c) in COORDINATE_NAMES.iter().enumerate() {
        let points = [of(0, &rho[i]), of(1, &rho[i])];
        let zero = |p: &[(f64, f64)]| p.iter().all(|q| q.1 == 0.0);
        match (zero(&points[0]), zero(&points[1])) {
            (true, true) => unchanged.push(format!("ρ_{c}")),
            _ => {
                // Colour by agent, dash by coordinate (x solid, y dashed, z dotted).
                let dash = [Dash::Solid, Dash::Dashed, Dash::Dotted][i];
                for (j, p) in points.into_iter().enumerate() {
                    let mut s = Series::line(
                        format!("{}: ρ_{c}", AGENT_NAMES[j]),
                        agent_colours[j],
                        dash,
                        p,
                    );
                    s.marker = Marker::Dot;
                    rho_series.push(s);
                }
            }
        }
    }
    let touch_series = pair_series("", agent_colours, [of(0, &touch), of(1, &touch)]);
    let touch_max = touch_series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    let panels = vec![
        Panel {
            title: "Peak spring force per trial".into(),
            x: x_axis(),
            y: Axis::fit("max ‖F^S‖ [N]", force_values, 0.05),
            series: force.clone(),
            markings: Vec::new(),
            note: if force.len() == 1 {
                "the spring acts on both\nagents alike: P = Q".into()
            } else {
                String::new()
            },
        },
        Panel {
            title: "Interaction weight ρ after each trial".into(),
            x: x_axis(),
            y: Axis::fit(
                "ρ [cm/(sample²·N)]",
                rho_series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|p| p.1))
                    .chain([0.0]),
                1e-3,
            ),
            series: rho_series,
            markings: Vec::new(),
            note: if unchanged.is_empty() {
                String::new()
            } else {
                format!(
                    "{} stay 0 (no learning\non that coordinate)",
                    unchanged.join(", ")
                )
            },
        },
        Panel {
            title: "Samples touching an obstacle (A_T = 1)".into(),
            x: x_axis(),
            y: Axis::counts("touch samples", touch_max),
            series: touch_series,
            markings: Vec::new(),
            note: if touch_max == 0.0 {
                "no trial touches\nan obstacle".into()
            } else {
                String::new()
            },
        },
    ];
    Ok(Figure {
        title: title.to_string(),
        size: (1700, 480),
        grid: (1, 3),
        panels,
    }
    .tidy())
}

/// `learning.png` from `trials.parquet` ([`learning_figure`]).
pub fn plot_learning(run_dir: &Path, title: &str) -> Result<PathBuf, PlotError> {
    render(
        &learning_figure(run_dir, title)?,
        &run_dir.join("learning.png"),
    )
}
