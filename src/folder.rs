//! A run folder as one writer sees it: the folder lock, atomic writes,
//! reads that never follow a symbolic link, checksums, and which files are
//! the tool's own.
//!
//! - **One writer.** [`FolderLock::acquire`] takes an exclusive advisory
//!   lock (`flock(2)`) on `.idmp.lock` before anything in the folder is read
//!   or written, and holds it until dropped. The lock file also holds an
//!   owner record (PID, host, start time, a token); [`FolderLock::check`]
//!   re-reads it before every commit, a second guard on file systems whose
//!   locks cannot be trusted (see docs/storage.md).
//! - **Atomic writes.** [`write_atomic`] writes to a new temporary file
//!   created exclusively (`O_CREAT | O_EXCL | O_NOFOLLOW`: never an existing
//!   path, never through a link), syncs it, renames it into place and syncs
//!   the folder. A kill at any moment leaves either the old file or the new
//!   one, and at worst a `.tmp-*` file that the next run removes.
//! - **No links followed.** [`open_read`] opens with `O_NOFOLLOW`, and
//!   [`Inventory`] counts a symbolic link as foreign whatever its name.
//! - **Regular files only, bounded.** [`open_read`] and [`open_user_file`]
//!   open non-blocking and refuse anything but a regular file (a FIFO, a
//!   device, a /proc file: [`BadFile`]); [`read_bytes`] and
//!   [`read_user_file`] read at most a limit.
//! - **Own files only.** [`Inventory::scan`] splits a folder into files the
//!   tool wrote (by the folder's record, [`Record`]: `run.json`'s `files`;
//!   regular files only) and everything else; only the former are ever
//!   removed.

use std::fs::File;
use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The lock file of a run folder.
pub const LOCK_FILE: &str = ".idmp.lock";
/// The folder of committed chunk parts.
pub const PARTS_DIR: &str = "parts";
/// Prefix of temporary files.
pub const TEMPORARY_PREFIX: &str = ".tmp-";

/// Files the tool writes at the top of a run folder.
pub const OWN_FILES: &[&str] = &[
    "sessions.parquet",
    "trials.parquet",
    "summary.parquet",
    "survival.parquet",
    "obstacles.parquet",
    "traces.parquet",
    "weights.parquet",
    "fits.parquet",
    "demonstrations.parquet",
    "manifest.json",
    "run.json",
    "plan.json",
    "ledger.jsonl",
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
    LOCK_FILE,
];

/// Length and BLAKE3 hash of a file's bytes.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Checksum {
    /// Length in bytes.
    pub bytes: u64,
    /// BLAKE3 hash, hex.
    pub blake3: String,
}

impl Checksum {
    /// The checksum of `data`.
    pub fn of(data: &[u8]) -> Self {
        Self {
            bytes: data.len() as u64,
            blake3: blake3::hash(data).to_hex().to_string(),
        }
    }

    /// The checksum of the file at `path` (not followed if a link).
    pub fn of_file(path: &Path) -> std::io::Result<Self> {
        let mut file = open_read(path)?;
        let mut hasher = blake3::Hasher::new();
        let bytes = std::io::copy(&mut file, &mut hasher)?;
        Ok(Self {
            bytes,
            blake3: hasher.finalize().to_hex().to_string(),
        })
    }
}

/// What to do about an I/O error, for the end of an error message.
pub fn advice(error: &std::io::Error) -> &'static str {
    use std::io::ErrorKind as K;
    if is_bad_file(error) {
        return "remove it or replace it with the regular file idmp expects there (a copy, not a pipe, device or link), or choose another path";
    }
    match error.kind() {
        K::StorageFull | K::QuotaExceeded => {
            "the disk is full: free space, then finish with --resume (a sweep keeps its committed chunks; a single run or a merge is rerun with --force)"
        }
        K::ReadOnlyFilesystem => "the file system is read-only: choose an --out on a writable disk",
        K::PermissionDenied => {
            "no permission: check the folder's owner and mode, or choose another --out"
        }
        K::NotADirectory => "a part of the path is a file, not a folder: choose another --out",
        K::AlreadyExists => "it is in the way: move it, or choose another --out",
        _ if error.raw_os_error() == Some(libc::ELOOP) => {
            "it is a symbolic link, which idmp never follows inside a run folder: remove the link"
        }
        _ => "check the path, then rerun the same command",
    }
}

