//! A sweep's frames: a chunk's session and trial rows with the swept
//! columns, the tables' metadata, each cell's obstacles.

use polars::prelude::*;
use serde_json::Value;

use super::plan::{Plan, SessionSpec};
use super::summary::value_column;
use crate::run_folder::Provenance;
use crate::sim::{AGENTS, COORDINATE_NAMES, SessionOutcome};
use crate::tables::{SessionRows, TrialRows, columns};

/// The swept columns of one chunk: per grid axis, random axis and session
/// shift coordinate, one value per row; `rows_per_session[k]` rows for the
/// k-th session (agent rows are P then Q, as in the tables).
fn swept_columns(
    plan: &Plan,
    specs: &[&SessionSpec],
    rows: impl Fn(usize) -> usize,
) -> Vec<Column> {
    fn repeat<'a>(values: Vec<&'a Value>, rows: &impl Fn(usize) -> usize) -> Vec<&'a Value> {
        values
            .into_iter()
            .enumerate()
            .flat_map(|(k, v)| std::iter::repeat_n(v, rows(k)))
            .collect()
    }
    let mut columns = Vec::new();
    for (a, axis) in plan.grid.iter().enumerate() {
        let values = specs.iter().map(|s| plan.cell_values(s.cell)[a]).collect();
        columns.push(value_column(
            &axis.axis.name,
            axis.is_numeric(),
            &repeat(values, &rows),
        ));
    }
    for (a, axis) in plan.random.iter().enumerate() {
        let values = specs.iter().map(|s| &s.random_values[a]).collect();
        columns.push(value_column(
            &axis.axis.name,
            axis.is_numeric(),
            &repeat(values, &rows),
        ));
    }
    if plan.session_shift.is_some() {
        for (which, name) in [
            (0, columns::SESSION_START_SHIFT),
            (1, columns::SESSION_GOAL_SHIFT),
        ] {
            for (i, coordinate) in COORDINATE_NAMES.iter().enumerate() {
                // Rows alternate P, Q within a session; each gets its own agent's shift.
                let values: Vec<f64> = specs
                    .iter()
                    .enumerate()
                    .flat_map(|(k, s)| {
                        let shift = if which == 0 {
                            s.session_shift.start
                        } else {
                            s.session_shift.goal
                        };
                        (0..rows(k)).map(move |r| shift[r % AGENTS][i])
                    })
                    .collect();
                columns.push(Column::new(format!("{name}_{coordinate}").into(), values));
            }
        }
    }
    columns
}

/// The rows of `sessions.parquet` and `trials.parquet` of `results` (in
/// that order), with the swept columns: grid and random axes, session shift.
pub(super) fn chunk_frames(
    plan: &Plan,
    results: &[(SessionSpec, SessionOutcome)],
) -> PolarsResult<(DataFrame, DataFrame)> {
    Ok((sessions_frame(plan, results)?, trials_frame(plan, results)?))
}

/// The rows of `sessions.parquet` of `results`, with the swept columns.
pub(super) fn sessions_frame(
    plan: &Plan,
    results: &[(SessionSpec, SessionOutcome)],
) -> PolarsResult<DataFrame> {
    let mut sessions = SessionRows::default();
    for (spec, outcome) in results {
        sessions.push(spec.index, &spec.experiment.scenario, outcome);
    }
    let specs: Vec<&SessionSpec> = results.iter().map(|r| &r.0).collect();
    let mut sessions = sessions.to_frame()?;
    for column in swept_columns(plan, &specs, |_| AGENTS) {
        sessions.with_column(column)?;
    }
    Ok(sessions)
}

/// The rows of `trials.parquet` of `results`, with the swept columns.
pub(super) fn trials_frame(
    plan: &Plan,
    results: &[(SessionSpec, SessionOutcome)],
) -> PolarsResult<DataFrame> {
    let mut trials = TrialRows::with_shifts(plan.shifts_trials());
    for (spec, outcome) in results {
        trials.push(spec.index, outcome);
    }
    let specs: Vec<&SessionSpec> = results.iter().map(|r| &r.0).collect();
    let trial_counts: Vec<usize> = results.iter().map(|r| AGENTS * r.1.trials.len()).collect();
    let mut trials = trials.to_frame()?;
    for column in swept_columns(plan, &specs, |k| trial_counts[k]) {
        trials.with_column(column)?;
    }
    Ok(trials)
}

/// Parquet key-value metadata of a sweep's tables: `provenance`, master
/// seed, number of sessions and each axis column's field.
pub(super) fn sweep_metadata(plan: &Plan, provenance: &Provenance) -> Vec<(String, String)> {
    let mut metadata = provenance.key_values();
    metadata.push(("idmp.master_seed".into(), plan.seed.to_string()));
    metadata.push(("idmp.sessions".into(), plan.sessions().to_string()));
    let axes: std::collections::BTreeMap<&str, &str> = plan
        .grid
        .iter()
        .map(|g| &g.axis)
        .chain(plan.random.iter().map(|r| &r.axis))
        .map(|axis| (axis.name.as_str(), axis.parameter.as_str()))
        .collect();
    metadata.push((
        crate::tables::AXES_KEY.into(),
        serde_json::to_string(&axes).unwrap_or_default(),
    ));
    metadata
}

/// The final tables' metadata: `idmp.sessions` is the sessions they hold
/// (with adaptive replicates fewer than the plan's cells × max).
pub(super) fn final_metadata(
    metadata: &[(String, String)],
    sessions: u64,
) -> Vec<(String, String)> {
    metadata
        .iter()
        .map(|(k, v)| match k.as_str() {
            "idmp.sessions" => (k.clone(), sessions.to_string()),
            _ => (k.clone(), v.clone()),
        })
        .collect()
}

/// `obstacles.parquet` of a sweep: each grid cell's obstacles (as its
/// manifest places them, before random axes or shifts), with the cell
/// index and the grid values, so positions in cm are kept per cell.
pub(super) fn cell_obstacles_frame(plan: &Plan) -> PolarsResult<DataFrame> {
    let mut table: Option<DataFrame> = None;
    for cell in 0..plan.cell_count() {
        let mut frame = crate::tables::obstacle_frame(&plan.cell(cell).scenario.obstacles)?;
        let rows = frame.height();
        let values = plan.cell_values(cell);
        frame.with_column(Column::new(columns::CELL.into(), vec![cell as i64; rows]))?;
        for (axis, value) in plan.grid.iter().zip(values) {
            frame.with_column(value_column(
                &axis.axis.name,
                axis.is_numeric(),
                &vec![value; rows],
            ))?;
        }
        table = Some(match table {
            None => frame,
            Some(mut all) => {
                all.vstack_mut(&frame)?;
                all
            }
        });
    }
    Ok(table.unwrap_or_default())
}
