//! `curves.*` of a sweep: per grid cell, the learning curve across
//! sessions (the paper's per-trial view, over many sessions): the median
//! and interquartile band of the peak spring force, and of touch samples
//! when sessions touch, after each trial.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::Path;

use super::figure::{Axis, Dash, Figure, Panel, Role, Row, Series, Shape, short_number};
use super::style::{self, NEUTRAL, PrintWidth, axis_symbol, symbol, tint};
use super::sweep_table::SweepTable;
use super::{PlotError, RunInfo, Table};
use crate::tables::columns;

/// Sessions per cell a curve is drawn from (the first by index).
pub const SESSIONS_PER_CELL: usize = 2_000;
/// Most cells drawn.
pub const MAX_CELLS: usize = 12;

/// (trial, the pair's peak force, touch samples of both agents).
type TrialRow = (usize, f64, f64);

/// The q-quantile of sorted `values` (linear between order statistics).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (h - lo as f64)
}

/// Per trial 0..=`last`: (q1, median, q3) of the sessions' values, a
/// session that stopped before a trial carrying its last value forward
/// (it no longer changes: converged or capped).
pub fn learning_curve(sessions: &[Vec<(usize, f64)>], last: usize) -> Vec<(f64, f64, f64)> {
    (0..=last)
        .map(|t| {
            let mut values: Vec<f64> = sessions
                .iter()
                .filter_map(|s| {
                    s.iter()
                        .take_while(|(trial, _)| *trial <= t)
                        .last()
                        .map(|(_, v)| *v)
                })
                .filter(|v| v.is_finite())
                .collect();
            values.sort_by(f64::total_cmp);
            (
                quantile(&values, 0.25),
                quantile(&values, 0.5),
                quantile(&values, 0.75),
            )
        })
        .collect()
}

/// The figure `curves.*` shows: per grid cell (at most [`MAX_CELLS`]), the
/// median (line) and interquartile band (fill) over its first
/// [`SESSIONS_PER_CELL`] sessions of the pair's peak spring force after
/// each trial; below, touch samples the same way when any session touches.
pub(super) fn curves_figure_of(
    summary: &SweepTable,
    run_dir: &Path,
    info: &RunInfo,
) -> Result<Figure, PlotError> {
    let axes = summary.axes.clone();
    let Cells {
        order,
        by_cell,
        any_touch,
        last,
    } = read_cells(run_dir, &axes)?;
    let mut force_panels = Vec::new();
    let mut touch_panels = Vec::new();
    let mut used = Vec::new();
    for (&cell, sessions) in &by_cell {
        used.push(sessions.len());
        for (k, panels) in [(0, &mut force_panels), (1, &mut touch_panels)] {
            if k == 1 && !any_touch {
                continue;
            }
            let panel = curve_panel(order[cell].clone(), sessions, k, last, panels.len());
            panels.push(panel);
        }
    }
    let mut caption = format!(
        "{}\n\nLearning curves across sessions: per grid cell, the median (line) and interquartile range (IQR, band) over its first {} sessions (by index) of the pair's peak spring force ‖{}‖ after each trial (T0: the control trial){}. A session that stopped (converged, or reached the cap) carries its last value forward; a diverged one's non-finite values are left out.",
        info.caption(),
        used.iter()
            .copied()
            .max()
            .unwrap_or(0)
            .min(SESSIONS_PER_CELL),
        symbol::F_S,
        if any_touch {
            ", and below the samples either agent touched an obstacle"
        } else {
            ""
        },
    );
    if order.len() > MAX_CELLS {
        caption.push_str(&format!(
            " The first {MAX_CELLS} of {} cells are drawn.",
            order.len()
        ));
    }
    let rows = rows_of(force_panels, touch_panels);
    Ok(Figure {
        name: super::CURVES.into(),
        title: format!(
            "{} · learning curves, {} sessions per cell",
            info.name,
            short_number(used.iter().copied().max().unwrap_or(0) as f64)
        ),
        caption,
        width: PrintWidth::TwoColumns,
        rows,
    }
    .tidy())
}

/// A sweep's trials grouped for the curves.
struct Cells {
    /// Every cell's label ("μ = 0.1, k = 0.5"), in first-seen order.
    order: Vec<String>,
    /// Per cell drawn, per session chosen, its trials' rows.
    by_cell: BTreeMap<usize, BTreeMap<u64, Vec<TrialRow>>>,
    /// Whether any session touched an obstacle.
    any_touch: bool,
    /// The last trial.
    last: usize,
}