/// The folder holding `path` (its parent, `.` for a bare name), opened
/// as a directory handle without following a link at its last component.
/// Every file operation of a run folder goes through such a handle
/// (`openat`, `renameat`, `unlinkat`), so a folder swapped for a link
/// while a run goes on is refused, never written through.
struct Parent {
    fd: std::os::fd::OwnedFd,
    name: std::ffi::CString,
}

fn c_name(name: &std::ffi::OsStr) -> std::io::Result<std::ffi::CString> {
    use std::os::unix::ffi::OsStrExt;
    std::ffi::CString::new(name.as_bytes())
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidInput, "a NUL in the name"))
}

fn cvt(result: libc::c_int) -> std::io::Result<libc::c_int> {
    if result < 0 {
        Err(std::io::Error::last_os_error())
    } else {
        Ok(result)
    }
}

/// Opens the directory `dir` without following a link at its end.
fn open_dir(dir: &Path) -> std::io::Result<std::os::fd::OwnedFd> {
    use std::os::fd::FromRawFd;
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let c = c_name(dir.as_os_str())?;
    // SAFETY: `c` is a valid NUL-terminated path; the fd returned is owned.
    let fd = cvt(unsafe {
        libc::open(
            c.as_ptr(),
            libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC,
        )
    })?;
    // SAFETY: `fd` was just opened and is owned by nothing else.
    Ok(unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) })
}

/// Run folders locked by this process, each with a handle opened when it
/// was locked: paths inside one are resolved from that handle, component
/// by component with `O_NOFOLLOW`, so a folder swapped for a link later
/// (the run folder itself or `parts/`) is never followed.
static ANCHORS: std::sync::Mutex<Vec<(PathBuf, std::sync::Arc<std::os::fd::OwnedFd>)>> =
    std::sync::Mutex::new(Vec::new());

fn anchor(dir: &Path, fd: std::os::fd::OwnedFd) {
    if let Ok(mut anchors) = ANCHORS.lock() {
        anchors.push((dir.to_path_buf(), std::sync::Arc::new(fd)));
    }
}

fn unanchor(dir: &Path) {
    if let Ok(mut anchors) = ANCHORS.lock()
        && let Some(i) = anchors.iter().rposition(|(d, _)| d == dir)
    {
        anchors.remove(i);
    }
}

/// `openat(parent, name)` of a directory, never following a link.
fn open_dir_at(
    parent: libc::c_int,
    name: &std::ffi::CStr,
) -> std::io::Result<std::os::fd::OwnedFd> {
    use std::os::fd::FromRawFd;
    // SAFETY: valid fd and NUL-terminated name; the fd returned is owned.
    let fd = cvt(unsafe {
        libc::openat(
            parent,
            name.as_ptr(),
            libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC,
        )
    })?;
    // SAFETY: `fd` was just opened and is owned by nothing else.
    Ok(unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) })
}

/// The folder `dir` as a handle: from the anchor of the locked run folder
/// that contains it if there is one, else by path (last component not
/// followed).
fn folder_handle(dir: &Path) -> std::io::Result<std::os::fd::OwnedFd> {
    use std::os::fd::AsRawFd;
    let found = ANCHORS.lock().ok().and_then(|anchors| {
        anchors
            .iter()
            .rev()
            .filter_map(|(root, fd)| {
                dir.strip_prefix(root)
                    .ok()
                    .map(|rest| (rest.to_path_buf(), fd.clone()))
            })
            .next()
    });
    let Some((rest, root)) = found else {
        return open_dir(dir);
    };
    let mut current = root.try_clone()?;
    for component in rest.components() {
        let std::path::Component::Normal(name) = component else {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a plain path inside the run folder",
            ));
        };
        current = open_dir_at(current.as_raw_fd(), &c_name(name)?)?;
    }
    Ok(current)
}

impl Parent {
    fn of(path: &Path) -> std::io::Result<Self> {
        let name = path
            .file_name()
            .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        Ok(Self {
            fd: folder_handle(dir)?,
            name: c_name(name)?,
        })
    }

    fn raw(&self) -> libc::c_int {
        use std::os::fd::AsRawFd;
        self.fd.as_raw_fd()
    }

