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
    /// Files that could not be read (missing, not a regular file, too
    /// large): the path as written and the error, reported where
    /// validation meets the file.
    failed: Mutex<Vec<(String, DemonstrationError)>>,
    /// Set once every file the manifest names is read: validation then
    /// reads nothing.
    sealed: std::sync::atomic::AtomicBool,
    /// Fits of the recordings, by their exact inputs (at most
    /// [`MAX_FITS_KEPT`]).
    fits: Mutex<std::collections::HashMap<(PathBuf, String), crate::sim::fit::Fit>>,
}

/// Most fits kept per manifest (a sweep whose random axes change a fit's
/// inputs in every session fits each session anew past this).
pub const MAX_FITS_KEPT: usize = 1024;

/// Longest name of a copy under `inputs/`, characters: a file name may
/// have 255 bytes, and the atomic write's temporary adds to it.
const MAX_COPY_NAME_CHARS: usize = 100;

/// `name` cut to at most `most` characters, its extension kept
/// (`a…long….csv` → its first characters and `.csv`).
pub fn shortened(name: &str, most: usize) -> String {
    if name.chars().count() <= most {
        return name.to_string();
    }
    let path = Path::new(name);
    let extension = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .filter(|e| e.chars().count() < most / 2)
        .unwrap_or_default();
    let keep = most - extension.chars().count();
    name.chars().take(keep).collect::<String>() + &extension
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
            failed: Mutex::new(Vec::new()),
            sealed: Default::default(),
            fits: Default::default(),
        }))
    }

    /// The inputs of a command that reads recordings directly (`idmp fit
    /// FILE`): paths as given.
    pub fn direct() -> Self {
        Self(Arc::new(Shared {
            manifest: PathBuf::new(),
            folder: None,
            read: Mutex::new(Vec::new()),
            failed: Mutex::new(Vec::new()),
            sealed: Default::default(),
            fits: Default::default(),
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

    /// The inputs of the manifest `value` at `manifest`
    /// ([`Inputs::for_manifest`]), every file it names read
    /// ([`Inputs::read_all`]).
    pub fn read_for(manifest: &Path, value: &serde_json::Value) -> Self {
        let inputs = Self::for_manifest(manifest);
        inputs.read_all(value);
        inputs
    }

    /// Reads every file the manifest `value` names (an agent's
    /// `demonstration.file` or `replay.file`, and every value of a sweep
    /// axis whose parameter is such a file), once, then seals: validation
    /// reads no file ([`crate::manifest::Recordings`]). A file that cannot
    /// be read or parsed is kept as its error, reported where validation
    /// meets it (naming the field).
    pub fn read_all(&self, value: &serde_json::Value) {
        for file in referenced_files(value) {
            let _ = self.read(Path::new(&file));
        }
        self.0
            .sealed
            .store(true, std::sync::atomic::Ordering::SeqCst);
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
        if let Some(error) = self.failure(&text) {
            return Err(error);
        }
        if self.0.sealed.load(std::sync::atomic::Ordering::SeqCst) {
            return Err(DemonstrationError {
                file: written.to_path_buf(),
                line: None,
                reason: "was not among the files read before validation (a manifest's files are read once, before it is validated); name it in an agent's `demonstration` or `replay`, or among the values of a sweep axis of such a file".into(),
            });
        }
        self.read(written)
    }

    /// The error of reading `written`, when it could not be read.
    fn failure(&self, written: &str) -> Option<DemonstrationError> {
        let failed = self.0.failed.lock().ok()?;
        failed
            .iter()
            .find(|(w, _)| w == written)
            .map(|(_, e)| e.clone())
    }

    /// Reads, hashes and parses `written` (once; a file that cannot be
    /// read is kept as its error).
    fn read(&self, written: &Path) -> Result<Arc<Demonstration>, DemonstrationError> {
        let text = written.display().to_string();
        if let Ok(read) = self.0.read.lock()
            && let Some(entry) = read.iter().find(|e| e.written == text)
        {
            return entry.parsed.clone();
        }
        if let Some(error) = self.failure(&text) {
            return Err(error);
        }
        let (path, checksum, bytes) = match self.read_checked(written) {
            Ok(read) => read,
            Err(error) => {
                if let Ok(mut failed) = self.0.failed.lock() {
                    failed.push((text, error.clone()));
                }
                return Err(error);
            }
        };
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

    /// Resolves, reads and hashes `written`'s bytes, a run folder's copy
    /// checked against its record (no parsing).
    fn read_checked(
        &self,
        written: &Path,
    ) -> Result<(PathBuf, Checksum, Vec<u8>), DemonstrationError> {
        let text = written.display().to_string();
        let (path, recorded, bytes) = self.read_bytes(written)?;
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
        Ok((path, checksum, bytes))
    }

    /// Resolves and reads `written`'s bytes (no parsing).
    fn read_bytes(
        &self,
        written: &Path,
    ) -> Result<(PathBuf, Option<Checksum>, Vec<u8>), DemonstrationError> {
        let text = written.display().to_string();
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
        Ok((path, recorded, bytes))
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
            // Never a hidden name (idmp's temporaries start with a dot),
            // and short enough for a temporary beside it.
            shortened(name.trim_start_matches('.'), MAX_COPY_NAME_CHARS)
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

impl Inputs {
    /// The fit of the recording `written`, kept by its exact inputs (at
    /// most [`MAX_FITS_KEPT`]), so that the cells and sessions of a sweep
    /// that share a fit's inputs share the fit.
    #[allow(clippy::too_many_arguments)]
    pub fn fit(
        &self,
        written: &Path,
        parameters: &crate::sim::Parameters,
        kernels: &crate::sim::Kernels,
        rows: &[crate::sim::Vector3],
        start: crate::sim::Vector3,
        goal: crate::sim::Vector3,
        lambda: f64,
    ) -> Result<crate::sim::fit::Fit, crate::sim::fit::FitError> {
        // Every number the fit uses (Debug of an f64 round-trips exactly).
        let key = (
            written.to_path_buf(),
            format!("{parameters:?} {kernels:?} {start:?} {goal:?} {lambda:?}"),
        );
        if let Ok(fits) = self.0.fits.lock()
            && let Some(fit) = fits.get(&key)
        {
            return Ok(fit.clone());
        }
        let fit =
            crate::sim::fit::fit_demonstration(parameters, kernels, rows, start, goal, lambda)?;
        if let Ok(mut fits) = self.0.fits.lock()
            && fits.len() < MAX_FITS_KEPT
        {
            fits.insert(key, fit.clone());
        }
        Ok(fit)
    }
}

/// The recordings a manifest names: every agent's `demonstration.file`
/// and `replay.file`, and every string value of a sweep axis whose
/// parameter ends in `.file` (grid `values`, random `choice`).
fn referenced_files(value: &serde_json::Value) -> Vec<String> {
    let mut files = Vec::new();
    if let Some(agents) = value.get("agents").and_then(|a| a.as_object()) {
        for agent in agents.values() {
            for key in ["demonstration", "replay"] {
                if let Some(file) = agent
                    .get(key)
                    .and_then(|d| d.get("file"))
                    .and_then(|f| f.as_str())
                {
                    files.push(file.to_string());
                }
            }
        }
    }
    let sweep = value.get("sweep");
    for section in ["grid", "random"] {
        let axes = sweep
            .and_then(|s| s.get(section))
            .and_then(|a| a.as_array())
            .map(Vec::as_slice)
            .unwrap_or_default();
        for axis in axes {
            let names_a_file = axis
                .get("parameter")
                .and_then(|p| p.as_str())
                .is_some_and(|p| p.ends_with(".file"));
            if !names_a_file {
                continue;
            }
            for key in ["values", "choice"] {
                let values = axis
                    .get(key)
                    .and_then(|v| v.as_array())
                    .map(Vec::as_slice)
                    .unwrap_or_default();
                files.extend(values.iter().filter_map(|v| v.as_str()).map(String::from));
            }
        }
    }
    files
}