/// Rows of `trials.parquet` the curves read at a time (whole row groups).
const SLICE_ROWS: usize = 1 << 16;

/// Reads `trials.parquet` of `run_dir` (its grid axes `axes`) a slice at a
/// time and groups the rows of the first [`SESSIONS_PER_CELL`] sessions
/// (by index) of the first [`MAX_CELLS`] cells: only those are kept, so
/// memory does not grow with the sweep's sessions.
fn read_cells(run_dir: &Path, axes: &[String]) -> Result<Cells, PlotError> {
    read_cells_in(&run_dir.join("trials.parquet"), axes, SLICE_ROWS)
}

/// [`read_cells`] of the trials table at `path`, `slice_rows` rows (whole
/// row groups) at a time.
fn read_cells_in(path: &Path, axes: &[String], slice_rows: usize) -> Result<Cells, PlotError> {
    let mut wanted: Vec<&str> = vec![
        columns::SESSION,
        columns::TRIAL,
        columns::AGENT,
        columns::PEAK_FORCE,
        columns::TOUCH_SAMPLES,
    ];
    wanted.extend(axes.iter().map(String::as_str));
    // Per cell drawn, per session kept (the smallest indices seen), its
    // trials' rows: P's force (the pair's), touches summed over both agents.
    let mut kept: BTreeMap<usize, BTreeMap<u64, Vec<TrialRow>>> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    let (mut any_touch, mut last) = (false, 0.0_f64);
    // The last row's axis values and cell (a session's rows are adjacent).
    let mut previous: Option<(Vec<String>, usize)> = None;
    Table::read_slices(path, &wanted, slice_rows, |table| {
        let session = table.floats(columns::SESSION)?;
        let trial = table.floats(columns::TRIAL)?;
        let agent = table.agents()?;
        let peak = table.floats(columns::PEAK_FORCE)?;
        let touch = table.floats(columns::TOUCH_SAMPLES)?;
        let values: Vec<Vec<String>> = axes
            .iter()
            .map(|a| table.texts(a))
            .collect::<Result<_, _>>()?;
        for r in 0..table.height() {
            let row_values = values.iter().map(|v| &v[r]);
            let cell = match &previous {
                Some((p, cell)) if p.iter().eq(row_values.clone()) => *cell,
                _ => {
                    let cell = cell_index(&mut order, axes, row_values.clone());
                    previous = Some((row_values.cloned().collect(), cell));
                    cell
                }
            };
            any_touch |= touch[r] > 0.0;
            last = last.max(trial[r]);
            if cell >= MAX_CELLS {
                continue;
            }
            let (sessions, id) = (kept.entry(cell).or_default(), session[r] as u64);
            let rows = sessions.entry(id).or_default();
            if trial[r].is_finite() {
                let t = trial[r] as usize;
                match rows.iter_mut().find(|(tt, _, _)| *tt == t) {
                    Some(row) => {
                        if agent[r] == 0 {
                            row.1 = peak[r];
                        }
                        row.2 += touch[r];
                    }
                    None => {
                        rows.push((t, if agent[r] == 0 { peak[r] } else { f64::NAN }, touch[r]))
                    }
                }
            }
            // A session evicted here had SESSIONS_PER_CELL smaller ones
            // kept, which stay: it is never among the first again.
            if sessions.len() > SESSIONS_PER_CELL {
                sessions.pop_last();
            }
        }
        Ok(ControlFlow::Continue(()))
    })?;
    // A session (a cell) without a finite trial draws nothing.
    for sessions in kept.values_mut() {
        sessions.retain(|_, rows| !rows.is_empty());
    }
    kept.retain(|_, sessions| !sessions.is_empty());
    Ok(Cells {
        order,
        by_cell: kept,
        any_touch,
        last: last as usize,
    })
}

/// The index in `order` of the cell whose axes `axes` have `values`
/// ("μ = 0.1, k = 0.5"), appended if first seen.
fn cell_index<'a>(
    order: &mut Vec<String>,
    axes: &[String],
    values: impl Iterator<Item = &'a String>,
) -> usize {
    let key = values
        .zip(axes)
        .map(|(v, a)| format!("{} = {v}", axis_symbol(a)))
        .collect::<Vec<_>>()
        .join(", ");
    match order.iter().position(|k| *k == key) {
        Some(k) => k,
        None => {
            order.push(key);
            order.len() - 1
        }
    }
}

