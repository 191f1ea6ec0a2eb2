//! Runs a plan on rayon in fixed chunks of sessions. Each finished chunk
//! is committed to the run folder's [`ChunkStore`] by a writer thread, so a
//! run killed at any moment keeps every committed chunk and `--resume`
//! recomputes only the rest. Shards run a pure share of the chunks; `merge`
//! assembles shards. The final tables are assembled in session order, so
//! they do not depend on thread count, chunking of the work, interruptions
//! or shards.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, sync_channel};
use std::time::Instant;

use polars::prelude::*;
use serde_json::Value;

use super::adaptive::{Adaptive, CellResults, CellState};
use super::plan::{Plan, SessionSpec, load_plan};
use super::progress::Progress;
use super::run_specs::run_specs;
use super::store::{ChunkStore, FolderPlan, Shard};
use super::summary::{SummaryAccumulator, add_to_summary, value_column};
use crate::run::{Provenance, RunError};
use crate::runner::{LaneWidth, Runner};
use crate::sim::{COORDINATE_NAMES, SessionOutcome};
use crate::tables::{SessionRows, TableError, TrialRows, columns, read_parquet, write_parquet};

/// How to run a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepOptions {
    /// Worker threads (None: one per core).
    pub threads: Option<usize>,
    /// Overwrite an existing run folder.
    pub force: bool,
    /// Continue a run folder of the same manifest, recomputing only the
    /// chunks it has not committed.
    pub resume: bool,
    /// Sessions per committed chunk (one row group of the final tables).
    pub block_size: usize,
    /// On resume, take the chunk size of the folder (checked against its
    /// ledger) instead of `block_size`: the flag was not given.
    pub folder_chunk_size: bool,
    /// Run only chunks k with k mod count = index.
    pub shard: Option<Shard>,
    /// Show progress on stderr (a bar on a terminal, log lines otherwise).
    pub progress: bool,
    /// Run on kernel instances of at most this many lanes (None: the
    /// widest this CPU runs). Results do not depend on it.
    pub max_lanes: Option<usize>,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            threads: None,
            force: false,
            resume: false,
            block_size: 1024,
            folder_chunk_size: false,
            shard: None,
            progress: true,
            max_lanes: None,
        }
    }
}

/// Set by Ctrl-C (SIGINT) or SIGTERM: the run stops after committing the
/// chunks in flight.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// True while work that stops gracefully on [`INTERRUPTED`] runs (a sweep,
/// the validation of a plan's sessions); otherwise Ctrl-C ends the process
/// at once.
pub static GRACEFUL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// What a finished sweep produced.
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// The run folder.
    pub out_dir: PathBuf,
    /// Sessions run.
    pub sessions: u64,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// `summary.parquet` as written.
    pub summary: DataFrame,
    /// Wall time of the simulation and writing, seconds.
    pub seconds: f64,
    /// Sessions computed by this call (the others were committed before).
    pub computed: u64,
    /// False for a shard, whose tables are assembled by `merge`.
    pub complete: bool,
    /// True when `--resume` found the folder already complete and verified
    /// every output against `run.json` (nothing was written).
    pub already_complete: bool,
}

/// The swept columns of one block: per grid axis, random axis and session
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
                        (0..rows(k)).map(move |r| shift[r % 2][i])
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
pub(super) fn block_frames(
    plan: &Plan,
    results: &[(SessionSpec, SessionOutcome)],
) -> PolarsResult<(DataFrame, DataFrame)> {
    let mut sessions = SessionRows::default();
    let mut trials = TrialRows::default();
    for (spec, outcome) in results {
        sessions.push(spec.index, &spec.experiment.scenario, outcome);
        trials.push(spec.index, outcome);
    }
    let specs: Vec<&SessionSpec> = results.iter().map(|r| &r.0).collect();
    let mut sessions = sessions.to_frame()?;
    let trial_counts: Vec<usize> = results.iter().map(|r| 2 * r.1.trials.len()).collect();
    let mut trials = trials.to_frame()?;
    for column in swept_columns(plan, &specs, |_| 2) {
        sessions.with_column(column)?;
    }
    for column in swept_columns(plan, &specs, |k| trial_counts[k]) {
        trials.with_column(column)?;
    }
    Ok((sessions, trials))
}

