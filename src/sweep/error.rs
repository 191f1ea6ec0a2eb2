//! Errors of the sweep engine, typed per layer: the chunk store's
//! ([`StoreError`]: `plan.json`, the ledger, parts, shards) and the
//! engine's ([`SweepError`]), each saying what to do next.

use std::path::PathBuf;

use crate::run_folder::FolderError;
use crate::tables::TableError;

/// Why a sweep folder's chunk store cannot be opened, resumed or merged.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A field of `plan.json` differs from what the manifest and flags give.
    #[error("{path}: `{field}` is {found}, but {now}; {next}")]
    PlanDiffers {
        /// `plan.json`.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// Its value in the file.
        found: String,
        /// What the command gives, in words.
        now: String,
        /// What to do.
        next: String,
    },
    /// `plan.json` cannot be read.
    #[error(
        "{path}: unreadable ({reason}); restore it, rerun with --force to start over, or choose another --out"
    )]
    PlanUnreadable {
        /// `plan.json`.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The ledger's chunks do not fit `plan.json`'s chunk size.
    #[error(
        "{path}: `chunk_size` is {chunk_size}, but its ledger's chunk {chunk} holds sessions {first}..{end}; plan.json was edited or damaged: restore it, or rerun with --force to start over"
    )]
    ChunkSizeEdited {
        /// `plan.json`.
        path: PathBuf,
        /// Its chunk size.
        chunk_size: u64,
        /// The ledger's first chunk.
        chunk: u64,
        /// Its first session.
        first: u64,
        /// Its end.
        end: u64,
    },
    /// A folder of idmp 0.2.0 or before, which records no inputs, for a
    /// manifest that reads files.
    #[error(
        "{path}: records no input files (it was started by idmp 0.2.0 or before), but the manifest reads {files}; its sessions cannot be checked against them: rerun with --force to start over, or choose another --out"
    )]
    InputsUnrecorded {
        /// `plan.json`.
        path: PathBuf,
        /// The files the manifest reads.
        files: String,
    },
    /// An input file changed since the folder was started.
    #[error(
        "{path}: an input file changed since the folder was started: {change}; its committed sessions used the recorded file: restore it, or resume from the folder's own copy (idmp run {} --out {}{shard} --resume), or start over with --force or another --out",
        .out_dir.join("manifest.json").display(), .out_dir.display()
    )]
    InputsChanged {
        /// `plan.json`.
        path: PathBuf,
        /// The first change.
        change: String,
        /// The folder.
        out_dir: PathBuf,
        /// ` --shard I/N` or nothing.
        shard: String,
    },
    /// A folder with results but no `plan.json`, to resume.
    #[error(
        "{0} holds results without a plan.json; choose another --out or pass --force to start over"
    )]
    ResultsWithoutPlan(PathBuf),
    /// `parts/` is not a folder.
    #[error(
        "{0} is not a folder (a file or a symbolic link, which idmp never follows); remove it, or choose another --out"
    )]
    PartsNotAFolder(PathBuf),
    /// A chunk asked for is not committed.
    #[error("chunk {chunk} is not committed{}", .dir.as_ref().map(|d| format!(" in {}", d.display())).unwrap_or_default())]
    NotCommitted {
        /// The chunk.
        chunk: u64,
        /// The folder, if known.
        dir: Option<PathBuf>,
    },
    /// A committed part no longer matches its ledger line.
    #[error(
        "{path}: {reason}; {}recompute it with: idmp run {} --out {}{shard} --resume",
        .forgotten.map(|k| format!("chunk {k} is no longer listed as committed; ")).unwrap_or_default(),
        .dir.join("manifest.json").display(), .dir.display()
    )]
    Untrusted {
        /// The part.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
        /// The chunk dropped from the ledger (it is recomputed), if it was.
        forgotten: Option<u64>,
        /// The folder.
        dir: PathBuf,
        /// ` --shard I/N` or nothing.
        shard: String,
    },
    /// A merge of no folder.
    #[error("merge needs at least one shard folder")]
    NoShards,
    /// A shard folder that is not a folder.
    #[error("{0} is not a folder; give the shard folders of `idmp run --shard`")]
    ShardNotAFolder(PathBuf),
    /// A shard folder given twice.
    #[error("{0} is listed twice; give each shard folder once")]
    ShardTwice(PathBuf),
    /// The merge's `--out` is a shard folder or inside one.
    #[error("--out {0} is one of the shard folders or inside one; merge into a new folder")]
    OutInShard(PathBuf),
    /// A folder without `plan.json` given to merge.
    #[error("{0} has no plan.json: is it a shard folder of `idmp run --shard`?")]
    NoPlan(PathBuf),
    /// Shards run with different input files.
    #[error(
        "{dir} and {first} were run with different input files: {change} (as {} recorded it, against {}); merge shards run with the same recordings: run the odd shard again from {} into a new folder",
        .dir.join("plan.json").display(), .first.join("run.json").display(), .first.join("manifest.json").display()
    )]
    ShardInputs {
        /// The odd shard.
        dir: PathBuf,
        /// The first shard.
        first: PathBuf,
        /// The first change.
        change: String,
    },
    /// Shards of different manifests.
    #[error(
        "{dir} was written by a different manifest (hash {found}) than {first} (hash {hash}); merge shards of one manifest only"
    )]
    ShardManifest {
        /// The odd shard.
        dir: PathBuf,
        /// Its manifest hash.
        found: String,
        /// The first shard.
        first: PathBuf,
        /// The first's hash.
        hash: String,
    },
    /// Shards of different chunk sizes.
    #[error(
        "{dir} was run with --chunk-size {chunk_size} ({sessions} sessions), {first} with --chunk-size {first_chunk_size} ({first_sessions} sessions); merge shards run with the same --chunk-size: run the odd shard again with the others' --chunk-size, into a new folder"
    )]
    ShardChunkSize {
        /// The odd shard.
        dir: PathBuf,
        /// Its chunk size.
        chunk_size: u64,
        /// Its sessions.
        sessions: u64,
        /// The first shard.
        first: PathBuf,
        /// The others' chunk size.
        first_chunk_size: u64,
        /// The others' sessions.
        first_sessions: u64,
    },
    /// A shard's chunk that fails its ledger line.
    #[error(
        "chunk {chunk} of {} cannot be trusted: {reason}; recompute it with: idmp run {} --out {}{shard} --resume",
        .dir.display(), .dir.join("manifest.json").display(), .dir.display()
    )]
    ShardChunkUntrusted {
        /// The chunk.
        chunk: u64,
        /// The shard folder.
        dir: PathBuf,
        /// Why.
        reason: String,
        /// ` --shard I/N` or nothing.
        shard: String,
    },
    /// A chunk in two shards.
    #[error(
        "chunk {chunk} (sessions {sessions:?}) is in both {first} and {second}; merge each shard once"
    )]
    ChunkTwice {
        /// The chunk.
        chunk: u64,
        /// Its sessions.
        sessions: std::ops::Range<u64>,
        /// One folder.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// Chunks that no shard has.
    #[error(
        "{missing} of {chunks} chunks are missing or unverified (chunks {shown}); run or resume the shards that own them (chunk k belongs to shard k mod N)"
    )]
    ChunksMissing {
        /// How many.
        missing: usize,
        /// Of how many.
        chunks: u64,
        /// The first ten.
        shown: String,
    },
    /// A file or folder could not be read or written.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// A part could not be written or read as a table.
    #[error(transparent)]
    Table(#[from] TableError),
}

