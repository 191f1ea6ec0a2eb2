//! The chunk store of a run folder: `plan.json` (what the folder was
//! started for), every committed chunk as its own pair of parquet parts in
//! `parts/` (written to a temporary name, then renamed, so a run killed at
//! any moment keeps every committed chunk), the ledger of commits, resuming
//! a folder, checking shard folders for a merge, and streaming the parts
//! into the final tables in chunk (session) order.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::plan::Plan;
use crate::run::RunError;
use crate::tables::{TableError, read_parquet, write_parquet};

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

/// A run folder's chunks: where they are committed, which are, and what
/// the folder was started for (its `plan.json`).
#[derive(Clone, Debug)]
pub(crate) struct ChunkStore {
    dir: PathBuf,
    plan: FolderPlan,
}

impl ChunkStore {
    /// Opens `out_dir` for `plan` in chunks of `chunk_size` sessions: a new
    /// folder gets `plan.json` and the run files; an existing one must be
    /// resumed (same manifest and shard) or forced (its results removed).
    pub(crate) fn open(
        plan: &Plan,
        out_dir: &Path,
        chunk_size: usize,
        shard: Option<Shard>,
        resume: bool,
        force: bool,
    ) -> Result<Self, RunError> {
        let wanted = FolderPlan {
            manifest_hash: crate::run::manifest_hash(&plan.manifest_text),
            sessions: plan.sessions(),
            chunk_size: chunk_size.max(1) as u64,
            shard,
        };
        let existing = read_folder_plan(out_dir)?;
        let has_results =
            out_dir.join("sessions.parquet").exists() || !committed_chunks(out_dir).is_empty();
        let folder = match existing {
            Some(found) if resume && !force => {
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
                found
            }
            _ if resume && !force && has_results => {
                return Err(RunError::Folder(format!(
                    "{} holds results without a plan.json; choose another --out or pass --force to start over",
                    out_dir.display()
                )));
            }
            Some(_) if !force => return Err(RunError::Exists(out_dir.to_path_buf())),
            None if has_results && !force => return Err(RunError::Exists(out_dir.to_path_buf())),
            _ => {
                if force {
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
                wanted
            }
        };
        Ok(Self {
            dir: out_dir.to_path_buf(),
            plan: folder,
        })
    }

    /// Opens shard folders of the manifest with hash `hash` for a
    /// merge: checks that every folder has a `plan.json` of that manifest,
    /// that they agree on chunk size and session count, and that every
    /// chunk of the plan is committed in exactly one of them.
    pub(crate) fn open_shards(shard_dirs: &[PathBuf], hash: &str) -> Result<Vec<Self>, RunError> {
        let Some(first) = shard_dirs.first() else {
            return Err(RunError::Folder(
                "merge needs at least one shard folder".into(),
            ));
        };
        let mut stores: Vec<Self> = Vec::new();
        let mut owner: BTreeMap<u64, PathBuf> = Default::default();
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
            if let Some(p) = stores.last().map(|s| &s.plan)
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
            stores.push(Self {
                dir: dir.clone(),
                plan: found,
            });
        }
        let folder = &stores.last().expect("at least one folder").plan;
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

    /// The ledger: one JSON line per committed chunk, in commit order.
    pub(crate) fn ledger(&self) -> PathBuf {
        parts_dir(&self.dir).join("ledger.jsonl")
    }

    /// Chunks committed so far.
    pub(crate) fn committed_chunks(&self) -> BTreeSet<u64> {
        committed_chunks(&self.dir)
    }

    /// Commits chunk `chunk`: writes its parts, trials first and sessions
    /// last (the sessions part marks the chunk committed), each by rename,
    /// then appends a line to the ledger.
    pub(crate) fn commit(
        &self,
        chunk: u64,
        sessions: &mut DataFrame,
        trials: &mut DataFrame,
        metadata: &[(String, String)],
    ) -> Result<(), TableError> {
        use std::io::Write;
        let k = chunk;
        let ledger_path = self.ledger();
        let io = |path: &Path| {
            let path = path.display().to_string();
            move |source| TableError::Io { path, source }
        };
        write_atomically(&self.part_path("trials", k), trials, metadata)?;
        write_atomically(&self.part_path("sessions", k), sessions, metadata)?;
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
        Ok(())
    }

    /// Streams the parts of chunks `0..chunks` (each from the first of
    /// `sources` that has it) into `sessions.parquet` and `trials.parquet`
    /// of `out_dir`, in chunk order, handing every sessions part to
    /// `on_sessions` on the way; returns the two files.
    pub(crate) fn merge_parts(
        sources: &[Self],
        chunks: u64,
        out_dir: &Path,
        metadata: &[(String, String)],
        mut on_sessions: impl FnMut(&DataFrame) -> PolarsResult<()>,
    ) -> Result<Vec<PathBuf>, RunError> {
        let locate = |table: &str, k: u64| -> PathBuf {
            sources
                .iter()
                .map(|s| s.part_path(table, k))
                .find(|p| p.exists())
                .unwrap_or_else(|| sources[0].part_path(table, k))
        };
        let mut files = Vec::new();
        for table in ["sessions", "trials"] {
            let path = out_dir.join(format!("{table}.parquet"));
            let temporary = out_dir.join(format!(".tmp-{table}.parquet"));
            let polars_error = |source| TableError::Polars {
                path: path.display().to_string(),
                source,
            };
            let mut writer: Option<BatchedWriter<std::fs::File>> = None;
            for k in 0..chunks {
                let frame = read_parquet(&locate(table, k))?;
                if table == "sessions" {
                    on_sessions(&frame).map_err(polars_error)?;
                }
                if writer.is_none() {
                    let file =
                        std::fs::File::create(&temporary).map_err(|source| TableError::Io {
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
        Ok(files)
    }

    /// After assembly: keeps the ledger (which chunk was committed when)
    /// next to the tables and drops the parts.
    pub(crate) fn drop_parts(&self) {
        let _ = std::fs::rename(self.ledger(), self.dir.join("ledger.jsonl"));
        let _ = std::fs::remove_dir_all(parts_dir(&self.dir));
    }
}
