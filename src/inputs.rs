//! The files a manifest refers to (demonstration and replay recordings)
//! are part of a run's identity. Each is read once (a regular file, at
//! most [`crate::folder::MAX_RECORDING_BYTES`]), hashed with BLAKE3 and
//! parsed; a run folder records every one (`inputs` in `run.json` and
//! `plan.json`: the path as written, the copy, length and hash) and keeps
//! a copy of its bytes under `inputs/`. A manifest that is a run folder's
//! own `manifest.json` resolves its files to those copies (checked against
//! the record), so the folder re-runs, resumes, merges and re-runs
//! `--session N` without the originals.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::demonstration::{Demonstration, DemonstrationError, parse_demonstration};
use crate::folder::Checksum;

pub use crate::run_folder::{INPUTS_DIR, InputRecord};

/// A file read for a manifest.
struct Entry {
    written: String,
    checksum: Checksum,
    bytes: Arc<[u8]>,
    parsed: Result<Arc<Demonstration>, DemonstrationError>,
}

struct Shared {
    manifest: PathBuf,
    /// The run folder whose `manifest.json` this is, and its record.
    folder: Option<(PathBuf, Vec<InputRecord>)>,
    read: Mutex<Vec<Entry>>,
}

/// The input files of one manifest: resolved, read once, hashed, parsed.
/// Cloning shares them.
#[derive(Clone)]
pub struct Inputs(Arc<Shared>);

impl std::fmt::Debug for Inputs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Inputs")
            .field("manifest", &self.0.manifest)
            .field("records", &self.records())
            .finish()
    }
}

impl PartialEq for Inputs {
    fn eq(&self, other: &Self) -> bool {
        self.records() == other.records()
    }
}

impl Default for Inputs {
    fn default() -> Self {
        Self::direct()
    }
}

/// The `inputs` record in the `run.json` beside `manifest`, when
/// `manifest` is a run folder's own `manifest.json`.
fn folder_record(manifest: &Path) -> Option<(PathBuf, Vec<InputRecord>)> {
    if manifest.file_name()? != "manifest.json" {
        return None;
    }
    let dir = match manifest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let bytes = crate::folder::read_bytes(&dir.join("run.json")).ok()?;
    let info: serde_json::Value = serde_json::from_slice(&bytes).ok()?;
    let inputs = info.get("inputs")?.clone();
    Some((dir, serde_json::from_value(inputs).ok()?))
}

impl Inputs {
    /// The inputs of the manifest at `manifest`: relative paths resolve
    /// against its folder, or, for a run folder's own `manifest.json`
    /// whose `run.json` records its inputs, to the folder's copies.
    pub fn for_manifest(manifest: &Path) -> Self {
        Self(Arc::new(Shared {
            manifest: manifest.to_path_buf(),
            folder: folder_record(manifest),
            read: Mutex::new(Vec::new()),
        }))
    }

    /// The inputs of a command that reads recordings directly (`idmp fit
    /// FILE`): paths as given.
    pub fn direct() -> Self {
        Self(Arc::new(Shared {
            manifest: PathBuf::new(),
            folder: None,
            read: Mutex::new(Vec::new()),
        }))
    }

    /// True when files resolve to a run folder's copies.
    pub fn from_folder(&self) -> Option<&Path> {
        self.0.folder.as_ref().map(|(d, _)| d.as_path())
    }

    /// Where the manifest's reference `written` is read from.
    fn source(&self, written: &Path) -> Result<(PathBuf, Option<Checksum>), DemonstrationError> {
        let text = written.display().to_string();
        if let Some((dir, record)) = &self.0.folder {
            let entry = record.iter().find(|r| r.file == text).ok_or_else(|| {
                DemonstrationError {
                    file: written.to_path_buf(),
                    line: None,
                    reason: format!(
                        "{} records no copy of this file (its inputs are {}); run the original manifest instead",
                        dir.join("run.json").display(),
                        if record.is_empty() {
                            "none".to_string()
                        } else {
                            record.iter().map(|r| r.file.clone()).collect::<Vec<_>>().join(", ")
                        }
                    ),
                }
            })?;
            return Ok((dir.join(&entry.copy), Some(entry.checksum())));
        }
        let path = match self.0.manifest.parent() {
            Some(folder) if written.is_relative() => folder.join(written),
            _ => written.to_path_buf(),
        };
        Ok((path, None))
    }

