//! Runs a validated single experiment and writes its run folder: tables,
//! manifest, `run.json` and plots ([`write_run_folder`], which also writes
//! the folder of one sweep session re-run on its own,
//! [`crate::sweep::rerun_session`]).

use std::path::{Path, PathBuf};

use polars::prelude::{DataFrame, PolarsResult};

use crate::folder::{Checksum, FolderLock, Inventory, remove_own_files, write_bytes_atomic};
use crate::jitter::ShiftGenerator;
use crate::manifest::Experiment;
use crate::plots::{PlotError, plot_run};
use crate::sim::{SessionOutcome, run_session};
use crate::tables::{
    SessionRows, TableError, TraceRecorder, TrialRows, demonstration_frame, obstacle_frame,
    write_fit_tables, write_parquet,
};

/// Errors while running or writing a run folder.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run folder already holds results.
    #[error(
        "{0} already holds a run; pass --resume to continue an interrupted sweep, --force to start over, or choose another --out"
    )]
    Exists(PathBuf),
    /// A file or folder could not be written.
    #[error("{path}: {source}; {}", crate::folder::advice(.source))]
    Io {
        /// The path concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A table could not be written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A session's manifest was invalid (caught at plan time; kept for safety).
    #[error(transparent)]
    Manifest(#[from] crate::manifest::ManifestError),
    /// The thread pool or the writer thread failed.
    #[error("threads: {0}")]
    Threads(String),
    /// A chunk could not be committed; the committed ones are intact.
    #[error(
        "{source}\n{committed} of {chunks} chunks are committed and intact; fix the problem, then rerun the same command with --resume"
    )]
    Commit {
        /// The write error.
        source: Box<RunError>,
        /// Chunks committed.
        committed: u64,
        /// Chunks in the plan.
        chunks: u64,
    },
    /// Stopped by Ctrl-C or SIGTERM after committing what was finished.
    #[error(
        "interrupted: {committed} of {}{total} sessions are committed; rerun the same command with --resume to finish", if *.adaptive { "at most " } else { "" }
    )]
    Interrupted {
        /// Sessions committed.
        committed: u64,
        /// Sessions in the plan (with adaptive replicates, the most it may use).
        total: u64,
        /// The plan has adaptive replicates.
        adaptive: bool,
    },
    /// A session index outside the plan.
    #[error("session {index} is not in the plan: it has sessions 0..{}", .sessions.saturating_sub(1))]
    NoSession {
        /// The index asked for.
        index: u64,
        /// Sessions in the plan.
        sessions: u64,
    },
    /// A run folder does not fit the request.
    #[error("{0}")]
    Folder(String),
    /// The folder is locked by another process, or its lock failed.
    #[error(transparent)]
    Lock(#[from] crate::folder::LockError),
    /// The folder holds files idmp did not write.
    #[error(
        "{dir} holds files idmp did not write ({entries}); choose a new or empty --out, or pass --force to write beside them (idmp then removes only its own files)"
    )]
    Foreign {
        /// The folder.
        dir: PathBuf,
        /// The foreign entries, described.
        entries: String,
    },
}

/// Where a run came from: written to `run.json` and to every parquet file's
/// key-value metadata.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Provenance {
    /// Crate version.
    pub crate_version: String,
    /// Git commit the binary was built from, if known.
    pub git_commit: Option<String>,
    /// FNV-1a 64 hash (hex) of the normalised manifest (parsed JSON, keys sorted).
    pub manifest_hash: String,
    /// Time of the run, UTC, RFC 3339.
    pub created_utc: String,
    /// The sweep session this folder re-runs on its own (`idmp run
    /// --session N`), if it is one.
    pub session: Option<u64>,
    /// The files the manifest refers to, hashed (recorded in `run.json`,
    /// not in the tables' metadata).
    pub inputs: Vec<crate::inputs::InputRecord>,
    /// The files idmp writes at the top of this folder (`run.json`'s
    /// `files`, written before any of them: the record by which its own
    /// files are told from anyone else's).
    pub writes: Vec<String>,
}

