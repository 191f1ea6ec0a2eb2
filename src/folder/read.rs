//! Reads: never through a link inside a run folder, regular files only,
//! at most a limit.

use std::fs::File;
use std::io::Read;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

use super::fault::{Stage, fault};
use super::handle::Parent;
use super::kind::{bad_file, kind_name};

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

/// Refuses an open `file` that is not a regular file, or that lives on
/// /proc or /sys (whose sizes are not their contents).
pub(super) fn require_regular(file: &File) -> std::io::Result<()> {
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

/// Reads all of `path` (not followed if a link; a regular file of at most
/// [`MAX_RECORD_BYTES`]).
pub fn read_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    read_limited(open_read(path)?, MAX_RECORD_BYTES, "a file of a run folder")
}