    /// `openat` of `name` in this folder, never following a link.
    fn open(&self, name: &std::ffi::CStr, flags: libc::c_int) -> std::io::Result<File> {
        use std::os::fd::FromRawFd;
        // SAFETY: valid fd and NUL-terminated name; the fd returned is owned.
        let fd = cvt(unsafe {
            libc::openat(
                self.raw(),
                name.as_ptr(),
                flags | libc::O_NOFOLLOW | libc::O_CLOEXEC,
                0o644 as libc::c_uint,
            )
        })?;
        // SAFETY: `fd` was just opened and is owned by nothing else.
        Ok(unsafe { File::from_raw_fd(fd) })
    }

    /// Refuses an existing entry `name` of this folder that is not a
    /// regular file (a link is left to `O_NOFOLLOW`), without opening it.
    fn require_regular_entry(&self) -> std::io::Result<()> {
        // SAFETY: a valid fd, a NUL-terminated name and a zeroed stat buffer.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        let found = unsafe {
            libc::fstatat(
                self.raw(),
                self.name.as_ptr(),
                &mut st,
                libc::AT_SYMLINK_NOFOLLOW,
            )
        };
        if found != 0 {
            return Ok(()); // Missing: the open says so.
        }
        let kind = match st.st_mode & libc::S_IFMT {
            libc::S_IFREG | libc::S_IFLNK => return Ok(()),
            libc::S_IFIFO => "a FIFO (named pipe)",
            libc::S_IFCHR => "a character device",
            libc::S_IFBLK => "a block device",
            libc::S_IFSOCK => "a socket",
            libc::S_IFDIR => "a folder",
            _ => "not a regular file",
        };
        Err(bad_file(format!(
            "is {kind}, not a regular file (idmp reads regular files only)"
        )))
    }

    fn sync(&self) -> std::io::Result<()> {
        // SAFETY: a valid fd.
        cvt(unsafe { libc::fsync(self.raw()) }).map(|_| ())
    }
}

/// Opens `path` for reading, never following a link at its end or at its
/// folder's.
pub fn open_read(path: &Path) -> std::io::Result<File> {
    fault(Stage::Read, path)?;
    let parent = Parent::of(path)?;
    // Checked before the open (a device is never opened), then opened
    // non-blocking (a FIFO swapped in meanwhile cannot hang the open), then
    // checked again on the handle.
    parent.require_regular_entry()?;
    let file = parent.open(&parent.name, libc::O_RDONLY | libc::O_NONBLOCK)?;
    require_regular(&file)?;
    Ok(file)
}

/// Largest manifest idmp reads, bytes.
pub const MAX_MANIFEST_BYTES: u64 = 64 << 20;
/// Largest recording (demonstration or replay file) idmp reads, bytes.
pub const MAX_RECORDING_BYTES: u64 = 256 << 20;
/// Largest record of a run folder (run.json, plan.json, a ledger) read
/// whole, bytes.
pub const MAX_RECORD_BYTES: u64 = 1 << 30;

/// A path that is not a regular file, or too large to read: what it is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BadFile(pub String);

fn bad_file(reason: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, BadFile(reason))
}

/// True when `error` is a [`BadFile`] (not a regular file, too large).
pub fn is_bad_file(error: &std::io::Error) -> bool {
    error.get_ref().is_some_and(|e| e.is::<BadFile>())
}

/// What kind of file `meta` describes, for messages ("a FIFO").
pub fn kind_name(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Refuses an open `file` that is not a regular file, or that lives on
/// /proc or /sys (whose sizes are not their contents).
fn require_regular(file: &File) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(bad_file(format!(
            "is {}, not a regular file (idmp reads regular files only)",
            kind_name(&meta)
        )));
    }
    // SAFETY: a valid fd and a zeroed statfs buffer of the right size.
    let mut fs: libc::statfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstatfs(file.as_raw_fd(), &mut fs) } == 0 {
        const PROC_SUPER_MAGIC: i64 = 0x9fa0;
        const SYSFS_MAGIC: i64 = 0x6265_6572;
        let kind = fs.f_type as i64;
        if kind == PROC_SUPER_MAGIC || kind == SYSFS_MAGIC {
            return Err(bad_file(
                "is a file of /proc or /sys, not a regular file on disk (idmp reads regular files only)"
                    .into(),
            ));
        }
    }
    Ok(())
}