/// Errors while running, assembling or merging a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The run folder does not fit, or could not be written.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// The chunk store refused the folder.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A table could not be written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A plot could not be drawn.
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Plot(#[from] crate::plots::PlotError),
    /// A session's manifest was invalid.
    #[error(transparent)]
    Manifest(#[from] crate::manifest::ManifestError),
    /// The thread pool or the writer thread failed.
    #[error("threads: {0}")]
    Threads(String),
    /// A chunk could not be committed; the committed ones are intact.
    #[error(
        "{source}\n{committed} of {chunks} chunks are committed and intact; fix the problem, then rerun it with --resume (without --force, which starts over)"
    )]
    Commit {
        /// The write error.
        source: Box<SweepError>,
        /// Chunks committed.
        committed: u64,
        /// Chunks in the plan.
        chunks: u64,
    },
    /// Stopped by the cancel token after committing what was finished.
    #[error(
        "interrupted: {committed} of {}{total} sessions are committed; rerun it with --resume (without --force, which starts over) to finish", if *.adaptive { "at most " } else { "" }
    )]
    Interrupted {
        /// Sessions committed.
        committed: u64,
        /// Sessions in the plan (with adaptive replicates, the most it may use).
        total: u64,
        /// The plan has adaptive replicates.
        adaptive: bool,
    },
    /// Stopped by the cancel token during the final tables and plots.
    #[error(
        "interrupted during the final tables and plots: every chunk is committed; rerun it with --resume (without --force, which starts over) to finish"
    )]
    InterruptedAssembling,
    /// Planning stopped by the cancel token.
    #[error("planning interrupted")]
    PlanningInterrupted,
    /// Cells of an adaptive plan still running without chunks to run.
    #[error(
        "{dir}: {cells} cells lack results of committed chunks; rerun with --force to start over"
    )]
    CellsWithoutResults {
        /// The folder.
        dir: PathBuf,
        /// How many cells.
        cells: usize,
    },
    /// A cell of an adaptive plan that has not stopped (its shard is
    /// missing or incomplete).
    #[error(
        "grid cell {cell} ({values}) has not reached its target or `max`: the sessions of its round {round} are missing; run or resume {owner} (with adaptive replicates, cell c belongs to shard c mod N)"
    )]
    CellUnfinished {
        /// The cell.
        cell: usize,
        /// Its grid values.
        values: String,
        /// The round it waits for.
        round: usize,
        /// "shard i/N" or "the run".
        owner: String,
    },
}
