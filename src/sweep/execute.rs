//! Runs a plan on rayon in fixed chunks of sessions. Each finished chunk
//! is committed to the run folder's [`ChunkStore`] by a writer thread, so a
//! run killed at any moment keeps every committed chunk and `--resume`
//! recomputes only the rest; or, without a folder ([`run_sweep_to`]),
//! kept in memory. Shards run a pure share of the chunks; `merge`
//! assembles shards. The final tables are assembled in session order, so
//! they do not depend on thread count, chunking of the work,
//! interruptions or shards.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::mpsc::sync_channel;
use std::time::Instant;

use polars::prelude::*;

use super::adaptive::{Adaptive, CellResults, CellState};
use super::assemble::{Parts, assemble_folder, assemble_tables, needed_chunks};
use super::error::SweepError;
use super::frames::{chunk_frames, final_metadata, sweep_metadata};
use super::geometry::{FOLDER_FORMAT, FolderPlan};
use super::options::{SweepEvents, SweepOptions};
use super::plan::{Plan, SessionSpec};
use super::run_specs::run_specs;
use super::store::{ChunkStore, StoreParts};
use crate::run_folder::{Provenance, RunKind, finish_folder, manifest_hash, resolve_out};
use crate::runner::{LaneWidth, Runner};
use crate::sim::SessionOutcome;
use crate::tables::{MemorySink, ParquetSink, Table, TableError, TableSink, read_parquet};

/// A chunk's frames: its index, its sessions rows and its trials rows.
type ChunkFrames = (u64, DataFrame, DataFrame);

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

/// The thread pool and runner `options` ask for.
fn engine(options: &SweepOptions) -> Result<(rayon::ThreadPool, Runner), SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| SweepError::Threads(e.to_string()))?;
    let width = options
        .max_lanes
        .map_or_else(LaneWidth::detect, LaneWidth::at_most);
    let runner = Runner {
        width,
        threads: pool.current_num_threads(),
    };
    Ok((pool, runner))
}

/// Where a sweep stands: the chunks committed, what the adaptive plan's
/// cells found so far, the sessions computed by this call.
struct Waves {
    committed: BTreeSet<u64>,
    cell_results: Option<CellResults>,
    computed: u64,
}

