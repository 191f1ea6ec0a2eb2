//! Why a run folder cannot be prepared, verified or finished: each error
//! says what to do next.

use std::path::PathBuf;

use crate::folder::LockError;

/// Errors of the run-folder layer.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// The run folder already holds results.
    #[error(
        "{0} already holds a run; pass --resume to continue an interrupted sweep, --force to start over, or choose another --out"
    )]
    Exists(PathBuf),
    /// The folder a merge writes already holds results.
    #[error(
        "{0} already holds a run; pass --force to replace it (idmp removes only its own files), or choose another --out"
    )]
    MergeExists(PathBuf),
    /// The folder a fit writes already holds results.
    #[error(
        "{0} already holds a run or a fit; pass --force to replace it (idmp removes only its own files), or choose another --out"
    )]
    FitExists(PathBuf),
    /// A file or folder could not be read or written.
    #[error("{path}: {source}; {}", crate::folder::advice(.source))]
    Io {
        /// The path concerned.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The folder is locked by another process, or its lock failed.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// The folder holds files idmp did not write.
    #[error(
        "{dir} holds files idmp did not write ({entries}); choose a new or empty --out, or pass --force to write beside them (idmp then removes only its own files)"
    )]
    Foreign {
        /// The folder.
        dir: PathBuf,
        /// The foreign entries, described.
        entries: String,
    },
    /// A folder where idmp writes one of its own files.
    #[error(
        "{0} is a folder where idmp writes its own file; move it away, or choose another --out"
    )]
    FolderInTheWay(PathBuf),
    /// Someone else's file where idmp writes one of its own.
    #[error(
        "{0} is not a file idmp wrote (the folder's run.json does not record it), and idmp would replace it; move it away, or choose another --out (--force never replaces files idmp did not write)"
    )]
    FileInTheWay(PathBuf),
    /// `--out` is a link to nothing.
    #[error(
        "--out {out} is a symbolic link to {target}, which does not exist; remove the link, point it at a folder, or choose another --out"
    )]
    DanglingOut {
        /// `--out` as given.
        out: PathBuf,
        /// Where the link points.
        target: String,
    },
    /// `--out`, or a folder on its way, is not a folder.
    #[error("--out {out}{} is {kind}, not a folder; {}",
        .prefix.as_ref().map(|p| format!(": {}", p.display())).unwrap_or_default(),
        if .prefix.is_some() { "choose another --out" } else { "choose a folder path (it is created if missing)" })]
    OutNotAFolder {
        /// `--out` as given.
        out: PathBuf,
        /// The existing part of its path that is not a folder, if not `out` itself.
        prefix: Option<PathBuf>,
        /// What it is ("a regular file").
        kind: &'static str,
    },
    /// A record of the folder cannot be read.
    #[error("{path}: unreadable ({reason})")]
    Unreadable {
        /// The record.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl FolderError {
    /// An I/O error at `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }

    /// True when the error is the user's to fix before running again (a
    /// folder that does not fit, a lock held elsewhere): exit code 2.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Io { .. } => false,
            Self::Lock(lock) => !matches!(lock, LockError::TakenOver { .. }),
            Self::Exists(_)
            | Self::MergeExists(_)
            | Self::FitExists(_)
            | Self::Foreign { .. }
            | Self::FolderInTheWay(_)
            | Self::FileInTheWay(_)
            | Self::DanglingOut { .. }
            | Self::OutNotAFolder { .. }
            | Self::Unreadable { .. } => true,
        }
    }
}
