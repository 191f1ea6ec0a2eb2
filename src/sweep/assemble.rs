//! The final tables of a sweep, assembled from its committed chunks in
//! session order into a [`TableSink`]: sessions and trials (streamed, one
//! row group per chunk or per about a chunk's sessions), summary,
//! survival, obstacles, weights and fits.

use std::path::PathBuf;

use polars::prelude::*;
use serde_json::Value;

use super::adaptive::{Adaptive, CellResults, CellState};
use super::error::SweepError;
use super::frames::cell_obstacles_frame;
use super::geometry::FolderPlan;
use super::options::Cancel;
use super::plan::Plan;
use super::summary::{SummaryAccumulator, add_to_summary};
use crate::run_folder::{RunKind, write_run_files};
use crate::tables::{ParquetSink, Table, TableError, TableSink, columns};

/// Where the committed chunks' rows come from: a run folder's verified
/// parts (of one folder or of shards), or frames kept in memory.
pub(super) trait Parts {
    /// Chunk `k`'s rows of `table` (sessions or trials), verified.
    fn read(&mut self, table: Table, k: u64) -> Result<DataFrame, SweepError>;
}

/// The chunks whose sessions the tables of an adaptive plan hold: every
/// round of every cell up to the one it stopped at. An error names a cell
/// that has not stopped (its shard is missing or incomplete).
pub(super) fn needed_chunks(
    plan: &Plan,
    folder: &FolderPlan,
    rule: &Adaptive,
    results: &CellResults,
) -> Result<Vec<u64>, SweepError> {
    let mut chunks = Vec::new();
    for cell in 0..plan.cell_count() {
        match results.state(rule, cell) {
            CellState::Done { round, .. } => {
                for r in 0..=round {
                    chunks.extend(folder.round_chunks(cell as u64, r));
                }
            }
            CellState::Running { round } => {
                let owner = folder
                    .shard
                    .map(|s| format!("shard {}/{}", cell as u64 % s.count, s.count))
                    .unwrap_or_else(|| "the run".into());
                return Err(SweepError::CellUnfinished {
                    cell,
                    values: plan.describe_cell(cell),
                    round,
                    owner,
                });
            }
        }
    }
    Ok(chunks)
}

/// Streams the rows of every chunk of `chunks` (from `parts`, in order)
/// into the sessions and trials tables of `sink` (row groups of about
/// `row_group_sessions` sessions), computes the summary and survival
/// tables from the sessions, and writes them, the cells' obstacles and the
/// fit tables. Returns the summary. `cancel` stops it between chunks.
pub(super) fn assemble_tables(
    plan: &Plan,
    folder: &FolderPlan,
    parts: &mut dyn Parts,
    chunks: &[u64],
    sink: &mut dyn TableSink,
    metadata: &[(String, String)],
    cancel: &Cancel,
) -> Result<DataFrame, SweepError> {
    let mut summary = SummaryAccumulator::new(plan.cell_count());
    let polars = |table: Table| {
        move |source| TableError::Polars {
            path: table.name().to_string(),
            source,
        }
    };
    for table in [Table::Sessions, Table::Trials] {
        sink.begin(table, metadata)?;
        // Small parts (adaptive rounds) are gathered into row groups of
        // about a chunk's sessions; a fixed sweep's chunks already have
        // that many, one row group each.
        let mut pending: Option<DataFrame> = None;
        let mut pending_sessions = 0u64;
        for (i, &k) in chunks.iter().enumerate() {
            if cancel.is_cancelled() {
                return Err(SweepError::InterruptedAssembling);
            }
            let frame = parts.read(table, k)?;
            if table == Table::Sessions {
                add_to_summary(&mut summary, &frame, plan.replicates as u64)
                    .map_err(polars(table))?;
            }
            let range = folder.range(k);
            pending_sessions += range.end - range.start;
            match &mut pending {
                None => pending = Some(frame),
                Some(all) => {
                    all.vstack_mut(&frame).map_err(polars(table))?;
                }
            }
            if pending_sessions >= folder.chunk_size || i + 1 == chunks.len() {
                let mut frame = pending.take().expect("a frame is pending");
                frame.rechunk_mut();
                sink.append(table, &mut frame)?;
                pending_sessions = 0;
            }
        }
        sink.close(table)?;
    }
    let grid_columns = grid_columns(plan);
    let mut frame = summary
        .to_frame(
            &grid_columns,
            &plan.cell_contexts(),
            plan.deterministic(),
            plan.seed,
            plan.adaptive.as_ref(),
        )
        .map_err(polars(Table::Summary))?;
    let summary_metadata = summary_metadata(plan, &frame, metadata);
    sink.write(Table::Summary, &mut frame, &summary_metadata)?;
    let mut survival = summary
        .survival_frame(&grid_columns)
        .map_err(polars(Table::Survival))?;
    sink.write(Table::Survival, &mut survival, &summary_metadata)?;
    let mut obstacles = cell_obstacles_frame(plan).map_err(polars(Table::Obstacles))?;
    sink.write(Table::Obstacles, &mut obstacles, metadata)?;
    crate::tables::write_fit_tables(
        sink,
        &plan.base_experiment.scenario.kernels,
        &crate::run::fit_rows(&plan.base_experiment),
        metadata,
    )?;
    Ok(frame)
}

