//! The chunk store of a run folder: `plan.json` (what the folder was
//! started for, checked against the manifest and flags, never trusted),
//! every committed chunk as its own pair of parquet parts in `parts/`
//! (each written atomically), the ledger of commits with each part's
//! length and BLAKE3 hash, resuming a folder (only chunks whose parts match
//! the ledger count as committed; the rest are recomputed), checking shard
//! folders for a merge, and streaming the verified parts into the final
//! tables in chunk (session) order. The folder is locked by its one writer
//! ([`FolderLock`]) for as long as the store is open.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use polars::prelude::*;

use super::plan::Plan;
use crate::folder::{
    Checksum, FolderLock, PARTS_DIR, part_chunk, read_bytes, remove_empty_parts, remove_own_files,
    write_atomic, write_bytes_atomic,
};
use crate::run::RunError;
use crate::tables::{TableError, columns, parquet_from_bytes};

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

/// Version of the `plan.json` and ledger format.
pub const FOLDER_FORMAT: u32 = 2;

/// What a run folder was started for, in `plan.json`. Every field is
/// derived from the manifest and the command's flags, and checked against
/// them on `--resume`: the file is a record, not an input.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FolderPlan {
    /// Format version ([`FOLDER_FORMAT`]; 1 for folders of idmp before it).
    #[serde(default = "format_one")]
    pub format: u32,
    /// Hash of the normalised manifest.
    pub manifest_hash: String,
    /// Sessions in the whole plan.
    pub sessions: u64,
    /// Sessions per chunk.
    pub chunk_size: u64,
    /// The shard this folder holds, if any.
    pub shard: Option<Shard>,
    /// Every session of the random axes was validated before the folder
    /// was started (a cache: not checked against the manifest, since each
    /// session is validated again when it runs).
    #[serde(default)]
    pub sessions_validated: bool,
    /// Adaptive replicates: each cell's round ends (the last is the
    /// sessions per cell). Chunks then follow cells and rounds: chunk k
    /// holds sessions of one round of one cell, and shard i owns the cells
    /// c with c mod N = i (each shard works to the target for its cells).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<Vec<u64>>,
    /// The files the manifest refers to, each with its length and BLAKE3
    /// hash (absent in folders of idmp 0.2.0 and before): part of what the
    /// folder is, checked on `--resume` and by `merge`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<Vec<crate::inputs::InputRecord>>,
}

fn format_one() -> u32 {
    1
}

impl FolderPlan {
    /// Number of chunks of the whole plan.
    pub fn chunks(&self) -> u64 {
        match &self.rounds {
            None => self.sessions.div_ceil(self.chunk_size.max(1)),
            Some(_) => self.cell_count() * self.pieces_per_cell(),
        }
    }

    /// Sessions of chunk `k`.
    pub fn range(&self, k: u64) -> std::ops::Range<u64> {
        if self.rounds.is_some() {
            let per_cell = self.per_cell();
            let pieces = self.pieces_per_cell();
            if pieces == 0 || k >= self.chunks() {
                return self.sessions..self.sessions;
            }
            let cell = k / pieces;
            let (_, piece) = self.piece(k % pieces);
            return cell * per_cell + piece.start..cell * per_cell + piece.end;
        }
        let start = k.saturating_mul(self.chunk_size).min(self.sessions);
        start
            ..k.saturating_add(1)
                .saturating_mul(self.chunk_size)
                .min(self.sessions)
    }

    /// True when this folder computes chunk `k`.
    pub fn owns(&self, k: u64) -> bool {
        k < self.chunks()
            && self.shard.is_none_or(|s| match self.rounds {
                None => s.owns(k),
                Some(_) => s.owns(self.cell_of(k)),
            })
    }

    /// True when this folder works on grid cell `cell` (adaptive plans).
    pub fn owns_cell(&self, cell: u64) -> bool {
        self.shard.is_none_or(|s| s.owns(cell))
    }

    /// Sessions per cell (adaptive plans: the last round end).
    fn per_cell(&self) -> u64 {
        self.rounds
            .as_ref()
            .and_then(|r| r.last().copied())
            .unwrap_or(self.sessions)
            .max(1)
    }

    /// Number of grid cells (adaptive plans).
    fn cell_count(&self) -> u64 {
        self.sessions / self.per_cell()
    }

    /// The grid cell of chunk `k` (adaptive plans).
    pub fn cell_of(&self, k: u64) -> u64 {
        k / self.pieces_per_cell().max(1)
    }