/// Files a single run (or a re-run session) may write at the top of its folder.
pub const SINGLE_RUN_FILES: &[&str] = &[
    "sessions.parquet",
    "trials.parquet",
    "obstacles.parquet",
    "traces.parquet",
    "demonstrations.parquet",
    "weights.parquet",
    "fits.parquet",
    "manifest.json",
    "run.json",
    "learning.png",
    "learning.svg",
    "learning.caption.txt",
    "trajectories.png",
    "trajectories.svg",
    "trajectories.caption.txt",
    "signals.png",
    "signals.svg",
    "signals.caption.txt",
    "paper.png",
    "paper.svg",
    "paper.caption.txt",
    "animation.gif",
];
/// Files a sweep writes at the top of its folder (besides `parts/`).
pub const SWEEP_FILES: &[&str] = &[
    "sessions.parquet",
    "trials.parquet",
    "summary.parquet",
    "obstacles.parquet",
    "weights.parquet",
    "fits.parquet",
    "manifest.json",
    "run.json",
    "plan.json",
    "ledger.jsonl",
    "survival.parquet",
    "summary.png",
    "summary.svg",
    "summary.caption.txt",
    "distributions.png",
    "distributions.svg",
    "distributions.caption.txt",
    "survival.png",
    "survival.svg",
    "survival.caption.txt",
    "curves.png",
    "curves.svg",
    "curves.caption.txt",
];
/// Files a merge writes.
pub const MERGED_FILES: &[&str] = &[
    "sessions.parquet",
    "trials.parquet",
    "summary.parquet",
    "obstacles.parquet",
    "weights.parquet",
    "fits.parquet",
    "manifest.json",
    "run.json",
    "survival.parquet",
    "summary.png",
    "summary.svg",
    "summary.caption.txt",
    "distributions.png",
    "distributions.svg",
    "distributions.caption.txt",
    "survival.png",
    "survival.svg",
    "survival.caption.txt",
    "curves.png",
    "curves.svg",
    "curves.caption.txt",
];
/// Files `idmp fit` writes.
pub const FIT_FILES: &[&str] = &[
    "weights.parquet",
    "fits.parquet",
    "fit.png",
    "fit.svg",
    "fit.caption.txt",
    "run.json",
];

impl Provenance {
    /// Provenance of a run of `manifest_text`, now.
    pub fn new(manifest_text: &str) -> Self {
        Self {
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: option_env!("IDMP_GIT_COMMIT")
                .filter(|c| !c.is_empty())
                .map(str::to_string),
            manifest_hash: manifest_hash(manifest_text),
            created_utc: utc_now(),
            session: None,
            inputs: Vec::new(),
            writes: Vec::new(),
        }
    }

    /// The same, recording `inputs` and the files `writes` (plus the
    /// inputs' copies).
    pub fn recording(mut self, inputs: Vec<crate::inputs::InputRecord>, writes: &[&str]) -> Self {
        self.writes = writes.iter().map(|w| w.to_string()).collect();
        self.writes.extend(inputs.iter().map(|i| i.copy.clone()));
        self.inputs = inputs;
        self
    }

    /// Provenance of a re-run of session `session` of the sweep `manifest_text`, now.
    pub fn of_session(manifest_text: &str, session: u64) -> Self {
        Self {
            session: Some(session),
            ..Self::new(manifest_text)
        }
    }

    /// As parquet key-value pairs (`idmp.*`; `idmp.session` only for a
    /// re-run session).
    pub fn key_values(&self) -> Vec<(String, String)> {
        let mut pairs = vec![
            ("idmp.crate_version".into(), self.crate_version.clone()),
            (
                "idmp.git_commit".into(),
                self.git_commit.clone().unwrap_or_default(),
            ),
            ("idmp.manifest_hash".into(), self.manifest_hash.clone()),
            ("idmp.created_utc".into(), self.created_utc.clone()),
        ];
        if let Some(session) = self.session {
            pairs.push(("idmp.session".into(), session.to_string()));
        }
        pairs
    }
}

/// FNV-1a 64-bit hash of the normalised manifest: the JSON re-serialised
/// with sorted keys and no whitespace, so formatting does not change it.
pub fn manifest_hash(manifest_text: &str) -> String {
    let normalised = serde_json::from_str::<serde_json::Value>(manifest_text)
        .map(|v| v.to_string())
        .unwrap_or_else(|_| manifest_text.to_string());
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in normalised.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{hash:016x}")
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let seconds = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rest) = (seconds.div_euclid(86_400), seconds.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    )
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

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Refuses `out_dir` if it holds anything idmp did not write, unless
/// `force` (then those entries are left alone); returns its inventory.
pub fn check_foreign(out_dir: &Path, force: bool) -> Result<Inventory, RunError> {
    let inventory = Inventory::scan(out_dir).map_err(io_error(out_dir))?;
    if !inventory.foreign.is_empty() && !force {
        return Err(RunError::Foreign {
            dir: out_dir.to_path_buf(),
            entries: inventory.describe_foreign(),
        });
    }
    Ok(inventory)
}

