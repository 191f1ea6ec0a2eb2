//! Folder handles: every file operation of a run folder goes through the
//! handle of its folder (`openat`, `renameat`, `unlinkat`), and a locked run
//! folder is anchored by the handle opened when it was locked.

use std::fs::File;
use std::path::{Path, PathBuf};

use super::kind::bad_file;

/// The folder holding `path` (its parent, `.` for a bare name), opened
/// as a directory handle without following a link at its last component.
/// Every file operation of a run folder goes through such a handle
/// (`openat`, `renameat`, `unlinkat`), so a folder swapped for a link
/// while a run goes on is refused, never written through.
pub(super) struct Parent {
    fd: std::os::fd::OwnedFd,
    pub(super) name: std::ffi::CString,
}

pub(super) fn c_name(name: &std::ffi::OsStr) -> std::io::Result<std::ffi::CString> {
    use std::os::unix::ffi::OsStrExt;
    std::ffi::CString::new(name.as_bytes())
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidInput, "a NUL in the name"))
}

pub(super) fn cvt(result: libc::c_int) -> std::io::Result<libc::c_int> {
    if result < 0 {
        Err(std::io::Error::last_os_error())
    } else {
        Ok(result)
    }
}

/// Opens the directory `dir` without following a link at its end.
pub(super) fn open_dir(dir: &Path) -> std::io::Result<std::os::fd::OwnedFd> {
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

pub(super) fn anchor(dir: &Path, fd: std::os::fd::OwnedFd) {
    if let Ok(mut anchors) = ANCHORS.lock() {
        anchors.push((dir.to_path_buf(), std::sync::Arc::new(fd)));
    }
}

pub(super) fn unanchor(dir: &Path) {
    if let Ok(mut anchors) = ANCHORS.lock()
        && let Some(i) = anchors.iter().rposition(|(d, _)| d == dir)
    {
        anchors.remove(i);
    }
}

/// `openat(parent, name)` of a directory, never following a link.
pub(super) fn open_dir_at(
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
pub(super) fn folder_handle(dir: &Path) -> std::io::Result<std::os::fd::OwnedFd> {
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
    pub(super) fn of(path: &Path) -> std::io::Result<Self> {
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

    pub(super) fn raw(&self) -> libc::c_int {
        use std::os::fd::AsRawFd;
        self.fd.as_raw_fd()
    }

    /// `openat` of `name` in this folder, never following a link.
    pub(super) fn open(&self, name: &std::ffi::CStr, flags: libc::c_int) -> std::io::Result<File> {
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
    pub(super) fn require_regular_entry(&self) -> std::io::Result<()> {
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

    pub(super) fn sync(&self) -> std::io::Result<()> {
        // SAFETY: a valid fd.
        cvt(unsafe { libc::fsync(self.raw()) }).map(|_| ())
    }
}

/// Removes the folder `sub` of `dir` if it is empty (never a link).
pub fn remove_empty_subfolder(dir: &Path, sub: &str) {
    if let (Ok(parent), Ok(name)) = (folder_handle(dir), c_name(std::ffi::OsStr::new(sub))) {
        use std::os::fd::AsRawFd;
        // SAFETY: valid fd and NUL-terminated name; AT_REMOVEDIR removes
        // only an empty folder, not a link.
        unsafe { libc::unlinkat(parent.as_raw_fd(), name.as_ptr(), libc::AT_REMOVEDIR) };
    }
}