    /// Each round of a cell (adaptive plans) as (its first piece, its
    /// sessions within the cell); a round is cut into pieces of at most
    /// `chunk_size` sessions. Cost: O(rounds).
    fn round_pieces(&self) -> impl Iterator<Item = (u64, std::ops::Range<u64>)> + '_ {
        let size = self.chunk_size.max(1);
        let mut start = 0;
        let mut first = 0;
        self.rounds.iter().flatten().map(move |&end| {
            let end = end.max(start);
            let round = (first, start..end);
            first += (end - start).div_ceil(size);
            start = end;
            round
        })
    }

    /// Chunks per cell (adaptive plans).
    fn pieces_per_cell(&self) -> u64 {
        let size = self.chunk_size.max(1);
        self.round_pieces()
            .map(|(_, r)| (r.end - r.start).div_ceil(size))
            .sum()
    }

    /// Piece `j` of a cell: its round and its sessions within the cell.
    fn piece(&self, j: u64) -> (usize, std::ops::Range<u64>) {
        let size = self.chunk_size.max(1);
        for (round, (first, sessions)) in self.round_pieces().enumerate() {
            let count = (sessions.end - sessions.start).div_ceil(size);
            if j < first + count {
                let start = sessions.start + (j - first) * size;
                return (round, start..(start + size).min(sessions.end));
            }
        }
        (0, 0..0)
    }

    /// The chunks of round `round` of `cell` (adaptive plans).
    pub fn round_chunks(&self, cell: u64, round: usize) -> Vec<u64> {
        let size = self.chunk_size.max(1);
        let first = cell * self.pieces_per_cell();
        self.round_pieces()
            .nth(round)
            .map(|(start, sessions)| {
                let count = (sessions.end - sessions.start).div_ceil(size);
                (first + start..first + start + count).collect()
            })
            .unwrap_or_default()
    }

    /// Refuses a folder whose recorded input files differ from the ones
    /// the manifest now reads: exit 2 naming the file and both hashes.
    fn check_inputs(&self, wanted: &Self, path: &Path, out_dir: &Path) -> Result<(), RunError> {
        let now = wanted.inputs.as_deref().unwrap_or_default();
        let found = match &self.inputs {
            Some(found) => found.as_slice(),
            None if now.is_empty() => return Ok(()),
            None => {
                return Err(RunError::Folder(format!(
                    "{}: records no input files (it was started by idmp 0.2.0 or before), but the manifest reads {}; its sessions cannot be checked against them: rerun with --force to start over, or choose another --out",
                    path.display(),
                    now.iter()
                        .map(|r| r.file.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        };
        match crate::inputs::first_change(found, now) {
            None => Ok(()),
            Some(change) => Err(RunError::Folder(format!(
                "{}: an input file changed since the folder was started: {change}; its committed sessions used the recorded file: restore it, or resume from the folder's own copy (idmp run {} --out {}{} --resume), or start over with --force or another --out",
                path.display(),
                out_dir.join("manifest.json").display(),
                out_dir.display(),
                self.shard
                    .map(|s| format!(" --shard {}/{}", s.index, s.count))
                    .unwrap_or_default()
            ))),
        }
    }

    /// The first field where `self` (found in `plan.json`) differs from
    /// `wanted` (derived now), as an error naming it and what to do.
    fn check(&self, wanted: &Self, path: &Path, manifest_json: &Path) -> Result<(), RunError> {
        let differ = |field: &str, found: String, now: String, next: &str| {
            Err(RunError::Folder(format!(
                "{}: `{field}` is {found}, but {now}; {next}",
                path.display()
            )))
        };
        if self.manifest_hash != wanted.manifest_hash {
            return differ(
                "manifest_hash",
                self.manifest_hash.clone(),
                format!("this manifest's is {}", wanted.manifest_hash),
                &format!(
                    "the folder was written by a different manifest: resume it with its own ({}), or choose another --out",
                    manifest_json.display()
                ),
            );
        }
        if self.format != wanted.format {
            return differ(
                "format",
                self.format.to_string(),
                format!("this idmp writes format {}", wanted.format),
                "the folder was started by another version of idmp: rerun with --force to start over, or choose another --out",
            );
        }
        if self.sessions != wanted.sessions {
            return differ(
                "sessions",
                self.sessions.to_string(),
                format!("the manifest plans {}", wanted.sessions),
                "plan.json was edited or damaged: restore it, or rerun with --force to start over",
            );
        }
        if self.rounds != wanted.rounds {
            let show = |rounds: &Option<Vec<u64>>| match rounds {
                None => "absent (fixed replicates)".to_string(),
                Some(ends) => format!("{ends:?}"),
            };
            return differ(
                "rounds",
                show(&self.rounds),
                format!(
                    "the manifest's adaptive replicates give {}",
                    show(&wanted.rounds)
                ),
                "plan.json was edited or damaged: restore it, or rerun with --force to start over",
            );
        }
        if self.chunk_size != wanted.chunk_size {
            return differ(
                "chunk_size",
                self.chunk_size.to_string(),
                format!(
                    "this command uses {} (--chunk-size, default 1024)",
                    wanted.chunk_size
                ),
                &format!(
                    "resume with --chunk-size {} if the folder was started with it; if plan.json was edited, restore it or rerun with --force",
                    self.chunk_size
                ),
            );
        }
        if self.shard != wanted.shard {
            let show = |s: Option<Shard>| {
                s.map_or("no shard".to_string(), |s| {
                    format!("shard {}/{}", s.index, s.count)
                })
            };
            return differ(
                "shard",
                show(self.shard),
                format!("this command runs {}", show(wanted.shard)),
                "resume with the same --shard",
            );
        }
        Ok(())
    }
}

/// One line of the ledger: a committed chunk and its parts' checksums.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LedgerEntry {
    /// Chunk index.
    pub chunk: u64,
    /// Its first session.
    pub first_session: u64,
    /// Its number of sessions (of all its chunks).
    pub sessions: u64,
    /// Further chunks committed in the same parts (small chunks of adaptive
    /// rounds are committed together); empty for one chunk.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub more_chunks: Vec<u64>,
    /// `parts/trials-<chunk>.parquet`.
    pub trials_part: Checksum,
    /// `parts/sessions-<chunk>.parquet`.
    pub sessions_part: Checksum,
    /// When it was committed, UTC.
    pub committed_utc: String,
}

impl LedgerEntry {
    /// The chunks in its parts: `chunk`, then `more_chunks`.
    pub fn chunks(&self) -> impl Iterator<Item = u64> + '_ {
        std::iter::once(self.chunk).chain(self.more_chunks.iter().copied())
    }
}

/// The entries of `committed` (a chunk → entry map, an entry under each of
/// its chunks), each once, in commit order.
fn distinct_entries(committed: &BTreeMap<u64, LedgerEntry>) -> Vec<&LedgerEntry> {
    let mut entries: Vec<&LedgerEntry> = committed
        .iter()
        .filter(|(k, e)| **k == e.chunk)
        .map(|(_, e)| e)
        .collect();
    entries.sort_by(|a, b| (&a.committed_utc, a.chunk).cmp(&(&b.committed_utc, b.chunk)));
    entries
}

/// The ledger text of `entries`.
fn ledger_text(entries: &[&LedgerEntry]) -> String {
    entries
        .iter()
        .map(|e| serde_json::to_string(e).unwrap_or_default() + "\n")
        .collect()
}

/// Validates the sessions of the plan's random axes, saying so (it takes
/// about 0.1 ms a session; `--resume` of a folder that did it skips it).
fn validate_sessions(plan: &Plan) -> Result<(), crate::manifest::ManifestError> {
    if !plan.random.is_empty() {
        let sure = plan.sure_sessions();
        let checked = plan.upfront_sessions().len() as u64;
        if checked < sure {
            eprintln!(
                "[idmp] validating {checked} of the {sure} sessions drawn for the random axes, spread over the plan (every session is validated again when it runs; an invalid one stops the run, committed chunks kept)"
            );
        } else {
            eprintln!("[idmp] validating the {sure} sessions drawn for the random axes");
        }
    }
    plan.validate_sessions()
}

/// Files of idmp's own that a sweep never writes (a single run's); found
/// in a sweep folder on `--resume`, they are stale and removed.
const NOT_OF_A_SWEEP: &[&str] = &[
    "traces.parquet",
    "demonstrations.parquet",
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
    "fit.png",
    "fit.svg",
    "fit.caption.txt",
    "animation.gif",
];

fn remove_not_of_a_sweep(dir: &Path, inventory: &crate::folder::Inventory) -> Result<(), RunError> {
    for own in &inventory.own {
        if NOT_OF_A_SWEEP.contains(&own.to_string_lossy().as_ref()) {
            let path = dir.join(own);
            crate::folder::remove_file(&path).map_err(|source| RunError::Io { path, source })?;
        }
    }
    Ok(())
}

/// Removes the tool's own temporary files at the top of `dir` (left by a
/// kill; the folder is locked, so none is in use).
fn remove_own_temporaries(dir: &Path) -> Result<(), RunError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if entry.file_type().is_ok_and(|t| t.is_file()) && crate::folder::is_own_temporary(&name) {
            let path = dir.join(&name);
            crate::folder::remove_file(&path).map_err(|source| RunError::Io { path, source })?;
        }
    }
    Ok(())
}