impl Waves {
    /// Runs waves of chunks until every chunk this folder owns is
    /// committed (a fixed plan: one wave; an adaptive one: a wave per
    /// round, of the next round of every cell still short of its target),
    /// the token is cancelled, or `commit` (handed each group's frames)
    /// fails. `dir` names the folder in errors.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        plan: &Plan,
        folder: &FolderPlan,
        options: &SweepOptions,
        engine: &(rayon::ThreadPool, Runner),
        dir: &Path,
        commit: &mut dyn FnMut(Vec<ChunkFrames>) -> bool,
    ) -> Result<(), SweepError> {
        let events = options.events.as_ref();
        let mut first_wave = true;
        loop {
            let todo = self.todo(plan, folder, events, dir, first_wave)?;
            first_wave = false;
            if todo.is_empty() {
                return Ok(());
            }
            let todo_sessions: u64 = todo.iter().map(|&k| chunk_len(folder, k)).sum();
            events.wave_started(todo_sessions, plan.adaptive.is_some());
            let stopped = self.wave(plan, folder, &todo, options, engine, commit);
            events.wave_finished();
            if !stopped? {
                return Ok(());
            }
        }
    }

    /// The chunks of the next wave.
    fn todo(
        &self,
        plan: &Plan,
        folder: &FolderPlan,
        events: &dyn SweepEvents,
        dir: &Path,
        first_wave: bool,
    ) -> Result<Vec<u64>, SweepError> {
        let Some((rule, results)) = plan.adaptive.as_ref().zip(self.cell_results.as_ref()) else {
            return Ok(if first_wave {
                (0..folder.chunks())
                    .filter(|k| folder.owns(*k) && !self.committed.contains(k))
                    .collect()
            } else {
                Vec::new()
            });
        };
        let running = running_cells(plan, folder, rule, results);
        let todo: Vec<u64> = running
            .iter()
            .flat_map(|&(cell, round)| folder.round_chunks(cell, round))
            .filter(|k| !self.committed.contains(k))
            .collect();
        if !running.is_empty() && todo.is_empty() {
            return Err(SweepError::CellsWithoutResults {
                dir: dir.to_path_buf(),
                cells: running.len(),
            });
        }
        if !todo.is_empty() {
            let owned = (0..plan.cell_count() as u64)
                .filter(|&c| folder.owns_cell(c))
                .count();
            let sessions: u64 = todo.iter().map(|&k| chunk_len(folder, k)).sum();
            let rounds: BTreeSet<usize> = running.iter().map(|r| r.1).collect();
            let rounds: Vec<String> = rounds.iter().map(|r| r.to_string()).collect();
            events.message(&format!(
                "round {}: {sessions} sessions for the {} of {owned} cells still short of the target",
                rounds.join(", "),
                running.len()
            ));
        }
        Ok(todo)
    }

    /// Runs the chunks `todo` in groups, committing each group's frames;
    /// false when it stopped early (cancelled, or the committer failed).
    fn wave(
        &mut self,
        plan: &Plan,
        folder: &FolderPlan,
        todo: &[u64],
        options: &SweepOptions,
        (pool, runner): &(rayon::ThreadPool, Runner),
        commit: &mut dyn FnMut(Vec<ChunkFrames>) -> bool,
    ) -> Result<bool, SweepError> {
        for group in chunk_groups(folder, todo, folder.chunk_size) {
            if options.cancel.is_cancelled() {
                return Ok(false);
            }
            let results = run_chunks(plan, folder, &group, runner, pool, options.events.as_ref())?;
            // The group's chunks are committed together (one pair of parts).
            let polars = |source| TableError::Polars {
                path: "parts".into(),
                source,
            };
            let mut frames = Vec::with_capacity(group.len());
            let mut sessions_run = 0;
            for (k, results) in group.iter().zip(results) {
                let (sessions, trials) = chunk_frames(plan, &results).map_err(polars)?;
                if let Some(cells) = &mut self.cell_results {
                    cells.record(&sessions).map_err(polars)?;
                }
                sessions_run += results.len() as u64;
                frames.push((*k, sessions, trials));
            }
            let sizes: Vec<(u64, u64)> = frames
                .iter()
                .map(|(k, sessions, _)| (*k, (sessions.height() / crate::sim::AGENTS) as u64))
                .collect();
            if !commit(frames) {
                return Ok(false); // The committer failed; its error is reported by the caller.
            }
            for (k, n) in sizes {
                options.events.chunk_committed(k, n);
            }
            self.committed.extend(group.iter().copied());
            self.computed += sessions_run;
        }
        Ok(true)
    }

    /// True when every chunk the plan needs of this folder is committed.
    fn finished(&self, plan: &Plan, folder: &FolderPlan, done: &BTreeSet<u64>) -> bool {
        match plan.adaptive.as_ref().zip(self.cell_results.as_ref()) {
            Some((rule, results)) => running_cells(plan, folder, rule, results).is_empty(),
            None => (0..folder.chunks()).all(|k| !folder.owns(k) || done.contains(&k)),
        }
    }

    /// The chunks the final tables hold.
    fn chunks(&self, plan: &Plan, folder: &FolderPlan) -> Result<Vec<u64>, SweepError> {
        match plan.adaptive.as_ref().zip(self.cell_results.as_ref()) {
            Some((rule, results)) => needed_chunks(plan, folder, rule, results),
            None => Ok((0..folder.chunks()).collect()),
        }
    }
}