/// Receives finished chunks' frames and commits them to `store`, in the
/// order received, until the sender hangs up or a commit fails.
fn commit_chunks(
    store: &mut ChunkStore,
    metadata: &[(String, String)],
    chunks: Receiver<Vec<(u64, DataFrame, DataFrame)>>,
) -> Result<(), RunError> {
    for group in chunks {
        store.commit(group, metadata)?;
    }
    Ok(())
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

/// Runs the plan's sessions (its shard's, with `options.shard`) into
/// `out_dir`, committing every chunk as it finishes, then — unless this is a
/// shard — assembles `sessions.parquet`, `trials.parquet`, `summary.parquet`
/// and the plots. With `options.resume`, committed chunks are kept and not
/// recomputed. Memory: O(chunk · trials) rows plus the summary's
/// O(sessions) numbers.
pub fn run_sweep(
    plan: &Plan,
    out_dir: &Path,
    options: &SweepOptions,
) -> Result<SweepResult, RunError> {
    let started = Instant::now();
    GRACEFUL.store(true, Ordering::SeqCst);
    let out_dir = &crate::run::resolve_out(out_dir)?;
    let (store, opened) = ChunkStore::open(plan, out_dir, options)?;
    let folder = store.plan().clone();
    if opened.complete {
        return Ok(SweepResult {
            out_dir: out_dir.to_path_buf(),
            sessions: plan.sessions(),
            files: Vec::new(),
            summary: read_parquet(&out_dir.join("summary.parquet"))?,
            seconds: started.elapsed().as_secs_f64(),
            computed: 0,
            complete: true,
            already_complete: true,
        });
    }
    if let Some(reason) = &opened.damaged {
        eprintln!("[idmp] {reason}: rebuilding the run's tables and plots");
    }
    for (k, reason) in &opened.recomputing {
        eprintln!("[idmp] {reason}: chunk {k} is recomputed");
    }
    let metadata = sweep_metadata(plan, &Provenance::new(&plan.manifest_text));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    let mut committed = store.committed_chunks();
    // Adaptive replicates: what the committed chunks found so far.
    let mut cell_results = match &plan.adaptive {
        Some(_) => {
            let mut results = plan.cell_results();
            for k in store.entry_chunks() {
                let frame = store.read_entry("sessions", k)?;
                results
                    .record(&frame)
                    .map_err(|source| TableError::Polars {
                        path: store.part_path("sessions", k).display().to_string(),
                        source,
                    })?;
            }
            Some(results)
        }
        None => None,
    };
    let (sender, receiver) = sync_channel::<Vec<(u64, DataFrame, DataFrame)>>(2);
    let writer = {
        let mut store = store;
        let metadata = metadata.clone();
        std::thread::spawn(move || {
            let written = commit_chunks(&mut store, &metadata, receiver);
            (store, written)
        })
    };
    let width = options
        .max_lanes
        .map_or_else(LaneWidth::detect, LaneWidth::at_most);
    let runner = Runner {
        width,
        threads: pool.current_num_threads(),
    };
    let mut failure = None;
    let mut computed = 0;
    // Waves: a fixed plan is one wave of every chunk it owns; an adaptive
    // one a wave per round, of the next round of every cell still short
    // of its target.
    let mut first_wave = true;
    'waves: loop {
        let todo = match (&plan.adaptive, &cell_results) {
            (Some(rule), Some(results)) => {
                let running = running_cells(plan, &folder, rule, results);
                let todo: Vec<u64> = running
                    .iter()
                    .flat_map(|&(cell, round)| folder.round_chunks(cell, round))
                    .filter(|k| !committed.contains(k))
                    .collect();
                if !running.is_empty() && todo.is_empty() {
                    failure = Some(RunError::Folder(format!(
                        "{}: {} cells lack results of committed chunks; rerun with --force to start over",
                        out_dir.display(),
                        running.len()
                    )));
                }
                if options.progress && !todo.is_empty() {
                    let owned = (0..plan.cell_count() as u64)
                        .filter(|&c| folder.owns_cell(c))
                        .count();
                    let sessions: u64 = todo.iter().map(|&k| chunk_len(&folder, k)).sum();
                    let rounds: BTreeSet<usize> = running.iter().map(|r| r.1).collect();
                    let rounds: Vec<String> = rounds.iter().map(|r| r.to_string()).collect();
                    eprintln!(
                        "[idmp] round {}: {sessions} sessions for the {} of {owned} cells still short of the target",
                        rounds.join(", "),
                        running.len()
                    );
                }
                todo
            }
            _ if first_wave => (0..folder.chunks())
                .filter(|k| folder.owns(*k) && !committed.contains(k))
                .collect(),
            _ => Vec::new(),
        };
        first_wave = false;
        if todo.is_empty() || failure.is_some() {
            break;
        }
        let todo_sessions: u64 = todo.iter().map(|&k| chunk_len(&folder, k)).sum();
        let progress = if plan.adaptive.is_some() {
            Progress::round(todo_sessions, options.progress)
        } else {
            Progress::new(todo_sessions, options.progress)
        };
        for group in chunk_groups(&folder, &todo, folder.chunk_size) {
            if INTERRUPTED.load(Ordering::Relaxed) {
                progress.finish();
                break 'waves;
            }
            let results = match run_chunks(plan, &folder, &group, &runner, &pool, &progress) {
                Ok(r) => r,
                Err(e) => {
                    failure = Some(RunError::Manifest(e));
                    progress.finish();
                    break 'waves;
                }
            };
            // The group's chunks are committed together (one pair of parts).
            let mut frames = Vec::with_capacity(group.len());
            let mut sessions_run = 0;
            for (k, results) in group.iter().zip(results) {
                let (sessions, trials) =
                    block_frames(plan, &results).map_err(|source| TableError::Polars {
                        path: out_dir.join("parts").display().to_string(),
                        source,
                    })?;
                if let Some(cells) = &mut cell_results {
                    cells
                        .record(&sessions)
                        .map_err(|source| TableError::Polars {
                            path: out_dir.join("parts").display().to_string(),
                            source,
                        })?;
                }
                sessions_run += results.len() as u64;
                frames.push((*k, sessions, trials));
            }
            if sender.send(frames).is_err() {
                progress.finish();
                break 'waves; // The writer failed; its error is reported below.
            }
            committed.extend(group.iter().copied());
            computed += sessions_run;
        }
        progress.finish();
    }
    drop(sender);
    let (store, written) = writer
        .join()
        .map_err(|_| RunError::Threads("the parquet writer thread panicked".into()))?;
    if let Err(e) = written {
        return Err(match e {
            RunError::Lock(lock) => RunError::Lock(lock),
            other => RunError::Commit {
                source: Box::new(other),
                committed: store.committed_chunks().len() as u64,
                chunks: folder.chunks(),
            },
        });
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let done = store.committed_chunks();
    let sessions_done = || done.iter().map(|&k| chunk_len(&folder, k)).sum::<u64>();
    let finished = match (&plan.adaptive, &cell_results) {
        (Some(rule), Some(results)) => running_cells(plan, &folder, rule, results).is_empty(),
        _ => (0..folder.chunks()).all(|k| !folder.owns(k) || done.contains(&k)),
    };
    if !finished {
        return Err(RunError::Interrupted {
            committed: sessions_done(),
            total: plan.sessions(),
            adaptive: plan.adaptive.is_some(),
        });
    }
    if folder.shard.is_some() {
        return Ok(SweepResult {
            out_dir: out_dir.to_path_buf(),
            sessions: plan.sessions(),
            files: done
                .iter()
                .flat_map(|&k| [store.part_path("trials", k), store.part_path("sessions", k)])
                .collect(),
            summary: DataFrame::empty(),
            seconds: started.elapsed().as_secs_f64(),
            computed,
            complete: false,
            already_complete: false,
        });
    }
    let chunks = match (&plan.adaptive, &cell_results) {
        (Some(rule), Some(results)) => needed_chunks(plan, &folder, rule, results)?,
        _ => (0..folder.chunks()).collect(),
    };
    let sessions: u64 = chunks.iter().map(|&k| chunk_len(&folder, k)).sum();
    let (mut files, summary) = assemble(
        plan,
        std::slice::from_ref(&store),
        &chunks,
        out_dir,
        &final_metadata(&metadata, sessions),
        crate::run::SWEEP_FILES,
    )?;
    files.push(store.write_final_ledger(out_dir)?);
    files.push(out_dir.join("plan.json"));
    let provenance = plan.provenance(crate::run::SWEEP_FILES);
    files.push(crate::run::finish_folder(
        out_dir,
        &files,
        &plan.file,
        &plan.manifest_text,
        &plan.name,
        &provenance,
    )?);
    store.drop_parts()?;
    files.sort();
    files.dedup();
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions,
        files,
        summary,
        seconds: started.elapsed().as_secs_f64(),
        computed,
        complete: true,
        already_complete: false,
    })
}

