//! Runs a plan on rayon in fixed chunks of sessions. Each finished chunk
//! is committed by a writer thread as its own pair of parquet files (written
//! to a temporary name, then renamed), so a run killed at any moment keeps
//! every committed chunk and `--resume` recomputes only the rest. Shards
//! run a pure share of the chunks; `merge` assembles shards. The final
//! tables are assembled in session order, so they do not depend on thread
//! count, chunking of the work, interruptions or shards.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, sync_channel};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};
use polars::prelude::*;
use rayon::prelude::*;
use serde_json::Value;

use super::summary::{SummaryAccumulator, value_column};
use super::{Plan, SessionSpec, run_specs_shared};
use crate::run::{Provenance, RunError};
use crate::sim::{AgentStatus, COORDINATE_NAMES, SessionOutcome};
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
    /// Run only chunks k with k mod count = index.
    pub shard: Option<Shard>,
    /// Show progress on stderr (a bar on a terminal, log lines otherwise).
    pub progress: bool,
    /// Run on the scalar reference path instead of the SIMD lanes.
    pub reference_path: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            threads: None,
            force: false,
            resume: false,
            block_size: 1024,
            shard: None,
            progress: true,
            reference_path: false,
        }
    }
}

/// A share of a plan: chunks k with k mod `count` = `index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// Parses `I/N` (0 ≤ I < N).
    pub fn parse(text: &str) -> Result<Self, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("expected I/N, got {text:?}"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| format!("bad shard index {i:?}"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("bad shard count {n:?}"))?;
        if count == 0 || index >= count {
            return Err(format!("need 0 <= I < N, got {index}/{count}"));
        }
        Ok(Self { index, count })
    }

    /// True when chunk `k` belongs to this shard.
    pub fn owns(&self, chunk: u64) -> bool {
        chunk % self.count == self.index
    }
}

/// Set by Ctrl-C (SIGINT) or SIGTERM: the run stops after committing the
/// chunks in flight.
pub static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// What a run folder was started for, in `plan.json`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FolderPlan {
    /// Hash of the normalised manifest.
    pub manifest_hash: String,
    /// Sessions in the whole plan.
    pub sessions: u64,
    /// Sessions per chunk.
    pub chunk_size: u64,
    /// The shard this folder holds, if any.
    pub shard: Option<Shard>,
}

impl FolderPlan {
    /// Number of chunks of the whole plan.
    pub fn chunks(&self) -> u64 {
        self.sessions.div_ceil(self.chunk_size.max(1))
    }

    /// Sessions of chunk `k`.
    pub fn range(&self, k: u64) -> std::ops::Range<u64> {
        k * self.chunk_size..((k + 1) * self.chunk_size).min(self.sessions)
    }
}

fn parts_dir(out_dir: &Path) -> PathBuf {
    out_dir.join("parts")
}

fn part_path(out_dir: &Path, table: &str, chunk: u64) -> PathBuf {
    parts_dir(out_dir).join(format!("{table}-{chunk:08}.parquet"))
}

/// Chunks committed in `out_dir` (their sessions part, written last, exists).
pub fn committed_chunks(out_dir: &Path) -> std::collections::BTreeSet<u64> {
    let Ok(entries) = std::fs::read_dir(parts_dir(out_dir)) else {
        return Default::default();
    };
    entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let k = name
                .strip_prefix("sessions-")?
                .strip_suffix(".parquet")?
                .parse()
                .ok()?;
            part_path(out_dir, "trials", k).exists().then_some(k)
        })
        .collect()
}

/// Reads `plan.json` of a run folder.
pub fn read_folder_plan(out_dir: &Path) -> Result<Option<FolderPlan>, RunError> {
    let path = out_dir.join("plan.json");
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
            RunError::Folder(format!(
                "{}: unreadable ({e}); remove the folder or choose another --out",
                path.display()
            ))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(RunError::Io { path, source }),
    }
}

/// Writes `frame` to `path` through a temporary file in the same folder,
/// renamed into place once complete (so a kill never leaves half a file).
fn write_atomically(
    path: &Path,
    frame: &mut DataFrame,
    metadata: &[(String, String)],
) -> Result<(), TableError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temporary = path.with_file_name(format!(".tmp-{name}"));
    write_parquet(&temporary, frame, metadata)?;
    std::fs::rename(&temporary, path).map_err(|source| TableError::Io {
        path: path.display().to_string(),
        source,
    })
}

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
}

