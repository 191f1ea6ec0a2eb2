//! The heat maps of `summary.*` over a two-axis grid: one value per
//! (first, second) cell, cells without one marked.

use super::super::PlotError;
use super::super::figure::{CellMark, FlagKind, HeatMap, Panel, Row, short_number};
use super::super::sweep_table::{Columns, SweepTable, abbreviate, distinct};
use crate::sim::AGENT_NAMES;
use crate::tables::columns;

/// One heat map over a two-axis grid of `values` (row → value, None for
/// no value) with `marks` for the cells without one.
fn heat_map(
    sweep: &SweepTable,
    rows: &[usize],
    value: &dyn Fn(usize) -> Option<f64>,
    mark: &dyn Fn(usize) -> Option<CellMark>,
    scale_label: &str,
    digits: usize,
) -> Result<HeatMap, PlotError> {
    let first = sweep.table.texts(&sweep.axes[0])?;
    let second = sweep.table.texts(&sweep.axes[1])?;
    let (xi, x_labels) = distinct(&rows.iter().map(|&r| first[r].clone()).collect::<Vec<_>>());
    let (yi, y_labels) = distinct(&rows.iter().map(|&r| second[r].clone()).collect::<Vec<_>>());
    let mut values = vec![vec![None; x_labels.len()]; y_labels.len()];
    let mut text = vec![vec![String::new(); x_labels.len()]; y_labels.len()];
    let mut marks = vec![vec![None; x_labels.len()]; y_labels.len()];
    for (k, &r) in rows.iter().enumerate() {
        let (x, y) = (xi[k], yi[k]);
        match (value(r), mark(r)) {
            (Some(v), _) if v.is_finite() => {
                values[y][x] = Some(v);
                text[y][x] = format!("{v:.digits$}").replace('-', "−");
            }
            (_, m) => {
                marks[y][x] = m;
                text[y][x] = match m {
                    Some(CellMark::NoneConverged) => FlagKind::NoneConverged.symbol().into(),
                    Some(CellMark::Diverged) => FlagKind::Diverged.symbol().into(),
                    None => "–".into(),
                };
            }
        }
    }
    let finite: Vec<f64> = values.iter().flatten().flatten().copied().collect();
    let low = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let high = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let scale = if low.is_finite() {
        if high > low {
            low..high
        } else {
            low..(low + 1.0)
        }
    } else {
        0.0..1.0
    };
    Ok(HeatMap {
        x_labels: x_labels.iter().map(|s| abbreviate(s)).collect(),
        y_labels: y_labels.iter().map(|s| abbreviate(s)).collect(),
        values,
        text,
        marks,
        scale,
        scale_label: scale_label.to_string(),
        digits,
    })
}

/// Heat maps of a two-axis grid: per learning agent the restricted mean
/// of trials to learn and the converged share; the pair's peak force
/// change once.
pub(super) fn heat_maps(
    sweep: &SweepTable,
    c: &Columns,
) -> Result<(Vec<Row>, Vec<String>), PlotError> {
    let restricted = sweep.table.floats(columns::RESTRICTED_MEAN)?;
    let share = sweep.table.floats(columns::CONVERGED_FRACTION)?;
    let change = sweep.table.floats(columns::MEAN_PEAK_FORCE_CHANGE)?;
    let (x_name, y_name) = (
        sweep.axis_label(&sweep.axes[0]),
        sweep.axis_label(&sweep.axes[1]),
    );
    let mark = |r: usize| {
        if c.diverged[r] > 0.0 && c.diverged[r] >= c.n[r] - c.not_learning[r] {
            Some(CellMark::Diverged)
        } else if c.converged[r] == 0.0 {
            Some(CellMark::NoneConverged)
        } else {
            None
        }
    };
    let mut panels = Vec::new();
    let mut left_out = Vec::new();
    for (j, name) in AGENT_NAMES.iter().enumerate() {
        let rows: Vec<usize> = (0..sweep.table.height())
            .filter(|&r| sweep.agent[r] == j)
            .collect();
        if !rows.iter().any(|&r| c.learns(r)) {
            continue;
        }
        let trials = heat_map(
            sweep,
            &rows,
            &|r| (c.learns(r) && c.converged[r] > 0.0).then_some(restricted[r]),
            &mark,
            "restricted mean of trials to learn (to τ)",
            1,
        )?;
        panels.push(Panel::heat(
            format!("{name}: trials to learn, restricted mean"),
            x_name.clone(),
            y_name.clone(),
            trials,
        ));
        let values: Vec<f64> = rows
            .iter()
            .map(|&r| share[r])
            .filter(|v| v.is_finite())
            .collect();
        if values.iter().all(|v| *v == values[0]) && !values.is_empty() {
            left_out.push(format!(
                "{name}: converged share = {} in every cell",
                short_number(values[0])
            ));
        } else {
            let map = heat_map(
                sweep,
                &rows,
                &|r| c.learns(r).then_some(share[r]),
                &|_| None,
                "converged share",
                2,
            )?;
            panels.push(Panel::heat(
                format!("{name}: converged share"),
                x_name.clone(),
                y_name.clone(),
                map,
            ));
        }
    }
    let p_rows: Vec<usize> = (0..sweep.table.height())
        .filter(|&r| sweep.agent[r] == 0)
        .collect();
    let map = heat_map(
        sweep,
        &p_rows,
        &|r| Some(change[r]),
        &mark,
        "Δ max ‖Fˢ‖ [N], after − before",
        3,
    )?;
    panels.push(Panel::heat(
        "Peak spring force change (pair)",
        x_name,
        y_name,
        map,
    ));
    let letters = ["A", "B", "C", "D", "E"];
    let mut rows = Vec::new();
    let mut panels = panels
        .into_iter()
        .enumerate()
        .map(|(k, p)| p.letter(letters[k.min(4)]))
        .peekable();
    while panels.peek().is_some() {
        let mut row: Vec<Panel> = panels.by_ref().take(2).collect();
        if row.len() < 2 {
            // Cells of one size in every map.
            row.push(super::super::signals::text_panel(""));
        }
        rows.push(Row::of(5.6, row));
    }
    Ok((rows, left_out))
}