/// The final tables' metadata: `idmp.sessions` is the sessions they hold
/// (with adaptive replicates fewer than the plan's cells × max).
fn final_metadata(metadata: &[(String, String)], sessions: u64) -> Vec<(String, String)> {
    metadata
        .iter()
        .map(|(k, v)| match k.as_str() {
            "idmp.sessions" => (k.clone(), sessions.to_string()),
            _ => (k.clone(), v.clone()),
        })
        .collect()
}

/// Sessions in chunk `k`.
fn chunk_len(folder: &FolderPlan, k: u64) -> u64 {
    let range = folder.range(k);
    range.end - range.start
}

/// The cells of this folder that need more sessions under `rule`, each
/// with the round whose sessions it needs.
fn running_cells(
    plan: &Plan,
    folder: &FolderPlan,
    rule: &Adaptive,
    results: &CellResults,
) -> Vec<(u64, usize)> {
    (0..plan.cell_count())
        .filter(|&c| folder.owns_cell(c as u64))
        .filter_map(|c| match results.state(rule, c) {
            CellState::Running { round } => Some((c as u64, round)),
            CellState::Done { .. } => None,
        })
        .collect()
}

/// The chunks whose sessions the tables of an adaptive plan hold: every
/// round of every cell up to the one it stopped at. An error names a cell
/// that has not stopped (its shard is missing or incomplete).
fn needed_chunks(
    plan: &Plan,
    folder: &FolderPlan,
    rule: &Adaptive,
    results: &CellResults,
) -> Result<Vec<u64>, RunError> {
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
                return Err(RunError::Folder(format!(
                    "grid cell {cell} ({}) has not reached its target or `max`: the sessions of its round {round} are missing; run or resume {owner} (with adaptive replicates, cell c belongs to shard c mod N)",
                    plan.describe_cell(cell)
                )));
            }
        }
    }
    Ok(chunks)
}