/// The final tables of a sweep folder (written by `sink`, a
/// [`ParquetSink`] of the folder), then its run files (a run of `kind`)
/// and plots; returns the files written and the summary. `cancel` stops
/// it between chunks and before the plots.
#[allow(clippy::too_many_arguments)]
pub(super) fn assemble_folder(
    plan: &Plan,
    folder: &FolderPlan,
    parts: &mut dyn Parts,
    chunks: &[u64],
    sink: &mut ParquetSink,
    metadata: &[(String, String)],
    kind: RunKind,
    cancel: &Cancel,
) -> Result<(Vec<PathBuf>, DataFrame), SweepError> {
    let summary = assemble_tables(plan, folder, parts, chunks, sink, metadata, cancel)?;
    let out_dir = sink.dir().to_path_buf();
    let mut files = sink.files();
    files.extend(write_run_files(
        &out_dir,
        &plan.file,
        &plan.manifest_text,
        &plan.name,
        &plan.provenance(kind),
        None,
    )?);
    if cancel.is_cancelled() {
        return Err(SweepError::InterruptedAssembling);
    }
    #[cfg(feature = "plots")]
    files.extend(crate::plots::plot_sweep(&out_dir, &plan.name)?);
    Ok((files, summary))
}

/// The grid axes as summary columns: name, numeric, each cell's value.
fn grid_columns(plan: &Plan) -> Vec<(String, bool, Vec<&Value>)> {
    plan.grid
        .iter()
        .enumerate()
        .map(|(a, g)| {
            let values = (0..plan.cell_count())
                .map(|c| plan.cell_values(c)[a])
                .collect();
            (g.axis.name.clone(), g.is_numeric(), values)
        })
        .collect()
}

/// The summary's and survival table's metadata: the tables' plus the grid
/// axes, the plot's x scale and each column's population.
fn summary_metadata(
    plan: &Plan,
    frame: &DataFrame,
    metadata: &[(String, String)],
) -> Vec<(String, String)> {
    let mut summary_metadata = metadata.to_vec();
    summary_metadata.push((
        "idmp.grid_axes".into(),
        serde_json::to_string(&plan.grid_names()).unwrap_or_default(),
    ));
    summary_metadata.push(("idmp.log_x".into(), plan.log_x.to_string()));
    let populations: std::collections::BTreeMap<&str, &str> = frame
        .get_column_names()
        .iter()
        .filter_map(|name| columns::population(name).map(|p| (name.as_str(), p)))
        .collect();
    summary_metadata.push((
        "idmp.populations".into(),
        serde_json::to_string(&populations).unwrap_or_default(),
    ));
    summary_metadata
}