/// Opens `path` (a file the user names: a link is followed, as the user's
/// choice) for reading only if it is a regular file: checked before the
/// open (so a FIFO or device is never opened), opened non-blocking (so one
/// swapped in meanwhile cannot block), and checked again on the handle.
pub fn open_user_file(path: &Path) -> std::io::Result<File> {
    fault(Stage::Read, path)?;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(bad_file(format!(
            "is {}, not a regular file (idmp reads regular files only)",
            kind_name(&meta)
        )));
    }
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path)?;
    require_regular(&file)?;
    Ok(file)
}

/// Reads all of `file`, refusing more than `limit` bytes (`what` names
/// the limit in the message).
fn read_limited(mut file: File, limit: u64, what: &str) -> std::io::Result<Vec<u8>> {
    let size = file.metadata()?.len();
    if size > limit {
        return Err(bad_file(format!(
            "is {size} bytes, more than the {limit} bytes idmp reads as {what}"
        )));
    }
    let mut bytes = Vec::with_capacity(size as usize);
    (&mut file).take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(bad_file(format!(
            "grew past the {limit} bytes idmp reads as {what} while it was read"
        )));
    }
    Ok(bytes)
}

/// Reads a file the user names ([`open_user_file`]), at most `limit`
/// bytes (`what`: "a manifest", "a recording").
pub fn read_user_file(path: &Path, limit: u64, what: &str) -> std::io::Result<Vec<u8>> {
    read_limited(open_user_file(path)?, limit, what)
}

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

/// Reads all of `path` (not followed if a link; a regular file of at most
/// [`MAX_RECORD_BYTES`]).
pub fn read_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    read_limited(open_read(path)?, MAX_RECORD_BYTES, "a file of a run folder")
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

/// True for the tool's own temporary names: `.tmp-<own name>.<pid>.<n>`.
pub fn is_own_temporary(name: &str) -> bool {
    let Some(rest) = name.strip_prefix(TEMPORARY_PREFIX) else {
        return false;
    };
    let mut pieces = rest.rsplitn(3, '.');
    let (Some(n), Some(pid), Some(base)) = (pieces.next(), pieces.next(), pieces.next()) else {
        return false;
    };
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
    digits(n)
        && digits(pid)
        && (OWN_FILES.contains(&base) || is_part_name(base) || base == "ledger.jsonl")
}

/// Writes `path` atomically: `write` fills a new temporary file beside it
/// (created exclusively through the folder's handle), which is synced and
/// renamed into place in that same folder, which is then synced; returns
/// the checksum of what was written. On error the temporary file is
/// removed and `path` is as before.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut HashingWriter<std::io::BufWriter<File>>) -> std::io::Result<()>,
) -> std::io::Result<Checksum> {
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
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1_000_000 => continue,
            Err(e) => return Err(e),
        }
    };
    let result = (|| {
        let mut writer = HashingWriter {
            inner: std::io::BufWriter::new(file),
            hasher: blake3::Hasher::new(),
            bytes: 0,
        };
        write(&mut writer)?;
        writer.flush()?;
        let checksum = Checksum {
            bytes: writer.bytes,
            blake3: writer.hasher.finalize().to_hex().to_string(),
        };
        let file = writer.inner.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        fault(Stage::Rename, path)?;
        // SAFETY: valid fds and NUL-terminated names.
        cvt(unsafe {
            libc::renameat(
                parent.raw(),
                temporary.as_ptr(),
                parent.raw(),
                parent.name.as_ptr(),
            )
        })?;
        Ok(checksum)
    })();
    match result {
        Ok(checksum) => {
            parent.sync()?;
            fault(Stage::Written, path)?;
            Ok(checksum)
        }
        Err(e) => {
            // SAFETY: valid fd and NUL-terminated name.
            unsafe { libc::unlinkat(parent.raw(), temporary.as_ptr(), 0) };
            Err(e)
        }
    }
}

/// Writes `data` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, data: &[u8]) -> std::io::Result<Checksum> {
    write_atomic(path, |w| w.write_all(data))
}

/// The io::Error inside a polars error, kind kept (so the advice fits).
pub fn polars_io_error(error: polars::prelude::PolarsError) -> std::io::Error {
    match error {
        polars::prelude::PolarsError::IO { error, msg } => {
            let message = match msg {
                Some(m) => format!("{error} ({m})"),
                None => error.to_string(),
            };
            std::io::Error::new(error.kind(), message)
        }
        other => std::io::Error::other(other.to_string()),
    }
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

/// Who holds a run folder's lock, as written in the lock file.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Owner {
    /// Process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// When the lock was taken, UTC.
    pub since_utc: String,
    /// Unique per acquisition.
    pub token: String,
}