/// Creates `parts/`, refusing a file or a link in its place.
fn ensure_parts(out_dir: &Path) -> Result<(), RunError> {
    let parts = out_dir.join(PARTS_DIR);
    if std::fs::symlink_metadata(&parts).is_ok_and(|m| !m.is_dir()) {
        return Err(RunError::Folder(format!(
            "{} is not a folder (a file or a symbolic link, which idmp never follows); remove it, or choose another --out",
            parts.display()
        )));
    }
    crate::folder::create_subfolder(&parts).map_err(|source| RunError::Io {
        path: parts.clone(),
        source,
    })
}

fn part_path(out_dir: &Path, table: &str, chunk: u64) -> PathBuf {
    out_dir
        .join(PARTS_DIR)
        .join(format!("{table}-{chunk:08}.parquet"))
}

fn ledger_path(out_dir: &Path) -> PathBuf {
    out_dir.join(PARTS_DIR).join("ledger.jsonl")
}

/// Reads the ledger lines that parse (a line cut by a kill does not).
fn read_ledger(out_dir: &Path) -> Vec<LedgerEntry> {
    let Ok(bytes) = read_bytes(&ledger_path(out_dir)) else {
        return Vec::new();
    };
    String::from_utf8_lossy(&bytes)
        .lines()
        .filter_map(|line| serde_json::from_str(line).ok())
        .collect()
}

/// Why a chunk's parts cannot be trusted, if they cannot.
fn verify_entry(out_dir: &Path, plan: &FolderPlan, entry: &LedgerEntry) -> Result<(), String> {
    let range = plan.range(entry.chunk);
    let ranges: Vec<std::ops::Range<u64>> = entry.chunks().map(|k| plan.range(k)).collect();
    let sessions: u64 = ranges.iter().map(|r| r.end - r.start).sum();
    if !entry.chunks().all(|k| plan.owns(k))
        || entry.first_session != range.start
        || entry.sessions != sessions
    {
        return Err(format!(
            "the ledger's chunk {} (sessions {}..{}) is not a chunk of this plan",
            entry.chunk,
            entry.first_session,
            entry.first_session.saturating_add(entry.sessions)
        ));
    }
    for (table, wanted) in [
        ("trials", &entry.trials_part),
        ("sessions", &entry.sessions_part),
    ] {
        let path = part_path(out_dir, table, entry.chunk);
        match Checksum::of_file(&path) {
            Ok(found) if found == *wanted => {}
            Ok(found) if found.bytes != wanted.bytes => {
                return Err(format!(
                    "{} has {} bytes, the ledger says {} (truncated or replaced)",
                    path.display(),
                    found.bytes,
                    wanted.bytes
                ));
            }
            Ok(_) => {
                return Err(format!(
                    "{} does not match its BLAKE3 hash in the ledger (corrupted or replaced)",
                    path.display()
                ));
            }
            Err(e) => return Err(format!("{}: {e}", path.display())),
        }
        sessions_within(&path, table, &ranges, &plan.manifest_hash)?;
    }
    Ok(())
}

/// Checks that the part at `path` holds the sessions of `range` (a
/// sessions part all of them, a trials part some), reading only its
/// `session` column.
fn sessions_within(
    path: &Path,
    table: &str,
    ranges: &[std::ops::Range<u64>],
    manifest_hash: &str,
) -> Result<(), String> {
    let file = crate::folder::open_read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut reader = ParquetReader::new(file);
    let written_by = reader
        .get_metadata()
        .ok()
        .and_then(|m| {
            m.key_value_metadata().as_ref().and_then(|kv| {
                kv.iter()
                    .find(|kv| kv.key == "idmp.manifest_hash")
                    .and_then(|kv| kv.value.clone())
            })
        })
        .unwrap_or_default();
    if written_by != manifest_hash {
        return Err(format!(
            "{} was written for another manifest (hash {written_by:?}, this one {manifest_hash})",
            path.display()
        ));
    }
    let frame = crate::tables::guarded(|| {
        reader
            .with_columns(Some(vec![columns::SESSION.to_string()]))
            .finish()
    })
    .map_err(|e| format!("{}: unreadable ({e})", path.display()))?
    .map_err(|e| format!("{}: unreadable ({e})", path.display()))?;
    session_range_fits(&frame, table, ranges)
        .map_err(|reason| format!("{} {reason}", path.display()))
}

/// Whether `frame`'s `session` column fits the chunks' `ranges` (see
/// [`sessions_within`]): a sessions part holds every session of them, a
/// trials part only sessions of them; the reason if not.
fn session_range_fits(
    frame: &DataFrame,
    table: &str,
    ranges: &[std::ops::Range<u64>],
) -> Result<(), String> {
    let sessions = frame
        .column(columns::SESSION)
        .and_then(|c| c.cast(&DataType::UInt64))
        .map_err(|e| format!("has no usable session column ({e})"))?;
    let sessions = sessions
        .u64()
        .map_err(|e| format!("has no usable session column ({e})"))?;
    let (low, high) = (sessions.min(), sessions.max());
    let fits = match ranges {
        [range] if table == "sessions" => low == Some(range.start) && high == Some(range.end - 1),
        [range] => {
            frame.height() == 0
                || low.is_some_and(|l| l >= range.start) && high.is_some_and(|h| h < range.end)
        }
        _ => {
            let inside = sessions
                .iter()
                .all(|s| s.is_some_and(|s| ranges.iter().any(|r| r.contains(&s))));
            let wanted: u64 = ranges.iter().map(|r| r.end - r.start).sum();
            let distinct = sessions.n_unique().map_err(|e| e.to_string())? as u64;
            inside && (table != "sessions" || distinct == wanted)
        }
    };
    if fits {
        Ok(())
    } else {
        let shown: Vec<String> = ranges
            .iter()
            .take(4)
            .map(|r| format!("{}..{}", r.start, r.end))
            .collect();
        Err(format!(
            "holds sessions {low:?}..={high:?}, not its chunks' {}{}",
            shown.join(", "),
            if ranges.len() > 4 { ", ..." } else { "" }
        ))
    }
}