/// `todo` cut into groups of consecutive chunks of about `sessions`
/// sessions together (small chunks of adaptive rounds run side by side).
fn chunk_groups(folder: &FolderPlan, todo: &[u64], sessions: u64) -> Vec<Vec<u64>> {
    let mut groups: Vec<Vec<u64>> = Vec::new();
    let mut size = 0;
    for &k in todo {
        let n = chunk_len(folder, k);
        match groups.last_mut() {
            Some(group) if size + n <= sessions.max(1) => {
                group.push(k);
                size += n;
            }
            _ => {
                groups.push(vec![k]);
                size = n;
            }
        }
    }
    groups
}

/// Runs the sessions of chunks `group` together; their results, per chunk.
fn run_chunks(
    plan: &Plan,
    folder: &FolderPlan,
    group: &[u64],
    runner: &Runner,
    pool: &rayon::ThreadPool,
    progress: &Progress,
) -> Result<Vec<Vec<(SessionSpec, SessionOutcome)>>, crate::manifest::ManifestError> {
    let sessions: Vec<u64> = group.iter().flat_map(|&k| folder.range(k)).collect();
    let batch = plan.sessions_per_batch().max(1);
    let released = std::sync::Arc::new(crate::sim::ForcingTable { values: Vec::new() });
    let mut results = Vec::with_capacity(sessions.len());
    pool.install(|| {
        // Sessions with their own forcing tables (random axes) run in
        // batches whose tables fit the plan's memory budget.
        for indices in sessions.chunks(batch) {
            let specs = indices
                .iter()
                .map(|&i| plan.session(i))
                .collect::<Result<Vec<_>, _>>()?;
            let outcomes = run_specs(&specs, plan.seed, runner);
            for outcome in &outcomes {
                progress.record(outcome);
            }
            results.extend(specs.into_iter().zip(outcomes).map(|(mut spec, outcome)| {
                spec.forcing = std::sync::Arc::clone(&released);
                (spec, outcome)
            }));
        }
        Ok::<_, crate::manifest::ManifestError>(())
    })?;
    let mut per_chunk = Vec::with_capacity(group.len());
    let mut rest = results.into_iter();
    for &k in group {
        per_chunk.push(rest.by_ref().take(chunk_len(folder, k) as usize).collect());
    }
    Ok(per_chunk)
}