/// Refuses a folder (foreign, kept by `--force`) where idmp must write one
/// of its own files (`writes`, or a part): a rename cannot replace a
/// folder, and would replace someone's regular file of that name (a link
/// there is replaced itself, its target never touched).
pub fn check_own_names_free(
    out_dir: &Path,
    inventory: &Inventory,
    writes: &[&str],
) -> Result<(), RunError> {
    for entry in &inventory.foreign {
        let name = entry.to_string_lossy();
        let own_name = writes.contains(&name.as_ref())
            || entry.starts_with(crate::folder::PARTS_DIR)
                && entry
                    .file_name()
                    .is_some_and(|n| crate::folder::is_part_name(&n.to_string_lossy()));
        let Ok(meta) = std::fs::symlink_metadata(out_dir.join(entry)) else {
            continue;
        };
        if own_name && meta.is_dir() {
            return Err(RunError::Folder(format!(
                "{} is a folder where idmp writes its own file; move it away, or choose another --out",
                out_dir.join(entry).display()
            )));
        }
        if own_name && meta.is_file() {
            return Err(RunError::Folder(format!(
                "{} is not a file idmp wrote (the folder's run.json does not record it), and idmp would replace it; move it away, or choose another --out (--force never replaces files idmp did not write)",
                out_dir.join(entry).display()
            )));
        }
    }
    Ok(())
}

/// `dir` as given for `--out`, resolved to its real path without creating
/// anything (a link the user named is followed once): refused when it is a
/// file or a dangling link.
pub fn resolve_out(dir: &Path) -> Result<PathBuf, RunError> {
    match std::fs::symlink_metadata(dir) {
        Ok(meta) if meta.is_symlink() && std::fs::metadata(dir).is_err() => {
            Err(RunError::Folder(format!(
                "--out {} is a symbolic link to {}, which does not exist; remove the link, point it at a folder, or choose another --out",
                dir.display(),
                std::fs::read_link(dir)
                    .map(|t| t.display().to_string())
                    .unwrap_or_else(|_| "?".into())
            )))
        }
        Ok(_) => {
            let meta = std::fs::metadata(dir).map_err(io_error(dir))?;
            if !meta.is_dir() {
                return Err(RunError::Folder(format!(
                    "--out {} is {}, not a folder; choose a folder path (it is created if missing)",
                    dir.display(),
                    crate::folder::kind_name(&meta)
                )));
            }
            std::fs::canonicalize(dir).map_err(io_error(dir))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // The longest existing prefix resolved, the rest appended.
            let mut rest = Vec::new();
            let mut current = dir.to_path_buf();
            loop {
                match (current.file_name(), current.parent()) {
                    (Some(name), Some(parent)) => {
                        rest.push(name.to_os_string());
                        current = if parent.as_os_str().is_empty() {
                            PathBuf::from(".")
                        } else {
                            parent.to_path_buf()
                        };
                    }
                    _ => return Ok(dir.to_path_buf()),
                }
                if let Ok(meta) = std::fs::metadata(&current) {
                    if !meta.is_dir() {
                        return Err(RunError::Folder(format!(
                            "--out {}: {} is {}, not a folder; choose another --out",
                            dir.display(),
                            current.display(),
                            crate::folder::kind_name(&meta)
                        )));
                    }
                    let real = std::fs::canonicalize(&current).map_err(io_error(&current))?;
                    return Ok(rest.iter().rev().fold(real, |p, c| p.join(c)));
                }
            }
        }
        Err(e) => Err(io_error(dir)(e)),
    }
}

/// Locks `out_dir` for a run folder that is written in one go (a single
/// run, a merge, a fit): refuses foreign files and earlier results unless
/// `force`, which removes the tool's own files only. The checks run
/// before anything is created (a refused command leaves nothing behind,
/// not even the lock file) and again under the lock.
pub fn prepare_out_dir(
    out_dir: &Path,
    force: bool,
    writes: &[&str],
) -> Result<FolderLock, RunError> {
    let check = || -> Result<Inventory, RunError> {
        let inventory = check_foreign(out_dir, force)?;
        check_own_names_free(out_dir, &inventory, writes)?;
        if inventory.has_results() && !force {
            return Err(RunError::Exists(out_dir.to_path_buf()));
        }
        Ok(inventory)
    };
    check()?;
    let lock = FolderLock::acquire(out_dir)?;
    let inventory = check()?;
    remove_own_files(out_dir, &inventory).map_err(io_error(out_dir))?;
    Ok(lock)
}