impl std::fmt::Display for Owner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PID {} on host {} since {}",
            self.pid, self.host, self.since_utc
        )
    }
}

fn host_name() -> String {
    let mut buffer = [0u8; 256];
    // SAFETY: the buffer is valid for its length; gethostname NUL-terminates
    // within it or truncates.
    let ok = unsafe { libc::gethostname(buffer.as_mut_ptr().cast(), buffer.len()) } == 0;
    let end = buffer.iter().position(|&b| b == 0).unwrap_or(buffer.len());
    if ok && end > 0 {
        String::from_utf8_lossy(&buffer[..end]).into_owned()
    } else {
        "unknown".into()
    }
}

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error(
        "{dir} is in use by another idmp process ({holder}); wait for it to finish or stop it, or choose another --out"
    )]
    Busy {
        /// The folder.
        dir: PathBuf,
        /// Its holder, as its lock file says.
        holder: String,
    },
    /// The lock file could not be opened or written.
    #[error("{path}: {source}; {}", advice(.source))]
    Io {
        /// The lock file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The owner record changed under us: the lock is not respected here.
    #[error(
        "{dir}: another process took over this folder ({holder}) although this one holds its lock; the file system does not honour advisory locks (see docs/storage.md): run one writer per folder"
    )]
    TakenOver {
        /// The folder.
        dir: PathBuf,
        /// Who the lock file now names.
        holder: String,
    },
}

/// The exclusive lock on a run folder, held until dropped.
#[derive(Debug)]
pub struct FolderLock {
    dir: PathBuf,
    file: File,
    owner: Owner,
}

impl FolderLock {
    /// Creates `dir` if needed and locks it, at once or not at all.
    pub fn acquire(dir: &Path) -> Result<Self, LockError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| LockError::Io { path, source }
        };
        create_folder(dir).map_err(io(dir))?;
        let path = dir.join(LOCK_FILE);
        // Anything but a regular file there is refused before it is opened.
        if let Ok(meta) = std::fs::symlink_metadata(&path)
            && !meta.is_file()
            && !meta.is_symlink()
        {
            return Err(LockError::Io {
                path,
                source: bad_file(format!(
                    "is {}, not idmp's lock file (a regular file)",
                    kind_name(&meta)
                )),
            });
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .mode(0o644)
            .open(&path)
            .map_err(io(&path))?;
        require_regular(&file).map_err(io(&path))?;
        // A hard link would make the owner record land in someone else's file.
        if std::os::unix::fs::MetadataExt::nlink(&file.metadata().map_err(io(&path))?) > 1 {
            return Err(LockError::Io {
                path: path.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    "has other hard links, so it is not idmp's own lock file",
                ),
            });
        }
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                // The holder writes its record just after locking: wait
                // for it briefly.
                let mut holder = "owner unknown".to_string();
                for _ in 0..20 {
                    let mut text = String::new();
                    let _ = std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(0));
                    let _ = file.read_to_string(&mut text);
                    if let Ok(owner) = serde_json::from_str::<Owner>(text.trim()) {
                        holder = owner.to_string();
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(25));
                }
                return Err(LockError::Busy {
                    dir: dir.to_path_buf(),
                    holder,
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&path)(e)),
        }
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let owner = Owner {
            pid: std::process::id(),
            host: host_name(),
            since_utc: crate::run::utc_now(),
            token: format!("{}-{now:x}", std::process::id()),
        };
        let record = serde_json::to_string(&owner).unwrap_or_default() + "\n";
        file.set_len(0).map_err(io(&path))?;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(0)).map_err(io(&path))?;
        file.write_all(record.as_bytes()).map_err(io(&path))?;
        file.sync_all().map_err(io(&path))?;
        anchor(dir, open_dir(dir).map_err(io(dir))?);
        Ok(Self {
            dir: dir.to_path_buf(),
            file,
            owner,
        })
    }

    /// The folder locked.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Checks that the lock file still names this process (the second
    /// guard where advisory locks are not enforced).
    pub fn check(&self) -> Result<(), LockError> {
        let path = self.dir.join(LOCK_FILE);
        let text = read_bytes(&path)
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .unwrap_or_default();
        match serde_json::from_str::<Owner>(text.trim()) {
            Ok(found) if found == self.owner => Ok(()),
            Ok(found) => Err(LockError::TakenOver {
                dir: self.dir.clone(),
                holder: found.to_string(),
            }),
            Err(_) => Err(LockError::TakenOver {
                dir: self.dir.clone(),
                holder: "lock file rewritten or removed".into(),
            }),
        }
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        unanchor(&self.dir);
        let _ = self.file.unlock();
    }
}

