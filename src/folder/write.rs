//! Writes: atomic (a temporary file renamed into place), through the
//! folder's handle, never through a link.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::TEMPORARY_PREFIX;
use super::checksum::Checksum;
use super::fault::{Stage, fault};
use super::handle::{Parent, c_name, cvt, open_dir_at};

/// Opens `path` for appending (created if missing), never through a link.
pub fn open_append(path: &Path) -> std::io::Result<File> {
    fault(Stage::Write, path)?;
    let parent = Parent::of(path)?;
    let file = parent.open(
        &parent.name,
        libc::O_WRONLY | libc::O_APPEND | libc::O_CREAT,
    )?;
    if std::os::unix::fs::MetadataExt::nlink(&file.metadata()?) > 1 {
        return Err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            "has other hard links, so appending would change another file",
        ));
    }
    Ok(file)
}

/// Removes the file `path` (a link is removed itself), through its
/// folder's handle; a missing file is not an error.
pub fn remove_file(path: &Path) -> std::io::Result<()> {
    let parent = match Parent::of(path) {
        Ok(parent) => parent,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    // SAFETY: valid fd and NUL-terminated name.
    match cvt(unsafe { libc::unlinkat(parent.raw(), parent.name.as_ptr(), 0) }) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// Creates the folder `path` if missing (in a folder that is not a link)
/// and refuses anything but a real folder there.
pub fn create_subfolder(path: &Path) -> std::io::Result<()> {
    let parent = Parent::of(path)?;
    // SAFETY: valid fd and NUL-terminated name.
    match cvt(unsafe { libc::mkdirat(parent.raw(), parent.name.as_ptr(), 0o755) }) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            open_dir_at(parent.raw(), &parent.name).map(|_| ())
        }
        Err(e) => Err(e),
    }
}

/// `dir` created if missing and resolved to its real path once, so that
/// every later operation in it can refuse links (a link given as `--out`
/// is the user's choice and followed here, once).
pub fn resolve_folder(dir: &Path) -> std::io::Result<PathBuf> {
    create_folder(dir)?;
    std::fs::canonicalize(dir)
}

/// A writer that hashes what passes through it.
pub struct HashingWriter<W: Write> {
    inner: W,
    hasher: blake3::Hasher,
    bytes: u64,
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(data)?;
        self.hasher.update(&data[..n]);
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

static TEMPORARY_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written atomically: a new temporary file beside `path`
/// (created exclusively through the folder's handle), which
/// [`AtomicFile::commit`] syncs and renames into place in that same
/// folder, which is then synced. Dropped without a commit, the temporary
/// file is removed and `path` is as before.
pub struct AtomicFile {
    parent: Parent,
    temporary: std::ffi::CString,
    path: PathBuf,
    writer: Option<HashingWriter<std::io::BufWriter<File>>>,
}

impl AtomicFile {
    /// Starts writing `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        fault(Stage::Write, path)?;
        let parent = Parent::of(path)?;
        let name = parent.name.to_string_lossy().into_owned();
        let (temporary, file) = loop {
            let n = TEMPORARY_COUNTER.fetch_add(1, Ordering::Relaxed);
            let temporary = c_name(std::ffi::OsStr::new(&format!(
                "{TEMPORARY_PREFIX}{name}.{}.{n}",
                std::process::id()
            )))?;
            match parent.open(&temporary, libc::O_WRONLY | libc::O_CREAT | libc::O_EXCL) {
                Ok(file) => break (temporary, file),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1_000_000 => {
                    continue;
                }
                Err(e) => return Err(e),
            }
        };
        Ok(Self {
            parent,
            temporary,
            path: path.to_path_buf(),
            writer: Some(HashingWriter {
                inner: std::io::BufWriter::new(file),
                hasher: blake3::Hasher::new(),
                bytes: 0,
            }),
        })
    }

    /// Where the bytes go (hashed on the way).
    pub fn writer(&mut self) -> &mut HashingWriter<std::io::BufWriter<File>> {
        self.writer
            .as_mut()
            .expect("an uncommitted file has its writer")
    }

    /// Syncs the file, renames it into place and syncs the folder; returns
    /// the checksum of what was written.
    pub fn commit(mut self) -> std::io::Result<Checksum> {
        let mut writer = self.writer.take().expect("committed once");
        let renamed = (|| {
            writer.flush()?;
            let checksum = Checksum {
                bytes: writer.bytes,
                blake3: writer.hasher.finalize().to_hex().to_string(),
            };
            let file = writer.inner.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            drop(file);
            fault(Stage::Rename, &self.path)?;
            // SAFETY: valid fds and NUL-terminated names.
            cvt(unsafe {
                libc::renameat(
                    self.parent.raw(),
                    self.temporary.as_ptr(),
                    self.parent.raw(),
                    self.parent.name.as_ptr(),
                )
            })?;
            Ok(checksum)
        })();
        match renamed {
            Ok(checksum) => {
                // Renamed: nothing left to remove.
                self.temporary = std::ffi::CString::default();
                self.parent.sync()?;
                fault(Stage::Written, &self.path)?;
                Ok(checksum)
            }
            Err(e) => Err(e),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.temporary.as_bytes().is_empty() {
            self.writer = None;
            // SAFETY: valid fd and NUL-terminated name.
            unsafe { libc::unlinkat(self.parent.raw(), self.temporary.as_ptr(), 0) };
        }
    }
}

/// Writes `path` atomically ([`AtomicFile`]): `write` fills the new file;
/// returns the checksum of what was written. On error the temporary file
/// is removed and `path` is as before.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut HashingWriter<std::io::BufWriter<File>>) -> std::io::Result<()>,
) -> std::io::Result<Checksum> {
    let mut file = AtomicFile::create(path)?;
    write(file.writer())?;
    file.commit()
}

/// Writes `data` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, data: &[u8]) -> std::io::Result<Checksum> {
    write_atomic(path, |w| w.write_all(data))
}

/// Creates `dir` (and its parents) as a folder, with a clear error if it
/// is a file.
pub fn create_folder(dir: &Path) -> std::io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(dir)
        && !meta.is_dir()
        && !std::fs::metadata(dir).is_ok_and(|m| m.is_dir())
    {
        return Err(std::io::Error::new(
            std::io::ErrorKind::NotADirectory,
            "is an existing file, not a folder (choose a folder path for --out; it is created if missing)",
        ));
    }
    fault(Stage::Write, dir)?;
    std::fs::create_dir_all(dir)
}
