//! Fault injection for the storage tests (docs/storage.md, "Testing
//! hooks"): compiled into debug builds (`cargo test`'s binary) and into
//! builds with the `fault-injection` feature; a release build without it
//! has a no-op in its place.

use std::path::Path;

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
#[cfg(any(debug_assertions, feature = "fault-injection"))]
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

/// Fault injection is not compiled into this build (a release build
/// without the `fault-injection` feature): never a fault.
#[cfg(not(any(debug_assertions, feature = "fault-injection")))]
#[inline(always)]
pub fn fault(_stage: Stage, _path: &Path) -> std::io::Result<()> {
    Ok(())
}