/// A run folder's entries: the tool's own files and everything else.
#[derive(Clone, Debug, Default)]
pub struct Inventory {
    /// Files the tool writes (regular files with an own name), relative.
    pub own: Vec<PathBuf>,
    /// Anything else (other names, folders, links), relative.
    pub foreign: Vec<PathBuf>,
}

/// True for `sessions-NNNNNNNN.parquet` and `trials-NNNNNNNN.parquet`.
pub fn is_part_name(name: &str) -> bool {
    part_chunk(name).is_some()
}

/// The table and chunk of a part file name.
pub fn part_chunk(name: &str) -> Option<(&str, u64)> {
    let (table, rest) = name.split_once('-')?;
    let digits = rest.strip_suffix(".parquet")?;
    if !matches!(table, "sessions" | "trials")
        || digits.len() != 8
        || !digits.bytes().all(|b| b.is_ascii_digit())
    {
        return None;
    }
    Some((table, digits.parse().ok()?))
}

/// What a folder's `run.json` says idmp wrote there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Record {
    /// No `run.json` of idmp's: only the lock file and idmp's temporaries
    /// are its own.
    None,
    /// A `run.json` of idmp 0.2.0 or before, which lists no files: its own
    /// files are told by name.
    Legacy,
    /// The files idmp writes there (`run.json`'s `files` and `outputs`).
    Files(std::collections::BTreeSet<String>),
}

impl Record {
    /// The record of `dir` (its `run.json`, never through a link).
    pub fn read(dir: &Path) -> Self {
        let Ok(bytes) = read_bytes(&dir.join("run.json")) else {
            return Self::None;
        };
        let Ok(info) = serde_json::from_slice::<serde_json::Value>(&bytes) else {
            return Self::None;
        };
        let is_idmp = ["crate_version", "manifest_hash", "name"]
            .iter()
            .all(|key| info.get(key).is_some_and(|v| v.is_string()));
        if !is_idmp {
            return Self::None;
        }
        let Some(files) = info.get("files").and_then(|f| f.as_array()) else {
            return Self::Legacy;
        };
        let mut names: std::collections::BTreeSet<String> = files
            .iter()
            .filter_map(|f| f.as_str().map(str::to_string))
            .collect();
        if let Some(outputs) = info.get("outputs").and_then(|o| o.as_object()) {
            names.extend(outputs.keys().cloned());
        }
        names.insert("run.json".into());
        Self::Files(names)
    }

    /// True when the record makes the regular file `name` (relative to the
    /// folder) idmp's own.
    pub fn owns(&self, name: &str) -> bool {
        if name == LOCK_FILE || is_own_temporary(name) {
            return true;
        }
        match self {
            Self::None => false,
            Self::Legacy => OWN_FILES.contains(&name),
            Self::Files(names) => names.contains(name),
        }
    }

    /// True when the folder's `parts/` holds idmp's chunk parts (a sweep's
    /// record).
    pub fn owns_parts(&self) -> bool {
        match self {
            Self::None => false,
            Self::Legacy => true,
            Self::Files(names) => names.contains("plan.json"),
        }
    }
}

impl Inventory {
    /// Scans `dir` (and its `parts/` and `inputs/`). A missing folder is
    /// empty. A file is idmp's own only when the folder's record
    /// ([`Record`]) says idmp wrote it, never by its name alone (and only
    /// regular files are).
    pub fn scan(dir: &Path) -> std::io::Result<Self> {
        let mut inventory = Self::default();
        let entries = match std::fs::read_dir(dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(inventory),
            Err(e) => return Err(e),
        };
        let record = Record::read(dir);
        for entry in entries {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let kind = entry.file_type()?;
            let relative = PathBuf::from(&name);
            if (name == PARTS_DIR || name == crate::inputs::INPUTS_DIR) && kind.is_dir() {
                for part in std::fs::read_dir(entry.path())? {
                    let part = part?;
                    let part_name = part.file_name().to_string_lossy().into_owned();
                    let path = relative.join(&part_name);
                    let own = part.file_type()?.is_file()
                        && if name == PARTS_DIR {
                            record.owns_parts()
                                && (is_part_name(&part_name)
                                    || part_name == "ledger.jsonl"
                                    || is_own_temporary(&part_name))
                        } else {
                            record.owns(&path.to_string_lossy()) || is_own_temporary(&part_name)
                        };
                    if own {
                        inventory.own.push(path);
                    } else {
                        inventory.foreign.push(path);
                    }
                }
                continue;
            }
            let own = kind.is_file() && record.owns(&name);
            if own {
                inventory.own.push(relative);
            } else {
                inventory.foreign.push(relative);
            }
        }
        inventory.own.sort();
        inventory.foreign.sort();
        Ok(inventory)
    }