/// The chunks of `out_dir` whose parts match the ledger, for `plan`.
fn verified_chunks(
    out_dir: &Path,
    plan: &FolderPlan,
    mut on_bad: impl FnMut(u64, String),
) -> BTreeMap<u64, LedgerEntry> {
    let mut verified = BTreeMap::new();
    let mut bad: BTreeMap<u64, String> = BTreeMap::new();
    for entry in read_ledger(out_dir) {
        if entry.chunks().any(|k| verified.contains_key(&k)) {
            continue; // Listed twice: the first good line counts.
        }
        match verify_entry(out_dir, plan, &entry) {
            Ok(()) => {
                for k in entry.chunks() {
                    verified.insert(k, entry.clone());
                }
            }
            Err(reason) => {
                for k in entry.chunks() {
                    bad.entry(k).or_insert(reason.clone());
                }
            }
        }
    }
    // A chunk with a bad line and a good one is committed.
    for (k, reason) in bad {
        if !verified.contains_key(&k) && plan.owns(k) {
            on_bad(k, reason);
        }
    }
    verified
}

/// Checks `plan.json`'s chunk size against the ledger's entries (each
/// records its first session and length), so an edited chunk size is
/// found even when the command takes the folder's.
fn check_chunk_size(out_dir: &Path, found: &FolderPlan) -> Result<(), RunError> {
    let entries = read_ledger(out_dir);
    let fits = |entry: &LedgerEntry| {
        let sessions: u64 = entry
            .chunks()
            .map(|k| found.range(k))
            .map(|r| r.end - r.start)
            .sum();
        entry.first_session == found.range(entry.chunk).start && entry.sessions == sessions
    };
    // A ledger line that does not fit is a bad line (its chunk is
    // recomputed); plan.json is wrong when no line fits it.
    if entries.iter().any(fits) {
        return Ok(());
    }
    if let Some(entry) = entries.first() {
        {
            return Err(RunError::Folder(format!(
                "{}: `chunk_size` is {}, but its ledger's chunk {} holds sessions {}..{}; plan.json was edited or damaged: restore it, or rerun with --force to start over",
                out_dir.join("plan.json").display(),
                found.chunk_size,
                entry.chunk,
                entry.first_session,
                entry.first_session.saturating_add(entry.sessions)
            )));
        }
    }
    Ok(())
}

/// Chunks committed in `out_dir`: listed in its ledger with parts that
/// match their checksums (a folder without `plan.json` has none).
pub fn committed_chunks(out_dir: &Path) -> BTreeSet<u64> {
    match read_folder_plan(out_dir) {
        Ok(Some(plan)) => verified_chunks(out_dir, &plan, |_, _| {})
            .into_keys()
            .collect(),
        _ => BTreeSet::new(),
    }
}

/// Reads `plan.json` of a run folder (a link there is refused).
pub fn read_folder_plan(out_dir: &Path) -> Result<Option<FolderPlan>, RunError> {
    let path = out_dir.join("plan.json");
    match read_bytes(&path) {
        Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| {
            RunError::Folder(format!(
                "{}: unreadable ({e}); restore it, rerun with --force to start over, or choose another --out",
                path.display()
            ))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(RunError::Io { path, source }),
    }
}

/// Serialises `frame` to parquet bytes (zstd, with `metadata`).
fn parquet_bytes(frame: &mut DataFrame, metadata: &[(String, String)]) -> PolarsResult<Vec<u8>> {
    let mut bytes = Vec::new();
    // One part is small: encoding its columns on polars' pool costs more
    // in handing over than it saves.
    ParquetWriter::new(&mut bytes)
        .set_parallel(false)
        .with_compression(ParquetCompression::Zstd(None))
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(
            crate::tables::with_units(
                metadata,
                frame.get_column_names().into_iter().map(|n| n.as_str()),
            ),
        )))
        .finish(frame)?;
    Ok(bytes)
}

/// How a store was opened.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Opened {
    /// Chunks found bad (corrupt, duplicated, not in the ledger) and to be
    /// recomputed, with the reason.
    pub recomputing: Vec<(u64, String)>,
    /// The folder was already complete and verified.
    pub complete: bool,
    /// The folder was recorded complete, but an output no longer matches
    /// its checksum: why (its tables are rebuilt).
    pub damaged: Option<String>,
}

/// A run folder's chunks: where they are committed, which are, and what
/// the folder was started for (its `plan.json`). Holds the folder's lock.
#[derive(Clone, Debug)]
pub(crate) struct ChunkStore {
    dir: PathBuf,
    plan: FolderPlan,
    committed: BTreeMap<u64, LedgerEntry>,
    lock: Arc<FolderLock>,
}

