//! The exclusive lock of a run folder and its owner record.

use std::fs::File;
use std::io::{Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use super::LOCK_FILE;
use super::advice;
use super::handle::{anchor, open_dir, unanchor};
use super::kind::{bad_file, kind_name};
use super::read::{read_bytes, require_regular};
use super::write::create_folder;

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
            since_utc: super::clock::utc_now(),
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