    /// True when the folder holds results (own files other than the lock,
    /// temporaries and the files written at start: `run.json`,
    /// `manifest.json`, the input copies).
    pub fn has_results(&self) -> bool {
        self.own.iter().any(|p| {
            let name = p.to_string_lossy();
            let start = matches!(name.as_ref(), "run.json" | "manifest.json")
                || p.starts_with(crate::inputs::INPUTS_DIR);
            name != LOCK_FILE
                && !start
                && !p.starts_with(PARTS_DIR)
                && !name.starts_with(TEMPORARY_PREFIX)
                || p.file_name()
                    .is_some_and(|n| is_part_name(&n.to_string_lossy()))
        })
    }

    /// The foreign entries, for a message: up to five, then a count.
    pub fn describe_foreign(&self) -> String {
        let mut shown: Vec<String> = self
            .foreign
            .iter()
            .take(5)
            .map(|p| p.display().to_string())
            .collect();
        if self.foreign.len() > 5 {
            shown.push(format!("and {} more", self.foreign.len() - 5));
        }
        shown.join(", ")
    }
}

/// Removes the tool's own files in `dir` (all but the lock file; run.json,
/// the record, last), then `parts/` and `inputs/` if they are left empty.
/// Foreign entries are left alone.
pub fn remove_own_files(dir: &Path, inventory: &Inventory) -> std::io::Result<()> {
    let mut record = false;
    for relative in &inventory.own {
        if relative.as_os_str() == LOCK_FILE {
            continue;
        }
        if relative.as_os_str() == "run.json" {
            record = true;
            continue;
        }
        remove_file(&dir.join(relative))?;
    }
    if record {
        remove_file(&dir.join("run.json"))?;
    }
    remove_empty_parts(dir);
    remove_empty_subfolder(dir, crate::inputs::INPUTS_DIR);
    Ok(())
}

/// Removes `parts/` if it is an empty folder (never a link).
pub fn remove_empty_parts(dir: &Path) {
    remove_empty_subfolder(dir, PARTS_DIR);
}

fn remove_empty_subfolder(dir: &Path, sub: &str) {
    if let (Ok(parent), Ok(name)) = (folder_handle(dir), c_name(std::ffi::OsStr::new(sub))) {
        use std::os::fd::AsRawFd;
        // SAFETY: valid fd and NUL-terminated name; AT_REMOVEDIR removes
        // only an empty folder, not a link.
        unsafe { libc::unlinkat(parent.as_raw_fd(), name.as_ptr(), libc::AT_REMOVEDIR) };
    }
}

/// Where injected faults strike (tests only; see [`fault`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Before a file is created.
    Write,
    /// After a temporary file is complete, before its rename.
    Rename,
    /// After the rename.
    Written,
    /// Before a file is opened for reading.
    Read,
}