/// The committed chunks of `store` and, with adaptive replicates, what
/// they found.
fn waves_of(plan: &Plan, store: &ChunkStore) -> Result<Waves, SweepError> {
    let cell_results = match &plan.adaptive {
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
    Ok(Waves {
        committed: store.committed_chunks(),
        cell_results,
        computed: 0,
    })
}

/// Runs the plan's sessions (its shard's, with `options.shard`) into
/// `out_dir`, committing every chunk as it finishes, then — unless this is a
/// shard — assembles `sessions.parquet`, `trials.parquet`, `summary.parquet`
/// and the plots. With `options.resume`, committed chunks are kept and not
/// recomputed. `options.cancel` stops it after the chunks in flight are
/// committed; `options.events` hears of progress. Memory: O(chunk · trials)
/// rows plus the summary's O(sessions) numbers.
pub fn run_sweep(
    plan: &Plan,
    out_dir: &Path,
    options: &SweepOptions,
) -> Result<SweepResult, SweepError> {
    let started = Instant::now();
    let out_dir = &resolve_out(out_dir)?;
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
        options
            .events
            .message(&format!("{reason}: rebuilding the run's tables and plots"));
    }
    for (k, reason) in &opened.recomputing {
        options
            .events
            .message(&format!("{reason}: chunk {k} is recomputed"));
    }
    let metadata = sweep_metadata(plan, &Provenance::new(&plan.manifest_text));
    let engine = engine(options)?;
    let mut waves = waves_of(plan, &store)?;
    // A writer thread commits the chunks as the workers finish them.
    let (sender, receiver) = sync_channel::<Vec<ChunkFrames>>(2);
    let writer = {
        let mut store = store;
        let metadata = metadata.clone();
        std::thread::spawn(move || {
            let written = receiver
                .into_iter()
                .try_for_each(|group| store.commit(group, &metadata));
            (store, written)
        })
    };
    let waved = waves.run(plan, &folder, options, &engine, out_dir, &mut |frames| {
        sender.send(frames).is_ok()
    });
    drop(sender);
    let (store, written) = writer
        .join()
        .map_err(|_| SweepError::Threads("the parquet writer thread panicked".into()))?;
    if let Err(e) = written {
        return Err(match e {
            super::error::StoreError::Folder(crate::run_folder::FolderError::Lock(lock)) => {
                crate::run_folder::FolderError::Lock(lock).into()
            }
            other => SweepError::Commit {
                source: Box::new(other.into()),
                committed: store.committed_chunks().len() as u64,
                chunks: folder.chunks(),
            },
        });
    }
    waved?;
    let done = store.committed_chunks();
    if !waves.finished(plan, &folder, &done) {
        return Err(SweepError::Interrupted {
            committed: done.iter().map(|&k| chunk_len(&folder, k)).sum(),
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
            computed: waves.computed,
            complete: false,
            already_complete: false,
        });
    }
    let (sessions, files, summary) =
        assemble_sweep_folder(plan, &store, &folder, &waves, &metadata, options)?;
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions,
        files,
        summary,
        seconds: started.elapsed().as_secs_f64(),
        computed: waves.computed,
        complete: true,
        already_complete: false,
    })
}