/// Why a run folder is not complete.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Incomplete {
    /// True when `run.json` records outputs (the folder was complete once).
    pub recorded: bool,
    /// What is missing or differs.
    pub reason: String,
}

/// Checks that `dir` is a complete run folder: its `run.json` records the
/// outputs and each still matches its length and BLAKE3 hash. Returns the
/// files.
pub fn verify_outputs(dir: &Path) -> Result<Vec<PathBuf>, Incomplete> {
    verify_outputs_but(dir, |_| false)
}

/// [`verify_outputs`], but files for which `redrawn` is true need only be
/// recorded, not match (`idmp plot` redraws the plots of a folder whose
/// tables verify).
pub fn verify_outputs_but(
    dir: &Path,
    redrawn: impl Fn(&str) -> bool,
) -> Result<Vec<PathBuf>, Incomplete> {
    let not = |recorded, reason: String| Incomplete { recorded, reason };
    let path = dir.join("run.json");
    let bytes = crate::folder::read_bytes(&path).map_err(|e| {
        not(
            false,
            if e.kind() == std::io::ErrorKind::NotFound {
                if dir.exists() {
                    format!(
                        "{} is missing: not a run folder, or one that never finished",
                        path.display()
                    )
                } else {
                    format!("{} does not exist", dir.display())
                }
            } else {
                format!("{}: {e}", path.display())
            },
        )
    })?;
    let info: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| not(false, format!("{}: unreadable ({e})", path.display())))?;
    let Some(outputs) = info.get("outputs").and_then(|o| o.as_object()) else {
        return Err(not(
            false,
            format!(
                "{} records no outputs: the run did not finish (resume it with --resume), or was written by idmp before 0.1.0's storage checks",
                path.display()
            ),
        ));
    };
    // What a finished folder must record: its tables and manifest (and a
    // sweep's summary, plot, plan and ledger), and every file of the
    // tool's own that it holds.
    let mut required: Vec<String> = ["sessions.parquet", "trials.parquet", "manifest.json"]
        .map(String::from)
        .to_vec();
    if dir.join("plan.json").exists() {
        required.extend(
            [
                "summary.parquet",
                "survival.parquet",
                "summary.png",
                "summary.svg",
                "distributions.png",
                "survival.png",
                "curves.png",
                "plan.json",
                "ledger.jsonl",
            ]
            .map(String::from),
        );
    }
    if let Ok(inventory) = Inventory::scan(dir) {
        for own in inventory.own {
            let name = own.to_string_lossy().into_owned();
            if own.components().count() == 1
                && crate::folder::OWN_FILES.contains(&name.as_str())
                && name != crate::folder::LOCK_FILE
                && name != "run.json"
            {
                required.push(name);
            }
        }
    }
    if let Some(name) = required.iter().find(|n| !outputs.contains_key(n.as_str())) {
        return Err(not(
            true,
            format!("{} does not record {name}", path.display()),
        ));
    }
    let mut files = Vec::new();
    // The copies of the manifest's input files, against their record.
    let inputs: Vec<crate::inputs::InputRecord> = info
        .get("inputs")
        .and_then(|i| serde_json::from_value(i.clone()).ok())
        .unwrap_or_default();
    for input in &inputs {
        let copy = dir.join(&input.copy);
        match Checksum::of_file(&copy) {
            Ok(found) if found == input.checksum() => {}
            Ok(_) => {
                return Err(not(
                    true,
                    format!(
                        "{} (the copy of {}) differs from what run.json records",
                        copy.display(),
                        input.file
                    ),
                ));
            }
            Err(e) => return Err(not(true, format!("{}: {e}", copy.display()))),
        }
    }
    for (name, wanted) in outputs {
        if !crate::folder::OWN_FILES.contains(&name.as_str()) {
            return Err(not(
                true,
                format!(
                    "{} records {name:?}, which is not a file idmp writes",
                    path.display()
                ),
            ));
        }
        let wanted: Checksum = serde_json::from_value(wanted.clone())
            .map_err(|e| not(true, format!("{}: outputs.{name}: {e}", path.display())))?;
        let file = dir.join(name);
        match Checksum::of_file(&file) {
            Ok(found) if found == wanted => files.push(file),
            _ if redrawn(name) => files.push(file),
            Ok(found) => {
                return Err(not(
                    true,
                    format!(
                        "{} differs from what run.json records ({} bytes, recorded {}{})",
                        file.display(),
                        found.bytes,
                        wanted.bytes,
                        if found.bytes == wanted.bytes {
                            ", hash differs"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            Err(e) => return Err(not(true, format!("{}: {e}", file.display()))),
        }
    }
    Ok(files)
}

/// Records `dir` complete: `run.json` with the length and hash of each of
/// `files` (run.json itself aside), written last.
pub fn finish_folder(
    dir: &Path,
    files: &[PathBuf],
    manifest_file: &Path,
    manifest_text: &str,
    name: &str,
    provenance: &Provenance,
) -> Result<PathBuf, RunError> {
    let mut outputs = std::collections::BTreeMap::new();
    for file in files {
        let Some(file_name) = file.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        if file_name == "run.json"
            || file
                .parent()
                .is_some_and(|p| p.ends_with(crate::inputs::INPUTS_DIR))
        {
            // Input copies are checked against the `inputs` record.
            continue;
        }
        let checksum = Checksum::of_file(file).map_err(io_error(file))?;
        outputs.insert(file_name, checksum);
    }
    write_run_files(
        dir,
        manifest_file,
        manifest_text,
        name,
        provenance,
        Some(&outputs),
    )?;
    Ok(out_dir_run_json(dir))
}

fn out_dir_run_json(dir: &Path) -> PathBuf {
    dir.join("run.json")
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
    let _lock = prepare_out_dir(out_dir, force, SINGLE_RUN_FILES)?;
    let provenance =
        Provenance::new(manifest_text).recording(experiment.inputs.records(), SINGLE_RUN_FILES);
    let metadata = provenance.key_values();
    write_intent(
        out_dir,
        manifest_file,
        manifest_text,
        &experiment.name,
        &provenance,
    )?;
    let (outcome, traces) = simulate(experiment);
    let mut sessions = SessionRows::default();
    sessions.push(0, &experiment.scenario, &outcome);
    let mut trials = TrialRows::default();
    trials.push(0, &outcome);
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

/// Writes `run.json` (without outputs) and `manifest.json` before any
/// other file of a folder, so that every file idmp then writes is in the
/// folder's record even if the run is killed.
pub fn write_intent(
    out_dir: &Path,
    manifest_file: &Path,
    manifest_text: &str,
    name: &str,
    provenance: &Provenance,
) -> Result<(), RunError> {
    write_run_files(
        out_dir,
        manifest_file,
        manifest_text,
        name,
        provenance,
        None,
    )
    .map(|_| ())
}

/// Writes a single-run folder into `out_dir` (prepared and locked by the
/// caller, [`prepare_out_dir`]): its tables, `obstacles.parquet`,
/// `traces.parquet`, the demonstration and fit tables, `manifest.json`,
/// the plots, and last `run.json` with every output's checksum. Returns
/// the files written, sorted.
pub fn write_run_folder(out_dir: &Path, run: RunFolder<'_>) -> Result<Vec<PathBuf>, RunError> {
    let experiment = run.experiment;
    let metadata = run.metadata;
    let mut files = experiment
        .inputs
        .write_copies(out_dir)
        .map_err(io_error(out_dir))?;
    // The figures draw the touch radius Θ_T around each obstacle.
    let mut obstacle_metadata = metadata.to_vec();
    obstacle_metadata.push((
        crate::plots::TOUCH_THRESHOLD_KEY.into(),
        experiment.scenario.parameters.touch_threshold.to_string(),
    ));
    let mut write = |name: &str, frame: PolarsResult<DataFrame>| -> Result<(), RunError> {
        let path = out_dir.join(name);
        let mut frame = frame.map_err(|source| TableError::Polars {
            path: path.display().to_string(),
            source,
        })?;
        let metadata = if name == "obstacles.parquet" {
            &obstacle_metadata[..]
        } else {
            metadata
        };
        write_parquet(&path, &mut frame, metadata)?;
        files.push(path);
        Ok(())
    };
    write("sessions.parquet", Ok(run.sessions))?;
    write("trials.parquet", Ok(run.trials))?;
    write(
        "obstacles.parquet",
        obstacle_frame(&experiment.scenario.obstacles),
    )?;
    if let Some(traces) = run.traces {
        write("traces.parquet", traces.to_frame())?;
    }
    if !experiment.fits.is_empty() {
        let recorded: Vec<(&str, &[crate::sim::Vector3])> = experiment
            .fits
            .iter()
            .map(|f| (f.agent.as_str(), &f.rows[..]))
            .collect();
        write("demonstrations.parquet", demonstration_frame(&recorded))?;
    }
    files.extend(write_fit_tables(
        out_dir,
        &experiment.scenario.kernels,
        &fit_rows(experiment),
        metadata,
    )?);
    files.extend(write_run_files(
        out_dir,
        run.manifest_file,
        run.manifest_text,
        run.name,
        run.provenance,
        None,
    )?);
    files.extend(plot_run(out_dir, run.name, None)?);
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

/// Updates the checksums `run.json` records for `files` (rewritten in
/// place, e.g. by `idmp plot`).
pub fn refresh_outputs(dir: &Path, files: &[PathBuf]) -> Result<(), RunError> {
    let path = dir.join("run.json");
    let bytes = crate::folder::read_bytes(&path).map_err(io_error(&path))?;
    let mut info: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| RunError::Folder(format!("{}: unreadable ({e})", path.display())))?;
    for file in files {
        let Some(name) = file.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        let checksum = Checksum::of_file(file).map_err(io_error(file))?;
        info["outputs"][name] = serde_json::to_value(checksum).unwrap_or_default();
    }
    let names: Vec<String> = info["outputs"]
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    info["captions"] = captions(dir, names.iter().map(String::as_str))?;
    let text = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
    write_bytes_atomic(&path, text.as_bytes()).map_err(io_error(&path))?;
    Ok(())
}

/// Each figure's caption (`<figure>.caption.txt` among `outputs`) by
/// figure name, for `run.json`.
fn captions<'a>(
    dir: &Path,
    outputs: impl Iterator<Item = &'a str>,
) -> Result<serde_json::Value, RunError> {
    let mut captions = serde_json::Map::new();
    for name in outputs {
        if let Some(figure) = name.strip_suffix(".caption.txt") {
            let path = dir.join(name);
            let bytes = crate::folder::read_bytes(&path).map_err(io_error(&path))?;
            captions.insert(
                figure.to_string(),
                String::from_utf8_lossy(&bytes).trim_end().into(),
            );
        }
    }
    Ok(captions.into())
}

/// Writes `run.json` (crate
/// version, git commit, time, manifest file and hash, name, the sweep
/// session for a re-run of one, and — once the folder is complete —
/// `outputs`: each file's length and BLAKE3 hash),
/// each atomically. Returns the two files.
pub fn write_run_files(
    out_dir: &Path,
    manifest_file: &Path,
    manifest_text: &str,
    name: &str,
    provenance: &Provenance,
    outputs: Option<&std::collections::BTreeMap<String, Checksum>>,
) -> Result<Vec<PathBuf>, RunError> {
    let mut written = Vec::new();
    let run_json = out_dir.join("run.json");
    let mut info = serde_json::json!({
        "crate_version": provenance.crate_version,
        "git_commit": provenance.git_commit,
        "created_utc": provenance.created_utc,
        "manifest_file": manifest_file.display().to_string(),
        "manifest_hash": provenance.manifest_hash,
        "name": name,
    });
    if let Some(session) = provenance.session {
        info["session"] = session.into();
    }
    info["files"] = serde_json::to_value(&provenance.writes).unwrap_or_default();
    info["inputs"] = serde_json::to_value(&provenance.inputs).unwrap_or_default();
    if let Some(outputs) = outputs {
        info["outputs"] = serde_json::to_value(outputs).unwrap_or_default();
        info["captions"] = captions(out_dir, outputs.keys().map(String::as_str))?;
    }
    let text = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
    // The record first: every file written after it is in it.
    write_bytes_atomic(&run_json, text.as_bytes()).map_err(io_error(&run_json))?;
    // Only what the record declares (a fit folder has no manifest).
    if provenance.writes.is_empty() || provenance.writes.iter().any(|w| w == "manifest.json") {
        let manifest_copy = out_dir.join("manifest.json");
        write_bytes_atomic(&manifest_copy, manifest_text.as_bytes())
            .map_err(io_error(&manifest_copy))?;
        written.push(manifest_copy);
    }
    written.push(run_json);
    Ok(written)
}
