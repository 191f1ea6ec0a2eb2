//! Preparing a run folder before anything is written: `--out` resolved,
//! foreign files refused (or left alone with `--force`), someone's file
//! where idmp writes its own refused, earlier results refused or removed,
//! the folder locked.

use std::path::{Path, PathBuf};

use super::error::FolderError;
use super::files::{PARTS_DIR, RunKind, is_part_name};
use super::record::{Inventory, remove_own_files};
use crate::folder::FolderLock;

/// Refuses `out_dir` if it holds anything idmp did not write, unless
/// `force` (then those entries are left alone); returns its inventory.
pub fn check_foreign(out_dir: &Path, force: bool) -> Result<Inventory, FolderError> {
    let inventory = Inventory::scan(out_dir).map_err(FolderError::io(out_dir))?;
    if !inventory.foreign.is_empty() && !force {
        return Err(FolderError::Foreign {
            dir: out_dir.to_path_buf(),
            entries: inventory.describe_foreign(),
        });
    }
    Ok(inventory)
}

/// Refuses a folder (foreign, kept by `--force`) where idmp must write one
/// of its own files (`writes`, or a part): a rename cannot replace a
/// folder, and would replace someone's regular file of that name (a link
/// there is replaced itself, its target never touched).
pub fn check_own_names_free(
    out_dir: &Path,
    inventory: &Inventory,
    kind: RunKind,
) -> Result<(), FolderError> {
    let writes = kind.writes();
    for entry in &inventory.foreign {
        let name = entry.to_string_lossy();
        let own_name = writes.contains(&name.as_ref())
            || entry.starts_with(PARTS_DIR)
                && entry
                    .file_name()
                    .is_some_and(|n| is_part_name(&n.to_string_lossy()));
        let Ok(meta) = std::fs::symlink_metadata(out_dir.join(entry)) else {
            continue;
        };
        if own_name && meta.is_dir() {
            return Err(FolderError::FolderInTheWay(out_dir.join(entry)));
        }
        if own_name && meta.is_file() {
            return Err(FolderError::FileInTheWay(out_dir.join(entry)));
        }
    }
    Ok(())
}

/// `dir` as given for `--out`, resolved to its real path without creating
/// anything (a link the user named is followed once): refused when it is a
/// file or a dangling link.
pub fn resolve_out(dir: &Path) -> Result<PathBuf, FolderError> {
    match std::fs::symlink_metadata(dir) {
        Ok(meta) if meta.is_symlink() && std::fs::metadata(dir).is_err() => {
            Err(FolderError::DanglingOut {
                out: dir.to_path_buf(),
                target: std::fs::read_link(dir)
                    .map(|t| t.display().to_string())
                    .unwrap_or_else(|_| "?".into()),
            })
        }
        Ok(_) => {
            let meta = std::fs::metadata(dir).map_err(FolderError::io(dir))?;
            if !meta.is_dir() {
                return Err(FolderError::OutNotAFolder {
                    out: dir.to_path_buf(),
                    prefix: None,
                    kind: crate::folder::kind_name(&meta),
                });
            }
            std::fs::canonicalize(dir).map_err(FolderError::io(dir))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // The longest existing prefix resolved, the rest appended.
            let mut rest = Vec::new();
            let mut current = dir.to_path_buf();
            loop {
                match (current.file_name(), current.parent()) {
                    (Some(name), Some(parent)) => {
                        rest.push(name.to_os_string());
                        current = if parent.as_os_str().is_empty() {
                            PathBuf::from(".")
                        } else {
                            parent.to_path_buf()
                        };
                    }
                    _ => return Ok(dir.to_path_buf()),
                }
                if let Ok(meta) = std::fs::metadata(&current) {
                    if !meta.is_dir() {
                        return Err(FolderError::OutNotAFolder {
                            out: dir.to_path_buf(),
                            prefix: Some(current.clone()),
                            kind: crate::folder::kind_name(&meta),
                        });
                    }
                    let real =
                        std::fs::canonicalize(&current).map_err(FolderError::io(&current))?;
                    return Ok(rest.iter().rev().fold(real, |p, c| p.join(c)));
                }
            }
        }
        Err(e) => Err(FolderError::io(dir)(e)),
    }
}

/// Locks `out_dir` for a run folder that is written in one go (a single
/// run, a merge, a fit): refuses foreign files and earlier results unless
/// `force`, which removes the tool's own files only. The checks run
/// before anything is created (a refused command leaves nothing behind,
/// not even the lock file) and again under the lock.
pub fn prepare_out_dir(
    out_dir: &Path,
    force: bool,
    kind: RunKind,
) -> Result<FolderLock, FolderError> {
    let check = || -> Result<Inventory, FolderError> {
        let inventory = check_foreign(out_dir, force)?;
        check_own_names_free(out_dir, &inventory, kind)?;
        if inventory.has_results() && !force {
            return Err(match kind {
                RunKind::Merged => FolderError::MergeExists(out_dir.to_path_buf()),
                RunKind::Fit => FolderError::FitExists(out_dir.to_path_buf()),
                _ => FolderError::Exists(out_dir.to_path_buf()),
            });
        }
        Ok(inventory)
    };
    check()?;
    let lock = FolderLock::acquire(out_dir)?;
    let inventory = check()?;
    remove_own_files(out_dir, &inventory).map_err(FolderError::io(out_dir))?;
    Ok(lock)
}