impl ChunkStore {
    /// Locks `out_dir` and opens it for `plan` in chunks of `chunk_size`
    /// sessions: a new folder gets `plan.json` and the run files; an
    /// existing one must be resumed (same manifest, chunk size and shard)
    /// or forced (its own files removed, nothing else). A folder holding
    /// files idmp did not write is refused without `force`.
    pub(crate) fn open(
        plan: &Plan,
        out_dir: &Path,
        options: &super::SweepOptions,
    ) -> Result<(Self, Opened), RunError> {
        let (shard, resume) = (options.shard, options.resume);
        let chunk_size = options.block_size;
        let mut wanted = FolderPlan {
            format: FOLDER_FORMAT,
            manifest_hash: crate::run::manifest_hash(&plan.manifest_text),
            sessions: plan.sessions(),
            chunk_size: chunk_size.max(1) as u64,
            shard,
            sessions_validated: true,
            rounds: plan.adaptive.as_ref().map(|a| a.round_ends()),
            inputs: Some(plan.inputs.records()),
        };
        // The folder's checks run before anything is created in it (a
        // refused command leaves nothing behind, not even the lock file),
        // then again under the lock.
        Self::decide(out_dir, options, &wanted)?;
        let lock = Arc::new(FolderLock::acquire(out_dir)?);
        let (inventory, existing) = Self::decide(out_dir, options, &wanted)?;
        let mut opened = Opened::default();
        let folder = match existing {
            Some(found) => {
                if options.folder_chunk_size {
                    // Every other field first, so that an edited `rounds`
                    // is named as such, not as a chunk size.
                    let as_found = FolderPlan {
                        chunk_size: found.chunk_size,
                        ..wanted.clone()
                    };
                    found.check(
                        &as_found,
                        &out_dir.join("plan.json"),
                        &out_dir.join("manifest.json"),
                    )?;
                    check_chunk_size(out_dir, &found)?;
                    wanted.chunk_size = found.chunk_size;
                }
                found.check(
                    &wanted,
                    &out_dir.join("plan.json"),
                    &out_dir.join("manifest.json"),
                )?;
                if !found.sessions_validated {
                    validate_sessions(plan)?;
                }
                found
            }
            None => {
                validate_sessions(plan)?;
                remove_own_files(out_dir, &inventory).map_err(|source| RunError::Io {
                    path: out_dir.to_path_buf(),
                    source,
                })?;
                Self::start(plan, out_dir, &wanted)?;
                wanted
            }
        };
        let mut store = Self {
            dir: out_dir.to_path_buf(),
            plan: folder,
            committed: BTreeMap::new(),
            lock,
        };
        if resume {
            remove_not_of_a_sweep(out_dir, &inventory)?;
        }
        if resume && store.plan.shard.is_none() {
            match crate::run::verify_outputs(out_dir) {
                Ok(_) => {
                    store.drop_parts()?;
                    opened.complete = true;
                    return Ok((store, opened));
                }
                Err(incomplete) if incomplete.recorded => {
                    // No longer complete: say so on disk before rebuilding.
                    crate::run::write_run_files(
                        out_dir,
                        &plan.file,
                        &plan.manifest_text,
                        &plan.name,
                        &plan.provenance(crate::run::SWEEP_FILES),
                        None,
                    )?;
                    opened.damaged = Some(incomplete.reason);
                }
                Err(_) => {}
            }
        }
        ensure_parts(out_dir)?;
        let committed = verified_chunks(out_dir, &store.plan, |k, reason| {
            opened.recomputing.push((k, reason));
        });
        // Parts on disk but not in the ledger were never committed.
        if let Ok(entries) = std::fs::read_dir(out_dir.join(PARTS_DIR)) {
            let mut unlisted: BTreeSet<u64> = BTreeSet::new();
            for entry in entries.flatten() {
                if let Some((_, k)) = part_chunk(&entry.file_name().to_string_lossy())
                    && !committed.contains_key(&k)
                    && !opened.recomputing.iter().any(|(bad, _)| *bad == k)
                    && entry.file_type().is_ok_and(|t| t.is_file())
                {
                    unlisted.insert(k);
                }
            }
            for k in unlisted {
                if store.plan.owns(k) {
                    opened.recomputing.push((
                        k,
                        format!("chunk {k} has parts but no ledger line (not committed)"),
                    ));
                }
            }
        }
        store.clean_parts(&committed)?;
        store.committed = committed;
        store.rewrite_ledger()?;
        Ok((store, opened))
    }

    /// What `open` does with `out_dir`, checked without changing
    /// anything: the folder's inventory and, to resume, its `plan.json`
    /// (checked field by field against `wanted` later, under the lock);
    /// refuses foreign files (without `force`), a file idmp did not write
    /// where it writes one, and earlier results without `--resume` or
    /// `--force`.
    fn decide(
        out_dir: &Path,
        options: &super::SweepOptions,
        wanted: &FolderPlan,
    ) -> Result<(crate::folder::Inventory, Option<FolderPlan>), RunError> {
        let (resume, force) = (options.resume, options.force);
        let inventory = crate::run::check_foreign(out_dir, force)?;
        crate::run::check_own_names_free(out_dir, &inventory, crate::run::SWEEP_FILES)?;
        let existing = if force {
            None
        } else {
            read_folder_plan(out_dir)?
        };
        match existing {
            Some(found) if resume => {
                // The inputs first: a changed recording is named with both
                // hashes, whatever else differs.
                found.check_inputs(wanted, &out_dir.join("plan.json"), out_dir)?;
                Ok((inventory, Some(found)))
            }
            None if resume && !force && inventory.has_results() => Err(RunError::Folder(format!(
                "{} holds results without a plan.json; choose another --out or pass --force to start over",
                out_dir.display()
            ))),
            Some(_) => Err(RunError::Exists(out_dir.to_path_buf())),
            None if inventory.has_results() && !force => {
                Err(RunError::Exists(out_dir.to_path_buf()))
            }
            None => Ok((inventory, None)),
        }
    }

    /// Starts a new folder: `run.json` first (without outputs: not
    /// complete; its `files` are the record of what idmp writes here),
    /// `manifest.json`, the copies of the manifest's input files, `parts/`
    /// and `plan.json`.
    fn start(plan: &Plan, out_dir: &Path, wanted: &FolderPlan) -> Result<(), RunError> {
        crate::run::write_run_files(
            out_dir,
            &plan.file,
            &plan.manifest_text,
            &plan.name,
            &plan.provenance(crate::run::SWEEP_FILES),
            None,
        )?;
        plan.inputs
            .write_copies(out_dir)
            .map_err(|source| RunError::Io {
                path: out_dir.join(crate::inputs::INPUTS_DIR),
                source,
            })?;
        ensure_parts(out_dir)?;
        let path = out_dir.join("plan.json");
        let text = serde_json::to_string_pretty(wanted).unwrap_or_default() + "\n";
        write_bytes_atomic(&path, text.as_bytes())
            .map_err(|source| RunError::Io { path, source })?;
        Ok(())
    }

    /// Removes part files (and temporaries) in `parts/` that are not in
    /// `keep`: they are the tool's own by name and were never committed.
    fn clean_parts(&self, keep: &BTreeMap<u64, LedgerEntry>) -> Result<(), RunError> {
        let Ok(entries) = std::fs::read_dir(self.dir.join(PARTS_DIR)) else {
            return Ok(());
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if !entry.file_type().is_ok_and(|t| t.is_file()) {
                continue;
            }
            // Parts are named after the first chunk of their ledger line; a
            // file named after a further chunk of a line is not that line's.
            let stale = match part_chunk(&name) {
                Some((_, k)) => keep.get(&k).is_none_or(|e| e.chunk != k),
                None => crate::folder::is_own_temporary(&name),
            };
            if stale {
                let path = self.dir.join(PARTS_DIR).join(&name);
                crate::folder::remove_file(&path)
                    .map_err(|source| RunError::Io { path, source })?;
            }
        }
        remove_own_temporaries(&self.dir)
    }

    /// Rewrites the ledger with the verified entries only, each once.
    fn rewrite_ledger(&self) -> Result<(), RunError> {
        let path = ledger_path(&self.dir);
        if !self.dir.join(PARTS_DIR).is_dir() {
            return Ok(());
        }
        let text = ledger_text(&distinct_entries(&self.committed));
        write_bytes_atomic(&path, text.as_bytes())
            .map_err(|source| RunError::Io { path, source })?;
        Ok(())
    }