/// The panel of one cell's curve of quantity `k` (0: the pair's peak
/// force, 1: touch samples) over its `sessions`, the `index`-th of its
/// kind: the first has the legend, every fourth the y label.
fn curve_panel(
    title: String,
    sessions: &BTreeMap<u64, Vec<TrialRow>>,
    k: usize,
    last: usize,
    index: usize,
) -> Panel {
    let series_of = |k: usize| -> Vec<Vec<(usize, f64)>> {
        sessions
            .values()
            .map(|rows| {
                let mut s: Vec<(usize, f64)> = rows
                    .iter()
                    .map(|r| (r.0, if k == 0 { r.1 } else { r.2 }))
                    .collect();
                s.sort_by_key(|p| p.0);
                s
            })
            .collect()
    };
    let curve = learning_curve(&series_of(k), last);
    let median: Vec<(f64, f64)> = curve
        .iter()
        .enumerate()
        .map(|(t, c)| (t as f64, c.1))
        .collect();
    let mut band: Vec<(f64, f64)> = curve
        .iter()
        .enumerate()
        .map(|(t, c)| (t as f64, c.2))
        .collect();
    band.extend(curve.iter().enumerate().rev().map(|(t, c)| (t as f64, c.0)));
    band.retain(|p| p.1.is_finite());
    let first = index == 0;
    let mut shapes = Vec::new();
    if band.len() > 2 {
        band.push(band[0]);
        shapes.push(Shape::Outline {
            role: Role::Band,
            points: band.clone(),
            colour: tint(NEUTRAL, 0.6),
            dash: Dash::None,
            width: style::THIN_PT,
            fill: Some(tint(NEUTRAL, 0.75)),
        });
    }
    let values: Vec<f64> = band
        .iter()
        .map(|p| p.1)
        .chain(median.iter().map(|p| p.1))
        .chain([0.0])
        .collect();
    let (label, min_span) = if k == 0 {
        (format!("max ‖{}‖ [N]", symbol::F_S), 0.05)
    } else {
        ("touch samples".to_string(), 1.0)
    };
    let mut series = vec![Series::line("median", NEUTRAL, Dash::Solid, median)];
    if first {
        series.push(Series::key(
            "IQR",
            tint(NEUTRAL, 0.75),
            Dash::Solid,
            style::THICK_PT * 3.0,
            super::figure::Marker::None,
        ));
    }
    let mut panel = Panel::chart(
        title,
        Axis::fit(
            "trial (T0: control)",
            [0.0, last.max(1) as f64].into_iter(),
            1.0,
        ),
        Axis::fit(
            if index.is_multiple_of(4) {
                label.as_str()
            } else {
                ""
            },
            values.into_iter(),
            min_span,
        ),
        series,
    );
    panel.shapes = shapes;
    if !first {
        panel.legend_share = 0.0;
    }
    panel
}

/// The rows of the force panels, then the touch panels, at most four a
/// row (a legend's panel wider by its column), or a note of no trials.
fn rows_of(force_panels: Vec<Panel>, touch_panels: Vec<Panel>) -> Vec<Row> {
    let mut rows = super::survival::rows_of(force_panels);
    rows.extend(super::survival::rows_of(touch_panels));
    if rows.is_empty() {
        rows.push(Row::of(
            2.0,
            vec![super::signals::text_panel("no trials recorded")],
        ));
    }
    rows
}

