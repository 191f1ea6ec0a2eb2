//! Runs a validated single experiment and writes its tables into a
//! [`TableSink`] ([`run_to`]: memory, or any sink), or its whole run
//! folder: tables, manifest, `run.json` and plots ([`run_experiment`] and
//! [`write_run_folder`], which also writes the folder of one sweep session
//! re-run on its own, [`crate::sweep::rerun_session`]).

use std::path::{Path, PathBuf};

use polars::prelude::{DataFrame, PolarsResult};

use crate::jitter::ShiftGenerator;
use crate::manifest::Experiment;
use crate::run_folder::{
    FolderError, Provenance, RunKind, finish_folder, prepare_out_dir, resolve_out, write_intent,
    write_run_files,
};
use crate::runner::run_session;
use crate::sim::SessionOutcome;
use crate::tables::{
    ParquetSink, SessionRows, Table, TableError, TableSink, TraceRecorder, TrialRows,
    demonstration_frame, obstacle_frame, write_fit_tables,
};

/// Errors while running a single experiment or writing its run folder.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run folder does not fit, or could not be written.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// A table could not be written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A plot could not be drawn.
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Plot(#[from] crate::plots::PlotError),
    /// A session's manifest was invalid (caught at plan time; kept for safety).
    #[error(transparent)]
    Manifest(#[from] crate::manifest::ManifestError),
    /// A session index outside the plan.
    #[error("session {index} is not in the plan: it has sessions 0..{}", .sessions.saturating_sub(1))]
    NoSession {
        /// The index asked for.
        index: u64,
        /// Sessions in the plan.
        sessions: u64,
    },
}

/// What a finished run produced.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// The session's outcome.
    pub outcome: SessionOutcome,
    /// The run folder.
    pub out_dir: PathBuf,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Runs session 0 of `experiment` (jitter stream 0), recording traces if asked.
pub fn simulate(experiment: &Experiment) -> (SessionOutcome, Option<TraceRecorder>) {
    let mut shifts = experiment
        .jitter
        .map(|j| ShiftGenerator::new(j.seed, 0, j.start, j.goal, j.per_agent));
    let shift_for = |_trial: usize| shifts.as_mut().map(|g| g.next_shift()).unwrap_or_default();
    if experiment.traces {
        let mut recorder = TraceRecorder::default();
        let outcome = run_session(&experiment.scenario, shift_for, &mut recorder);
        (outcome, Some(recorder))
    } else {
        (run_session(&experiment.scenario, shift_for, &mut ()), None)
    }
}

/// The session and trial rows of `experiment`'s one session.
fn rows(experiment: &Experiment, outcome: &SessionOutcome) -> (SessionRows, TrialRows) {
    let mut sessions = SessionRows::default();
    sessions.push(0, &experiment.scenario, outcome);
    let mut trials = TrialRows::with_shifts(experiment.jitter.is_some());
    trials.push(0, outcome);
    (sessions, trials)
}

fn polars(table: Table) -> impl FnOnce(polars::prelude::PolarsError) -> TableError {
    move |source| TableError::Polars {
        path: table.name().to_string(),
        source,
    }
}

/// Runs `experiment` and writes its tables into `sink` (a
/// [`crate::tables::MemorySink`] keeps them as polars frames): sessions,
/// trials, obstacles, traces (if on), and the demonstration and fit tables
/// (if the manifest fits a demonstration). Nothing else is written.
pub fn run_to(
    experiment: &Experiment,
    sink: &mut dyn TableSink,
) -> Result<SessionOutcome, TableError> {
    let (outcome, traces) = simulate(experiment);
    let (sessions, trials) = rows(experiment, &outcome);
    let metadata = vec![(
        "idmp.crate_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    )];
    write_run_tables(
        sink,
        experiment,
        sessions.to_frame().map_err(polars(Table::Sessions))?,
        trials.to_frame().map_err(polars(Table::Trials))?,
        traces.as_ref(),
        &metadata,
    )?;
    Ok(outcome)
}

/// Runs `experiment` and writes `out_dir`: `sessions.parquet`,
/// `trials.parquet`, `obstacles.parquet`, `traces.parquet` (if traces are
/// on), `weights.parquet` and `fits.parquet` (if the manifest fits a
/// demonstration), `manifest.json`, `run.json` and the plots
/// ([`write_run_folder`]).
pub fn run_experiment(
    experiment: &Experiment,
    manifest_file: &Path,
    manifest_text: &str,
    out_dir: &Path,
    force: bool,
) -> Result<RunSummary, RunError> {
    let out_dir = &resolve_out(out_dir)?;
    let _lock = prepare_out_dir(out_dir, force, RunKind::Single)?;
    let provenance =
        Provenance::new(manifest_text).recording(experiment.inputs.records(), RunKind::Single);
    let metadata = provenance.key_values();
    write_intent(
        out_dir,
        manifest_file,
        manifest_text,
        &experiment.name,
        &provenance,
    )?;
    let (outcome, traces) = simulate(experiment);
    let (sessions, trials) = rows(experiment, &outcome);
    let frame_error = |name: &str| {
        let path = out_dir.join(name).display().to_string();
        move |source| TableError::Polars { path, source }
    };
    let files = write_run_folder(
        out_dir,
        RunFolder {
            experiment,
            name: &experiment.name,
            sessions: sessions
                .to_frame()
                .map_err(frame_error("sessions.parquet"))?,
            trials: trials.to_frame().map_err(frame_error("trials.parquet"))?,
            traces: traces.as_ref(),
            manifest_file,
            manifest_text,
            provenance: &provenance,
            metadata: &metadata,
        },
    )?;
    Ok(RunSummary {
        outcome,
        out_dir: out_dir.to_path_buf(),
        files,
    })
}

/// What a single-run folder holds: the rows of its session and trials
/// tables, the experiment they ran (its obstacles and fits), its traces,
/// and where it came from.
pub struct RunFolder<'a> {
    /// The experiment that ran.
    pub experiment: &'a Experiment,
    /// The name in `run.json` and the plots' titles.
    pub name: &'a str,
    /// `sessions.parquet`.
    pub sessions: DataFrame,
    /// `trials.parquet`.
    pub trials: DataFrame,
    /// `traces.parquet`, if recorded.
    pub traces: Option<&'a TraceRecorder>,
    /// The manifest file.
    pub manifest_file: &'a Path,
    /// Its text, copied to `manifest.json`.
    pub manifest_text: &'a str,
    /// Provenance for `run.json`.
    pub provenance: &'a Provenance,
    /// Key-value metadata of every table.
    pub metadata: &'a [(String, String)],
}

/// Writes a single run's tables into `sink`: sessions, trials, obstacles,
/// traces (if recorded), the demonstrations and the fit tables (if the
/// experiment fits a demonstration), each with `metadata`.
pub fn write_run_tables(
    sink: &mut dyn TableSink,
    experiment: &Experiment,
    mut sessions: DataFrame,
    mut trials: DataFrame,
    traces: Option<&TraceRecorder>,
    metadata: &[(String, String)],
) -> Result<(), TableError> {
    // The figures draw the touch radius Θ_T around each obstacle.
    let mut obstacle_metadata = metadata.to_vec();
    obstacle_metadata.push((
        crate::tables::TOUCH_THRESHOLD_KEY.into(),
        experiment.scenario.parameters.touch_threshold.to_string(),
    ));
    let mut write = |table: Table, frame: PolarsResult<DataFrame>| -> Result<(), TableError> {
        let metadata = if table == Table::Obstacles {
            &obstacle_metadata[..]
        } else {
            metadata
        };
        sink.write(table, &mut frame.map_err(polars(table))?, metadata)
    };
    write(Table::Sessions, Ok(std::mem::take(&mut sessions)))?;
    write(Table::Trials, Ok(std::mem::take(&mut trials)))?;
    write(
        Table::Obstacles,
        obstacle_frame(&experiment.scenario.obstacles),
    )?;
    if let Some(traces) = traces {
        write(Table::Traces, traces.to_frame())?;
    }
    if !experiment.fits.is_empty() {
        let recorded: Vec<(&str, &[crate::sim::Vector3])> = experiment
            .fits
            .iter()
            .map(|f| (f.agent.as_str(), &f.rows[..]))
            .collect();
        write(Table::Demonstrations, demonstration_frame(&recorded))?;
    }
    write_fit_tables(
        sink,
        &experiment.scenario.kernels,
        &fit_rows(experiment),
        metadata,
    )
}

/// Writes a single-run folder into `out_dir` (prepared and locked by the
/// caller, [`prepare_out_dir`]): its tables ([`write_run_tables`], through
/// a [`ParquetSink`]), `manifest.json`, the plots, and last `run.json`
/// with every output's checksum. Returns the files written, sorted.
pub fn write_run_folder(out_dir: &Path, run: RunFolder<'_>) -> Result<Vec<PathBuf>, RunError> {
    let experiment = run.experiment;
    let mut files = experiment
        .inputs
        .write_copies(out_dir)
        .map_err(FolderError::io(out_dir))?;
    let mut sink = ParquetSink::new(out_dir);
    write_run_tables(
        &mut sink,
        experiment,
        run.sessions,
        run.trials,
        run.traces,
        run.metadata,
    )?;
    files.extend(sink.files());
    files.extend(write_run_files(
        out_dir,
        run.manifest_file,
        run.manifest_text,
        run.name,
        run.provenance,
        None,
    )?);
    #[cfg(feature = "plots")]
    files.extend(crate::plots::plot_run(out_dir, run.name, None)?);
    files.push(finish_folder(
        out_dir,
        &files,
        run.manifest_file,
        run.manifest_text,
        run.name,
        run.provenance,
    )?);
    files.sort();
    files.dedup();
    Ok(files)
}

/// The fits of `experiment` as (agent, fit) rows for the fit tables.
pub fn fit_rows(experiment: &Experiment) -> Vec<(&str, &crate::sim::fit::Fit)> {
    experiment
        .fits
        .iter()
        .map(|f| (f.agent.as_str(), &f.fit))
        .collect()
}
