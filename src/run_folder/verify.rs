//! Complete means verified: a run folder is complete when its `run.json`
//! records every output and each still matches its length and hash.

use std::path::{Path, PathBuf};

use super::files::{folder_file, is_own_name, sweep_requires};
use super::record::{Inventory, RunJson};
use crate::folder::{Checksum, LOCK_FILE};

/// Why a run folder is not complete.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Incomplete {
    /// True when `run.json` records outputs (the folder was complete once).
    pub recorded: bool,
    /// What is missing or differs.
    pub reason: String,
}

fn not(recorded: bool, reason: String) -> Incomplete {
    Incomplete { recorded, reason }
}

/// Checks that `dir` is a complete run folder: its `run.json` records the
/// outputs and each still matches its length and BLAKE3 hash. Returns the
/// files.
pub fn verify_outputs(dir: &Path) -> Result<Vec<PathBuf>, Incomplete> {
    verify_outputs_but(dir, |_| false)
}

/// [`verify_outputs`], but files for which `redrawn` is true need only be
/// recorded, not match (`idmp plot` redraws the plots of a folder whose
/// tables verify).
pub fn verify_outputs_but(
    dir: &Path,
    redrawn: impl Fn(&str) -> bool,
) -> Result<Vec<PathBuf>, Incomplete> {
    let path = dir.join("run.json");
    let (info, outputs) = read_record(dir, &path)?;
    if let Some(name) = required(dir)
        .iter()
        .find(|n| !outputs.contains_key(n.as_str()))
    {
        return Err(not(
            true,
            format!("{} does not record {name}", path.display()),
        ));
    }
    check_input_copies(dir, &info)?;
    let mut files = Vec::new();
    for (name, wanted) in &outputs {
        if !is_own_name(name) {
            return Err(not(
                true,
                format!(
                    "{} records {name:?}, which is not a file idmp writes",
                    path.display()
                ),
            ));
        }
        let wanted: Checksum = serde_json::from_value(wanted.clone())
            .map_err(|e| not(true, format!("{}: outputs.{name}: {e}", path.display())))?;
        let file = dir.join(name);
        match Checksum::of_file(&file) {
            Ok(found) if found == wanted => files.push(file),
            _ if redrawn(name) => files.push(file),
            Ok(found) => return Err(not(true, differs(&file, &found, &wanted))),
            Err(e) => return Err(not(true, format!("{}: {e}", file.display()))),
        }
    }
    Ok(files)
}

/// `run.json` of `dir` (at `path`) and its `outputs`, or why the folder is
/// not one that finished.
fn read_record(
    dir: &Path,
    path: &Path,
) -> Result<(RunJson, serde_json::Map<String, serde_json::Value>), Incomplete> {
    let bytes = crate::folder::read_bytes(path).map_err(|e| {
        not(
            false,
            if e.kind() == std::io::ErrorKind::NotFound {
                if dir.exists() {
                    format!(
                        "{} is missing: not a run folder, or one that never finished",
                        path.display()
                    )
                } else {
                    format!("{} does not exist", dir.display())
                }
            } else {
                format!("{}: {e}", path.display())
            },
        )
    })?;
    let value: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| not(false, format!("{}: unreadable ({e})", path.display())))?;
    let Some(outputs) = value.get("outputs").and_then(|o| o.as_object()).cloned() else {
        return Err(not(
            false,
            format!(
                "{} records no outputs: the run did not finish (resume it with --resume), or was written by idmp before 0.1.0's storage checks",
                path.display()
            ),
        ));
    };
    // The outputs are checked one by one below (naming a bad one), the
    // rest of the record here.
    let mut rest = value;
    if let Some(object) = rest.as_object_mut() {
        object.remove("outputs");
    }
    let info: RunJson =
        serde_json::from_value(rest).map_err(|e| not(true, format!("{}: {e}", path.display())))?;
    Ok((info, outputs))
}

/// What a finished folder must record: its tables and manifest (and a
/// sweep's summary, plots, plan and ledger), and every file of the tool's
/// own that it holds.
fn required(dir: &Path) -> Vec<String> {
    let mut required: Vec<String> = ["sessions.parquet", "trials.parquet", "manifest.json"]
        .map(String::from)
        .to_vec();
    if dir.join("plan.json").exists() {
        required.extend(sweep_requires().into_iter().map(String::from));
    }
    if let Ok(inventory) = Inventory::scan(dir) {
        for own in inventory.own {
            let name = own.to_string_lossy().into_owned();
            if own.components().count() == 1
                && folder_file(&name).is_some()
                && name != LOCK_FILE
                && name != "run.json"
            {
                required.push(name);
            }
        }
    }
    required
}

/// The copies of the manifest's input files, against their record.
fn check_input_copies(dir: &Path, info: &RunJson) -> Result<(), Incomplete> {
    for input in &info.inputs {
        let copy = dir.join(&input.copy);
        match Checksum::of_file(&copy) {
            Ok(found) if found == input.checksum() => {}
            Ok(_) => {
                return Err(not(
                    true,
                    format!(
                        "{} (the copy of {}) differs from what run.json records",
                        copy.display(),
                        input.file
                    ),
                ));
            }
            Err(e) => return Err(not(true, format!("{}: {e}", copy.display()))),
        }
    }
    Ok(())
}

fn differs(file: &Path, found: &Checksum, wanted: &Checksum) -> String {
    format!(
        "{} differs from what run.json records ({} bytes, recorded {}{})",
        file.display(),
        found.bytes,
        wanted.bytes,
        if found.bytes == wanted.bytes {
            ", hash differs"
        } else {
            ""
        }
    )
}