/// Streams the parts of every chunk (found in `sources`) into the final
/// `sessions.parquet` and `trials.parquet` of `out_dir`, in chunk order,
/// computes `summary.parquet` from the sessions and draws the plots.
fn assemble(
    plan: &Plan,
    sources: &[ChunkStore],
    chunks: &[u64],
    out_dir: &Path,
    metadata: &[(String, String)],
    writes: &[&str],
) -> Result<(Vec<PathBuf>, DataFrame), RunError> {
    let mut summary = SummaryAccumulator::new(plan.cell_count());
    let row_group = sources.first().map_or(1024, |s| s.plan().chunk_size);
    let mut files =
        ChunkStore::merge_parts(sources, chunks, row_group, out_dir, metadata, |frame| {
            add_to_summary(&mut summary, frame, plan.replicates as u64)
        })?;
    let grid_columns: Vec<(String, bool, Vec<&Value>)> = plan
        .grid
        .iter()
        .enumerate()
        .map(|(a, g)| {
            let values = (0..plan.cell_count())
                .map(|c| plan.cell_values(c)[a])
                .collect();
            (g.axis.name.clone(), g.is_numeric(), values)
        })
        .collect();
    let summary_path = out_dir.join("summary.parquet");
    let mut frame = summary
        .to_frame(
            &grid_columns,
            &plan.cell_contexts(),
            plan.deterministic(),
            plan.seed,
            plan.adaptive.as_ref(),
        )
        .map_err(|source| TableError::Polars {
            path: summary_path.display().to_string(),
            source,
        })?;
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
    write_parquet(&summary_path, &mut frame, &summary_metadata)?;
    files.push(summary_path);
    let survival_path = out_dir.join("survival.parquet");
    let mut survival =
        summary
            .survival_frame(&grid_columns)
            .map_err(|source| TableError::Polars {
                path: survival_path.display().to_string(),
                source,
            })?;
    write_parquet(&survival_path, &mut survival, &summary_metadata)?;
    files.push(survival_path);
    files.push(write_cell_obstacles(plan, out_dir, metadata)?);
    files.extend(crate::tables::write_fit_tables(
        out_dir,
        &plan.base_experiment.scenario.kernels,
        &crate::run::fit_rows(&plan.base_experiment),
        metadata,
    )?);
    files.extend(crate::run::write_run_files(
        out_dir,
        &plan.file,
        &plan.manifest_text,
        &plan.name,
        &plan.provenance(writes),
        None,
    )?);
    interrupted_check()?;
    files.extend(crate::plots::plot_sweep(out_dir, &plan.name)?);
    Ok((files, frame))
}

/// Stops between the phases of the final assembly on Ctrl-C or SIGTERM
/// (every chunk is committed by then: `--resume` finishes).
pub(super) fn interrupted_check() -> Result<(), RunError> {
    if INTERRUPTED.load(Ordering::Relaxed) {
        return Err(RunError::Folder(
            "interrupted during the final tables and plots: every chunk is committed; rerun the same command with --resume to finish".into(),
        ));
    }
    Ok(())
}

/// `path` with its longest existing prefix resolved (links included).
fn real_path(path: &Path) -> PathBuf {
    let mut rest = Vec::new();
    let mut current = path.to_path_buf();
    loop {
        if let Ok(real) = std::fs::canonicalize(&current) {
            return rest.iter().rev().fold(real, |p, c| p.join(c));
        }
        match (current.file_name(), current.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name.to_os_string());
                current = if parent.as_os_str().is_empty() {
                    PathBuf::from(".")
                } else {
                    parent.to_path_buf()
                };
            }
            _ => return path.to_path_buf(),
        }
    }
}

/// `obstacles.parquet` of a sweep: each grid cell's obstacles (as its
/// manifest places them, before random axes or shifts), with the cell
/// index and the grid values, so positions in cm are kept per cell.
fn write_cell_obstacles(
    plan: &Plan,
    out_dir: &Path,
    metadata: &[(String, String)],
) -> Result<PathBuf, RunError> {
    let path = out_dir.join("obstacles.parquet");
    let polars_error = |source| TableError::Polars {
        path: path.display().to_string(),
        source,
    };
    let mut table: Option<DataFrame> = None;
    for cell in 0..plan.cell_count() {
        let mut frame = crate::tables::obstacle_frame(&plan.cell(cell).scenario.obstacles)
            .map_err(polars_error)?;
        let rows = frame.height();
        let values = plan.cell_values(cell);
        frame
            .with_column(Column::new(columns::CELL.into(), vec![cell as i64; rows]))
            .map_err(polars_error)?;
        for (axis, value) in plan.grid.iter().zip(values) {
            frame
                .with_column(value_column(
                    &axis.axis.name,
                    axis.is_numeric(),
                    &vec![value; rows],
                ))
                .map_err(polars_error)?;
        }
        table = Some(match table {
            None => frame,
            Some(mut all) => {
                all.vstack_mut(&frame).map_err(polars_error)?;
                all
            }
        });
    }
    let mut table = table.unwrap_or_default();
    write_parquet(&path, &mut table, metadata)?;
    Ok(path)
}