    /// The recording the manifest names `written` (a demonstration or
    /// replay file), read, hashed and parsed once.
    pub fn recording(&self, written: &Path) -> Result<Arc<Demonstration>, DemonstrationError> {
        let text = written.display().to_string();
        if let Ok(read) = self.0.read.lock()
            && let Some(entry) = read.iter().find(|e| e.written == text)
        {
            return entry.parsed.clone();
        }
        let (path, recorded) = self.source(written)?;
        let bytes = match &recorded {
            // A run folder's copy: never through a link, checked against
            // the record.
            Some(_) => crate::folder::read_bytes(&path).map_err(|e| DemonstrationError {
                file: path.clone(),
                line: None,
                reason: format!(
                    "cannot read the run folder's copy of {text}: {e}; {}",
                    crate::folder::advice(&e)
                ),
            })?,
            None => crate::demonstration::read_recording_bytes(&path)?,
        };
        let checksum = Checksum::of(&bytes);
        if let Some(wanted) = recorded
            && wanted != checksum
        {
            return Err(DemonstrationError {
                file: path,
                line: None,
                reason: format!(
                    "this copy of {text} changed since idmp recorded it (recorded BLAKE3 {}, {} bytes; now {}, {} bytes); restore the copy, or run the original manifest into a new --out",
                    wanted.blake3, wanted.bytes, checksum.blake3, checksum.bytes
                ),
            });
        }
        let parsed = parse_demonstration(&path, &bytes).map(Arc::new);
        if let Ok(mut read) = self.0.read.lock()
            && !read.iter().any(|e| e.written == text)
        {
            read.push(Entry {
                written: text,
                checksum,
                bytes: bytes.into(),
                parsed: parsed.clone(),
            });
        }
        parsed
    }

    /// Every file read so far, sorted by the path as written, with the
    /// name of its copy: `inputs/<file name>`, or `inputs/<k>-<file name>`
    /// where two share a file name.
    pub fn records(&self) -> Vec<InputRecord> {
        let Ok(read) = self.0.read.lock() else {
            return Vec::new();
        };
        let mut entries: Vec<&Entry> = read.iter().collect();
        entries.sort_by(|a, b| a.written.cmp(&b.written));
        let base = |e: &Entry| {
            let name = Path::new(&e.written)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "input".into());
            // Never a hidden name (idmp's temporaries start with a dot).
            name.trim_start_matches('.').to_string()
        };
        let names: Vec<String> = entries.iter().map(|e| base(e)).collect();
        entries
            .iter()
            .enumerate()
            .map(|(k, e)| {
                let name = &names[k];
                let unique = names.iter().filter(|n| *n == name).count() == 1;
                let copy = if unique && !name.is_empty() {
                    format!("{INPUTS_DIR}/{name}")
                } else {
                    format!("{INPUTS_DIR}/{k}-{name}")
                };
                InputRecord {
                    file: e.written.clone(),
                    copy,
                    bytes: e.checksum.bytes,
                    blake3: e.checksum.blake3.clone(),
                }
            })
            .collect()
    }

    /// Writes a copy of every input into `dir/inputs/` (each atomically),
    /// and returns the copies written.
    pub fn write_copies(&self, dir: &Path) -> std::io::Result<Vec<PathBuf>> {
        let records = self.records();
        if records.is_empty() {
            return Ok(Vec::new());
        }
        crate::folder::create_subfolder(&dir.join(INPUTS_DIR))?;
        let read = self
            .0
            .read
            .lock()
            .map_err(|_| std::io::Error::other("inputs poisoned"))?;
        let mut written = Vec::new();
        for record in &records {
            let Some(entry) = read.iter().find(|e| e.written == record.file) else {
                continue;
            };
            let path = dir.join(&record.copy);
            crate::folder::write_bytes_atomic(&path, &entry.bytes)?;
            written.push(path);
        }
        Ok(written)
    }
}

/// The first difference between the inputs `found` recorded (by a folder)
/// and `now`, as "file: recorded X (n bytes), now Y (m bytes)".
pub fn first_change(found: &[InputRecord], now: &[InputRecord]) -> Option<String> {
    for record in now {
        match found.iter().find(|f| f.file == record.file) {
            Some(f) if f.checksum() == record.checksum() => {}
            Some(f) => {
                return Some(format!(
                    "{} was recorded with BLAKE3 {} ({} bytes) and is now {} ({} bytes)",
                    record.file, f.blake3, f.bytes, record.blake3, record.bytes
                ));
            }
            None => {
                return Some(format!(
                    "{} (BLAKE3 {}) is not among the inputs the folder recorded",
                    record.file, record.blake3
                ));
            }
        }
    }
    found
        .iter()
        .find(|f| !now.iter().any(|r| r.file == f.file))
        .map(|f| {
            format!(
                "{} (BLAKE3 {}) was recorded but this manifest no longer reads it",
                f.file, f.blake3
            )
        })
}