    /// Opens shard folders of the manifest with hash `hash` for a
    /// merge: locks each, checks that every folder has a `plan.json` of
    /// that manifest, that they agree on chunk size and session count, and
    /// that every chunk of the plan is committed, verified, in exactly one
    /// of them.
    pub(crate) fn open_shards(
        shard_dirs: &[PathBuf],
        hash: &str,
        inputs: &[crate::inputs::InputRecord],
    ) -> Result<Vec<Self>, RunError> {
        let Some(first) = shard_dirs.first() else {
            return Err(RunError::Folder(
                "merge needs at least one shard folder".into(),
            ));
        };
        let mut stores: Vec<Self> = Vec::new();
        let mut owner: BTreeMap<u64, PathBuf> = Default::default();
        for dir in shard_dirs {
            if !dir.is_dir() {
                return Err(RunError::Folder(format!(
                    "{} is not a folder; give the shard folders of `idmp run --shard`",
                    dir.display()
                )));
            }
            let no_plan = || {
                RunError::Folder(format!(
                    "{} has no plan.json: is it a shard folder of `idmp run --shard`?",
                    dir.display()
                ))
            };
            // Checked before the lock file is created in it.
            read_folder_plan(dir)?.ok_or_else(no_plan)?;
            let lock = Arc::new(FolderLock::acquire(dir)?);
            let found = read_folder_plan(dir)?.ok_or_else(no_plan)?;
            let recorded = found.inputs.as_deref().unwrap_or_default();
            if let Some(change) = crate::inputs::first_change(recorded, inputs) {
                return Err(RunError::Folder(format!(
                    "{} and {} were run with different input files: {change} (as {} recorded it, against {}); merge shards run with the same recordings: run the odd shard again from {} into a new folder",
                    dir.display(),
                    first.display(),
                    dir.join("plan.json").display(),
                    first.join("run.json").display(),
                    first.join("manifest.json").display()
                )));
            }
            if found.manifest_hash != hash {
                return Err(RunError::Folder(format!(
                    "{} was written by a different manifest (hash {}) than {} (hash {hash}); merge shards of one manifest only",
                    dir.display(),
                    found.manifest_hash,
                    first.display()
                )));
            }
            if let Some(p) = stores.last().map(|s| &s.plan)
                && (p.sessions, p.chunk_size, &p.rounds)
                    != (found.sessions, found.chunk_size, &found.rounds)
            {
                return Err(RunError::Folder(format!(
                    "{} was run with --chunk-size {} ({} sessions), {} with --chunk-size {} ({} sessions); merge shards run with the same --chunk-size: run the odd shard again with the others' --chunk-size, into a new folder",
                    dir.display(),
                    found.chunk_size,
                    found.sessions,
                    first.display(),
                    p.chunk_size,
                    p.sessions
                )));
            }
            let mut bad = Vec::new();
            let committed = verified_chunks(dir, &found, |k, reason| bad.push((k, reason)));
            if let Some((k, reason)) = bad.into_iter().find(|(k, _)| !committed.contains_key(k)) {
                let shard = found
                    .shard
                    .map(|s| format!(" --shard {}/{}", s.index, s.count))
                    .unwrap_or_default();
                return Err(RunError::Folder(format!(
                    "chunk {k} of {} cannot be trusted: {reason}; recompute it with: idmp run {} --out {}{shard} --resume",
                    dir.display(),
                    dir.join("manifest.json").display(),
                    dir.display()
                )));
            }
            for &k in committed.keys() {
                if let Some(previous) = owner.insert(k, dir.clone()) {
                    return Err(RunError::Folder(format!(
                        "chunk {k} (sessions {:?}) is in both {} and {}; merge each shard once",
                        found.range(k),
                        previous.display(),
                        dir.display()
                    )));
                }
            }
            stores.push(Self {
                dir: dir.clone(),
                plan: found,
                committed,
                lock,
            });
        }
        let folder = &stores.last().expect("at least one folder").plan;
        if folder.rounds.is_some() {
            // Which chunks an adaptive plan needs follows from their
            // results: the merge checks that (`needed_chunks`).
            return Ok(stores);
        }
        let missing: Vec<u64> = (0..folder.chunks())
            .filter(|k| !owner.contains_key(k))
            .collect();
        if !missing.is_empty() {
            let shown: Vec<String> = missing.iter().take(10).map(|k| k.to_string()).collect();
            return Err(RunError::Folder(format!(
                "{} of {} chunks are missing or unverified (chunks {}{}); run or resume the shards that own them (chunk k belongs to shard k mod N)",
                missing.len(),
                folder.chunks(),
                shown.join(", "),
                if missing.len() > 10 { ", ..." } else { "" }
            )));
        }
        Ok(stores)
    }

    /// What the folder was started for.
    pub(crate) fn plan(&self) -> &FolderPlan {
        &self.plan
    }

    /// The part of `table` (`sessions` or `trials`) of chunk `chunk`.
    pub(crate) fn part_path(&self, table: &str, chunk: u64) -> PathBuf {
        part_path(&self.dir, table, chunk)
    }

    /// Chunks committed (and verified) so far.
    pub(crate) fn committed_chunks(&self) -> BTreeSet<u64> {
        self.committed.keys().copied().collect()
    }

    /// Commits `chunks` (in increasing order, each with its sessions and
    /// trials rows) together: checks that this process still owns the
    /// folder, writes one pair of parts named after the first chunk
    /// (trials, then sessions), each atomically, then appends one ledger
    /// line with their lengths and hashes, synced. The chunks are committed
    /// once that line is on disk.
    pub(crate) fn commit(
        &mut self,
        chunks: Vec<(u64, DataFrame, DataFrame)>,
        metadata: &[(String, String)],
    ) -> Result<(), RunError> {
        use std::io::Write;
        self.lock.check()?;
        let mut chunks = chunks.into_iter();
        let Some((k, mut sessions, mut trials)) = chunks.next() else {
            return Ok(());
        };
        let mut more_chunks = Vec::new();
        for (more, s, t) in chunks {
            let polars = |source| TableError::Polars {
                path: self.part_path("sessions", k).display().to_string(),
                source,
            };
            sessions.vstack_mut(&s).map_err(polars)?;
            trials.vstack_mut(&t).map_err(polars)?;
            more_chunks.push(more);
        }
        sessions.rechunk_mut();
        trials.rechunk_mut();
        let mut checksums = Vec::new();
        for (table, frame) in [("trials", &mut trials), ("sessions", &mut sessions)] {
            let path = self.part_path(table, k);
            let bytes = parquet_bytes(frame, metadata).map_err(|source| TableError::Polars {
                path: path.display().to_string(),
                source,
            })?;
            let checksum = write_bytes_atomic(&path, &bytes)
                .map_err(|source| RunError::Io { path, source })?;
            checksums.push(checksum);
        }
        let range = self.plan.range(k);
        let sessions: u64 = std::iter::once(k)
            .chain(more_chunks.iter().copied())
            .map(|c| self.plan.range(c))
            .map(|r| r.end - r.start)
            .sum();
        let entry = LedgerEntry {
            chunk: k,
            first_session: range.start,
            sessions,
            more_chunks,
            trials_part: checksums.remove(0),
            sessions_part: checksums.remove(0),
            committed_utc: crate::run::utc_now(),
        };
        let ledger = ledger_path(&self.dir);
        let io = |source| RunError::Io {
            path: ledger.clone(),
            source,
        };
        let mut file = crate::folder::open_append(&ledger).map_err(io)?;
        let line = serde_json::to_string(&entry).unwrap_or_default() + "\n";
        file.write_all(line.as_bytes()).map_err(io)?;
        file.sync_data().map_err(io)?;
        for c in entry.chunks().collect::<Vec<_>>() {
            self.committed.insert(c, entry.clone());
        }
        Ok(())
    }

