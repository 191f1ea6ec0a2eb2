//! The ledger of a sweep folder: one line per commit with its parts'
//! lengths and hashes; only chunks whose parts match their line (and hold
//! the sessions of their chunks, written for this manifest) count as
//! committed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::error::StoreError;
use super::geometry::FolderPlan;
use crate::folder::{Checksum, read_bytes};
use crate::run_folder::{LEDGER, PARTS_DIR};
use crate::tables::columns;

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
pub(super) fn distinct_entries(committed: &BTreeMap<u64, LedgerEntry>) -> Vec<&LedgerEntry> {
    let mut entries: Vec<&LedgerEntry> = committed
        .iter()
        .filter(|(k, e)| **k == e.chunk)
        .map(|(_, e)| e)
        .collect();
    entries.sort_by(|a, b| (&a.committed_utc, a.chunk).cmp(&(&b.committed_utc, b.chunk)));
    entries
}

/// The ledger text of `entries`.
pub(super) fn ledger_text(entries: &[&LedgerEntry]) -> String {
    entries
        .iter()
        .map(|e| serde_json::to_string(e).unwrap_or_default() + "\n")
        .collect()
}

/// Where chunk `chunk`'s part of `table` is in `out_dir`.
pub(super) fn part_path(out_dir: &Path, table: &str, chunk: u64) -> PathBuf {
    out_dir
        .join(PARTS_DIR)
        .join(crate::run_folder::part_name(table, chunk))
}

/// Where the ledger of `out_dir` is while the sweep runs.
pub(super) fn ledger_path(out_dir: &Path) -> PathBuf {
    out_dir.join(PARTS_DIR).join(LEDGER)
}

/// Reads the ledger lines that parse (a line cut by a kill does not).
pub(super) fn read_ledger(out_dir: &Path) -> Vec<LedgerEntry> {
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
pub(super) fn session_range_fits(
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
pub(super) fn verified_chunks(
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
pub(super) fn check_chunk_size(out_dir: &Path, found: &FolderPlan) -> Result<(), StoreError> {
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
            return Err(StoreError::ChunkSizeEdited {
                path: out_dir.join("plan.json"),
                chunk_size: found.chunk_size,
                chunk: entry.chunk,
                first: entry.first_session,
                end: entry.first_session.saturating_add(entry.sessions),
            });
        }
    }
    Ok(())
}
