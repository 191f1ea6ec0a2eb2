//! `survival.png` of a sweep: per grid cell, the share of learning
//! sessions still learning against the trial (Kaplan–Meier, from
//! `survival.parquet`), with the censored sessions marked.

use std::path::Path;

use super::chart::{Axis, Dash, Figure, Marker, PALETTE, Panel, Series};
use super::{PlotError, Table};
use crate::sim::AGENT_NAMES;
use crate::tables::columns;

/// Most cells drawn; a larger grid shows its first cells and says so.
const MAX_CELLS: usize = 16;

/// A step function through `(time, value)` steps from (0, 1): flat until
/// each time, then down to its value; it ends at the last step (nothing is
/// known after the last observed time).
fn steps(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, 1.0)];
    let mut level = 1.0;
    for &(t, v) in points {
        out.push((t, level));
        out.push((t, v));
        level = v;
    }
    out
}

/// The figure `survival.png` shows: one panel per grid cell (at most 16),
/// each with, per learning agent, the Kaplan–Meier share of its sessions
/// still learning after each trial (solid for P, dashed for Q, the
/// pointwise 95 % band dotted), and a cross where sessions were censored
/// (they had not converged by then: the cap minus the window, or earlier
/// for a diverged session).
pub fn survival_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    let path = run_dir.join("survival.parquet");
    let table = Table::read(&path)?;
    let metadata =
        crate::tables::read_parquet_metadata(&path).map_err(|e| PlotError::Table(e.to_string()))?;
    let axes: Vec<String> = metadata
        .iter()
        .find(|(k, _)| k == "idmp.grid_axes")
        .and_then(|(_, v)| serde_json::from_str(v).ok())
        .unwrap_or_default();
    let cell = table.floats(columns::CELL)?;
    let agent = table.strings(columns::AGENT)?;
    let trial = table.floats(columns::TRIAL)?;
    let censored = table.floats(columns::CENSORED)?;
    let still = table.floats(columns::STILL_LEARNING)?;
    let (low, high) = (
        table.floats(columns::STILL_LEARNING_LOW)?,
        table.floats(columns::STILL_LEARNING_HIGH)?,
    );
    let describe: Vec<Vec<String>> = axes
        .iter()
        .map(|name| {
            table
                .floats(name)
                .map(|v| v.iter().map(|f| super::chart::short_number(*f)).collect())
                .or_else(|_| table.strings(name))
        })
        .collect::<Result<_, _>>()?;
    let mut cells: Vec<usize> = cell.iter().map(|c| *c as usize).collect();
    cells.dedup();
    let end = trial.iter().copied().fold(0.0, f64::max);
    let shown: Vec<usize> = cells.iter().copied().take(MAX_CELLS).collect();
    let mut panels = Vec::new();
    for &c in &shown {
        let rows: Vec<usize> = (0..table.height())
            .filter(|&r| cell[r] as usize == c)
            .collect();
        let mut series = Vec::new();
        let mut marks = Vec::new();
        for (j, name) in AGENT_NAMES.iter().enumerate() {
            let mine: Vec<usize> = rows
                .iter()
                .copied()
                .filter(|&r| agent[r] == *name)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let curve = |values: &[f64]| -> Vec<(f64, f64)> {
                steps(
                    &mine
                        .iter()
                        .map(|&r| (trial[r], values[r]))
                        .collect::<Vec<_>>(),
                )
            };
            let dash = if j == 0 { Dash::Solid } else { Dash::Dashed };
            series.push(Series::line(*name, PALETTE[j], dash, curve(&still)));
            for band in [&low, &high] {
                let mut s = Series::line("", PALETTE[j], Dash::Dotted, curve(band));
                s.width = 1;
                series.push(s);
            }
            marks.extend(
                mine.iter()
                    .filter(|&&r| censored[r] > 0.0)
                    .map(|&r| (trial[r], still[r])),
            );
        }
        if !marks.is_empty() {
            let mut s = Series::line("censored", (80, 80, 80), Dash::None, marks);
            s.marker = Marker::Cross;
            series.push(s);
        }
        let idle: Vec<&str> = AGENT_NAMES
            .iter()
            .copied()
            .filter(|name| !rows.iter().any(|&r| agent[r] == *name))
            .collect();
        let first = rows.first().copied().unwrap_or(0);
        let label: Vec<String> = axes
            .iter()
            .zip(&describe)
            .map(|(a, v)| format!("{a} = {}", v[first]))
            .collect();
        panels.push(Panel {
            title: if label.is_empty() {
                "Share still learning".into()
            } else {
                label.join(", ")
            },
            x: Axis::linear("learning trial", 0.0..(end.max(1.0) * 1.03)),
            y: Axis::fraction("still learning"),
            series,
            markings: Vec::new(),
            note: if idle.is_empty() {
                "Kaplan–Meier; dotted:\npointwise 95 % band".into()
            } else {
                format!(
                    "Kaplan–Meier; dotted:\npointwise 95 % band;\nnot learning, not shown: {}",
                    idle.join(", ")
                )
            },
        });
    }
    if panels.is_empty() {
        panels.push(Panel {
            title: "Share still learning".into(),
            x: Axis::linear("learning trial", 0.0..1.0),
            y: Axis::fraction("still learning"),
            series: Vec::new(),
            markings: Vec::new(),
            note: "no agent of this sweep learns".into(),
        });
    }
    if cells.len() > shown.len() {
        let last = panels.len() - 1;
        panels[last].note.push_str(&format!(
            "\nfirst {} of {} cells shown",
            shown.len(),
            cells.len()
        ));
    }
    let columns = (panels.len() as f64).sqrt().ceil().clamp(1.0, 4.0) as usize;
    let rows = panels.len().div_ceil(columns);
    while panels.len() < rows * columns {
        panels.push(Panel {
            title: String::new(),
            x: Axis::linear("", 0.0..1.0),
            y: Axis::fraction(""),
            series: Vec::new(),
            markings: Vec::new(),
            note: String::new(),
        });
    }
    Ok(Figure {
        title: title.to_string(),
        size: (720 * columns as u32, 380 * rows as u32 + 60),
        grid: (rows, columns),
        panels,
    }
    .tidy())
}