    /// The parts of the entry holding chunk `k` (`table`: `sessions` or
    /// `trials`), whole, verified against the ledger: its bytes must match
    /// the checksum and its `session` column the entry's chunks.
    pub(crate) fn read_entry(&self, table: &str, k: u64) -> Result<DataFrame, RunError> {
        let entry = self.committed.get(&k).ok_or_else(|| {
            RunError::Folder(format!(
                "chunk {k} is not committed in {}",
                self.dir.display()
            ))
        })?;
        let path = self.part_path(table, entry.chunk);
        let wanted = if table == "trials" {
            &entry.trials_part
        } else {
            &entry.sessions_part
        };
        let bytes = read_bytes(&path).map_err(|source| RunError::Io {
            path: path.clone(),
            source,
        })?;
        // A part that cannot be trusted is dropped from the ledger, so the
        // next --resume (of this folder, or of the shard) recomputes it.
        let untrusted = |reason: String| {
            let forgotten = self.forget(k);
            let shard = self
                .plan
                .shard
                .map(|s| format!(" --shard {}/{}", s.index, s.count))
                .unwrap_or_default();
            RunError::Folder(format!(
                "{}: {reason}; {}recompute it with: idmp run {} --out {}{shard} --resume",
                path.display(),
                if forgotten.is_ok() {
                    format!("chunk {} is no longer listed as committed; ", entry.chunk)
                } else {
                    String::new()
                },
                self.dir.join("manifest.json").display(),
                self.dir.display()
            ))
        };
        if Checksum::of(&bytes) != *wanted {
            return Err(untrusted(
                "changed since it was committed (checksum differs)".into(),
            ));
        }
        let frame =
            parquet_from_bytes(&path, bytes).map_err(|e| untrusted(format!("unreadable ({e})")))?;
        let ranges: Vec<_> = entry.chunks().map(|c| self.plan.range(c)).collect();
        session_range_fits(&frame, table, &ranges).map_err(untrusted)?;
        Ok(frame)
    }

    /// The rows of chunk `k` in `frame`, the entry's parts that hold it.
    fn rows_of_chunk(&self, frame: &DataFrame, k: u64) -> PolarsResult<DataFrame> {
        match self.committed.get(&k) {
            Some(entry) if !entry.more_chunks.is_empty() => {
                let range = self.plan.range(k);
                let sessions = frame.column(columns::SESSION)?.cast(&DataType::UInt64)?;
                let mask: BooleanChunked = sessions
                    .u64()?
                    .iter()
                    .map(|s| Some(s.is_some_and(|s| range.contains(&s))))
                    .collect();
                frame.filter(&mask)
            }
            _ => Ok(frame.clone()),
        }
    }

    /// Chunk `k`'s rows of `table`, verified (see [`ChunkStore::read_entry`]).
    pub(crate) fn read_part(&self, table: &str, k: u64) -> Result<DataFrame, RunError> {
        let frame = self.read_entry(table, k)?;
        self.rows_of_chunk(&frame, k).map_err(|source| {
            RunError::Table(TableError::Polars {
                path: self.part_path(table, k).display().to_string(),
                source,
            })
        })
    }

    /// The first chunk of each committed entry (each pair of parts once).
    pub(crate) fn entry_chunks(&self) -> Vec<u64> {
        distinct_entries(&self.committed)
            .iter()
            .map(|e| e.chunk)
            .collect()
    }

    /// Drops chunk `k` from the ledger on disk (and its parts), so that it
    /// is recomputed.
    fn forget(&self, k: u64) -> Result<(), RunError> {
        let first = self.committed.get(&k).map_or(k, |e| e.chunk);
        let entries: Vec<&LedgerEntry> = distinct_entries(&self.committed)
            .into_iter()
            .filter(|e| e.chunk != first)
            .collect();
        let k = first;
        let text = ledger_text(&entries);
        let path = ledger_path(&self.dir);
        write_bytes_atomic(&path, text.as_bytes())
            .map_err(|source| RunError::Io { path, source })?;
        for table in ["trials", "sessions"] {
            let part = self.part_path(table, k);
            crate::folder::remove_file(&part)
                .map_err(|source| RunError::Io { path: part, source })?;
        }
        Ok(())
    }