/// Progress: a bar on a terminal, a log line every few seconds elsewhere.
struct Progress {
    total: u64,
    done: AtomicU64,
    not_converged: AtomicU64,
    diverged: AtomicU64,
    bar: Option<ProgressBar>,
    log: Option<Mutex<Instant>>,
    start: Instant,
}

impl Progress {
    fn new(total: u64, enabled: bool) -> Self {
        let terminal = enabled && std::io::stderr().is_terminal();
        let bar = terminal.then(|| {
            let bar = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} sessions  {per_sec}  ETA {eta}  {msg}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Self {
            total,
            done: AtomicU64::new(0),
            not_converged: AtomicU64::new(0),
            diverged: AtomicU64::new(0),
            bar,
            log: (enabled && !terminal).then(|| Mutex::new(Instant::now())),
            start: Instant::now(),
        }
    }

    fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let elapsed = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / elapsed;
        let eta = if rate > 0.0 {
            (self.total - done) as f64 / rate
        } else {
            f64::NAN
        };
        format!(
            "{done}/{} sessions, {rate:.1} sessions/s, ETA {eta:.0} s, {} not converged, {} diverged",
            self.total,
            self.not_converged.load(Ordering::Relaxed),
            self.diverged.load(Ordering::Relaxed)
        )
    }

