//! File-system primitives of a run folder, below every layer that knows
//! what a run folder holds: the folder lock, atomic writes, reads that
//! never follow a symbolic link, bounded reads of regular files only,
//! checksums and the clock. It imports nothing of the crate: which files
//! are idmp's own is [`crate::run_folder`]'s business.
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
//!   every path inside a locked folder is resolved from the handle opened
//!   when it was locked.
//! - **Regular files only, bounded.** [`open_read`] and [`open_user_file`]
//!   open non-blocking and refuse anything but a regular file (a FIFO, a
//!   device, a /proc file: [`BadFile`]); [`read_bytes`] and
//!   [`read_user_file`] read at most a limit.
//! - **Fault injection** ([`fault`]) for the storage tests, compiled only
//!   into debug builds or with the `fault-injection` feature.

mod checksum;
mod clock;
mod fault;
mod handle;
mod kind;
mod lock;
mod read;
mod write;

pub use checksum::Checksum;
pub use clock::utc_now;
pub use fault::{Stage, fault};
pub use handle::remove_empty_subfolder;
pub use kind::{BadFile, is_bad_file, kind_name};
pub use lock::{FolderLock, LockError, Owner};
pub use read::{
    MAX_MANIFEST_BYTES, MAX_RECORD_BYTES, MAX_RECORDING_BYTES, open_read, open_user_file,
    read_bytes, read_user_file,
};
pub use write::{
    AtomicFile, HashingWriter, create_folder, create_subfolder, open_append, remove_file,
    resolve_folder, write_atomic, write_bytes_atomic,
};

/// The lock file of a run folder.
pub const LOCK_FILE: &str = ".idmp.lock";
/// Prefix of temporary files.
pub const TEMPORARY_PREFIX: &str = ".tmp-";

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

#[cfg(test)]
mod tests;