    /// Streams the verified parts of `chunks` (in order; each from the
    /// store of `sources` that committed it) into `sessions.parquet` and
    /// `trials.parquet` of `out_dir`, in chunk order (row groups of about
    /// `row_group_sessions` sessions), handing every sessions part to
    /// `on_sessions` on the way; returns the two files.
    pub(crate) fn merge_parts(
        sources: &[Self],
        chunks: &[u64],
        row_group_sessions: u64,
        out_dir: &Path,
        metadata: &[(String, String)],
        mut on_sessions: impl FnMut(&DataFrame) -> PolarsResult<()>,
    ) -> Result<Vec<PathBuf>, RunError> {
        let locate = |k: u64| -> Result<(usize, &Self), RunError> {
            sources
                .iter()
                .enumerate()
                .find(|(_, s)| s.committed.contains_key(&k))
                .ok_or_else(|| RunError::Folder(format!("chunk {k} is not committed")))
        };
        // Parts holding several chunks are read once and kept until the
        // last of their chunks is written (they hold one round's sessions
        // of neighbouring cells, so few are open at a time).
        let mut uses: std::collections::HashMap<(usize, u64), usize> = Default::default();
        for &k in chunks {
            let (i, source) = locate(k)?;
            *uses.entry((i, source.committed[&k].chunk)).or_default() += 1;
        }
        let mut files = Vec::new();
        for table in ["sessions", "trials"] {
            let path = out_dir.join(format!("{table}.parquet"));
            let mut failure: Option<RunError> = None;
            let mut open: std::collections::HashMap<(usize, u64), (DataFrame, usize)> =
                Default::default();
            let mut read = |k: u64| -> Result<DataFrame, RunError> {
                let (i, source) = locate(k)?;
                let first = source.committed[&k].chunk;
                if source.committed[&k].more_chunks.is_empty() {
                    return source.read_part(table, k);
                }
                let (whole, left) = match open.entry((i, first)) {
                    std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                    std::collections::hash_map::Entry::Vacant(e) => {
                        e.insert((source.read_entry(table, k)?, uses[&(i, first)]))
                    }
                };
                let rows = source.rows_of_chunk(whole, k).map_err(|source| {
                    RunError::Table(TableError::Polars {
                        path: path.display().to_string(),
                        source,
                    })
                })?;
                *left -= 1;
                if *left == 0 {
                    open.remove(&(i, first));
                }
                Ok(rows)
            };
            let written = write_atomic(&path, |file| {
                let mut writer: Option<BatchedWriter<_>> = None;
                // Small parts (adaptive rounds) are gathered into row groups
                // of about `row_group_sessions` sessions; a fixed sweep's
                // chunks already have that many, one row group each.
                let mut pending: Option<DataFrame> = None;
                let mut pending_sessions = 0u64;
                for (i, &k) in chunks.iter().enumerate() {
                    if let Err(e) = super::execute::interrupted_check() {
                        failure = Some(e);
                        return Err(std::io::Error::other("interrupted"));
                    }
                    let frame = match read(k) {
                        Ok(frame) => frame,
                        Err(e) => {
                            failure = Some(e);
                            return Err(std::io::Error::other("a part failed"));
                        }
                    };
                    if table == "sessions" {
                        on_sessions(&frame).map_err(crate::folder::polars_io_error)?;
                    }
                    if writer.is_none() {
                        writer = Some(
                            ParquetWriter::new(&mut *file)
                                .with_compression(ParquetCompression::Zstd(None))
                                .with_key_value_metadata(Some(KeyValueMetadata::from_static(
                                    crate::tables::with_units(
                                        metadata,
                                        frame.get_column_names().into_iter().map(|n| n.as_str()),
                                    ),
                                )))
                                .batched(frame.schema())
                                .map_err(crate::folder::polars_io_error)?,
                        );
                    }
                    let range = locate(k).map(|s| s.1.plan.range(k)).unwrap_or_default();
                    pending_sessions += range.end - range.start;
                    match &mut pending {
                        None => pending = Some(frame),
                        Some(all) => {
                            all.vstack_mut(&frame)
                                .map_err(crate::folder::polars_io_error)?;
                        }
                    }
                    // Small parts (adaptive rounds) are gathered into row
                    // groups of about `row_group_sessions` sessions; a fixed
                    // sweep's chunks have that many, one row group each.
                    if pending_sessions >= row_group_sessions || i + 1 == chunks.len() {
                        let mut frame = pending.take().expect("a frame is pending");
                        frame.rechunk_mut();
                        writer
                            .as_mut()
                            .expect("opened above")
                            .write_batch(&frame)
                            .map_err(crate::folder::polars_io_error)?;
                        pending_sessions = 0;
                    }
                }
                if let Some(writer) = writer {
                    writer.finish().map_err(crate::folder::polars_io_error)?;
                }
                Ok(())
            });
            if let Some(e) = failure {
                return Err(e);
            }
            written.map_err(|source| RunError::Io {
                path: path.clone(),
                source,
            })?;
            files.push(path);
        }
        Ok(files)
    }

    /// The ledger, each chunk once, as the run folder's `ledger.jsonl`.
    pub(crate) fn write_final_ledger(&self, out_dir: &Path) -> Result<PathBuf, RunError> {
        let path = out_dir.join("ledger.jsonl");
        let text = ledger_text(&distinct_entries(&self.committed));
        write_bytes_atomic(&path, text.as_bytes()).map_err(|source| RunError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(path)
    }

    /// After the run is recorded complete: drops the parts (the tool's own
    /// files in `parts/` only) and `parts/` if it is then empty.
    pub(crate) fn drop_parts(&self) -> Result<(), RunError> {
        self.clean_parts(&BTreeMap::new())?;
        let ledger = ledger_path(&self.dir);
        crate::folder::remove_file(&ledger).map_err(|source| RunError::Io {
            path: ledger,
            source,
        })?;
        remove_empty_parts(&self.dir);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunks of an adaptive folder, enumerated the slow way: per cell, per
    /// round, pieces of at most `chunk_size`.
    fn brute(plan: &FolderPlan, cells: u64, max: u64) -> Vec<(u64, usize, std::ops::Range<u64>)> {
        let mut chunks = Vec::new();
        for cell in 0..cells {
            let mut start = 0;
            for (round, &end) in plan.rounds.as_ref().unwrap().iter().enumerate() {
                while start < end {
                    let stop = (start + plan.chunk_size).min(end);
                    chunks.push((cell, round, cell * max + start..cell * max + stop));
                    start = stop;
                }
            }
        }
        chunks
    }

    #[test]
    fn adaptive_chunks_cover_every_cells_rounds_in_pieces() {
        for chunk_size in [1, 3, 7, 64, 5000] {
            let rule = crate::sweep::Adaptive {
                min: 5,
                max: 97,
                target: crate::sweep::Target::HalfWidth(1.0),
                futility: crate::sweep::DEFAULT_FUTILITY,
            };
            let plan = FolderPlan {
                format: FOLDER_FORMAT,
                manifest_hash: String::new(),
                sessions: 4 * 97,
                chunk_size,
                shard: Some(Shard { index: 1, count: 3 }),
                sessions_validated: true,
                rounds: Some(rule.round_ends()),
                inputs: None,
            };
            let expected = brute(&plan, 4, 97);
            assert_eq!(plan.chunks(), expected.len() as u64);
            for (k, (cell, round, range)) in expected.iter().enumerate() {
                let k = k as u64;
                assert_eq!(plan.range(k), *range, "chunk {k}, size {chunk_size}");
                assert_eq!(plan.cell_of(k), *cell);
                assert!(plan.round_chunks(*cell, *round).contains(&k));
                assert_eq!(plan.owns(k), cell % 3 == 1);
            }
            let listed: usize = (0..4)
                .map(|c| {
                    (0..rule.round_ends().len())
                        .map(|r| plan.round_chunks(c, r).len())
                        .sum::<usize>()
                })
                .sum();
            assert_eq!(listed, expected.len());
        }
    }
}
