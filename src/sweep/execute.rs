//! Runs a plan on rayon in blocks of sessions; each block's rows go to a
//! writer thread as one parquet row group, in session order, so memory stays
//! flat and the tables do not depend on the thread count.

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
use super::{Plan, SessionSpec, run_specs_fast};
use crate::run::{Provenance, RunError, prepare_out_dir};
use crate::sim::{AgentStatus, DIMENSIONS, SessionOutcome};
use crate::tables::{SessionRows, TableError, TrialRows, write_parquet};

/// How to run a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepOptions {
    /// Worker threads (None: one per core).
    pub threads: Option<usize>,
    /// Overwrite an existing run folder.
    pub force: bool,
    /// Sessions per block (one parquet row group each).
    pub block_size: usize,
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
            block_size: 4096,
            progress: true,
            reference_path: false,
        }
    }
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

/// Sessions per rayon task: large enough that scheduling is invisible and
/// the lanes stay full (≥ 16 sessions per lane), small enough that every
/// thread gets several tasks per block.
fn chunk_size(sessions: usize, threads: usize, lanes: usize) -> usize {
    (sessions / (threads.max(1) * 4)).max(lanes * 16).max(1)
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
        for (which, name) in [(0, "session_start_shift"), (1, "session_goal_shift")] {
            for (i, coordinate) in ["x", "y", "z"].iter().enumerate().take(DIMENSIONS) {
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

/// Receives blocks and writes them as row groups of `sessions.parquet` and
/// `trials.parquet`, then the footers.
fn write_blocks(
    out_dir: &Path,
    metadata: &[(String, String)],
    blocks: Receiver<(DataFrame, DataFrame)>,
) -> Result<(), TableError> {
    let paths = [
        out_dir.join("sessions.parquet"),
        out_dir.join("trials.parquet"),
    ];
    let mut writers: Option<[BatchedWriter<std::fs::File>; 2]> = None;
    for (sessions, trials) in blocks {
        if writers.is_none() {
            let open = |path: &Path,
                        frame: &DataFrame|
             -> Result<BatchedWriter<std::fs::File>, TableError> {
                let file = std::fs::File::create(path).map_err(|source| TableError::Io {
                    path: path.display().to_string(),
                    source,
                })?;
                ParquetWriter::new(file)
                    .with_compression(ParquetCompression::Zstd(None))
                    .with_key_value_metadata(Some(KeyValueMetadata::from_static(metadata.to_vec())))
                    .batched(frame.schema())
                    .map_err(|source| TableError::Polars {
                        path: path.display().to_string(),
                        source,
                    })
            };
            writers = Some([open(&paths[0], &sessions)?, open(&paths[1], &trials)?]);
        }
        let writers = writers.as_mut().expect("opened above");
        for ((writer, frame), path) in writers.iter_mut().zip([&sessions, &trials]).zip(&paths) {
            writer
                .write_batch(frame)
                .map_err(|source| TableError::Polars {
                    path: path.display().to_string(),
                    source,
                })?;
        }
    }
    if let Some(writers) = writers {
        for (writer, path) in writers.iter().zip(&paths) {
            writer.finish().map_err(|source| TableError::Polars {
                path: path.display().to_string(),
                source,
            })?;
        }
    }
    Ok(())
}

/// Runs every session of `plan` into `out_dir`: `sessions.parquet`,
/// `trials.parquet` (written in row groups as blocks finish),
/// `summary.parquet`, `manifest.json`, `run.json` and the sweep plots.
/// Memory: O(block size · trials) for rows plus O(sessions) numbers for the summary.
pub fn run_sweep(
    plan: &Plan,
    out_dir: &Path,
    options: &SweepOptions,
) -> Result<SweepResult, RunError> {
    prepare_out_dir(out_dir, options.force)?;
    let started = Instant::now();
    let provenance = Provenance::new(&plan.manifest_text);
    let mut metadata = provenance.key_values();
    metadata.push(("idmp.master_seed".into(), plan.seed.to_string()));
    metadata.push(("idmp.sessions".into(), plan.sessions().to_string()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    let total = plan.sessions();
    let progress = Progress::new(total, options.progress);
    let mut summary = SummaryAccumulator::new(plan.cell_count());
    let (sender, receiver) = sync_channel::<(DataFrame, DataFrame)>(2);
    let writer = {
        let out_dir = out_dir.to_path_buf();
        let metadata = metadata.clone();
        std::thread::spawn(move || write_blocks(&out_dir, &metadata, receiver))
    };
    let block = options.block_size.max(1) as u64;
    let lanes = crate::sim::lanes::lane_count();
    let mut failure = None;
    for start in (0..total).step_by(block as usize) {
        let end = (start + block).min(total);
        let results = pool.install(|| {
            let indices: Vec<u64> = (start..end).collect();
            let chunk = chunk_size(indices.len(), pool.current_num_threads(), lanes);
            indices
                .par_chunks(chunk)
                .map(|chunk| {
                    let specs = chunk
                        .iter()
                        .map(|&i| plan.session(i))
                        .collect::<Result<Vec<_>, _>>()?;
                    let outcomes = if options.reference_path {
                        specs.iter().map(|s| s.run(plan.seed)).collect()
                    } else {
                        run_specs_fast(&specs, plan.seed, lanes)
                    };
                    for outcome in &outcomes {
                        progress.record(outcome);
                    }
                    Ok(specs.into_iter().zip(outcomes).collect::<Vec<_>>())
                })
                .collect::<Result<Vec<_>, crate::manifest::ManifestError>>()
                .map(|chunks| chunks.into_iter().flatten().collect::<Vec<_>>())
        });
        let results = match results {
            Ok(r) => r,
            Err(e) => {
                failure = Some(RunError::Manifest(e));
                break;
            }
        };
        for (spec, outcome) in &results {
            summary.add(spec.cell, outcome);
        }
        let frames = block_frames(plan, &results).map_err(|source| TableError::Polars {
            path: out_dir.join("sessions.parquet").display().to_string(),
            source,
        })?;
        if sender.send(frames).is_err() {
            break; // The writer failed; its error is reported below.
        }
    }
    drop(sender);
    let written = writer
        .join()
        .map_err(|_| RunError::Threads("the parquet writer thread panicked".into()))?;
    progress.finish();
    written?;
    if let Some(e) = failure {
        return Err(e);
    }
    let mut files = vec![
        out_dir.join("sessions.parquet"),
        out_dir.join("trials.parquet"),
    ];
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
    let mut summary_metadata = metadata.clone();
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
        &provenance,
    )?);
    files.extend(crate::plots::plot_sweep(out_dir, &plan.name)?);
    Ok(SweepResult {
        out_dir: out_dir.to_path_buf(),
        sessions: total,
        files,
        summary: frame,
        seconds: started.elapsed().as_secs_f64(),
    })
}