/// Fault injection for the storage tests: `IDMP_FAULT=<action>:<file name>`
/// (several separated by `,`), where action is `kill-before` (SIGKILL
/// before the rename), `kill-after` (after it), `enospc`, `erofs` or
/// `eacces` (that error instead of the write). Unset, it costs one check of
/// a cached empty list.
pub fn fault(stage: Stage, path: &Path) -> std::io::Result<()> {
    static FAULTS: std::sync::OnceLock<Vec<(String, String)>> = std::sync::OnceLock::new();
    let faults = FAULTS.get_or_init(|| {
        std::env::var("IDMP_FAULT")
            .unwrap_or_default()
            .split(',')
            .filter_map(|f| f.split_once(':'))
            .map(|(a, n)| (a.to_string(), n.to_string()))
            .collect()
    });
    if faults.is_empty() {
        return Ok(());
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (action, target) in faults {
        if *target != name {
            continue;
        }
        let errno = match (action.as_str(), stage) {
            ("kill-before", Stage::Rename) | ("kill-after", Stage::Written) => {
                // SAFETY: sends SIGKILL to this process; never returns.
                unsafe { libc::kill(libc::getpid(), libc::SIGKILL) };
                None
            }
            ("enospc", Stage::Write) => Some(libc::ENOSPC),
            ("erofs", Stage::Write) => Some(libc::EROFS),
            ("eacces", Stage::Write) => Some(libc::EACCES),
            ("eio-read", Stage::Read) => Some(libc::EIO),
            _ => None,
        };
        if let Some(code) = errno {
            return Err(std::io::Error::from_raw_os_error(code));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_temporaries_are_recognised_exactly() {
        assert!(is_own_temporary(".tmp-sessions.parquet.123.4"));
        assert!(is_own_temporary(".tmp-trials-00000003.parquet.9.0"));
        for name in [
            ".tmp-mydata.csv",
            ".tmp-sessions.parquet",
            ".tmp-sessions.parquet.x.1",
        ] {
            assert!(!is_own_temporary(name), "{name}");
        }
    }

    #[test]
    fn a_folder_swapped_for_a_link_is_not_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = dir.path().join("elsewhere");
        std::fs::create_dir(&elsewhere).unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir(&run).unwrap();
        std::os::unix::fs::symlink(&elsewhere, run.join("parts")).unwrap();
        let part = run.join("parts/sessions-00000000.parquet");
        assert!(write_bytes_atomic(&part, b"x").is_err());
        // The run folder itself swapped for a link after it was locked.
        let lock = FolderLock::acquire(&run).unwrap();
        std::fs::rename(&run, dir.path().join("run.real")).unwrap();
        std::os::unix::fs::symlink(&elsewhere, &run).unwrap();
        assert!(write_bytes_atomic(&run.join("sessions.parquet"), b"x").is_ok());
        assert!(!elsewhere.join("sessions.parquet").exists());
        assert!(dir.path().join("run.real/sessions.parquet").exists());
        drop(lock);
        std::fs::remove_file(&run).unwrap();
        std::fs::rename(dir.path().join("run.real"), &run).unwrap();
        assert!(open_append(&run.join("parts/ledger.jsonl")).is_err());
        std::fs::write(elsewhere.join("sessions-00000000.parquet"), "theirs").unwrap();
        assert!(remove_file(&part).is_err());
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 1);
    }

    #[test]
    fn part_names_are_recognised_exactly() {
        assert_eq!(
            part_chunk("sessions-00000003.parquet"),
            Some(("sessions", 3))
        );
        assert_eq!(
            part_chunk("trials-12345678.parquet"),
            Some(("trials", 12345678))
        );
        for name in [
            "sessions-3.parquet",
            "other-00000003.parquet",
            "trials-0000000a.parquet",
            "trials-00000003.parquet.bak",
        ] {
            assert_eq!(part_chunk(name), None, "{name}");
        }
    }

    #[test]
    fn an_atomic_write_replaces_a_planted_link_and_not_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let outside = dir.path().join("outside.txt");
        std::fs::write(&outside, "keep").unwrap();
        let inside = dir.path().join("run");
        std::fs::create_dir(&inside).unwrap();
        std::os::unix::fs::symlink(&outside, inside.join("sessions.parquet")).unwrap();
        let checksum = write_bytes_atomic(&inside.join("sessions.parquet"), b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
        let meta = std::fs::symlink_metadata(inside.join("sessions.parquet")).unwrap();
        assert!(meta.is_file());
        assert_eq!(checksum, Checksum::of(b"new"));
        assert_eq!(
            Checksum::of_file(&inside.join("sessions.parquet")).unwrap(),
            checksum
        );
    }

    #[test]
    fn a_second_lock_on_one_folder_is_refused_and_names_the_holder() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path()).unwrap();
        match FolderLock::acquire(dir.path()) {
            Err(LockError::Busy { holder, .. }) => {
                assert!(
                    holder.contains(&format!("PID {}", std::process::id())),
                    "{holder}"
                )
            }
            other => panic!("expected Busy, got {other:?}"),
        }
        first.check().unwrap();
        drop(first);
        FolderLock::acquire(dir.path()).unwrap();
    }
}