/// The final tables of a finished sweep folder, its ledger, plan and
/// record (complete), its parts dropped: the sessions the tables hold,
/// the files written and the summary.
fn assemble_sweep_folder(
    plan: &Plan,
    store: &ChunkStore,
    folder: &FolderPlan,
    waves: &Waves,
    metadata: &[(String, String)],
    options: &SweepOptions,
) -> Result<(u64, Vec<PathBuf>, DataFrame), SweepError> {
    let out_dir = &store.dir;
    let chunks = waves.chunks(plan, folder)?;
    let sessions: u64 = chunks.iter().map(|&k| chunk_len(folder, k)).sum();
    let mut sink = ParquetSink::new(out_dir);
    let (mut files, summary) = assemble_folder(
        plan,
        folder,
        &mut StoreParts::new(std::slice::from_ref(store), &chunks)?,
        &chunks,
        &mut sink,
        &final_metadata(metadata, sessions),
        RunKind::Sweep,
        &options.cancel,
    )?;
    files.push(store.write_final_ledger(out_dir)?);
    files.push(out_dir.join("plan.json"));
    let provenance = plan.provenance(RunKind::Sweep);
    files.push(finish_folder(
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
    Ok((sessions, files, summary))
}

/// What a sweep run without a folder produced ([`run_sweep_to`]).
#[derive(Clone, Debug)]
pub struct SweepTables {
    /// Sessions the tables hold.
    pub sessions: u64,
    /// The summary table (also written to the sink).
    pub summary: DataFrame,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Chunk frames kept in memory as the parts of the final tables.
impl Parts for MemorySink {
    fn read(&mut self, table: Table, k: u64) -> Result<DataFrame, SweepError> {
        self.part(table, k).cloned().ok_or_else(|| {
            super::error::StoreError::NotCommitted {
                chunk: k,
                dir: None,
            }
            .into()
        })
    }
}

/// Runs every session of `plan` without a run folder (no lock, no
/// ledger, no resume, nothing on disk but what `sink` writes): the chunks'
/// frames are kept in memory, then the final tables — sessions, trials,
/// summary, survival, obstacles, and the fit tables if the manifest fits
/// a demonstration — go to `sink` (a [`MemorySink`] to read them as polars
/// frames). The tables hold the same rows as those of [`run_sweep`].
/// `options.cancel` stops it ([`SweepError::Interrupted`]); the folder
/// options (`force`, `resume`, `shard`) do not apply.
pub fn run_sweep_to(
    plan: &Plan,
    sink: &mut dyn TableSink,
    options: &SweepOptions,
) -> Result<SweepTables, SweepError> {
    let started = Instant::now();
    let folder = FolderPlan {
        format: FOLDER_FORMAT,
        manifest_hash: manifest_hash(&plan.manifest_text),
        sessions: plan.sessions(),
        chunk_size: options.chunk_size.max(1) as u64,
        shard: None,
        sessions_validated: false,
        rounds: plan.adaptive.as_ref().map(|a| a.round_ends()),
        inputs: None,
    };
    let metadata = sweep_metadata(plan, &Provenance::new(&plan.manifest_text));
    let engine = engine(options)?;
    let mut waves = Waves {
        committed: BTreeSet::new(),
        cell_results: plan.adaptive.as_ref().map(|_| plan.cell_results()),
        computed: 0,
    };
    let mut parts = MemorySink::new();
    let mut failure = None;
    waves.run(
        plan,
        &folder,
        options,
        &engine,
        Path::new("(memory)"),
        &mut |frames| {
            for (k, mut sessions, mut trials) in frames {
                for (table, frame) in [
                    (Table::Sessions, &mut sessions),
                    (Table::Trials, &mut trials),
                ] {
                    if let Err(e) = parts.write_part(table, k, frame, &metadata) {
                        failure = Some(e);
                        return false;
                    }
                }
            }
            true
        },
    )?;
    if let Some(e) = failure {
        return Err(e.into());
    }
    if !waves.finished(plan, &folder, &waves.committed) {
        return Err(SweepError::Interrupted {
            committed: waves.computed,
            total: plan.sessions(),
            adaptive: plan.adaptive.is_some(),
        });
    }
    let chunks = waves.chunks(plan, &folder)?;
    let sessions: u64 = chunks.iter().map(|&k| chunk_len(&folder, k)).sum();
    let summary = assemble_tables(
        plan,
        &folder,
        &mut parts,
        &chunks,
        sink,
        &final_metadata(&metadata, sessions),
        &options.cancel,
    )?;
    Ok(SweepTables {
        sessions,
        summary,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Sessions in chunk `k`.
pub(super) fn chunk_len(folder: &FolderPlan, k: u64) -> u64 {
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
    events: &dyn SweepEvents,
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
                events.session_finished(outcome);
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