    fn record(&self, outcome: &SessionOutcome) {
        self.done.fetch_add(1, Ordering::Relaxed);
        let statuses = [outcome.status(0), outcome.status(1)];
        if statuses.contains(&AgentStatus::Diverged) {
            self.diverged.fetch_add(1, Ordering::Relaxed);
        } else if statuses.contains(&AgentStatus::NotConverged) {
            self.not_converged.fetch_add(1, Ordering::Relaxed);
        }
        if let Some(bar) = &self.bar {
            bar.inc(1);
            bar.set_message(format!(
                "{} not converged, {} diverged",
                self.not_converged.load(Ordering::Relaxed),
                self.diverged.load(Ordering::Relaxed)
            ));
        }
        if let Some(log) = &self.log
            && let Ok(mut last) = log.try_lock()
            && last.elapsed() >= Duration::from_secs(5)
        {
            *last = Instant::now();
            eprintln!("[idmp] {}", self.line());
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if self.log.is_some() || self.bar.is_some() {
            eprintln!("[idmp] done: {}", self.line());
        }
    }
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

fn block_frames(
    plan: &Plan,
    results: &[(SessionSpec, SessionOutcome)],
) -> PolarsResult<(DataFrame, DataFrame)> {
    let mut sessions = SessionRows::default();
    let mut trials = TrialRows::default();
    for (spec, outcome) in results {
        sessions.push(spec.index as u32, outcome);
        trials.push(spec.index as u32, outcome);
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

/// Receives committed chunks' frames and writes them as parts, trials
/// first and sessions last (the sessions part marks the chunk committed),
/// appending a line to `parts/ledger.jsonl`.
fn write_parts(
    out_dir: &Path,
    metadata: &[(String, String)],
    chunks: Receiver<(u64, DataFrame, DataFrame)>,
) -> Result<(), TableError> {
    use std::io::Write;
    let ledger_path = parts_dir(out_dir).join("ledger.jsonl");
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| TableError::Io { path, source }
    };
    for (k, mut sessions, mut trials) in chunks {
        write_atomically(&part_path(out_dir, "trials", k), &mut trials, metadata)?;
        write_atomically(&part_path(out_dir, "sessions", k), &mut sessions, metadata)?;
        let mut ledger = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&ledger_path)
            .map_err(io(&ledger_path))?;
        writeln!(
            ledger,
            "{{\"chunk\":{k},\"sessions\":{},\"committed_utc\":\"{}\"}}",
            sessions.height() / 2,
            crate::run::utc_now()
        )
        .map_err(io(&ledger_path))?;
    }
    Ok(())
}

/// Parquet key-value metadata of a sweep's tables: provenance, master seed
/// and number of sessions.
fn sweep_metadata(plan: &Plan) -> Vec<(String, String)> {
    let mut metadata = Provenance::new(&plan.manifest_text).key_values();
    metadata.push(("idmp.master_seed".into(), plan.seed.to_string()));
    metadata.push(("idmp.sessions".into(), plan.sessions().to_string()));
    metadata
}

/// Prepares the run folder: a new folder gets `plan.json`; an existing one
/// must be resumed (same manifest) or forced.
fn prepare_folder(
    plan: &Plan,
    out_dir: &Path,
    options: &SweepOptions,
) -> Result<FolderPlan, RunError> {
    let wanted = FolderPlan {
        manifest_hash: crate::run::manifest_hash(&plan.manifest_text),
        sessions: plan.sessions(),
        chunk_size: options.block_size.max(1) as u64,
        shard: options.shard,
    };
    let existing = read_folder_plan(out_dir)?;
    let has_results =
        out_dir.join("sessions.parquet").exists() || !committed_chunks(out_dir).is_empty();
    match existing {
        Some(found) if options.resume && !options.force => {
            if found.manifest_hash != wanted.manifest_hash {
                return Err(RunError::Folder(format!(
                    "{} was written by a different manifest (hash {}, this manifest {}); resume it with its own manifest ({}), or choose another --out",
                    out_dir.display(),
                    found.manifest_hash,
                    wanted.manifest_hash,
                    out_dir.join("manifest.json").display()
                )));
            }
            if found.shard != wanted.shard {
                return Err(RunError::Folder(format!(
                    "{} holds shard {:?}, not {:?}; resume it with the same --shard",
                    out_dir.display(),
                    found.shard,
                    wanted.shard
                )));
            }
            Ok(found)
        }
        _ if options.resume && !options.force && has_results => Err(RunError::Folder(format!(
            "{} holds results without a plan.json; choose another --out or pass --force to start over",
            out_dir.display()
        ))),
        Some(_) if !options.force => Err(RunError::Exists(out_dir.to_path_buf())),
        None if has_results && !options.force => Err(RunError::Exists(out_dir.to_path_buf())),
        _ => {
            if options.force {
                for stale in [
                    "parts",
                    "sessions.parquet",
                    "trials.parquet",
                    "summary.parquet",
                    "plan.json",
                    "ledger.jsonl",
                ] {
                    let path = out_dir.join(stale);
                    let _ = if path.is_dir() {
                        std::fs::remove_dir_all(&path)
                    } else {
                        std::fs::remove_file(&path)
                    };
                }
            }
            std::fs::create_dir_all(parts_dir(out_dir)).map_err(|source| RunError::Io {
                path: parts_dir(out_dir),
                source,
            })?;
            let path = out_dir.join("plan.json");
            std::fs::write(
                &path,
                serde_json::to_string_pretty(&wanted).unwrap_or_default() + "\n",
            )
            .map_err(|source| RunError::Io { path, source })?;
            crate::run::write_run_files(
                out_dir,
                &plan.file,
                &plan.manifest_text,
                &plan.name,
                &crate::run::Provenance::new(&plan.manifest_text),
            )?;
            Ok(wanted)
        }
    }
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
    let folder = prepare_folder(plan, out_dir, options)?;
    if folder.shard.is_none() && options.resume && out_dir.join("summary.parquet").exists() {
        // Already assembled: nothing to recompute.
        return Ok(SweepResult {
            out_dir: out_dir.to_path_buf(),
            sessions: plan.sessions(),
            files: Vec::new(),
            summary: read_parquet(&out_dir.join("summary.parquet"))?,
            seconds: started.elapsed().as_secs_f64(),
            computed: 0,
            complete: true,
        });
    }
    let metadata = sweep_metadata(plan);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    let committed = committed_chunks(out_dir);
    let todo: Vec<u64> = (0..folder.chunks())
        .filter(|k| folder.shard.is_none_or(|s| s.owns(*k)) && !committed.contains(k))
        .collect();
    let todo_sessions: u64 = todo
        .iter()
        .map(|&k| folder.range(k).end - folder.range(k).start)
        .sum();
    let progress = Progress::new(todo_sessions, options.progress);
    let (sender, receiver) = sync_channel::<(u64, DataFrame, DataFrame)>(2);
    let writer = {
        let out_dir = out_dir.to_path_buf();
        let metadata = metadata.clone();
        std::thread::spawn(move || write_parts(&out_dir, &metadata, receiver))
    };
    let lanes = crate::sim::lanes::lane_count();
    let mut failure = None;
    let mut computed = 0;
    for &k in &todo {
        if INTERRUPTED.load(Ordering::Relaxed) {
            break;
        }
        let range = folder.range(k);
        let results = pool.install(|| {
            let specs = range
                .clone()
                .map(|i| plan.session(i))
                .collect::<Result<Vec<_>, _>>()?;
            let outcomes = if options.reference_path {
                specs.par_iter().map(|s| s.run(plan.seed)).collect()
            } else {
                run_specs_shared(&specs, plan.seed, lanes, pool.current_num_threads())
            };
            for outcome in &outcomes {
                progress.record(outcome);
            }
            Ok::<_, crate::manifest::ManifestError>(
                specs.into_iter().zip(outcomes).collect::<Vec<_>>(),
            )
        });
        let results = match results {
            Ok(r) => r,
            Err(e) => {
                failure = Some(RunError::Manifest(e));
                break;
            }
        };
        let (sessions, trials) =
            block_frames(plan, &results).map_err(|source| TableError::Polars {
                path: part_path(out_dir, "sessions", k).display().to_string(),
                source,
            })?;
        if sender.send((k, sessions, trials)).is_err() {
            break; // The writer failed; its error is reported below.
        }
        computed += results.len() as u64;
    }
    drop(sender);
    let written = writer
        .join()
        .map_err(|_| RunError::Threads("the parquet writer thread panicked".into()))?;
    progress.finish();
    if let Err(e) = written {
        return Err(RunError::Commit {
            source: e,
            committed: committed_chunks(out_dir).len() as u64,
            chunks: folder.chunks(),
        });
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let done = committed_chunks(out_dir);
    let mine = (0..folder.chunks())
        .filter(|k| folder.shard.is_none_or(|s| s.owns(*k)))
        .count() as u64;
    let mine_done = done
        .iter()
        .filter(|k| folder.shard.is_none_or(|s| s.owns(**k)))
        .count() as u64;
    if mine_done < mine {
        let sessions_done: u64 = done
            .iter()
            .map(|&k| folder.range(k).end - folder.range(k).start)
            .sum();
        return Err(RunError::Interrupted {
            committed: sessions_done,
            total: plan.sessions(),
        });
    }
    if folder.shard.is_some() {
        return Ok(SweepResult {
            out_dir: out_dir.to_path_buf(),
            sessions: plan.sessions(),
            files: done
                .iter()
                .flat_map(|&k| {
                    [
                        part_path(out_dir, "trials", k),
                        part_path(out_dir, "sessions", k),
                    ]
                })
                .collect(),
            summary: DataFrame::empty(),
            seconds: started.elapsed().as_secs_f64(),
            computed,
            complete: false,
        });
    }
    let (files, summary) = assemble(plan, &folder, &[out_dir.to_path_buf()], out_dir, &metadata)?;
    // Keep the ledger (which chunk was committed when), drop the parts.
    let _ = std::fs::rename(
        parts_dir(out_dir).join("ledger.jsonl"),
        out_dir.join("ledger.jsonl"),
    );
    let _ = std::fs::remove_dir_all(parts_dir(out_dir));
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions: plan.sessions(),
        files,
        summary,
        seconds: started.elapsed().as_secs_f64(),
        computed,
        complete: true,
    })
}

/// Streams the parts of every chunk (found in `sources`) into the final
/// `sessions.parquet` and `trials.parquet` of `out_dir`, in chunk order,
/// computes `summary.parquet` from the sessions and draws the plots.
fn assemble(
    plan: &Plan,
    folder: &FolderPlan,
    sources: &[PathBuf],
    out_dir: &Path,
    metadata: &[(String, String)],
) -> Result<(Vec<PathBuf>, DataFrame), RunError> {
    let locate = |table: &str, k: u64| -> PathBuf {
        sources
            .iter()
            .map(|d| part_path(d, table, k))
            .find(|p| p.exists())
            .unwrap_or_else(|| part_path(&sources[0], table, k))
    };
    let mut summary = SummaryAccumulator::new(plan.cell_count());
    let mut files = Vec::new();
    for table in ["sessions", "trials"] {
        let path = out_dir.join(format!("{table}.parquet"));
        let temporary = out_dir.join(format!(".tmp-{table}.parquet"));
        let polars_error = |source| TableError::Polars {
            path: path.display().to_string(),
            source,
        };
        let mut writer: Option<BatchedWriter<std::fs::File>> = None;
        for k in 0..folder.chunks() {
            let frame = read_parquet(&locate(table, k))?;
            if table == "sessions" {
                add_to_summary(&mut summary, &frame, plan.replicates as u64)
                    .map_err(polars_error)?;
            }
            if writer.is_none() {
                let file = std::fs::File::create(&temporary).map_err(|source| TableError::Io {
                    path: temporary.display().to_string(),
                    source,
                })?;
                writer = Some(
                    ParquetWriter::new(file)
                        .with_compression(ParquetCompression::Zstd(None))
                        .with_key_value_metadata(Some(KeyValueMetadata::from_static(
                            metadata.to_vec(),
                        )))
                        .batched(frame.schema())
                        .map_err(polars_error)?,
                );
            }
            let mut frame = frame;
            frame.rechunk_mut();
            writer
                .as_mut()
                .expect("opened above")
                .write_batch(&frame)
                .map_err(polars_error)?;
        }
        if let Some(writer) = writer {
            writer.finish().map_err(polars_error)?;
        }
        std::fs::rename(&temporary, &path).map_err(|source| RunError::Io {
            path: path.clone(),
            source,
        })?;
        files.push(path);
    }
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
        .to_frame(&grid_columns, plan.seed)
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
    write_parquet(&summary_path, &mut frame, &summary_metadata)?;
    files.push(summary_path);
    files.extend(crate::run::write_run_files(
        out_dir,
        &plan.file,
        &plan.manifest_text,
        &plan.name,
        &Provenance::new(&plan.manifest_text),
    )?);
    files.extend(crate::plots::plot_sweep(out_dir, &plan.name)?);
    Ok((files, frame))
}

/// Adds the rows of a sessions table to the summary (cell = session / replicates).
fn add_to_summary(
    summary: &mut SummaryAccumulator,
    frame: &DataFrame,
    replicates: u64,
) -> PolarsResult<()> {
    let session = frame.column(columns::SESSION)?.u32()?.clone();
    let agent = frame.column(columns::AGENT)?.str()?.clone();
    let status = frame.column(columns::STATUS)?.str()?.clone();
    let trials_to_learn = frame.column(columns::TRIALS_TO_LEARN)?.u32()?.clone();
    let control = frame.column(columns::PEAK_FORCE_CONTROL)?.f64()?.clone();
    let last = frame.column(columns::PEAK_FORCE_FINAL)?.f64()?.clone();
    for r in 0..frame.height() {
        let cell = (session.get(r).unwrap_or(0) as u64 / replicates) as usize;
        let j = usize::from(agent.get(r) == Some("Q"));
        summary.add_row(
            cell,
            j,
            status.get(r).unwrap_or(""),
            trials_to_learn.get(r),
            control.get(r),
            last.get(r),
        );
    }
    Ok(())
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
    let manifest_file = first.join("manifest.json");
    let plan = super::load_plan(&manifest_file)?;
    let hash = crate::run::manifest_hash(&plan.manifest_text);
    let mut folder_plan: Option<FolderPlan> = None;
    let mut owner: std::collections::BTreeMap<u64, PathBuf> = Default::default();
    for dir in shard_dirs {
        let found = read_folder_plan(dir)?.ok_or_else(|| {
            RunError::Folder(format!(
                "{} has no plan.json: is it a shard folder of `idmp run --shard`?",
                dir.display()
            ))
        })?;
        if found.manifest_hash != hash {
            return Err(RunError::Folder(format!(
                "{} was written by a different manifest (hash {}) than {} (hash {hash}); merge shards of one manifest only",
                dir.display(),
                found.manifest_hash,
                first.display()
            )));
        }
        if let Some(p) = &folder_plan
            && (p.sessions, p.chunk_size) != (found.sessions, found.chunk_size)
        {
            return Err(RunError::Folder(format!(
                "{} uses another chunk size or session count than {}",
                dir.display(),
                first.display()
            )));
        }
        for k in committed_chunks(dir) {
            if let Some(previous) = owner.insert(k, dir.clone()) {
                return Err(RunError::Folder(format!(
                    "chunk {k} (sessions {:?}) is in both {} and {}; merge each shard once",
                    found.range(k),
                    previous.display(),
                    dir.display()
                )));
            }
        }
        folder_plan = Some(found);
    }
    let folder = folder_plan.expect("at least one folder");
    let missing: Vec<u64> = (0..folder.chunks())
        .filter(|k| !owner.contains_key(k))
        .collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|k| k.to_string()).collect();
        return Err(RunError::Folder(format!(
            "{} of {} chunks are missing (chunks {}{}); run or resume the shards that own them (chunk k belongs to shard k mod N)",
            missing.len(),
            folder.chunks(),
            shown.join(", "),
            if missing.len() > 10 { ", ..." } else { "" }
        )));
    }
    crate::run::prepare_out_dir(out_dir, force)?;
    let metadata = sweep_metadata(&plan);
    let sources: Vec<PathBuf> = shard_dirs.to_vec();
    let (files, summary) = assemble(&plan, &folder, &sources, out_dir, &metadata)?;
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions: plan.sessions(),
        files,
        summary,
        seconds: started.elapsed().as_secs_f64(),
        computed: 0,
        complete: true,
    })
}