/// The figure `curves.*` shows of the folder `run_dir` (`title` names it when its manifest
/// does not).
pub fn curves_figure(run_dir: &Path, title: &str) -> Result<Figure, PlotError> {
    curves_figure_of(
        &SweepTable::read(run_dir)?,
        run_dir,
        &RunInfo::read(run_dir, title),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::*;

    /// A trials table of two cells (μ = 0.1, 0.2) of `n` sessions each,
    /// three trials of P and Q per session, written in reverse session
    /// order in row groups of `group` rows; returns its folder.
    fn reversed_trials(n: u64, group: usize) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let (mut session, mut trial, mut agent) = (vec![], vec![], vec![]);
        let (mut peak, mut touch, mut mu) = (vec![], vec![], vec![]);
        for id in (0..2 * n).rev() {
            for t in 0..3_i64 {
                for a in ["P", "Q"] {
                    session.push(id as i64);
                    trial.push(t);
                    agent.push(a);
                    peak.push((id * 3 + t as u64) as f64 + if a == "P" { 0.0 } else { 0.5 });
                    touch.push((id % 7) as i64);
                    mu.push(if id < n { 0.1 } else { 0.2 });
                }
            }
        }
        let mut frame = df!(
            columns::SESSION => session, columns::TRIAL => trial,
            columns::AGENT => agent, columns::PEAK_FORCE => peak,
            columns::TOUCH_SAMPLES => touch, "mu" => mu,
        )
        .unwrap();
        let file = std::fs::File::create(dir.path().join("trials.parquet")).unwrap();
        ParquetWriter::new(file)
            .with_row_group_size(Some(group))
            .finish(&mut frame)
            .unwrap();
        dir
    }

    #[test]
    fn regression_curves_read_trials_in_slices_keep_the_first_sessions_of_each_cell() {
        // 0.3.0 read every row of trials.parquet at once (731 MB for
        // 100,000 sessions); now slices of whole row groups, keeping only
        // the first SESSIONS_PER_CELL sessions (by index) of each cell,
        // whatever the rows' order.
        let n = SESSIONS_PER_CELL as u64 + 37;
        let dir = reversed_trials(n, 1_000);
        let path = dir.path().join("trials.parquet");
        let axes = vec!["mu".to_string()];
        let mut slices = Vec::new();
        crate::tables::read_parquet_slices(&path, &["session"], 2_500, |f| {
            slices.push(f.height());
            Ok::<_, crate::tables::TableError>(ControlFlow::Continue(()))
        })
        .unwrap();
        let rows = 2 * n as usize * 6;
        assert_eq!(slices.iter().sum::<usize>(), rows);
        // Whole row groups, the fewest that make 2,500 rows, but the last.
        let mut reader = ParquetReader::new(std::fs::File::open(&path).unwrap());
        let groups: Vec<usize> = (reader.get_metadata().unwrap().row_groups.iter())
            .map(|g| g.num_rows())
            .collect();
        assert!(groups.len() > 8, "{groups:?}");
        let mut expected = vec![0];
        for g in &groups {
            if *expected.last().unwrap() >= 2_500 {
                expected.push(0);
            }
            *expected.last_mut().unwrap() += g;
        }
        assert_eq!(slices, expected);
        for slice_rows in [1, 2_500, usize::MAX] {
            let cells = read_cells_in(&path, &axes, slice_rows).unwrap();
            // Cells in first-seen order: the rows begin with μ = 0.2's.
            assert_eq!(cells.order, ["μ = 0.2", "μ = 0.1"]);
            assert_eq!(cells.last, 2);
            assert!(cells.any_touch);
            for (cell, first) in [(0, n), (1, 0)] {
                let kept = &cells.by_cell[&cell];
                let ids: Vec<u64> = kept.keys().copied().collect();
                let expected: Vec<u64> = (first..first + SESSIONS_PER_CELL as u64).collect();
                assert_eq!(ids, expected);
                for (&id, rows) in kept {
                    let mut rows = rows.clone();
                    rows.sort_by_key(|r| r.0);
                    let want: Vec<TrialRow> = (0..3)
                        .map(|t| (t, (id * 3 + t as u64) as f64, 2.0 * (id % 7) as f64))
                        .collect();
                    assert_eq!(rows, want, "session {id}");
                }
            }
        }
    }

    #[test]
    fn a_stopped_session_carries_its_last_value_forward() {
        // Two sessions: one stops after trial 1 at 2.0, one goes on.
        let sessions = vec![vec![(0, 4.0), (1, 2.0)], vec![(0, 6.0), (1, 3.0), (2, 1.0)]];
        let curve = learning_curve(&sessions, 2);
        assert_eq!(curve[0].1, 5.0);
        assert_eq!(curve[1].1, 2.5);
        // Trial 2: 2.0 carried, 1.0 measured.
        assert_eq!(curve[2].1, 1.5);
        assert_eq!(curve[2].0, 1.25);
        assert_eq!(curve[2].2, 1.75);
    }
}