/// Merges shard folders of one plan into `out_dir`: checks that every
/// folder was written by the same manifest and that every chunk of the
/// plan is present exactly once, then writes the tables and plots an
/// unsharded run writes (identical rows and values).
pub fn merge_shards(
    shard_dirs: &[PathBuf],
    out_dir: &Path,
    force: bool,
) -> Result<SweepResult, RunError> {
    let started = Instant::now();
    let Some(first) = shard_dirs.first() else {
        return Err(RunError::Folder(
            "merge needs at least one shard folder".into(),
        ));
    };
    let resolve = |dir: &Path| {
        if !dir.is_dir() {
            return Err(RunError::Folder(format!(
                "{} is not a folder; give the shard folders of `idmp run --shard`",
                dir.display()
            )));
        }
        std::fs::canonicalize(dir).map_err(|source| RunError::Io {
            path: dir.to_path_buf(),
            source,
        })
    };
    let shard_dirs = shard_dirs
        .iter()
        .map(|d| resolve(d))
        .collect::<Result<Vec<_>, _>>()?;
    let shard_dirs = &shard_dirs[..];
    for (i, dir) in shard_dirs.iter().enumerate() {
        if shard_dirs[..i].contains(dir) {
            return Err(RunError::Folder(format!(
                "{} is listed twice; give each shard folder once",
                dir.display()
            )));
        }
    }
    if shard_dirs.iter().any(|d| real_path(out_dir).starts_with(d)) {
        return Err(RunError::Folder(format!(
            "--out {} is one of the shard folders or inside one; merge into a new folder",
            out_dir.display()
        )));
    }
    let manifest_file = first.join("manifest.json");
    let plan = load_plan(&manifest_file)?;
    let hash = crate::run::manifest_hash(&plan.manifest_text);
    let sources = ChunkStore::open_shards(shard_dirs, &hash, &plan.inputs.records())?;
    let folder = sources.last().expect("at least one folder").plan().clone();
    let chunks: Vec<u64> = match &plan.adaptive {
        Some(rule) => {
            let mut results = plan.cell_results();
            for source in &sources {
                for k in source.entry_chunks() {
                    let frame = source.read_entry("sessions", k)?;
                    results
                        .record(&frame)
                        .map_err(|e| RunError::Folder(format!("chunk {k}: {e}")))?;
                }
            }
            needed_chunks(&plan, &folder, rule, &results)?
        }
        None => (0..folder.chunks()).collect(),
    };
    let sessions: u64 = chunks.iter().map(|&k| chunk_len(&folder, k)).sum();
    let out_dir = &crate::run::resolve_out(out_dir)?;
    let _lock = crate::run::prepare_out_dir(out_dir, force, crate::run::MERGED_FILES).map_err(
        |e| match e {
            RunError::Exists(dir) => RunError::Folder(format!(
                "{} already holds a run; pass --force to replace it (idmp removes only its own files), or choose another --out",
                dir.display()
            )),
            other => other,
        },
    )?;
    let provenance = plan.provenance(crate::run::MERGED_FILES);
    crate::run::write_intent(
        out_dir,
        &manifest_file,
        &plan.manifest_text,
        &plan.name,
        &provenance,
    )?;
    let mut files = plan
        .inputs
        .write_copies(out_dir)
        .map_err(|source| RunError::Io {
            path: out_dir.join(crate::inputs::INPUTS_DIR),
            source,
        })?;
    let metadata = sweep_metadata(&plan, &provenance);
    let (assembled, summary) = assemble(
        &plan,
        &sources,
        &chunks,
        out_dir,
        &final_metadata(&metadata, sessions),
        crate::run::MERGED_FILES,
    )?;
    files.extend(assembled);
    files.push(crate::run::finish_folder(
        out_dir,
        &files,
        &manifest_file,
        &plan.manifest_text,
        &plan.name,
        &provenance,
    )?);
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions,
        files,
        summary,
        seconds: started.elapsed().as_secs_f64(),
        computed: 0,
        complete: true,
        already_complete: false,
    })
}
